//! Dense symmetric-indefinite LDLᵀ with Bunch-Kaufman pivoting (LAPACK's
//! `dsytf2`, lower triangle), with the interchanges applied to the whole
//! rows so that the result is one permutation: Pᵀ A P = L D Lᵀ, D of 1×1
//! and 2×2 blocks. Column-major storage, only the lower triangle is read.

use crate::Inertia;

/// (1 + √17) / 8, Bunch and Kaufman's constant: it bounds the element
/// growth of each step by (1 + 1/α) ≈ 2.57.
const ALPHA: f64 = 0.640_388_203_202_208;

/// A factorization Pᵀ A P = L D Lᵀ of an m × m symmetric matrix, in place,
/// or of its leading m rows and columns within a larger ld × ld matrix
/// (a border, whose trailing block then holds the Schur complement).
#[derive(Debug, Clone, Default)]
pub struct BunchKaufman {
    pub m: usize,
    /// The stored matrix's order (its leading dimension), m or more.
    pub ld: usize,
    /// Column-major m × m: L strictly below the diagonal (unit diagonal
    /// implied), D on the diagonal and, for a 2×2 block starting at k, its
    /// off-diagonal at (k+1, k) (where L has 0).
    pub a: Vec<f64>,
    /// perm[i]: the original row at position i.
    pub perm: Vec<usize>,
    /// two[k]: a 2×2 block of D starts at k.
    pub two: Vec<bool>,
}

impl BunchKaufman {
    /// Factorizes the m × m matrix `a` (column-major, lower triangle read,
    /// overwritten). Never fails: a zero column gives a zero pivot, which
    /// counts in the inertia's zeros and makes [`Self::solve`] produce
    /// non-finite numbers.
    pub fn factor_in_place(&mut self, m: usize, a: Vec<f64>) {
        self.factor_bordered(m, m, a)
    }

    /// Eliminates the leading `p` rows and columns of the ld × ld matrix
    /// `a`, pivoting among them only: afterwards its trailing (ld - p)
    /// block is A₂₂ - A₂₁ A₁₁⁻¹ A₁₂ (lower triangle) and the factor
    /// describes A₁₁.
    pub fn factor_bordered(&mut self, ld: usize, p: usize, a: Vec<f64>) {
        assert_eq!(a.len(), ld * ld);
        assert!(p <= ld);
        let m = ld;
        self.m = p;
        self.ld = ld;
        self.a = a;
        self.perm.clear();
        self.perm.extend(0..p);
        self.two.clear();
        self.two.resize(p, false);
        let a = &mut self.a;
        let mut k = 0;
        while k < p {
            let Some((kp, kstep)) = choose_pivot(a, m, p, k) else {
                // A zero column among the candidates: a zero pivot (the
                // border's entries in it stay, unscaled).
                k += 1;
                continue;
            };
            let kk = k + kstep - 1;
            if kp != kk {
                swap_sym(a, m, kk, kp);
                self.perm.swap(kk, kp);
            }
            if kstep == 1 {
                eliminate_one(a, m, k);
            } else {
                self.two[k] = true;
                eliminate_two(a, m, k);
            }
            k += kstep;
        }
    }

    /// The trailing (ld - m) block's lower triangle at (i, j), i ≥ j
    /// (after [`Self::factor_bordered`]: the Schur complement).
    pub fn trailing(&self, i: usize, j: usize) -> f64 {
        self.a[(self.m + i) + (self.m + j) * self.ld]
    }

    /// Drops the border: keeps the leading m × m factor only.
    pub fn compact(&mut self) {
        if self.ld == self.m {
            return;
        }
        let (m, ld) = (self.m, self.ld);
        let mut a = Vec::with_capacity(m * m);
        for j in 0..m {
            a.extend_from_slice(&self.a[j * ld..j * ld + m]);
        }
        self.a = a;
        self.ld = m;
    }

    /// Positive, negative and zero eigenvalues of A (those of D, by
    /// Sylvester's law of inertia).
    pub fn inertia(&self) -> Inertia {
        let (m, ld) = (self.m, self.ld);
        let mut r = Inertia::default();
        let mut k = 0;
        while k < m {
            let d11 = self.a[k + k * ld];
            if self.two[k] {
                let (d21, d22) = (self.a[k + 1 + k * ld], self.a[k + 1 + (k + 1) * ld]);
                let det = d11 * d22 - d21 * d21;
                if det < 0.0 {
                    r.pos += 1;
                    r.neg += 1;
                } else if d11 + d22 > 0.0 {
                    r.pos += 2;
                } else {
                    r.neg += 2;
                }
                k += 2;
            } else {
                r.add_pivot(d11);
                k += 1;
            }
        }
        r
    }

    /// Solves A x = b in place; `w` is scratch of length m.
    pub fn solve(&self, b: &mut [f64], w: &mut [f64]) {
        let (m, ld) = (self.m, self.ld);
        let a = &self.a;
        for i in 0..m {
            w[i] = b[self.perm[i]];
        }
        // L y = w (L's column k starts below the 2×2 block's second row).
        let mut k = 0;
        while k < m {
            let s = if self.two[k] { 2 } else { 1 };
            for c in k..k + s {
                let y = w[c];
                if y != 0.0 {
                    for i in k + s..m {
                        w[i] -= a[i + c * ld] * y;
                    }
                }
            }
            k += s;
        }
        // D z = y
        let mut k = 0;
        while k < m {
            if self.two[k] {
                let (d11, d21, d22) = (a[k + k * ld], a[k + 1 + k * ld], a[k + 1 + (k + 1) * ld]);
                let det = d11 * d22 - d21 * d21;
                let (y1, y2) = (w[k], w[k + 1]);
                w[k] = (d22 * y1 - d21 * y2) / det;
                w[k + 1] = (d11 * y2 - d21 * y1) / det;
                k += 2;
            } else {
                w[k] /= a[k + k * ld];
                k += 1;
            }
        }
        // Lᵀ x = z, from the last block back.
        let mut k = m;
        while k > 0 {
            let s = if k >= 2 && self.two[k - 2] { 2 } else { 1 };
            let k0 = k - s;
            for c in k0..k {
                let col = &a[c * ld..c * ld + m];
                let mut t = 0.0;
                for i in k..m {
                    t += col[i] * w[i];
                }
                w[c] -= t;
            }
            k = k0;
        }
        for i in 0..m {
            b[self.perm[i]] = w[i];
        }
    }
}

/// Bunch and Kaufman's choice at step `k` among the leading `p` of the
/// m × m matrix `a`: the row to bring to k (or k+1) and the block's size
/// (1 or 2); None for a zero column.
fn choose_pivot(a: &[f64], m: usize, p: usize, k: usize) -> Option<(usize, usize)> {
    let at = |i: usize, j: usize| i + j * m;
    let absakk = a[at(k, k)].abs();
    let (mut imax, mut colmax) = (k, 0.0f64);
    for i in k + 1..p {
        let v = a[at(i, k)].abs();
        if v > colmax {
            colmax = v;
            imax = i;
        }
    }
    if absakk.max(colmax) == 0.0 {
        return None;
    }
    if absakk >= ALPHA * colmax {
        return Some((k, 1));
    }
    let mut rowmax = 0.0f64;
    for j in k..imax {
        rowmax = rowmax.max(a[at(imax, j)].abs());
    }
    for i in imax + 1..p {
        rowmax = rowmax.max(a[at(i, imax)].abs());
    }
    Some(if absakk >= ALPHA * colmax * (colmax / rowmax) {
        (k, 1)
    } else if a[at(imax, imax)].abs() >= ALPHA * rowmax {
        (imax, 1)
    } else {
        (imax, 2)
    })
}

/// Eliminates with the 1×1 pivot at (k, k): updates the trailing lower
/// triangle and scales column k below the diagonal into L's.
fn eliminate_one(a: &mut [f64], m: usize, k: usize) {
    let at = |i: usize, j: usize| i + j * m;
    let d = a[at(k, k)];
    let r = 1.0 / d;
    for j in k + 1..m {
        let f = a[at(j, k)];
        if f != 0.0 {
            let fr = f * r;
            let (head, tail) = a.split_at_mut(at(0, j));
            let lk = &head[at(j, k)..at(m, k)];
            let cj = &mut tail[j..m];
            for (c, l) in cj.iter_mut().zip(lk) {
                *c -= fr * l;
            }
        }
    }
    for i in k + 1..m {
        a[at(i, k)] *= r;
    }
}

/// Eliminates with the 2×2 pivot at rows and columns k, k+1: updates the
/// trailing lower triangle and turns columns k, k+1 below the block into
/// L's.
fn eliminate_two(a: &mut [f64], m: usize, k: usize) {
    let at = |i: usize, j: usize| i + j * m;
    let (d11, d21, d22) = (a[at(k, k)], a[at(k + 1, k)], a[at(k + 1, k + 1)]);
    let det = d11 * d22 - d21 * d21;
    let (e11, e21, e22) = (d22 / det, -d21 / det, d11 / det);
    for j in k + 2..m {
        let (w1, w2) = (a[at(j, k)], a[at(j, k + 1)]);
        // row j of L = w D⁻¹
        let (l1, l2) = (w1 * e11 + w2 * e21, w1 * e21 + w2 * e22);
        if l1 == 0.0 && l2 == 0.0 {
            continue;
        }
        let (head, tail) = a.split_at_mut(at(0, j));
        let c1 = &head[at(j, k)..at(m, k)];
        let c2 = &head[at(j, k + 1)..at(m, k + 1)];
        for ((c, x1), x2) in tail[j..m].iter_mut().zip(c1).zip(c2) {
            *c -= x1 * l1 + x2 * l2;
        }
    }
    for i in k + 2..m {
        let (w1, w2) = (a[at(i, k)], a[at(i, k + 1)]);
        a[at(i, k)] = w1 * e11 + w2 * e21;
        a[at(i, k + 1)] = w1 * e21 + w2 * e22;
    }
}

/// Symmetric interchange of rows and columns p < q of the lower-stored
/// matrix, including the already computed columns of L (rows p and q of
/// columns 0..p).
fn swap_sym(a: &mut [f64], m: usize, p: usize, q: usize) {
    let at = |i: usize, j: usize| i + j * m;
    for j in 0..p {
        a.swap(at(p, j), at(q, j));
    }
    for i in q + 1..m {
        a.swap(at(i, p), at(i, q));
    }
    for j in p + 1..q {
        a.swap(at(j, p), at(q, j));
    }
    a.swap(at(p, p), at(q, q));
}
