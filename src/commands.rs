//! The commands that are not a run, a bench or a sweep, each a function of
//! its parsed flags returning the exit code: the top layer, which may use
//! every other.

use std::path::Path;
use std::process::ExitCode;

use crate::interop::osim::{OsimModel, MUSCLE_CLASS, PELVIS, PELVIS_JOINT};
use crate::problem::Problem;

/// `colloc export-osim PROBLEM --out FILE`: writes the problem's model as
/// an OpenSim model (through a temporary file renamed over FILE).
pub fn export_osim(problem: &Path, out: &Path) -> ExitCode {
    let p = match Problem::load(problem) {
        Ok(p) => p,
        Err(e) => {
            crate::errln!("error: {}: {e}", problem.display());
            return ExitCode::from(2);
        }
    };
    if crate::output::same_file(out, problem) {
        crate::errln!(
            "error: refusing to write {}: it is the problem file; choose another --out",
            out.display()
        );
        return ExitCode::from(2);
    }
    if out.is_dir() {
        crate::errln!(
            "error: --out {}: expected a file name, it is a directory",
            out.display()
        );
        return ExitCode::from(2);
    }
    // A device, FIFO or symbolic link at --out is refused, not replaced.
    if let Err(e) = crate::output::check_output_file(out) {
        crate::errln!("error: --out {e}");
        return ExitCode::from(2);
    }
    let m = OsimModel::from_problem(&p);
    if let Some(what) = m.unexported() {
        crate::errln!(
            "error: {}: the OpenSim export cannot write {what}; nothing written",
            problem.display()
        );
        return ExitCode::from(2);
    }
    if let Err(e) = crate::output::write_file_atomically(out, m.xml().as_bytes()) {
        crate::errln!("error: cannot write {}: {e}", out.display());
        return ExitCode::from(1);
    }
    crate::outln!(
        "wrote {}: {} bodies ({PELVIS} and {}), joints {PELVIS_JOINT} (prescribed) and {}, {} {MUSCLE_CLASS}s, total mass {} kg",
        out.display(),
        1 + m.segment_names.len(),
        m.segment_names.join(", "),
        m.model.joint_names.join(", "),
        m.model.muscles.len(),
        m.total_mass()
    );
    ExitCode::SUCCESS
}
