//! The one solution type: what `solution.json` holds (docs/solution-format.md),
//! written by every back-end and by `simulate`, and read back by `compare`,
//! `bench` and `plot`. Units SI unless a key says otherwise; every series is
//! on the solution's time grid. Keys a back-end does not produce are absent
//! (or null).

mod build;
pub mod energy;
pub mod findings;
mod warm;
pub mod writers;

use indexmap::IndexMap;
use serde::{Deserialize, Serialize};

use crate::backend::collocation::IpoptReport;
use crate::backend::shooting::ShootingReport;
use crate::backend::static_opt::StaticReport;
use crate::backend::{BackendKind, IterationRecord};
pub use crate::backend::{Report, Status};
use crate::json::nullable;
pub use crate::ocp::ObjectiveParts;
pub use crate::transcription::Scheme;
pub use build::{clamped, from_outcome, simulated, Subject};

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
        // A part that could not be computed (not finite) is unknown: null.
        let known = |v: f64| v.is_finite().then_some(v);
        match p {
            Some(p) => Objective {
                total: known(p.total),
                tracking: known(p.tracking),
                terminal: known(p.terminal),
                energy: known(p.energy),
                stimulation_rate: known(p.stimulation_rate),
                initial_state: known(p.initial_state),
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
    #[serde(with = "nullable::vec")]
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
    #[serde(default, with = "nullable::named")]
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
    #[serde(with = "nullable::vec")]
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
    pub solver: Solver,
    /// The collocation scheme (`ipopt` only).
    #[serde(default)]
    pub scheme: Option<Scheme>,
    /// The problem's name.
    #[serde(default)]
    pub problem: Option<String>,
    /// SHA-256 of the problem file's text the run read (a sweep ties each
    /// result to its variant's file by it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub problem_sha256: Option<String>,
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
    /// Joint accelerations q'' at the nodes, rad/s^2: the state equations'
    /// f(x, u, t) for dynamic solutions, the filtered measured accelerations
    /// static optimization balanced for static ones.
    #[serde(
        default,
        skip_serializing_if = "IndexMap::is_empty",
        with = "nullable::named"
    )]
    pub accelerations: Named<Vec<f64>>,
    /// A(q) q'' + b(q, q', t) at the nodes, N m: the joint moments the
    /// linkage needs for `accelerations` (inertial, velocity, gravity and
    /// hip-acceleration terms, [`crate::model::Model::inverse_dynamics`]),
    /// without muscles or passive structures. For a dynamic solution it is
    /// `joint_moments.total` up to rounding (q'' solves A q'' = tau - b).
    #[serde(
        default,
        skip_serializing_if = "IndexMap::is_empty",
        with = "nullable::named"
    )]
    pub inverse_dynamics: Named<Vec<f64>>,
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
    pub findings: Option<findings::Findings>,
    /// The back-end's own report, under its name: the `ipopt`, `static` or
    /// `cg` section (none for `simulate`).
    #[serde(flatten, with = "report_section")]
    pub report: Option<Report>,
}

/// `solution.json`'s own keys, one per field of [`Solution`] but the
/// flattened back-end report (whose key is the back-end's name), and the
/// check that a field added to `Solution` is added here: the list and an
/// exhaustive pattern over `Solution`'s fields are made from the same
/// names, so the pattern does not compile until the field is listed.
macro_rules! solution_keys {
    ($($field:ident),* $(,)?) => {
        /// `solution.json`'s own keys (every key but the back-end's
        /// report section); a back-end may not be named like one.
        pub const KEYS: &[&str] = &[$(stringify!($field)),*];

        #[allow(dead_code)]
        fn every_field_is_in_keys(s: Solution) {
            let Solution { $($field: _,)* report: _ } = s;
        }
    };
}

solution_keys!(
    status,
    message,
    solver,
    scheme,
    problem,
    problem_sha256,
    nodes,
    objective,
    iterations,
    solve_time_s,
    time,
    angles,
    velocities,
    reference,
    tracking_rms_deg,
    accelerations,
    inverse_dynamics,
    controls,
    muscles,
    joint_moments,
    energy_rate,
    energy,
    history,
    static_solved,
    findings,
);

/// Whether `name` can be a back-end's name, `solution.json`'s `solver`
/// and the key of its report section without clashing: a plain identifier
/// (ASCII letters, digits and `_`, not starting with a digit), not one of
/// the solution's own [`KEYS`], not a shipped back-end's name (`ipopt`,
/// `static`, `cg`, unless it is that back-end, `shipped`) nor `simulate`.
/// The error says why not.
pub fn check_backend_name(
    name: &str,
    shipped: Option<BackendKind>,
) -> Result<(), BackendNameError> {
    if let Some(k) = shipped {
        return if name == k.name() {
            Ok(())
        } else {
            Err(BackendNameError::Renamed(k))
        };
    }
    let mut chars = name.chars();
    let plain = chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_');
    if !plain {
        return Err(BackendNameError::NotIdentifier);
    }
    if KEYS.contains(&name) {
        return Err(BackendNameError::SolutionKey);
    }
    match Solver::from(name) {
        Solver::Other(_) => Ok(()),
        Solver::Simulate => Err(BackendNameError::Simulate),
        _ => Err(BackendNameError::Shipped),
    }
}

/// Why a name cannot be a back-end's ([`check_backend_name`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BackendNameError {
    #[error("the shipped back-end {} under another name", .0.name())]
    Renamed(BackendKind),
    #[error(
        "expected a plain identifier (ASCII letters, digits and _, not starting with a digit)"
    )]
    NotIdentifier,
    #[error("it is one of solution.json's own keys, which its report section would clash with")]
    SolutionKey,
    #[error("it is the solver of colloc simulate's solutions")]
    Simulate,
    #[error("it is a shipped back-end's name (ipopt, static, cg)")]
    Shipped,
}

/// Who made a solution: a back-end, or `colloc simulate`; `solution.json`'s
/// `solver`, by name.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum Solver {
    Backend(BackendKind),
    Simulate,
    /// A name colloc does not know (a back-end it does not ship,
    /// [`crate::backend::Backend::name`]): read and shown as it is.
    Other(String),
    /// None (a file without `solver`).
    #[default]
    Unnamed,
}

impl Solver {
    /// The name in `solution.json` (`""` for none).
    pub fn name(&self) -> &str {
        match self {
            Solver::Backend(k) => k.name(),
            Solver::Simulate => "simulate",
            Solver::Other(s) => s,
            Solver::Unnamed => "",
        }
    }

    /// The back-end, if a back-end made it.
    pub fn backend(&self) -> Option<BackendKind> {
        match self {
            Solver::Backend(k) => Some(*k),
            _ => None,
        }
    }

    /// Whether back-end `kind` made it.
    pub fn is(&self, kind: BackendKind) -> bool {
        self.backend() == Some(kind)
    }
}

impl From<&str> for Solver {
    fn from(s: &str) -> Solver {
        match s {
            "" => Solver::Unnamed,
            "simulate" => Solver::Simulate,
            _ => match s.parse::<BackendKind>() {
                Ok(k) => Solver::Backend(k),
                Err(_) => Solver::Other(s.to_string()),
            },
        }
    }
}

impl std::fmt::Display for Solver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl Serialize for Solver {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for Solver {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = <std::borrow::Cow<'de, str> as Deserialize>::deserialize(d)?;
        Ok(Solver::from(&*s))
    }
}

/// The back-end's report as its own key of `solution.json` (`ipopt`,
/// `static` or `cg`, at most one), flattened into the solution's object, so
/// the file reads as it did when each had its own field.
mod report_section {
    use super::{IpoptReport, Report, ShootingReport, StaticReport};
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Serialize)]
    struct Written<'a> {
        #[serde(skip_serializing_if = "Option::is_none")]
        ipopt: Option<&'a IpoptReport>,
        #[serde(rename = "static", skip_serializing_if = "Option::is_none")]
        static_opt: Option<&'a StaticReport>,
        #[serde(skip_serializing_if = "Option::is_none")]
        cg: Option<&'a ShootingReport>,
        /// Another back-end's section under its name.
        #[serde(flatten)]
        other: Option<Other<'a>>,
    }

    struct Other<'a> {
        name: &'a str,
        section: &'a serde_json::Value,
    }

    impl Serialize for Other<'_> {
        fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            use serde::ser::SerializeMap;
            let mut m = s.serialize_map(Some(1))?;
            m.serialize_entry(self.name, self.section)?;
            m.end()
        }
    }

    #[derive(Deserialize)]
    struct Read {
        #[serde(default)]
        ipopt: Option<IpoptReport>,
        #[serde(default, rename = "static")]
        static_opt: Option<StaticReport>,
        #[serde(default)]
        cg: Option<ShootingReport>,
    }

    pub fn serialize<S: Serializer>(r: &Option<Report>, s: S) -> Result<S::Ok, S::Error> {
        let r = r.as_ref();
        Written {
            ipopt: r.and_then(Report::ipopt),
            static_opt: r.and_then(Report::static_opt),
            cg: r.and_then(Report::cg),
            other: match r {
                Some(Report::Other { name, section }) => Some(Other { name, section }),
                _ => None,
            },
        }
        .serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Report>, D::Error> {
        let r = Read::deserialize(d)?;
        let mut found = Vec::new();
        if let Some(x) = r.ipopt {
            found.push(Report::Ipopt(Box::new(x)));
        }
        if let Some(x) = r.static_opt {
            found.push(Report::Static(Box::new(x)));
        }
        if let Some(x) = r.cg {
            found.push(Report::Shooting(Box::new(x)));
        }
        if found.len() > 1 {
            let keys: Vec<&str> = found.iter().map(Report::key).collect();
            return Err(serde::de::Error::custom(format!(
                "expected one back-end report (ipopt, static or cg), got {}",
                keys.join(" and ")
            )));
        }
        Ok(found.pop())
    }

    /// Where a report section that does not read fails: its key and path
    /// (`ipopt.status`) and the message (a flattened section's error does
    /// not carry its path).
    pub fn locate(doc: &serde_json::Value) -> Option<(String, String)> {
        fn check<T: serde::de::DeserializeOwned>(
            key: &str,
            v: &serde_json::Value,
        ) -> Option<(String, String)> {
            let e = serde_path_to_error::deserialize::<_, T>(v).err()?;
            let inner = crate::json::json_path(e.path());
            let path = if inner.is_empty() {
                key.to_string()
            } else if inner.starts_with('[') {
                format!("{key}{inner}")
            } else {
                format!("{key}.{inner}")
            };
            Some((path, e.into_inner().to_string()))
        }
        let v = |k: &str| doc.get(k).filter(|v| !v.is_null());
        v("ipopt")
            .and_then(|x| check::<IpoptReport>("ipopt", x))
            .or_else(|| v("static").and_then(|x| check::<StaticReport>("static", x)))
            .or_else(|| v("cg").and_then(|x| check::<ShootingReport>("cg", x)))
    }
}

/// A `solution.json` document as the typed [`Solution`]. The section of a
/// back-end colloc does not ship (its `solver` is [`Solver::Other`]) is
/// read as it is, under that name ([`Report::Other`]).
pub fn from_document(
    doc: &serde_json::Value,
) -> Result<Solution, serde_path_to_error::Error<serde_json::Error>> {
    let mut sol: Solution = serde_path_to_error::deserialize(doc)?;
    if let (None, Solver::Other(name)) = (&sol.report, &sol.solver) {
        if let Some(section) = doc.get(name.as_str()).filter(|v| !v.is_null()) {
            sol.report = Some(Report::Other {
                name: name.clone(),
                section: section.clone(),
            });
        }
    }
    Ok(sol)
}

/// Where a back-end report section of a `solution.json` document that does
/// not read fails: its path (`ipopt.status`) and the message.
pub fn locate_report_error(doc: &serde_json::Value) -> Option<(String, String)> {
    report_section::locate(doc)
}

impl Solution {
    /// The collocation back-end's report (`ipopt`).
    pub fn ipopt(&self) -> Option<&IpoptReport> {
        self.report.as_ref().and_then(Report::ipopt)
    }

    /// The static back-end's report (`static`).
    pub fn static_opt(&self) -> Option<&StaticReport> {
        self.report.as_ref().and_then(Report::static_opt)
    }

    /// The shooting back-end's report (`cg`).
    pub fn cg(&self) -> Option<&ShootingReport> {
        self.report.as_ref().and_then(Report::cg)
    }

    /// The optimizer's own status ([`Report::status`]).
    pub fn backend_status(&self) -> Option<&str> {
        self.report.as_ref().and_then(Report::status)
    }

    /// The objective's evaluations ([`Report::evaluations`]).
    pub fn evaluations(&self) -> Option<usize> {
        self.report.as_ref().and_then(Report::evaluations)
    }

    /// The first value of a per-node series that is not finite: the series'
    /// path in `solution.json` (e.g. `muscles.vasti.ce_velocity`) and the
    /// node.
    pub fn first_non_finite(&self) -> Option<(String, usize)> {
        let find = |v: &[f64]| v.iter().position(|x| !x.is_finite());
        let mut series: Vec<(String, &[f64])> = vec![("time".into(), &self.time[..])];
        for (group, m) in [
            ("angles", &self.angles),
            ("velocities", &self.velocities),
            ("reference", &self.reference),
        ] {
            for (j, v) in m {
                series.push((format!("{group}.{j}"), v));
            }
        }
        for (group, m) in [
            ("accelerations", &self.accelerations),
            ("inverse_dynamics", &self.inverse_dynamics),
        ] {
            for (j, v) in m {
                series.push((format!("{group}.{j}"), v));
            }
        }
        if let Some(c) = &self.controls {
            for (k, v) in c {
                series.push((format!("controls.{k}"), v));
            }
        }
        for (k, ms) in &self.muscles {
            for (key, v) in [
                ("calcium", &ms.calcium),
                ("ce_length_norm", &ms.ce_length_norm),
                ("active_state", &ms.active_state),
                ("tendon_force", &ms.tendon_force),
                ("parallel_force", &ms.parallel_force),
                ("damper_force", &ms.damper_force),
                ("isometric_force", &ms.isometric_force),
                ("ce_velocity", &ms.ce_velocity),
                ("energy_rate", &ms.energy_rate),
            ] {
                if let Some(v) = v {
                    series.push((format!("muscles.{k}.{key}"), v));
                }
            }
            series.push((format!("muscles.{k}.force"), &ms.force));
            series.push((format!("muscles.{k}.length"), &ms.length));
            series.push((format!("muscles.{k}.velocity"), &ms.velocity));
            for (j, v) in &ms.moment_arm {
                series.push((format!("muscles.{k}.moment_arm.{j}"), v));
            }
        }
        for (j, jm) in &self.joint_moments {
            series.push((format!("joint_moments.{j}.muscle"), &jm.muscle));
            series.push((format!("joint_moments.{j}.passive"), &jm.passive));
            series.push((format!("joint_moments.{j}.total"), &jm.total));
        }
        if let Some(er) = &self.energy_rate {
            for (name, v) in EnergyRate::NAMES.iter().zip(er.series()) {
                series.push((format!("energy_rate.{name}"), v));
            }
        }
        series
            .into_iter()
            .find_map(|(name, v)| find(v).map(|i| (name, i)))
    }

    /// A solution with a non-finite value in a series is not a success:
    /// `solved` or `simulated` becomes `failed` and the message names the
    /// series and the node (other statuses keep theirs and get the note).
    pub fn refuse_non_finite(&mut self) {
        if let Some((series, i)) = self.first_non_finite() {
            let t = self.time.get(i).copied().unwrap_or(f64::NAN);
            if matches!(self.status, Status::Solved | Status::Simulated) {
                self.status = Status::Failed;
            }
            self.message.push_str(&format!(
                "; the solution has non-finite values (null in solution.json, nan in the CSVs), the first in {series} at node {i} (t = {t} s)"
            ));
        }
    }

    /// Names of the joints, in order.
    pub fn joint_names(&self) -> Vec<String> {
        self.joint_moments.keys().cloned().collect()
    }

    /// Names of the muscles, in order.
    pub fn muscle_names(&self) -> Vec<String> {
        self.muscles.keys().cloned().collect()
    }
}

#[cfg(test)]
mod tests;
