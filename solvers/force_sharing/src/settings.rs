//! Solver settings with their defaults.

use crate::error::Error;

/// Settings of [`Solver`](crate::Solver). `Settings::default()` holds the
/// values every result in this crate's documentation was measured with.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// Clarabel's interior-point iteration limit. Default 200.
    pub max_iter: u32,
    /// Clarabel's absolute and relative duality-gap tolerance. Default 1e-10
    /// (Clarabel reports `AlmostSolved` at 1e-12 and below on these problems).
    pub tol_gap: f64,
    /// Clarabel's feasibility tolerance. Default 1e-10.
    pub tol_feas: f64,
    /// Clarabel's absolute and relative infeasibility tolerance. Default 1e-10.
    pub tol_infeas: f64,
    /// Entries with `|R_ji| <= zero_entry * max|R|` are treated as zero.
    /// Default 1e-9.
    pub zero_entry: f64,
    /// A row of `R` with no entry left can only hold `t_j = 0`: it is dropped
    /// if `|t_j| <= zero_rhs * max(max_j |t_j|, 1)` and the problem is
    /// reported infeasible otherwise. Default 1e-9.
    pub zero_rhs: f64,
    /// Clarabel prints its progress. Default `false`.
    pub verbose: bool,
    /// The dual-Newton polish of Clarabel's solution.
    pub polish: PolishSettings,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            max_iter: 200,
            tol_gap: 1e-10,
            tol_feas: 1e-10,
            tol_infeas: 1e-10,
            zero_entry: 1e-9,
            zero_rhs: 1e-9,
            verbose: false,
            polish: PolishSettings::default(),
        }
    }
}

/// Settings of the dual-Newton polish (see the crate documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct PolishSettings {
    /// Whether to polish at all. Default `true`.
    pub enabled: bool,
    /// Scaled equality residual (the dual gradient) at which Newton stops.
    /// Default 1e-14.
    pub tolerance: f64,
    /// Largest scaled equality residual at which the polish is accepted. A
    /// variable whose optimal `c_i` is close to 0 sits on the kink of
    /// `x_i(c)`, where (for p > 2) the dual curvature is unbounded and Newton
    /// may stall near 1e-10; the remaining residual is then removed by the
    /// final projection. Default 1e-8.
    pub accept: f64,
    /// Largest relative change of the objective the polish may make.
    /// Default 1e-7.
    pub objective_slack: f64,
    /// Newton iterations. Default 60.
    pub max_iter: usize,
}

impl Default for PolishSettings {
    fn default() -> Self {
        Self {
            enabled: true,
            tolerance: 1e-14,
            accept: 1e-8,
            objective_slack: 1e-7,
            max_iter: 60,
        }
    }
}

impl Settings {
    /// Checks every tolerance finite and `> 0` and the zero thresholds in
    /// `[0, 1)`.
    pub fn validate(&self) -> Result<(), Error> {
        const POSITIVE: &str = "finite and > 0";
        const FRACTION: &str = "in [0, 1)";
        let positive = |v: f64| v.is_finite() && v > 0.0;
        let fraction = |v: f64| (0.0..1.0).contains(&v);
        let checks = [
            ("tol_gap", self.tol_gap, positive(self.tol_gap), POSITIVE),
            ("tol_feas", self.tol_feas, positive(self.tol_feas), POSITIVE),
            (
                "tol_infeas",
                self.tol_infeas,
                positive(self.tol_infeas),
                POSITIVE,
            ),
            (
                "zero_entry",
                self.zero_entry,
                fraction(self.zero_entry),
                FRACTION,
            ),
            ("zero_rhs", self.zero_rhs, fraction(self.zero_rhs), FRACTION),
            (
                "max_iter",
                self.max_iter as f64,
                self.max_iter > 0,
                "at least 1",
            ),
            (
                "polish.tolerance",
                self.polish.tolerance,
                positive(self.polish.tolerance),
                POSITIVE,
            ),
            (
                "polish.accept",
                self.polish.accept,
                positive(self.polish.accept),
                POSITIVE,
            ),
            (
                "polish.objective_slack",
                self.polish.objective_slack,
                positive(self.polish.objective_slack),
                POSITIVE,
            ),
        ];
        match checks.into_iter().find(|c| !c.2) {
            Some((name, value, _, expected)) => Err(Error::Setting {
                name,
                expected,
                value,
            }),
            None => Ok(()),
        }
    }
}
