//! The isometric equilibrium of a muscle: the CE length at which the SE and
//! the CE carry the same force, so the CE does not move (eps' = 0).

use super::muscle::{isometric_force, tendon_force};
use super::Model;

impl Model {
    /// CE length at which SE and CE forces balance, F_SE(L, eps) = F_I(g,
    /// eps), for muscle k at muscle-tendon length `length` and calcium g,
    /// found by bisection on [0.3, 2] (F_SE - F_I decreases in eps: the SE
    /// shortens as the CE lengthens); an end of that range if there is no
    /// balance inside it.
    pub fn equilibrium_ce_length(&self, k: usize, length: f64, calcium: f64) -> f64 {
        let m = &self.muscles[k].params;
        let s = &self.smoothing;
        let res = |e: f64| tendon_force(m, s, length, e).0 - isometric_force(m, calcium, e).0;
        let (mut lo, mut hi) = (0.3f64, 2.0f64);
        if res(lo) < 0.0 {
            return lo;
        }
        if res(hi) > 0.0 {
            return hi;
        }
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if res(mid) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }
}
