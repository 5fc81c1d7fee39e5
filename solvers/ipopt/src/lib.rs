//! Ipopt back-end for colloc: solves any [`colloc_nlp::Nlp`] with Ipopt
//! through `ipopt-sys` (Debian's Ipopt 3.11.9 with MUMPS).
//!
//! ```no_run
//! # fn demo<P: colloc_nlp::Nlp>(nlp: &mut P) -> Result<(), colloc_ipopt::IpoptError> {
//! use colloc_ipopt::{solve, Options};
//! let options = Options::new().with("print_level", 0).with("tol", 1e-8);
//! let sol = solve(nlp, &options)?;
//! if !sol.status.is_success() {
//!     eprintln!("Ipopt stopped: {} ({})", sol.status, sol.status.code());
//! }
//! # Ok(()) }
//! ```
//!
//! [`solve`] and [`solve_with_observer`] cover a cold solve; [`Solver`] adds
//! a start point with multipliers (a warm start, [`Start`]) and a stop flag.
//!
//! What this wrapper takes care of (each a pitfall seen on this machine):
//!
//! - every solve holds a process-wide lock, because MUMPS is not thread-safe;
//! - every option is checked before Ipopt starts, by name, type and range,
//!   against a table of Ipopt's options ([`option_specs`]); a refused one is
//!   an error naming it and saying what was expected (Ipopt itself would
//!   just print a complaint and go on with its default, and it takes NaN);
//! - options that name files are refused, but for `output_file` inside a
//!   directory the caller allows ([`Options::allow_output_dir`]); no
//!   `ipopt.opt` file is ever read (`option_file_name ""` is forced);
//! - only `linear_solver mumps` is accepted (the others are not built in);
//! - a panic in the NLP's code is caught, the solve stops with a failed status
//!   and the message is kept in [`IpoptSolution::callback_panic`];
//! - a Hessian callback is always given to Ipopt (a null one crashes it, even
//!   with `hessian_approximation limited-memory`);
//! - bounds at or beyond +-1e19 (or infinite) are passed as +-2e19, which
//!   Ipopt reads as "no bound".

use colloc_nlp::{Iterate, Nlp};

mod callbacks;
mod check;
mod driver;
mod error;
mod options;
mod problem;
mod registry;
mod solution;
mod start;
mod status;
mod value;

pub use check::{check_option, unsupported};
pub use driver::Solver;
pub use error::{
    BoundArray, CreationFault, FileOptionFault, IpoptError, OptionFault, ProblemFault, StartFault,
    StartPart, StructureKind, Unsupported,
};
pub use options::Options;
pub use registry::{
    closest_option_name, option_spec, option_specs, Bound, OptionKind, OptionSpec, ValueType,
    IPOPT_REGISTRY_VERSION,
};
pub use solution::IpoptSolution;
pub use start::Start;
pub use status::SolveStatus;
pub use value::{OptionValue, INTEGER_OPTIONS};

/// Solves `nlp` with Ipopt from its own initial point. See [`Solver`].
pub fn solve<P: Nlp + ?Sized>(nlp: &mut P, options: &Options) -> Result<IpoptSolution, IpoptError> {
    Solver::new(options).solve(nlp)
}

/// Solves `nlp` with Ipopt, calling `observer` with every iterate; the solve
/// stops (status `User_Requested_Stop`) when it returns false.
///
/// `options` are applied over [`Options::defaults`]. If `nlp.scaling()` is
/// `Some`, its factors are given to Ipopt and `nlp_scaling_method
/// user-scaling` is set unless `options` set `nlp_scaling_method`.
/// Solves in one process are serialised by a global lock.
///
/// Any Ipopt status comes back as `Ok` (check `status.is_success()`); `Err`
/// means Ipopt never ran: a refused option, an unsupported linear solver, or
/// an unusable problem.
pub fn solve_with_observer<P: Nlp + ?Sized>(
    nlp: &mut P,
    options: &Options,
    observer: &mut dyn FnMut(&Iterate) -> bool,
) -> Result<IpoptSolution, IpoptError> {
    Solver::new(options).observer(observer).solve(nlp)
}
