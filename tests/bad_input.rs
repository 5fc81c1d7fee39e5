//! Bad input to the real binary: a corpus of broken problem files (each the
//! flagship, problems/davy_audu_1987.json, with one thing wrong), bad flags
//! and bad stimulation CSVs. Every case must exit with code 2, not panic, and
//! print one clear line on stderr that names the JSON path (or the flag, or
//! the CSV line and column) and what was expected.

mod common;

use std::path::Path;
use std::process::Output;

use serde_json::{json, Value};

use common::cli::{colloc, text};
use common::MUSCLES;

fn flagship_text() -> String {
    std::fs::read_to_string(common::flagship_path()).expect("flagship problem file")
}

fn flagship() -> Value {
    serde_json::from_str(&flagship_text()).expect("flagship is JSON")
}

/// Exit code 2, no panic, exactly one line on stderr, starting `error:` and
/// containing every needle.
#[track_caller]
fn assert_bad(what: &str, out: &Output, needles: &[&str]) {
    let err = text(&out.stderr);
    let ctx = format!(
        "{what}\n--- stdout:\n{}\n--- stderr:\n{err}",
        text(&out.stdout)
    );
    assert!(!err.contains("panicked"), "panic: {ctx}");
    assert_eq!(out.status.code(), Some(2), "exit code: {ctx}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "expected one line on stderr: {ctx}");
    assert!(
        lines[0].starts_with("error: "),
        "expected `error: ...`: {ctx}"
    );
    for n in needles {
        assert!(lines[0].contains(n), "stderr lacks `{n}`: {ctx}");
    }
}

/// Exit code 2 and no panic (for clap's usage errors, which are several lines).
#[track_caller]
fn assert_usage_error(what: &str, out: &Output) {
    let err = text(&out.stderr);
    assert!(!err.contains("panicked"), "{what}: panic: {err}");
    assert_eq!(
        out.status.code(),
        Some(2),
        "{what}: exit code; stderr: {err}"
    );
}

/// The three commands that load a problem, each with its output in `out`.
fn commands<'a>(problem: &'a str, out: &'a str) -> Vec<Vec<&'a str>> {
    vec![
        vec!["check", problem],
        vec!["run", problem, "--solver", "static", "--out", out],
        vec!["simulate", problem, "--stimulation", "0.05", "--out", out],
    ]
}

/// Writes `doc` as `name` in `dir` and checks it with every command.
#[track_caller]
fn check_file(dir: &Path, name: &str, contents: &str, needles: &[&str]) {
    let file = dir.join(name);
    std::fs::write(&file, contents).unwrap();
    let out_dir = dir.join(format!("{name}-out"));
    let (f, o) = (file.to_str().unwrap(), out_dir.to_str().unwrap());
    for args in commands(f, o) {
        let out = colloc(&args, dir);
        let mut all = vec![f];
        all.extend_from_slice(needles);
        assert_bad(&format!("colloc {}", args.join(" ")), &out, &all);
        assert!(
            !out_dir.join("solution.json").exists(),
            "{name}: bad input wrote outputs"
        );
    }
}

type Mutation = fn(&mut Value);

/// (file name, mutation, needles in the message)
fn corpus() -> Vec<(&'static str, Mutation, Vec<&'static str>)> {
    fn seg1(v: &mut Value) -> &mut Value {
        &mut v["linkage"]["segments"][1]
    }
    fn obj(v: &mut Value) -> &mut serde_json::Map<String, Value> {
        v.as_object_mut().unwrap()
    }
    vec![
        // Incomplete files.
        (
            "missing_muscles",
            |v| {
                obj(v).remove("muscles");
            },
            vec!["muscles: missing", "required"],
        ),
        (
            "missing_tf",
            |v| {
                obj(&mut v["grid"]).remove("tf_s");
            },
            vec!["grid.tf_s: missing", "required"],
        ),
        (
            "missing_max_force",
            |v| {
                obj(&mut v["muscles"][3]).remove("max_isometric_force_N");
            },
            vec!["muscles[3].max_isometric_force_N: missing", "required"],
        ),
        (
            "missing_path_point_segment",
            |v| {
                obj(&mut v["muscles"][4]["path"][1]).remove("segment");
            },
            vec!["muscles[4].path[1].segment: missing"],
        ),
        // Out-of-range values.
        (
            "negative_mass",
            |v| seg1(v)["mass_kg"] = json!(-3),
            vec![
                "linkage.segments[1].mass_kg",
                "expected a positive mass",
                "-3",
            ],
        ),
        (
            "zero_inertia",
            |v| seg1(v)["inertia_kg_m2"] = json!(0.0),
            vec!["linkage.segments[1].inertia_kg_m2", "positive"],
        ),
        (
            "negative_gravity",
            |v| v["gravity_m_per_s2"] = json!(-9.81),
            vec!["gravity_m_per_s2", "positive"],
        ),
        (
            "negative_damping",
            |v| v["joints"][1]["damping_N_m_s_per_rad"] = json!(-1.0),
            vec!["joints[1].damping_N_m_s_per_rad", "non-negative"],
        ),
        (
            "swapped_stiffening_angles",
            |v| {
                let j = &mut v["joints"][0];
                let (a, b) = (j["theta1_rad"].clone(), j["theta2_rad"].clone());
                j["theta1_rad"] = b;
                j["theta2_rad"] = a;
            },
            vec!["joints[0].theta2_rad", "theta1_rad"],
        ),
        (
            "negative_tendon_slack",
            |v| v["muscles"][7]["tendon_slack_length_m"] = json!(-0.1),
            vec!["muscles[7].tendon_slack_length_m", "non-negative"],
        ),
        (
            "low_yield_ratio",
            |v| v["muscles"][0]["yield_force_ratio"] = json!(1.05),
            vec!["muscles[0].yield_force_ratio", "above"],
        ),
        (
            "time_not_increasing",
            |v| {
                let t4 = v["reference"]["time_s"][4].clone();
                v["reference"]["time_s"][5] = t4;
            },
            vec!["reference.time_s[5]", "strictly increasing"],
        ),
        (
            "time_decreasing",
            |v| v["reference"]["time_s"][10] = json!(-1.0),
            vec!["reference.time_s[10]", "strictly increasing"],
        ),
        // Names.
        (
            "unknown_segment",
            |v| v["muscles"][2]["path"][0]["segment"] = json!("femur"),
            vec![
                "muscles[2].path[0].segment",
                "unknown segment `femur`",
                "expected one of: pelvis, thigh, shank, foot",
            ],
        ),
        (
            "duplicate_muscle",
            |v| v["muscles"][1]["name"] = json!("iliopsoas"),
            vec!["muscles[1].name", "twice"],
        ),
        (
            "muscle_name_with_comma",
            |v| v["muscles"][1]["name"] = json!("ham,strings"),
            vec!["muscles[1].name", "ham,strings"],
        ),
        (
            "muscle_named_time",
            |v| v["muscles"][1]["name"] = json!("time"),
            vec!["muscles[1].name", "reserved"],
        ),
        (
            "empty_joint_name",
            |v| v["joints"][2]["name"] = json!(""),
            vec!["joints[2].name", "non-empty"],
        ),
        (
            "segment_named_pelvis",
            |v| seg1(v)["name"] = json!("pelvis"),
            vec!["linkage.segments[1].name", "pelvis"],
        ),
        (
            "path_on_one_segment",
            |v| {
                v["muscles"][4]["path"] = json!([
                    {"segment": "thigh", "point_m": [0.0, -0.1]},
                    {"segment": "thigh", "point_m": [0.0, -0.2]}
                ])
            },
            vec!["muscles[4].path", "crosses no joint"],
        ),
        (
            "one_path_point",
            |v| {
                v["muscles"][4]["path"].as_array_mut().unwrap().truncate(1);
            },
            vec!["muscles[4].path", "at least 2"],
        ),
        (
            "repeated_path_point",
            |v| {
                let p0 = v["muscles"][0]["path"][0].clone();
                v["muscles"][0]["path"]
                    .as_array_mut()
                    .unwrap()
                    .insert(1, p0);
            },
            vec!["muscles[0].path[1]", "previous"],
        ),
        // Unknown fields.
        (
            "unknown_top_level",
            |v| v["colour"] = json!("red"),
            vec![": colour: unknown field `colour`", "expected one of"],
        ),
        (
            "unknown_nested",
            |v| v["muscles"][0]["colour"] = json!("red"),
            vec![
                "muscles[0].colour: unknown field `colour`",
                "expected one of",
            ],
        ),
        (
            "unknown_deep",
            |v| v["linkage"]["hip_path"]["amplitude"] = json!(0.1),
            vec!["linkage.hip_path.amplitude: unknown field"],
        ),
        // Wrong types.
        (
            "string_for_number",
            |v| seg1(v)["mass_kg"] = json!("heavy"),
            vec![
                "linkage.segments[1].mass_kg",
                "invalid type: string \"heavy\", expected a number",
                "line",
                "column",
            ],
        ),
        (
            "null_for_number",
            |v| v["grid"]["t0_s"] = Value::Null,
            vec!["grid.t0_s", "expected a number"],
        ),
        (
            "string_for_nodes",
            |v| v["grid"]["nodes"] = json!("101"),
            vec!["grid.nodes", "expected a non-negative integer"],
        ),
        (
            "fractional_nodes",
            |v| v["grid"]["nodes"] = json!(50.5),
            vec!["grid.nodes", "expected a non-negative integer"],
        ),
        (
            "negative_nodes",
            |v| v["grid"]["nodes"] = json!(-5),
            vec!["grid.nodes", "expected a non-negative integer"],
        ),
        (
            "number_for_string",
            |v| v["muscles"][5]["name"] = json!(5),
            vec!["muscles[5].name", "expected a string"],
        ),
        (
            "short_point",
            |v| v["muscles"][6]["path"][0]["point_m"] = json!([0.1]),
            vec!["muscles[6].path[0].point_m", "length 2"],
        ),
        (
            "array_for_object",
            |v| v["grid"] = json!([0.0, 0.45, 101]),
            vec!["grid: expected an object"],
        ),
        (
            "array_for_path_point",
            |v| v["muscles"][1]["path"][0] = json!(["pelvis", [0.0, 0.0]]),
            vec!["muscles[1].path[0]: expected an object"],
        ),
        (
            "string_for_object",
            |v| v["bounds"] = json!("default"),
            vec!["bounds", "expected an object"],
        ),
        (
            "object_for_list",
            |v| v["muscles"] = json!({"iliopsoas": {}}),
            vec!["muscles", "expected an array"],
        ),
        // Structure.
        (
            "empty_muscles",
            |v| v["muscles"] = json!([]),
            vec!["muscles: expected at least one muscle"],
        ),
        (
            "no_segments",
            |v| v["linkage"]["segments"] = json!([]),
            vec!["linkage.segments", "1 to 3"],
        ),
        (
            "joint_count",
            |v| {
                v["joints"].as_array_mut().unwrap().pop();
            },
            vec!["joints", "one joint per moving segment"],
        ),
        (
            "reference_missing_joint",
            |v| {
                obj(&mut v["reference"]["angles_deg"]).remove("knee");
            },
            vec!["reference.angles_deg.knee", "missing"],
        ),
        (
            "reference_unknown_joint",
            |v| {
                let hip = v["reference"]["angles_deg"]["hip"].clone();
                v["reference"]["angles_deg"]["toe"] = hip;
            },
            vec!["reference.angles_deg.toe", "unknown joint"],
        ),
        (
            "reference_length",
            |v| {
                v["reference"]["angles_deg"]["ankle"]
                    .as_array_mut()
                    .unwrap()
                    .pop();
            },
            vec!["reference.angles_deg.ankle", "samples"],
        ),
        (
            "weights_length",
            |v| v["objective"]["angle_weight"] = json!([1.0, 1.0]),
            vec!["objective.angle_weight", "3 weights"],
        ),
        (
            "negative_weight",
            |v| v["objective"]["energy_weight"] = json!(-1.0),
            vec!["objective.energy_weight", "non-negative"],
        ),
        (
            "acceleration_weights_length",
            |v| v["objective"]["acceleration_weight"] = json!([1e-3, 1e-3]),
            vec!["objective.acceleration_weight", "3 weights"],
        ),
        (
            "negative_acceleration_weight",
            |v| v["objective"]["acceleration_weight"] = json!([1e-3, -1e-3, 0.0]),
            vec!["objective.acceleration_weight[1]", "non-negative"],
        ),
        (
            "subtract_passive_without_from_static",
            |v| {
                v["initial_state"] =
                    json!({"from_static": false, "from_static_subtract_passive": true})
            },
            vec![
                "initial_state.from_static_subtract_passive",
                "from_static true",
            ],
        ),
        // Grid.
        (
            "reference_short_of_grid",
            |v| v["grid"]["tf_s"] = json!(0.7),
            vec!["reference.time_s", "cover the grid"],
        ),
        (
            "reference_after_grid_start",
            |v| v["grid"]["t0_s"] = json!(-0.5),
            vec!["reference.time_s", "cover the grid"],
        ),
        (
            "tf_equals_t0",
            |v| v["grid"]["tf_s"] = json!(0.0),
            vec!["grid.tf_s", "after t0_s"],
        ),
        (
            "tf_before_t0",
            |v| v["grid"]["tf_s"] = json!(-0.1),
            vec!["grid.tf_s", "after t0_s"],
        ),
        (
            "two_nodes",
            |v| v["grid"]["nodes"] = json!(2),
            vec!["grid.nodes", "got 2"],
        ),
        (
            "zero_nodes",
            |v| v["grid"]["nodes"] = json!(0),
            vec!["grid.nodes", "got 0"],
        ),
        (
            "huge_nodes",
            |v| v["grid"]["nodes"] = json!(1_000_000_000u64),
            vec!["grid.nodes", "got 1000000000"],
        ),
        // Solver.
        (
            "unknown_solver",
            |v| v["solver"]["name"] = json!("snopt"),
            vec!["solver.name", "unknown solver `snopt`", "ipopt, static, cg"],
        ),
        (
            "unknown_scheme",
            |v| v["solver"]["scheme"] = json!("euler"),
            vec![
                "solver.scheme",
                "unknown scheme `euler`",
                "trapezoidal or hermite-simpson",
            ],
        ),
        (
            "ipopt_option_array",
            |v| v["solver"]["ipopt"]["tol"] = json!([1e-6]),
            vec!["solver.ipopt.tol", "expected a string or a number"],
        ),
        (
            "ipopt_option_bool",
            |v| v["solver"]["ipopt"]["mu_strategy"] = json!(true),
            vec!["solver.ipopt.mu_strategy", "expected a string or a number"],
        ),
        (
            "ipopt_option_null",
            |v| v["solver"]["ipopt"]["max_iter"] = Value::Null,
            vec!["solver.ipopt.max_iter", "expected a string or a number"],
        ),
        (
            "ipopt_option_object",
            |v| v["solver"]["ipopt"]["tol"] = json!({"value": 1}),
            vec!["solver.ipopt.tol", "expected a string or a number"],
        ),
        (
            "start_stimulation",
            |v| v["solver"]["start_stimulation"] = json!(2.0),
            vec!["solver.start_stimulation", "bounds.stimulation"],
        ),
        (
            "nerd_passband",
            |v| v["solver"]["static"] = json!({"nerd_half_length": 30, "nerd_passband": 1.5, "nerd_ripple": 0.01, "exponent": 3.0, "subtract_passive": false}),
            vec!["solver.static.nerd_passband", "(0, 1)"],
        ),
        (
            "nerd_half_length",
            |v| v["solver"]["static"] = json!({"nerd_half_length": 0, "nerd_passband": 0.08, "nerd_ripple": 0.01, "exponent": 3.0, "subtract_passive": false}),
            vec!["solver.static.nerd_half_length"],
        ),
        (
            "static_exponent",
            |v| v["solver"]["static"] = json!({"nerd_half_length": 30, "nerd_passband": 0.08, "nerd_ripple": 0.01, "exponent": 1.0, "subtract_passive": false}),
            vec!["solver.static.exponent", "above 1"],
        ),
        (
            "cg_tol",
            |v| v["solver"]["cg"] = json!({"max_iter": 10, "tol": 0.0}),
            vec!["solver.cg.tol", "positive"],
        ),
        // Bounds and initial state.
        (
            "bounds_reversed",
            |v| v["bounds"]["calcium"] = json!([1.0, 0.0]),
            vec!["bounds.calcium", "lower < upper"],
        ),
        (
            "bounds_stimulation",
            |v| v["bounds"]["stimulation"] = json!([0.0, 1.5]),
            vec!["bounds.stimulation", "within [0, 1]"],
        ),
        (
            "bounds_ce_length",
            |v| v["bounds"]["ce_length_norm"] = json!([0.0, 2.0]),
            vec!["bounds.ce_length_norm", "positive lower bound"],
        ),
        (
            "calcium_length",
            |v| v["initial_state"]["calcium"] = json!(vec![0.1; 8]),
            vec!["initial_state.calcium", "expected 9 values", "got 8"],
        ),
        (
            "calcium_too_long",
            |v| v["initial_state"]["calcium"] = json!(vec![0.1; 10]),
            vec!["initial_state.calcium", "expected 9 values", "got 10"],
        ),
        (
            "calcium_out_of_bounds",
            |v| {
                v["initial_state"]["calcium"] = json!([0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 1.5])
            },
            vec![
                "initial_state.calcium[8]",
                "within bounds.calcium [0, 1]",
                "1.5",
            ],
        ),
        (
            "calcium_negative",
            |v| {
                v["initial_state"]["calcium"] =
                    json!([0.1, 0.1, -0.2, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1])
            },
            vec!["initial_state.calcium[2]", "within bounds.calcium"],
        ),
        (
            "ce_length_length",
            |v| v["initial_state"]["ce_length_norm"] = json!(vec![1.0; 3]),
            vec!["initial_state.ce_length_norm", "expected 9 values"],
        ),
        (
            "ce_length_out_of_bounds",
            |v| {
                v["initial_state"]["ce_length_norm"] =
                    json!([1.0, 1.0, 1.0, 1.0, 5.0, 1.0, 1.0, 1.0, 1.0])
            },
            vec!["initial_state.ce_length_norm[4]", "bounds.ce_length_norm"],
        ),
        (
            "calcium_string",
            |v| v["initial_state"]["calcium"] = json!("free"),
            vec!["initial_state.calcium", "invalid type"],
        ),
        // Simulation settings.
        (
            "zero_substeps",
            |v| v["simulation"]["substeps"] = json!(0),
            vec!["simulation.substeps"],
        ),
        (
            "simulation_calcium",
            |v| v["simulation"]["calcium"] = json!(1.5),
            vec!["simulation.calcium", "bounds.calcium"],
        ),
    ]
}

#[test]
fn the_flagship_itself_is_accepted() {
    let out = colloc(
        &["check", common::flagship_path().to_str().unwrap()],
        &common::path(""),
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
}

#[test]
fn broken_problem_files_are_refused_with_their_json_path() {
    let dir = tempfile::tempdir().unwrap();
    let cases = corpus();
    for (name, mutate, needles) in &cases {
        let mut v = flagship();
        mutate(&mut v);
        assert_ne!(v, flagship(), "{name}: the mutation changed nothing");
        check_file(
            dir.path(),
            &format!("{name}.json"),
            &serde_json::to_string_pretty(&v).unwrap(),
            needles,
        );
    }
    println!(
        "{} broken problem files, 3 commands each: all refused",
        cases.len()
    );
}

#[test]
fn malformed_json_is_refused_with_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let t = flagship_text();
    // Truncated in the middle.
    check_file(
        dir.path(),
        "truncated.json",
        &t[..t.len() / 2],
        &["invalid JSON", "ends early", "line ", "column "],
    );
    // Truncated just before the final brace.
    let cut = t.trim_end().len() - 1;
    check_file(
        dir.path(),
        "truncated_end.json",
        &t[..cut],
        &["invalid JSON", "ends early", "line "],
    );
    // A trailing comma in an object...
    let key = "\"nodes\": 101";
    let i = t.find(key).expect("flagship has nodes") + key.len();
    let line = t[..i].lines().count();
    let s = format!("{},{}", &t[..i], &t[i..]);
    check_file(
        dir.path(),
        "trailing_comma.json",
        &s,
        &[
            "grid: invalid JSON: trailing comma",
            &format!("line {}", line + 1),
            "column ",
        ],
    );
    // ...and in an array.
    let i = t.find("\"time_s\": [").unwrap();
    let j = i + t[i..].find(']').unwrap();
    let s = format!("{},{}", &t[..j], &t[j..]);
    check_file(
        dir.path(),
        "trailing_comma_array.json",
        &s,
        &[
            "reference.time_s: invalid JSON: trailing comma",
            "line ",
            "column ",
        ],
    );
    // A missing comma between two fields.
    let s = t.replacen("\"tf_s\": 0.45,", "\"tf_s\": 0.45", 1);
    assert_ne!(s, t);
    check_file(
        dir.path(),
        "missing_comma.json",
        &s,
        &["invalid JSON", "line ", "column "],
    );
    // Not JSON at all, empty, a top-level array or null.
    check_file(
        dir.path(),
        "garbage.json",
        "<problem/>\n",
        &["invalid JSON", "expected value", "line 1, column 1"],
    );
    check_file(dir.path(), "empty.json", "", &["empty"]);
    check_file(dir.path(), "blank.json", "  \n\n", &["empty"]);
    check_file(
        dir.path(),
        "array.json",
        "[1, 2, 3]",
        &["expected the problem as a JSON object"],
    );
    check_file(dir.path(), "null.json", "null", &["expected an object"]);
    // Deeply nested (serde_json's recursion limit, not a stack overflow).
    check_file(
        dir.path(),
        "deep.json",
        &"[".repeat(100_000),
        &["invalid JSON", "recursion limit"],
    );
    // A number beyond f64.
    let s = t.replacen("\"tf_s\": 0.45,", "\"tf_s\": 1e400,", 1);
    check_file(
        dir.path(),
        "overflow.json",
        &s,
        &["grid.tf_s", "invalid JSON"],
    );
    // Duplicate field.
    let s = t.replacen("\"tf_s\": 0.45,", "\"tf_s\": 0.45, \"tf_s\": 0.5,", 1);
    check_file(
        dir.path(),
        "duplicate_field.json",
        &s,
        &["grid", "duplicate field `tf_s`"],
    );
}

#[test]
fn unreadable_problem_paths_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no_such_problem.json");
    let m = missing.to_str().unwrap();
    let out_dir = dir.path().join("out");
    let o = out_dir.to_str().unwrap();
    for args in commands(m, o) {
        assert_bad(
            &args.join(" "),
            &colloc(&args, dir.path()),
            &[m, "cannot read"],
        );
    }
    let d = dir.path().to_str().unwrap();
    for args in commands(d, o) {
        assert_bad(
            &args.join(" "),
            &colloc(&args, dir.path()),
            &["a directory; expected a regular file"],
        );
    }
    assert!(!out_dir.exists());
}

#[test]
fn bad_flags_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = common::flagship_path();
    let p = p.to_str().unwrap();
    let out = dir.path().join("out");
    let o = out.to_str().unwrap();
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (
            vec!["run", p, "--solver", "snopt", "--out", o],
            vec!["--solver", "snopt", "ipopt, static, cg"],
        ),
        (
            vec![
                "run", p, "--solver", "static", "--scheme", "euler", "--out", o,
            ],
            vec!["--scheme", "euler", "trapezoidal or hermite-simpson"],
        ),
        (
            vec!["run", p, "--solver", "static", "--nodes", "2", "--out", o],
            vec!["--nodes", "got 2"],
        ),
        (
            vec!["run", p, "--solver", "static", "--ipopt", "tol", "--out", o],
            vec!["--ipopt", "NAME=VALUE"],
        ),
        (
            vec!["simulate", p, "--stimulation", "1.5", "--out", o],
            vec!["--stimulation", "[0, 1]", "1.5"],
        ),
        (
            vec!["simulate", p, "--stimulation=-0.1", "--out", o],
            vec!["--stimulation", "[0, 1]"],
        ),
        (
            vec!["simulate", p, "--stimulation", "NaN", "--out", o],
            vec!["--stimulation", "[0, 1]"],
        ),
        (
            vec!["simulate", p, "--stimulation", "inf", "--out", o],
            vec!["--stimulation", "[0, 1]"],
        ),
        (vec!["simulate", p, "--out", o], vec!["--stimulation"]),
    ];
    for (args, needles) in &cases {
        assert_bad(
            &format!("colloc {}", args.join(" ")),
            &colloc(args, dir.path()),
            needles,
        );
    }
    // clap's own usage errors.
    for args in [
        vec!["simulate", p, "--stimulation", "lots", "--out", o],
        vec![
            "simulate",
            p,
            "--stimulation",
            "0.1",
            "--stimulation-csv",
            "x.csv",
            "--out",
            o,
        ],
        vec!["run", p, "--nodes", "many", "--out", o],
        vec!["run", p, "--nodes", "-3", "--out", o],
        vec!["check"],
        vec!["frobnicate", p],
        vec![],
    ] {
        assert_usage_error(
            &format!("colloc {}", args.join(" ")),
            &colloc(&args, dir.path()),
        );
    }
    assert!(!out.exists(), "a refused command wrote outputs");
}

/// A stimulation CSV with the flagship's muscles: `rows` of (time, value of every muscle).
fn stim_csv(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut s = header.join(",") + "\n";
    for r in rows {
        s += &(r.join(",") + "\n");
    }
    s
}

fn good_header() -> Vec<&'static str> {
    let mut h = vec!["time"];
    h.extend(MUSCLES);
    h
}

fn good_rows() -> Vec<Vec<String>> {
    (0..=9)
        .map(|i| {
            let mut r = vec![format!("{}", 0.05 * i as f64)];
            r.extend((0..9).map(|k| format!("{}", 0.01 * (k + i) as f64)));
            r
        })
        .collect()
}

#[test]
fn bad_stimulation_csvs_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = common::flagship_path();
    let p = p.to_str().unwrap();
    let out = dir.path().join("out");
    let o = out.to_str().unwrap();

    // The good one is accepted (so the failures below are the edits').
    let good = dir.path().join("good.csv");
    std::fs::write(&good, stim_csv(&good_header(), &good_rows())).unwrap();
    let r = colloc(
        &[
            "simulate",
            p,
            "--stimulation-csv",
            good.to_str().unwrap(),
            "--out",
            o,
        ],
        dir.path(),
    );
    assert!(r.status.success(), "good CSV: {}", text(&r.stderr));
    std::fs::remove_dir_all(&out).unwrap();

    let mut cases: Vec<(&str, String, Vec<&str>)> = Vec::new();
    // Missing muscle column.
    let h: Vec<&str> = good_header()
        .into_iter()
        .filter(|h| *h != "vasti")
        .collect();
    let rows: Vec<Vec<String>> = good_rows()
        .into_iter()
        .map(|mut r| {
            r.remove(6);
            r
        })
        .collect();
    cases.push((
        "missing_column",
        stim_csv(&h, &rows),
        vec![
            "no column for muscle `vasti`",
            "expected a header `time,iliopsoas,",
        ],
    ));
    // Non-numeric cell (line 4 of the file: header + 3rd data row; soleus is column 9).
    let mut rows = good_rows();
    rows[2][8] = "abc".into();
    cases.push((
        "non_numeric",
        stim_csv(&good_header(), &rows),
        vec!["line 4", "column `soleus`", "expected a number", "`abc`"],
    ));
    let mut rows = good_rows();
    rows[2][8] = String::new();
    cases.push((
        "empty_cell",
        stim_csv(&good_header(), &rows),
        vec!["line 4", "column `soleus`", "expected a number"],
    ));
    let mut rows = good_rows();
    rows[1][0] = "soon".into();
    cases.push((
        "non_numeric_time",
        stim_csv(&good_header(), &rows),
        vec!["line 3", "column `time`", "expected a number"],
    ));
    // Non-increasing times.
    let mut rows = good_rows();
    rows[5][0] = rows[4][0].clone();
    cases.push((
        "repeated_time",
        stim_csv(&good_header(), &rows),
        vec!["line 7", "strictly increasing"],
    ));
    let mut rows = good_rows();
    rows[5][0] = "0.1".into();
    cases.push((
        "decreasing_time",
        stim_csv(&good_header(), &rows),
        vec!["line 7", "strictly increasing"],
    ));
    let mut rows = good_rows();
    rows[3][0] = "NaN".into();
    cases.push((
        "nan_time",
        stim_csv(&good_header(), &rows),
        vec!["line 5", "finite time"],
    ));
    // Values outside [0, 1].
    let mut rows = good_rows();
    rows[0][1] = "1.2".into();
    cases.push((
        "above_one",
        stim_csv(&good_header(), &rows),
        vec!["line 2", "column `iliopsoas`", "[0, 1]", "1.2"],
    ));
    let mut rows = good_rows();
    rows[9][9] = "-0.01".into();
    cases.push((
        "negative",
        stim_csv(&good_header(), &rows),
        vec!["line 11", "column `gluteus_maximus`", "[0, 1]"],
    ));
    let mut rows = good_rows();
    rows[9][9] = "nan".into();
    cases.push((
        "nan_value",
        stim_csv(&good_header(), &rows),
        vec!["line 11", "column `gluteus_maximus`", "[0, 1]"],
    ));
    // Shape.
    let mut h = good_header();
    h.push("deltoid");
    let rows: Vec<Vec<String>> = good_rows()
        .into_iter()
        .map(|mut r| {
            r.push("0".into());
            r
        })
        .collect();
    cases.push((
        "unknown_column",
        stim_csv(&h, &rows),
        vec!["`deltoid`", "names no muscle"],
    ));
    let mut h = good_header();
    h[9] = "vasti";
    cases.push((
        "duplicate_column",
        stim_csv(&h, &good_rows()),
        vec!["`vasti`", "twice"],
    ));
    let mut h = good_header();
    h[0] = "t";
    cases.push((
        "no_time_column",
        stim_csv(&h, &good_rows()),
        vec!["no `time` column"],
    ));
    let mut rows = good_rows();
    rows[6].pop();
    cases.push((
        "short_row",
        stim_csv(&good_header(), &rows),
        vec!["line 8", "expected 10 fields", "got 9"],
    ));
    cases.push((
        "header_only",
        stim_csv(&good_header(), &[]),
        vec!["no data rows"],
    ));
    cases.push(("empty", String::new(), vec!["empty"]));

    for (name, csv, needles) in &cases {
        let f = dir.path().join(format!("{name}.csv"));
        std::fs::write(&f, csv).unwrap();
        let fs = f.to_str().unwrap();
        let mut all = vec![fs];
        all.extend_from_slice(needles);
        let r = colloc(
            &["simulate", p, "--stimulation-csv", fs, "--out", o],
            dir.path(),
        );
        assert_bad(&format!("stimulation CSV {name}"), &r, &all);
    }
    let missing = dir.path().join("no_such.csv");
    let m = missing.to_str().unwrap();
    assert_bad(
        "missing CSV",
        &colloc(
            &["simulate", p, "--stimulation-csv", m, "--out", o],
            dir.path(),
        ),
        &[m],
    );
    assert!(!out.exists(), "a refused command wrote outputs");
}

#[test]
fn a_stimulation_csv_must_cover_the_grid() {
    let dir = tempfile::tempdir().unwrap();
    let p = common::flagship_path();
    let rows: Vec<Vec<String>> = good_rows().into_iter().take(5).collect(); // 0 .. 0.2 s of 0.45
    let f = dir.path().join("short.csv");
    std::fs::write(&f, stim_csv(&good_header(), &rows)).unwrap();
    let o = dir.path().join("out");
    let r = colloc(
        &[
            "simulate",
            p.to_str().unwrap(),
            "--stimulation-csv",
            f.to_str().unwrap(),
            "--out",
            o.to_str().unwrap(),
        ],
        dir.path(),
    );
    assert_bad("short CSV", &r, &["cover the grid"]);
}

/// Runs `args` and checks it is refused because it would overwrite `input`,
/// which must be unchanged afterwards.
#[track_caller]
fn assert_refused_overwrite(args: &[&str], cwd: &Path, input: &Path) {
    let before = std::fs::read(input).unwrap();
    let out = colloc(args, cwd);
    assert_bad(
        &format!("colloc {}", args.join(" ")),
        &out,
        &["refusing", "input"],
    );
    assert_eq!(
        std::fs::read(input).unwrap(),
        before,
        "{} changed",
        input.display()
    );
}

#[test]
fn out_is_refused_where_it_would_overwrite_an_input() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let ds = d.to_str().unwrap();
    // A problem file named like an output, in the output directory.
    let problem = d.join("solution.json");
    std::fs::copy(common::flagship_path(), &problem).unwrap();
    let ps = problem.to_str().unwrap();
    assert_refused_overwrite(
        &["simulate", ps, "--stimulation", "0.05", "--out", ds],
        d,
        &problem,
    );
    assert_refused_overwrite(&["run", ps, "--solver", "static", "--out", ds], d, &problem);
    // The same directory spelled differently, and relative paths.
    let dotted = format!("{ds}/./");
    assert_refused_overwrite(
        &["simulate", ps, "--stimulation", "0.05", "--out", &dotted],
        d,
        &problem,
    );
    assert_refused_overwrite(
        &[
            "simulate",
            "solution.json",
            "--stimulation",
            "0.05",
            "--out",
            ".",
        ],
        d,
        &problem,
    );
    // A symbolic link to the problem in the output directory.
    #[cfg(unix)]
    {
        let elsewhere = d.join("sub");
        std::fs::create_dir(&elsewhere).unwrap();
        std::os::unix::fs::symlink(&problem, elsewhere.join("solution.json")).unwrap();
        let es = elsewhere.to_str().unwrap();
        assert_refused_overwrite(
            &["simulate", ps, "--stimulation", "0.05", "--out", es],
            d,
            &problem,
        );
    }
    // A stimulation CSV named like an output.
    let csv = d.join("controls.csv");
    std::fs::write(&csv, stim_csv(&good_header(), &good_rows())).unwrap();
    let flagship = common::flagship_path();
    assert_refused_overwrite(
        &[
            "simulate",
            flagship.to_str().unwrap(),
            "--stimulation-csv",
            csv.to_str().unwrap(),
            "--out",
            ds,
        ],
        d,
        &csv,
    );
    // Nothing was written next to the inputs.
    for f in ["angles.csv", "states.sto", "muscle_forces.csv"] {
        assert!(!d.join(f).exists(), "{f} was written");
    }
    // An input file that is not named like an output is no obstacle.
    let other = tempfile::tempdir().unwrap();
    let p2 = other.path().join("problem.json");
    std::fs::copy(common::flagship_path(), &p2).unwrap();
    let before = std::fs::read(&p2).unwrap();
    let r = colloc(
        &[
            "simulate",
            p2.to_str().unwrap(),
            "--stimulation",
            "0.05",
            "--out",
            other.path().to_str().unwrap(),
        ],
        // (From elsewhere: the working directory itself is refused as --out.)
        dir.path(),
    );
    assert!(r.status.success(), "{}", text(&r.stderr));
    assert_eq!(std::fs::read(&p2).unwrap(), before);
}

#[test]
fn out_is_refused_where_a_hard_link_to_an_input_would_be_overwritten() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let problem = d.join("problem.json");
    std::fs::copy(common::flagship_path(), &problem).unwrap();
    let out = d.join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::hard_link(&problem, out.join("solution.json")).unwrap();
    assert_refused_overwrite(
        &[
            "simulate",
            problem.to_str().unwrap(),
            "--stimulation",
            "0.05",
            "--out",
            out.to_str().unwrap(),
        ],
        d,
        &problem,
    );
}

/// A cg run whose start cannot be integrated (one Hamming step per
/// interval on the small knee problem is unstable) says so and names the
/// setting: exit 2, no panic.
#[test]
fn an_unintegrable_cg_start_is_refused_naming_the_substeps() {
    let tmp = tempfile::tempdir().unwrap();
    let mut p: Value = serde_json::from_str(
        &std::fs::read_to_string(common::path("problems/knee_small.json")).unwrap(),
    )
    .unwrap();
    p["solver"]["cg"] = json!({"substeps": 1});
    std::fs::write(tmp.path().join("p.json"), p.to_string()).unwrap();
    let out = colloc(
        &["run", "p.json", "--solver", "cg", "-q", "--out", "o"],
        tmp.path(),
    );
    assert_bad(
        "cg with one substep",
        &out,
        &["solver.cg.substeps", "cannot be integrated"],
    );
}

/// An initial state `from_static` where static optimization cannot share
/// the moments at t0 (the small knee problem without its flexor, whose
/// knee moment at t0 is a flexor moment) is refused, naming the field and
/// the instant: exit 2, no panic.
#[test]
fn an_initial_state_from_an_unsolvable_static_sharing_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let mut p: Value = serde_json::from_str(
        &std::fs::read_to_string(common::path("problems/knee_small.json")).unwrap(),
    )
    .unwrap();
    let muscles = p["muscles"].as_array_mut().unwrap();
    muscles.retain(|m| m["name"] != "biceps_femoris_sh");
    assert_eq!(muscles.len(), 1);
    p["initial_state"] = json!({"from_static": true});
    std::fs::write(tmp.path().join("p.json"), p.to_string()).unwrap();
    for args in [
        vec!["check", "p.json"],
        vec!["run", "p.json", "-q", "--out", "o"],
    ] {
        let out = colloc(&args, tmp.path());
        assert_bad(
            "from_static without a flexor",
            &out,
            &[
                "initial_state.from_static",
                "t = 0.0000 s",
                "cannot produce the inverse-dynamics moments",
            ],
        );
    }
}
