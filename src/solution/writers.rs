//! Writers: `solution.json`, one CSV per quantity group, the model as an
//! OpenSim model (`model.osim`), OpenSim Storage (`.sto`) files of its
//! states, controls and muscle forces labelled with that model's paths,
//! its coordinates by name (`coordinates.mot`) and, for dynamic solutions,
//! the solution as a Moco trajectory (`moco_trajectory.sto`).

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use super::{EnergyRate, Solution};
use crate::interop::osim::{self, OsimModel};
use crate::output::{check_output_dir as check_dir, OutputError};

/// Files a run writes into its output directory.
pub const OUTPUT_FILES: &[&str] = &[
    "solution.json",
    "angles.csv",
    "controls.csv",
    "muscle_forces.csv",
    "joint_moments.csv",
    "energy_rate.csv",
    "states.sto",
    "controls.sto",
    "forces.sto",
    "coordinates.mot",
    MOCO_TRAJECTORY,
    osim::FILE_NAME,
];

/// The solution as a Moco trajectory (dynamic solutions only).
pub const MOCO_TRAJECTORY: &str = "moco_trajectory.sto";

/// Refuses an output directory where writing would replace one of the
/// user's inputs.
pub fn check_output_dir(out: &Path, inputs: &[&Path]) -> Result<(), OutputError> {
    check_dir(out, OUTPUT_FILES, inputs)
}

fn fmt_num(v: Option<&f64>) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.10e}"),
        _ => "nan".into(),
    }
}

/// A number of a `.sto` file: the shortest form that reads back to the same
/// f64, so OpenSim gets the solution's values exactly.
fn fmt_exact(v: Option<&f64>) -> String {
    match v {
        // -0 (e.g. a forward position v t at t = 0) as 0.
        Some(x) if *x == 0.0 => "0".into(),
        Some(x) if x.is_finite() => format!("{x:e}"),
        _ => "nan".into(),
    }
}

/// A table: a header and columns of equal length (shorter ones padded with nan).
struct Table<'a> {
    header: Vec<String>,
    cols: Vec<&'a [f64]>,
}

impl<'a> Table<'a> {
    fn new(time: &'a [f64], time_label: &str) -> Self {
        Table {
            header: vec![time_label.to_string()],
            cols: vec![time],
        }
    }

    fn push(&mut self, label: String, col: &'a [f64]) {
        self.header.push(label);
        self.cols.push(col);
    }

    fn write(&self, f: &mut impl Write, sep: &str) -> std::io::Result<()> {
        self.write_with(f, sep, fmt_num)
    }

    fn write_with(
        &self,
        f: &mut impl Write,
        sep: &str,
        fmt: fn(Option<&f64>) -> String,
    ) -> std::io::Result<()> {
        writeln!(f, "{}", self.header.join(sep))?;
        let n = self.cols[0].len();
        for i in 0..n {
            let row: Vec<String> = self.cols.iter().map(|c| fmt(c.get(i))).collect();
            writeln!(f, "{}", row.join(sep))?;
        }
        Ok(())
    }

    fn write_csv(&self, path: &Path) -> std::io::Result<()> {
        let mut f = std::io::BufWriter::new(fs::File::create(path)?);
        self.write(&mut f, ",")?;
        finish(f)
    }
}

/// Flushes a written file to the disk (a run's outputs are renamed into
/// place only once every byte is there, see [`crate::output::OutputTarget`]).
fn finish(f: std::io::BufWriter<fs::File>) -> std::io::Result<()> {
    let f = f.into_inner().map_err(|e| e.into_error())?;
    f.sync_all()?;
    crate::output::test_delay();
    Ok(())
}

/// Writes every output file of `sol`, a solution of the model `model`,
/// into `out`, returning the paths written. A run writes into its staging
/// directory ([`crate::output::OutputTarget`]), which is put in place as a
/// whole afterwards.
pub fn write_all(sol: &Solution, model: &OsimModel, out: &Path) -> std::io::Result<Vec<PathBuf>> {
    fs::create_dir_all(out)?;
    let mut written = vec![write_solution_json(sol, out)?];
    written.extend(write_csv_tables(sol, out)?);
    written.extend(write_storage_files(sol, model, out)?);
    written.extend(write_osim(model, out)?);
    Ok(written)
}

/// `solution.json`.
fn write_solution_json(sol: &Solution, out: &Path) -> std::io::Result<PathBuf> {
    let p = out.join("solution.json");
    let json = serde_json::to_string_pretty(sol).map_err(std::io::Error::other)?;
    let mut f = std::io::BufWriter::new(fs::File::create(&p)?);
    f.write_all(json.as_bytes())?;
    finish(f)?;
    Ok(p)
}

/// The CSV tables: angles, controls (a dynamic solution), muscle forces,
/// joint moments and energy rate (if the solution has it).
fn write_csv_tables(sol: &Solution, out: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    let time = &sol.time[..];
    let empty: Vec<f64> = Vec::new();

    // angles.csv: angle, reference and velocity per joint, degrees.
    let deg = |v: Option<&Vec<f64>>| -> Vec<f64> {
        v.unwrap_or(&empty).iter().map(|x| x.to_degrees()).collect()
    };
    let mut owned: Vec<(String, Vec<f64>)> = Vec::new();
    for j in sol.joint_names() {
        owned.push((format!("{j}_deg"), deg(sol.angles.get(&j))));
        owned.push((format!("{j}_ref_deg"), deg(sol.reference.get(&j))));
        owned.push((format!("{j}_vel_deg_per_s"), deg(sol.velocities.get(&j))));
    }
    let mut t = Table::new(time, "time_s");
    for (label, col) in &owned {
        t.push(label.clone(), col);
    }
    written.push(write_table(&t, out, "angles.csv")?);

    if let Some(controls) = &sol.controls {
        let mut t = Table::new(time, "time_s");
        for (m, s) in controls {
            t.push(m.clone(), s);
        }
        written.push(write_table(&t, out, "controls.csv")?);
    }

    // muscle_forces.csv: every per-node series of each muscle.
    let mut t = Table::new(time, "time_s");
    for (m, ms) in &sol.muscles {
        for (key, s) in muscle_columns(ms) {
            t.push(format!("{m}_{key}"), s);
        }
        for (j, s) in &ms.moment_arm {
            t.push(format!("{m}_moment_arm_{j}"), s);
        }
    }
    written.push(write_table(&t, out, "muscle_forces.csv")?);

    let mut t = Table::new(time, "time_s");
    for (j, jm) in &sol.joint_moments {
        t.push(format!("{j}_muscle"), &jm.muscle);
        t.push(format!("{j}_passive"), &jm.passive);
        t.push(format!("{j}_total"), &jm.total);
    }
    written.push(write_table(&t, out, "joint_moments.csv")?);

    if let Some(er) = &sol.energy_rate {
        let mut t = Table::new(time, "time_s");
        for (name, s) in EnergyRate::NAMES.iter().zip(er.series()) {
            t.push(name.to_string(), s);
        }
        written.push(write_table(&t, out, "energy_rate.csv")?);
    }
    Ok(written)
}

/// The OpenSim Storage files: states, coordinates, controls (a dynamic
/// solution), forces and the Moco trajectory (where there is one).
fn write_storage_files(
    sol: &Solution,
    model: &OsimModel,
    out: &Path,
) -> std::io::Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    let time = &sol.time[..];
    let states = state_columns(sol, model);
    written.push(write_states(&sol.time, &states, out)?);
    written.push(write_coordinates(sol, model, out)?);
    if let Some(controls) = &sol.controls {
        // controls.sto: each muscle's excitation (colloc's stimulation s).
        let mut t = Table::new(time, "time");
        for (m, s) in controls {
            t.push(osim::muscle_path(m), s);
        }
        written.push(write_storage(&t, out, "controls.sto", "colloc_controls")?);
    }
    // forces.sto: as OpenSim's ForceReporter, one column per muscle named
    // as the muscle, its force on the bones (colloc's F_M), N.
    let mut t = Table::new(time, "time");
    for (m, ms) in &sol.muscles {
        t.push(m.clone(), &ms.force);
    }
    written.push(write_storage(&t, out, "forces.sto", "colloc_forces")?);
    if let Some(p) = write_moco_trajectory(sol, &states, out)? {
        written.push(p);
    }
    Ok(written)
}

/// `model.osim`, if the export writes the whole model.
fn write_osim(model: &OsimModel, out: &Path) -> std::io::Result<Option<PathBuf>> {
    // model.osim: wherever the export writes the whole model (every
    // problem but one with a point that both moves and is conditional).
    if model.unexported().is_some() {
        return Ok(None);
    }
    let p = out.join(osim::FILE_NAME);
    let mut f = std::io::BufWriter::new(fs::File::create(&p)?);
    f.write_all(model.xml().as_bytes())?;
    finish(f)?;
    Ok(Some(p))
}

fn write_table(t: &Table, out: &Path, name: &str) -> std::io::Result<PathBuf> {
    let p = out.join(name);
    t.write_csv(&p)?;
    Ok(p)
}

/// A muscle's per-node series by name (absent ones left out).
fn muscle_columns(ms: &super::MuscleSeries) -> Vec<(&'static str, &[f64])> {
    let opt = [
        ("active_state", &ms.active_state),
        ("calcium", &ms.calcium),
        ("ce_length_norm", &ms.ce_length_norm),
        ("ce_velocity", &ms.ce_velocity),
        ("damper_force", &ms.damper_force),
        ("energy_rate", &ms.energy_rate),
    ];
    let mut cols: Vec<(&'static str, &[f64])> = opt
        .iter()
        .filter_map(|(k, v)| v.as_deref().map(|s| (*k, s)))
        .collect();
    cols.push(("force", &ms.force));
    for (k, v) in [
        ("isometric_force", &ms.isometric_force),
        ("parallel_force", &ms.parallel_force),
        ("tendon_force", &ms.tendon_force),
    ] {
        if let Some(s) = v {
            cols.push((k, s));
        }
    }
    cols.push(("length", &ms.length));
    cols.push(("velocity", &ms.velocity));
    cols
}

/// The columns of states.sto, labelled with the state paths of the
/// exported model ([`crate::interop::osim`]), so
/// `StatesTrajectory.createFromStatesTable` takes them with `model.osim`:
/// the pelvis coordinates (the prescribed motion), the joint coordinates
/// and, for dynamic solutions, each muscle's `activation` (colloc's active
/// state q(g)) and `normalized_tendon_force` (colloc's F_SE / P, so that
/// OpenSim's tendon force at these states is colloc's).
fn state_columns(sol: &Solution, model: &OsimModel) -> Vec<(String, Vec<f64>)> {
    let pelvis: Vec<[(f64, f64); 3]> = sol.time.iter().map(|&t| model.pelvis_state(t)).collect();
    let mut cols: Vec<(String, Vec<f64>)> = Vec::new();
    for c in 0..osim::PELVIS_COORDINATES.len() {
        let path = osim::pelvis_coordinate_path(c);
        cols.push((
            format!("{path}/value"),
            pelvis.iter().map(|p| p[c].0).collect(),
        ));
        cols.push((
            format!("{path}/speed"),
            pelvis.iter().map(|p| p[c].1).collect(),
        ));
    }
    for j in sol.joint_names() {
        let path = osim::coordinate_path(&j);
        let series = |m: &super::Named<Vec<f64>>| m.get(&j).cloned().unwrap_or_default();
        cols.push((format!("{path}/value"), series(&sol.angles)));
        cols.push((format!("{path}/speed"), series(&sol.velocities)));
    }
    for (m, ms) in &sol.muscles {
        let path = osim::muscle_path(m);
        if let Some(q) = &ms.active_state {
            cols.push((format!("{path}/activation"), q.clone()));
        }
        if let (Some(f), Some(p)) = (&ms.tendon_force, model.max_isometric_force(m)) {
            cols.push((
                format!("{path}/normalized_tendon_force"),
                f.iter().map(|x| x / p).collect(),
            ));
        }
    }
    cols
}

/// states.sto: OpenSim Storage, version 1, tab separated, radians, the
/// columns of [`state_columns`].
fn write_states(time: &[f64], cols: &[(String, Vec<f64>)], out: &Path) -> std::io::Result<PathBuf> {
    let mut t = Table::new(time, "time");
    for (label, col) in cols {
        t.push(label.clone(), col);
    }
    write_storage(&t, out, "states.sto", "colloc_states")
}

/// coordinates.mot: the coordinates by name, as OpenSim's IK tool writes
/// them (`Coordinates`, version 1, tab separated; radians and metres,
/// `inDegrees=no`), for the tools that match coordinates by name (the
/// inverse-dynamics tool, the analyze tool's `coordinates_file`): the
/// pelvis coordinates (their prescribed functions' values) and the joint
/// angles.
fn write_coordinates(sol: &Solution, model: &OsimModel, out: &Path) -> std::io::Result<PathBuf> {
    let pelvis: Vec<[(f64, f64); 3]> = sol.time.iter().map(|&t| model.pelvis_state(t)).collect();
    let mut cols: Vec<(String, Vec<f64>)> = Vec::new();
    for (c, name) in osim::PELVIS_COORDINATES.iter().enumerate() {
        cols.push((name.to_string(), pelvis.iter().map(|p| p[c].0).collect()));
    }
    for j in sol.joint_names() {
        let angles = sol.angles.get(&j).cloned().unwrap_or_default();
        cols.push((osim::coordinate_name(&j), angles));
    }
    let mut t = Table::new(&sol.time, "time");
    for (label, col) in &cols {
        t.push(label.clone(), col);
    }
    write_storage(&t, out, "coordinates.mot", "Coordinates")
}

/// moco_trajectory.sto: the solution as a `MocoTrajectory` file (Moco's
/// header: `num_states`, `num_controls`, ... and `version=3`; columns the
/// states, then the controls, then the multipliers), so that
/// `MocoTrajectory("moco_trajectory.sto")` loads it and `isCompatible`
/// holds with a `MocoStudy` of `model.osim`: the states of states.sto, the
/// excitations of controls.sto, and the Lagrange multipliers of the pelvis
/// coordinates' prescribed-motion constraints
/// ([`osim::MOCO_MULTIPLIERS`]), which colloc does not compute: `nan`.
/// Only for dynamic solutions (with controls and muscle states); None
/// otherwise.
fn write_moco_trajectory(
    sol: &Solution,
    states: &[(String, Vec<f64>)],
    out: &Path,
) -> std::io::Result<Option<PathBuf>> {
    let Some(controls) = &sol.controls else {
        return Ok(None);
    };
    let muscle_states = sol
        .muscles
        .values()
        .all(|m| m.active_state.is_some() && m.tendon_force.is_some());
    if !muscle_states {
        return Ok(None);
    }
    let unknown = vec![f64::NAN; sol.time.len()];
    let mut t = Table::new(&sol.time, "time");
    for (label, col) in states {
        t.push(label.clone(), col);
    }
    for (m, s) in controls {
        t.push(osim::muscle_path(m), s);
    }
    for name in osim::MOCO_MULTIPLIERS {
        t.push(name.to_string(), &unknown);
    }
    let p = out.join(MOCO_TRAJECTORY);
    let mut f = std::io::BufWriter::new(fs::File::create(&p)?);
    writeln!(f, "inDegrees=no")?;
    writeln!(f, "num_controls={}", controls.len())?;
    writeln!(f, "num_derivatives=0")?;
    writeln!(f, "num_input_controls=0")?;
    writeln!(f, "num_multipliers={}", osim::MOCO_MULTIPLIERS.len())?;
    writeln!(f, "num_parameters=0")?;
    writeln!(f, "num_slacks=0")?;
    writeln!(f, "num_states={}", states.len())?;
    writeln!(f, "DataType=double")?;
    writeln!(f, "version=3")?;
    writeln!(f, "OpenSimVersion=4.6")?;
    writeln!(f, "endheader")?;
    t.write_with(&mut f, "\t", fmt_exact)?;
    finish(f)?;
    Ok(Some(p))
}

/// An OpenSim Storage file (version 1, tab separated, `inDegrees=no`)
/// named `name` in its header.
fn write_storage(t: &Table, out: &Path, file: &str, name: &str) -> std::io::Result<PathBuf> {
    let p = out.join(file);
    let mut f = std::io::BufWriter::new(fs::File::create(&p)?);
    writeln!(f, "{name}")?;
    writeln!(f, "version=1")?;
    writeln!(f, "nRows={}", t.cols[0].len())?;
    writeln!(f, "nColumns={}", t.header.len())?;
    writeln!(f, "inDegrees=no")?;
    writeln!(f, "endheader")?;
    t.write_with(&mut f, "\t", fmt_exact)?;
    finish(f)?;
    Ok(p)
}
