//! Block-tridiagonal LDLᵀ of a symmetric matrix in a [`Stages`] order:
//!
//! ```text
//!   A = [S_0 Cᵀ_0; C_0 A_1 Cᵀ_1; ...],  S_{k+1} = A_{k+1} - C_k S_k⁻¹ Cᵀ_k,
//! ```
//!
//! each Schur complement S_k factorized densely by Bunch-Kaufman
//! ([`BunchKaufman`]). C_k is sparse and touches few rows of block k + 1
//! (the interface: the next defects' multipliers, the next controls), so
//! S_k is factorized bordered by those rows of C_k, [S_k Cᵀ_k(I); C_k(I) 0],
//! eliminating S_k's rows only: the border's corner then holds
//! -C_k(I) S_k⁻¹ Cᵀ_k(I), added to S_{k+1}'s interface × interface corner. The inertia is the sum of the blocks'
//! (a congruence: Sylvester's law).
//!
//! Pivoting is restricted to each diagonal block: the factorization is
//! only as stable as the blocks S_k are well conditioned. A KKT matrix is
//! nonsingular without its stage blocks being so (a block of multipliers
//! whose constraints involve only the previous block's variables is
//! singular), so a partition must keep each constraint with the variables
//! it is solved for; [`Stages::new`] does, and the residual of each solve
//! tells whether it held.

use crate::dense::BunchKaufman;
use crate::stage::Stages;
use crate::{Inertia, SymCoo};

/// Where an entry of the original lower triangle goes.
#[derive(Debug, Clone, Copy)]
enum Dest {
    /// Into block k's dense matrix at this (row, column).
    Diag(usize, usize, usize),
    /// Into coupling block k's values at this index.
    Coupling(usize, usize),
}

/// The coupling C_k (rows of block k + 1, columns of block k) by rows.
#[derive(Debug, Clone, Default)]
struct Coupling {
    /// The rows of block k + 1 with entries (local), ascending.
    rows: Vec<usize>,
    /// Row rows[a]'s entries are ptr[a]..ptr[a + 1].
    ptr: Vec<usize>,
    /// Local column in block k.
    col: Vec<usize>,
}

/// The symbolic part: order, blocks, and where each entry goes.
#[derive(Debug, Clone)]
pub struct BlockTri {
    pub stages: Stages,
    dest: Vec<Dest>,
    coupling: Vec<Coupling>,
}

/// A numerical factorization.
#[derive(Debug, Clone)]
pub struct BlockTriFactor {
    blocks: Vec<BunchKaufman>,
    /// C_k's values, in its (row, entry) order.
    cval: Vec<Vec<f64>>,
}

impl BlockTri {
    /// Analyzes the pattern of `a` in the order `stages`.
    pub fn new(a: &SymCoo, stages: Stages) -> BlockTri {
        let nb = stages.blocks();
        let mut dest = Vec::with_capacity(a.nnz());
        // Coupling entries as (block, local row, local col, entry).
        let mut cent: Vec<Vec<(usize, usize, usize)>> = vec![Vec::new(); nb];
        for k in 0..a.nnz() {
            let (p, q) = (stages.iperm[a.row[k]], stages.iperm[a.col[k]]);
            let (hi, lo) = (p.max(q), p.min(q));
            let (bh, bl) = (stages.block_of(hi), stages.block_of(lo));
            let (sh, sl) = (stages.starts[bh], stages.starts[bl]);
            if bh == bl {
                dest.push(Dest::Diag(bh, hi - sh, lo - sl));
            } else {
                assert_eq!(
                    bh,
                    bl + 1,
                    "entry ({hi}, {lo}) outside the block tridiagonal"
                );
                dest.push(Dest::Coupling(bl, usize::MAX));
                cent[bl].push((hi - sh, lo - sl, k));
            }
        }
        let mut coupling = Vec::with_capacity(nb);
        for (bl, mut e) in cent.into_iter().enumerate() {
            e.sort_unstable();
            let mut c = Coupling {
                ptr: vec![0],
                ..Default::default()
            };
            for (idx, &(r, col, k)) in e.iter().enumerate() {
                if c.rows.last() != Some(&r) {
                    if !c.rows.is_empty() {
                        c.ptr.push(idx);
                    }
                    c.rows.push(r);
                }
                c.col.push(col);
                dest[k] = Dest::Coupling(bl, idx);
            }
            c.ptr.push(e.len());
            if c.rows.is_empty() {
                c.ptr = vec![0];
            }
            coupling.push(c);
        }
        BlockTri {
            stages,
            dest,
            coupling,
        }
    }

    fn size(&self, k: usize) -> usize {
        self.stages.starts[k + 1] - self.stages.starts[k]
    }

    /// Rows of the largest block and of the largest interface.
    pub fn largest(&self) -> (usize, usize) {
        let b = (0..self.stages.blocks())
            .map(|k| self.size(k))
            .max()
            .unwrap_or(0);
        let i = self
            .coupling
            .iter()
            .map(|c| c.rows.len())
            .max()
            .unwrap_or(0);
        (b, i)
    }

    /// Flops of a factorization: per block those of eliminating m rows
    /// of an (m + ni)-row matrix, Σ_j 2·(rows below j)²/2 ≈ m³/3 + m² ni + m ni².
    pub fn flops(&self) -> f64 {
        let mut f = 0.0;
        for k in 0..self.stages.blocks() {
            let m = self.size(k) as f64;
            let ni = self.coupling[k].rows.len() as f64;
            f += m * m * m / 3.0 + m * m * ni + m * ni * ni;
        }
        f
    }

    /// Factorizes the values `val` (in `a`'s entry order).
    pub fn factor(&self, val: &[f64]) -> BlockTriFactor {
        let nb = self.stages.blocks();
        // Block k stored bordered: its order plus its interface rows.
        let ld = |k: usize| self.size(k) + self.coupling[k].rows.len();
        let mut dense: Vec<Vec<f64>> = (0..nb).map(|k| vec![0.0; ld(k) * ld(k)]).collect();
        let mut cval: Vec<Vec<f64>> = self
            .coupling
            .iter()
            .map(|c| vec![0.0; c.col.len()])
            .collect();
        for (d, &v) in self.dest.iter().zip(val) {
            match *d {
                Dest::Diag(b, i, j) => dense[b][i + j * ld(b)] += v,
                Dest::Coupling(b, i) => cval[b][i] += v,
            }
        }
        let mut blocks = Vec::with_capacity(nb);
        let mut dense = dense.into_iter();
        let mut next = dense.next();
        for k in 0..nb {
            let (m, l) = (self.size(k), ld(k));
            let c = &self.coupling[k];
            let mut mat = next.take().unwrap();
            for a in 0..c.rows.len() {
                for e in c.ptr[a]..c.ptr[a + 1] {
                    mat[(m + a) + c.col[e] * l] += cval[k][e];
                }
            }
            let mut bk = BunchKaufman::default();
            bk.factor_bordered(l, m, mat);
            next = dense.next();
            if let Some(s) = next.as_mut() {
                let l1 = ld(k + 1);
                for a in 0..c.rows.len() {
                    for b in 0..=a {
                        s[c.rows[a] + c.rows[b] * l1] += bk.trailing(a, b);
                    }
                }
            }
            bk.compact();
            blocks.push(bk);
        }
        BlockTriFactor { blocks, cval }
    }
}

impl BlockTriFactor {
    pub fn inertia(&self) -> Inertia {
        let mut r = Inertia::default();
        for b in &self.blocks {
            let i = b.inertia();
            r.pos += i.pos;
            r.neg += i.neg;
            r.zero += i.zero;
        }
        r
    }

    /// Solves A x = b in place (original order).
    pub fn solve(&self, sym: &BlockTri, b: &mut [f64]) {
        let st = &sym.stages;
        let n = b.len();
        let mut y: Vec<f64> = (0..n).map(|p| b[st.perm[p]]).collect();
        let mut w = vec![0.0; self.blocks.iter().map(|b| b.m).max().unwrap_or(0)];
        let nb = self.blocks.len();
        // Forward: w_k = S_k⁻¹ (b_k - C_{k-1} w_{k-1}), kept in y.
        for k in 0..nb {
            let (s0, s1) = (st.starts[k], st.starts[k + 1]);
            if k > 0 {
                let c = &sym.coupling[k - 1];
                let sp = st.starts[k - 1];
                let (prev, cur) = y.split_at_mut(s0);
                for a in 0..c.rows.len() {
                    let mut t = 0.0;
                    for e in c.ptr[a]..c.ptr[a + 1] {
                        t += self.cval[k - 1][e] * prev[sp + c.col[e]];
                    }
                    cur[c.rows[a]] -= t;
                }
            }
            self.blocks[k].solve(&mut y[s0..s1], &mut w);
        }
        // Backward: x_k = w_k - S_k⁻¹ Cᵀ_k x_{k+1}.
        let mut t = vec![0.0; w.len()];
        for k in (0..nb.saturating_sub(1)).rev() {
            let (s0, s1) = (st.starts[k], st.starts[k + 1]);
            let m = s1 - s0;
            let c = &sym.coupling[k];
            t[..m].iter_mut().for_each(|v| *v = 0.0);
            for a in 0..c.rows.len() {
                let xa = y[s1 + c.rows[a]];
                for e in c.ptr[a]..c.ptr[a + 1] {
                    t[c.col[e]] += self.cval[k][e] * xa;
                }
            }
            self.blocks[k].solve(&mut t[..m], &mut w);
            for i in 0..m {
                y[s0 + i] -= t[i];
            }
        }
        for p in 0..n {
            b[st.perm[p]] = y[p];
        }
    }
}
