//! Conformity to a device's specification (ILAC-G8:09/2019): each parameter's deviation
//! from its nominal value against the specification's limit, taking its expanded
//! uncertainty U into account by a decision rule.
//!
//! - **guarded** (the default): accepted only where the whole interval |x| ± U lies within
//!   the limit — *pass* when |x| + U ≤ L, *fail* when |x| − U > L, *conditional* when the
//!   interval straddles the limit (conformity cannot be stated either way). The lab carries
//!   no risk of passing a device that does not conform.
//! - **simple** acceptance (shared risk): *pass* when |x| ≤ L, else *fail*; an interval that
//!   straddles the limit is noted beside the verdict, but does not change it.
//!
//! Deviations: a scale factor's from its nominal value (1 for m/s²; 1 and 180/π for a
//! gyroscope in rad/s and °/s), in ppm; a misalignment's from 0, in mrad; a bias's from 0,
//! in mg (accelerometer) or °/s (gyroscope). Raw counts have no nominal sensitivity or zero:
//! their scales and biases are not judged, and the verdict says why.

use serde::{Deserialize, Serialize};

/// How a measured value and its U decide conformity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DecisionRule {
    /// Guarded by U (guard band w = U): conditional where the interval straddles the limit.
    #[default]
    Guarded,
    /// Simple acceptance: the value alone decides; the risk is shared.
    Simple,
}

impl DecisionRule {
    /// The rule in words, as the certificate and the table state it.
    pub fn describe(self) -> &'static str {
        match self {
            DecisionRule::Guarded => {
                "guarded acceptance (ILAC-G8, guard band w = U): pass when |x| + U ≤ limit, fail when |x| − U > limit, conditional otherwise"
            }
            DecisionRule::Simple => {
                "simple acceptance (ILAC-G8, shared risk): pass when |x| ≤ limit, else fail; an interval ± U that straddles the limit is noted"
            }
        }
    }
}

/// A verdict on one parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    Pass,
    Conditional,
    Fail,
    /// The specification gives no limit, or the parameter cannot be judged (see `note`).
    NotJudged,
}

impl Verdict {
    pub fn word(self) -> &'static str {
        match self {
            Verdict::Pass => "pass",
            Verdict::Conditional => "conditional",
            Verdict::Fail => "fail",
            Verdict::NotJudged => "not judged",
        }
    }
}

/// One parameter judged: its deviation and U in the limit's unit, the limit, the verdict.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Judgement {
    pub triad: String,
    pub param: String,
    #[serde(with = "super::model::nan_as_null")]
    pub deviation: f64,
    #[serde(rename = "U", with = "super::model::nan_as_null")]
    pub expanded: f64,
    #[serde(with = "super::model::nan_as_null")]
    pub limit: f64,
    pub unit: String,
    pub verdict: Verdict,
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub note: String,
}

/// A result judged against a specification, as the result file keeps it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Conformity {
    /// The model the specification is for, and its file.
    pub model: String,
    pub spec_file: String,
    pub decision_rule: DecisionRule,
    /// The rule in words (as the certificate states it).
    pub rule: String,
    pub judgements: Vec<Judgement>,
}

impl Conformity {
    pub fn count(&self, v: Verdict) -> usize {
        self.judgements.iter().filter(|j| j.verdict == v).count()
    }

    /// The parameters the specification has a limit for that could not be judged (raw
    /// counts): a "conforms" covers the others only, and says so.
    pub fn unjudged(&self) -> usize {
        self.judgements.iter().filter(|j| j.verdict == Verdict::NotJudged && j.limit.is_finite()).count()
    }
}

/// Judge |deviation| (± U) against `limit` by `rule`. A U that is not known (a held
/// parameter) cannot support a guarded pass: the verdict is then conditional unless the
/// value alone fails.
pub fn judge(deviation: f64, expanded: f64, limit: f64, rule: DecisionRule) -> (Verdict, String) {
    if !deviation.is_finite() || !limit.is_finite() {
        return (Verdict::NotJudged, "no value or no limit".into());
    }
    let x = deviation.abs();
    let u = if expanded.is_finite() { expanded } else { f64::INFINITY };
    let straddles = x + u > limit && x - u <= limit;
    match rule {
        DecisionRule::Guarded if x - u > limit || (!expanded.is_finite() && x > limit) => {
            (Verdict::Fail, String::new())
        }
        DecisionRule::Guarded if x + u <= limit => (Verdict::Pass, String::new()),
        DecisionRule::Guarded => (
            Verdict::Conditional,
            if expanded.is_finite() {
                "the interval ± U straddles the limit".into()
            } else {
                "no U (the parameter was held): conformity cannot be shown".into()
            },
        ),
        DecisionRule::Simple => {
            let note = if straddles { "within U of the limit".to_string() } else { String::new() };
            (if x <= limit { Verdict::Pass } else { Verdict::Fail }, note)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn guarded_and_simple_acceptance() {
        let g = DecisionRule::Guarded;
        assert_eq!(judge(3.0, 1.0, 5.0, g).0, Verdict::Pass);
        assert_eq!(judge(-4.5, 1.0, 5.0, g).0, Verdict::Conditional);
        assert_eq!(judge(5.5, 1.0, 5.0, g).0, Verdict::Conditional);
        assert_eq!(judge(6.5, 1.0, 5.0, g).0, Verdict::Fail);
        assert_eq!(judge(3.0, f64::NAN, 5.0, g).0, Verdict::Conditional);
        assert_eq!(judge(6.0, f64::NAN, 5.0, g).0, Verdict::Fail);
        let s = DecisionRule::Simple;
        assert_eq!(judge(4.5, 1.0, 5.0, s), (Verdict::Pass, "within U of the limit".into()));
        assert_eq!(judge(5.5, 1.0, 5.0, s).0, Verdict::Fail);
        assert_eq!(judge(3.0, 1.0, 5.0, s), (Verdict::Pass, String::new()));
        assert_eq!(judge(1.0, 1.0, f64::NAN, s).0, Verdict::NotJudged);
    }
}
