//! Readers of OpenSim's files, for `colloc import` (issue 21): models
//! ([`osim`]: bodies, joints, muscles and their paths, coupler constraints),
//! motions and force-plate tables ([`mot`]: `.mot`/`.sto`), and gait events
//! and external-load descriptions ([`grf`]).
//!
//! The readers take OpenSim 4's XML as OpenSim 4 reads it, with OpenSim's
//! class defaults for missing properties (each reader says which, citing the
//! opensim-org/opensim-core source), and refuse what they cannot represent
//! exactly, naming the element. Every error is an [`OsimError`]: the file,
//! the element (an XML element path such as
//! `/forceset/vasti_r/GeometryPath/PathPointSet/MovingPathPoint[vas_int_r-P4]/x_location`,
//! or a line and column of a table) and what is wrong.

pub mod grf;
pub mod mot;
pub mod osim;

pub use grf::{
    parse_external_loads, read_external_loads, swing_windows, ExternalForce, SwingError,
};
pub use mot::{parse_storage, read_storage, Storage};
pub use osim::{
    parse_osim, read_osim, FrameRef, JointKind, MotionType, OsimBody, OsimCoordinate, OsimCoupler,
    OsimFunction, OsimJoint, OsimModel, OsimMuscle, OsimPath, OsimPathPoint, PointAxis,
    TransformAxis,
};

use std::fmt;
use std::path::Path;

/// An error reading an OpenSim file: where, and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct OsimError {
    /// The file as the caller named it.
    pub file: String,
    /// The XML element path, or the line (and column) of a table.
    pub element: String,
    pub message: String,
}

impl fmt::Display for OsimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}: {}", self.file, self.element, self.message)
    }
}

impl std::error::Error for OsimError {}

pub(crate) fn error(file: &str, element: &str, message: impl Into<String>) -> OsimError {
    OsimError {
        file: file.to_string(),
        element: element.to_string(),
        message: message.into(),
    }
}

/// The largest OpenSim file read, bytes (models with many muscles are a
/// few MB; a minute of 1000 Hz force-plate data about 20 MB).
pub const MAX_FILE_BYTES: u64 = 256 << 20;

/// A file's text, or an error naming it: a regular file (not a FIFO or a
/// device) of at most [`MAX_FILE_BYTES`], in UTF-8.
pub(crate) fn read_text(path: &Path) -> Result<(String, String), OsimError> {
    let label = path.display().to_string();
    let bytes = crate::output::kind::read_regular(path, MAX_FILE_BYTES, "OpenSim file")
        .map_err(|e| error(&label, "(file)", format!("cannot read the file: {e}")))?;
    match String::from_utf8(bytes) {
        Ok(t) => Ok((t, label)),
        Err(e) => Err(error(
            &label,
            "(file)",
            format!("cannot read the file: not UTF-8 text ({e})"),
        )),
    }
}

/// OpenSim writes element names such as `HuntCrossleyForce::ContactParametersSet`,
/// which are not XML names; its own parser takes them. The "::" inside tag
/// names becomes "__" (same length, so lines and columns stay right).
pub(crate) fn opensim_tag_names(text: &str) -> std::borrow::Cow<'_, str> {
    if !text.contains("::") {
        return std::borrow::Cow::Borrowed(text);
    }
    let mut b = text.as_bytes().to_vec();
    let name_byte = |c: u8| c.is_ascii_alphanumeric() || b"_:.-".contains(&c);
    let mut i = 0;
    while i < b.len() {
        if b[i] != b'<' {
            i += 1;
            continue;
        }
        let mut j = i + 1;
        if j < b.len() && b[j] == b'/' {
            j += 1;
        }
        while j < b.len() && name_byte(b[j]) {
            if b[j] == b':' && j + 1 < b.len() && b[j + 1] == b':' {
                b[j] = b'_';
                b[j + 1] = b'_';
                j += 2;
            } else {
                j += 1;
            }
        }
        i = j;
    }
    // Only ASCII bytes were replaced by ASCII bytes.
    std::borrow::Cow::Owned(String::from_utf8(b).unwrap_or_else(|_| text.to_string()))
}

/// Parses XML, turning the parser's error into one with its line and column.
pub(crate) fn parse_xml<'i>(
    text: &'i str,
    file: &str,
) -> Result<roxmltree::Document<'i>, OsimError> {
    let opts = roxmltree::ParsingOptions {
        allow_dtd: true,
        ..Default::default()
    };
    roxmltree::Document::parse_with_options(text, opts).map_err(|e| {
        let p = e.pos();
        error(
            file,
            &format!("line {}, column {}", p.row, p.col),
            format!("malformed XML: {e}"),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn double_colons_in_tag_names_only() {
        let t = "<A::B x=\"a::b\">c::d<!-- e::f --></A::B>";
        let out = opensim_tag_names(t);
        assert_eq!(out, "<A__B x=\"a::b\">c::d<!-- e::f --></A__B>");
        assert_eq!(out.len(), t.len());
        assert!(matches!(
            opensim_tag_names("<a/>"),
            std::borrow::Cow::Borrowed(_)
        ));
    }

    #[test]
    fn display_is_file_element_message() {
        let e = error("m.osim", "/bodyset/femur_r/mass", "bad");
        assert_eq!(e.to_string(), "m.osim: /bodyset/femur_r/mass: bad");
    }
}
