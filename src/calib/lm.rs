//! The Levenberg–Marquardt plumbing both fits share. A [`Model`] gives residuals and its
//! Jacobian over the whole parameter vector; a [`Problem`] estimates some of those
//! parameters (the others held at their starting values) for the `levenberg-marquardt`
//! crate, counts Jacobian evaluations (the iterations), reports progress with the cost, and
//! stops when the progress callback asks it to.

use std::cell::Cell;

use levenberg_marquardt::{LeastSquaresProblem, TerminationReason};
use nalgebra::{DMatrix, DVector, Dyn, OMatrix, OVector, storage::Owned};
use serde::{Deserialize, Serialize};

/// Residuals and Jacobian of a least-squares model.
pub(crate) trait Model {
    /// The residuals at the full parameter vector (`None`: not computable there).
    fn residuals(&self, full: &[f64]) -> Option<DVector<f64>>;
    /// The Jacobian over every parameter (one column each) and the cost Σ r².
    fn jacobian(&self, full: &[f64]) -> Option<(DMatrix<f64>, f64)>;
}

/// A model with some parameters estimated and the rest held.
pub(crate) struct Problem<'a, M> {
    pub(crate) model: M,
    /// All values; the active ones are overwritten from `x`.
    start: Vec<f64>,
    /// Indices of the parameters being estimated.
    pub(crate) active: Vec<usize>,
    x: DVector<f64>,
    jacobian_calls: Cell<usize>,
    cancelled: Cell<bool>,
    progress: Option<&'a dyn Fn(usize, f64) -> bool>,
}

impl<'a, M: Model> Problem<'a, M> {
    /// Estimate `active` of `start`; `progress(iteration, cost)` returning `false` cancels.
    pub(crate) fn new(
        model: M,
        start: &[f64],
        active: Vec<usize>,
        progress: Option<&'a dyn Fn(usize, f64) -> bool>,
    ) -> Self {
        let x = DVector::from_iterator(active.len(), active.iter().map(|&i| start[i]));
        Self {
            model,
            start: start.to_vec(),
            active,
            x,
            jacobian_calls: Cell::new(0),
            cancelled: Cell::new(false),
            progress,
        }
    }

    /// The full parameter vector now.
    pub(crate) fn full(&self) -> Vec<f64> {
        let mut a = self.start.clone();
        for (k, &i) in self.active.iter().enumerate() {
            a[i] = self.x[k];
        }
        a
    }

    /// The full Jacobian and the cost now.
    pub(crate) fn full_jacobian(&self) -> Option<(DMatrix<f64>, f64)> {
        self.model.jacobian(&self.full())
    }

    /// Jacobian evaluations so far.
    pub(crate) fn iterations(&self) -> usize {
        self.jacobian_calls.get()
    }

    /// The solve's figures at the solution: its `cost` and `residual_variance`, the
    /// solver's iterations and evaluations and its termination in words, and the
    /// `condition` of the normalised JᵀJ.
    pub(crate) fn report(
        &self,
        lm: &levenberg_marquardt::MinimizationReport<f64>,
        cost: f64,
        residual_variance: f64,
        condition: f64,
    ) -> SolveReport {
        SolveReport {
            cost,
            residual_variance,
            iterations: self.iterations(),
            evaluations: lm.number_of_evaluations,
            termination: describe_termination(&lm.termination),
            condition,
        }
    }

    /// Whether the progress callback stopped the solve.
    pub(crate) fn was_cancelled(&self) -> bool {
        self.cancelled.get()
    }
}

impl<M: Model> LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_, M> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.x.copy_from(x);
    }

    fn params(&self) -> DVector<f64> {
        self.x.clone()
    }

    fn residuals(&self) -> Option<OVector<f64, Dyn>> {
        self.model.residuals(&self.full())
    }

    fn jacobian(&self) -> Option<OMatrix<f64, Dyn, Dyn>> {
        let n = self.jacobian_calls.get() + 1;
        self.jacobian_calls.set(n);
        let (full, cost) = self.full_jacobian()?;
        if let Some(progress) = self.progress
            && !progress(n, cost)
        {
            self.cancelled.set(true);
            return None;
        }
        // Every parameter estimated (the magnetometer's fits): the Jacobian as it is, not copied.
        if self.active.len() == full.ncols() && self.active.iter().enumerate().all(|(k, &i)| k == i) {
            return Some(full);
        }
        Some(full.select_columns(&self.active))
    }
}

/// How a Levenberg–Marquardt solve went; the accelerometer's and the gyroscope's fits and
/// their result-file sections share it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolveReport {
    /// The cost at the solution (accelerometer: G = Σ r²; gyroscope: Σ‖r‖², dimensionless).
    #[serde(with = "super::model::nan_as_null")]
    pub cost: f64,
    /// The cost per degree of freedom.
    #[serde(with = "super::model::nan_as_null")]
    pub residual_variance: f64,
    /// LM iterations (Jacobian evaluations).
    pub iterations: usize,
    /// Residual evaluations.
    pub evaluations: usize,
    /// The solver's termination reason in words.
    pub termination: String,
    /// Condition number of the column-normalised JᵀJ.
    #[serde(with = "super::model::nan_as_null")]
    pub condition: f64,
}

impl SolveReport {
    /// For parameters that were not fitted here (imported): no figures, `how` in words.
    pub fn not_fitted(how: &str) -> Self {
        Self {
            cost: f64::NAN,
            residual_variance: f64::NAN,
            iterations: 0,
            evaluations: 0,
            termination: how.into(),
            condition: f64::NAN,
        }
    }
}

/// The solver's termination reason in words.
pub(crate) fn describe_termination(t: &TerminationReason) -> String {
    match t {
        TerminationReason::Converged { ftol, xtol } => match (ftol, xtol) {
            (true, true) => "converged (cost and parameters stopped changing)".into(),
            (true, false) => "converged (cost stopped changing)".into(),
            _ => "converged (parameters stopped changing)".into(),
        },
        TerminationReason::ResidualsZero => "converged (residuals are zero)".into(),
        TerminationReason::Orthogonal => "converged (gradient vanished)".into(),
        TerminationReason::LostPatience => "stopped: too many evaluations".into(),
        TerminationReason::Numerical(what) => format!("numerical failure ({what})"),
        TerminationReason::User(what) => format!("stopped ({what})"),
        TerminationReason::NoImprovementPossible(what) => {
            format!("no improvement possible ({what})")
        }
        other => format!("{other:?}"),
    }
}
