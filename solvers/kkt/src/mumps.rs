//! MUMPS 5.5 (Debian's sequential libdmumps_seq) as Ipopt 3.11 calls it:
//! see `mumps.c`. The settings default to what Ipopt passes for colloc's
//! flagship (the shim's `MUMPS_SHIM_STATS=1`): ICNTL(6) 7, ICNTL(7) 0
//! (AMD: the problem file's `mumps_pivot_order` 0), ICNTL(8) 77,
//! ICNTL(14) 1000, CNTL(1) 1e-6.

use crate::SymCoo;
use std::os::raw::{c_double, c_int, c_longlong, c_void};

extern "C" {
    fn kkt_mumps_new(
        n: c_int,
        nnz: c_longlong,
        irn: *mut c_int,
        jcn: *mut c_int,
        a: *mut c_double,
        permuting_scaling: c_int,
        pivot_order: c_int,
        scaling: c_int,
        mem_percent: c_int,
        pivtol: c_double,
        info: *mut c_int,
    ) -> *mut c_void;
    fn kkt_mumps_factor(p: *mut c_void, a: *mut c_double, neg: *mut c_int) -> c_int;
    fn kkt_mumps_solve(p: *mut c_void, rhs: *mut c_double) -> c_int;
    fn kkt_mumps_flops(p: *mut c_void, estimated: *mut c_double, actual: *mut c_double);
    fn kkt_mumps_free(p: *mut c_void);
}

/// A MUMPS call that failed, with its INFO(1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum MumpsError {
    #[error("MUMPS initialization failed: INFO(1) {0}")]
    Initialization(i32),
    #[error("MUMPS analysis failed: INFO(1) {0}")]
    Analysis(i32),
    #[error("MUMPS factorization failed: INFO(1) {0}")]
    Factorization(i32),
    #[error("MUMPS solve failed: INFO(1) {0}")]
    Solve(i32),
}

/// Ipopt's MUMPS options.
#[derive(Debug, Clone, Copy)]
pub struct Settings {
    pub permuting_scaling: i32,
    pub pivot_order: i32,
    pub scaling: i32,
    pub mem_percent: i32,
    pub pivtol: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            permuting_scaling: 7,
            pivot_order: 0,
            scaling: 77,
            mem_percent: 1000,
            pivtol: 1e-6,
        }
    }
}

/// One MUMPS instance, analysed for one pattern (1-based coordinates kept
/// alive here: MUMPS holds the pointers).
pub struct Mumps {
    p: *mut c_void,
    n: usize,
    _irn: Vec<c_int>,
    _jcn: Vec<c_int>,
    a: Vec<f64>,
}

impl Mumps {
    /// Initializes and analyses (JOB -1, then 1) for `a`'s pattern and values.
    pub fn new(a: &SymCoo, s: Settings) -> Result<Mumps, MumpsError> {
        let mut irn: Vec<c_int> = a.row.iter().map(|&r| r as c_int + 1).collect();
        let mut jcn: Vec<c_int> = a.col.iter().map(|&c| c as c_int + 1).collect();
        let mut vals = a.val.clone();
        let mut info = 0;
        // SAFETY: the arrays outlive the instance (moved into it below, heap
        // buffers do not move) and hold nnz entries each.
        let p = unsafe {
            kkt_mumps_new(
                a.n as c_int,
                a.nnz() as c_longlong,
                irn.as_mut_ptr(),
                jcn.as_mut_ptr(),
                vals.as_mut_ptr(),
                s.permuting_scaling,
                s.pivot_order,
                s.scaling,
                s.mem_percent,
                s.pivtol,
                &mut info,
            )
        };
        if p.is_null() {
            return Err(MumpsError::Initialization(info));
        }
        let m = Mumps {
            p,
            n: a.n,
            _irn: irn,
            _jcn: jcn,
            a: vals,
        };
        if info < 0 {
            return Err(MumpsError::Analysis(info));
        }
        Ok(m)
    }

    /// Factorizes the values `val` (the analysed pattern's entry order);
    /// returns the negative pivots (INFOG(12)).
    pub fn factor(&mut self, val: &[f64]) -> Result<usize, MumpsError> {
        self.a.copy_from_slice(val);
        let mut neg = 0;
        // SAFETY: self.a has the analysed nnz entries.
        let info = unsafe { kkt_mumps_factor(self.p, self.a.as_mut_ptr(), &mut neg) };
        if info < 0 {
            return Err(MumpsError::Factorization(info));
        }
        Ok(neg as usize)
    }

    /// Solves in place with the last factorization.
    pub fn solve(&mut self, b: &mut [f64]) -> Result<(), MumpsError> {
        assert_eq!(b.len(), self.n);
        // SAFETY: b has n entries.
        let info = unsafe { kkt_mumps_solve(self.p, b.as_mut_ptr()) };
        if info < 0 {
            return Err(MumpsError::Solve(info));
        }
        Ok(())
    }

    /// Estimated and actual flops of the last factorization.
    pub fn flops(&self) -> (f64, f64) {
        let (mut e, mut a) = (0.0, 0.0);
        // SAFETY: a live instance.
        unsafe { kkt_mumps_flops(self.p, &mut e, &mut a) };
        (e, a)
    }
}

impl Drop for Mumps {
    fn drop(&mut self) {
        // SAFETY: created by kkt_mumps_new, freed once.
        unsafe { kkt_mumps_free(self.p) }
    }
}
