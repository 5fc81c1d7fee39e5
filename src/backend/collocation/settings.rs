//! Settings of the collocation back-end (the problem file's `solver`
//! section: `scheme`, `muscle_dynamics`, `nlp_scaling`, `start_stimulation`,
//! `ipopt`).

use std::path::PathBuf;

use colloc_ipopt::{OptionKind, OptionValue, Options};

use crate::model::system::CeDynamics;
use crate::transcription::{NlpScaling, Scheme};

crate::choice::choice_enum! {
    /// Where a cold collocation solve starts (`solver.start`).
    pub enum StartPoint ("start", "`constant`, `static`, `trapezoidal` or `mesh`") {
        /// The measured kinematics, every stimulation and calcium at
        /// `start_stimulation`, the CE in equilibrium.
        Constant = "constant",
        /// From static optimization: the filtered kinematics, the calcium
        /// and CE lengths that carry its forces, the stimulations the
        /// calcium dynamics need for them.
        Static = "static",
        /// Hermite-Simpson only (with the trapezoidal scheme it is
        /// `constant`): first the trapezoidal NLP on the same grid, from the
        /// constant start, then its point and multipliers as the
        /// Hermite-Simpson start (README, "Solve speed").
        Trapezoidal = "trapezoidal",
        /// Mesh sequencing: the same scheme solved first on coarser meshes
        /// (the intervals halved in number while the mesh keeps at least
        /// [`MESH_START_BASE`] nodes), the coarsest from the scheme's default
        /// start, each finer one warm-started from the coarser one's point
        /// and multipliers (interpolated in time), up to the run's grid. On
        /// a grid of fewer than 400 nodes there is no coarser mesh, and it
        /// is the scheme's default start. On 400 nodes and more it is the
        /// trapezoidal scheme's default, and that of the trapezoidal solve
        /// of Hermite-Simpson's default start (docs/convergence.md).
        Mesh = "mesh",
    }
}

/// The coarsest mesh of a `mesh` start: 201 nodes. In the convergence
/// matrix (docs/convergence.md) every warm start from a 201-node solution
/// to 401 nodes took 8 to 15 iterations, on every problem and scheme, from
/// the cold 201-node solution as from the warm-started one; from coarser
/// meshes, which do not resolve the motion, a warm start could cost more
/// than a cold solve (101 to 201 nodes: 95 against 35 on `knee_small.json`,
/// trapezoidal; 51 to 101: 166 against 56 on the flagship). Measured with
/// Ipopt's `alpha_for_y primal`; with the warm starts' rule since (see
/// [`colloc_ipopt::Start::warm_start_options`]) those two take 16 and 21,
/// and the mesh start's 401-node solves 10 to 12. The base was not
/// measured again.
pub const MESH_START_BASE: usize = 201;

/// The coarser meshes of a `mesh` start on `nodes` nodes, coarsest first:
/// the interval count halved (rounded up) while the mesh keeps at least
/// [`MESH_START_BASE`] nodes; empty if `nodes` has no such coarser mesh.
pub fn mesh_sequence(nodes: usize) -> Vec<usize> {
    let mut out = Vec::new();
    let mut n = nodes;
    while n >= 2 {
        let coarser = (n - 1).div_ceil(2) + 1;
        if coarser < MESH_START_BASE || coarser >= n {
            break;
        }
        out.push(coarser);
        n = coarser;
    }
    out.reverse();
    out
}

/// The coarser meshes of a `mesh` start on `nodes` nodes as the messages
/// name them: "201" or "201, 401".
pub fn mesh_sequence_text(nodes: usize) -> String {
    let meshes: Vec<String> = mesh_sequence(nodes).iter().map(|n| n.to_string()).collect();
    meshes.join(", ")
}

/// How the collocation back-end transcribes and solves.
#[derive(Debug, Clone, PartialEq)]
pub struct CollocationSettings {
    pub scheme: Scheme,
    /// CE dynamics in the NLP: implicit (the CE velocity a variable, the
    /// force-velocity relation a path constraint) or explicit (as printed).
    pub muscle_dynamics: CeDynamics,
    pub nlp_scaling: NlpScaling,
    /// Constant stimulation (and calcium) of the start point.
    pub start_stimulation: f64,
    /// Where a cold solve starts; `None`: the scheme's default
    /// ([`CollocationSettings::start_point`]).
    pub start: Option<StartPoint>,
    /// Ipopt options over colloc's defaults, in order: the problem file's
    /// (by name), then the command line's.
    pub ipopt: Vec<(String, OptionValue)>,
    /// Where Ipopt may write its `output_file` (a run's staging output
    /// directory); `None`: `output_file` is refused.
    pub ipopt_output_dir: Option<PathBuf>,
}

/// colloc's cap on Ipopt's adaptive barrier parameter (`mu_max`), chosen
/// across the shipped problems, both schemes and 26 to 201 nodes (README,
/// "Solve speed").
pub const MU_MAX: f64 = 1e-3;

impl Default for CollocationSettings {
    fn default() -> Self {
        CollocationSettings {
            scheme: Scheme::Trapezoidal,
            muscle_dynamics: CeDynamics::Implicit,
            nlp_scaling: NlpScaling::Solver,
            start_stimulation: 0.02,
            start: None,
            ipopt: Vec::new(),
            ipopt_output_dir: None,
        }
    }
}

impl CollocationSettings {
    /// Where a cold solve starts: the `start` given, else `trapezoidal`
    /// for Hermite-Simpson and `constant` for the trapezoidal scheme (for
    /// which `trapezoidal` also means `constant`). On the shipped problems
    /// the trapezoidal start makes Hermite-Simpson faster at 101 to 401
    /// nodes (up to 2.7 times), and slower at 26 and 51 (README, "Solve
    /// speed").
    pub fn start_point(&self) -> StartPoint {
        match (self.scheme, self.start) {
            (Scheme::Trapezoidal, Some(StartPoint::Trapezoidal)) | (_, None) => self.scheme_start(),
            (_, Some(s)) => s,
        }
    }

    /// The scheme's own default start: `constant` for the trapezoidal
    /// scheme, `trapezoidal` for Hermite-Simpson.
    pub fn scheme_start(&self) -> StartPoint {
        match self.scheme {
            Scheme::Trapezoidal => StartPoint::Constant,
            Scheme::HermiteSimpson => StartPoint::Trapezoidal,
        }
    }

    /// Where a cold solve on a grid of `nodes` nodes starts: the `start`
    /// given; else, with the trapezoidal scheme, `mesh` where the grid has
    /// a coarser mesh of at least [`MESH_START_BASE`] nodes (400 nodes and
    /// more), where it measures faster on every shipped problem
    /// (docs/convergence.md); else the scheme's default
    /// ([`Self::start_point`]). Hermite-Simpson's default stays
    /// `trapezoidal`, whose trapezoidal solve is then mesh-started
    /// ([`Self::trapezoidal_stage_start`]).
    pub fn start_point_on(&self, nodes: usize) -> StartPoint {
        match (self.scheme, self.start) {
            (Scheme::Trapezoidal, None) if !mesh_sequence(nodes).is_empty() => StartPoint::Mesh,
            _ => self.start_point(),
        }
    }

    /// Where the trapezoidal solve of a Hermite-Simpson run's trapezoidal
    /// start on `nodes` nodes starts: with the default start, as a
    /// trapezoidal run on that grid would (`mesh` on 400 nodes and more);
    /// with `start: trapezoidal` given, `constant`.
    pub fn trapezoidal_stage_start(&self, nodes: usize) -> StartPoint {
        match self.start {
            None if !mesh_sequence(nodes).is_empty() => StartPoint::Mesh,
            _ => StartPoint::Constant,
        }
    }

    /// Whether a cold solve on `nodes` nodes first solves the trapezoidal
    /// NLP on its grid (Hermite-Simpson with the trapezoidal start).
    pub fn starts_from_trapezoidal(&self, nodes: usize) -> bool {
        self.scheme == Scheme::HermiteSimpson
            && self.start_point_on(nodes) == StartPoint::Trapezoidal
    }

    /// Ipopt options of a run: colloc's defaults, then [`Self::ipopt`].
    /// colloc's defaults on top of the wrapper's:
    ///
    /// - the constraint violation must fall below 1e-8 (unscaled);
    /// - the returned point is not pushed back onto the original bounds
    ///   after the last evaluation (Ipopt's `honor_original_bounds yes`
    ///   moves variables that sit on a bound by ~1e-8 and so reopens the
    ///   defects by ~1e-7);
    /// - the adaptive barrier parameter stays at or below [`MU_MAX`]:
    ///   Ipopt's own cap (with `mu_max` unset, 1000 times the start's
    ///   average complementarity) lets it climb to about 3 in the first
    ///   iterations, where the barrier outweighs the objective (about 0.2
    ///   to 10 on the shipped problems) and pulls every stimulation and
    ///   calcium towards the middle of its bounds: the limb then leaves the
    ///   reference by tens of degrees, and the solve spends 50 to 100
    ///   iterations coming back (README, "Solve speed");
    /// - no iterative refinement of a KKT solve whose residual is already
    ///   small (`min_refinement_steps` 0: Ipopt still refines above its
    ///   `residual_ratio_max`); it saves 17 % of the back-solves.
    pub fn ipopt_options(&self) -> Options {
        let mut o = Options::new();
        o.set("constr_viol_tol", 1e-8);
        o.set("honor_original_bounds", "no");
        o.set("mu_max", MU_MAX);
        o.set("min_refinement_steps", 0);
        for (k, v) in &self.ipopt {
            o.set(k, v.clone());
        }
        match &self.ipopt_output_dir {
            Some(dir) => o.allow_output_dir(dir),
            None => o,
        }
    }

    /// The file name Ipopt's `output_file` asks for, if any (the last one set).
    pub fn ipopt_output_file(&self) -> Option<&str> {
        self.ipopt
            .iter()
            .rev()
            .find_map(|(k, v)| match (k.as_str(), v) {
                ("output_file", OptionValue::Str(s)) => Some(s.as_str()),
                _ => None,
            })
            .filter(|s| !s.is_empty())
    }

    /// Adds an Ipopt option (a later one of the same name wins).
    pub fn set_ipopt(&mut self, name: &str, value: OptionValue) {
        self.ipopt.push((name.to_string(), value));
    }
}

/// Checks one Ipopt option as a run would, before anything is solved: its
/// name, type and range against Ipopt's option table (the wrapper's
/// [`colloc_ipopt::check_option`]: the message says whether the name or the
/// value is wrong, and what was expected), the settings this Ipopt build
/// cannot run ([`colloc_ipopt::unsupported`]), and colloc's rules for the
/// options that name files: `option_file_name` must be "" (no options file
/// is read), `output_file` a plain file name (written inside the output
/// directory, not one of the names in `reserved`, the run's own outputs).
/// The error is the message without the JSON path or flag.
pub fn check_ipopt_option(
    name: &str,
    value: &OptionValue,
    reserved: &[&str],
) -> Result<(), OptionRefused> {
    check(name, value, reserved)
}

/// An Ipopt option colloc refuses: what is wrong (the name or the value).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OptionRefused {
    /// Ipopt's own check (an unknown name, a value of the wrong type or out
    /// of range).
    #[error("{0}")]
    Ipopt(#[from] colloc_ipopt::OptionFault),
    /// A setting this Ipopt build cannot run (another linear solver, a
    /// missing library, a setting that crashes it).
    #[error("wrong value: {0}")]
    Unsupported(#[from] colloc_ipopt::Unsupported),
    #[error("wrong value: expected \"\" (colloc never reads an Ipopt options file; give the options in solver.ipopt or with --ipopt)")]
    OptionsFile,
    #[error("wrong value: expected a plain file name (no directory part, not . or .., not one of colloc's own output files), got \"{0}\"; Ipopt writes it inside the output directory")]
    OutputFile(String),
    #[error("wrong name: {0} names a file, and colloc passes no such option to Ipopt")]
    FileOption(String),
}

fn check(name: &str, value: &OptionValue, reserved: &[&str]) -> Result<(), OptionRefused> {
    let spec = colloc_ipopt::check_option(name, value)?;
    if let Some(why) = colloc_ipopt::unsupported(name, value) {
        return Err(why.into());
    }
    match (spec.name, spec.kind, value) {
        ("option_file_name", _, OptionValue::Str(s)) if !s.is_empty() => {
            Err(OptionRefused::OptionsFile)
        }
        ("output_file", _, OptionValue::Str(s)) => {
            let plain = s.is_empty()
                || (!s.contains(['/', '\\', '\0'])
                    && s != "."
                    && s != ".."
                    && !reserved.contains(&s.as_str()));
            if plain {
                Ok(())
            } else {
                Err(OptionRefused::OutputFile(s.clone()))
            }
        }
        ("option_file_name", _, _) => Ok(()),
        (other, OptionKind::AnyString { .. }, _) => Err(OptionRefused::FileOption(other.into())),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mesh_sequences_halve_the_intervals_down_to_the_base() {
        assert_eq!(mesh_sequence(401), [201]);
        assert_eq!(mesh_sequence(801), [201, 401]);
        assert_eq!(mesh_sequence(1601), [201, 401, 801]);
        // Not nested: the interval count halved and rounded up.
        assert_eq!(mesh_sequence(600), [301]);
        assert_eq!(mesh_sequence(400), [201]);
        for n in [0, 1, 2, 3, 26, 101, 201, 399] {
            assert!(mesh_sequence(n).is_empty(), "{n}");
        }
    }

    #[test]
    fn mesh_is_a_start_of_either_scheme() {
        for scheme in [Scheme::Trapezoidal, Scheme::HermiteSimpson] {
            let s = CollocationSettings {
                scheme,
                start: Some(StartPoint::Mesh),
                ..CollocationSettings::default()
            };
            assert_eq!(s.start_point(), StartPoint::Mesh);
            assert!(!s.starts_from_trapezoidal(101));
        }
        assert_eq!("mesh".parse::<StartPoint>().ok(), Some(StartPoint::Mesh));
    }

    #[test]
    fn mesh_is_the_trapezoidal_default_where_a_coarser_mesh_of_the_base_exists() {
        for (scheme, below, above) in [
            (Scheme::Trapezoidal, StartPoint::Constant, StartPoint::Mesh),
            (
                Scheme::HermiteSimpson,
                StartPoint::Trapezoidal,
                StartPoint::Trapezoidal,
            ),
        ] {
            let mut s = CollocationSettings {
                scheme,
                ..CollocationSettings::default()
            };
            for n in [26, 101, 201, 399] {
                assert_eq!(s.start_point_on(n), below, "{n}");
                assert_eq!(s.trapezoidal_stage_start(n), StartPoint::Constant);
            }
            for n in [400, 401, 801] {
                assert_eq!(s.start_point_on(n), above, "{n}");
                assert_eq!(s.trapezoidal_stage_start(n), StartPoint::Mesh);
                assert_eq!(
                    s.starts_from_trapezoidal(n),
                    scheme == Scheme::HermiteSimpson
                );
            }
            // A start the user gives is kept on every grid, and a given
            // trapezoidal start's trapezoidal solve starts from constant.
            for given in [StartPoint::Constant, StartPoint::Static] {
                s.start = Some(given);
                assert_eq!(s.start_point_on(401), given);
            }
            s.start = Some(StartPoint::Trapezoidal);
            assert_eq!(s.trapezoidal_stage_start(401), StartPoint::Constant);
        }
    }
}
