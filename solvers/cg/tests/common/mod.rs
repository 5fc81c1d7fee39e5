//! Test problems with known derivatives (checked against finite differences
//! in `problems.rs`) and a small deterministic random generator.

// Small dense algebra reads best indexed.
#![allow(dead_code, clippy::needless_range_loop)]

use colloc_cg::Problem;

/// SplitMix64: deterministic, no dependency.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [a, b).
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.uniform()
    }
}

/// Dense symmetric positive definite `Q diag(eig) Q'` with `Q` a product of
/// three random Householder reflections; row-major.
pub fn spd_matrix(eig: &[f64], rng: &mut Rng) -> Vec<f64> {
    let n = eig.len();
    let mut q = vec![0.0; n * n];
    for i in 0..n {
        q[i * n + i] = 1.0;
    }
    for _ in 0..3 {
        let v: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0)).collect();
        let vv: f64 = v.iter().map(|a| a * a).sum();
        // q <- q (I - 2 v v' / v'v)
        for r in 0..n {
            let dot: f64 = (0..n).map(|c| q[r * n + c] * v[c]).sum();
            for c in 0..n {
                q[r * n + c] -= 2.0 * dot * v[c] / vv;
            }
        }
    }
    let mut a = vec![0.0; n * n];
    for r in 0..n {
        for c in 0..n {
            a[r * n + c] = (0..n).map(|k| q[r * n + k] * eig[k] * q[c * n + k]).sum();
        }
    }
    // Exact symmetry.
    for r in 0..n {
        for c in 0..r {
            let m = 0.5 * (a[r * n + c] + a[c * n + r]);
            a[r * n + c] = m;
            a[c * n + r] = m;
        }
    }
    a
}

pub fn mat_vec(a: &[f64], x: &[f64], out: &mut [f64]) {
    let n = x.len();
    for r in 0..n {
        out[r] = (0..n).map(|c| a[r * n + c] * x[c]).sum();
    }
}

/// `f(x) = (x - x*)'A(x - x*)/2 + g*'(x - x*)` with box bounds: the
/// gradient at `x*` is `g*`, and `f(x*) = 0`, so the objective's round-off
/// shrinks with the distance to `x*` (no floor on the reachable gradient).
pub struct Quadratic {
    pub a: Vec<f64>,
    pub x_star: Vec<f64>,
    pub g_star: Vec<f64>,
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
    pub r: Vec<f64>,
    pub evals: usize,
}

impl Quadratic {
    /// Unbounded, with minimiser `x_star`.
    pub fn unbounded(a: Vec<f64>, x_star: &[f64]) -> Self {
        let n = x_star.len();
        Quadratic {
            a,
            x_star: x_star.to_vec(),
            g_star: vec![0.0; n],
            lo: vec![f64::NEG_INFINITY; n],
            hi: vec![f64::INFINITY; n],
            r: vec![0.0; n],
            evals: 0,
        }
    }
}

impl Problem for Quadratic {
    fn dimension(&self) -> usize {
        self.x_star.len()
    }
    fn bounds(&self, lo: &mut [f64], hi: &mut [f64]) {
        lo.copy_from_slice(&self.lo);
        hi.copy_from_slice(&self.hi);
    }
    fn cost_gradient(&mut self, x: &[f64], g: &mut [f64]) -> Option<f64> {
        self.evals += 1;
        for i in 0..x.len() {
            self.r[i] = x[i] - self.x_star[i];
        }
        mat_vec(&self.a, &self.r, g);
        let mut f = 0.0;
        for i in 0..x.len() {
            f += (0.5 * g[i] + self.g_star[i]) * self.r[i];
            g[i] += self.g_star[i];
        }
        Some(f)
    }
}

/// Log-spaced eigenvalues from 1 to `cond`.
pub fn log_spaced(n: usize, cond: f64) -> Vec<f64> {
    (0..n)
        .map(|i| cond.powf(i as f64 / (n - 1) as f64))
        .collect()
}

/// The n = 50 strictly convex quadratic with condition number `cond` and a
/// known random minimiser.
pub fn quadratic_50(cond: f64) -> (Quadratic, Vec<f64>) {
    let mut rng = Rng::new(50);
    let n = 50;
    let a = spd_matrix(&log_spaced(n, cond), &mut rng);
    let x_star: Vec<f64> = (0..n).map(|_| rng.range(-2.0, 2.0)).collect();
    (Quadratic::unbounded(a, &x_star), x_star)
}

/// Which bound a variable of [`bound_quadratic`] ends on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Side {
    Lower,
    Upper,
    Free,
}

/// A bound-constrained strictly convex quadratic in n variables whose
/// minimiser has about a third of the variables on their lower bound, a
/// third on their upper bound (with multipliers of at least 0.1, so strict
/// complementarity holds), the rest inside; some bounds are infinite and two
/// variables are fixed (lo = hi). Returns the problem, its minimiser and the
/// side of each variable.
pub fn bound_quadratic(n: usize, cond: f64, seed: u64) -> (Quadratic, Vec<f64>, Vec<Side>) {
    let mut rng = Rng::new(seed);
    let a = spd_matrix(&log_spaced(n, cond), &mut rng);
    let mut lo = vec![-1.0; n];
    let mut hi = vec![1.0; n];
    let mut x_star = vec![0.0; n];
    let mut multiplier = vec![0.0; n];
    let mut side = vec![Side::Free; n];
    for i in 0..n {
        match i % 3 {
            0 => {
                side[i] = Side::Lower;
                x_star[i] = lo[i];
                multiplier[i] = rng.range(0.1, 1.0);
                if i % 2 == 0 {
                    hi[i] = f64::INFINITY;
                }
            }
            1 => {
                x_star[i] = rng.range(-0.9, 0.9);
                if i % 2 == 0 {
                    lo[i] = f64::NEG_INFINITY;
                }
            }
            _ => {
                side[i] = Side::Upper;
                x_star[i] = hi[i];
                multiplier[i] = -rng.range(0.1, 1.0);
                if i % 2 == 0 {
                    lo[i] = f64::NEG_INFINITY;
                }
            }
        }
    }
    // Two fixed variables (lo = hi), any gradient sign.
    for (&i, m) in [n / 2, n / 2 + 1].iter().zip([0.3, -0.3]) {
        lo[i] = 0.25;
        hi[i] = 0.25;
        x_star[i] = 0.25;
        side[i] = Side::Lower;
        multiplier[i] = m;
    }
    let mut q = Quadratic::unbounded(a, &x_star);
    q.g_star = multiplier;
    q.lo = lo;
    q.hi = hi;
    (q, x_star, side)
}

/// Extended Rosenbrock (Moré, Garbow & Hillstrom 1981): the sum over pairs
/// of `100 (x_{2i+1} - x_{2i}^2)^2 + (1 - x_{2i})^2`, minimum 0 at x = 1,
/// optionally with bounds.
pub struct Rosenbrock {
    pub n: usize,
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
    pub evals: usize,
}

impl Rosenbrock {
    pub fn new(n: usize) -> Self {
        assert!(n.is_multiple_of(2));
        Rosenbrock {
            n,
            lo: vec![f64::NEG_INFINITY; n],
            hi: vec![f64::INFINITY; n],
            evals: 0,
        }
    }
    /// The standard start (-1.2, 1, -1.2, 1, ...).
    pub fn start(&self) -> Vec<f64> {
        (0..self.n)
            .map(|i| if i % 2 == 0 { -1.2 } else { 1.0 })
            .collect()
    }
}

impl Problem for Rosenbrock {
    fn dimension(&self) -> usize {
        self.n
    }
    fn bounds(&self, lo: &mut [f64], hi: &mut [f64]) {
        lo.copy_from_slice(&self.lo);
        hi.copy_from_slice(&self.hi);
    }
    fn cost_gradient(&mut self, x: &[f64], g: &mut [f64]) -> Option<f64> {
        self.evals += 1;
        let mut f = 0.0;
        for i in (0..self.n).step_by(2) {
            let (a, b) = (x[i], x[i + 1]);
            let r1 = b - a * a;
            let r2 = 1.0 - a;
            f += 100.0 * r1 * r1 + r2 * r2;
            g[i] = -400.0 * a * r1 - 2.0 * r2;
            g[i + 1] = 200.0 * r1;
        }
        Some(f)
    }
}

/// `f(x) = |x - c|^2 - log(R^2 - |x|^2)`, undefined (None) outside the open
/// ball of radius R; with |c| > R its minimiser is inside, near the surface.
pub struct Ball {
    pub c: Vec<f64>,
    pub radius: f64,
    pub evals: usize,
    pub undefined: usize,
}

impl Ball {
    /// The minimiser: `r c/|c|` with `2 (r - |c|) + 2 r / (R^2 - r^2) = 0`,
    /// solved by bisection.
    pub fn minimiser(&self) -> Vec<f64> {
        let cn = self.c.iter().map(|v| v * v).sum::<f64>().sqrt();
        let r2 = self.radius * self.radius;
        let h = |r: f64| 2.0 * (r - cn) + 2.0 * r / (r2 - r * r);
        let (mut a, mut b) = (0.0, self.radius);
        for _ in 0..200 {
            let m = 0.5 * (a + b);
            if h(m) < 0.0 {
                a = m;
            } else {
                b = m;
            }
        }
        let r = 0.5 * (a + b);
        self.c.iter().map(|v| r * v / cn).collect()
    }
}

impl Problem for Ball {
    fn dimension(&self) -> usize {
        self.c.len()
    }
    fn cost_gradient(&mut self, x: &[f64], g: &mut [f64]) -> Option<f64> {
        self.evals += 1;
        let xx: f64 = x.iter().map(|v| v * v).sum();
        let room = self.radius * self.radius - xx;
        if room <= 0.0 {
            self.undefined += 1;
            return None;
        }
        let mut f = -room.ln();
        for i in 0..x.len() {
            let e = x[i] - self.c[i];
            f += e * e;
            g[i] = 2.0 * e + 2.0 * x[i] / room;
        }
        Some(f)
    }
}

/// Smoothing "control" problem: n controls in [0, 1], the output `K u`
/// (K a discrete low-pass kernel) tracks a target with both silent and
/// saturated stretches, plus a small effort term. Many bounds are active
/// at the solution, as for muscle stimulations.
pub struct Tracking {
    pub n: usize,
    pub target: Vec<f64>,
    pub effort: f64,
    pub ku: Vec<f64>,
    pub r: Vec<f64>,
    pub evals: usize,
}

impl Tracking {
    pub fn new(n: usize) -> Self {
        let target = (0..n)
            .map(|i| {
                let s = i as f64 / n as f64;
                1.6 * (2.0 * std::f64::consts::PI * s).sin() - 0.2
            })
            .collect();
        Tracking {
            n,
            target,
            effort: 1e-3,
            ku: vec![0.0; n],
            r: vec![0.0; n],
            evals: 0,
        }
    }
    fn kernel(d: usize) -> f64 {
        (-(d as f64) / 4.0).exp()
    }
    const WIDTH: usize = 12;
}

impl Problem for Tracking {
    fn dimension(&self) -> usize {
        self.n
    }
    fn bounds(&self, lo: &mut [f64], hi: &mut [f64]) {
        lo.fill(0.0);
        hi.fill(1.0);
    }
    fn cost_gradient(&mut self, u: &[f64], g: &mut [f64]) -> Option<f64> {
        self.evals += 1;
        let n = self.n;
        // (K u)_i = sum_{j <= i, i - j < WIDTH} k(i - j) u_j / 4
        for i in 0..n {
            let mut s = 0.0;
            for j in i.saturating_sub(Self::WIDTH - 1)..=i {
                s += Self::kernel(i - j) * u[j] / 4.0;
            }
            self.ku[i] = s;
            self.r[i] = s - self.target[i];
        }
        let mut f = 0.0;
        for i in 0..n {
            f += 0.5 * self.r[i] * self.r[i] + 0.5 * self.effort * u[i] * u[i];
        }
        for j in 0..n {
            let mut s = self.effort * u[j];
            for i in j..(j + Self::WIDTH).min(n) {
                s += Self::kernel(i - j) / 4.0 * self.r[i];
            }
            g[j] = s;
        }
        Some(f)
    }
}

/// Central-difference check of a problem's gradient at `x`: the largest
/// relative error `|g - fd| / max(1, |g|)`.
pub fn gradient_error<P: Problem>(p: &mut P, x: &[f64]) -> f64 {
    let n = x.len();
    let mut g = vec![0.0; n];
    let mut scratch = vec![0.0; n];
    p.cost_gradient(x, &mut g)
        .expect("defined at the check point");
    let mut worst = 0.0f64;
    let mut xp = x.to_vec();
    for i in 0..n {
        let h = 1e-6 * x[i].abs().max(1.0);
        xp[i] = x[i] + h;
        let fp = p.cost_gradient(&xp, &mut scratch).unwrap();
        xp[i] = x[i] - h;
        let fm = p.cost_gradient(&xp, &mut scratch).unwrap();
        xp[i] = x[i];
        let fd = (fp - fm) / (2.0 * h);
        worst = worst.max((g[i] - fd).abs() / g[i].abs().max(1.0));
    }
    worst
}

/// The KKT residual of a box-constrained point: the projected gradient's
/// infinity norm recomputed from scratch, and whether every bound holds.
pub fn kkt(x: &[f64], g: &[f64], lo: &[f64], hi: &[f64]) -> (f64, bool) {
    let mut worst = 0.0f64;
    let mut inside = true;
    for i in 0..x.len() {
        inside &= lo[i] <= x[i] && x[i] <= hi[i];
        let binding = (x[i] == lo[i] && g[i] > 0.0) || (x[i] == hi[i] && g[i] < 0.0);
        if !binding {
            worst = worst.max(g[i].abs());
        }
    }
    (worst, inside)
}
