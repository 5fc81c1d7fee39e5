//! The one solution type: what `solution.json` holds (docs/solution-format.md),
//! written by every back-end and by `simulate`, and read back by `compare`,
//! `bench` and `plot`. Units SI unless a key says otherwise; every series is
//! on the solution's time grid. Keys a back-end does not produce are absent
//! (or null).

mod build;
pub mod energy;
mod series;
pub mod writers;

use indexmap::IndexMap;
use serde::{Deserialize, Serialize};

use crate::backend::collocation::IpoptReport;
use crate::backend::shooting::ShootingReport;
use crate::backend::static_opt::StaticReport;
use crate::backend::IterationRecord;
pub use crate::backend::Status;
pub use crate::ocp::ObjectiveParts;
use crate::report::findings::Findings;
pub use build::{from_outcome, simulated};
use series::nullable;

/// Per-joint or per-muscle series, in the model's order.
pub type Named<T> = IndexMap<String, T>;

/// The objective (1) and its parts; null where it does not apply (static
/// optimization minimises a criterion per instant instead).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Objective {
    pub total: Option<f64>,
    pub tracking: Option<f64>,
    pub terminal: Option<f64>,
    pub energy: Option<f64>,
    pub stimulation_rate: Option<f64>,
    /// The cost of a free initial muscle state (0 when it is fixed).
    #[serde(default)]
    pub initial_state: Option<f64>,
}

impl From<Option<ObjectiveParts>> for Objective {
    fn from(p: Option<ObjectiveParts>) -> Self {
        match p {
            Some(p) => Objective {
                total: Some(p.total),
                tracking: Some(p.tracking),
                terminal: Some(p.terminal),
                energy: Some(p.energy),
                stimulation_rate: Some(p.stimulation_rate),
                initial_state: Some(p.initial_state),
            },
            None => Objective::default(),
        }
    }
}

/// One muscle's series. `force` (F_M = F_SE + F_PE + F_DE) is always
/// there; the states and the parts of the force only for dynamic solutions.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MuscleSeries {
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        with = "nullable::option"
    )]
    pub calcium: Option<Vec<f64>>,
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        with = "nullable::option"
    )]
    pub ce_length_norm: Option<Vec<f64>>,
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        with = "nullable::option"
    )]
    pub active_state: Option<Vec<f64>>,
    /// Total muscle force on the bones, N.
    pub force: Vec<f64>,
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        with = "nullable::option"
    )]
    pub tendon_force: Option<Vec<f64>>,
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        with = "nullable::option"
    )]
    pub parallel_force: Option<Vec<f64>>,
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        with = "nullable::option"
    )]
    pub damper_force: Option<Vec<f64>>,
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        with = "nullable::option"
    )]
    pub isometric_force: Option<Vec<f64>>,
    /// Normalized CE velocity eps', 1/s.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        with = "nullable::option"
    )]
    pub ce_velocity: Option<Vec<f64>>,
    /// Muscle-tendon length, m.
    #[serde(default, with = "nullable::vec")]
    pub length: Vec<f64>,
    /// Muscle-tendon lengthening velocity, m/s.
    #[serde(default, with = "nullable::vec")]
    pub velocity: Vec<f64>,
    /// Moment arm at each joint it crosses, m.
    #[serde(default)]
    pub moment_arm: Named<Vec<f64>>,
    /// This muscle's energy rate, W.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        with = "nullable::option"
    )]
    pub energy_rate: Option<Vec<f64>>,
}

/// A joint's moments, N m: from the muscles, passive (elastic and damping),
/// total (for static optimization: the inverse-dynamics moment).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointMoments {
    pub muscle: Vec<f64>,
    #[serde(default, with = "nullable::vec")]
    pub passive: Vec<f64>,
    #[serde(default, with = "nullable::vec")]
    pub total: Vec<f64>,
}

/// The energy rate and its terms summed over the muscles, W.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct EnergyRate {
    #[serde(with = "nullable::vec")]
    pub total: Vec<f64>,
    #[serde(with = "nullable::vec")]
    pub activation: Vec<f64>,
    #[serde(with = "nullable::vec")]
    pub maintenance: Vec<f64>,
    #[serde(with = "nullable::vec")]
    pub shortening: Vec<f64>,
    #[serde(with = "nullable::vec")]
    pub work: Vec<f64>,
    #[serde(with = "nullable::vec")]
    pub dissipation: Vec<f64>,
}

impl EnergyRate {
    /// The series in the order of [`EnergyRate::NAMES`].
    pub fn series(&self) -> [&Vec<f64>; 6] {
        [
            &self.total,
            &self.activation,
            &self.maintenance,
            &self.shortening,
            &self.work,
            &self.dissipation,
        ]
    }

    pub const NAMES: [&'static str; 6] = [
        "total",
        "activation",
        "maintenance",
        "shortening",
        "work",
        "dissipation",
    ];
}

/// `solution.json`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Solution {
    #[serde(default)]
    pub status: Status,
    #[serde(default)]
    pub message: String,
    /// `ipopt`, `static`, `cg` or `simulate`.
    #[serde(default)]
    pub solver: String,
    #[serde(default)]
    pub scheme: Option<String>,
    /// The problem's name.
    #[serde(default)]
    pub problem: Option<String>,
    #[serde(default)]
    pub nodes: usize,
    #[serde(default)]
    pub objective: Objective,
    #[serde(default)]
    pub iterations: usize,
    #[serde(default)]
    pub solve_time_s: f64,
    pub time: Vec<f64>,
    #[serde(default)]
    pub angles: Named<Vec<f64>>,
    #[serde(default)]
    pub velocities: Named<Vec<f64>>,
    #[serde(default)]
    pub reference: Named<Vec<f64>>,
    #[serde(default)]
    pub tracking_rms_deg: Named<Option<f64>>,
    /// Stimulation of each muscle (dynamic solutions).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controls: Option<Named<Vec<f64>>>,
    pub muscles: Named<MuscleSeries>,
    pub joint_moments: Named<JointMoments>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub energy_rate: Option<EnergyRate>,
    /// The metabolic energy over the swing, per term and muscle, and the
    /// joint dampers' dissipation beside it (dynamic solutions).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub energy: Option<energy::EnergyAccount>,
    #[serde(default)]
    pub history: Vec<IterationRecord>,
    /// Static optimization: whether each instant's sharing was solved.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub static_solved: Option<Vec<bool>>,
    /// The paper's claims, computed from this solution.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub findings: Option<Findings>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ipopt: Option<IpoptReport>,
    #[serde(default, rename = "static", skip_serializing_if = "Option::is_none")]
    pub static_opt: Option<StaticReport>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cg: Option<ShootingReport>,
}

impl Solution {
    /// Names of the joints, in order.
    pub fn joint_names(&self) -> Vec<String> {
        self.joint_moments.keys().cloned().collect()
    }

    /// Names of the muscles, in order.
    pub fn muscle_names(&self) -> Vec<String> {
        self.muscles.keys().cloned().collect()
    }
}
