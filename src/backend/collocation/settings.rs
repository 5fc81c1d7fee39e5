//! Settings of the collocation back-end (the problem file's `solver`
//! section: `scheme`, `muscle_dynamics`, `nlp_scaling`, `start_stimulation`,
//! `ipopt`).

use colloc_ipopt::{OptionValue, Options};

use crate::model::system::CeDynamics;
use crate::transcription::{NlpScaling, Scheme};

/// How the collocation back-end transcribes and solves.
#[derive(Debug, Clone, PartialEq)]
pub struct CollocationSettings {
    pub scheme: Scheme,
    /// CE dynamics in the NLP: implicit (the CE velocity a variable, the
    /// force-velocity relation a path constraint) or explicit (as printed).
    pub muscle_dynamics: CeDynamics,
    pub nlp_scaling: NlpScaling,
    /// Constant stimulation (and calcium) of the start point.
    pub start_stimulation: f64,
    /// Ipopt options over colloc's defaults, in order: the problem file's
    /// (by name), then the command line's.
    pub ipopt: Vec<(String, OptionValue)>,
}

impl Default for CollocationSettings {
    fn default() -> Self {
        CollocationSettings {
            scheme: Scheme::Trapezoidal,
            muscle_dynamics: CeDynamics::Implicit,
            nlp_scaling: NlpScaling::Solver,
            start_stimulation: 0.02,
            ipopt: Vec::new(),
        }
    }
}

impl CollocationSettings {
    /// Ipopt options of a run: colloc's defaults, then [`Self::ipopt`].
    /// colloc's defaults on top of the wrapper's: the constraint violation
    /// must fall below 1e-8 (unscaled), and the returned point is not pushed
    /// back onto the original bounds after the last evaluation (Ipopt's
    /// `honor_original_bounds yes` moves variables that sit on a bound by
    /// ~1e-8 and so reopens the defects by ~1e-7).
    pub fn ipopt_options(&self) -> Options {
        let mut o = Options::new();
        o.set("constr_viol_tol", 1e-8);
        o.set("honor_original_bounds", "no");
        for (k, v) in &self.ipopt {
            o.set(k, v.clone());
        }
        o
    }

    /// Adds an Ipopt option (a later one of the same name wins).
    pub fn set_ipopt(&mut self, name: &str, value: OptionValue) {
        self.ipopt.push((name.to_string(), value));
    }
}
