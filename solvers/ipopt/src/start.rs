//! A start for Ipopt: the primal point and, for a warm start, the multipliers.

use crate::error::{StartFault, StartPart};
use crate::options::Options;
use crate::solution::IpoptSolution;

/// Where Ipopt starts: `x` replaces the NLP's own initial point; the
/// multipliers, when any is given, make a warm start (see
/// [`Start::warm_start_options`]). A multiplier left out is started at zero.
///
/// Conventions are Ipopt's (and [`IpoptSolution`]'s): `z_lower` and `z_upper`
/// are the bound multipliers, both >= 0, one per variable; `lambda` the
/// constraint multipliers, one per constraint.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Start {
    pub x: Vec<f64>,
    pub z_lower: Option<Vec<f64>>,
    pub z_upper: Option<Vec<f64>>,
    pub lambda: Option<Vec<f64>>,
}

impl Start {
    /// A start point without multipliers (a cold start from `x`).
    pub fn primal(x: Vec<f64>) -> Self {
        Start {
            x,
            ..Start::default()
        }
    }

    /// A warm start from an earlier solution of the same NLP: its point and
    /// all its multipliers.
    pub fn from_solution(sol: &IpoptSolution) -> Self {
        Start {
            x: sol.x.clone(),
            z_lower: Some(sol.z_lower.clone()),
            z_upper: Some(sol.z_upper.clone()),
            lambda: Some(sol.lambda.clone()),
        }
    }

    /// Builder: sets all three multiplier vectors.
    pub fn with_multipliers(
        mut self,
        z_lower: Vec<f64>,
        z_upper: Vec<f64>,
        lambda: Vec<f64>,
    ) -> Self {
        self.z_lower = Some(z_lower);
        self.z_upper = Some(z_upper);
        self.lambda = Some(lambda);
        self
    }

    /// True if any multiplier is given (the solve is then a warm start).
    pub fn has_multipliers(&self) -> bool {
        self.z_lower.is_some() || self.z_upper.is_some() || self.lambda.is_some()
    }

    /// The Ipopt options a warm start sets (between the wrapper's defaults
    /// and the caller's options, so the caller's settings win):
    ///
    /// - `warm_start_init_point yes`: start from the multipliers given;
    /// - `warm_start_bound_push`, `warm_start_bound_frac`,
    ///   `warm_start_slack_bound_push`, `warm_start_slack_bound_frac` 1e-6:
    ///   move the point (and the constraint slacks) at most this far off
    ///   their bounds (Ipopt's 1e-3 undoes much of an optimum with active
    ///   bounds);
    /// - `warm_start_mult_bound_push` 1e-6: bound multipliers at least this;
    /// - `mu_init` 1e-6: start the barrier near where a converged solve
    ///   ends (Ipopt's 0.1 pulls the point back towards the centre; used by
    ///   `mu_strategy monotone`, hardly by `adaptive`);
    /// - `alpha_for_y safer-min-dual-infeas`: step the constraint
    ///   multipliers by the length, between the primal and the bound
    ///   multipliers' step, that most reduces the dual infeasibility, not
    ///   by the primal step (Ipopt's `primal`). Multipliers carried from
    ///   another NLP (a coarser mesh, another parameter value) are not
    ///   those of the new one, and the primal step, cut short while the
    ///   point is still infeasible, left them stale: over the warm chains of
    ///   colloc's convergence matrix (four problems, both schemes, 51 to 401
    ///   nodes, 48 warm starts) 1062 iterations with `primal`, 785 with
    ///   this, 785 with `min` (which cost 73 instead of 11 on Gait2354's
    ///   401-node mesh start), 910 with `bound-mult`, 968 with
    ///   `min-dual-infeas`, 3683 with `full`.
    ///
    /// Measured before `alpha_for_y` was set (iterations, Ipopt 3.11.9, an
    /// earlier model) on colloc's flagship problem
    /// (trapezoidal, 101 nodes, its `mu_strategy adaptive`), warm-started
    /// from its own solution / then solving it with the knee damping 5 %
    /// higher / solving its low-knee-damping variant: 1 / 14 / 54, against
    /// 71 / 68 / 99 cold and 8 / 17 / 51 with Ipopt's warm-start defaults.
    /// Pushes of 1e-9 gave 1 / 14 / 78, 1e-12 gave 0 / 18 / 276, 1e-4 gave
    /// 6 / 28 / 75. With `mu_strategy monotone`, `mu_init` 1e-3 / 1e-6 /
    /// 1e-9 gave 17 / 8 / 4 (own), 81 / 13 / 15 (damping +5 %), 101 / 94 /
    /// 201 (low damping): 1e-6 is the compromise. HS071 re-solved from its
    /// own solution (tol 1e-6) takes 2 iterations (8 cold). With it, on
    /// today's flagship: 1 / 12 / 27 (35 with `primal`), against 56 / 58
    /// / 65 cold.
    pub fn warm_start_options() -> Options {
        Options::new()
            .with("warm_start_init_point", "yes")
            .with("warm_start_bound_push", 1e-6)
            .with("warm_start_bound_frac", 1e-6)
            .with("warm_start_slack_bound_push", 1e-6)
            .with("warm_start_slack_bound_frac", 1e-6)
            .with("warm_start_mult_bound_push", 1e-6)
            .with("mu_init", 1e-6)
            .with("alpha_for_y", "safer-min-dual-infeas")
    }

    /// Checks the start against an NLP with `n` variables and `m`
    /// constraints: lengths, finite values, bound multipliers >= 0.
    pub fn check(&self, n: usize, m: usize) -> Result<(), StartFault> {
        check_part(StartPart::X, &self.x, n, false)?;
        if let Some(z) = &self.z_lower {
            check_part(StartPart::ZLower, z, n, true)?;
        }
        if let Some(z) = &self.z_upper {
            check_part(StartPart::ZUpper, z, n, true)?;
        }
        if let Some(l) = &self.lambda {
            check_part(StartPart::Lambda, l, m, false)?;
        }
        Ok(())
    }
}

fn check_part(part: StartPart, v: &[f64], expected: usize, sign: bool) -> Result<(), StartFault> {
    if v.len() != expected {
        return Err(StartFault::WrongLength {
            part,
            len: v.len(),
            expected,
        });
    }
    for (index, &value) in v.iter().enumerate() {
        if !value.is_finite() {
            return Err(StartFault::NotFinite { part, index, value });
        }
        if sign && value < 0.0 {
            return Err(StartFault::NegativeMultiplier { part, index, value });
        }
    }
    Ok(())
}

impl Options {
    /// As [`Options::effective`], for a solve from `start`: when the start
    /// carries multipliers, [`Start::warm_start_options`] come between the
    /// defaults and these options (so a caller's own setting wins).
    pub fn effective_with_start(&self, start: Option<&Start>) -> Options {
        let warm = start
            .is_some_and(Start::has_multipliers)
            .then(Start::warm_start_options);
        self.overlay(warm.as_ref())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checks() {
        let s = Start::primal(vec![1.0, 2.0]);
        assert!(!s.has_multipliers());
        assert_eq!(s.check(2, 0), Ok(()));
        assert_eq!(
            s.check(3, 0),
            Err(StartFault::WrongLength {
                part: StartPart::X,
                len: 2,
                expected: 3
            })
        );
        let w = s
            .clone()
            .with_multipliers(vec![0.0; 2], vec![1.0, -1.0], vec![5.0]);
        assert!(w.has_multipliers());
        assert!(matches!(
            w.check(2, 1),
            Err(StartFault::NegativeMultiplier {
                part: StartPart::ZUpper,
                index: 1,
                ..
            })
        ));
        let w = s.with_multipliers(vec![0.0; 2], vec![0.0; 2], vec![f64::NAN]);
        assert!(matches!(
            w.check(2, 1),
            Err(StartFault::NotFinite {
                part: StartPart::Lambda,
                index: 0,
                ..
            })
        ));
        assert!(matches!(
            w.check(2, 2),
            Err(StartFault::WrongLength {
                part: StartPart::Lambda,
                ..
            })
        ));
    }
}
