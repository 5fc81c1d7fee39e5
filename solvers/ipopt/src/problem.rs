//! The NLP's data, gathered and checked before Ipopt is touched, so that the
//! C callbacks only copy.

use colloc_nlp::{Nlp, Scaling};

use crate::error::{BoundArray, IpoptError, ProblemFault, StructureKind};
use crate::start::Start;

/// Ipopt's "infinite" bound (beyond `nlp_upper_bound_inf`, 1e19 by default).
const IPOPT_INF: f64 = 2e19;

/// Sizes, bounds (in Ipopt's convention), start point and structures of an NLP.
pub(crate) struct ProblemData {
    pub n: usize,
    pub m: usize,
    pub x_lo: Vec<f64>,
    pub x_hi: Vec<f64>,
    pub g_lo: Vec<f64>,
    pub g_hi: Vec<f64>,
    /// The start point: the caller's, or else the NLP's initial point.
    pub x0: Vec<f64>,
    pub jac: Vec<(i32, i32)>,
    pub hess: Vec<(i32, i32)>,
    pub scaling: Option<Scaling>,
}

fn invalid(fault: ProblemFault) -> IpoptError {
    IpoptError::InvalidProblem(fault)
}

fn to_index(value: usize, what: &'static str) -> Result<i32, IpoptError> {
    i32::try_from(value).map_err(|_| invalid(ProblemFault::TooLarge { what, value }))
}

/// A bound in Ipopt's convention: at or beyond +-1e19 (or infinite) becomes
/// +-2e19, "no bound".
fn ipopt_bound(v: f64, which: BoundArray, index: usize) -> Result<f64, IpoptError> {
    if v.is_nan() {
        Err(invalid(ProblemFault::NanBound { which, index }))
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
    which: StructureKind,
) -> Result<Vec<(i32, i32)>, IpoptError> {
    pairs
        .iter()
        .enumerate()
        .map(|(entry, &(row, col))| {
            if row >= rows || col >= cols {
                Err(invalid(ProblemFault::StructureOutOfRange {
                    which,
                    entry,
                    row,
                    col,
                    rows,
                    cols,
                }))
            } else {
                // Both fit i32: the sizes were checked.
                Ok((row as i32, col as i32))
            }
        })
        .collect()
}

impl ProblemData {
    /// Reads and checks everything Ipopt will ask for. A `start` replaces
    /// the NLP's initial point (and is checked against the sizes).
    pub fn gather<P: Nlp + ?Sized>(nlp: &P, start: Option<&Start>) -> Result<Self, IpoptError> {
        let n = nlp.num_variables();
        let m = nlp.num_constraints();
        if n == 0 {
            return Err(invalid(ProblemFault::NoVariables));
        }
        to_index(n, "num_variables")?;
        to_index(m, "num_constraints")?;
        if let Some(s) = start {
            s.check(n, m).map_err(IpoptError::InvalidStart)?;
        }
        let (mut x_lo, mut x_hi) = (vec![0.0; n], vec![0.0; n]);
        nlp.variable_bounds(&mut x_lo, &mut x_hi);
        let (mut g_lo, mut g_hi) = (vec![0.0; m], vec![0.0; m]);
        nlp.constraint_bounds(&mut g_lo, &mut g_hi);
        for (which, v) in [
            (BoundArray::VariableLower, &mut x_lo),
            (BoundArray::VariableUpper, &mut x_hi),
            (BoundArray::ConstraintLower, &mut g_lo),
            (BoundArray::ConstraintUpper, &mut g_hi),
        ] {
            for (i, b) in v.iter_mut().enumerate() {
                *b = ipopt_bound(*b, which, i)?;
            }
        }
        let x0 = match start {
            Some(s) => s.x.clone(),
            None => {
                let mut x0 = vec![0.0; n];
                nlp.initial_point(&mut x0);
                x0
            }
        };
        let jac = structure(nlp.jacobian_structure(), m, n, StructureKind::Jacobian)?;
        let hess = structure(nlp.hessian_structure(), n, n, StructureKind::Hessian)?;
        to_index(jac.len(), "Jacobian nonzeros")?;
        to_index(hess.len(), "Hessian nonzeros")?;
        let scaling = nlp.scaling();
        if let Some(s) = &scaling {
            let ok_len = |len: usize, want: usize| len == 0 || len == want;
            if !ok_len(s.variables.len(), n) || !ok_len(s.constraints.len(), m) {
                return Err(invalid(ProblemFault::ScalingLength {
                    variables: s.variables.len(),
                    constraints: s.constraints.len(),
                    n,
                    m,
                }));
            }
        }
        Ok(ProblemData {
            n,
            m,
            x_lo,
            x_hi,
            g_lo,
            g_hi,
            x0,
            jac,
            hess,
            scaling,
        })
    }
}
