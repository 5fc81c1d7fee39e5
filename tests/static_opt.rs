//! The static-optimization back-end on the flagship problem
//! (problems/davy_audu_1987.json): every instant solved, forces >= 0 and
//! plausible, the muscle moments reproduce the inverse-dynamics moments,
//! the forces are the Crowninshield-Brand optimum, and the result depends on
//! the NERD filter as the paper says.

mod common;

use nalgebra::{DMatrix, DVector};
use serde_json::Value;

use colloc::backend::static_opt::nerd::DcNormalisation;
use colloc::backend::static_opt::{self, StaticError};
use colloc::backend::{Outcome, Status};
use colloc::model::frames::MAX_JOINTS as JOINTS;
use colloc::problem::Problem;
use colloc::solution;
use colloc_force_sharing::{Matrix, Settings, Solver, Status as SharingStatus, WeightedPNorm};

fn run_static(problem: &Problem) -> Result<Outcome, StaticError> {
    static_opt::solve(&problem.ocp, &problem.grid, &problem.solver.static_opt)
}

fn run(problem: &Problem) -> (Outcome, Value) {
    let sol = run_static(problem).expect("static back-end runs");
    let doc = serde_json::to_value(solution::from_outcome(&colloc::run::subject(problem), &sol))
        .expect("the solution serializes");
    (sol, doc)
}

fn with_static(f: impl FnOnce(&mut colloc::backend::static_opt::StaticSettings)) -> Problem {
    let mut p = common::flagship();
    f(&mut p.solver.static_opt);
    p
}

fn series(doc: &Value, path: &[&str]) -> Vec<f64> {
    let mut v = doc;
    for k in path {
        v = v
            .get(*k)
            .unwrap_or_else(|| panic!("solution.json has no key {path:?}"));
    }
    v.as_array()
        .unwrap_or_else(|| panic!("{path:?} is not an array"))
        .iter()
        .map(|x| {
            x.as_f64()
                .unwrap_or_else(|| panic!("{path:?} holds a non-number {x}"))
        })
        .collect()
}

fn deviation(doc: &Value, joint: &str) -> (f64, f64) {
    let d = &doc["static"]["reintegration_deviation"][joint];
    (
        d["rms_deg"].as_f64().expect("rms_deg"),
        d["max_deg"].as_f64().expect("max_deg"),
    )
}

/// (Its time is the `static_pipeline` benchmark's: `cargo bench --bench
/// static_opt`.)
#[test]
fn solves_every_instant() {
    let p = common::flagship();
    let (sol, doc) = run(&p);
    assert_eq!(sol.status, Status::Solved, "{}", sol.message);
    let st = sol.static_result().expect("static result");
    assert_eq!(st.time.len(), 101);
    assert_eq!(st.solved.len(), 101);
    assert!(
        st.solved.iter().all(|&b| b),
        "unsolved instants: {}",
        sol.message
    );
    assert_eq!(
        doc["static"]["infeasible_nodes"].as_array().map(Vec::len),
        Some(0)
    );
    assert_eq!(doc["status"], "solved");
    assert_eq!(doc["solver"], "static");
}

#[test]
fn one_instant_alone_gives_what_the_whole_grid_gives_there() {
    // The initial state `from_static` needs static optimization at t0 only
    // (`velocities_and_forces_at`): the same numbers as the whole run's.
    let p = common::flagship();
    let (sol, _) = run(&p);
    let st = sol.static_result().expect("static result");
    for i in [0, 1, 50, 100] {
        let (v, f) = static_opt::velocities_and_forces_at(&p.ocp, &p.grid, &p.solver.static_opt, i)
            .expect("static optimization at one node");
        assert_eq!(v, st.velocities[i], "velocities at node {i}");
        assert_eq!(f, st.forces[i], "forces at node {i}");
        assert!(
            f.iter().any(|&x| x > 1.0),
            "some muscle carries force at node {i}: {f:?}"
        );
    }
}

#[test]
fn solution_json_has_the_static_keys() {
    let p = common::flagship();
    let (_, doc) = run(&p);
    for key in [
        "status",
        "message",
        "solver",
        "scheme",
        "nodes",
        "objective",
        "iterations",
        "solve_time_s",
        "time",
        "angles",
        "velocities",
        "reference",
        "tracking_rms_deg",
        "muscles",
        "joint_moments",
        "history",
    ] {
        assert!(doc.get(key).is_some(), "solution.json lacks `{key}`");
    }
    let n = series(&doc, &["time"]).len();
    for m in p.muscle_names() {
        assert_eq!(
            series(&doc, &["muscles", &m, "force"]).len(),
            n,
            "{m}: force"
        );
        assert!(
            doc["muscles"][&m]["moment_arm"].is_object(),
            "{m}: moment_arm"
        );
    }
    for j in p.joint_names() {
        for part in ["muscle", "passive", "total"] {
            assert_eq!(
                series(&doc, &["joint_moments", &j, part]).len(),
                n,
                "{j}.{part}"
            );
        }
        let (rms, max) = deviation(&doc, &j);
        assert!(
            rms.is_finite() && max.is_finite() && rms <= max,
            "{j}: {rms} {max}"
        );
    }
    let f = &doc["static"]["filter"];
    assert_eq!(f["half_length"], 30);
    assert_eq!(f["passband"], 0.08);
    assert_eq!(f["ripple"], 0.01);
    assert_eq!(f["normalisation"], "cubic");
    assert!(f["passband_hz"].as_f64().unwrap() > 8.0 && f["stopband_hz"].as_f64().unwrap() < 18.0);
}

#[test]
fn forces_are_nonnegative_and_plausible() {
    let p = common::flagship();
    let (sol, _) = run(&p);
    let st = sol.static_result().unwrap().clone();
    let mut peak = vec![0.0f64; p.ocp.model.muscles.len()];
    for f in &st.forces {
        for (k, &x) in f.iter().enumerate() {
            assert!(x.is_finite() && x >= 0.0, "force {x} of muscle {k}");
            peak[k] = peak[k].max(x);
        }
    }
    for (k, m) in p.ocp.model.muscles.iter().enumerate() {
        // Swing needs far less than the maximum isometric force.
        assert!(
            peak[k] < 0.5 * m.params.max_isometric_force,
            "{}: peak {} N of P = {} N",
            m.params.name,
            peak[k],
            m.params.max_isometric_force
        );
    }
    let names = p.muscle_names();
    let idx = |n: &str| names.iter().position(|x| x == n).unwrap();
    // The swing is driven: hip flexors early, hamstrings braking late, in the hundreds of N.
    for m in ["iliopsoas", "hamstrings"] {
        assert!(
            peak[idx(m)] > 100.0 && peak[idx(m)] < 2000.0,
            "{m}: peak {} N",
            peak[idx(m)]
        );
    }
}

/// sum_i r_ij f_i (from the written moment arms and forces) reproduces the
/// inverse-dynamics moments, recomputed from the written kinematics, at
/// every instant to 1e-6 relative; with subtract_passive false the written
/// muscle moment equals the total.
#[test]
fn muscle_moments_reproduce_inverse_dynamics() {
    let p = common::flagship();
    assert!(
        !p.solver.static_opt.subtract_passive,
        "the flagship follows the paper"
    );
    let (_, doc) = run(&p);
    let joints = p.joint_names();
    let muscles = p.muscle_names();
    let time = series(&doc, &["time"]);
    let q: Vec<Vec<f64>> = joints
        .iter()
        .map(|j| series(&doc, &["angles", j]))
        .collect();
    let qd: Vec<Vec<f64>> = joints
        .iter()
        .map(|j| series(&doc, &["velocities", j]))
        .collect();
    let qdd: Vec<Vec<f64>> = joints
        .iter()
        .map(|j| series(&doc, &["static", "accelerations", j]))
        .collect();
    let forces: Vec<Vec<f64>> = muscles
        .iter()
        .map(|m| series(&doc, &["muscles", m, "force"]))
        .collect();
    let mut worst: f64 = 0.0;
    for i in 0..time.len() {
        let qi: Vec<f64> = (0..joints.len()).map(|j| q[j][i]).collect();
        let qdi: Vec<f64> = (0..joints.len()).map(|j| qd[j][i]).collect();
        let qddi: Vec<f64> = (0..joints.len()).map(|j| qdd[j][i]).collect();
        let tau = p.ocp.model.inverse_dynamics(&qi, &qdi, &qddi, time[i]);
        let scale = tau[..joints.len()]
            .iter()
            .fold(0.0f64, |m, x| m.max(x.abs()))
            .max(1e-3);
        for (j, jn) in joints.iter().enumerate() {
            let mut sum = 0.0;
            for (k, m) in muscles.iter().enumerate() {
                if let Some(r) = doc["muscles"][m]["moment_arm"].get(jn) {
                    sum += r[i].as_f64().unwrap() * forces[k][i];
                }
            }
            let total = doc["joint_moments"][jn]["total"][i].as_f64().unwrap();
            let muscle = doc["joint_moments"][jn]["muscle"][i].as_f64().unwrap();
            assert!(
                (total - tau[j]).abs() <= 1e-9 * scale,
                "t = {}: {jn} total {total} vs inverse dynamics {}",
                time[i],
                tau[j]
            );
            let rel = (sum - tau[j]).abs() / scale;
            worst = worst.max(rel);
            assert!(
                rel <= 1e-6,
                "t = {}: {jn}: sum r f = {sum} N m, inverse dynamics {} N m",
                time[i],
                tau[j]
            );
            assert!(
                (muscle - total).abs() <= 1e-6 * scale,
                "t = {}: {jn}: muscle {muscle} != total {total}",
                time[i]
            );
        }
    }
    eprintln!("largest relative moment mismatch {worst:.2e}");
}

/// With subtract_passive the muscles carry the total minus the passive moment.
#[test]
fn subtract_passive_shares_the_rest() {
    let p = with_static(|s| s.subtract_passive = true);
    let (sol, doc) = run(&p);
    assert_eq!(sol.status, Status::Solved, "{}", sol.message);
    for j in p.joint_names() {
        let m = series(&doc, &["joint_moments", &j, "muscle"]);
        let pa = series(&doc, &["joint_moments", &j, "passive"]);
        let t = series(&doc, &["joint_moments", &j, "total"]);
        let scale = t.iter().fold(1.0f64, |a, x| a.max(x.abs()));
        for i in 0..t.len() {
            assert!(
                (m[i] + pa[i] - t[i]).abs() <= 1e-6 * scale,
                "{j} node {i}: {} + {} != {}",
                m[i],
                pa[i],
                t[i]
            );
        }
    }
}

/// The forces written at an instant are the optimum: they equal a direct
/// force-sharing solve from the written kinematics, and they meet the KKT
/// conditions of min sum (f/A)^3, R f = T, f >= 0 checked from the output
/// alone (multipliers fitted by least squares on the active muscles).
#[test]
fn forces_are_the_crowninshield_brand_optimum() {
    let p = common::flagship();
    let (_, doc) = run(&p);
    let joints = p.joint_names();
    let muscles = p.muscle_names();
    let time = series(&doc, &["time"]);
    let areas: Vec<f64> = p
        .ocp
        .model
        .muscles
        .iter()
        .map(|m| m.params.cross_section_area)
        .collect();
    let sharing = Solver::new(
        WeightedPNorm::new(3.0, areas.clone()).unwrap(),
        Settings::default(),
    )
    .unwrap();
    let mut checked_kkt = 0;
    for i in 0..time.len() {
        let qi: Vec<f64> = joints
            .iter()
            .map(|j| doc["angles"][j][i].as_f64().unwrap())
            .collect();
        let qdi: Vec<f64> = joints
            .iter()
            .map(|j| doc["velocities"][j][i].as_f64().unwrap())
            .collect();
        let qddi: Vec<f64> = joints
            .iter()
            .map(|j| doc["static"]["accelerations"][j][i].as_f64().unwrap())
            .collect();
        let f: Vec<f64> = muscles
            .iter()
            .map(|m| doc["muscles"][m]["force"][i].as_f64().unwrap())
            .collect();
        let arms: Vec<[f64; JOINTS]> = muscles
            .iter()
            .map(|m| {
                let mut a = [0.0; JOINTS];
                for (j, jn) in joints.iter().enumerate() {
                    if let Some(r) = doc["muscles"][m]["moment_arm"].get(jn) {
                        a[j] = r[i].as_f64().unwrap();
                    }
                }
                a
            })
            .collect();
        let fmax = f.iter().fold(0.0f64, |a, &x| a.max(x));
        if i % 10 == 0 {
            let tau = p.ocp.model.inverse_dynamics(&qi, &qdi, &qddi, time[i]);
            let direct = sharing
                .solve(&Matrix::from_columns(&arms), &[tau[0], tau[1], tau[2]])
                .unwrap();
            assert_eq!(direct.status, SharingStatus::Solved);
            for k in 0..f.len() {
                assert!(
                    (direct.x[k] - f[k]).abs() <= 1e-6 * fmax.max(1.0),
                    "node {i} {}: {} vs {}",
                    muscles[k],
                    direct.x[k],
                    f[k]
                );
            }
        }
        // KKT: 3 f_k^2 / A_k^3 = sum_j r_kj mu_j on the active set, <= 0 off it.
        let active: Vec<usize> = (0..f.len()).filter(|&k| f[k] > 1e-6 * fmax).collect();
        let g = |k: usize| 3.0 * f[k] * f[k] / areas[k].powi(3);
        let a = DMatrix::from_fn(active.len(), JOINTS, |r, c| arms[active[r]][c]);
        if a.clone().svd(false, false).rank(1e-8 * a.amax()) < JOINTS {
            continue; // multipliers not unique: nothing to fit
        }
        let b = DVector::from_iterator(active.len(), active.iter().map(|&k| g(k)));
        let mu = a.clone().svd(true, true).solve(&b, 1e-14).unwrap();
        let gmax = b.amax();
        let stationarity = (&a * &mu - &b).amax() / gmax;
        assert!(
            stationarity < 1e-6,
            "node {i}: stationarity residual {stationarity:.2e}"
        );
        for k in (0..f.len()).filter(|k| !active.contains(k)) {
            let c: f64 = (0..JOINTS).map(|j| arms[k][j] * mu[j]).sum();
            assert!(
                c <= 1e-6 * gmax,
                "node {i}: silent {} would lower the objective ({c:.3e})",
                muscles[k]
            );
        }
        checked_kkt += 1;
    }
    eprintln!("KKT checked at {checked_kkt} of {} instants", time.len());
    assert!(
        checked_kkt >= 50,
        "KKT checked at only {checked_kkt} instants"
    );
}

/// The paper (Fig. 8): static results depend strongly on the filter. Each
/// run reports its re-integration deviation; prints the table of the
/// closing note (`cargo test --release --test static_opt -- --nocapture`).
#[test]
fn results_depend_on_the_filter_passband() {
    let muscles = common::flagship().muscle_names();
    let mut runs = Vec::new();
    for b in [0.05, 0.08, 0.1] {
        let p = with_static(|s| s.nerd_passband = b);
        let (sol, doc) = run(&p);
        assert_eq!(sol.status, Status::Solved, "B = {b}: {}", sol.message);
        assert_eq!(doc["static"]["filter"]["passband"], b);
        let forces = sol.static_result().unwrap().forces.clone();
        let dev: Vec<(f64, f64)> = p.joint_names().iter().map(|j| deviation(&doc, j)).collect();
        for (r, m) in &dev {
            assert!(r.is_finite() && *r > 0.0 && m >= r);
        }
        eprintln!(
            "B = {b}: re-integration RMS/max (deg) {}; wall {:.4} s",
            p.joint_names()
                .iter()
                .zip(&dev)
                .map(|(j, (r, m))| format!("{j} {r:.2}/{m:.2}"))
                .collect::<Vec<_>>()
                .join(", "),
            sol.solve_time_s
        );
        let peaks: Vec<String> = (0..muscles.len())
            .map(|k| {
                let (i, f) = forces
                    .iter()
                    .enumerate()
                    .map(|(i, f)| (i, f[k]))
                    .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
                format!(
                    "{} {f:.0} N @ {:.3} s",
                    muscles[k],
                    sol.static_result().unwrap().time[i]
                )
            })
            .collect();
        eprintln!("         peaks: {}", peaks.join(", "));
        runs.push((b, forces, dev));
    }
    for x in 0..runs.len() {
        for y in x + 1..runs.len() {
            let (fx, fy) = (&runs[x].1, &runs[y].1);
            let diff = fx
                .iter()
                .zip(fy)
                .flat_map(|(a, b)| a.iter().zip(b).map(|(u, v)| (u - v).abs()))
                .fold(0.0f64, f64::max);
            assert!(
                diff > 10.0,
                "B = {} and B = {}: forces differ by only {diff} N",
                runs[x].0,
                runs[y].0
            );
            assert_ne!(
                runs[x].2, runs[y].2,
                "same re-integration deviation for different B"
            );
        }
    }
}

/// The measurement behind the default DC normalisation (cubic): at the
/// paper's B = 0.08 its worst-joint re-integration deviation is well below
/// the linear normalisation's.
#[test]
fn cubic_normalisation_reintegrates_better_at_the_papers_passband() {
    let worst = |mode: DcNormalisation| {
        let p = with_static(|s| s.nerd_normalisation = mode);
        let (_, doc) = run(&p);
        assert_eq!(doc["static"]["filter"]["normalisation"], mode.name());
        p.joint_names()
            .iter()
            .map(|j| deviation(&doc, j))
            .fold((0.0f64, 0.0f64), |a, (r, m)| (a.0.max(r), a.1.max(m)))
    };
    let (lin, cub) = (
        worst(DcNormalisation::Linear),
        worst(DcNormalisation::Cubic),
    );
    eprintln!(
        "worst-joint re-integration RMS/max (deg): linear {:.3}/{:.3}, cubic {:.3}/{:.3}",
        lin.0, lin.1, cub.0, cub.1
    );
    assert!(
        cub.0 < 0.5 * lin.0 && cub.1 < 0.5 * lin.1,
        "linear {lin:?} cubic {cub:?}"
    );
    assert_eq!(
        common::flagship().solver.static_opt.nerd_normalisation,
        DcNormalisation::Cubic
    );
}

/// Bad filter settings are reported as errors, not panics.
#[test]
fn bad_filter_settings_are_errors() {
    let p = with_static(|s| s.nerd_passband = 1.5);
    let e = run_static(&p)
        .expect_err("a passband beyond Nyquist is refused")
        .to_string();
    assert!(e.contains("solver.static"), "{e}");
}
