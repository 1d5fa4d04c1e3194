//! Coverage of the sphere of directions: MotionCal's four metrics and the thinning.
//!
//! MotionCal (Paul Stoffregen's, from Freescale's fusion library) divides the sphere into 100
//! regions of equal area: a polar cap of one region above 78.52° latitude, a temperate zone of
//! 15 down to 42.84°, a tropical zone of 34 down to the equator, and the same mirrored south.
//! On the calibrated points (here `S (x − b)`, the points about the fitted centre):
//! - **gaps**: Σ over the 100 regions of 1 for an empty region, 0.2 for one point, 0.01 for
//!   two — in % since there are 100. It is taken of the directions about the sphere's centre
//!   (before S), so that one figure both decides whether soft iron can be claimed and is
//!   reported, whichever way that goes;
//! - **variance**: the standard deviation of ‖m‖ over its mean, %;
//! - **wobble**: the distance of the mean of the regions' centroids, each less its ideal
//!   point on the sphere, from the centre, over the radius, % (a lopsided coverage or a wrong
//!   centre shows as wobble);
//! - **fit error**: the RMS of the residual ‖S (x − b)‖ − radius over the radius, %
//!   (MotionCal's is √(mean (‖m‖² − B²)²) / 2B², the same to first order).

use serde::{Deserialize, Serialize};

/// At most this many points per thinning cell.
pub const CELL_CAP: usize = 10;
/// Thinning cells: bands of equal height in z (equal area) × sectors of longitude.
pub const THIN_BANDS: usize = 25;
pub const THIN_SECTORS: usize = 40;

/// Gaps below this are a full pass, %.
pub const GAPS_FULL: f64 = 15.0;
/// Gaps above this leave hard iron only, %.
pub const GAPS_HARD_IRON_ONLY: f64 = 35.0;
/// The fit error must be below this, %.
pub const FIT_ERROR_LIMIT: f64 = 5.0;
/// MotionCal's gate on the variance (the spread of |m| about its mean), %.
pub const VARIANCE_GATE: f64 = 4.5;
/// MotionCal's gate on the wobble (the regions' means off a centred sphere), %.
pub const WOBBLE_GATE: f64 = 4.0;

/// MotionCal's coverage metrics, all in %.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Coverage {
    pub gaps: f64,
    pub variance: f64,
    pub wobble: f64,
    pub fit_error: f64,
}

/// MotionCal's region (0–99) of a direction.
pub fn region(v: [f64; 3]) -> usize {
    let [x, y, z] = v;
    let longitude = y.atan2(x) + std::f64::consts::PI;
    let latitude = std::f64::consts::FRAC_PI_2 - (x * x + y * y).sqrt().atan2(z);
    let band = |n: f64, max: usize| ((longitude * n / std::f64::consts::TAU).floor().max(0.0) as usize).min(max);
    if latitude > 1.37046 {
        0
    } else if latitude < -1.37046 {
        99
    } else if latitude > 0.74776 {
        1 + band(15.0, 14)
    } else if latitude < -0.74776 {
        84 + band(15.0, 14)
    } else if latitude >= 0.0 {
        16 + band(34.0, 33)
    } else {
        50 + band(34.0, 33)
    }
}

/// The ideal point (unit vector) of each region: its centre, as MotionCal places it.
pub fn ideal(r: usize) -> [f64; 3] {
    let at = |lon: f64, lat: f64| [-lon.cos() * lat.cos(), -lon.sin() * lat.cos(), lat.sin()];
    let step = |n: f64, i: usize| (i as f64 + 0.5) * std::f64::consts::TAU / n;
    match r {
        0 => [0.0, 0.0, 1.0],
        1..=15 => at(step(15.0, r - 1), 1.05911),
        16..=49 => at(step(34.0, r - 16), 0.37388),
        50..=83 => at(step(34.0, r - 50), -0.37388),
        84..=98 => at(step(15.0, r - 84), -1.05911),
        _ => [0.0, 0.0, -1.0],
    }
}

/// Points per region.
pub fn histogram(points: &[[f64; 3]]) -> [usize; 100] {
    let mut h = [0usize; 100];
    for p in points {
        h[region(*p)] += 1;
    }
    h
}

/// MotionCal's gaps, %, of a histogram.
pub fn gaps_of(h: &[usize; 100]) -> f64 {
    h.iter()
        .map(|&n| match n {
            0 => 1.0,
            1 => 0.2,
            2 => 0.01,
            _ => 0.0,
        })
        .sum()
}

impl Coverage {
    /// The metrics of calibrated points `m` (about the centre), with the `gaps` of the
    /// directions turned through (see [`super::calibrate`]), the fitted `radius` and the fit's
    /// residuals. One pass: each point's region once.
    pub fn of(m: &[[f64; 3]], gaps: f64, radius: f64, residuals: &[f64]) -> Coverage {
        let mut count = [0usize; 100];
        let mut sums = [[0.0f64; 3]; 100];
        let mut mags = Vec::with_capacity(m.len());
        for p in m {
            let r = region(*p);
            count[r] += 1;
            for a in 0..3 {
                sums[r][a] += p[a];
            }
            mags.push(crate::calib::model::norm3(*p));
        }
        let n = mags.len().max(1) as f64;
        let mean = mags.iter().sum::<f64>() / n;
        let var = mags.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
        let variance = var.sqrt() / mean * 100.0;
        let mut off = [0.0f64; 3];
        let mut filled = 0usize;
        for r in (0..100).filter(|&r| count[r] > 0) {
            let id = ideal(r);
            for a in 0..3 {
                off[a] += sums[r][a] / count[r] as f64 - id[a] * mean;
            }
            filled += 1;
        }
        let wobble =
            if filled == 0 { 100.0 } else { crate::calib::model::norm3(off.map(|v| v / filled as f64)) / mean * 100.0 };
        let fit_error = crate::calib::fit::rms(residuals) / radius * 100.0;
        Coverage { gaps, variance, wobble, fit_error }
    }
}

/// The thinning cell (0 .. THIN_BANDS × THIN_SECTORS) of a direction about the centre.
fn thin_cell(v: [f64; 3]) -> usize {
    let n = crate::calib::model::norm3(v);
    if n == 0.0 {
        return 0;
    }
    let z = (v[2] / n).clamp(-1.0, 1.0);
    let band = (((z + 1.0) / 2.0 * THIN_BANDS as f64) as usize).min(THIN_BANDS - 1);
    let lon = v[1].atan2(v[0]) + std::f64::consts::PI;
    let sector = ((lon / std::f64::consts::TAU * THIN_SECTORS as f64) as usize).min(THIN_SECTORS - 1);
    band * THIN_SECTORS + sector
}

/// The points to fit: every point of a cell that holds at most `cap`, else `cap` of them
/// evenly spread in time (the cells are directions about the linear sphere's centre).
/// Deterministic; the order of `points` is kept.
pub fn thin(points: &[[f64; 3]], cap: usize) -> Vec<[f64; 3]> {
    thin_indices(points, cap).into_iter().map(|i| points[i]).collect()
}

/// The indices of the points [`thin`] keeps, in order.
pub fn thin_indices(points: &[[f64; 3]], cap: usize) -> Vec<usize> {
    let Some((c, _)) = super::fit::linear_sphere(points) else {
        return (0..points.len()).collect();
    };
    let cells: Vec<u16> = points.iter().map(|p| thin_cell([p[0] - c[0], p[1] - c[1], p[2] - c[2]]) as u16).collect();
    let mut count = vec![0usize; THIN_BANDS * THIN_SECTORS];
    for &k in &cells {
        count[k as usize] += 1;
    }
    if count.iter().all(|&n| n <= cap) {
        return (0..points.len()).collect();
    }
    // The j-th point of a cell of n is kept when it starts a new stride of n / cap.
    let mut seen = vec![0usize; count.len()];
    let mut out = Vec::with_capacity(count.iter().map(|&n| n.min(cap)).sum());
    for (i, &k) in cells.iter().enumerate() {
        let k = k as usize;
        let (j, n) = (seen[k], count[k]);
        seen[k] += 1;
        if n <= cap || (j * cap) / n != ((j + 1) * cap) / n {
            out.push(i);
        }
    }
    out
}

/// What is still missing, in words a user turns the IMU by ("turn it upside down: the lower
/// cap is empty").
pub fn missing_words(m: &[[f64; 3]]) -> String {
    let h = histogram(m);
    let empty =
        |rs: std::ops::RangeInclusive<usize>| rs.clone().filter(|&r| h[r] == 0).count() as f64 / rs.count() as f64;
    let mut said = Vec::new();
    if h[99] == 0 && empty(84..=98) > 0.5 {
        said.push("the lower cap (−z) is empty: turn it upside down".to_string());
    }
    if h[0] == 0 && empty(1..=15) > 0.5 {
        said.push("the upper cap (+z) is empty: point its z axis along the field".to_string());
    }
    // Longitude sectors of the tropics.
    let mut worst: Option<(usize, f64)> = None;
    for q in 0..4 {
        let rs: Vec<usize> = (0..34).filter(|i| i * 4 / 34 == q).flat_map(|i| [16 + i, 50 + i]).collect();
        let e = rs.iter().filter(|&&r| h[r] == 0).count() as f64 / rs.len() as f64;
        if e > 0.5 && worst.is_none_or(|(_, w)| e > w) {
            worst = Some((q, e));
        }
    }
    if let Some((q, _)) = worst {
        // Region longitude 0 is the −x direction (MotionCal adds π): quarters −x→−y→+x→+y.
        let dir = ["−x", "−y", "+x", "+y"][q];
        said.push(format!("the side towards {dir} is thin: turn it about z so that {dir} faces the field"));
    }
    if said.is_empty() {
        let n = h.iter().filter(|&&n| n == 0).count();
        format!("{n} of 100 regions are empty: keep turning through the directions not yet seen")
    } else {
        said.join("; ")
    }
}
