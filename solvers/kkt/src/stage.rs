//! The stage ordering of a collocation KKT matrix and its block-tridiagonal
//! partition.
//!
//! colloc's variables are in time order, point after point ([x_p, u_p]),
//! and every constraint couples neighbouring points only (the defects) or
//! lies within one (the force-velocity residuals). Putting each
//! constraint's multiplier right after the last variable it involves
//! interleaves the two and makes the matrix banded; cutting that order
//! where no entry reaches over a whole block makes it block tridiagonal.
//! Nothing here reads colloc's layout: both come from the sparsity
//! pattern, so they hold for either scheme and any grid.

use crate::SymCoo;

/// A symmetric permutation and a partition of the permuted rows into
/// blocks such that every entry lies in a diagonal block or in one of the
/// blocks just below it.
#[derive(Debug, Clone)]
pub struct Stages {
    /// perm[p]: the original row at position p.
    pub perm: Vec<usize>,
    /// iperm[i]: the position of original row i.
    pub iperm: Vec<usize>,
    /// Block k is positions starts[k]..starts[k + 1].
    pub starts: Vec<usize>,
}

impl Stages {
    /// The stage ordering of the KKT matrix `a` with `nx` primal rows (the
    /// variables first, in time order, then the multipliers), cut into
    /// blocks of at least `min_block` rows.
    pub fn new(a: &SymCoo, nx: usize, min_block: usize) -> Stages {
        let n = a.n;
        // last[r]: the last variable that constraint r involves.
        let mut last = vec![None::<usize>; n];
        for k in 0..a.nnz() {
            let (i, j) = (a.row[k], a.col[k]);
            if i >= nx && j < nx {
                last[i] = Some(last[i].map_or(j, |l: usize| l.max(j)));
            }
        }
        let mut after: Vec<Vec<usize>> = vec![Vec::new(); nx + 1];
        for r in nx..n {
            after[last[r].unwrap_or(nx)].push(r);
        }
        let mut perm = Vec::with_capacity(n);
        for i in 0..nx {
            perm.push(i);
            perm.extend_from_slice(&after[i]);
        }
        perm.extend_from_slice(&after[nx]);
        Self::with_order(a, perm, min_block)
    }

    /// Cuts a given order into blocks: greedily, each block as small as
    /// block tridiagonality allows but at least `min_block` rows.
    pub fn with_order(a: &SymCoo, perm: Vec<usize>, min_block: usize) -> Stages {
        let n = a.n;
        assert_eq!(perm.len(), n);
        let mut iperm = vec![usize::MAX; n];
        for (p, &i) in perm.iter().enumerate() {
            iperm[i] = p;
        }
        assert!(iperm.iter().all(|&p| p < n), "not a permutation");
        // first[p]: the leftmost column of permuted row p.
        let mut first: Vec<usize> = (0..n).collect();
        for k in 0..a.nnz() {
            let (p, q) = (iperm[a.row[k]], iperm[a.col[k]]);
            let (hi, lo) = (p.max(q), p.min(q));
            first[hi] = first[hi].min(lo);
        }
        // reach[s]: one past the last row with an entry left of s.
        let mut last_by_first = vec![0usize; n + 1];
        for p in 0..n {
            last_by_first[first[p]] = last_by_first[first[p]].max(p + 1);
        }
        let mut reach = vec![0usize; n + 1];
        for s in 1..=n {
            reach[s] = reach[s - 1].max(last_by_first[s - 1]);
        }
        let min_block = min_block.max(1);
        let mut starts = vec![0, min_block.min(n)];
        while *starts.last().unwrap() < n {
            let s = *starts.last().unwrap();
            let next = reach[s].max(s + min_block).min(n);
            starts.push(next);
        }
        starts.dedup();
        Stages {
            perm,
            iperm,
            starts,
        }
    }

    pub fn blocks(&self) -> usize {
        self.starts.len() - 1
    }

    /// The block of position p.
    pub fn block_of(&self, p: usize) -> usize {
        self.starts.partition_point(|&s| s <= p) - 1
    }

    /// The half bandwidth of the permuted matrix (the largest p - q over
    /// its entries).
    pub fn bandwidth(&self, a: &SymCoo) -> usize {
        (0..a.nnz())
            .map(|k| self.iperm[a.row[k]].abs_diff(self.iperm[a.col[k]]))
            .max()
            .unwrap_or(0)
    }
}
