//! Metabolic energy rate (19)-(30), (A20)-(A24), term by term, for one muscle.

use super::muscle::MuscleParams;
use super::real::Real;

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
}

impl<T: Real> EnergyTerms<T> {
    pub fn zero() -> Self {
        let z = T::from(0.0);
        EnergyTerms { activation: z, maintenance: z, shortening: z, work: z, dissipation: z }
    }

    pub fn total(&self) -> T {
        self.activation + self.maintenance + self.shortening + self.work + self.dissipation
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
) -> EnergyTerms<T> {
    let b5 = m.optimal_ce_length;
    EnergyTerms {
        activation: stimulation * (m.mass * m.activation_heat_rate),
        maintenance: length_tension * active_state * (m.mass * m.maintenance_heat_rate),
        shortening: ce_velocity * isometric_force * (-m.hill_a * b5),
        work: ce_velocity * tendon_force * (-b5),
        dissipation: length_velocity * length_velocity * m.damping,
    }
}
