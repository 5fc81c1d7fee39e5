//! faer's sparse intranodal Bunch-Kaufman LBLᵀ (supernodal, AMD ordering):
//! Bunch-Kaufman pivoting within each supernode only, no delayed pivots.
//! faer gives no inertia; it is counted here from B's 1×1 and 2×2 blocks.

use crate::{Inertia, SymCoo};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::lblt::factor::LbltParams;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, supernodal::SupernodalIntranodeLbltRef, CholeskySymbolicParams,
    SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMat, Triplet};
use faer::{Conj, MatMut, Par, Side, Spec};

/// Why the analysis failed ([`FaerLblt::new`]).
#[derive(Debug, thiserror::Error)]
pub enum FaerError {
    /// faer refused the pattern or its analysis (faer's error, as its
    /// `Debug` prints it).
    #[error("{0}")]
    Faer(String),
    #[error("entry lost in compression")]
    EntryLost,
    #[error("faer chose a simplicial LDLᵀ (no pivoting)")]
    Simplicial,
}

/// The symbolic analysis, for one pattern.
pub struct FaerLblt {
    symbolic: SymbolicCholesky<usize>,
    /// The matrix in compressed columns (lower triangle), and for each
    /// original entry its position among the compressed values.
    a: SparseColMat<usize, f64>,
    slot: Vec<usize>,
    supernodes: usize,
}

/// A numerical factorization.
pub struct FaerLbltFactor {
    l: Vec<f64>,
    subdiag: Vec<f64>,
    fwd: Vec<usize>,
    inv: Vec<usize>,
}

impl FaerLblt {
    pub fn new(a: &SymCoo) -> Result<FaerLblt, FaerError> {
        // Compress with each entry's index as its value, to learn where
        // each original entry lands (duplicates: the last one; the values
        // are then summed by hand in `factor`).
        let trip: Vec<Triplet<usize, usize, f64>> = (0..a.nnz())
            .map(|k| Triplet::new(a.row[k], a.col[k], 0.0))
            .collect();
        let mut m = SparseColMat::<usize, f64>::try_new_from_triplets(a.n, a.n, &trip)
            .map_err(|e| FaerError::Faer(format!("{e:?}")))?;
        let mut slot = vec![0; a.nnz()];
        {
            let (sym, _) = m.as_ref().parts();
            let cp = sym.col_ptr();
            let ri = sym.row_idx();
            for k in 0..a.nnz() {
                let (i, j) = (a.row[k], a.col[k]);
                let col = &ri[cp[j]..cp[j + 1]];
                slot[k] = cp[j] + col.binary_search(&i).map_err(|_| FaerError::EntryLost)?;
            }
        }
        m.val_mut().iter_mut().for_each(|v| *v = 0.0);
        let symbolic = factorize_symbolic_cholesky(
            m.symbolic(),
            Side::Lower,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams {
                supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
                ..Default::default()
            },
        )
        .map_err(|e| FaerError::Faer(format!("{e:?}")))?;
        let supernodes = match symbolic.raw() {
            SymbolicCholeskyRaw::Supernodal(s) => s.n_supernodes(),
            SymbolicCholeskyRaw::Simplicial(_) => return Err(FaerError::Simplicial),
        };
        Ok(FaerLblt {
            symbolic,
            a: m,
            slot,
            supernodes,
        })
    }

    pub fn supernodes(&self) -> usize {
        self.supernodes
    }

    /// Entries of L (the supernodes' dense blocks).
    pub fn factor_entries(&self) -> usize {
        self.symbolic.len_val()
    }

    pub fn factor(&mut self, val: &[f64]) -> FaerLbltFactor {
        let n = self.a.nrows();
        let v = self.a.val_mut();
        v.iter_mut().for_each(|x| *x = 0.0);
        for (k, &x) in val.iter().enumerate() {
            v[self.slot[k]] += x;
        }
        let mut f = FaerLbltFactor {
            l: vec![0.0; self.symbolic.len_val()],
            subdiag: vec![0.0; n],
            fwd: vec![0; n],
            inv: vec![0; n],
        };
        let params: Spec<LbltParams, f64> = Default::default();
        let mut mem = MemBuffer::new(
            self.symbolic
                .factorize_numeric_intranode_lblt_scratch::<f64>(Par::Seq, params),
        );
        self.symbolic.factorize_numeric_intranode_lblt(
            &mut f.l,
            &mut f.subdiag,
            &mut f.fwd,
            &mut f.inv,
            self.a.as_ref(),
            Side::Lower,
            Par::Seq,
            MemStack::new(&mut mem),
            params,
        );
        f
    }
}

impl FaerLbltFactor {
    fn lblt<'a>(
        &'a self,
        s: &'a FaerLblt,
    ) -> faer::sparse::linalg::cholesky::IntranodeLbltRef<'a, usize, f64> {
        // SAFETY: fwd and inv are the inverse permutations faer wrote.
        let perm =
            unsafe { faer::perm::PermRef::new_unchecked(&self.fwd, &self.inv, self.fwd.len()) };
        faer::sparse::linalg::cholesky::IntranodeLbltRef::new(
            &s.symbolic,
            &self.l,
            &self.subdiag,
            perm,
        )
    }

    /// From B's blocks: a 2×2 block where the subdiagonal is nonzero.
    pub fn inertia(&self, s: &FaerLblt) -> Inertia {
        let SymbolicCholeskyRaw::Supernodal(sym) = s.symbolic.raw() else {
            unreachable!()
        };
        // SAFETY: as in `lblt`.
        let perm =
            unsafe { faer::perm::PermRef::new_unchecked(&self.fwd, &self.inv, self.fwd.len()) };
        let f = SupernodalIntranodeLbltRef::new(sym, &self.l, &self.subdiag, perm);
        let mut r = Inertia::default();
        for k in 0..sym.n_supernodes() {
            let sn = f.supernode(k);
            let b = sn.val();
            let size = b.ncols();
            let sub = &self.subdiag[sn.start()..sn.start() + size];
            let mut i = 0;
            while i < size {
                if sub[i] == 0.0 {
                    r.add_pivot(b[(i, i)]);
                    i += 1;
                } else {
                    r.add_pivot2(b[(i, i)], sub[i], b[(i + 1, i + 1)]);
                    i += 2;
                }
            }
        }
        r
    }

    pub fn solve(&self, s: &FaerLblt, b: &mut [f64]) {
        let n = b.len();
        let lblt = self.lblt(s);
        let mut mem = MemBuffer::new(s.symbolic.solve_in_place_scratch::<f64>(1, Par::Seq));
        let rhs = MatMut::from_column_major_slice_mut(b, n, 1);
        lblt.solve_in_place_with_conj(Conj::No, rhs, Par::Seq, MemStack::new(&mut mem));
    }
}
