//! A borrowed dense matrix: the equality constraint matrix `R` (m x n).

use crate::error::Error;

/// How the entries of a [`Matrix`] are laid out in its slice.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// Row after row: entry `(i, j)` at `i * cols + j`.
    RowMajor,
    /// Column after column: entry `(i, j)` at `j * rows + i`.
    ColMajor,
}

/// A dense `rows x cols` matrix borrowed from a slice (no copy).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Matrix<'a> {
    rows: usize,
    cols: usize,
    data: &'a [f64],
    layout: Layout,
}

impl<'a> Matrix<'a> {
    /// A matrix over `data` in the given layout; `data` must hold exactly
    /// `rows * cols` entries.
    pub fn new(rows: usize, cols: usize, data: &'a [f64], layout: Layout) -> Result<Self, Error> {
        if rows.checked_mul(cols) != Some(data.len()) {
            return Err(Error::DataLength {
                rows,
                cols,
                len: data.len(),
            });
        }
        Ok(Self {
            rows,
            cols,
            data,
            layout,
        })
    }

    /// A row-major matrix (see [`Layout::RowMajor`]).
    pub fn row_major(rows: usize, cols: usize, data: &'a [f64]) -> Result<Self, Error> {
        Self::new(rows, cols, data, Layout::RowMajor)
    }

    /// A column-major matrix (see [`Layout::ColMajor`]).
    pub fn col_major(rows: usize, cols: usize, data: &'a [f64]) -> Result<Self, Error> {
        Self::new(rows, cols, data, Layout::ColMajor)
    }

    /// The `M x columns.len()` matrix whose column `j` is `columns[j]`.
    pub fn from_columns<const M: usize>(columns: &'a [[f64; M]]) -> Self {
        Self {
            rows: M,
            cols: columns.len(),
            data: columns.as_flattened(),
            layout: Layout::ColMajor,
        }
    }

    /// The `rows.len() x N` matrix whose row `i` is `rows[i]`.
    pub fn from_rows<const N: usize>(rows: &'a [[f64; N]]) -> Self {
        Self {
            rows: rows.len(),
            cols: N,
            data: rows.as_flattened(),
            layout: Layout::RowMajor,
        }
    }

    /// Number of rows `m`.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns `n`.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// The layout of the underlying slice.
    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// Entry `(row, col)`. Panics if out of range, like slice indexing.
    #[inline]
    pub fn get(&self, row: usize, col: usize) -> f64 {
        assert!(
            row < self.rows && col < self.cols,
            "Matrix::get({row}, {col}) out of range for a {} x {} matrix",
            self.rows,
            self.cols
        );
        match self.layout {
            Layout::RowMajor => self.data[row * self.cols + col],
            Layout::ColMajor => self.data[col * self.rows + row],
        }
    }

    /// The largest `|entry|` (0 for an empty matrix).
    pub fn max_abs(&self) -> f64 {
        self.data.iter().fold(0.0f64, |m, r| m.max(r.abs()))
    }

    /// The first entry that is not finite, as `(row, col, value)`, in the
    /// order of the layout.
    pub(crate) fn first_non_finite(&self) -> Option<(usize, usize, f64)> {
        let k = self.data.iter().position(|v| !v.is_finite())?;
        let (row, col) = match self.layout {
            Layout::RowMajor => (k / self.cols, k % self.cols),
            Layout::ColMajor => (k % self.rows, k / self.rows),
        };
        Some((row, col, self.data[k]))
    }
}
