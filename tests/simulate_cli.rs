//! `colloc simulate` end to end: the flagship at a constant stimulation
//! writes every key of docs/solution-format.md and well-formed CSV
//! and OpenSim Storage files, deterministically; a stimulation CSV equal
//! to a constant gives the constant's result. The run's wall-clock time is
//! printed (`--nocapture`), not asserted.

mod common;

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::time::Instant;

use serde_json::Value;

use common::cli::{colloc, read_json};
use common::MUSCLES;

const NODES: usize = 101;
const JOINTS: [&str; 3] = ["hip", "knee", "ankle"];
/// The joints each muscle crosses (its `moment_arm` keys).
const CROSSES: [(&str, &[&str]); 9] = [
    ("iliopsoas", &["hip"]),
    ("hamstrings", &["hip", "knee"]),
    ("rectus_femoris", &["hip", "knee"]),
    ("gastrocnemius", &["knee", "ankle"]),
    ("biceps_femoris_sh", &["knee"]),
    ("vasti", &["knee"]),
    ("tibialis_anterior", &["ankle"]),
    ("soleus", &["ankle"]),
    ("gluteus_maximus", &["hip"]),
];
const MUSCLE_SERIES: [&str; 9] = [
    "calcium",
    "ce_length_norm",
    "active_state",
    "force",
    "tendon_force",
    "parallel_force",
    "damper_force",
    "length",
    "velocity",
];
const ENERGY_PARTS: [&str; 6] = [
    "total",
    "activation",
    "maintenance",
    "shortening",
    "work",
    "dissipation",
];

/// Runs `colloc simulate` on the flagship with `extra` arguments into `out`;
/// returns the wall-clock time of the process.
fn simulate(extra: &[&str], out: &Path) -> f64 {
    let flagship = common::flagship_path();
    let mut args = vec!["simulate", flagship.to_str().unwrap()];
    args.extend_from_slice(extra);
    args.extend(["--out", out.to_str().unwrap()]);
    let t = Instant::now();
    let r = colloc(&args, &common::path(""));
    let secs = t.elapsed().as_secs_f64();
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        r.status.success(),
        "colloc simulate {extra:?} failed ({:?}):\n{}\n{err}",
        r.status,
        String::from_utf8_lossy(&r.stdout)
    );
    assert!(!err.contains("panicked"), "{err}");
    secs
}

#[track_caller]
fn get<'a>(v: &'a Value, path: &str) -> &'a Value {
    let mut cur = v;
    for key in path.split('.') {
        cur = cur
            .get(key)
            .unwrap_or_else(|| panic!("solution.json lacks `{path}` (no `{key}`)"));
    }
    cur
}

/// A series of NODES finite numbers.
#[track_caller]
fn series(v: &Value, path: &str) -> Vec<f64> {
    let a = get(v, path)
        .as_array()
        .unwrap_or_else(|| panic!("`{path}` is not an array"));
    assert_eq!(a.len(), NODES, "`{path}` has {} values", a.len());
    a.iter()
        .enumerate()
        .map(|(i, x)| {
            let x = x
                .as_f64()
                .unwrap_or_else(|| panic!("`{path}[{i}]` = {x} is not a number"));
            assert!(x.is_finite(), "`{path}[{i}]` = {x}");
            x
        })
        .collect()
}

#[track_caller]
fn number(v: &Value, path: &str) -> f64 {
    let x = get(v, path)
        .as_f64()
        .unwrap_or_else(|| panic!("`{path}` is not a number"));
    assert!(x.is_finite(), "`{path}` = {x}");
    x
}

#[track_caller]
fn keys(v: &Value, path: &str) -> BTreeSet<String> {
    get(v, path)
        .as_object()
        .unwrap_or_else(|| panic!("`{path}` is not an object"))
        .keys()
        .cloned()
        .collect()
}

fn set(names: &[&str]) -> BTreeSet<String> {
    names.iter().map(|s| s.to_string()).collect()
}

/// Checks a CSV file: a header and NODES rows of finite numbers, as many as
/// the header has names; returns the header.
#[track_caller]
fn check_csv(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .expect("a header")
        .split(',')
        .map(String::from)
        .collect();
    assert_eq!(header[0], "time_s", "{}", path.display());
    assert_eq!(
        header.iter().collect::<BTreeSet<_>>().len(),
        header.len(),
        "{}: repeated column names",
        path.display()
    );
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), NODES, "{}: data rows", path.display());
    for (i, row) in rows.iter().enumerate() {
        let f: Vec<&str> = row.split(',').collect();
        assert_eq!(f.len(), header.len(), "{} row {}", path.display(), i + 1);
        for (c, x) in f.iter().enumerate() {
            let v: f64 = x.parse().unwrap_or_else(|_| {
                panic!(
                    "{} row {} column {}: `{x}`",
                    path.display(),
                    i + 1,
                    header[c]
                )
            });
            assert!(
                v.is_finite(),
                "{} row {} column {}: {v}",
                path.display(),
                i + 1,
                header[c]
            );
        }
    }
    header
}

#[test]
fn simulate_writes_the_whole_solution_format() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sim");
    let secs = simulate(&["--stimulation", "0.05"], &out);
    println!(
        "colloc simulate davy_audu_1987.json --stimulation 0.05: {secs:.3} s (process wall clock)"
    );

    let doc = read_json(&out.join("solution.json"));
    // Scalars.
    assert_eq!(get(&doc, "status"), "simulated");
    assert_eq!(get(&doc, "solver"), "simulate");
    assert!(get(&doc, "message").is_string());
    let scheme = get(&doc, "scheme");
    assert!(
        scheme.is_null() || scheme == "trapezoidal" || scheme == "hermite-simpson",
        "scheme {scheme}"
    );
    assert_eq!(get(&doc, "nodes").as_u64(), Some(NODES as u64));
    assert!(get(&doc, "iterations").is_u64());
    let solve = number(&doc, "solve_time_s");
    assert!(
        (0.0..secs + 1e-3).contains(&solve),
        "solve_time_s {solve}, process {secs}"
    );
    println!("solve_time_s {solve:.4} s");
    let mut parts = 0.0;
    for part in ["tracking", "terminal", "energy"] {
        let x = number(&doc, &format!("objective.{part}"));
        assert!(x >= 0.0, "objective.{part} = {x}");
        parts += x;
    }
    let total = number(&doc, "objective.total");
    assert!(
        total >= parts * (1.0 - 1e-12),
        "objective.total {total} < sum of parts {parts}"
    );
    if let Some(h) = doc.get("history") {
        assert!(h.is_null() || h.is_array(), "history {h}");
    }

    // Time.
    let time = series(&doc, "time");
    assert_eq!(time[0], 0.0);
    assert!(
        (time[NODES - 1] - 0.45).abs() < 1e-12,
        "tf {}",
        time[NODES - 1]
    );
    assert!(time.windows(2).all(|w| w[1] > w[0]));

    // Joints.
    for key in [
        "angles",
        "velocities",
        "reference",
        "tracking_rms_deg",
        "joint_moments",
        "accelerations",
        "inverse_dynamics",
    ] {
        assert_eq!(keys(&doc, key), set(&JOINTS), "`{key}` joints");
    }
    // The state equations' q'' and the linkage's A q'' + b at them, which
    // is the joint moments' total (muscles, passive, damping) to rounding.
    for j in JOINTS {
        series(&doc, &format!("accelerations.{j}"));
        let id = series(&doc, &format!("inverse_dynamics.{j}"));
        let total = series(&doc, &format!("joint_moments.{j}.total"));
        for (i, (a, b)) in id.iter().zip(&total).enumerate() {
            assert!(
                (a - b).abs() <= 1e-9 * (1.0 + b.abs()),
                "{j} node {i}: inverse dynamics {a} vs total moment {b}"
            );
        }
    }
    for j in JOINTS {
        for a in [
            series(&doc, &format!("angles.{j}")),
            series(&doc, &format!("reference.{j}")),
        ] {
            assert!(
                a.iter().all(|x| x.abs() <= std::f64::consts::PI),
                "{j} angles in rad"
            );
        }
        series(&doc, &format!("velocities.{j}"));
        let rms = number(&doc, &format!("tracking_rms_deg.{j}"));
        assert!(rms >= 0.0, "tracking_rms_deg.{j} = {rms}");
        for part in ["muscle", "passive", "total"] {
            series(&doc, &format!("joint_moments.{j}.{part}"));
        }
        // The motion starts on the reference.
        let (a, r) = (
            series(&doc, &format!("angles.{j}")),
            series(&doc, &format!("reference.{j}")),
        );
        assert!(
            (a[0] - r[0]).abs() < 1e-9,
            "{j}: starts at {} rad, reference {}",
            a[0],
            r[0]
        );
    }

    // Muscles, in the paper's order.
    let order: Vec<String> = get(&doc, "controls")
        .as_object()
        .unwrap()
        .keys()
        .cloned()
        .collect();
    assert_eq!(
        keys(&doc, "controls"),
        set(&MUSCLES),
        "control names: {order:?}"
    );
    assert_eq!(keys(&doc, "muscles"), set(&MUSCLES));
    for (m, crosses) in CROSSES {
        let u = series(&doc, &format!("controls.{m}"));
        assert!(
            u.iter().all(|&x| x == 0.05),
            "controls.{m} is not the constant 0.05"
        );
        for key in MUSCLE_SERIES {
            series(&doc, &format!("muscles.{m}.{key}"));
        }
        assert_eq!(
            keys(&doc, &format!("muscles.{m}.moment_arm")),
            set(crosses),
            "{m} crosses"
        );
        for j in crosses {
            let r = series(&doc, &format!("muscles.{m}.moment_arm.{j}"));
            assert!(
                r.iter().all(|x| x.abs() < 0.2),
                "{m} moment arm about the {j} in m"
            );
        }
        let g = series(&doc, &format!("muscles.{m}.calcium"));
        assert!(
            g.iter().all(|&x| (0.0..=1.0).contains(&x)),
            "{m} calcium in [0, 1]"
        );
    }

    for part in ENERGY_PARTS {
        series(&doc, &format!("energy_rate.{part}"));
    }

    // CSVs: a header and one row per node.
    let angles = check_csv(&out.join("angles.csv"));
    assert_eq!(angles.len(), 1 + 3 * JOINTS.len());
    let controls = check_csv(&out.join("controls.csv"));
    let mut expect = vec!["time_s".to_string()];
    expect.extend(MUSCLES.iter().map(|m| m.to_string()));
    assert_eq!(
        controls, expect,
        "controls.csv columns in the paper's order"
    );
    let forces = check_csv(&out.join("muscle_forces.csv"));
    for m in MUSCLES {
        assert!(
            forces.contains(&format!("{m}_force")),
            "muscle_forces.csv lacks {m}_force"
        );
    }
    let moments = check_csv(&out.join("joint_moments.csv"));
    assert_eq!(moments.len(), 1 + 3 * JOINTS.len());
    let energy = check_csv(&out.join("energy_rate.csv"));
    assert_eq!(energy[1..], ENERGY_PARTS.map(String::from));

    // states.sto: an OpenSim Storage file labelled with the exported
    // model's state paths (model.osim beside it): the prescribed pelvis
    // coordinates, the joint coordinates, activation and fibre length per
    // muscle.
    let (labels, rows) = read_sto(&out.join("states.sto"));
    let mut want = vec!["time".to_string()];
    for c in ["pelvis_tilt", "pelvis_tx", "pelvis_ty"] {
        for v in ["value", "speed"] {
            want.push(format!("/jointset/ground_pelvis/{c}/{v}"));
        }
    }
    for j in JOINTS {
        for v in ["value", "speed"] {
            want.push(format!("/jointset/{j}/{j}_angle/{v}"));
        }
    }
    for m in MUSCLES {
        want.push(format!("/forceset/{m}/activation"));
        want.push(format!("/forceset/{m}/normalized_tendon_force"));
    }
    assert_eq!(labels, want, "states.sto labels");
    let col = |name: &str| labels.iter().position(|l| l == name).unwrap();
    let problem = read_json(&common::flagship_path());
    for (i, row) in rows.iter().enumerate() {
        assert_eq!(row[0], time[i]);
        // Written exactly: the same f64 as solution.json.
        for (k, j) in JOINTS.iter().enumerate() {
            assert_eq!(
                row[col(&format!("/jointset/{j}/{j}_angle/value"))],
                series(&doc, &format!("angles.{j}"))[i]
            );
            assert_eq!(
                row[col(&format!("/jointset/{j}/{j}_angle/speed"))],
                series(&doc, &format!("velocities.{j}"))[i],
                "joint {k}"
            );
        }
        for (k, m) in MUSCLES.iter().enumerate() {
            // colloc's F_SE / P, so OpenSim's tendon force is colloc's.
            let p = problem["muscles"][k]["max_isometric_force_N"]
                .as_f64()
                .unwrap();
            let f = series(&doc, &format!("muscles.{m}.tendon_force"))[i];
            assert_eq!(
                row[col(&format!("/forceset/{m}/normalized_tendon_force"))],
                f / p
            );
            assert_eq!(
                row[col(&format!("/forceset/{m}/activation"))],
                series(&doc, &format!("muscles.{m}.active_state"))[i]
            );
        }
        let hp = &problem["linkage"]["hip_path"];
        let (h, f, b) = (
            hp["vertical_amplitude_m"].as_f64().unwrap(),
            hp["stride_frequency_hz"].as_f64().unwrap(),
            hp["phase_rad"].as_f64().unwrap(),
        );
        let y = h * (4.0 * std::f64::consts::PI * f * time[i] + b).sin();
        let ty = row[col("/jointset/ground_pelvis/pelvis_ty/value")];
        assert!((ty - y).abs() < 1e-15, "pelvis_ty {ty} vs the hip path {y}");
        assert_eq!(
            row[col("/jointset/ground_pelvis/pelvis_tilt/value")],
            problem["linkage"]["pelvis_tilt_rad"].as_f64().unwrap()
        );
    }
    // controls.sto: the stimulation, one /forceset/<muscle> column each.
    let (labels, rows) = read_sto(&out.join("controls.sto"));
    let mut want = vec!["time".to_string()];
    want.extend(MUSCLES.iter().map(|m| format!("/forceset/{m}")));
    assert_eq!(labels, want, "controls.sto labels");
    for (i, row) in rows.iter().enumerate() {
        for (k, m) in MUSCLES.iter().enumerate() {
            assert_eq!(row[1 + k], series(&doc, &format!("controls.{m}"))[i]);
        }
    }
    // forces.sto: each muscle's force, columns named as the muscles.
    let (labels, rows) = read_sto(&out.join("forces.sto"));
    let mut want = vec!["time".to_string()];
    want.extend(MUSCLES.iter().map(|m| m.to_string()));
    assert_eq!(labels, want, "forces.sto labels");
    for (i, row) in rows.iter().enumerate() {
        for (k, m) in MUSCLES.iter().enumerate() {
            assert_eq!(row[1 + k], series(&doc, &format!("muscles.{m}.force"))[i]);
        }
    }
    // model.osim, as `colloc export-osim` writes it.
    let dir = tempfile::tempdir().unwrap();
    let exported = dir.path().join("model.osim");
    let r = colloc(
        &[
            "export-osim",
            common::flagship_path().to_str().unwrap(),
            "--out",
            exported.to_str().unwrap(),
        ],
        &common::path(""),
    );
    assert!(r.status.success(), "{}", common::cli::stdout_and_stderr(&r));
    assert_eq!(
        std::fs::read(&exported).unwrap(),
        std::fs::read(out.join("model.osim")).unwrap(),
        "model.osim beside the solution differs from export-osim's"
    );
}

/// An OpenSim Storage file (version 1, `inDegrees=no`, tab separated):
/// its labels and its rows, every value a finite number.
fn read_sto(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let sto = std::fs::read_to_string(path).unwrap();
    let shown = path.display();
    let mut lines = sto.lines();
    let name = lines.next().unwrap();
    assert!(
        !name.is_empty() && !name.contains('='),
        "{shown}: first line is the name: `{name}`"
    );
    let mut header = BTreeMap::new();
    loop {
        let l = lines
            .next()
            .unwrap_or_else(|| panic!("{shown} has no `endheader`"));
        if l == "endheader" {
            break;
        }
        let (k, v) = l
            .split_once('=')
            .unwrap_or_else(|| panic!("{shown}: header line `{l}` is not key=value"));
        header.insert(k.to_string(), v.to_string());
    }
    assert_eq!(header.get("version").map(String::as_str), Some("1"));
    assert_eq!(
        header.get("nRows").map(String::as_str),
        Some(NODES.to_string().as_str())
    );
    assert_eq!(header.get("inDegrees").map(String::as_str), Some("no"));
    let ncols: usize = header["nColumns"].parse().unwrap();
    let labels: Vec<String> = lines
        .next()
        .unwrap()
        .split('\t')
        .map(String::from)
        .collect();
    assert_eq!(labels.len(), ncols, "{shown}: nColumns vs labels");
    assert_eq!(
        labels.iter().collect::<BTreeSet<_>>().len(),
        ncols,
        "{shown}: repeated labels"
    );
    let rows: Vec<Vec<f64>> = lines
        .enumerate()
        .map(|(i, row)| {
            let f: Vec<f64> = row
                .split('\t')
                .map(|x| {
                    x.parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite())
                        .unwrap_or_else(|| panic!("{shown} row {}: `{x}`", i + 1))
                })
                .collect();
            assert_eq!(f.len(), ncols, "{shown} row {}", i + 1);
            f
        })
        .collect();
    assert_eq!(rows.len(), NODES, "{shown} rows");
    (labels, rows)
}

/// solution.json without `solve_time_s`.
fn without_timing(path: &Path) -> Value {
    let mut v = read_json(path);
    v.as_object_mut()
        .unwrap()
        .remove("solve_time_s")
        .expect("solve_time_s");
    v
}

#[test]
fn a_constant_stimulation_csv_equals_the_constant() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("constant");
    simulate(&["--stimulation", "0.05"], &a);
    // Sparse rows, columns in another order, and a comment.
    let mut header = vec!["time".to_string()];
    header.extend(MUSCLES.iter().rev().map(|m| m.to_string()));
    let mut csv = format!("# constant 0.05\n{}\n", header.join(","));
    for t in ["0", "0.1", "0.2", "0.45"] {
        csv += &format!("{t}{}\n", ",0.05".repeat(MUSCLES.len()));
    }
    let f = dir.path().join("stim.csv");
    std::fs::write(&f, csv).unwrap();
    let b = dir.path().join("table");
    simulate(&["--stimulation-csv", f.to_str().unwrap()], &b);
    let (da, db) = (
        without_timing(&a.join("solution.json")),
        without_timing(&b.join("solution.json")),
    );
    for key in [
        "status",
        "nodes",
        "objective",
        "time",
        "angles",
        "velocities",
        "reference",
        "tracking_rms_deg",
        "controls",
        "muscles",
        "joint_moments",
        "energy_rate",
    ] {
        assert_eq!(
            da.get(key),
            db.get(key),
            "`{key}` differs between the constant and the CSV"
        );
    }
    for file in [
        "angles.csv",
        "controls.csv",
        "muscle_forces.csv",
        "joint_moments.csv",
        "energy_rate.csv",
        "states.sto",
        "controls.sto",
        "forces.sto",
        "coordinates.mot",
        "moco_trajectory.sto",
        "model.osim",
    ] {
        assert_eq!(
            std::fs::read(a.join(file)).unwrap(),
            std::fs::read(b.join(file)).unwrap(),
            "{file} differs"
        );
    }
}

#[test]
fn simulate_is_deterministic() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    simulate(&["--stimulation", "0.05"], &a);
    simulate(&["--stimulation", "0.05"], &b);
    // Byte for byte, except the line with the timing.
    let strip = |p: &Path| -> String {
        std::fs::read_to_string(p.join("solution.json"))
            .unwrap()
            .lines()
            .filter(|l| !l.trim_start().starts_with("\"solve_time_s\""))
            .collect::<Vec<_>>()
            .join("\n")
    };
    let (ta, tb) = (strip(&a), strip(&b));
    assert!(ta == tb, "solution.json differs between two runs");
    assert_eq!(
        without_timing(&a.join("solution.json")),
        without_timing(&b.join("solution.json"))
    );
    for file in [
        "angles.csv",
        "controls.csv",
        "muscle_forces.csv",
        "joint_moments.csv",
        "energy_rate.csv",
        "states.sto",
        "controls.sto",
        "forces.sto",
        "model.osim",
    ] {
        assert_eq!(
            std::fs::read(a.join(file)).unwrap(),
            std::fs::read(b.join(file)).unwrap(),
            "{file} differs between two runs"
        );
    }
}

/// The per-kilogram energies use the problem's `subject.mass_kg`, in
/// `simulate` as in `run` (they were null in simulate's solutions).
#[test]
fn simulate_reports_the_energy_per_kilogram_of_the_subject() {
    let mass = number(&read_json(&common::flagship_path()), "subject.mass_kg");
    assert!(mass > 0.0, "subject.mass_kg {mass}");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sim");
    simulate(&["--stimulation", "0.05"], &out);
    let doc = read_json(&out.join("solution.json"));
    let total = number(&doc, "energy.muscles_J.total");
    let duration = number(&doc, "energy.duration_s");
    assert!(total > 0.0, "energy.muscles_J.total {total}");
    assert_eq!(number(&doc, "energy.body_mass_kg"), mass);
    let per_kg = number(&doc, "energy.total_J_per_kg");
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    assert!(
        rel(per_kg, total / mass) < 1e-12,
        "energy.total_J_per_kg {per_kg}, total_J / mass {}",
        total / mass
    );
    let mean = number(&doc, "energy.mean_W_per_kg");
    assert!(
        rel(mean, total / mass / duration) < 1e-12,
        "energy.mean_W_per_kg {mean}, total_J / mass / duration {}",
        total / mass / duration
    );
}
