//! Metabolic energy rate (19)-(30), (A20)-(A24), term by term, for one muscle.

use super::muscle::MuscleParams;
use super::real::{softplus, Real};

/// The five terms of one muscle's energy rate, W.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnergyTerms<T> {
    /// Activation heat A = W_m f_A s.
    pub activation: T,
    /// Maintenance heat M = W_m f_m k(eps) q(g).
    pub maintenance: T,
    /// Shortening heat S = -b13 b5 eps' F_I (A22).
    pub shortening: T,
    /// Mechanical work rate W = -b5 eps' F_SE (A23).
    pub work: T,
    /// Dissipation D = c L'^2 (A24).
    pub dissipation: T,
    /// The shortening-heat-plus-work term as the energy rate counts it:
    /// S + W itself (the paper), or its smooth positive part (no credit for
    /// negative work while the muscle lengthens), see [`Lengthening`].
    pub net_shortening_work: T,
    /// d(net_shortening_work) / d(S + W).
    pub net_slope: T,
}

crate::choice::choice_enum! {
    /// Which length gives a muscle's mass W_m = rho A_m L (25) for the heat
    /// rates (W/kg of muscle): the optimal fibre length (the tissue that
    /// produces heat), or the rest length of the muscle as the paper words
    /// it (fibre and tendon, 1.6 to 7.8 times heavier on the flagship).
    pub enum MassLength ("value", "`optimal-fibre` or `rest-length`") {
        OptimalFibre = "optimal-fibre",
        RestLength = "rest-length",
    }
}

crate::choice::choice_enum! {
    /// How the problem file asks the energy rate to count S + W (its
    /// `objective.lengthening_energy`); with the width of the positive part
    /// it gives a [`Lengthening`].
    pub enum LengtheningEnergy ("value", "`positive-part` or `signed`") {
        /// A smooth max(S + W, 0): no credit for negative work.
        PositivePart = "positive-part",
        /// The paper's formula as printed.
        Signed = "signed",
    }
}

/// How the energy rate counts S + W, which is negative while a muscle
/// lengthens (docs/model.md section 6).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Lengthening {
    /// As the paper: negative work and shortening heat reduce E.
    Signed,
    /// Smooth positive part softplus(S + W) of this width (W): a
    /// lengthening muscle costs nothing beyond its heat, and the optimum
    /// cannot earn energy by stretching muscles.
    PositivePart(f64),
}

impl<T: Copy> EnergyTerms<T> {
    /// The same terms converted one by one (e.g. lifted to dual numbers).
    pub fn map<U>(&self, f: impl Fn(T) -> U) -> EnergyTerms<U> {
        EnergyTerms {
            activation: f(self.activation),
            maintenance: f(self.maintenance),
            shortening: f(self.shortening),
            work: f(self.work),
            dissipation: f(self.dissipation),
            net_shortening_work: f(self.net_shortening_work),
            net_slope: f(self.net_slope),
        }
    }
}

impl<T: Real> EnergyTerms<T> {
    pub fn zero() -> Self {
        let z = T::from(0.0);
        EnergyTerms {
            activation: z,
            maintenance: z,
            shortening: z,
            work: z,
            dissipation: z,
            net_shortening_work: z,
            net_slope: z,
        }
    }

    pub fn total(&self) -> T {
        self.activation + self.maintenance + self.net_shortening_work + self.dissipation
    }
}

/// Energy terms from the muscle's state quantities.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn energy_terms<T: Real>(
    m: &MuscleParams,
    stimulation: T,
    active_state: T,
    length_tension: T,
    isometric_force: T,
    tendon_force: T,
    ce_velocity: T,
    length_velocity: T,
    lengthening: Lengthening,
) -> EnergyTerms<T> {
    let b5 = m.optimal_ce_length;
    let shortening = ce_velocity * isometric_force * (-m.hill_a * b5);
    let work = ce_velocity * tendon_force * (-b5);
    let (net, slope) = match lengthening {
        Lengthening::Signed => (shortening + work, T::from(1.0)),
        Lengthening::PositivePart(w) => softplus(shortening + work, w),
    };
    EnergyTerms {
        net_shortening_work: net,
        net_slope: slope,
        activation: stimulation * (m.mass * m.activation_heat_rate),
        maintenance: length_tension * active_state * (m.mass * m.maintenance_heat_rate),
        shortening,
        work,
        dissipation: length_velocity * length_velocity * m.damping,
    }
}
