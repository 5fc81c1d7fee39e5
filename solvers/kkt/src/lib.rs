//! Issue 28, phase 1: colloc's KKT matrices, as Ipopt hands them to its
//! linear solver, factorized three ways.
//!
//! - [`mumps`]: Debian's MUMPS 5.5 through its C interface, with the
//!   settings of Ipopt 3.11's MUMPS interface (the baseline);
//! - `sparse_lblt` (with `--features faer`): faer's supernodal intranodal
//!   Bunch-Kaufman LBLᵀ;
//! - [`blocktri`]: a block-tridiagonal LDLᵀ of the stage ordering
//!   ([`stage`]), Bunch-Kaufman pivoting inside each diagonal block
//!   ([`dense`]).
//!
//! The matrices come from `tools/kkt/mumps_shim.c` (`MUMPS_SHIM_DUMP=K`):
//! Ipopt's augmented system [W + Σ + δ_x I, Jᵀ; J, -δ_c I] of colloc's
//! equality-constrained NLP, lower triangle, 1-based, "n nnz sym" then
//! "row col value" (duplicates are summed). The `kkt_bench` example times
//! the three on such a file.

pub mod blocktri;
pub mod dense;
pub mod mumps;
#[cfg(feature = "faer")]
pub mod sparse_lblt;
pub mod stage;

use std::fmt;
use std::num::{ParseFloatError, ParseIntError};

/// Why a matrix dump does not read ([`SymCoo::parse`]).
#[derive(Debug, thiserror::Error)]
pub enum ParseError {
    #[error("empty file")]
    Empty,
    #[error("header: {0}")]
    HeaderNumber(ParseIntError),
    #[error("header: want \"n nnz sym\"")]
    HeaderShape,
    #[error("entry {k}: want \"row col value\"")]
    EntryShape { k: usize },
    #[error("entry {k}: {source}")]
    EntryIndex { k: usize, source: ParseIntError },
    #[error("entry {k}: {source}")]
    EntryValue { k: usize, source: ParseFloatError },
    #[error("entry {k}: ({r}, {c}) outside 1..{n}")]
    Outside {
        k: usize,
        r: usize,
        c: usize,
        n: usize,
    },
    #[error("{found} entries, the header says {nnz}")]
    Count { found: usize, nnz: usize },
}

/// Positive, negative and zero (or non-finite) pivots.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Inertia {
    pub pos: usize,
    pub neg: usize,
    pub zero: usize,
}

impl Inertia {
    /// Counts one 1×1 pivot.
    pub fn add_pivot(&mut self, d: f64) {
        if d > 0.0 {
            self.pos += 1;
        } else if d < 0.0 {
            self.neg += 1;
        } else {
            self.zero += 1;
        }
    }
    /// Counts a 2×2 pivot [d11 d21; d21 d22].
    pub fn add_pivot2(&mut self, d11: f64, d21: f64, d22: f64) {
        let det = d11 * d22 - d21 * d21;
        if det < 0.0 {
            self.pos += 1;
            self.neg += 1;
        } else if det > 0.0 && d11 + d22 > 0.0 {
            self.pos += 2;
        } else if det > 0.0 && d11 + d22 < 0.0 {
            self.neg += 2;
        } else {
            self.zero += 2;
        }
    }
}

impl fmt::Display for Inertia {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "({}, {}, {})", self.pos, self.neg, self.zero)
    }
}

/// A symmetric matrix by its lower triangle, 0-based coordinates
/// (duplicates allowed: they add up).
#[derive(Debug, Clone, Default)]
pub struct SymCoo {
    pub n: usize,
    pub row: Vec<usize>,
    pub col: Vec<usize>,
    pub val: Vec<f64>,
}

impl SymCoo {
    /// Reads a dump of `tools/kkt/mumps_shim.c`.
    pub fn parse(text: &str) -> Result<SymCoo, ParseError> {
        let mut lines = text.lines();
        let head: Vec<usize> = lines
            .next()
            .ok_or(ParseError::Empty)?
            .split_whitespace()
            .map(|t| t.parse().map_err(ParseError::HeaderNumber))
            .collect::<Result<_, _>>()?;
        let (n, nnz) = match head[..] {
            [n, nnz, _] => (n, nnz),
            _ => return Err(ParseError::HeaderShape),
        };
        let mut m = SymCoo {
            n,
            ..Default::default()
        };
        for (k, line) in lines.enumerate() {
            let mut t = line.split_whitespace();
            let (Some(r), Some(c), Some(v)) = (t.next(), t.next(), t.next()) else {
                return Err(ParseError::EntryShape { k });
            };
            let index = |s: &str| {
                s.parse::<usize>()
                    .map_err(|e| ParseError::EntryIndex { k, source: e })
            };
            let (r, c) = (index(r)?, index(c)?);
            let v: f64 = v
                .parse()
                .map_err(|e| ParseError::EntryValue { k, source: e })?;
            if r == 0 || c == 0 || r > n || c > n {
                return Err(ParseError::Outside { k, r, c, n });
            }
            // Either triangle on input; lower on storage.
            let (r, c) = if r >= c { (r, c) } else { (c, r) };
            m.row.push(r - 1);
            m.col.push(c - 1);
            m.val.push(v);
        }
        if m.row.len() != nnz {
            return Err(ParseError::Count {
                found: m.row.len(),
                nnz,
            });
        }
        Ok(m)
    }

    pub fn nnz(&self) -> usize {
        self.row.len()
    }

    /// y = A x.
    pub fn mul(&self, x: &[f64], y: &mut [f64]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        for k in 0..self.nnz() {
            let (i, j, v) = (self.row[k], self.col[k], self.val[k]);
            y[i] += v * x[j];
            if i != j {
                y[j] += v * x[i];
            }
        }
    }

    /// ‖A‖_∞ (the largest absolute row sum).
    pub fn norm_inf(&self) -> f64 {
        let mut s = vec![0.0; self.n];
        for k in 0..self.nnz() {
            let (i, j, v) = (self.row[k], self.col[k], self.val[k].abs());
            s[i] += v;
            if i != j {
                s[j] += v;
            }
        }
        s.into_iter().fold(0.0, f64::max)
    }

    /// The normwise backward error of x for A x = b:
    /// ‖b - A x‖_∞ / (‖A‖_∞ ‖x‖_∞ + ‖b‖_∞) (NaN propagates as ∞).
    pub fn residual(&self, x: &[f64], b: &[f64]) -> f64 {
        let mut ax = vec![0.0; self.n];
        self.mul(x, &mut ax);
        let inf = |v: &mut dyn Iterator<Item = f64>| {
            v.fold(0.0f64, |m, a| {
                if a.is_nan() || m.is_nan() {
                    f64::INFINITY
                } else {
                    m.max(a.abs())
                }
            })
        };
        let r = inf(&mut ax.iter().zip(b).map(|(a, b)| b - a));
        let xn = inf(&mut x.iter().copied());
        let bn = inf(&mut b.iter().copied());
        r / (self.norm_inf() * xn + bn)
    }

    /// The number of primal rows of a KKT matrix [H, Jᵀ; J, D] whose D is
    /// diagonal: one past the last column with an entry below the diagonal
    /// (every variable of colloc's NLPs enters a constraint).
    pub fn primal_rows(&self) -> usize {
        (0..self.nnz())
            .filter(|&k| self.row[k] != self.col[k])
            .map(|k| self.col[k] + 1)
            .max()
            .unwrap_or(0)
    }

    /// A deterministic right-hand side with entries in [-1, 1) (a 64-bit
    /// linear congruential generator, Knuth's MMIX constants).
    pub fn test_rhs(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed
            .wrapping_mul(2862933555777941757)
            .wrapping_add(3037000493);
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
            })
            .collect()
    }
}
