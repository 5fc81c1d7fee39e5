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
//! What this wrapper takes care of (each a pitfall seen on this machine):
//!
//! - every solve holds a process-wide lock, because MUMPS is not thread-safe;
//! - every option is checked, and a rejected one is an error naming it (Ipopt
//!   itself would just print a complaint and go on with its default);
//! - no `ipopt.opt` file is read (`option_file_name ""` is a default);
//! - only `linear_solver mumps` is accepted (the others are not built in);
//! - a panic in the NLP's code is caught, the solve stops with a failed status
//!   and the message is kept in [`IpoptSolution::callback_panic`];
//! - a Hessian callback is always given to Ipopt (a null one crashes it, even
//!   with `hessian_approximation limited-memory`);
//! - bounds at or beyond +-1e19 (or infinite) are passed as +-2e19, which
//!   Ipopt reads as "no bound".

use std::ffi::{c_void, CString};
use std::fmt;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Mutex;
use std::time::Instant;

use colloc_nlp::{EvalTimes, Iterate, Nlp, Scaling};
use ipopt_sys as sys;

mod registry;
pub use registry::{
    closest_option_name, option_spec, option_specs, Bound, OptionKind, OptionSpec, ValueType,
    IPOPT_REGISTRY_VERSION,
};

// ---------------------------------------------------------------------------
// Options
// ---------------------------------------------------------------------------

/// The value of one Ipopt option. Ipopt options are typed: an integer option
/// (such as `max_iter`) must be given as [`OptionValue::Int`], a numeric one
/// (such as `tol`) as [`OptionValue::Num`]; see [`OptionValue::from_number`].
#[derive(Debug, Clone, PartialEq)]
pub enum OptionValue {
    Str(String),
    Num(f64),
    Int(i32),
}

/// Ipopt's integer options (those of the Ipopt the option table was made
/// from, see [`IPOPT_REGISTRY_VERSION`]), sorted.
pub const INTEGER_OPTIONS: &[&str] = registry::INTEGER_NAMES;

impl OptionValue {
    /// The value for a number read from, say, JSON: [`OptionValue::Int`] when
    /// `name` is one of [`INTEGER_OPTIONS`] and `value` is a whole number that
    /// fits an `i32`, [`OptionValue::Num`] otherwise (so `max_iter 2.5` is
    /// passed as a number, and Ipopt rejects it by name).
    pub fn from_number(name: &str, value: f64) -> OptionValue {
        let whole = value.fract() == 0.0 && value.abs() <= i32::MAX as f64;
        if whole && INTEGER_OPTIONS.contains(&name) {
            OptionValue::Int(value as i32)
        } else {
            OptionValue::Num(value)
        }
    }
}

impl fmt::Display for OptionValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OptionValue::Str(s) => write!(f, "\"{s}\""),
            OptionValue::Num(v) => write!(f, "{v:e}"),
            OptionValue::Int(v) => write!(f, "{v}"),
        }
    }
}

impl From<&str> for OptionValue {
    fn from(s: &str) -> Self {
        OptionValue::Str(s.to_string())
    }
}
impl From<String> for OptionValue {
    fn from(s: String) -> Self {
        OptionValue::Str(s)
    }
}
impl From<f64> for OptionValue {
    fn from(v: f64) -> Self {
        OptionValue::Num(v)
    }
}
impl From<i32> for OptionValue {
    fn from(v: i32) -> Self {
        OptionValue::Int(v)
    }
}

/// An ordered list of Ipopt options set by the user. [`solve`] applies
/// [`Options::defaults`] first and these on top (a name set here replaces the
/// default of the same name).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Options {
    entries: Vec<(String, OptionValue)>,
}

impl Options {
    /// No user options (the defaults still apply).
    pub fn new() -> Self {
        Self::default()
    }

    /// The defaults this wrapper applies unless overridden: `option_file_name
    /// ""`, `sb yes`, `print_level 5`, `tol 1e-6`, `max_iter 3000`,
    /// `hessian_approximation exact`, `linear_solver mumps`.
    pub fn defaults() -> Self {
        Options::new()
            .with("option_file_name", "")
            .with("sb", "yes")
            .with("print_level", 5)
            .with("tol", 1e-6)
            .with("max_iter", 3000)
            .with("hessian_approximation", "exact")
            .with("linear_solver", "mumps")
    }

    /// Sets `name` (replacing an earlier value of the same name, in place).
    pub fn set(&mut self, name: &str, value: impl Into<OptionValue>) -> &mut Self {
        let value = value.into();
        match self.entries.iter_mut().find(|(n, _)| n == name) {
            Some(entry) => entry.1 = value,
            None => self.entries.push((name.to_string(), value)),
        }
        self
    }

    /// Builder form of [`Options::set`].
    pub fn with(mut self, name: &str, value: impl Into<OptionValue>) -> Self {
        self.set(name, value);
        self
    }

    /// Sets a number, typed by [`OptionValue::from_number`].
    pub fn set_number(&mut self, name: &str, value: f64) -> &mut Self {
        self.set(name, OptionValue::from_number(name, value))
    }

    /// The value of `name`, if set.
    pub fn get(&self, name: &str) -> Option<&OptionValue> {
        self.entries.iter().find(|(n, _)| n == name).map(|(_, v)| v)
    }

    /// The options in the order they were first set.
    pub fn iter(&self) -> impl Iterator<Item = (&str, &OptionValue)> {
        self.entries.iter().map(|(n, v)| (n.as_str(), v))
    }

    /// The defaults overlaid with these options: what [`solve`] passes to Ipopt
    /// (before the `nlp_scaling_method` it adds for an NLP with scaling).
    pub fn effective(&self) -> Options {
        let mut all = Options::defaults();
        for (name, value) in &self.entries {
            all.set(name, value.clone());
        }
        all
    }
}

// ---------------------------------------------------------------------------
// Results and errors
// ---------------------------------------------------------------------------

/// Ipopt's `ApplicationReturnStatus`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SolveStatus {
    SolveSucceeded,
    SolvedToAcceptableLevel,
    InfeasibleProblemDetected,
    SearchDirectionBecomesTooSmall,
    DivergingIterates,
    UserRequestedStop,
    FeasiblePointFound,
    MaximumIterationsExceeded,
    RestorationFailed,
    ErrorInStepComputation,
    MaximumCpuTimeExceeded,
    NotEnoughDegreesOfFreedom,
    InvalidProblemDefinition,
    InvalidOption,
    InvalidNumberDetected,
    UnrecoverableException,
    NonIpoptExceptionThrown,
    InsufficientMemory,
    InternalError,
}

impl SolveStatus {
    const ALL: [SolveStatus; 19] = [
        SolveStatus::SolveSucceeded,
        SolveStatus::SolvedToAcceptableLevel,
        SolveStatus::InfeasibleProblemDetected,
        SolveStatus::SearchDirectionBecomesTooSmall,
        SolveStatus::DivergingIterates,
        SolveStatus::UserRequestedStop,
        SolveStatus::FeasiblePointFound,
        SolveStatus::MaximumIterationsExceeded,
        SolveStatus::RestorationFailed,
        SolveStatus::ErrorInStepComputation,
        SolveStatus::MaximumCpuTimeExceeded,
        SolveStatus::NotEnoughDegreesOfFreedom,
        SolveStatus::InvalidProblemDefinition,
        SolveStatus::InvalidOption,
        SolveStatus::InvalidNumberDetected,
        SolveStatus::UnrecoverableException,
        SolveStatus::NonIpoptExceptionThrown,
        SolveStatus::InsufficientMemory,
        SolveStatus::InternalError,
    ];

    /// Ipopt's numeric code (0 = Solve_Succeeded, -1 = Maximum_Iterations_Exceeded, ...).
    pub fn code(self) -> i32 {
        use SolveStatus::*;
        match self {
            SolveSucceeded => 0,
            SolvedToAcceptableLevel => 1,
            InfeasibleProblemDetected => 2,
            SearchDirectionBecomesTooSmall => 3,
            DivergingIterates => 4,
            UserRequestedStop => 5,
            FeasiblePointFound => 6,
            MaximumIterationsExceeded => -1,
            RestorationFailed => -2,
            ErrorInStepComputation => -3,
            MaximumCpuTimeExceeded => -4,
            NotEnoughDegreesOfFreedom => -10,
            InvalidProblemDefinition => -11,
            InvalidOption => -12,
            InvalidNumberDetected => -13,
            UnrecoverableException => -100,
            NonIpoptExceptionThrown => -101,
            InsufficientMemory => -102,
            InternalError => -199,
        }
    }

    /// Ipopt's name, e.g. `"Solve_Succeeded"`.
    pub fn name(self) -> &'static str {
        use SolveStatus::*;
        match self {
            SolveSucceeded => "Solve_Succeeded",
            SolvedToAcceptableLevel => "Solved_To_Acceptable_Level",
            InfeasibleProblemDetected => "Infeasible_Problem_Detected",
            SearchDirectionBecomesTooSmall => "Search_Direction_Becomes_Too_Small",
            DivergingIterates => "Diverging_Iterates",
            UserRequestedStop => "User_Requested_Stop",
            FeasiblePointFound => "Feasible_Point_Found",
            MaximumIterationsExceeded => "Maximum_Iterations_Exceeded",
            RestorationFailed => "Restoration_Failed",
            ErrorInStepComputation => "Error_In_Step_Computation",
            MaximumCpuTimeExceeded => "Maximum_CpuTime_Exceeded",
            NotEnoughDegreesOfFreedom => "Not_Enough_Degrees_Of_Freedom",
            InvalidProblemDefinition => "Invalid_Problem_Definition",
            InvalidOption => "Invalid_Option",
            InvalidNumberDetected => "Invalid_Number_Detected",
            UnrecoverableException => "Unrecoverable_Exception",
            NonIpoptExceptionThrown => "NonIpopt_Exception_Thrown",
            InsufficientMemory => "Insufficient_Memory",
            InternalError => "Internal_Error",
        }
    }

    /// The status with Ipopt code `code` (an unknown code maps to
    /// `InternalError`, as the C glue does).
    pub fn from_code(code: i32) -> SolveStatus {
        SolveStatus::ALL
            .into_iter()
            .find(|s| s.code() == code)
            .unwrap_or(SolveStatus::InternalError)
    }

    /// True for `Solve_Succeeded` and `Solved_To_Acceptable_Level`.
    pub fn is_success(self) -> bool {
        matches!(
            self,
            SolveStatus::SolveSucceeded | SolveStatus::SolvedToAcceptableLevel
        )
    }
}

impl fmt::Display for SolveStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The outcome of an Ipopt run that got as far as iterating (or trying to).
/// Also returned for a failed run: check [`SolveStatus::is_success`].
#[derive(Debug, Clone)]
pub struct IpoptSolution {
    pub status: SolveStatus,
    /// Final (or last) primal point.
    pub x: Vec<f64>,
    /// Constraint multipliers.
    pub lambda: Vec<f64>,
    /// Lower-bound multipliers.
    pub z_lower: Vec<f64>,
    /// Upper-bound multipliers.
    pub z_upper: Vec<f64>,
    /// Constraint values at `x`.
    pub g: Vec<f64>,
    /// Objective at `x` (unscaled).
    pub objective: f64,
    /// Iteration count of the last iterate Ipopt reported (0 if none).
    pub iterations: usize,
    /// Every iterate Ipopt reported, in order (restoration-phase ones included).
    pub history: Vec<Iterate>,
    /// Wall time of the Ipopt run (lock wait and set-up excluded).
    pub solve_time_s: f64,
    /// Time and calls in each evaluation callback.
    pub eval_times: EvalTimes,
    /// Primal infeasibility of the last reported iterate (NaN if none).
    pub final_inf_pr: f64,
    /// Dual infeasibility of the last reported iterate (NaN if none).
    pub final_inf_du: f64,
    /// The message of a panic in the NLP's code or the observer, which stopped
    /// the solve (the status is then a failure, usually `User_Requested_Stop`).
    pub callback_panic: Option<String>,
    /// True if Ipopt handed back a final point. When false (a run that ended
    /// in an exception), `x` is the last point Ipopt evaluated, `objective`
    /// and `g` the last values computed, and the multipliers are zero.
    pub finalized: bool,
}

/// Why [`solve`] could not run Ipopt.
#[derive(Debug, Clone, PartialEq)]
pub enum IpoptError {
    /// Ipopt refused an option (unknown name, wrong type or value out of range).
    RejectedOption { name: String, value: OptionValue },
    /// A `linear_solver` other than `mumps` (the only one in this Ipopt build).
    UnsupportedLinearSolver(String),
    /// `cnlp_create_problem` failed (its status code and meaning).
    ProblemCreation(String),
    /// The NLP's sizes, bounds, structures or scaling are unusable.
    InvalidProblem(String),
}

impl fmt::Display for IpoptError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            IpoptError::RejectedOption { name, value } => {
                write!(f, "Ipopt rejected option {name} = {value}")
            }
            IpoptError::UnsupportedLinearSolver(s) => write!(
                f,
                "linear_solver {s} is not available in this Ipopt build; only mumps is supported"
            ),
            IpoptError::ProblemCreation(s) => write!(f, "could not create the Ipopt problem: {s}"),
            IpoptError::InvalidProblem(s) => write!(f, "invalid NLP for Ipopt: {s}"),
        }
    }
}

impl std::error::Error for IpoptError {}

// ---------------------------------------------------------------------------
// Solve
// ---------------------------------------------------------------------------

/// Ipopt's "infinite" bound (beyond `nlp_upper_bound_inf`, 1e19 by default).
const IPOPT_INF: f64 = 2e19;

/// MUMPS (and so Ipopt here) is not thread-safe: one solve at a time per process.
static IPOPT_LOCK: Mutex<()> = Mutex::new(());

/// Solves `nlp` with Ipopt. See [`solve_with_observer`].
pub fn solve<P: Nlp + ?Sized>(nlp: &mut P, options: &Options) -> Result<IpoptSolution, IpoptError> {
    solve_impl(nlp, options, None)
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
/// means Ipopt never ran: a rejected option, an unsupported linear solver, or
/// an unusable problem.
pub fn solve_with_observer<P: Nlp + ?Sized>(
    nlp: &mut P,
    options: &Options,
    observer: &mut dyn FnMut(&Iterate) -> bool,
) -> Result<IpoptSolution, IpoptError> {
    solve_impl(nlp, options, Some(observer))
}

/// Everything the C callbacks need; passed to Ipopt as the user-data pointer.
struct Ctx<'a, P: ?Sized> {
    nlp: &'a mut P,
    n: usize,
    m: usize,
    x_lo: Vec<f64>,
    x_hi: Vec<f64>,
    g_lo: Vec<f64>,
    g_hi: Vec<f64>,
    x0: Vec<f64>,
    jac: Vec<(i32, i32)>,
    hess: Vec<(i32, i32)>,
    scaling: Option<Scaling>,
    observer: Option<&'a mut (dyn FnMut(&Iterate) -> bool + 'a)>,
    start: Instant,
    times: EvalTimes,
    history: Vec<Iterate>,
    panic: Option<String>,
    last_x: Vec<f64>,
    last_f: f64,
    last_g: Vec<f64>,
}

/// Frees the problem on every way out.
struct ProblemGuard(sys::CNLP_ProblemPtr);
impl Drop for ProblemGuard {
    fn drop(&mut self) {
        if !self.0.is_null() {
            // SAFETY: created by cnlp_create_problem, freed once.
            unsafe { sys::cnlp_free_problem(self.0) };
        }
    }
}

fn to_index(v: usize, what: &str) -> Result<i32, IpoptError> {
    i32::try_from(v).map_err(|_| IpoptError::InvalidProblem(format!("{what} = {v} exceeds i32")))
}

fn ipopt_bound(v: f64, what: &str, i: usize) -> Result<f64, IpoptError> {
    if v.is_nan() {
        Err(IpoptError::InvalidProblem(format!("{what}[{i}] is NaN")))
    } else if v >= 1e19 {
        Ok(IPOPT_INF)
    } else if v <= -1e19 {
        Ok(-IPOPT_INF)
    } else {
        Ok(v)
    }
}

fn structure(
    pairs: &[(usize, usize)],
    rows: usize,
    cols: usize,
    what: &str,
) -> Result<Vec<(i32, i32)>, IpoptError> {
    pairs
        .iter()
        .enumerate()
        .map(|(k, &(r, c))| {
            if r >= rows || c >= cols {
                Err(IpoptError::InvalidProblem(format!(
                    "{what} entry {k} = ({r}, {c}) is outside {rows} x {cols}"
                )))
            } else {
                Ok((r as i32, c as i32))
            }
        })
        .collect()
}

fn add_option(
    problem: sys::CNLP_ProblemPtr,
    name: &str,
    value: &OptionValue,
) -> Result<(), IpoptError> {
    let rejected = || IpoptError::RejectedOption {
        name: name.to_string(),
        value: value.clone(),
    };
    let key = CString::new(name).map_err(|_| rejected())?;
    // SAFETY: problem is live; the strings outlive the calls (Ipopt copies them).
    let ok = unsafe {
        match value {
            OptionValue::Str(s) => {
                let val = CString::new(s.as_str()).map_err(|_| rejected())?;
                sys::cnlp_add_str_option(problem, key.as_ptr(), val.as_ptr())
            }
            OptionValue::Num(v) => sys::cnlp_add_num_option(problem, key.as_ptr(), *v),
            OptionValue::Int(v) => sys::cnlp_add_int_option(problem, key.as_ptr(), *v),
        }
    };
    if ok == 0 {
        Err(rejected())
    } else {
        Ok(())
    }
}

fn solve_impl<'a, P: Nlp + ?Sized>(
    nlp: &'a mut P,
    options: &Options,
    observer: Option<&'a mut (dyn FnMut(&Iterate) -> bool + 'a)>,
) -> Result<IpoptSolution, IpoptError> {
    // Options, checked before Ipopt is touched.
    let mut opts = options.effective();
    match opts.get("linear_solver") {
        Some(OptionValue::Str(s)) if s.eq_ignore_ascii_case("mumps") => {}
        Some(other) => {
            let s = match other {
                OptionValue::Str(s) => s.clone(),
                v => v.to_string(),
            };
            return Err(IpoptError::UnsupportedLinearSolver(s));
        }
        None => unreachable!("linear_solver is a default"),
    }

    // Problem data, gathered (and checked) outside Ipopt so that the C
    // callbacks only copy.
    let n = nlp.num_variables();
    let m = nlp.num_constraints();
    if n == 0 {
        return Err(IpoptError::InvalidProblem("no variables".into()));
    }
    to_index(n, "num_variables")?;
    to_index(m, "num_constraints")?;
    let (mut x_lo, mut x_hi) = (vec![0.0; n], vec![0.0; n]);
    nlp.variable_bounds(&mut x_lo, &mut x_hi);
    let (mut g_lo, mut g_hi) = (vec![0.0; m], vec![0.0; m]);
    nlp.constraint_bounds(&mut g_lo, &mut g_hi);
    for (name, v) in [
        ("variable lower bound", &mut x_lo),
        ("variable upper bound", &mut x_hi),
        ("constraint lower bound", &mut g_lo),
        ("constraint upper bound", &mut g_hi),
    ] {
        for (i, b) in v.iter_mut().enumerate() {
            *b = ipopt_bound(*b, name, i)?;
        }
    }
    let mut x0 = vec![0.0; n];
    nlp.initial_point(&mut x0);
    let jac = structure(nlp.jacobian_structure(), m, n, "Jacobian structure")?;
    let hess = structure(nlp.hessian_structure(), n, n, "Hessian structure")?;
    to_index(jac.len(), "Jacobian nonzeros")?;
    to_index(hess.len(), "Hessian nonzeros")?;
    let scaling = nlp.scaling();
    if let Some(s) = &scaling {
        let ok_len = |len: usize, want: usize| len == 0 || len == want;
        if !ok_len(s.variables.len(), n) || !ok_len(s.constraints.len(), m) {
            return Err(IpoptError::InvalidProblem(format!(
                "scaling has {} variable and {} constraint factors for {n} variables and {m} \
                 constraints (give all or none)",
                s.variables.len(),
                s.constraints.len()
            )));
        }
        if options.get("nlp_scaling_method").is_none() {
            opts.set("nlp_scaling_method", "user-scaling");
        }
    }

    let mut ctx = Ctx {
        nlp,
        n,
        m,
        x_lo,
        x_hi,
        g_lo,
        g_hi,
        last_x: x0.clone(),
        x0,
        jac,
        hess,
        scaling,
        observer,
        start: Instant::now(),
        times: EvalTimes::default(),
        history: Vec::new(),
        panic: None,
        last_f: f64::NAN,
        last_g: vec![f64::NAN; m],
    };
    let ud = &mut ctx as *mut Ctx<P> as *mut c_void;

    let _lock = IPOPT_LOCK.lock().unwrap_or_else(|e| e.into_inner());

    let mut raw: sys::CNLP_ProblemPtr = std::ptr::null_mut();
    // SAFETY: all callbacks are given; they are monomorphised for P and only
    // ever receive `ud`, which points to `ctx` for the whole solve.
    let created = unsafe {
        sys::cnlp_create_problem(
            &mut raw,
            0,
            Some(cb_sizes::<P>),
            Some(cb_init::<P>),
            Some(cb_bounds::<P>),
            Some(cb_eval_f::<P>),
            Some(cb_eval_g::<P>),
            Some(cb_eval_grad_f::<P>),
            Some(cb_eval_jac_g::<P>),
            Some(cb_eval_h::<P>),
            Some(cb_scaling::<P>),
        )
    };
    let problem = ProblemGuard(raw);
    if created != sys::CNLP_CreateProblemStatus_CNLP_SUCCESS || raw.is_null() {
        return Err(IpoptError::ProblemCreation(format!(
            "cnlp_create_problem status {created}"
        )));
    }
    for (name, value) in opts.iter() {
        add_option(problem.0, name, value)?;
    }

    // SAFETY: problem live, ud valid; the solution arrays have length n and m
    // once cnlp_init_solution has run (it calls our sizes and init callbacks).
    unsafe {
        sys::cnlp_set_intermediate_callback(problem.0, Some(cb_intermediate::<P>));
        if sys::cnlp_init_solution(problem.0, ud) == 0 {
            return Err(IpoptError::ProblemCreation(
                "cnlp_init_solution failed".into(),
            ));
        }
        // A NaN sentinel tells whether Ipopt wrote a final point.
        let data = sys::cnlp_get_solver_data(problem.0);
        std::slice::from_raw_parts_mut(data.x, n).fill(f64::NAN);
    }

    // SAFETY: as above; Ipopt calls the callbacks on this thread only. `ctx`
    // is reached through `ud` alone until the solve is over.
    let start = Instant::now();
    let result = unsafe {
        (*(ud as *mut Ctx<P>)).start = start;
        sys::cnlp_solve(problem.0, ud)
    };
    let solve_time_s = start.elapsed().as_secs_f64();

    let status = SolveStatus::from_code(result.status);
    // SAFETY: the arrays belong to the problem (alive until `problem` drops)
    // and have lengths n (x, multipliers) and m (g, lambda).
    let (x, z_lower, z_upper, lambda, g) = unsafe {
        let copy = |p: *const f64, len: usize| -> Vec<f64> {
            if len == 0 || p.is_null() {
                Vec::new()
            } else {
                std::slice::from_raw_parts(p, len).to_vec()
            }
        };
        (
            copy(result.data.x, n),
            copy(result.data.mult_x_L, n),
            copy(result.data.mult_x_U, n),
            copy(result.data.mult_g, m),
            copy(result.g, m),
        )
    };
    drop(problem);
    drop(_lock);

    let finalized = x.len() == n && x.iter().all(|v| !v.is_nan());
    let last = ctx.history.last().copied();
    let mut sol = IpoptSolution {
        status,
        x,
        lambda,
        z_lower,
        z_upper,
        g,
        objective: result.obj_val,
        iterations: last.map_or(0, |it| it.iter),
        solve_time_s,
        eval_times: ctx.times,
        final_inf_pr: last.map_or(f64::NAN, |it| it.inf_pr),
        final_inf_du: last.map_or(f64::NAN, |it| it.inf_du),
        callback_panic: ctx.panic.take(),
        finalized,
        history: std::mem::take(&mut ctx.history),
    };
    if !finalized {
        sol.x = std::mem::take(&mut ctx.last_x);
        sol.objective = ctx.last_f;
        sol.g = std::mem::take(&mut ctx.last_g);
        sol.lambda = vec![0.0; m];
        sol.z_lower = vec![0.0; n];
        sol.z_upper = vec![0.0; n];
    }
    Ok(sol)
}

// ---------------------------------------------------------------------------
// C callbacks
// ---------------------------------------------------------------------------

fn panic_message(e: Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = e.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = e.downcast_ref::<String>() {
        s.clone()
    } else {
        "panic with a non-string payload".to_string()
    }
}

/// Recovers the context and runs `f` with panics caught: a panic is recorded,
/// and this and every later callback then returns false to Ipopt (the
/// intermediate callback so stops the solve).
///
/// # Safety
/// `ud` must be the `Ctx<P>` pointer given to `cnlp_solve`/`cnlp_init_solution`.
unsafe fn guarded<P: Nlp + ?Sized>(
    ud: sys::CNLP_UserDataPtr,
    f: impl FnOnce(&mut Ctx<'_, P>) -> bool,
) -> sys::CNLP_Bool {
    let ctx = &mut *(ud as *mut Ctx<'_, P>);
    if ctx.panic.is_some() {
        return 0;
    }
    match catch_unwind(AssertUnwindSafe(|| f(&mut *ctx))) {
        Ok(ok) => ok as sys::CNLP_Bool,
        Err(e) => {
            ctx.panic = Some(panic_message(e));
            0
        }
    }
}

/// A slice from Ipopt's pointer, empty when `len` is 0 (the pointer may be null).
unsafe fn slice<'a>(p: *const f64, len: usize) -> &'a [f64] {
    if len == 0 || p.is_null() {
        &[]
    } else {
        std::slice::from_raw_parts(p, len)
    }
}

unsafe fn slice_mut<'a>(p: *mut f64, len: usize) -> &'a mut [f64] {
    if len == 0 || p.is_null() {
        &mut []
    } else {
        std::slice::from_raw_parts_mut(p, len)
    }
}

unsafe extern "C" fn cb_sizes<P: Nlp + ?Sized>(
    n: *mut sys::CNLP_Index,
    m: *mut sys::CNLP_Index,
    nnz_jac_g: *mut sys::CNLP_Index,
    nnz_h_lag: *mut sys::CNLP_Index,
    ud: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    guarded::<P>(ud, |c| {
        // Sizes were checked to fit i32 before the solve.
        *n = c.n as i32;
        *m = c.m as i32;
        *nnz_jac_g = c.jac.len() as i32;
        *nnz_h_lag = c.hess.len() as i32;
        true
    })
}

#[allow(clippy::too_many_arguments)]
unsafe extern "C" fn cb_init<P: Nlp + ?Sized>(
    n: sys::CNLP_Index,
    init_x: sys::CNLP_Bool,
    x: *mut sys::CNLP_Number,
    init_z: sys::CNLP_Bool,
    z_l: *mut sys::CNLP_Number,
    z_u: *mut sys::CNLP_Number,
    m: sys::CNLP_Index,
    init_lambda: sys::CNLP_Bool,
    lambda: *mut sys::CNLP_Number,
    ud: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    guarded::<P>(ud, |c| {
        let (n, m) = (n as usize, m as usize);
        if init_x != 0 {
            slice_mut(x, n).copy_from_slice(&c.x0);
        }
        if init_z != 0 {
            slice_mut(z_l, n).fill(0.0);
            slice_mut(z_u, n).fill(0.0);
        }
        if init_lambda != 0 {
            slice_mut(lambda, m).fill(0.0);
        }
        true
    })
}

unsafe extern "C" fn cb_bounds<P: Nlp + ?Sized>(
    n: sys::CNLP_Index,
    x_l: *mut sys::CNLP_Number,
    x_u: *mut sys::CNLP_Number,
    m: sys::CNLP_Index,
    g_l: *mut sys::CNLP_Number,
    g_u: *mut sys::CNLP_Number,
    ud: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    guarded::<P>(ud, |c| {
        let (n, m) = (n as usize, m as usize);
        slice_mut(x_l, n).copy_from_slice(&c.x_lo);
        slice_mut(x_u, n).copy_from_slice(&c.x_hi);
        slice_mut(g_l, m).copy_from_slice(&c.g_lo);
        slice_mut(g_u, m).copy_from_slice(&c.g_hi);
        true
    })
}

#[allow(clippy::too_many_arguments)]
unsafe extern "C" fn cb_scaling<P: Nlp + ?Sized>(
    obj_scaling: *mut sys::CNLP_Number,
    use_x_scaling: *mut sys::CNLP_Bool,
    n: sys::CNLP_Index,
    x_scaling: *mut sys::CNLP_Number,
    use_g_scaling: *mut sys::CNLP_Bool,
    m: sys::CNLP_Index,
    g_scaling: *mut sys::CNLP_Number,
    ud: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    guarded::<P>(ud, |c| {
        *obj_scaling = 1.0;
        *use_x_scaling = 0;
        *use_g_scaling = 0;
        if let Some(s) = &c.scaling {
            *obj_scaling = s.objective;
            if !s.variables.is_empty() {
                slice_mut(x_scaling, n as usize).copy_from_slice(&s.variables);
                *use_x_scaling = 1;
            }
            if !s.constraints.is_empty() && m > 0 {
                slice_mut(g_scaling, m as usize).copy_from_slice(&s.constraints);
                *use_g_scaling = 1;
            }
        }
        true
    })
}

fn remember_x(c: &mut Ctx<'_, impl Nlp + ?Sized>, x: &[f64], new_x: sys::CNLP_Bool) {
    if new_x != 0 {
        c.last_x.copy_from_slice(x);
    }
}

unsafe extern "C" fn cb_eval_f<P: Nlp + ?Sized>(
    n: sys::CNLP_Index,
    x: *const sys::CNLP_Number,
    new_x: sys::CNLP_Bool,
    obj_value: *mut sys::CNLP_Number,
    ud: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    guarded::<P>(ud, |c| {
        let x = slice(x, n as usize);
        remember_x(c, x, new_x);
        let t = Instant::now();
        let f = c.nlp.objective(x);
        c.times.objective_s += t.elapsed().as_secs_f64();
        c.times.objective_calls += 1;
        match f {
            Some(f) => {
                *obj_value = f;
                c.last_f = f;
                true
            }
            None => false,
        }
    })
}

unsafe extern "C" fn cb_eval_grad_f<P: Nlp + ?Sized>(
    n: sys::CNLP_Index,
    x: *const sys::CNLP_Number,
    new_x: sys::CNLP_Bool,
    grad_f: *mut sys::CNLP_Number,
    ud: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    guarded::<P>(ud, |c| {
        let x = slice(x, n as usize);
        remember_x(c, x, new_x);
        let t = Instant::now();
        let ok = c.nlp.gradient(x, slice_mut(grad_f, n as usize));
        c.times.gradient_s += t.elapsed().as_secs_f64();
        c.times.gradient_calls += 1;
        ok
    })
}

unsafe extern "C" fn cb_eval_g<P: Nlp + ?Sized>(
    n: sys::CNLP_Index,
    x: *const sys::CNLP_Number,
    new_x: sys::CNLP_Bool,
    m: sys::CNLP_Index,
    g: *mut sys::CNLP_Number,
    ud: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    guarded::<P>(ud, |c| {
        let x = slice(x, n as usize);
        remember_x(c, x, new_x);
        let g = slice_mut(g, m as usize);
        let t = Instant::now();
        let ok = c.nlp.constraints(x, g);
        c.times.constraints_s += t.elapsed().as_secs_f64();
        c.times.constraints_calls += 1;
        if ok {
            c.last_g.copy_from_slice(g);
        }
        ok
    })
}

/// Writes a sparse structure into Ipopt's row and column arrays (which hold
/// `pairs.len()` entries; the caller checked the count).
unsafe fn write_structure(
    pairs: &[(i32, i32)],
    i_row: *mut sys::CNLP_Index,
    j_col: *mut sys::CNLP_Index,
) {
    if pairs.is_empty() {
        return;
    }
    let rows = std::slice::from_raw_parts_mut(i_row, pairs.len());
    let cols = std::slice::from_raw_parts_mut(j_col, pairs.len());
    for (k, &(r, col)) in pairs.iter().enumerate() {
        rows[k] = r;
        cols[k] = col;
    }
}

#[allow(clippy::too_many_arguments)]
unsafe extern "C" fn cb_eval_jac_g<P: Nlp + ?Sized>(
    n: sys::CNLP_Index,
    x: *const sys::CNLP_Number,
    new_x: sys::CNLP_Bool,
    _m: sys::CNLP_Index,
    nele_jac: sys::CNLP_Index,
    i_row: *mut sys::CNLP_Index,
    j_col: *mut sys::CNLP_Index,
    values: *mut sys::CNLP_Number,
    ud: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    guarded::<P>(ud, |c| {
        let nnz = nele_jac as usize;
        if nnz != c.jac.len() {
            return false;
        }
        if values.is_null() {
            // Structure (called once): no user code.
            write_structure(&c.jac, i_row, j_col);
            return true;
        }
        let x = slice(x, n as usize);
        remember_x(c, x, new_x);
        let t = Instant::now();
        let ok = c.nlp.jacobian_values(x, slice_mut(values, nnz));
        c.times.jacobian_s += t.elapsed().as_secs_f64();
        c.times.jacobian_calls += 1;
        ok
    })
}

#[allow(clippy::too_many_arguments)]
unsafe extern "C" fn cb_eval_h<P: Nlp + ?Sized>(
    n: sys::CNLP_Index,
    x: *const sys::CNLP_Number,
    new_x: sys::CNLP_Bool,
    obj_factor: sys::CNLP_Number,
    m: sys::CNLP_Index,
    lambda: *const sys::CNLP_Number,
    _new_lambda: sys::CNLP_Bool,
    nele_hess: sys::CNLP_Index,
    i_row: *mut sys::CNLP_Index,
    j_col: *mut sys::CNLP_Index,
    values: *mut sys::CNLP_Number,
    ud: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    guarded::<P>(ud, |c| {
        let nnz = nele_hess as usize;
        if nnz != c.hess.len() {
            return false;
        }
        if values.is_null() {
            write_structure(&c.hess, i_row, j_col);
            return true;
        }
        let x = slice(x, n as usize);
        remember_x(c, x, new_x);
        let lambda = slice(lambda, m as usize);
        let t = Instant::now();
        let ok = c
            .nlp
            .hessian_values(x, obj_factor, lambda, slice_mut(values, nnz));
        c.times.hessian_s += t.elapsed().as_secs_f64();
        c.times.hessian_calls += 1;
        ok
    })
}

#[allow(clippy::too_many_arguments)]
unsafe extern "C" fn cb_intermediate<P: Nlp + ?Sized>(
    _alg_mod: sys::CNLP_AlgorithmMode,
    iter_count: sys::CNLP_Index,
    obj_value: sys::CNLP_Number,
    inf_pr: sys::CNLP_Number,
    inf_du: sys::CNLP_Number,
    mu: sys::CNLP_Number,
    d_norm: sys::CNLP_Number,
    _regularization_size: sys::CNLP_Number,
    _alpha_du: sys::CNLP_Number,
    alpha_pr: sys::CNLP_Number,
    _ls_trials: sys::CNLP_Index,
    ud: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    guarded::<P>(ud, |c| {
        let it = Iterate {
            iter: iter_count.max(0) as usize,
            objective: obj_value,
            inf_pr,
            inf_du,
            mu,
            step_norm: d_norm,
            alpha_pr,
            time_s: c.start.elapsed().as_secs_f64(),
        };
        c.history.push(it);
        match c.observer.as_mut() {
            Some(obs) => obs(&it),
            None => true,
        }
    })
}
