//! The solve driver: checks, then one Ipopt run under the process-wide lock.

use std::ffi::{c_void, CString};
use std::sync::atomic::AtomicBool;
use std::sync::Mutex;
use std::time::Instant;

use colloc_nlp::{Iterate, Nlp};
use ipopt_sys as sys;

use crate::callbacks::{self as cb, Ctx, Observer};
use crate::check::checked_options;
use crate::error::{CreationFault, IpoptError};
use crate::options::Options;
use crate::problem::ProblemData;
use crate::solution::IpoptSolution;
use crate::start::Start;
use crate::status::SolveStatus;
use crate::value::OptionValue;

/// MUMPS (and so Ipopt here) is not thread-safe: one solve at a time per process.
static IPOPT_LOCK: Mutex<()> = Mutex::new(());

/// One Ipopt solve, configured step by step:
///
/// ```no_run
/// # fn demo<P: colloc_nlp::Nlp>(nlp: &mut P, previous: &colloc_ipopt::IpoptSolution)
/// #     -> Result<(), colloc_ipopt::IpoptError> {
/// use std::sync::atomic::AtomicBool;
/// use colloc_ipopt::{Options, Solver, Start};
/// static STOP: AtomicBool = AtomicBool::new(false); // set by a Ctrl-C handler
/// let options = Options::new().with("print_level", 0);
/// let start = Start::from_solution(previous);
/// let sol = Solver::new(&options).start(&start).stop_flag(&STOP).solve(nlp)?;
/// # Ok(()) }
/// ```
///
/// `options` are applied over [`Options::defaults`] (and, for a start with
/// multipliers, over [`Start::warm_start_options`]); every option is checked
/// before Ipopt is touched. If `nlp.scaling()` is `Some`, its factors are
/// given to Ipopt and `nlp_scaling_method user-scaling` is set unless
/// `options` set `nlp_scaling_method`. Solves in one process are serialised
/// by a global lock.
pub struct Solver<'a> {
    options: &'a Options,
    start: Option<&'a Start>,
    observer: Option<Observer<'a>>,
    stop: Option<&'a AtomicBool>,
}

impl<'a> Solver<'a> {
    /// A cold solve with `options`, no observer, no stop flag.
    pub fn new(options: &'a Options) -> Self {
        Solver {
            options,
            start: None,
            observer: None,
            stop: None,
        }
    }

    /// Starts from `start` instead of the NLP's initial point; with
    /// multipliers, a warm start.
    pub fn start(mut self, start: &'a Start) -> Self {
        self.start = Some(start);
        self
    }

    /// Calls `observer` with every iterate; the solve stops (status
    /// `User_Requested_Stop`) when it returns false.
    pub fn observer(mut self, observer: &'a mut (dyn FnMut(&Iterate) -> bool + 'a)) -> Self {
        self.observer = Some(observer);
        self
    }

    /// Stops the solve at its next iteration once `flag` is true (it may be
    /// set from another thread or a signal handler). The status is then
    /// `User_Requested_Stop` and the solution holds the last iterate, point
    /// and multipliers. The flag is read after the observer, so an observer
    /// that sets it stops the solve at the iterate it saw.
    pub fn stop_flag(mut self, flag: &'a AtomicBool) -> Self {
        self.stop = Some(flag);
        self
    }

    /// Runs Ipopt on `nlp`. Any Ipopt status comes back as `Ok` (check
    /// `status.is_success()`); `Err` means Ipopt never iterated: a refused
    /// option, an unusable problem or start, or a failed set-up.
    pub fn solve<P: Nlp + ?Sized>(self, nlp: &mut P) -> Result<IpoptSolution, IpoptError> {
        let mut opts = checked_options(&self.options.effective_with_start(self.start))?;
        let data = ProblemData::gather(nlp, self.start)?;
        if data.scaling.is_some() && self.options.get("nlp_scaling_method").is_none() {
            opts.push(("nlp_scaling_method".into(), "user-scaling".into()));
        }
        let mut ctx = Ctx::new(nlp, data);
        ctx.start = self.start;
        ctx.observer = self.observer.map(|o| o as Observer<'_>);
        ctx.stop = self.stop;
        let _lock = IPOPT_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        run(&mut ctx, &opts)
    }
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

/// Creates the Ipopt problem with the callbacks for `P`.
fn create_problem<P: Nlp + ?Sized>() -> Result<ProblemGuard, IpoptError> {
    let mut raw: sys::CNLP_ProblemPtr = std::ptr::null_mut();
    // SAFETY: all callbacks are given; they are monomorphised for P and only
    // ever receive the user-data pointer, which points to a `Ctx<P>` during
    // every call that can reach them (`cnlp_init_solution`, `cnlp_solve`).
    let created = unsafe {
        sys::cnlp_create_problem(
            &mut raw,
            0,
            Some(cb::cb_sizes::<P>),
            Some(cb::cb_init::<P>),
            Some(cb::cb_bounds::<P>),
            Some(cb::cb_eval_f::<P>),
            Some(cb::cb_eval_g::<P>),
            Some(cb::cb_eval_grad_f::<P>),
            Some(cb::cb_eval_jac_g::<P>),
            Some(cb::cb_eval_h::<P>),
            Some(cb::cb_scaling::<P>),
        )
    };
    let problem = ProblemGuard(raw);
    if created != sys::CNLP_CreateProblemStatus_CNLP_SUCCESS || raw.is_null() {
        return Err(IpoptError::ProblemCreation(CreationFault::Create(
            created as i32,
        )));
    }
    // SAFETY: the problem is live.
    unsafe { sys::cnlp_set_intermediate_callback(raw, Some(cb::cb_intermediate::<P>)) };
    Ok(problem)
}

/// Hands one (checked) option to Ipopt, whose own check must agree.
fn add_option(problem: &ProblemGuard, name: &str, value: &OptionValue) -> Result<(), IpoptError> {
    let rejected = || crate::check::rejected(name, value);
    let key = CString::new(name).map_err(|_| rejected())?;
    // SAFETY: the problem is live; the strings outlive the calls (Ipopt copies them).
    let ok = unsafe {
        match value {
            OptionValue::Str(s) => {
                let val = CString::new(s.as_str()).map_err(|_| rejected())?;
                sys::cnlp_add_str_option(problem.0, key.as_ptr(), val.as_ptr())
            }
            OptionValue::Num(v) => sys::cnlp_add_num_option(problem.0, key.as_ptr(), *v),
            OptionValue::Int(v) => sys::cnlp_add_int_option(problem.0, key.as_ptr(), *v),
        }
    };
    if ok == 0 {
        Err(rejected())
    } else {
        Ok(())
    }
}

/// One Ipopt run on `ctx` (the caller holds the lock).
fn run<P: Nlp + ?Sized>(
    ctx: &mut Ctx<'_, P>,
    opts: &[(String, OptionValue)],
) -> Result<IpoptSolution, IpoptError> {
    let problem = create_problem::<P>()?;
    for (name, value) in opts {
        add_option(&problem, name, value)?;
    }
    let ud = ctx as *mut Ctx<'_, P> as *mut c_void;
    let (n, m) = (ctx.data.n, ctx.data.m);
    // SAFETY: problem live, ud valid (nothing else touches `ctx` until the
    // solve is over); the solution arrays have lengths n and m once
    // cnlp_init_solution has run (it calls our sizes and init callbacks).
    unsafe {
        if sys::cnlp_init_solution(problem.0, ud) == 0 {
            return Err(IpoptError::ProblemCreation(CreationFault::InitSolution));
        }
        // A NaN sentinel tells whether Ipopt wrote a final point.
        let data = sys::cnlp_get_solver_data(problem.0);
        std::slice::from_raw_parts_mut(data.x, n).fill(f64::NAN);
    }
    let started = Instant::now();
    // SAFETY: as above; Ipopt calls the callbacks on this thread only, and
    // `ctx` is reached through `ud` alone until cnlp_solve returns.
    let result = unsafe {
        (*(ud as *mut Ctx<'_, P>)).started = started;
        sys::cnlp_solve(problem.0, ud)
    };
    let solve_time_s = started.elapsed().as_secs_f64();
    // SAFETY: the arrays belong to the problem (alive until `problem` drops)
    // and have lengths n (x, bound multipliers) and m (g, lambda).
    let arrays = unsafe { copy_arrays(&result, n, m) };
    drop(problem);
    Ok(collect(ctx, arrays, &result, solve_time_s))
}

/// Ipopt's final arrays, copied: x, z_lower, z_upper, lambda, g.
struct Arrays {
    x: Vec<f64>,
    z_lower: Vec<f64>,
    z_upper: Vec<f64>,
    lambda: Vec<f64>,
    g: Vec<f64>,
}

/// # Safety
/// Each non-null pointer in `result` must point to its length (n for x and
/// the bound multipliers, m for g and lambda) of initialised values.
unsafe fn copy_arrays(result: &sys::CNLP_SolveResult, n: usize, m: usize) -> Arrays {
    let copy = |p: *const f64, len: usize| -> Vec<f64> {
        if len == 0 || p.is_null() {
            Vec::new()
        } else {
            std::slice::from_raw_parts(p, len).to_vec()
        }
    };
    Arrays {
        x: copy(result.data.x, n),
        z_lower: copy(result.data.mult_x_L, n),
        z_upper: copy(result.data.mult_x_U, n),
        lambda: copy(result.data.mult_g, m),
        g: copy(result.g, m),
    }
}

/// The solution from Ipopt's arrays, or, if Ipopt wrote no final point, from
/// the last values the callbacks saw.
fn collect<P: Nlp + ?Sized>(
    ctx: &mut Ctx<'_, P>,
    a: Arrays,
    result: &sys::CNLP_SolveResult,
    solve_time_s: f64,
) -> IpoptSolution {
    let (n, m) = (ctx.data.n, ctx.data.m);
    let finalized = a.x.len() == n && a.x.iter().all(|v| !v.is_nan());
    let last = ctx.history.last().copied();
    let mut sol = IpoptSolution {
        status: SolveStatus::from_code(result.status),
        x: a.x,
        lambda: a.lambda,
        z_lower: a.z_lower,
        z_upper: a.z_upper,
        g: a.g,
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
    sol
}
