//! Progress of any back-end, one record per iteration.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use serde::{Deserialize, Serialize};

/// One iteration of a back-end: the fields every back-end has, and the
/// ones only some have (absent otherwise).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct IterationRecord {
    pub iter: usize,
    pub objective: f64,
    /// Primal infeasibility (constraint violation; 0 where there is none).
    pub inf_pr: f64,
    /// Dual infeasibility (Ipopt) or the projected gradient's norm (shooting).
    pub inf_du: f64,
    /// Seconds since the solve started.
    pub time_s: f64,
    /// Ipopt: barrier parameter.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mu: Option<f64>,
    /// Ipopt: norm of the step; shooting: the step length along the direction.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step_norm: Option<f64>,
    /// Ipopt: primal step length.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha_pr: Option<f64>,
    /// Shooting: objective-and-gradient evaluations so far.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub evaluations: Option<usize>,
    /// Shooting: whether the direction was restarted along the gradient.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub restart: Option<bool>,
}

impl From<&colloc_nlp::Iterate> for IterationRecord {
    fn from(h: &colloc_nlp::Iterate) -> Self {
        IterationRecord {
            iter: h.iter,
            objective: h.objective,
            inf_pr: h.inf_pr,
            inf_du: h.inf_du,
            time_s: h.time_s,
            mu: Some(h.mu),
            step_norm: Some(h.step_norm),
            alpha_pr: Some(h.alpha_pr),
            evaluations: None,
            restart: None,
        }
    }
}

/// Watches the iterations of a back-end.
pub trait Observer {
    /// Called once per iteration of the back-end named `backend`
    /// ([`super::Backend::name`]); returning false asks the back-end to stop
    /// (it then returns its last iterate, status `interrupted`).
    fn iteration(&mut self, backend: &str, record: &IterationRecord) -> bool;

    /// A flag that, once set (by a signal handler, another thread), asks the
    /// back-end to stop at its next iteration, as if [`Observer::iteration`]
    /// had returned false. A back-end whose solver reads a stop flag itself
    /// (Ipopt) passes it on; the others only need to call `iteration`.
    fn stop_flag(&self) -> Option<Arc<AtomicBool>> {
        None
    }
}

/// An observer that also stops the back-end once `flag` is set (Ctrl-C in
/// `colloc run`): [`Observer::iteration`] returns false from then on.
pub struct Interruptible<'a> {
    pub inner: &'a mut dyn Observer,
    pub flag: Arc<AtomicBool>,
}

impl<'a> Interruptible<'a> {
    pub fn new(inner: &'a mut dyn Observer, flag: Arc<AtomicBool>) -> Self {
        Interruptible { inner, flag }
    }
}

impl Observer for Interruptible<'_> {
    fn iteration(&mut self, backend: &str, record: &IterationRecord) -> bool {
        let go_on = self.inner.iteration(backend, record);
        go_on && !self.flag.load(Ordering::SeqCst)
    }

    fn stop_flag(&self) -> Option<Arc<AtomicBool>> {
        Some(self.flag.clone())
    }
}

/// An observer that watches nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Observer for Silent {
    fn iteration(&mut self, _: &str, _: &IterationRecord) -> bool {
        true
    }
}

impl<F: FnMut(&str, &IterationRecord) -> bool> Observer for F {
    fn iteration(&mut self, backend: &str, record: &IterationRecord) -> bool {
        self(backend, record)
    }
}
