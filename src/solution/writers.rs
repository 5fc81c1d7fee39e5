//! Writers: `solution.json`, one CSV per quantity group, and an OpenSim
//! Storage (`.sto`) file of states and controls.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use serde_json::Value;

/// Files a run writes into its output directory.
pub const OUTPUT_FILES: &[&str] = &[
    "solution.json",
    "angles.csv",
    "controls.csv",
    "muscle_forces.csv",
    "joint_moments.csv",
    "energy_rate.csv",
    "states.sto",
];

/// Refuses an output directory where writing would replace one of the
/// user's inputs.
pub fn check_output_dir(out: &Path, inputs: &[&Path]) -> Result<(), String> {
    if out.exists() && !out.is_dir() {
        return Err(format!(
            "--out {}: expected a directory, it is a file",
            out.display()
        ));
    }
    for name in OUTPUT_FILES {
        let target = out.join(name);
        for input in inputs {
            if same_file(&target, input) {
                return Err(format!(
                    "refusing to write {}: it is an input of this run; choose another --out directory",
                    target.display()
                ));
            }
        }
    }
    Ok(())
}

/// Whether two paths name the same file: the same (device, inode) on Unix,
/// so hard and symbolic links are caught too.
fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (fs::metadata(a), fs::metadata(b)) {
            (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        match (fs::canonicalize(a), fs::canonicalize(b)) {
            (Ok(x), Ok(y)) => x == y,
            _ => false,
        }
    }
}

fn series<'a>(doc: &'a Value, path: &[&str]) -> Option<&'a Vec<Value>> {
    let mut v = doc;
    for p in path {
        v = v.get(*p)?;
    }
    v.as_array()
}

fn write_csv(path: &Path, header: &[String], cols: &[&Vec<Value>]) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(fs::File::create(path)?);
    writeln!(f, "{}", header.join(","))?;
    let n = cols.first().map(|c| c.len()).unwrap_or(0);
    for i in 0..n {
        let row: Vec<String> = cols.iter().map(|c| fmt_num(c.get(i))).collect();
        writeln!(f, "{}", row.join(","))?;
    }
    f.flush()
}

fn fmt_num(v: Option<&Value>) -> String {
    match v.and_then(|x| x.as_f64()) {
        Some(x) => format!("{x:.10e}"),
        None => "nan".into(),
    }
}

fn keys(v: Option<&Value>) -> Vec<String> {
    v.and_then(|x| x.as_object())
        .map(|m| m.keys().cloned().collect())
        .unwrap_or_default()
}

/// Writes every output file of a solution document into `out`, returning
/// the paths written.
pub fn write_all(
    doc: &Value,
    out: &Path,
    joints: &[String],
    muscles: &[String],
) -> std::io::Result<Vec<PathBuf>> {
    fs::create_dir_all(out)?;
    let mut written = Vec::new();
    let p = out.join("solution.json");
    fs::write(&p, serde_json::to_string_pretty(doc).unwrap_or_default())?;
    written.push(p);
    let empty = Vec::new();
    let time = series(doc, &["time"]).unwrap_or(&empty);

    // angles.csv: angle, reference and velocity per joint, degrees.
    let mut header = vec!["time_s".to_string()];
    let mut cols: Vec<&Vec<Value>> = vec![time];
    let deg = |v: &Vec<Value>| -> Vec<Value> {
        v.iter()
            .map(|x| Value::from(x.as_f64().unwrap_or(f64::NAN).to_degrees()))
            .collect()
    };
    let mut owned: Vec<Vec<Value>> = Vec::new();
    for j in joints {
        for (key, label) in [
            ("angles", "deg"),
            ("reference", "ref_deg"),
            ("velocities", "vel_deg_per_s"),
        ] {
            owned.push(deg(series(doc, &[key, j]).unwrap_or(&empty)));
            header.push(format!("{j}_{label}"));
        }
    }
    cols.extend(owned.iter());
    let p = out.join("angles.csv");
    write_csv(&p, &header, &cols)?;
    written.push(p);

    // controls.csv
    if doc.get("controls").map(|c| c.is_object()).unwrap_or(false) {
        let mut header = vec!["time_s".to_string()];
        let mut cols: Vec<&Vec<Value>> = vec![time];
        for m in muscles {
            header.push(m.clone());
            cols.push(series(doc, &["controls", m]).unwrap_or(&empty));
        }
        let p = out.join("controls.csv");
        write_csv(&p, &header, &cols)?;
        written.push(p);
    }

    // muscle_forces.csv: every per-node series of each muscle.
    let mut header = vec!["time_s".to_string()];
    let mut cols: Vec<&Vec<Value>> = vec![time];
    for m in muscles {
        let mv = doc.get("muscles").and_then(|x| x.get(m));
        for key in keys(mv) {
            if let Some(s) = series(doc, &["muscles", m, &key]) {
                header.push(format!("{m}_{key}"));
                cols.push(s);
            }
        }
        for j in keys(mv.and_then(|x| x.get("moment_arm"))) {
            if let Some(s) = series(doc, &["muscles", m, "moment_arm", &j]) {
                header.push(format!("{m}_moment_arm_{j}"));
                cols.push(s);
            }
        }
    }
    let p = out.join("muscle_forces.csv");
    write_csv(&p, &header, &cols)?;
    written.push(p);

    // joint_moments.csv
    let mut header = vec!["time_s".to_string()];
    let mut cols: Vec<&Vec<Value>> = vec![time];
    for j in joints {
        for part in ["muscle", "passive", "total"] {
            header.push(format!("{j}_{part}"));
            cols.push(series(doc, &["joint_moments", j, part]).unwrap_or(&empty));
        }
    }
    let p = out.join("joint_moments.csv");
    write_csv(&p, &header, &cols)?;
    written.push(p);

    // energy_rate.csv
    if doc
        .get("energy_rate")
        .map(|c| c.is_object())
        .unwrap_or(false)
    {
        let mut header = vec!["time_s".to_string()];
        let mut cols: Vec<&Vec<Value>> = vec![time];
        for part in [
            "total",
            "activation",
            "maintenance",
            "shortening",
            "work",
            "dissipation",
        ] {
            header.push(part.into());
            cols.push(series(doc, &["energy_rate", part]).unwrap_or(&empty));
        }
        let p = out.join("energy_rate.csv");
        write_csv(&p, &header, &cols)?;
        written.push(p);
    }

    // states.sto: OpenSim Storage, version 1, tab separated, radians.
    let mut labels = vec!["time".to_string()];
    let mut cols: Vec<&Vec<Value>> = vec![time];
    for j in joints {
        labels.push(format!("/jointset/{j}/{j}_angle/value"));
        cols.push(series(doc, &["angles", j]).unwrap_or(&empty));
        labels.push(format!("/jointset/{j}/{j}_angle/speed"));
        cols.push(series(doc, &["velocities", j]).unwrap_or(&empty));
    }
    for m in muscles {
        for (key, label) in [
            ("calcium", "activation"),
            ("ce_length_norm", "normalized_fiber_length"),
        ] {
            if let Some(s) = series(doc, &["muscles", m, key]) {
                labels.push(format!("/forceset/{m}/{label}"));
                cols.push(s);
            }
        }
    }
    for m in muscles {
        if let Some(s) = series(doc, &["controls", m]) {
            labels.push(format!("/forceset/{m}"));
            cols.push(s);
        }
    }
    let p = out.join("states.sto");
    let mut f = std::io::BufWriter::new(fs::File::create(&p)?);
    writeln!(f, "colloc_states")?;
    writeln!(f, "version=1")?;
    writeln!(f, "nRows={}", time.len())?;
    writeln!(f, "nColumns={}", labels.len())?;
    writeln!(f, "inDegrees=no")?;
    writeln!(f, "endheader")?;
    writeln!(f, "{}", labels.join("\t"))?;
    for i in 0..time.len() {
        let row: Vec<String> = cols.iter().map(|c| fmt_num(c.get(i))).collect();
        writeln!(f, "{}", row.join("\t"))?;
    }
    f.flush()?;
    written.push(p);
    Ok(written)
}
