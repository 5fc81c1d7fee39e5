//! Loading and validating a problem file, and building from it the
//! continuous problem ([`Ocp`]), its grid, and the typed settings of the
//! back-ends and of `simulate`. The only module that reads the file's
//! schema ([`ProblemFile`]); everything downstream takes what it builds.

mod build;
mod checks;
mod initial;
mod json;
mod reference;
pub mod schema;
mod validate;

use std::fmt;
use std::path::Path;

use crate::backend::SolverSettings;
use crate::ocp::{Grid, Ocp};
use crate::simulate::SimulationSettings;
pub use reference::MIN_NODE_SPACING_S;
pub use schema::*;

/// What a JSON value is, for messages: `null`, `a number`, `an object`, ...
pub fn value_kind(v: &serde_json::Value) -> &'static str {
    use serde_json::Value;
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

/// A problem-file error: where (a JSON path) and what was expected.
#[derive(Debug, Clone, PartialEq)]
pub struct ProblemError {
    /// JSON path of the offending value, e.g. `linkage.segments[1].mass_kg`.
    pub path: String,
    pub message: String,
}

impl fmt::Display for ProblemError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.path.is_empty() {
            write!(f, "{}", self.message)
        } else {
            write!(f, "{}: {}", self.path, self.message)
        }
    }
}

impl std::error::Error for ProblemError {}

/// A loaded, validated problem.
#[derive(Debug, Clone)]
pub struct Problem {
    /// The problem's name (`name` in the file).
    pub name: String,
    /// The continuous problem every back-end consumes.
    pub ocp: Ocp,
    /// The grid the file asks for.
    pub grid: Grid,
    /// The back-end the file names, and every back-end's settings.
    pub solver: SolverSettings,
    /// Settings of `colloc simulate`.
    pub simulation: SimulationSettings,
    /// The subject's body mass, kg (for energies per kilogram).
    pub body_mass_kg: Option<f64>,
    /// The file as parsed (read only inside this module, and by tests).
    pub file: ProblemFile,
    /// SHA-256 of the file's text as read ([`Problem::load`]; None when
    /// built from text): a solution names the file it solved.
    pub file_sha256: Option<String>,
}

/// Largest accepted number of grid nodes, from the file (`grid.nodes`) or
/// a flag (`--nodes`, `--mesh`): a guard against typos such as 1e9 nodes.
/// (The collocation back-end also estimates the NLP's memory before it
/// allocates anything, see [`crate::transcription::NlpSize`].)
pub const MAX_NODES: usize = 100_000;

/// Largest accepted problem file, bytes (the flagship is about 40 KB): the
/// size is checked before the file is read.
pub const MAX_PROBLEM_BYTES: u64 = 16 << 20;

/// The one check of a node count, wherever it comes from; the message
/// (without the JSON path or flag, which the caller puts in front) says
/// what is accepted.
pub fn check_nodes(n: usize) -> Result<usize, NodesError> {
    if (3..=MAX_NODES).contains(&n) {
        Ok(n)
    } else {
        Err(NodesError(n))
    }
}

/// A node count outside 3..=[`MAX_NODES`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("expected 3 to {MAX_NODES} nodes, got {0}")]
pub struct NodesError(pub usize);

/// Why a text file was not read (the caller names the file).
#[derive(Debug, thiserror::Error)]
pub enum ReadTextError {
    /// Not a regular file, too large, or not readable.
    #[error(transparent)]
    Input(#[from] crate::output::InputError),
    #[error("cannot read the {what}: it is not UTF-8 text (invalid byte at offset {offset})")]
    NotUtf8 { what: String, offset: usize },
}

/// Reads a text file of at most `limit` bytes (checked before reading it
/// whole), without a UTF-8 byte-order mark. Errors say what went wrong
/// (the caller names the file).
pub fn read_text_limited(path: &Path, limit: u64, what: &str) -> Result<String, ReadTextError> {
    // A regular file only: a FIFO, a device or a directory is named, not read.
    let bytes = crate::output::read_regular(path, limit, what)?;
    let text = String::from_utf8(bytes).map_err(|e| ReadTextError::NotUtf8 {
        what: what.to_string(),
        offset: e.utf8_error().valid_up_to(),
    })?;
    Ok(match text.strip_prefix('\u{feff}') {
        Some(t) => t.to_string(),
        None => text,
    })
}

/// Largest accepted `simulation.substeps`.
pub const MAX_SUBSTEPS: usize = 100_000;

/// The model of a problem file alone, validated as [`Problem::from_file`]
/// validates it (no reference, grid or initial state): `colloc import`
/// measures its geometry with it.
pub fn model_of(file: &ProblemFile) -> Result<crate::model::Model, ProblemError> {
    build::build_model(file)
}

impl Problem {
    /// Reads and validates a problem file.
    pub fn load(path: &Path) -> Result<Problem, ProblemError> {
        // The caller names the file; the message says what went wrong.
        let text = read_text_limited(path, MAX_PROBLEM_BYTES, "problem file")
            .map_err(|e| checks::err("", e.to_string()))?;
        let mut p = Self::from_json(&text)?;
        p.file_sha256 = Some(crate::output::digest::sha256_hex(text.as_bytes()));
        Ok(p)
    }

    /// Parses and validates a problem from JSON text. Errors name the JSON
    /// path of the offending value and, for syntax and type errors, the line
    /// and column.
    pub fn from_json(text: &str) -> Result<Problem, ProblemError> {
        // A UTF-8 byte-order mark (some editors write one) is not JSON.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        if text.trim().is_empty() {
            return Err(checks::err(
                "",
                "the file is empty; expected a JSON object (the problem)",
            ));
        }
        // 1. Syntax: any valid JSON parses as a Value.
        let de = &mut serde_json::Deserializer::from_str(text);
        let value: serde_json::Value =
            serde_path_to_error::deserialize(de).map_err(json::json_error)?;
        // 2. Shape: serde's derived structs also accept arrays (fields by
        //    position); a problem file must spell out its objects.
        json::check_objects(&value, &mut String::new(), json::Shape::Problem)?;
        // 3. Types, required and unknown fields, from the text (for line and column).
        let de = &mut serde_json::Deserializer::from_str(text);
        let file: ProblemFile = serde_path_to_error::deserialize(de).map_err(json::json_error)?;
        Self::from_file(file)
    }

    /// Validates a parsed problem file and builds the problem.
    pub fn from_file(file: ProblemFile) -> Result<Problem, ProblemError> {
        let model = build::build_model(&file)?;
        let reference = reference::build_reference(&file, &model)?;
        let grid = reference::build_grid(&file)?;
        let weights = validate::weights(&file, model.linkage.num_joints())?;
        let bounds = validate::bounds(&file)?;
        let solver = validate::solver(&file, &bounds)?;
        let simulation = validate::simulation(&file, &bounds)?;
        if let Some(s) = &file.subject {
            checks::positive("subject.mass_kg", s.mass_kg, "body mass in kg")?;
            checks::positive("subject.height_m", s.height_m, "height in m")?;
        }
        let mut ocp = Ocp {
            model,
            reference,
            weights,
            bounds,
            initial: Default::default(),
            t0: grid.t0,
            tf: grid.tf,
        };
        ocp.initial = initial::initial_state(&file, &ocp, &grid, &solver.static_opt, &bounds)?;
        if ocp.weights.tracks_acceleration() {
            initial::filtered_acceleration(&mut ocp, &grid, &solver.static_opt)?;
        }
        Ok(Problem {
            name: file.name.clone(),
            ocp,
            grid,
            solver,
            simulation,
            body_mass_kg: file.subject.as_ref().map(|s| s.mass_kg),
            file,
            file_sha256: None,
        })
    }

    /// The node times of the file's grid.
    pub fn grid_times(&self) -> Vec<f64> {
        self.grid.times()
    }

    /// Joint names, in order.
    pub fn joint_names(&self) -> Vec<String> {
        self.ocp.joint_names().to_vec()
    }

    /// Muscle names, in order.
    pub fn muscle_names(&self) -> Vec<String> {
        self.ocp.muscle_names()
    }

    /// Names of the moving segments (thigh, shank, foot), proximal first.
    pub fn segment_names(&self) -> Vec<String> {
        self.file
            .linkage
            .segments
            .iter()
            .map(|s| s.name.clone())
            .collect()
    }

    /// Reference angle, velocity and acceleration of joint j at t (rad, rad/s, rad/s^2).
    pub fn reference_at(&self, j: usize, t: f64) -> (f64, f64, f64) {
        self.ocp.reference.at(j, t)
    }
}

/// The OpenSim export of a problem's model (`model.osim`): the export
/// itself knows only the model and its names, not the problem file.
impl crate::interop::osim::OsimModel {
    pub fn from_problem(p: &Problem) -> Self {
        Self::new(p.name.clone(), p.ocp.model.clone(), p.segment_names())
    }
}
