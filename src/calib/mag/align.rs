//! The alignment R of the magnetometer to the accelerometer, from the dip-angle invariance,
//! and the per-pose check of the field.
//!
//! At rest the accelerometer measures the specific force, which points up; the angle between
//! up and the Earth's field is 90° + the inclination, the same in every attitude. With
//! `û_k` the unit up direction of static sample k (body frame) and `m̂_k` its unit corrected
//! field in the magnetometer's frame, R = exp([r]×) and the constant c minimise
//! Σ (û_k · R m̂_k − c)². The Jacobian is analytic: ∂(R m)/∂r = −R [m]× J_r(r), with J_r the
//! right Jacobian of SO(3).

use levenberg_marquardt::LevenbergMarquardt;
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};

use super::{MagCalibration, MagParams, PoseField, StaticPair};
use crate::calib::lm::{Model, Problem};

/// The alignment: the rotation vector r (rad), its 1σ, the constant c = cos(angle between up
/// and the field) and warnings.
#[derive(Debug, Clone, PartialEq)]
pub struct Alignment {
    pub r: [f64; 3],
    pub sigma: [f64; 3],
    pub c: f64,
    pub warnings: Vec<String>,
}

/// Fewest static samples the alignment takes.
pub const MIN_STATICS: usize = 6;

fn skew(v: Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// J_r(r), the right Jacobian of SO(3).
pub fn right_jacobian(r: Vector3<f64>) -> Matrix3<f64> {
    let t = r.norm();
    let k = skew(r);
    if t < 1e-6 {
        return Matrix3::identity() - 0.5 * k + k * k / 6.0;
    }
    Matrix3::identity() - (1.0 - t.cos()) / (t * t) * k + (t - t.sin()) / (t * t * t) * (k * k)
}

pub(super) struct AlignModel {
    pub(super) up: Vec<Vector3<f64>>,
    pub(super) m: Vec<Vector3<f64>>,
}

impl Model for AlignModel {
    fn residuals(&self, x: &[f64]) -> Option<DVector<f64>> {
        let rot = Rotation3::new(Vector3::new(x[0], x[1], x[2]));
        Some(DVector::from_iterator(self.up.len(), self.up.iter().zip(&self.m).map(|(u, m)| u.dot(&(rot * m)) - x[3])))
    }

    fn jacobian(&self, x: &[f64]) -> Option<(DMatrix<f64>, f64)> {
        let r = Vector3::new(x[0], x[1], x[2]);
        let rot = Rotation3::new(r).into_inner();
        let jr = right_jacobian(r);
        let mut j = DMatrix::zeros(self.up.len(), 4);
        let mut cost = 0.0;
        for (i, (u, m)) in self.up.iter().zip(&self.m).enumerate() {
            let res = u.dot(&(rot * m)) - x[3];
            cost += res * res;
            let d = -(u.transpose() * rot * skew(*m) * jr);
            for a in 0..3 {
                j[(i, a)] = d[a];
            }
            j[(i, 3)] = -1.0;
        }
        Some((j, cost))
    }
}

/// Fit R to `statics` with the corrected field of `params` (S used when `soft`).
pub fn fit(statics: &[StaticPair], params: &MagParams, soft: bool) -> Result<Alignment, String> {
    if statics.len() < MIN_STATICS {
        return Err(format!(
            "{} still moments, the alignment needs {MIN_STATICS} in different attitudes",
            statics.len()
        ));
    }
    let s = if soft { params.s_matrix() } else { Matrix3::identity() };
    let mut up = Vec::with_capacity(statics.len());
    let mut m = Vec::with_capacity(statics.len());
    for p in statics {
        let u = Vector3::from(p.up);
        let v = s * (Vector3::from(p.raw) - params.offset());
        if u.norm() == 0.0 || v.norm() == 0.0 {
            continue;
        }
        up.push(u.normalize());
        m.push(v.normalize());
    }
    // The attitudes must differ in more than one axis.
    let spread = DMatrix::from_fn(up.len(), 3, |i, a| up[i][a]);
    let sv = spread.singular_values();
    let mut sv: Vec<f64> = sv.iter().copied().collect();
    sv.sort_by(|a, b| b.total_cmp(a));
    if up.len() < MIN_STATICS || sv.get(1).copied().unwrap_or(0.0) < 0.1 * sv[0] {
        return Err("the still moments are all in about one attitude".into());
    }
    let c0 = up.iter().zip(&m).map(|(u, m)| u.dot(m)).sum::<f64>() / up.len() as f64;
    let model = AlignModel { up, m };
    let n = model.up.len();
    let problem = Problem::new(model, &[0.0, 0.0, 0.0, c0], vec![0, 1, 2, 3], None);
    let (problem, report) = LevenbergMarquardt::new().with_patience(200).minimize(problem);
    if !report.termination.was_successful() {
        return Err(crate::calib::lm::describe_termination(&report.termination));
    }
    let x = problem.full();
    let (jac, cost) = problem.full_jacobian().ok_or("the Jacobian is not finite")?;
    let dof = n.saturating_sub(4);
    let rv = if dof > 0 { cost / dof as f64 } else { f64::NAN };
    let (sigma, _, _) = crate::calib::fit::uncertainty::<4>(&jac, &[0, 1, 2, 3], rv);
    let mut warnings = Vec::new();
    if n < 12 {
        warnings.push(format!("the magnetometer's alignment rests on {n} still moments: its σ is rough"));
    }
    Ok(Alignment { r: [x[0], x[1], x[2]], sigma: [sigma[0], sigma[1], sigma[2]], c: x[3], warnings })
}

/// Inclination, degrees (positive: the field below the horizon), of a field `m` with `up`.
pub fn inclination_deg(up: [f64; 3], m: [f64; 3]) -> f64 {
    let u = Vector3::from(up);
    let v = Vector3::from(m);
    if u.norm() == 0.0 || v.norm() == 0.0 {
        return f64::NAN;
    }
    (-u.normalize().dot(&v.normalize())).clamp(-1.0, 1.0).asin().to_degrees()
}

fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) })
}

/// Limits of a pose's field against the session and the expected field.
pub const POSE_MAGNITUDE_LIMIT: f64 = 0.05;
pub const POSE_DIP_LIMIT_DEG: f64 = 3.0;

/// Each static pose's |m| and dip against the session's median and the expected field; a
/// pose more than 5 % or 3° off is named, and so is a session whose inclination is 3° off the
/// expected one. Fills `cal.poses` and the measured inclination. A pose's |m| is compared with
/// F as measured (`‖R S (raw − b)‖` in µT by the input's unit), not as scaled to F by `k`,
/// which would make every pose agree with F by construction.
pub fn judge_poses(cal: &mut MagCalibration, statics: &[StaticPair]) {
    let unit_ut = cal.units.to_ut();
    let mut poses: Vec<(PoseField, Option<f64>)> = statics
        .iter()
        .map(|p| {
            let m = cal.calibrate(p.raw);
            let magnitude = crate::calib::model::norm3(m);
            let pose = PoseField {
                t_start: p.t_start,
                t_end: p.t_end,
                magnitude,
                magnitude_raw: crate::calib::model::norm3(p.raw),
                // Without R the magnetometer's own axes stand in for the body's.
                inclination_deg: inclination_deg(p.up, m),
                disturbed: None,
            };
            (pose, unit_ut.map(|u| magnitude / cal.k * u))
        })
        .collect();
    let med_m = median(&mut poses.iter().map(|p| p.0.magnitude).collect::<Vec<_>>());
    let mut dips: Vec<f64> = poses.iter().map(|p| p.0.inclination_deg).filter(|d| d.is_finite()).collect();
    let med_d = median(&mut dips);
    cal.field.inclination_deg = med_d;
    let expected_f = cal.field.expected_ut;
    let expected_i = cal.field.expected_inclination_deg;
    // A pose is named only beyond what the fit itself leaves: 3 × its RMS (a relative error ε
    // of the field tilts its direction by up to ε rad), so that a hard-iron-only fit, whose
    // uncorrected soft iron spreads |m| by several per cent, accuses no pose of steel.
    let slack = 3.0 * cal.rms_percent / 100.0;
    let (limit_m, limit_d) = (POSE_MAGNITUDE_LIMIT.max(slack), POSE_DIP_LIMIT_DEG.max(slack.to_degrees()));
    if limit_m > POSE_MAGNITUDE_LIMIT {
        cal.notices.push(format!(
            "magnetometer: still poses named only beyond {:.1} % of |m| and {:.1}° of dip (3 × the fit's {:.2} % RMS{})",
            limit_m * 100.0,
            limit_d,
            cal.rms_percent,
            if cal.soft_iron { "" } else { ", soft iron not corrected" }
        ));
    }
    // When every pose reads the same distance off the expected field, that is the sensor's
    // own scale (or steel near the whole session), said once for the session: a pose is
    // named against the expected field only when the session agrees with it.
    let med_ut = median(&mut poses.iter().filter_map(|p| p.1).collect::<Vec<_>>());
    let session_off = match (expected_f, med_ut) {
        (Some(f), Some(m)) if (m / f - 1.0).abs() > POSE_MAGNITUDE_LIMIT => Some((f, m)),
        _ => None,
    };
    for (i, (p, physical_ut)) in poses.iter_mut().enumerate() {
        let mut said = Vec::new();
        if let Some(med) = med_m {
            let off = p.magnitude / med - 1.0;
            if off.abs() > limit_m {
                said.push(format!(
                    "field {:.0} % {} than the session's median",
                    off.abs() * 100.0,
                    if off > 0.0 { "higher" } else { "lower" }
                ));
            }
        }
        if let (Some(f), Some(ut), None) = (expected_f, *physical_ut, session_off) {
            let off = ut / f - 1.0;
            if off.abs() > limit_m && said.is_empty() {
                said.push(format!(
                    "field {:.0} % {} than expected ({ut:.1} µT against {f:.1} µT)",
                    off.abs() * 100.0,
                    if off > 0.0 { "higher" } else { "lower" }
                ));
            }
        }
        if p.inclination_deg.is_finite() {
            if let Some(med) = med_d
                && (p.inclination_deg - med).abs() > limit_d
            {
                said.push(format!("dip {:.1}° off the session's median", p.inclination_deg - med));
            } else if let Some(e) = expected_i
                && (p.inclination_deg - e).abs() > limit_d
            {
                said.push(format!("dip {:.1}° off the expected inclination", p.inclination_deg - e));
            }
        }
        if !said.is_empty() {
            p.disturbed = Some(format!("pose {}: {} — near steel or a magnet?", i + 1, said.join(", ")));
        }
    }
    cal.warnings.extend(poses.iter().filter_map(|p| p.0.disturbed.clone()));
    if let Some((f, m)) = session_off {
        cal.warnings.push(format!(
            "the still poses read {m:.1} µT in the input's unit, {:.0} % {} than the expected {f:.1} µT: the sensor's own scale, or steel near the whole session (the calibrated field is scaled to the expected)",
            (m / f - 1.0).abs() * 100.0,
            if m > f { "higher" } else { "lower" }
        ));
    }
    if let (Some(m), Some(e)) = (med_d, expected_i)
        && (m - e).abs() > POSE_DIP_LIMIT_DEG
    {
        cal.warnings.push(format!(
            "the measured inclination ({m:.2}°) is {:.1}° off the expected ({e:.2}°): the place or date given, a local anomaly, or {}",
            m - e,
            if cal.aligned { "steel near the whole session" } else { "the magnetometer's axes not aligned to the accelerometer's (R not estimated)" }
        ));
    }
    cal.poses = poses.into_iter().map(|p| p.0).collect();
}
