//! Shared test instances and independent reference solutions of
//! `min Σ (x_i/a_i)^p  s.t.  R x = t,  0 <= x (<= u)`.
//!
//! Matrices are given by columns, `&[[f64; M]]` (column `i` = the `M`
//! coefficients of variable `i`), as `Matrix::from_columns` takes them. The
//! instances are force sharing among muscles: variables are muscle forces,
//! rows are joints, coefficients moment arms, weights cross-sectional areas.
#![allow(dead_code, clippy::needless_range_loop)]

use colloc_force_sharing::{Matrix, Settings, Solution, Solver, WeightedPNorm};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Sign of each muscle's moment arm at hip (+ flexion), knee (+ extension),
/// ankle (+ dorsiflexion); 0 = does not cross.
pub const PATTERN: [[i8; 3]; 9] = [
    [1, 0, 0],   // iliopsoas
    [-1, -1, 0], // hamstrings
    [1, 1, 0],   // rectus femoris
    [0, -1, -1], // gastrocnemius
    [0, -1, 0],  // biceps femoris, short head
    [0, 1, 0],   // vasti
    [0, 0, 1],   // tibialis anterior
    [0, 0, -1],  // soleus
    [-1, 0, 0],  // gluteus maximus
];

pub struct Instance<const M: usize> {
    pub arms: Vec<[f64; M]>,
    pub areas: Vec<f64>,
    /// The strictly positive forces that generated `moments`.
    pub generating: Vec<f64>,
    pub moments: [f64; M],
}

/// Moment arms 0.01-0.06 m with the anatomical sign pattern, areas
/// 5-60 cm² (in m²), moments from a random positive force vector (0-1500 N).
pub fn realistic(rng: &mut ChaCha8Rng) -> Instance<3> {
    let arms: Vec<[f64; 3]> = PATTERN
        .iter()
        .map(|signs| signs.map(|s| s as f64 * rng.random_range(0.01..0.06)))
        .collect();
    let areas: Vec<f64> = (0..9).map(|_| rng.random_range(5e-4..6e-3)).collect();
    let generating: Vec<f64> = (0..9).map(|_| rng.random_range(1.0..1500.0)).collect();
    let moments = moments_of(&arms, &generating);
    Instance {
        arms,
        areas,
        generating,
        moments,
    }
}

/// `M` rows, `n` variables: each coefficient is 0 with probability
/// `sparsity`, otherwise of random sign and size 0.01-0.06; every variable
/// enters at least one row and every row has entries of both signs. Weights
/// 5e-4-6e-3, right-hand side from a random vector 1-1500.
pub fn random<const M: usize>(rng: &mut ChaCha8Rng, n: usize, sparsity: f64) -> Instance<M> {
    loop {
        let arms: Vec<[f64; M]> = (0..n)
            .map(|_| loop {
                let col: [f64; M] = std::array::from_fn(|_| {
                    if rng.random_bool(sparsity) {
                        0.0
                    } else {
                        let s = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                        s * rng.random_range(0.01..0.06)
                    }
                });
                if col.iter().any(|&v| v != 0.0) {
                    break col;
                }
            })
            .collect();
        let both =
            (0..M).all(|j| arms.iter().any(|c| c[j] > 0.0) && arms.iter().any(|c| c[j] < 0.0));
        if !both {
            continue;
        }
        let areas: Vec<f64> = (0..n).map(|_| rng.random_range(5e-4..6e-3)).collect();
        let generating: Vec<f64> = (0..n).map(|_| rng.random_range(1.0..1500.0)).collect();
        let moments = moments_of(&arms, &generating);
        return Instance {
            arms,
            areas,
            generating,
            moments,
        };
    }
}

pub fn moments_of<const M: usize>(arms: &[[f64; M]], f: &[f64]) -> [f64; M] {
    let mut t = [0.0; M];
    for (r, fi) in arms.iter().zip(f) {
        for j in 0..M {
            t[j] += r[j] * fi;
        }
    }
    t
}

/// A solver with the default settings, or with the polish off.
pub fn solver(p: f64, areas: &[f64], polish: bool) -> Solver {
    let mut settings = Settings::default();
    settings.polish.enabled = polish;
    Solver::new(WeightedPNorm::new(p, areas.to_vec()).unwrap(), settings).unwrap()
}

/// Solves with `arms` as the columns of `R`.
pub fn solve<const M: usize>(solver: &Solver, arms: &[[f64; M]], t: [f64; M]) -> Solution {
    solver.solve(&Matrix::from_columns(arms), &t).unwrap()
}

/// Solves the `M x M` system `m x = v` by Gaussian elimination with partial
/// pivoting; `None` if singular.
pub fn gauss<const M: usize>(mut m: [[f64; M]; M], mut v: [f64; M]) -> Option<[f64; M]> {
    for c in 0..M {
        let piv = (c..M).max_by(|&a, &b| m[a][c].abs().total_cmp(&m[b][c].abs()))?;
        if m[piv][c].abs() < 1e-300 {
            return None;
        }
        m.swap(c, piv);
        v.swap(c, piv);
        for r in c + 1..M {
            let f = m[r][c] / m[c][c];
            for k in c..M {
                m[r][k] -= f * m[c][k];
            }
            v[r] -= f * v[c];
        }
    }
    let mut x = [0.0; M];
    for r in (0..M).rev() {
        let s: f64 = (r + 1..M).map(|k| m[r][k] * x[k]).sum();
        x[r] = (v[r] - s) / m[r][r];
    }
    Some(x)
}

/// Independent reference: a primal log-barrier method for
/// `min Σ (f_i/A_i)^p s.t. R f = T, 0 <= f <= u`, started from the strictly
/// feasible force vector `start` that generated the moments:
/// for t = 1, 0.1, ..., 1e-15, equality-constrained Newton on
/// `Σ (f_i/A_i)^p - t Σ log f_i - t Σ log(u_i - f_i)` with a
/// fraction-to-boundary, backtracking line search. Works in scaled units
/// (`r/ρ`, `T/M`, `A/A_max`).
pub fn barrier_reference<const M: usize>(
    arms: &[[f64; M]],
    areas: &[f64],
    p: f64,
    start: &[f64],
    upper: Option<&[f64]>,
) -> Vec<f64> {
    let n = areas.len();
    let rho = arms.iter().flatten().fold(0.0f64, |m, r| m.max(r.abs()));
    let moments = moments_of(arms, start);
    let big_m = moments.iter().fold(0.0f64, |m, t| m.max(t.abs()));
    let amax = areas.iter().fold(0.0f64, |m, a| m.max(*a));
    let r: Vec<[f64; M]> = arms.iter().map(|row| row.map(|v| v / rho)).collect();
    let a: Vec<f64> = areas.iter().map(|v| v / amax).collect();
    let u: Vec<f64> = match upper {
        Some(u) => u.iter().map(|v| v * rho / big_m).collect(),
        None => vec![f64::INFINITY; n],
    };
    let mut f: Vec<f64> = start.iter().map(|v| v * rho / big_m).collect();
    assert!(
        (0..n).all(|i| f[i] > 0.0 && f[i] < u[i]),
        "start not strictly inside"
    );
    let crossed: Vec<bool> = (0..M).map(|j| r.iter().any(|ri| ri[j] != 0.0)).collect();
    let phi = |f: &[f64], t: f64| -> f64 {
        (0..n)
            .map(|i| {
                let upper_term = if u[i].is_finite() {
                    (u[i] - f[i]).ln()
                } else {
                    0.0
                };
                (f[i] / a[i]).powf(p) - t * f[i].ln() - t * upper_term
            })
            .sum()
    };
    let mut t = 1.0;
    while t > 1e-15 {
        for _ in 0..100 {
            let slack = |i: usize| u[i] - f[i]; // +inf without a bound
            let grad: Vec<f64> = (0..n)
                .map(|i| p * (f[i] / a[i]).powf(p - 1.0) / a[i] - t / f[i] + t / slack(i))
                .collect();
            let hdiag: Vec<f64> = (0..n)
                .map(|i| {
                    p * (p - 1.0) * (f[i] / a[i]).powf(p - 2.0) / (a[i] * a[i])
                        + t / (f[i] * f[i])
                        + t / (slack(i) * slack(i))
                })
                .collect();
            // Δf = -H⁻¹ (grad + Rᵀ nu), R Δf = 0  =>  (R H⁻¹ Rᵀ) nu = -R H⁻¹ grad.
            let mut nm = [[0.0; M]; M];
            let mut rhs = [0.0; M];
            for i in 0..n {
                for j in 0..M {
                    rhs[j] -= r[i][j] * grad[i] / hdiag[i];
                    for k in 0..M {
                        nm[j][k] += r[i][j] * r[i][k] / hdiag[i];
                    }
                }
            }
            for j in 0..M {
                if !crossed[j] {
                    nm[j][j] = 1.0;
                }
            }
            let nu = gauss(nm, rhs).expect("barrier Newton system");
            let df: Vec<f64> = (0..n)
                .map(|i| -(grad[i] + (0..M).map(|j| r[i][j] * nu[j]).sum::<f64>()) / hdiag[i])
                .collect();
            let decrement: f64 = -(0..n).map(|i| grad[i] * df[i]).sum::<f64>();
            if decrement < 1e-22 {
                break;
            }
            let mut step = 1.0f64;
            for i in 0..n {
                if df[i] < 0.0 {
                    step = step.min(0.99 * f[i] / -df[i]);
                } else if df[i] > 0.0 && u[i].is_finite() {
                    step = step.min(0.99 * (u[i] - f[i]) / df[i]);
                }
            }
            let base = phi(&f, t);
            loop {
                let trial: Vec<f64> = (0..n).map(|i| f[i] + step * df[i]).collect();
                if phi(&trial, t) <= base - 1e-4 * step * decrement || step < 1e-12 {
                    f = trial;
                    break;
                }
                step *= 0.5;
            }
        }
        t *= 0.1;
    }
    f.iter().map(|v| v * big_m / rho).collect()
}

/// KKT conditions of `min Σ (f_i/A_i)^p s.t. R f = T, 0 <= f <= u` at `f`:
/// with the free set {1e-6 max f < f_i < (1 - 1e-9) u_i}, the gradients
/// `g_i = p (f_i/A_i)^(p-1) / A_i` must equal `Σ_j r_ij mu_j` for one `mu`
/// (fitted by least squares over the free muscles); muscles at 0 must have
/// `Σ_j r_ij mu_j <= 0` and muscles at their bound `Σ_j r_ij mu_j >= g_i`.
/// Returns (stationarity residual, largest sign violation), both relative to
/// max g.
pub fn kkt_residuals<const M: usize>(
    arms: &[[f64; M]],
    areas: &[f64],
    p: f64,
    f: &[f64],
    upper: Option<&[f64]>,
) -> (f64, f64) {
    let n = f.len();
    let u = |i: usize| upper.map_or(f64::INFINITY, |u| u[i]);
    let fmax = f.iter().fold(0.0f64, |m, v| m.max(*v));
    let at_upper = |i: usize| f[i] >= (1.0 - 1e-9) * u(i);
    let active: Vec<usize> = (0..n)
        .filter(|&i| f[i] > 1e-6 * fmax && !at_upper(i))
        .collect();
    let g: Vec<f64> = (0..n)
        .map(|i| p * (f[i] / areas[i]).powf(p - 1.0) / areas[i])
        .collect();
    let gmax = g.iter().fold(0.0f64, |m, v| m.max(*v));
    // Rows crossed by some active muscle carry a multiplier.
    let used: Vec<usize> = (0..M)
        .filter(|&j| active.iter().any(|&i| arms[i][j] != 0.0))
        .collect();
    let mut nm = [[0.0; M]; M];
    let mut rhs = [0.0; M];
    for j in 0..M {
        if !used.contains(&j) {
            nm[j][j] = 1.0;
        }
    }
    for &i in &active {
        for &j in &used {
            rhs[j] += arms[i][j] * g[i];
            for &k in &used {
                nm[j][k] += arms[i][j] * arms[i][k];
            }
        }
    }
    let mu = gauss(nm, rhs).expect("active moment arms span the used joints");
    let rmu = |i: usize| (0..M).map(|j| arms[i][j] * mu[j]).sum::<f64>();
    let stat = active
        .iter()
        .map(|&i| (g[i] - rmu(i)).abs())
        .fold(0.0, f64::max)
        / gmax;
    let violation = (0..n)
        .filter(|i| !active.contains(i))
        .map(|i| if at_upper(i) { g[i] - rmu(i) } else { rmu(i) })
        .fold(f64::NEG_INFINITY, f64::max)
        / gmax;
    (stat, violation)
}

pub fn max_rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
        / scale
}
