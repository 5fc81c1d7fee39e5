//! The NLP's sizes before anything is built, and the memory check that
//! refuses a grid too large for the machine.

use super::points::Point;
use super::Scheme;
use crate::model::system::CeDynamics;
use crate::model::NodeEval;
use crate::ocp::Ocp;

/// The sizes of the NLP a transcription builds, computed from the model's
/// per-point sizes before anything is allocated (see [`NlpSize::check_memory`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NlpSize {
    pub nodes: usize,
    pub points: usize,
    pub variables: usize,
    pub constraints: usize,
    pub jacobian_nonzeros: usize,
    pub hessian_nonzeros: usize,
    /// Bytes of the transcription's own per-point scratch.
    pub scratch_bytes: usize,
}

impl NlpSize {
    /// The sizes of the NLP of `ocp` on `nodes` nodes with `scheme` and CE
    /// dynamics `ce`; equal to what [`Transcription::new`](super::Transcription::new) builds.
    pub fn of(ocp: &Ocp, scheme: Scheme, nodes: usize, ce: CeDynamics) -> NlpSize {
        let mut model = ocp.model.clone();
        model.ce_dynamics = ce;
        let l = model.layout();
        let (nx, nz, nu) = (l.num_states(), l.num_z(), l.num_controls());
        let node_jac = model.jacobian_structure().len();
        let node_path = model.path_jacobian_structure().len();
        let node_hess = model.hessian_structure().len();
        let intervals = nodes.saturating_sub(1);
        // (points, defect blocks, x terms and f terms over all defects)
        let (points, defects, x_terms, f_terms) = match scheme {
            Scheme::Trapezoidal => (nodes, intervals, 2 * intervals, 2 * intervals),
            Scheme::HermiteSimpson => (
                nodes + intervals,
                2 * intervals,
                5 * intervals,
                5 * intervals,
            ),
        };
        let path_rows = if l.implicit { points * l.muscles } else { 0 };
        // Per point: one NodeEval (its struct, muscle states, energy terms
        // and value vectors), the point with its reference state, and the
        // per-variable vectors (bounds, start, last x, and the structures).
        let eval = std::mem::size_of::<NodeEval<f64>>()
            + l.muscles
                * (std::mem::size_of::<crate::model::system::MuscleState<f64>>()
                    + std::mem::size_of::<crate::model::energy::EnergyTerms<f64>>()
                    + 2 * std::mem::size_of::<usize>())
            + 8 * (nx + node_jac + nz + l.muscles + node_path);
        let point = std::mem::size_of::<Point>() + 8 * nx;
        NlpSize {
            nodes,
            points,
            variables: points * nz,
            constraints: defects * nx + path_rows,
            jacobian_nonzeros: x_terms * nx + f_terms * node_jac + points * node_path,
            hessian_nonzeros: points * (node_hess + nu) + points.saturating_sub(1) * nu,
            scratch_bytes: points * (eval + point),
        }
    }

    /// Estimated peak memory of a solve, bytes: the transcription's per-point
    /// scratch, and a cost per row of the KKT matrix (variables and
    /// constraints) and per nonzero (Jacobian and Hessian), which covers our
    /// vectors and sparse structures and Ipopt's and MUMPS's (the factors of
    /// the banded KKT matrix dominate). The costs are 1.5 times a fit to the
    /// peak resident size of `colloc run` on the flagship (both schemes, 101
    /// to 6401 nodes, `max_iter 5`): about 430 bytes per row and 190 per
    /// nonzero; the hermite-simpson scheme on 6401 nodes peaked at 1.48 GB.
    pub fn estimated_bytes(&self) -> u64 {
        let rows = (self.variables + self.constraints) as u64;
        let nnz = (self.jacobian_nonzeros + self.hessian_nonzeros) as u64;
        self.scratch_bytes as u64 + MEMORY_PER_ROW * rows + MEMORY_PER_NONZERO * nnz + MEMORY_BASE
    }

    /// Refuses an NLP whose estimated memory exceeds `limit` bytes, with a
    /// message that gives the sizes.
    pub fn check_memory(&self, limit: u64) -> Result<(), TooLarge> {
        let need = self.estimated_bytes();
        if need <= limit {
            return Ok(());
        }
        Err(TooLarge {
            size: *self,
            need,
            limit,
        })
    }
}

/// An NLP whose estimated memory (`need`, bytes) exceeds what is available
/// (`limit`); the message gives the sizes.
#[derive(Debug, Clone, thiserror::Error)]
#[error(
    "the NLP on {} nodes ({} points) would need about {:.1} GiB ({} variables, {} constraints, {} Jacobian and {} Hessian nonzeros), more than the {:.1} GiB of memory available; use fewer nodes",
    .size.nodes,
    .size.points,
    gib(*.need),
    .size.variables,
    .size.constraints,
    .size.jacobian_nonzeros,
    .size.hessian_nonzeros,
    gib(*.limit)
)]
pub struct TooLarge {
    pub size: NlpSize,
    pub need: u64,
    pub limit: u64,
}

fn gib(b: u64) -> f64 {
    b as f64 / (1u64 << 30) as f64
}

/// Bytes per row of the KKT matrix and per nonzero, and a constant (see
/// [`NlpSize::estimated_bytes`]).
const MEMORY_PER_ROW: u64 = 640;
const MEMORY_PER_NONZERO: u64 = 288;
const MEMORY_BASE: u64 = 32 << 20;

/// The memory a solve may use: the machine's available memory
/// (`MemAvailable` in /proc/meminfo) or, where that cannot be read, 8 GiB.
pub fn memory_limit() -> u64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("MemAvailable:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
        })
        .map(|kib| kib * 1024)
        .unwrap_or(8 << 30)
}
