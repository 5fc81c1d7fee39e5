//! The collocation points and defect equations of each scheme.
//!
//! ```text
//!   trapezoidal:      x_{i+1} - x_i - h/2 (f_i + f_{i+1}) = 0
//!   Hermite-Simpson:  x_m - (x_i + x_{i+1})/2 - h/8 (f_i - f_{i+1}) = 0
//!                     x_{i+1} - x_i - h/6 (f_i + 4 f_m + f_{i+1}) = 0
//! ```
//!
//! (separated form: the midpoint states and controls are variables). Each
//! point carries the quadrature weight of the running cost that matches its
//! scheme (trapezoid, Simpson).

use super::Scheme;

/// One collocation point.
#[derive(Debug, Clone)]
pub struct Point {
    pub time: f64,
    /// Offset of x_p in the NLP variables; u_p follows it.
    pub offset: usize,
    /// Quadrature weight of the running cost.
    pub weight: f64,
    /// Whether this point is a grid node (not a midpoint).
    pub is_node: bool,
    /// Reference angles and velocities at this point.
    pub x_ref: Vec<f64>,
}

/// A defect block: sum_p a_p x_p + sum_p b_p f(x_p, u_p) = 0.
#[derive(Debug, Clone)]
pub(super) struct Defect {
    pub x_terms: Vec<(usize, f64)>,
    pub f_terms: Vec<(usize, f64)>,
}

/// The points' times, quadrature weights and node flags, in time order, and
/// the defect blocks over them, for the node times `grid`.
pub(super) fn points_and_defects(
    scheme: Scheme,
    grid: &[f64],
) -> (Vec<(f64, f64, bool)>, Vec<Defect>) {
    let nodes = grid.len();
    let mut points = Vec::new();
    let mut defects = Vec::new();
    match scheme {
        Scheme::Trapezoidal => {
            for i in 0..nodes {
                let mut w = 0.0;
                if i > 0 {
                    w += 0.5 * (grid[i] - grid[i - 1]);
                }
                if i + 1 < nodes {
                    w += 0.5 * (grid[i + 1] - grid[i]);
                }
                points.push((grid[i], w, true));
            }
            for i in 0..nodes - 1 {
                let h = grid[i + 1] - grid[i];
                defects.push(Defect {
                    x_terms: vec![(i, -1.0), (i + 1, 1.0)],
                    f_terms: vec![(i, -0.5 * h), (i + 1, -0.5 * h)],
                });
            }
        }
        Scheme::HermiteSimpson => {
            // points: node 0, mid 0, node 1, mid 1, ..., node N-1
            for i in 0..nodes {
                let mut w = 0.0;
                if i > 0 {
                    w += (grid[i] - grid[i - 1]) / 6.0;
                }
                if i + 1 < nodes {
                    w += (grid[i + 1] - grid[i]) / 6.0;
                }
                points.push((grid[i], w, true));
                if i + 1 < nodes {
                    let h = grid[i + 1] - grid[i];
                    points.push((0.5 * (grid[i] + grid[i + 1]), 4.0 * h / 6.0, false));
                }
            }
            for i in 0..nodes - 1 {
                let h = grid[i + 1] - grid[i];
                let (a, m, b) = (2 * i, 2 * i + 1, 2 * i + 2);
                defects.push(Defect {
                    x_terms: vec![(m, 1.0), (a, -0.5), (b, -0.5)],
                    f_terms: vec![(a, -h / 8.0), (b, h / 8.0)],
                });
                defects.push(Defect {
                    x_terms: vec![(a, -1.0), (b, 1.0)],
                    f_terms: vec![(a, -h / 6.0), (m, -4.0 * h / 6.0), (b, -h / 6.0)],
                });
            }
        }
    }
    (points, defects)
}
