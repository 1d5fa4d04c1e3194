//! A device model's specification (a TOML file) and a result judged against it.
//!
//! ```toml
//! model = "MTi-300"
//! decision_rule = "guarded"        # or "simple" (see calib::conformity); default guarded
//!
//! [accelerometer]
//! bias_mg = 5.0                    # |b| ≤ 5 mg
//! scale_ppm = 3000                 # |s − 1| ≤ 3000 ppm
//! misalignment_mrad = 2.0          # |a| ≤ 2 mrad
//!
//! [gyroscope]
//! bias_dps = 0.2                   # |b| ≤ 0.2 °/s
//! scale_ppm = 5000
//! misalignment_mrad = 3.0
//!
//! [noise]                          # judged by `plumb noise --spec`
//! accelerometer_ug_per_sqrt_hz = 150
//! gyroscope_dps_per_sqrt_hz = 0.01
//! ```
//! Every limit is optional; a parameter without one is not judged.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::result_file::{ResultFile, Uncertainty};
use crate::calib::conformity::{Conformity, DecisionRule, Judgement, Verdict, judge};
use crate::calib::gravity::STANDARD_GRAVITY_MPS2;
use crate::calib::recording::{GyroUnits, Units};

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    pub model: String,
    #[serde(default)]
    pub decision_rule: DecisionRule,
    #[serde(default)]
    pub accelerometer: Option<AccSpec>,
    #[serde(default)]
    pub gyroscope: Option<GyroSpec>,
    #[serde(default)]
    pub noise: Option<NoiseSpec>,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AccSpec {
    pub bias_mg: Option<f64>,
    pub scale_ppm: Option<f64>,
    pub misalignment_mrad: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GyroSpec {
    pub bias_dps: Option<f64>,
    pub scale_ppm: Option<f64>,
    pub misalignment_mrad: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseSpec {
    pub accelerometer_ug_per_sqrt_hz: Option<f64>,
    pub gyroscope_dps_per_sqrt_hz: Option<f64>,
}

/// A TOML settings file (`what` names it in the messages) read into `T`; an error names the
/// file, line and column (a typo in a key is refused where the type denies unknown fields).
pub fn read_toml<T: serde::de::DeserializeOwned>(path: &Path, what: &str) -> Result<T, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: cannot read {what}: {e}", path.display()))?;
    toml::from_str(&text).map_err(|e| {
        let at = e
            .span()
            .map(|s| {
                let start = s.start.min(text.len());
                let line = text[..start].matches('\n').count() + 1;
                let column = start - text[..start].rfind('\n').map_or(0, |i| i + 1) + 1;
                format!(":{line}:{column}")
            })
            .unwrap_or_default();
        format!("{}{at}: {}", path.display(), e.message())
    })
}

impl Spec {
    /// Read a specification; the error names the file, line and column.
    pub fn read(path: &Path) -> Result<Spec, String> {
        let spec: Spec = read_toml(path, "the specification")?;
        let limits = [
            spec.accelerometer.as_ref().map(|a| [a.bias_mg, a.scale_ppm, a.misalignment_mrad]),
            spec.gyroscope.as_ref().map(|g| [g.bias_dps, g.scale_ppm, g.misalignment_mrad]),
            spec.noise.as_ref().map(|n| [n.accelerometer_ug_per_sqrt_hz, n.gyroscope_dps_per_sqrt_hz, None]),
        ];
        if limits.iter().flatten().flatten().flatten().any(|l| !(l.is_finite() && *l > 0.0)) {
            return Err(format!("{}: every limit must be a positive number", path.display()));
        }
        Ok(spec)
    }

    /// Judge a result's parameters (its triads that the specification has limits for).
    pub fn judge(&self, r: &ResultFile, spec_file: &str) -> Conformity {
        let rule = self.decision_rule;
        let mut out = Vec::new();
        let u_of = |u: Option<&Uncertainty>, name: &str| u.and_then(|u| u.get(name)).map_or(f64::NAN, |p| p.expanded);
        if let Some(a) = &self.accelerometer {
            let acc = &r.accelerometer;
            let (p, u) = (acc.params.to_array(), acc.uncertainty.as_ref());
            let raw = acc.input_units == Units::Raw;
            let names = crate::calib::model::PARAM_NAMES;
            for (i, name) in names.iter().enumerate() {
                let (dev, big_u, limit, unit, not) = match i {
                    0..=2 => ((p[i] - 1.0) * 1e6, u_of(u, name) * 1e6, a.scale_ppm, "ppm", raw),
                    3..=5 => (p[i] * 1e3, u_of(u, name) * 1e3, a.misalignment_mrad, "mrad", false),
                    _ => {
                        let k = 1e3 / STANDARD_GRAVITY_MPS2;
                        (p[i] * k, u_of(u, name) * k, a.bias_mg, "mg", raw)
                    }
                };
                out.push(one("accelerometer", name, dev, big_u, limit, unit, rule, not.then_some(RAW_WHY)));
            }
        }
        if let (Some(gs), Some(g)) = (&self.gyroscope, &r.gyroscope) {
            let (p, u) = (g.params.to_array(), g.uncertainty.as_ref());
            let nominal = g.input_units.per_rad_s();
            let to_dps = match g.input_units {
                GyroUnits::Rad => Some(180.0 / std::f64::consts::PI),
                GyroUnits::Deg => Some(1.0),
                GyroUnits::Raw => None,
            };
            for (i, name) in crate::calib::gyro::GYRO_PARAM_NAMES.iter().enumerate() {
                let (dev, big_u, limit, unit, why) = match i {
                    0..=2 => match nominal {
                        Some(n) => ((p[i] / n - 1.0) * 1e6, u_of(u, name) / n * 1e6, gs.scale_ppm, "ppm", None),
                        None => (f64::NAN, f64::NAN, gs.scale_ppm, "ppm", Some(RAW_WHY)),
                    },
                    3..=8 => (p[i] * 1e3, u_of(u, name) * 1e3, gs.misalignment_mrad, "mrad", None),
                    _ => match to_dps {
                        Some(k) => (p[i] * k, u_of(u, name) * k, gs.bias_dps, "°/s", None),
                        None => (f64::NAN, f64::NAN, gs.bias_dps, "°/s", Some(RAW_WHY)),
                    },
                };
                out.push(one("gyroscope", name, dev, big_u, limit, unit, rule, why));
            }
        }
        Conformity {
            model: self.model.clone(),
            spec_file: spec_file.into(),
            decision_rule: rule,
            rule: rule.describe().into(),
            judgements: out,
        }
    }
}

/// Judge a result against a specification, into the file (with a warning when the
/// specification is for another model than the result's device).
pub fn judge_into(file: &mut ResultFile, spec: &Spec, path: &Path) {
    let c = spec.judge(file, &path.display().to_string());
    let device = file.metadata.device.trim();
    if !device.is_empty() && !device.eq_ignore_ascii_case(spec.model.trim()) {
        file.warnings.push(format!(
            "the specification {} is for the model '{}', the device is '{device}'",
            path.display(),
            spec.model
        ));
    }
    file.conformity = Some(c);
}

impl Spec {
    /// Judge a noise analysis's white-noise densities N (per axis, its U the half-width of
    /// its interval of about 95 %) against the `[noise]` limits: µg/√Hz for the
    /// accelerometer, (°/s)/√Hz for the gyroscope.
    pub fn judge_noise(&self, report: &crate::calib::noise::NoiseReport, spec_file: &str) -> Conformity {
        let rule = self.decision_rule;
        let mut out = Vec::new();
        let limits = self.noise.clone().unwrap_or_default();
        for sensor in &report.sensors {
            let (limit, unit, k) = match (sensor.is_gyro(), sensor.units.as_str()) {
                (false, "m/s²") => (limits.accelerometer_ug_per_sqrt_hz, "µg/√Hz", Some(1e6 / STANDARD_GRAVITY_MPS2)),
                (true, "rad/s") => (limits.gyroscope_dps_per_sqrt_hz, "(°/s)/√Hz", Some(180.0 / std::f64::consts::PI)),
                (g, _) => {
                    (if g { limits.gyroscope_dps_per_sqrt_hz } else { limits.accelerometer_ug_per_sqrt_hz }, "", None)
                }
            };
            for (axis, a) in ["x", "y", "z"].iter().zip(&sensor.axes) {
                let triad = if sensor.is_gyro() { "gyroscope" } else { "accelerometer" };
                let param = format!("N_{axis}");
                let Some(k) = k else {
                    out.push(one(triad, &param, f64::NAN, f64::NAN, limit, unit, rule, Some("not in SI units")));
                    continue;
                };
                let (n, u) = match (a.n, a.n_interval) {
                    (Some(n), Some([lo, hi])) => (n * k, (hi - n).max(n - lo) * k),
                    (Some(n), None) => (n * k, f64::NAN),
                    (None, _) => {
                        out.push(one(triad, &param, f64::NAN, f64::NAN, limit, unit, rule, Some("N not seen")));
                        continue;
                    }
                };
                out.push(one(triad, &param, n, u, limit, unit, rule, None));
            }
        }
        Conformity {
            model: self.model.clone(),
            spec_file: spec_file.into(),
            decision_rule: rule,
            rule: rule.describe().into(),
            judgements: out,
        }
    }
}

const RAW_WHY: &str = "raw counts: no nominal sensitivity or zero to judge against";

#[allow(clippy::too_many_arguments)]
fn one(
    triad: &str,
    param: &str,
    deviation: f64,
    expanded: f64,
    limit: Option<f64>,
    unit: &str,
    rule: DecisionRule,
    not_judged: Option<&str>,
) -> Judgement {
    // A parameter that cannot be judged shows no figure: a raw count's "deviation" from a
    // nominal it does not have would be a number wrong without a word.
    let (deviation, expanded) = if not_judged.is_some() { (f64::NAN, f64::NAN) } else { (deviation, expanded) };
    let (verdict, note) = match (limit, not_judged) {
        (None, _) => (Verdict::NotJudged, "no limit in the specification".to_string()),
        (Some(_), Some(why)) => (Verdict::NotJudged, why.to_string()),
        (Some(l), None) => judge(deviation, expanded, l, rule),
    };
    Judgement {
        triad: triad.into(),
        param: param.into(),
        deviation,
        expanded,
        limit: limit.unwrap_or(f64::NAN),
        unit: unit.into(),
        verdict,
        note,
    }
}

/// The verdicts as a table, and a line that sums them up.
pub fn conformity_table(c: &Conformity) -> String {
    use std::fmt::Write as _;
    let mut s = format!("\nConformity to {} ({})\nDecision rule: {}\n", c.model, c.spec_file, c.rule);
    let _ =
        writeln!(s, "{:<14} {:<6} {:>14} {:>12} {:>10}  {:<5} verdict", "triad", "param", "x", "U", "limit", "unit");
    let cell = |v: f64| if v.is_finite() { format!("{v:.4}") } else { "—".into() };
    for j in c.judgements.iter().filter(|j| j.limit.is_finite()) {
        let note = if j.note.is_empty() { String::new() } else { format!(" ({})", j.note) };
        let _ = writeln!(
            s,
            "{:<14} {:<6} {:>14} {:>12} {:>10}  {:<5} {}{note}",
            j.triad,
            j.param,
            cell(j.deviation),
            cell(j.expanded),
            cell(j.limit),
            j.unit,
            j.verdict.word()
        );
    }
    let (pass, cond, fail) = (c.count(Verdict::Pass), c.count(Verdict::Conditional), c.count(Verdict::Fail));
    // Those with a limit that could not be judged are said: "conforms" covers the others only.
    let unjudged = c.unjudged();
    let unjudged = if unjudged > 0 { format!(", {unjudged} with a limit not judged") } else { String::new() };
    let _ = writeln!(s, "{pass} pass, {cond} conditional, {fail} fail{unjudged}{}", summary(c));
    s
}

fn summary(c: &Conformity) -> &'static str {
    match (c.count(Verdict::Fail), c.count(Verdict::Conditional)) {
        (0, 0) => ": conforms",
        (0, _) => ": conformity cannot be stated for the conditional ones (their interval ± U straddles the limit)",
        _ => ": does not conform",
    }
}
