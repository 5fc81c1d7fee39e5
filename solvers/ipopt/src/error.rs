//! Why a solve could not start: typed errors that name what is wrong.

use std::path::PathBuf;

use thiserror::Error;

use crate::registry::{OptionKind, ValueType, IPOPT_REGISTRY_VERSION};
use crate::value::OptionValue;

/// Why a solve could not run Ipopt. Every variant is found before Ipopt
/// iterates (most before Ipopt is touched).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum IpoptError {
    /// An option with an unknown name, or a value of the wrong type, out of
    /// range, not finite or not a valid setting; [`IpoptError::option_fault`]
    /// says which, and what was expected.
    #[error("Ipopt option {name} = {value}: {fault}")]
    RejectedOption {
        name: String,
        value: OptionValue,
        fault: OptionFault,
    },
    /// A setting the option table accepts but this Ipopt build cannot run
    /// (see [`Unsupported`]).
    #[error("{0}")]
    Unsupported(Unsupported),
    /// An option that names a file, refused (see [`crate::Options`]).
    #[error("Ipopt option {name} = \"{value}\" refused: {fault}")]
    FileOption {
        name: String,
        value: String,
        fault: FileOptionFault,
    },
    /// Ipopt could not create or initialise the problem.
    #[error("could not create the Ipopt problem: {0}")]
    ProblemCreation(CreationFault),
    /// The NLP's sizes, bounds, structures or scaling are unusable.
    #[error("invalid NLP for Ipopt: {0}")]
    InvalidProblem(ProblemFault),
    /// The start point or multipliers do not fit the NLP.
    #[error("invalid start for Ipopt: {0}")]
    InvalidStart(StartFault),
}

impl IpoptError {
    /// For [`IpoptError::RejectedOption`]: what is wrong with the option and
    /// what was expected (derived from the same option table the check
    /// used). `None` for the other variants.
    pub fn option_fault(&self) -> Option<OptionFault> {
        match self {
            IpoptError::RejectedOption { fault, .. } => Some(*fault),
            _ => None,
        }
    }
}

/// A setting that Ipopt's option table accepts but that the Ipopt this crate
/// links (Debian's 3.11.9, built with MUMPS and without HSL) cannot run:
/// refused before Ipopt is touched, because Ipopt would refuse it only after
/// the solve has started, end the process, or crash.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Unsupported {
    /// A `linear_solver` other than `mumps` (the only one in this build).
    #[error("linear_solver {0} is not available in this Ipopt build; only mumps is")]
    LinearSolver(String),
    /// A setting that needs a library this build lacks. With
    /// `nlp_scaling_method equilibration-based` Ipopt ends the whole process
    /// (HSL's MC19 is loaded at the first scaling); the others make it stop
    /// with `Invalid_Option` after the problem was set up.
    #[error("{name} {value} needs {library}, which this Ipopt build lacks; {instead}")]
    MissingLibrary {
        name: String,
        value: String,
        library: &'static str,
        instead: &'static str,
    },
    /// `warm_start_target_mu` above 0 (an option Ipopt marks unsupported):
    /// Ipopt 3.11.9's warm-start initializer then crashes the process
    /// (SIGSEGV) on every warm start.
    #[error("warm_start_target_mu {0:e} crashes this Ipopt (3.11.9) on a warm start; only values <= 0 (the default 0: off) are supported")]
    WarmStartTargetMu(f64),
}

/// What is wrong with one option: its name ([`OptionFault::UnknownName`]) or
/// its value (every other variant), with what was expected.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum OptionFault {
    #[error("wrong name: Ipopt {IPOPT_REGISTRY_VERSION} has no option of this name{}",
        .suggestion.map(|s| format!(" (did you mean {s}?)")).unwrap_or_default())]
    UnknownName { suggestion: Option<&'static str> },
    #[error("wrong value type: expected {expected}, got {given}")]
    WrongType {
        expected: OptionKind,
        given: ValueType,
    },
    #[error("wrong value: not finite (expected {expected})")]
    NotFinite { expected: OptionKind },
    #[error("wrong value: out of range (expected {expected})")]
    OutOfRange { expected: OptionKind },
    #[error("wrong value: not a valid setting (expected {expected})")]
    NotAChoice { expected: OptionKind },
    /// The option table accepts the value but the linked Ipopt refused it
    /// (a different Ipopt version than the table's).
    #[error(
        "Ipopt refused it, although the option table of Ipopt {IPOPT_REGISTRY_VERSION} accepts it"
    )]
    RefusedByIpopt,
}

impl OptionFault {
    /// True when the name is wrong; false when the value is.
    pub fn is_name_fault(&self) -> bool {
        matches!(self, OptionFault::UnknownName { .. })
    }
}

/// Why an option that names a file was refused.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum FileOptionFault {
    #[error("file output is off (no output directory was allowed, see Options::allow_output_dir)")]
    NoOutputDir,
    #[error("expected a plain file name (no directory part, not . or ..), written inside the output directory")]
    NotAPlainName,
    #[error("the output directory {dir:?} is not an existing directory")]
    OutputDirMissing { dir: PathBuf },
    #[error("{path:?} exists and is not a regular file (a symbolic link, a directory, ...)")]
    NotARegularFile { path: PathBuf },
    #[error("the output directory {dir:?} is not valid UTF-8")]
    NotUtf8 { dir: PathBuf },
    #[error("expected \"\": this wrapper never reads an Ipopt options file")]
    OptionsFileRefused,
    #[error("a free-form (file name) option this wrapper does not pass to Ipopt")]
    NotSupported,
}

/// Why Ipopt could not set the problem up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum CreationFault {
    /// `cnlp_create_problem` returned this `CNLP_CreateProblemStatus`.
    #[error("cnlp_create_problem status {0}")]
    Create(i32),
    /// `cnlp_init_solution` failed (a size or start-point callback failed).
    #[error("cnlp_init_solution failed")]
    InitSolution,
}

/// Which bound array of an NLP.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BoundArray {
    VariableLower,
    VariableUpper,
    ConstraintLower,
    ConstraintUpper,
}

impl std::fmt::Display for BoundArray {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            BoundArray::VariableLower => "variable lower bound",
            BoundArray::VariableUpper => "variable upper bound",
            BoundArray::ConstraintLower => "constraint lower bound",
            BoundArray::ConstraintUpper => "constraint upper bound",
        })
    }
}

/// Which sparse structure of an NLP.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StructureKind {
    Jacobian,
    Hessian,
}

impl std::fmt::Display for StructureKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            StructureKind::Jacobian => "Jacobian structure",
            StructureKind::Hessian => "Hessian structure",
        })
    }
}

/// What is wrong with an NLP.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum ProblemFault {
    #[error("no variables")]
    NoVariables,
    /// A size (`what`) beyond Ipopt's 32-bit indices.
    #[error("{what} = {value} exceeds i32")]
    TooLarge { what: &'static str, value: usize },
    #[error("{which}[{index}] is NaN")]
    NanBound { which: BoundArray, index: usize },
    #[error("{which} entry {entry} = ({row}, {col}) is outside {rows} x {cols}")]
    StructureOutOfRange {
        which: StructureKind,
        entry: usize,
        row: usize,
        col: usize,
        rows: usize,
        cols: usize,
    },
    #[error(
        "scaling has {variables} variable and {constraints} constraint factors for {n} \
         variables and {m} constraints (give all or none)"
    )]
    ScalingLength {
        variables: usize,
        constraints: usize,
        n: usize,
        m: usize,
    },
}

/// Which part of a [`crate::Start`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StartPart {
    X,
    ZLower,
    ZUpper,
    Lambda,
}

impl std::fmt::Display for StartPart {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            StartPart::X => "x",
            StartPart::ZLower => "z_lower",
            StartPart::ZUpper => "z_upper",
            StartPart::Lambda => "lambda",
        })
    }
}

/// What is wrong with a [`crate::Start`].
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum StartFault {
    #[error("{part} has {len} entries, the NLP needs {expected}")]
    WrongLength {
        part: StartPart,
        len: usize,
        expected: usize,
    },
    #[error("{part}[{index}] = {value} is not finite")]
    NotFinite {
        part: StartPart,
        index: usize,
        value: f64,
    },
    /// Bound multipliers are >= 0 in Ipopt's convention (for both bounds).
    #[error("{part}[{index}] = {value} is negative (bound multipliers are >= 0)")]
    NegativeMultiplier {
        part: StartPart,
        index: usize,
        value: f64,
    },
}
