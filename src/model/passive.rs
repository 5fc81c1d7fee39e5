//! Passive joint structures: the elastic moment (15) and the damping (16).

use super::real::Real;

crate::choice::choice_enum! {
    /// Which angular velocity the damping (16) of a joint acts on: "the
    /// angular velocity of the limb" read as the joint's own (relative)
    /// velocity, or as the distal segment's absolute velocity (the sum of the
    /// joint velocities from the hip down to that joint).
    pub enum DampingVelocity ("value", "`joint` or `segment`") {
        Joint = "joint",
        Segment = "segment",
    }
}

impl DampingVelocity {
    /// d(velocity damped at joint `l`) / d(velocity of joint `j`): 1 or 0.
    #[inline]
    pub fn slope(&self, l: usize, j: usize) -> f64 {
        let acts = match self {
            DampingVelocity::Joint => j == l,
            DampingVelocity::Segment => j <= l,
        };
        if acts {
            1.0
        } else {
            0.0
        }
    }

    /// The velocity damped at joint `l`, from the joint velocities `qd`.
    #[inline]
    pub fn of<T: Real>(&self, qd: &[T], l: usize) -> T {
        match self {
            DampingVelocity::Joint => qd[l],
            DampingVelocity::Segment => {
                let mut v = qd[0];
                for w in &qd[1..=l] {
                    v += *w;
                }
                v
            }
        }
    }
}

/// Constants of one joint's passive moment (Table 2), in the model's angle
/// convention (see problems/README.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PassiveJoint {
    /// k1, N m.
    pub k1: f64,
    /// k2, 1/rad.
    pub k2: f64,
    /// k3, N m.
    pub k3: f64,
    /// k4, 1/rad.
    pub k4: f64,
    /// th1: angle below which the first exponential stiffens, rad.
    pub theta1: f64,
    /// th2: angle above which the second exponential stiffens, rad.
    pub theta2: f64,
    /// c1: viscous damping, N m s/rad.
    pub damping: f64,
}

impl PassiveJoint {
    /// Elastic moment M_p = k1 exp(-k2 (x - th1)) - k3 exp(-k4 (th2 - x)) (15)
    /// and dM_p/dx.
    #[inline]
    pub fn elastic_moment<T: Real>(&self, angle: T) -> (T, T) {
        let a = ((angle - self.theta1) * (-self.k2)).exp() * self.k1;
        let b = ((-angle + self.theta2) * (-self.k4)).exp() * self.k3;
        (a - b, -(a * self.k2) - b * self.k4)
    }

    /// Potential energy V with -dV/dx = M_p (for the energy-conservation check), J.
    pub fn elastic_energy(&self, angle: f64) -> f64 {
        let a = if self.k2 != 0.0 {
            self.k1 / self.k2 * (-self.k2 * (angle - self.theta1)).exp()
        } else {
            -self.k1 * angle
        };
        let b = if self.k4 != 0.0 {
            self.k3 / self.k4 * (-self.k4 * (self.theta2 - angle)).exp()
        } else {
            self.k3 * angle
        };
        a + b
    }

    /// Damping moment M_d = -c1 x' (16).
    #[inline]
    pub fn damping_moment<T: Real>(&self, angular_velocity: T) -> T {
        angular_velocity * (-self.damping)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn elastic_moment_slope_and_potential_agree() {
        let j = PassiveJoint {
            k1: 3.1,
            k2: 5.9,
            k3: 10.5,
            k4: 11.8,
            theta1: -1.92,
            theta2: 0.1,
            damping: 0.0,
        };
        for i in 0..50 {
            let x = -1.9 + i as f64 * 0.04;
            let h = 1e-6;
            let (m, dm) = j.elastic_moment(x);
            let fd = (j.elastic_moment(x + h).0 - j.elastic_moment(x - h).0) / (2.0 * h);
            assert!((dm - fd).abs() < 1e-6 * (1.0 + dm.abs()));
            let dv = (j.elastic_energy(x + h) - j.elastic_energy(x - h)) / (2.0 * h);
            assert!((m + dv).abs() < 1e-6 * (1.0 + m.abs()));
        }
    }
}
