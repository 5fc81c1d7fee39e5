//! The isometric equilibrium of a muscle: the CE length at which the SE and
//! the CE carry the same force, so the CE does not move (eps' = 0).

use super::muscle::{isometric_force, length_tension, parallel_force, tendon_force};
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
            if mid == lo || mid == hi {
                // Adjacent doubles: no further step would change lo or hi.
                break;
            }
            if res(mid) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }
}

impl Model {
    /// Calcium and CE length of muscle k at which it carries the total force
    /// `force` = F_SE + F_PE + F_DE at muscle-tendon length `length` and
    /// lengthening velocity `length_velocity`, with its CE isometric
    /// (F_SE = F_I, eps' = 0): the SE stretch gives the CE length, the
    /// isometric force the active state q(g) (7) and so g. A force the
    /// passive parts already carry gives calcium 0; one beyond the CE's
    /// maximum gives calcium 1; both with the CE in equilibrium there.
    pub fn isometric_state_carrying(
        &self,
        k: usize,
        length: f64,
        length_velocity: f64,
        force: f64,
    ) -> (f64, f64) {
        let m = &self.muscles[k].params;
        let s = &self.smoothing;
        let passive = parallel_force(m, s, length).0 + m.damping * length_velocity;
        let tendon = force - passive;
        let at = |g: f64| (g, self.equilibrium_ce_length(k, length, g));
        if tendon <= 0.0 {
            return at(0.0);
        }
        // F_SE decreases in eps.
        let (mut lo, mut hi) = (0.3f64, 2.0f64);
        if tendon_force(m, s, length, lo).0 < tendon {
            return at(1.0);
        }
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if mid == lo || mid == hi {
                break;
            }
            if tendon_force(m, s, length, mid).0 > tendon {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let ce = 0.5 * (lo + hi);
        let q = tendon / (m.max_isometric_force * length_tension(m, ce).0);
        // q(g) = 1 - 0.995 exp(-b1 g), q(0) = 0.005.
        if q <= 0.005 {
            at(0.0)
        } else if q >= 1.0 - 0.995 * (-m.active_state_rate).exp() {
            at(1.0)
        } else {
            ((0.995 / (1.0 - q)).ln() / m.active_state_rate, ce)
        }
    }
}
