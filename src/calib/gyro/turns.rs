//! The turns between static poses: where they are, which samples they span, their residual
//! and angle, a first scale from them, and the ones a clipped gyroscope spoils.

use super::*;

/// One turn between consecutive static poses.
#[derive(Debug, Clone, PartialEq)]
pub struct Transition {
    /// Poses (0-based) before and after.
    pub from: usize,
    pub to: usize,
    /// Unit up-directions of the two poses from the calibrated accelerometer (sensor frame).
    pub u_from: [f64; 3],
    pub u_to: [f64; 3],
    /// Gyroscope samples integrated: `start..=end`.
    pub start: usize,
    pub end: usize,
}

/// The transitions between consecutive intervals, mapped onto the gyroscope's time line.
/// Returns them and the number left out because the gyroscope does not cover them.
pub fn transitions(
    acc: &Params,
    intervals: &[Interval],
    acc_times: &Times,
    gyro_times: &Times,
    shared_time_line: bool,
) -> (Vec<Transition>, usize) {
    let mut out = Vec::new();
    let mut left_out = 0;
    let unit = |m: [f64; 3]| crate::calib::plan::normalize(acc.apply(m));
    for (k, pair) in intervals.windows(2).enumerate() {
        let [a, b] = pair else { continue };
        let (start, end) = if shared_time_line {
            (a.end_index, b.start_index)
        } else {
            let (t0, t1) =
                (acc_times.get(a.end_index).unwrap_or(a.t_end), acc_times.get(b.start_index).unwrap_or(b.t_start));
            let first_after = gyro_times.partition_point(|t| t < t1);
            let last_before = gyro_times.partition_point(|t| t <= t0);
            if last_before == 0 || first_after >= gyro_times.len() {
                left_out += 1;
                continue;
            }
            (last_before - 1, first_after)
        };
        if end <= start || end >= gyro_times.len() {
            left_out += 1;
            continue;
        }
        out.push(Transition { from: k, to: k + 1, u_from: unit(a.mean), u_to: unit(b.mean), start, end });
    }
    (out, left_out)
}

/// Leave out the turns whose gyroscope samples have a gap (a step over ten times the
/// median sample interval, and over 50 ms): the rotation through a gap is unknown.
/// Returns the kept turns and the (from, to) pose numbers of those left out.
pub fn drop_gapped(transitions: Vec<Transition>, gyro_times: &Times) -> (Vec<Transition>, Vec<(usize, usize)>) {
    let n = gyro_times.len();
    if n < 3 {
        return (transitions, Vec::new());
    }
    // The median step of a sample of steps across the recording.
    let Some(median) = crate::calib::recording::median_step(gyro_times, n / 2000) else {
        return (transitions, Vec::new());
    };
    let limit = (10.0 * median).max(0.05);
    let mut gapped = Vec::new();
    let kept = transitions
        .into_iter()
        .filter(|tr| {
            let gap = (tr.start..tr.end.min(n - 1)).any(|i| gyro_times.at(i + 1) - gyro_times.at(i) > limit);
            if gap {
                gapped.push((tr.from, tr.to));
            }
            !gap
        })
        .collect();
    (kept, gapped)
}

/// The residual `Rᵀ u_from − u_to` of one transition for parameters X_g.
pub(super) fn residual(
    x: &[f64; N_GYRO],
    m: &M3,
    tr: &Transition,
    times: &Times,
    gyro: &[[f64; 3]],
    stride: usize,
) -> [f64; 3] {
    let q = integrate(m, &[x[9], x[10], x[11]], times, gyro, tr.start, tr.end, stride);
    let v = rotate_back(q, tr.u_from);
    [v[0] - tr.u_to[0], v[1] - tr.u_to[1], v[2] - tr.u_to[2]]
}

/// The angle (degrees) between the integrated and the observed direction after a turn,
/// and the angle turned (degrees), for parameters `p`.
pub fn transition_angles(p: &GyroParams, tr: &Transition, times: &Times, gyro: &[[f64; 3]]) -> (f64, f64) {
    let x = p.to_array();
    let Some(m) = inverse3(&kt(&x)) else { return (f64::NAN, f64::NAN) };
    let q = integrate(&m, &[x[9], x[10], x[11]], times, gyro, tr.start, tr.end, 1);
    let v = rotate_back(q, tr.u_from);
    let c = [
        v[1] * tr.u_to[2] - v[2] * tr.u_to[1],
        v[2] * tr.u_to[0] - v[0] * tr.u_to[2],
        v[0] * tr.u_to[1] - v[1] * tr.u_to[0],
    ];
    let dot = v[0] * tr.u_to[0] + v[1] * tr.u_to[1] + v[2] * tr.u_to[2];
    let err = crate::calib::model::norm3(c).atan2(dot).to_degrees();
    let turned = 2.0 * crate::calib::model::norm3([q[1], q[2], q[3]]).atan2(q[0].abs()).to_degrees();
    (err, turned)
}

/// The whole cost ½·Σ‖r‖²… as Σ‖r‖² (dimensionless) for parameters `p`, every `stride`-th sample.
pub fn cost(p: &GyroParams, transitions: &[Transition], times: &Times, gyro: &[[f64; 3]], stride: usize) -> f64 {
    let x = p.to_array();
    let Some(m) = inverse3(&kt(&x)) else { return f64::INFINITY };
    parallel_map(transitions, |tr| residual(&x, &m, tr, times, gyro, stride).iter().map(|r| r * r).sum::<f64>())
        .iter()
        .sum()
}

/// The samples of `gyro` whose time lies in `[t0, t1]`.
fn between<'a>(times: &Times, gyro: &'a [[f64; 3]], t0: f64, t1: f64) -> &'a [[f64; 3]] {
    let a = times.partition_point(|t| t < t0);
    let b = times.partition_point(|t| t <= t1);
    gyro.get(a..b.max(a)).unwrap_or(&[])
}

/// The sum of squared deviations from `mean` per axis, and the count, of the samples in
/// `[t0, t1]` (for the standard error of a bias taken as a mean).
pub(super) fn squares_between(times: &Times, gyro: &[[f64; 3]], t0: f64, t1: f64, mean: [f64; 3]) -> ([f64; 3], usize) {
    let slice = between(times, gyro, t0, t1);
    let s = slice.iter().fold([0.0; 3], |s, v| std::array::from_fn(|i| s[i] + (v[i] - mean[i]).powi(2)));
    (s, slice.len())
}

/// Mean of `gyro` over samples whose time lies in `[t0, t1]`, and their count.
pub(super) fn mean_between(times: &Times, gyro: &[[f64; 3]], t0: f64, t1: f64) -> ([f64; 3], usize) {
    let slice = between(times, gyro, t0, t1);
    let s = slice.iter().fold([0.0; 3], |s, v| std::array::from_fn(|i| s[i] + v[i]));
    let n = slice.len().max(1) as f64;
    (s.map(|v| v / n), slice.len())
}

/// The common scale (input units per rad/s) that best explains the turns: a first
/// estimate from the angles (each turn's ∫‖ω_m − b‖dt against the angle between its two
/// gravity directions, which can only underestimate the turn), then a log grid around it
/// (the cost in steps of about 0.1 s), a parabola through the lowest three, and one through
/// the cost in steps of about 0.05 s 5 % either side of that vertex: a starting point for
/// the fit, which then uses every sample (and starts further than that from the truth
/// anyway, each axis having its own scale). `None` when the turns are too small to tell.
pub fn best_common_scale(transitions: &[Transition], times: &Times, gyro: &[[f64; 3]], bias: [f64; 3]) -> Option<f64> {
    let mut ratios: Vec<f64> = transitions
        .iter()
        .filter_map(|tr| {
            let dot = (0..3).map(|i| tr.u_from[i] * tr.u_to[i]).sum::<f64>().clamp(-1.0, 1.0);
            let seen = dot.acos();
            let raw: f64 = (tr.start..tr.end.min(gyro.len().saturating_sub(1)))
                .map(|i| {
                    let g = gyro[i];
                    let dt = times.get(i + 1).unwrap_or(0.0) - times.get(i).unwrap_or(0.0);
                    crate::calib::model::norm3([g[0] - bias[0], g[1] - bias[1], g[2] - bias[2]]) * dt
                })
                .sum();
            (seen > 20f64.to_radians() && raw > 0.0).then(|| raw / seen)
        })
        .collect();
    ratios.sort_by(f64::total_cmp);
    // The turns with the least rotation about the vertical give the tightest bound.
    let estimate = *ratios.get(ratios.len() / 5)?;
    // Steps of a given length in samples (at 100 Hz: every 10th and every 5th).
    let dt =
        crate::calib::recording::median_step(times, (times.len() / 2000).max(1)).filter(|d| *d > 0.0).unwrap_or(0.01);
    let every = |seconds: f64| ((seconds / dt).round() as usize).max(1);
    let (coarse, fine) = (every(0.1), every(0.05));
    let costs = |points: &[f64], stride: usize| -> Vec<f64> {
        use rayon::prelude::*;
        points
            .par_iter()
            .map(|&l| cost(&GyroParams::nominal(10f64.powf(l), bias), transitions, times, gyro, stride))
            .collect()
    };
    // The grid: 0.1 decades apart, 0.8 either side of the estimate.
    let centre = estimate.log10();
    let grid: Vec<f64> = (0..=10).map(|i| centre - 0.8 + 0.1 * i as f64).collect();
    let at_grid = costs(&grid, coarse);
    let best = (0..grid.len()).min_by(|&a, &b| at_grid[a].total_cmp(&at_grid[b]))?;
    let k = best.clamp(1, grid.len() - 2);
    let first = parabola_vertex([grid[k - 1], grid[k], grid[k + 1]], [at_grid[k - 1], at_grid[k], at_grid[k + 1]])
        .unwrap_or(grid[best]);
    // Then a parabola through the finer cost 0.02 decades (5 %) either side of that.
    let around = [first - 0.02, first, first + 0.02];
    let at = costs(&around, fine);
    let refined = parabola_vertex(around, [at[0], at[1], at[2]]).unwrap_or_else(|| {
        let i = (0..3).min_by(|&a, &b| at[a].total_cmp(&at[b])).unwrap_or(1);
        around[i]
    });
    let s = 10f64.powf(refined);
    s.is_finite().then_some(s)
}

/// The x of the lowest point of the parabola through three points with `x[0] < x[1] <
/// x[2]`, kept within `x[0]..=x[2]`; `None` when the parabola opens downwards or is flat.
pub(super) fn parabola_vertex(x: [f64; 3], f: [f64; 3]) -> Option<f64> {
    let (a, b) = (x[1] - x[0], x[1] - x[2]);
    let (p, q) = (a * (f[1] - f[2]), b * (f[1] - f[0]));
    let den = p - q;
    // Upwards: the middle point lies below the chord between the outer two.
    let chord = f[0] + (f[2] - f[0]) * (x[1] - x[0]) / (x[2] - x[0]);
    if !(den.is_finite() && den != 0.0 && f[1] < chord) {
        return None;
    }
    let v = x[1] - 0.5 * (a * p - b * q) / den;
    v.is_finite().then(|| v.clamp(x[0], x[2]))
}

/// Units a common scale points to.
pub fn units_of_scale(s: f64) -> GyroUnits {
    if (0.75..=1.33).contains(&s) {
        GyroUnits::Rad
    } else if (0.75 * 57.2958..=1.33 * 57.2958).contains(&s) {
        GyroUnits::Deg
    } else {
        GyroUnits::Raw
    }
}

/// Turns in which the gyroscope saturates: a flat top at the extreme, 3 or more
/// consecutive samples within 1 % of the largest (or smallest) raw value seen on the axis
/// (measured from the bias) and equal to each other, where a clipped converter sits; a
/// smooth peak has no such run. Returns (transition index, axis, samples stuck).
pub fn saturated_turns(transitions: &[Transition], gyro: &[[f64; 3]], bias: [f64; 3]) -> Vec<(usize, usize, usize)> {
    let mut hi = [f64::NEG_INFINITY; 3];
    let mut lo = [f64::INFINITY; 3];
    for v in gyro {
        for a in 0..3 {
            hi[a] = hi[a].max(v[a]);
            lo[a] = lo[a].min(v[a]);
        }
    }
    let mut out = Vec::new();
    for (k, tr) in transitions.iter().enumerate() {
        for a in 0..3 {
            let (top, bottom) = (hi[a] - bias[a], bias[a] - lo[a]);
            let near =
                |x: f64| (top > 0.0 && x - bias[a] >= 0.99 * top) || (bottom > 0.0 && bias[a] - x >= 0.99 * bottom);
            let flat = 1e-9 * (hi[a] - lo[a]).abs();
            let (mut run, mut longest, mut last) = (0, 0, f64::NAN);
            for v in gyro.get(tr.start..=tr.end).unwrap_or(&[]) {
                run = match (near(v[a]), (v[a] - last).abs() <= flat) {
                    (true, true) => run + 1,
                    (true, false) => 1,
                    _ => 0,
                };
                last = v[a];
                longest = longest.max(run);
            }
            if longest >= 3 {
                out.push((k, a, longest));
            }
        }
    }
    out
}
