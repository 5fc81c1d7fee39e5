//! The C callbacks Ipopt calls, and the context they reach through Ipopt's
//! user-data pointer. Every callback runs the NLP's code with panics caught
//! (a panic must not unwind into C).

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use colloc_nlp::{EvalTimes, Iterate, Nlp};
use ipopt_sys as sys;

use crate::problem::ProblemData;
use crate::start::Start;

/// An observer of iterates: returns false to stop the solve.
pub(crate) type Observer<'a> = &'a mut (dyn FnMut(&Iterate) -> bool + 'a);

/// Everything the C callbacks need; passed to Ipopt as the user-data pointer.
pub(crate) struct Ctx<'a, P: ?Sized> {
    pub nlp: &'a mut P,
    pub data: ProblemData,
    /// The caller's start, for its multipliers (its x is `data.x0`).
    pub start: Option<&'a Start>,
    pub observer: Option<Observer<'a>>,
    /// Set by the caller (from any thread) to stop at the next iteration.
    pub stop: Option<&'a AtomicBool>,
    pub started: Instant,
    pub times: EvalTimes,
    pub history: Vec<Iterate>,
    pub panic: Option<String>,
    pub last_x: Vec<f64>,
    pub last_f: f64,
    pub last_g: Vec<f64>,
}

impl<'a, P: Nlp + ?Sized> Ctx<'a, P> {
    pub fn new(nlp: &'a mut P, data: ProblemData) -> Self {
        Ctx {
            nlp,
            start: None,
            observer: None,
            stop: None,
            started: Instant::now(),
            times: EvalTimes::default(),
            history: Vec::new(),
            panic: None,
            last_x: data.x0.clone(),
            last_f: f64::NAN,
            last_g: vec![f64::NAN; data.m],
            data,
        }
    }
}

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
/// `ud` must be the `Ctx<P>` pointer given to `cnlp_solve` or
/// `cnlp_init_solution`, alive and not otherwise borrowed during the call.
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
///
/// # Safety
/// Unless null or `len` is 0, `p` must point to `len` initialised values
/// that stay valid and unmodified for `'a`.
unsafe fn slice<'a>(p: *const f64, len: usize) -> &'a [f64] {
    if len == 0 || p.is_null() {
        &[]
    } else {
        std::slice::from_raw_parts(p, len)
    }
}

/// A mutable slice from Ipopt's pointer, empty when `len` is 0 (the pointer
/// may be null).
///
/// # Safety
/// Unless null or `len` is 0, `p` must point to `len` values that nothing
/// else reads or writes for `'a`.
unsafe fn slice_mut<'a>(p: *mut f64, len: usize) -> &'a mut [f64] {
    if len == 0 || p.is_null() {
        &mut []
    } else {
        std::slice::from_raw_parts_mut(p, len)
    }
}

/// Ipopt asks for the sizes.
///
/// # Safety
/// Called by Ipopt only, with `ud` the `Ctx<P>` given to `cnlp_solve` or
/// `cnlp_init_solution` (alive and not otherwise borrowed during the call),
/// and every array pointer valid for the length Ipopt passes with it.
pub(crate) unsafe extern "C" fn cb_sizes<P: Nlp + ?Sized>(
    n: *mut sys::CNLP_Index,
    m: *mut sys::CNLP_Index,
    nnz_jac_g: *mut sys::CNLP_Index,
    nnz_h_lag: *mut sys::CNLP_Index,
    ud: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    guarded::<P>(ud, |c| {
        // Sizes were checked to fit i32 before the solve.
        *n = c.data.n as i32;
        *m = c.data.m as i32;
        *nnz_jac_g = c.data.jac.len() as i32;
        *nnz_h_lag = c.data.hess.len() as i32;
        true
    })
}

/// Ipopt asks for the start point and, when `init_z` / `init_lambda` are
/// set (a warm start, or `cnlp_init_solution`), the start multipliers.
///
/// # Safety
/// Called by Ipopt only, with `ud` the `Ctx<P>` given to `cnlp_solve` or
/// `cnlp_init_solution` (alive and not otherwise borrowed during the call),
/// and every array pointer valid for the length Ipopt passes with it.
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe extern "C" fn cb_init<P: Nlp + ?Sized>(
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
            slice_mut(x, n).copy_from_slice(&c.data.x0);
        }
        // Multipliers the start does not give begin at zero.
        let given = |v: Option<&Vec<f64>>, out: &mut [f64]| match v {
            Some(v) => out.copy_from_slice(v),
            None => out.fill(0.0),
        };
        let start = c.start;
        if init_z != 0 {
            given(start.and_then(|s| s.z_lower.as_ref()), slice_mut(z_l, n));
            given(start.and_then(|s| s.z_upper.as_ref()), slice_mut(z_u, n));
        }
        if init_lambda != 0 {
            given(start.and_then(|s| s.lambda.as_ref()), slice_mut(lambda, m));
        }
        true
    })
}

/// Ipopt asks for the bounds.
///
/// # Safety
/// Called by Ipopt only, with `ud` the `Ctx<P>` given to `cnlp_solve` or
/// `cnlp_init_solution` (alive and not otherwise borrowed during the call),
/// and every array pointer valid for the length Ipopt passes with it.
pub(crate) unsafe extern "C" fn cb_bounds<P: Nlp + ?Sized>(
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
        slice_mut(x_l, n).copy_from_slice(&c.data.x_lo);
        slice_mut(x_u, n).copy_from_slice(&c.data.x_hi);
        slice_mut(g_l, m).copy_from_slice(&c.data.g_lo);
        slice_mut(g_u, m).copy_from_slice(&c.data.g_hi);
        true
    })
}

/// Ipopt asks for the user scaling (with `nlp_scaling_method user-scaling`).
///
/// # Safety
/// Called by Ipopt only, with `ud` the `Ctx<P>` given to `cnlp_solve` or
/// `cnlp_init_solution` (alive and not otherwise borrowed during the call),
/// and every array pointer valid for the length Ipopt passes with it.
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe extern "C" fn cb_scaling<P: Nlp + ?Sized>(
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
        if let Some(s) = &c.data.scaling {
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

/// Ipopt asks for the objective.
///
/// # Safety
/// Called by Ipopt only, with `ud` the `Ctx<P>` given to `cnlp_solve` or
/// `cnlp_init_solution` (alive and not otherwise borrowed during the call),
/// and every array pointer valid for the length Ipopt passes with it.
pub(crate) unsafe extern "C" fn cb_eval_f<P: Nlp + ?Sized>(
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

/// Ipopt asks for the objective gradient.
///
/// # Safety
/// Called by Ipopt only, with `ud` the `Ctx<P>` given to `cnlp_solve` or
/// `cnlp_init_solution` (alive and not otherwise borrowed during the call),
/// and every array pointer valid for the length Ipopt passes with it.
pub(crate) unsafe extern "C" fn cb_eval_grad_f<P: Nlp + ?Sized>(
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

/// Ipopt asks for the constraint values.
///
/// # Safety
/// Called by Ipopt only, with `ud` the `Ctx<P>` given to `cnlp_solve` or
/// `cnlp_init_solution` (alive and not otherwise borrowed during the call),
/// and every array pointer valid for the length Ipopt passes with it.
pub(crate) unsafe extern "C" fn cb_eval_g<P: Nlp + ?Sized>(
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

/// Writes a sparse structure into Ipopt's row and column arrays.
///
/// # Safety
/// Unless `pairs` is empty, `i_row` and `j_col` must each point to
/// `pairs.len()` writable entries (the callers check Ipopt's count).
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

/// Ipopt asks for the Jacobian structure (`values` null) or values.
///
/// # Safety
/// Called by Ipopt only, with `ud` the `Ctx<P>` given to `cnlp_solve` or
/// `cnlp_init_solution` (alive and not otherwise borrowed during the call),
/// and every array pointer valid for the length Ipopt passes with it.
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe extern "C" fn cb_eval_jac_g<P: Nlp + ?Sized>(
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
        if nnz != c.data.jac.len() {
            return false;
        }
        if values.is_null() {
            // Structure (called once): no user code.
            write_structure(&c.data.jac, i_row, j_col);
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

/// Ipopt asks for the Hessian structure (`values` null) or values.
///
/// # Safety
/// Called by Ipopt only, with `ud` the `Ctx<P>` given to `cnlp_solve` or
/// `cnlp_init_solution` (alive and not otherwise borrowed during the call),
/// and every array pointer valid for the length Ipopt passes with it.
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe extern "C" fn cb_eval_h<P: Nlp + ?Sized>(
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
        if nnz != c.data.hess.len() {
            return false;
        }
        if values.is_null() {
            write_structure(&c.data.hess, i_row, j_col);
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

/// Ipopt reports an iterate; returning false stops the solve
/// (`User_Requested_Stop`): when the observer says so, or the stop flag is set.
///
/// # Safety
/// Called by Ipopt only, with `ud` the `Ctx<P>` given to `cnlp_solve` or
/// `cnlp_init_solution` (alive and not otherwise borrowed during the call),
/// and every array pointer valid for the length Ipopt passes with it.
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe extern "C" fn cb_intermediate<P: Nlp + ?Sized>(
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
            time_s: c.started.elapsed().as_secs_f64(),
        };
        c.history.push(it);
        let go_on = match c.observer.as_mut() {
            Some(obs) => obs(&it),
            None => true,
        };
        // The flag is read after the observer, so an observer that sets it
        // stops the solve at this iterate.
        go_on && !c.stop.is_some_and(|f| f.load(Ordering::SeqCst))
    })
}
