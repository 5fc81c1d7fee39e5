//! The mesh study's measures of one scheme's meshes: the state error
//! against the finest mesh, the observed orders, the jumps, and the share
//! of stimulations on a bound.

use super::Row;
use crate::ocp::trajectory::interpolate;
use crate::ocp::{Ocp, Trajectory};

/// The share of the (node, muscle) stimulations within 1e-6 of a bound.
pub(super) fn on_bound(t: &Trajectory, bounds: [f64; 2]) -> f64 {
    let mut on = 0usize;
    let mut all = 0usize;
    for u in &t.controls {
        for &s in u {
            all += 1;
            if (s - bounds[0]).abs() < 1e-6 || (bounds[1] - s).abs() < 1e-6 {
                on += 1;
            }
        }
    }
    if all == 0 {
        0.0
    } else {
        on as f64 / all as f64
    }
}

/// Relative state error of `t` against `reference` (module comment) and the
/// largest joint-angle difference (deg).
pub fn state_error(t: &Trajectory, reference: &Trajectory, joints: usize) -> (f64, f64) {
    let nx = reference.states.first().map_or(0, |x| x.len());
    let mut worst: f64 = 0.0;
    let mut angle: f64 = 0.0;
    for i in 0..nx {
        let r = reference.state_series(i);
        let lo = r.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = r.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let range = (hi - lo).max(1e-3);
        let mut e: f64 = 0.0;
        for (k, &time) in t.time.iter().enumerate() {
            let exact = reference
                .time
                .iter()
                .position(|&tr| (tr - time).abs() <= 1e-12 * (1.0 + time.abs()));
            let v = match exact {
                Some(j) => r[j],
                None => interpolate(&reference.time, &r, time),
            };
            e = e.max((t.states[k][i] - v).abs());
        }
        if !e.is_finite() {
            return (f64::NAN, f64::NAN);
        }
        worst = worst.max(e / range);
        if i < joints {
            angle = angle.max(e.to_degrees());
        }
    }
    (worst, angle)
}

/// The observed order from two errors on two spacings.
pub fn order(e_coarse: f64, e_fine: f64, h_coarse: f64, h_fine: f64) -> Option<f64> {
    let p = (e_coarse / e_fine).ln() / (h_coarse / h_fine).ln();
    (p.is_finite() && e_coarse > 0.0 && e_fine > 0.0).then_some(p)
}

/// Fills the changes, orders, errors and flags of one scheme's rows.
pub(super) fn errors(
    rows: &mut [Row],
    trajectories: &[Option<Trajectory>],
    ocp: &Ocp,
    jump_tol: f64,
) {
    let joints = ocp.model.layout().joints;
    let finest = trajectories.last().and_then(|t| t.as_ref());
    for k in 0..rows.len() {
        if let (Some(t), Some(f)) = (&trajectories[k], finest) {
            let (e, a) = state_error(t, f, joints);
            rows[k].state_error = Some(e);
            rows[k].angle_error_deg = Some(a);
        }
        if k == 0 {
            continue;
        }
        let (hp, hk) = (rows[k - 1].h, rows[k].h);
        if let (Some(jp), Some(jk)) = (rows[k - 1].objective.total, rows[k].objective.total) {
            let d = (jk - jp).abs();
            rows[k].objective_change = Some(d);
            rows[k].jump = d > jump_tol * jk.abs().max(f64::MIN_POSITIVE);
            if let Some(dp) = rows[k - 1].objective_change {
                // d_{k-1} / d_k = (h_{k-2} / h_{k-1})^p for J_h = J + C h^p
                // on meshes refined by a constant ratio.
                rows[k].objective_order = order(dp, d, rows[k - 2].h, hp);
                rows[k].not_falling = d > dp;
            }
        }
        if k + 1 < rows.len() {
            if let (Some(ep), Some(ek)) = (rows[k - 1].state_error, rows[k].state_error) {
                rows[k].state_order = order(ep, ek, hp, hk);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_observed_order_of_a_known_power_law() {
        // e = C h^p: the order is p whatever C and the ratio of the spacings.
        for p in [1.0, 2.0, 4.0] {
            let e = |h: f64| 3.7 * h.powf(p);
            let got = order(e(0.02), e(0.01), 0.02, 0.01).unwrap();
            assert!((got - p).abs() < 1e-12, "{got} vs {p}");
            let got = order(e(0.018), e(0.009 * 0.9), 0.018, 0.0081).unwrap();
            assert!((got - p).abs() < 1e-12, "{got} vs {p}");
        }
        assert_eq!(order(0.0, 1.0, 0.02, 0.01), None);
    }

    fn trajectory(n: usize, f: impl Fn(f64) -> f64) -> Trajectory {
        let time: Vec<f64> = (0..n).map(|i| i as f64 / (n - 1) as f64).collect();
        Trajectory {
            states: time.iter().map(|&t| vec![f(t), 2.0 * f(t)]).collect(),
            controls: time.iter().map(|_| vec![0.0]).collect(),
            time,
        }
    }

    #[test]
    fn state_error_compares_at_the_coarse_nodes_over_the_range() {
        let fine = trajectory(5, |t| t);
        // Off by 0.1 at every node in the first component (range 1), by
        // 0.1 in the second too (range 2): the relative error is 0.1.
        let mut coarse = trajectory(3, |t| t);
        for x in &mut coarse.states {
            x[0] += 0.1;
            x[1] += 0.1;
        }
        let (e, angle) = state_error(&coarse, &fine, 1);
        assert!((e - 0.1).abs() < 1e-12, "{e}");
        assert!((angle - 0.1f64.to_degrees()).abs() < 1e-9, "{angle}");
        assert_eq!(state_error(&fine, &fine, 1), (0.0, 0.0));
    }
}
