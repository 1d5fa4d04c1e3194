//! What the turns cannot pin down: the gyroscope's observability warnings and their limits.

use super::*;

/// Relative 1σ above which a gyroscope scale counts as poorly determined.
pub const GYRO_SCALE_REL_SIGMA_LIMIT: f64 = 5e-3;

/// 1σ (rad) above which a gyroscope misalignment counts as poorly determined (≈ 0.3°).
pub const GYRO_MISALIGNMENT_SIGMA_LIMIT_RAD: f64 = 5e-3;

/// The largest turn about an axis must exceed this for its scale to be seen, degrees.
pub const MIN_TURN_DEG: f64 = 30.0;

pub(super) fn observability_warnings(
    c: &GyroCalibration,
    transitions: &[Transition],
    times: &Times,
    gyro: &[[f64; 3]],
    n_params: usize,
) -> Vec<String> {
    let mut w = Vec::new();
    let axis = ['x', 'y', 'z'];
    let p = c.params.to_array();
    // Each turn gives two independent residuals (a direction on the unit sphere).
    let dof = (2 * transitions.len()).saturating_sub(n_params);
    if dof < 12 {
        w.push(format!(
            "only {} turns for the gyroscope's {n_params} parameters ({dof} degrees of freedom): its uncertainties themselves are uncertain; 30 poses are recommended",
            transitions.len()
        ));
    }
    // The largest turn about each axis, from the calibrated rates.
    let mut max_turn = [0.0f64; 3];
    let mut axes: Vec<[f64; 3]> = Vec::new();
    let Some(m) = inverse3(&kt(&p)) else { return w };
    let bias = c.params.bias();
    for tr in transitions {
        let mut acc = [0.0; 3];
        for i in tr.start..tr.end.min(gyro.len().saturating_sub(1)) {
            let wv = calibrate(&m, &bias, gyro[i]);
            let dt = times.get(i + 1).unwrap_or(0.0) - times.get(i).unwrap_or(0.0);
            for a in 0..3 {
                acc[a] += wv[a] * dt;
            }
        }
        for a in 0..3 {
            max_turn[a] = max_turn[a].max(acc[a].abs().to_degrees());
        }
        let n = crate::calib::model::norm3(acc);
        if n.to_degrees() > 10.0 {
            axes.push(acc.map(|v| v / n));
        }
    }
    for a in 0..3 {
        let rel = c.sigma[a] / p[a].abs();
        if max_turn[a] < MIN_TURN_DEG {
            w.push(format!(
                "gyro {} scale poorly determined: no turn about {} over {MIN_TURN_DEG:.0}° (largest {:.0}°)",
                axis[a], axis[a], max_turn[a]
            ));
        } else if !rel.is_finite() || rel >= GYRO_SCALE_REL_SIGMA_LIMIT {
            w.push(format!("gyro {} scale poorly determined: 1σ is {:.2} % of it", axis[a], 100.0 * rel));
        }
    }
    for i in 3..9 {
        if !c.sigma[i].is_finite() || c.sigma[i] >= GYRO_MISALIGNMENT_SIGMA_LIMIT_RAD {
            w.push(format!(
                "gyro misalignment {} poorly determined: 1σ {:.2} mrad",
                GYRO_PARAM_NAMES[i],
                1e3 * c.sigma[i]
            ));
        }
    }
    let independent = (0..axes.len()).any(|i| {
        (i + 1..axes.len()).any(|j| {
            (j + 1..axes.len()).any(|k| {
                let (a, b, d) = (axes[i], axes[j], axes[k]);
                let cross = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
                (cross[0] * d[0] + cross[1] * d[1] + cross[2] * d[2]).abs() > 0.3
            })
        })
    });
    if !independent {
        w.push(format!(
            "the {} turns do not span three independent rotation axes: the gyroscope's {n_params} parameters are not all determined; turn about x, y and z",
            transitions.len()
        ));
    }
    if let Some(s) = c.units.per_rad_s() {
        for a in 0..3 {
            if (p[a] / s - 1.0).abs() > 0.2 {
                let likely = units_of_scale(p[a]);
                w.push(format!(
                    "gyro {} scale {:.4} is far from the {s:.4} that {} imply: are the gyroscope units right? (the data look like {})",
                    axis[a],
                    p[a],
                    c.units.label(),
                    likely.label()
                ));
                break;
            }
        }
    }
    w
}
