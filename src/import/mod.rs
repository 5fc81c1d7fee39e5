//! `colloc import`: a problem file from a user's OpenSim model and trial.
//!
//! The sagittal leg of one side is read from the model: the pelvis (its
//! motion prescribed from the trial), the thigh, the shank and the foot
//! (bodies welded below it lumped in), the joints between them (pins, or
//! CustomJoints whose translations are functions of the joint angle), and
//! the muscles whose paths lie on those bodies (or are polynomials of the
//! leg's joint angles, OpenSim's FunctionBasedPath), with their own forces and
//! lengths. What OpenSim's muscles have no counterpart for (the paper's
//! activation, Hill and heat constants, the passive joints) takes Davy &
//! Audu (1987)'s values, and every number says where it came from.
//! See docs/import.md.

mod build;
mod chain;
mod groups;
mod joint;
mod muscles;
mod paper;
mod planar;
mod segments;
mod trial;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Args;

use crate::interop::opensim::grf::swing_windows;
use crate::interop::opensim::mot::read_storage;
use crate::interop::opensim::osim::read_osim;
use crate::problem::schema::ProblemFile;

pub use self::build::build;

/// The flags of `colloc import`.
#[derive(Debug, Args)]
pub struct ImportArgs {
    /// The OpenSim model (.osim, format 4.0 or later).
    pub model: PathBuf,
    /// The inverse-kinematics result of the trial (.mot): the model's
    /// coordinates over time, `inDegrees` in its header.
    #[arg(long)]
    pub motion: PathBuf,
    /// Ground reaction forces (.mot): the swing window is found where the
    /// side's vertical force is below `--threshold`.
    #[arg(long, conflicts_with = "window")]
    pub grf: Option<PathBuf>,
    /// The GRF column of the side's vertical force (default
    /// `ground_force_vy` for r, `1_ground_force_vy` for l, as OpenSim's
    /// example trials name them; see the trial's ExternalLoads file).
    #[arg(long, requires = "grf")]
    pub grf_column: Option<String>,
    /// Vertical force below which the foot is in swing, N.
    #[arg(long, default_value_t = 20.0)]
    pub threshold: f64,
    /// Which complete swing of the GRF file to take, 1 for the first.
    #[arg(long, default_value_t = 1)]
    pub swing: usize,
    /// The window T0:T1 in the motion's time, s (instead of --grf).
    #[arg(long, value_parser = parse_window)]
    pub window: Option<(f64, f64)>,
    /// The leg: r or l (the suffix of the model's body names).
    #[arg(long, default_value = "r")]
    pub side: String,
    /// Muscles to import, comma-separated (default: every muscle of the
    /// side). An entry GROUP=A+B+... lumps OpenSim muscles A, B, ... into
    /// one colloc muscle GROUP (forces summed, lengths force-weighted, the
    /// path of the strongest member; docs/import.md).
    #[arg(long, value_delimiter = ',')]
    pub muscles: Option<Vec<String>>,
    /// Grid nodes of the problem.
    #[arg(long, default_value_t = 101)]
    pub nodes: usize,
    /// Planarise a 3-D model: hold the coordinates that rotate the leg out
    /// of the sagittal plane (hip adduction and rotation, pelvis list and
    /// rotation, pelvis_tz) at `zero`, or (`motion`) the hip's at their
    /// mean over the window, applied to the points of the muscles between
    /// the pelvis and the thigh (docs/import.md). Default: refuse them,
    /// naming the element.
    #[arg(long, value_enum)]
    pub hold: Option<Hold>,
    /// Take a joint's oblique rotation axis (the ankle of Delp's models,
    /// about 11.8 degrees from z) as z, the angle unchanged. The foot's
    /// points then move in the plane; the error against OpenSim is in
    /// docs/import.md. Default: refuse, naming the element.
    #[arg(long)]
    pub oblique_as_z: bool,
    /// The problem file to write.
    #[arg(long)]
    pub out: PathBuf,
}

/// What `--hold` holds the out-of-plane coordinates at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Hold {
    /// At 0: the leg stays in the plane if the held rotations come after
    /// the sagittal one (or their frames are aligned).
    Zero,
    /// The hip's at their mean over the window: the thigh turned by them
    /// after flexion, exactly for the muscles between the pelvis and the
    /// thigh (their thigh points turned); the linkage, and the muscles that
    /// reach below the knee, as with `zero`. The pelvis' at 0.
    Motion,
}

/// Largest angle between an oblique axis and z that `--oblique-as-z` takes.
const OBLIQUE_MAX_DEG: f64 = 30.0;

/// A `--window` that is not T0:T1 with finite T0 < T1, in s.
#[derive(Debug, thiserror::Error)]
pub enum WindowError {
    #[error("expected T0:T1 in s, got `{0}`")]
    Form(String),
    #[error("T0 `{0}` is not a number")]
    Start(String),
    #[error("T1 `{0}` is not a number")]
    End(String),
    #[error("expected finite T0 < T1, got {0}:{1}")]
    Order(f64, f64),
}

fn parse_window(s: &str) -> Result<(f64, f64), WindowError> {
    let (a, b) = s
        .split_once(':')
        .ok_or_else(|| WindowError::Form(s.to_string()))?;
    let t0: f64 = a
        .trim()
        .parse()
        .map_err(|_| WindowError::Start(a.to_string()))?;
    let t1: f64 = b
        .trim()
        .parse()
        .map_err(|_| WindowError::End(b.to_string()))?;
    if !(t0.is_finite() && t1.is_finite() && t1 > t0) {
        return Err(WindowError::Order(t0, t1));
    }
    Ok((t0, t1))
}

/// An import that cannot go on: what, and where (an XML element, a column,
/// a flag).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct ImportError(pub String);

fn fail<T>(msg: impl Into<String>) -> Result<T, ImportError> {
    Err(ImportError(msg.into()))
}

/// Time margin of the reference and the pelvis fit beyond the window, s
/// (a spline through more than the window gives better end velocities).
const MARGIN_S: f64 = 0.1;
/// Degree of the least-squares polynomials of the pelvis motion.
const PELVIS_DEGREE: usize = 5;
/// Orientations and out-of-plane values below this are taken as zero.
const PLANAR_TOL: f64 = 1e-9;

/// `colloc import`: read, build, check, write. Exit 2 on bad input (nothing
/// written), 1 if the file cannot be written.
pub fn main(args: &ImportArgs) -> ExitCode {
    for input in [Some(&args.model), Some(&args.motion), args.grf.as_ref()]
        .into_iter()
        .flatten()
    {
        if crate::output::same_file(&args.out, input) {
            crate::errln!(
                "error: refusing to write {}: it is an input; choose another --out",
                args.out.display()
            );
            return ExitCode::from(2);
        }
    }
    if args.out.is_dir() {
        crate::errln!(
            "error: --out {}: expected a file name, it is a directory",
            args.out.display()
        );
        return ExitCode::from(2);
    }
    let file = match import(args) {
        Ok(f) => f,
        Err(e) => {
            crate::errln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let mut text = match serde_json::to_string_pretty(&file) {
        Ok(t) => t,
        Err(e) => {
            crate::errln!("error: cannot serialize the problem: {e}");
            return ExitCode::from(1);
        }
    };
    text.push('\n');
    // What `colloc check` would say, before anything is written.
    if let Err(e) = crate::problem::Problem::from_json(&text) {
        crate::errln!("error: the imported problem does not pass its own check: {e}");
        return ExitCode::from(2);
    }
    if let Err(e) = crate::output::write_file_atomically(&args.out, text.as_bytes()) {
        crate::errln!("error: cannot write {}: {e}", args.out.display());
        return ExitCode::from(1);
    }
    crate::outln!(
        "wrote {}: {} segments ({}), joints {}, {} muscles ({}), swing {:.4} s",
        args.out.display(),
        file.linkage.segments.len(),
        file.linkage
            .segments
            .iter()
            .map(|s| s.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        file.joints
            .iter()
            .map(|j| j.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        file.muscles.len(),
        file.muscles
            .iter()
            .map(|m| m.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        file.grid.tf_s
    );
    for n in &file.notes {
        crate::outln!("  note: {n}");
    }
    ExitCode::SUCCESS
}

/// The problem file from the flags' files.
pub fn import(args: &ImportArgs) -> Result<ProblemFile, ImportError> {
    let model = read_osim(&args.model).map_err(|e| ImportError(e.to_string()))?;
    let motion = read_storage(&args.motion).map_err(|e| ImportError(e.to_string()))?;
    let side = match args.side.as_str() {
        "r" | "l" => args.side.as_str(),
        s => return fail(format!("--side: expected r or l, got `{s}`")),
    };
    let window = match (args.window, &args.grf) {
        (Some(w), _) => Window {
            t0: w.0,
            t1: w.1,
            source: format!("--window {}:{} s", w.0, w.1),
        },
        (None, Some(grf)) => grf_window(grf, args, side)?,
        (None, None) => return fail("give the swing window: --grf GRF.mot or --window T0:T1"),
    };
    let label = args.model.display().to_string();
    build(
        &model,
        &label,
        &motion,
        &args.motion.display().to_string(),
        side,
        &window,
        args,
    )
}

/// The swing window: from t0 to t1 of the motion's time.
pub struct Window {
    pub t0: f64,
    pub t1: f64,
    pub source: String,
}

fn grf_window(grf: &Path, args: &ImportArgs, side: &str) -> Result<Window, ImportError> {
    let table = read_storage(grf).map_err(|e| ImportError(e.to_string()))?;
    let column = args.grf_column.clone().unwrap_or_else(|| {
        if side == "r" {
            "ground_force_vy"
        } else {
            "1_ground_force_vy"
        }
        .to_string()
    });
    let swings = swing_windows(&table, &column, args.threshold)
        .map_err(|e| ImportError(format!("{}: {e}", grf.display())))?;
    if swings.is_empty() {
        return fail(format!(
            "{}: column {column}: no complete swing (the force below {} N between two stances)",
            grf.display(),
            args.threshold
        ));
    }
    if args.swing == 0 || args.swing > swings.len() {
        return fail(format!(
            "--swing {}: {} has {} complete swing(s) in column {column}: {}",
            args.swing,
            grf.display(),
            swings.len(),
            swings
                .iter()
                .map(|(a, b)| format!("{a:.4}-{b:.4} s"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    let (t0, t1) = swings[args.swing - 1];
    let name = grf
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_default();
    Ok(Window {
        t0,
        t1,
        source: format!(
            "swing {} of {name}: {column} below {} N from {t0:.4} s (toe-off) to {t1:.4} s (heel strike), crossings interpolated linearly between samples",
            args.swing, args.threshold
        ),
    })
}
