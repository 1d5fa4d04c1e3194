//! Comparing calibration sessions (the paper's Tables 1 and 2): per group and parameter
//! n, mean, standard deviation (n − 1) and repeatability (95 %) = t(0.975, n − 1) · s;
//! between two groups a two-sided F-test of equal variances (F = s₁²/s₂², df n₁ − 1 and
//! n₂ − 1) and a two-sided two-sample t-test of equal means (pooled variance by default,
//! Welch on request); a one-way ANOVA on the means for more than two groups.
//! Distributions come from `statrs`. Degenerate cases are reported, never a NaN.

use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, FisherSnedecor, StudentsT};

/// Summary of one group for one parameter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub n: usize,
    pub mean: f64,
    /// Standard deviation with n − 1.
    pub sd: f64,
    /// t(0.975, n − 1) · sd.
    pub repeatability: f64,
}

/// Why a statistic cannot be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StatsError {
    #[error("a group needs at least 2 sessions, this one has {0}")]
    TooFew(usize),
    #[error("a value is not a finite number")]
    NonFinite,
}

/// n, mean, sd and repeatability of a sample.
pub fn summarise(values: &[f64]) -> Result<Summary, StatsError> {
    let n = values.len();
    if n < 2 {
        return Err(StatsError::TooFew(n));
    }
    if values.iter().any(|v| !v.is_finite()) {
        return Err(StatsError::NonFinite);
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    let sd = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    Ok(Summary { n, mean, sd, repeatability: t_quantile(0.975, (n - 1) as f64) * sd })
}

/// The `p` quantile of Student's t with `df` degrees of freedom.
pub fn t_quantile(p: f64, df: f64) -> f64 {
    StudentsT::new(0.0, 1.0, df).map(|t| t.inverse_cdf(p)).unwrap_or(f64::NAN)
}

/// A test result, or why there is none.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TestResult {
    /// The statistic (F or t); `None` when not computable.
    pub statistic: Option<f64>,
    /// Degrees of freedom (F: both; t: the first).
    pub df: (f64, f64),
    /// Two-sided p-value; `None` when not computable.
    pub p: Option<f64>,
    /// Why a value is a limit or missing.
    pub note: Option<String>,
}

impl TestResult {
    fn value(statistic: f64, df: (f64, f64), p: f64) -> Self {
        Self { statistic: Some(statistic), df, p: Some(p.clamp(0.0, 1.0)), note: None }
    }

    fn none(df: (f64, f64), note: &str) -> Self {
        Self { statistic: None, df, p: None, note: Some(note.into()) }
    }

    /// Whether the null hypothesis is rejected at `alpha`.
    pub fn significant(&self, alpha: f64) -> bool {
        self.p.is_some_and(|p| p < alpha)
    }
}

/// Two-sided F-test of equal variances.
pub fn f_test(a: &Summary, b: &Summary) -> TestResult {
    let df = ((a.n - 1) as f64, (b.n - 1) as f64);
    let (va, vb) = (a.sd * a.sd, b.sd * b.sd);
    if va == 0.0 && vb == 0.0 {
        return TestResult::none(df, "both groups show no variation: the test is not computable");
    }
    if va == 0.0 || vb == 0.0 {
        let mut r = TestResult::value(if vb == 0.0 { f64::INFINITY } else { 0.0 }, df, 0.0);
        r.statistic = None;
        r.note = Some("one group shows no variation: F is at its limit (0 or ∞), p → 0".into());
        return r;
    }
    let f = va / vb;
    let Ok(dist) = FisherSnedecor::new(df.0, df.1) else {
        return TestResult::none(df, "invalid degrees of freedom");
    };
    let c = dist.cdf(f);
    TestResult::value(f, df, 2.0 * c.min(1.0 - c))
}

/// Two-sided two-sample t-test of equal means: pooled variance, or Welch's.
pub fn t_test(a: &Summary, b: &Summary, welch: bool) -> TestResult {
    let (va, vb) = (a.sd * a.sd / a.n as f64, b.sd * b.sd / b.n as f64);
    let (se, df) = if welch {
        let se2 = va + vb;
        let df = se2 * se2 / (va * va / (a.n - 1) as f64 + vb * vb / (b.n - 1) as f64);
        (se2.sqrt(), df)
    } else {
        let df = (a.n + b.n - 2) as f64;
        let sp2 = ((a.n - 1) as f64 * a.sd * a.sd + (b.n - 1) as f64 * b.sd * b.sd) / df;
        ((sp2 * (1.0 / a.n as f64 + 1.0 / b.n as f64)).sqrt(), df)
    };
    let diff = a.mean - b.mean;
    if se == 0.0 {
        let note = if diff == 0.0 {
            "both groups show no variation and equal means: the test is not computable"
        } else {
            "both groups show no variation but their means differ: t is infinite, p → 0"
        };
        let df = if df.is_finite() { df } else { (a.n + b.n - 2) as f64 };
        return TestResult { statistic: None, df: (df, 0.0), p: (diff != 0.0).then_some(0.0), note: Some(note.into()) };
    }
    let t = diff / se;
    let Ok(dist) = StudentsT::new(0.0, 1.0, df) else {
        return TestResult::none((df, 0.0), "invalid degrees of freedom");
    };
    TestResult::value(t, (df, 0.0), 2.0 * dist.sf(t.abs()))
}

/// One-way ANOVA of the means of several groups (raw values per group).
pub fn anova(groups: &[&[f64]]) -> TestResult {
    let k = groups.len();
    let n: usize = groups.iter().map(|g| g.len()).sum();
    let df = ((k.saturating_sub(1)) as f64, (n.saturating_sub(k)) as f64);
    if k < 2 || n <= k {
        return TestResult::none(df, "needs at least two groups and more sessions than groups");
    }
    let grand = groups.iter().flat_map(|g| g.iter()).sum::<f64>() / n as f64;
    let mut ssb = 0.0;
    let mut ssw = 0.0;
    for g in groups {
        let m = g.iter().sum::<f64>() / g.len().max(1) as f64;
        ssb += g.len() as f64 * (m - grand).powi(2);
        ssw += g.iter().map(|v| (v - m).powi(2)).sum::<f64>();
    }
    if ssw == 0.0 {
        return TestResult::none(df, "no variation within the groups: the test is not computable");
    }
    let f = (ssb / df.0) / (ssw / df.1);
    match FisherSnedecor::new(df.0, df.1) {
        Ok(d) => TestResult::value(f, df, d.sf(f)),
        Err(_) => TestResult::none(df, "invalid degrees of freedom"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(n: usize, mean: f64, sd: f64) -> Summary {
        Summary { n, mean, sd, repeatability: t_quantile(0.975, (n - 1) as f64) * sd }
    }

    /// One significant figure, as the paper's Table 2 prints its p-values.
    fn one_sig(p: f64) -> f64 {
        let e = p.log10().floor();
        (p / 10f64.powf(e)).round() * 10f64.powf(e)
    }

    #[test]
    fn reproduces_the_papers_tables_for_the_biases() {
        // Table 1 (n = 3 each): hand and robot mean and sd for bx, by, bz (m/s²);
        // Table 2: p of the F-test and of the t-test.
        let rows = [
            ("bx", (0.008467, 0.002040), (0.009867, 0.002519), 0.80, 0.50),
            ("by", (0.008260, 0.000432), (0.010190, 0.002719), 0.05, 0.30),
            ("bz", (0.01930, 0.000662), (0.01943, 0.002434), 0.10, 0.90),
        ];
        for (name, hand, robot, f_p, t_p) in rows {
            let (h, r) = (s(3, hand.0, hand.1), s(3, robot.0, robot.1));
            let f = f_test(&h, &r).p.unwrap();
            let t = t_test(&h, &r, false).p.unwrap();
            assert!((one_sig(f) - f_p).abs() < 1e-9, "{name}: F p {f:.4} vs paper {f_p}");
            assert!((one_sig(t) - t_p).abs() < 1e-9, "{name}: t p {t:.4} vs paper {t_p}");
        }
        // Table 1's repeatability: b_x by hand, s = 0.002040, n = 3 → 0.0088.
        assert!((s(3, 0.0, 0.002040).repeatability - 0.0088).abs() < 0.00005);
        assert!((s(3, 0.0, 0.000432).repeatability - 0.0019).abs() < 0.00005);
    }

    #[test]
    fn hand_computed_pooled_and_welch() {
        // a = [1, 2, 3, 4], b = [2, 4, 6]: means 2.5 and 4, variances 5/3 and 4.
        let a = summarise(&[1.0, 2.0, 3.0, 4.0]).unwrap();
        let b = summarise(&[2.0, 4.0, 6.0]).unwrap();
        let pooled = t_test(&a, &b, false);
        // sp² = (3·5/3 + 2·4)/5 = 2.6; se = sqrt(2.6·(1/4 + 1/3)) = 1.2315; t = −1.2180.
        assert!((pooled.statistic.unwrap() + 1.5 / (2.6f64 * (0.25 + 1.0 / 3.0)).sqrt()).abs() < 1e-12);
        assert_eq!(pooled.df.0, 5.0);
        let welch = t_test(&a, &b, true);
        // se² = 5/12 + 4/3 = 1.75; df = 1.75² / ((5/12)²/3 + (4/3)²/2) = 3.0625 / 0.94676 = 3.2347.
        let df = 1.75f64.powi(2) / ((5.0f64 / 12.0).powi(2) / 3.0 + (4.0f64 / 3.0).powi(2) / 2.0);
        assert!((welch.df.0 - df).abs() < 1e-12);
        assert!((welch.statistic.unwrap() + 1.5 / 1.75f64.sqrt()).abs() < 1e-12);
        assert!(welch.p.unwrap() > pooled.p.unwrap(), "Welch is the more cautious here");
    }

    #[test]
    fn degenerate_cases_are_reported_not_nan() {
        assert_eq!(summarise(&[1.0]), Err(StatsError::TooFew(1)));
        let c = s(3, 1.0, 0.0);
        let r = f_test(&c, &c);
        assert!(r.p.is_none() && r.note.unwrap().contains("not computable"));
        let t = t_test(&c, &c, false);
        assert!(t.p.is_none() && t.statistic.is_none());
        let one = f_test(&c, &s(3, 1.0, 0.1));
        assert_eq!(one.p, Some(0.0));
        assert!(one.note.unwrap().contains("limit"));
        let differ = t_test(&c, &s(3, 2.0, 0.0), false);
        assert_eq!(differ.p, Some(0.0));
    }

    #[test]
    fn anova_of_two_groups_matches_the_pooled_t_test() {
        let a = [1.0, 2.0, 3.0, 4.0];
        let b = [2.0, 4.0, 6.0];
        let f = anova(&[&a, &b]);
        let t = t_test(&summarise(&a).unwrap(), &summarise(&b).unwrap(), false);
        assert!((f.statistic.unwrap() - t.statistic.unwrap().powi(2)).abs() < 1e-9);
        assert!((f.p.unwrap() - t.p.unwrap()).abs() < 1e-9);
    }
}

/// Per pair of groups (a, b): per parameter (F-test, t-test).
pub type PairTests = ((usize, usize), Vec<(TestResult, TestResult)>);

/// A compared parameter: its name and the unit its values are in (for tables, a scaled
/// unit such as mrad or mg); `scale` × the result file's value gives that value, and
/// `file_unit` names the file's unit.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamLabel {
    pub name: String,
    pub unit: String,
    pub scale: f64,
    pub file_unit: String,
}

/// The whole comparison of named groups of parameter vectors (each in the order of `params`).
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// Group names, in the given order.
    pub names: Vec<String>,
    /// The parameters compared (the accelerometer's nine, then the gyroscope's twelve when every session has one).
    pub params: Vec<ParamLabel>,
    /// Per group, the parameter vectors of its sessions.
    pub values: Vec<Vec<Vec<f64>>>,
    /// Per group, per parameter.
    pub summaries: Vec<Vec<Summary>>,
    /// Per pair of groups (a, b) with a < b: per parameter (F-test, t-test).
    pub tests: Vec<PairTests>,
    /// One-way ANOVA per parameter when there are more than two groups.
    pub anova: Option<Vec<TestResult>>,
    pub welch: bool,
}

impl Comparison {
    /// Compare groups; each needs at least two sessions, each vector one value per parameter.
    pub fn new(
        params: Vec<ParamLabel>,
        groups: Vec<(String, Vec<Vec<f64>>)>,
        welch: bool,
    ) -> Result<Self, (String, StatsError)> {
        let n = params.len();
        let mut summaries = Vec::new();
        for (name, v) in &groups {
            let mut s = Vec::with_capacity(n);
            for i in 0..n {
                let column: Vec<f64> = v.iter().map(|x| x.get(i).copied().unwrap_or(f64::NAN)).collect();
                s.push(summarise(&column).map_err(|e| (name.clone(), e))?);
            }
            summaries.push(s);
        }
        let k = groups.len();
        let tests = (0..k)
            .flat_map(|a| ((a + 1)..k).map(move |b| (a, b)))
            .map(|(a, b)| {
                (
                    (a, b),
                    (0..n)
                        .map(|p| {
                            (
                                f_test(&summaries[a][p], &summaries[b][p]),
                                t_test(&summaries[a][p], &summaries[b][p], welch),
                            )
                        })
                        .collect(),
                )
            })
            .collect();
        let anova = (k > 2).then(|| {
            (0..n)
                .map(|p| {
                    let cols: Vec<Vec<f64>> = groups
                        .iter()
                        .map(|(_, v)| v.iter().map(|x| x.get(p).copied().unwrap_or(f64::NAN)).collect())
                        .collect();
                    anova(&cols.iter().map(|c| c.as_slice()).collect::<Vec<_>>())
                })
                .collect()
        });
        let (names, values) = groups.into_iter().unzip();
        Ok(Self { names, params, values, summaries, tests, anova, welch })
    }
}
