//! Errors from invalid input. An infeasible problem is not an error: it is
//! reported as [`Status::Infeasible`](crate::Status::Infeasible).

use thiserror::Error;

/// Invalid problem data or settings, or a Clarabel setup failure.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Error {
    /// The exponent `p` is not finite or not above 1.
    #[error("exponent must be finite and > 1, got {value}")]
    Exponent {
        /// The value given.
        value: f64,
    },
    /// No variables (no weights).
    #[error("weights must hold at least one entry (one per variable), got none")]
    NoVariables,
    /// A weight not finite and positive.
    #[error("weights[{index}] must be finite and > 0, got {value}")]
    Weight {
        /// Variable index.
        index: usize,
        /// The value given.
        value: f64,
    },
    /// A matrix slice whose length is not `rows * cols`.
    #[error("a {rows} x {cols} matrix needs {rows} * {cols} entries, got {len}")]
    DataLength {
        /// Rows asked for.
        rows: usize,
        /// Columns asked for.
        cols: usize,
        /// Entries given.
        len: usize,
    },
    /// `R` has a number of columns other than the number of weights.
    #[error("R has {columns} columns but there are {weights} weights (one column per variable expected)")]
    Columns {
        /// Columns of `R`.
        columns: usize,
        /// Entries of the weights.
        weights: usize,
    },
    /// `t` has a length other than the number of rows of `R`.
    #[error("t has {rhs} entries but R has {rows} rows (one right-hand side per row expected)")]
    Rows {
        /// Rows of `R`.
        rows: usize,
        /// Entries of `t`.
        rhs: usize,
    },
    /// An entry of `R` not finite.
    #[error("R[{row}][{col}] must be finite, got {value}")]
    Entry {
        /// Row (equation) index.
        row: usize,
        /// Column (variable) index.
        col: usize,
        /// The value given.
        value: f64,
    },
    /// An entry of `t` not finite.
    #[error("t[{row}] must be finite, got {value}")]
    Rhs {
        /// Row index.
        row: usize,
        /// The value given.
        value: f64,
    },
    /// Upper bounds of a length other than the number of variables.
    #[error("upper has {upper} entries but there are {weights} weights (one bound per variable expected)")]
    UpperLength {
        /// Entries of the upper bounds.
        upper: usize,
        /// Entries of the weights.
        weights: usize,
    },
    /// An upper bound negative or NaN (`+inf` means unbounded).
    #[error("upper[{index}] must be >= 0 (or +inf for no bound), got {value}")]
    Upper {
        /// Variable index.
        index: usize,
        /// The value given.
        value: f64,
    },
    /// A setting out of its range.
    #[error("settings.{name} must be {expected}, got {value}")]
    Setting {
        /// The setting's field name.
        name: &'static str,
        /// What it must be.
        expected: &'static str,
        /// The value given.
        value: f64,
    },
    /// Clarabel rejected the problem data or settings (a bug, not bad input).
    #[error("Clarabel setup failed: {0}")]
    Solver(String),
}
