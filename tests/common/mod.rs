#![allow(dead_code)]
//! Shared helpers of the integration tests (and of the benchmarks, which
//! include this file): problem files, random model points, a Jacobian
//! checker, and in [`cli`] running the binary.

pub mod cli;

use std::path::PathBuf;

use colloc::model::{Layout, Model};
use colloc::problem::Problem;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A path inside the repository.
pub fn path(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// The muscles in the paper's order (k = 1..9).
pub const MUSCLES: [&str; 9] = [
    "iliopsoas",
    "hamstrings",
    "rectus_femoris",
    "gastrocnemius",
    "biceps_femoris_sh",
    "vasti",
    "tibialis_anterior",
    "soleus",
    "gluteus_maximus",
];

/// The Python with OpenSim 4.6 for the OpenSim checks:
/// `$COLLOC_OPENSIM_PYTHON`, else `.venv-opensim/bin/python` in the
/// repository (`.ci/run` creates it). None, and a note on stderr, when it is
/// missing, so the caller skips its OpenSim part; under `CI=true` a missing
/// environment is a failure (a panic).
pub fn opensim_python() -> Option<PathBuf> {
    let p = std::env::var_os("COLLOC_OPENSIM_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| path(".venv-opensim/bin/python"));
    if p.exists() {
        return Some(p);
    }
    let msg = "no OpenSim virtual environment (.venv-opensim/bin/python or \
               $COLLOC_OPENSIM_PYTHON); create it with `python3 -m venv .venv-opensim && \
               .venv-opensim/bin/pip install opensim==4.6`";
    if std::env::var("CI").as_deref() == Ok("true") {
        panic!("CI=true and {msg} (.ci/run creates it)");
    }
    eprintln!("skipped the OpenSim part: {msg}");
    None
}

/// problems/davy_audu_1987.json.
pub fn flagship_path() -> PathBuf {
    path("problems/davy_audu_1987.json")
}

/// problems/knee_small.json.
pub fn small_path() -> PathBuf {
    path("problems/knee_small.json")
}

pub fn flagship() -> Problem {
    Problem::load(&flagship_path()).expect("flagship problem loads")
}

/// problems/gait10dof18musc_subject01_right_swing.json: an imported OpenSim
/// model (translating knee, moving and conditional points, prescribed pelvis).
pub fn imported() -> Problem {
    Problem::load(&path("problems/gait10dof18musc_subject01_right_swing.json"))
        .expect("imported problem loads")
}

pub fn small() -> Problem {
    Problem::load(&small_path()).expect("small problem loads")
}

/// knee_small with its muscles' initial state free (calcium and CE length
/// optimization variables, the calcium at a cost): the derivative tests of
/// a free initial state, which the shipped file (from static optimization)
/// no longer has.
pub fn small_free() -> Problem {
    let text = std::fs::read_to_string(small_path()).expect("knee_small.json");
    let mut v: serde_json::Value = serde_json::from_str(&text).expect("knee_small.json is JSON");
    v["initial_state"] =
        serde_json::json!({"calcium": null, "ce_length_norm": null, "from_static": false});
    Problem::from_json(&v.to_string()).expect("knee_small with a free initial state loads")
}

pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// A random state, control and time across the physiological range.
pub fn random_point(model: &Model, rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<f64>, f64) {
    let l: Layout = model.layout();
    let mut x = vec![0.0; l.num_states()];
    let ranges = [(-0.5, 0.8), (-1.3, 0.05), (-0.35, 0.3)];
    for j in 0..l.joints {
        let (lo, hi) = if l.joints == 3 { ranges[j] } else { ranges[1] };
        x[l.angle(j)] = rng.random_range(lo..hi);
        x[l.velocity(j)] = rng.random_range(-8.0..8.0);
    }
    // CE lengths that put the SE between slack (30 % below its rest length
    // on the stretch scale) and 1.2 times its stretch at P: tendon forces
    // from zero to about twice P, as in a muscle in use.
    let kin = model.linkage.kinematics(&x[..l.joints]);
    for k in 0..l.muscles {
        let m = &model.muscles[k].params;
        x[l.calcium(k)] = rng.random_range(0.0..1.0);
        let len = model.muscles[k].path.evaluate(&kin).length;
        let delta = rng.random_range(-0.3..1.2);
        let eps = (len - m.tendon_slack_length - delta * m.tendon_stretch_at_max_force)
            / m.optimal_ce_length;
        x[l.ce_length(k)] = eps.clamp(0.5, 1.5);
    }
    let u = (0..l.muscles).map(|_| rng.random_range(0.0..1.0)).collect();
    (x, u, rng.random_range(0.0..0.45))
}

/// A random point as [`random_point`], with, in the implicit form,
/// random CE velocities within +-b11/b13 as the extra controls.
pub fn random_point_with_ce_velocities(
    model: &Model,
    rng: &mut ChaCha8Rng,
) -> (Vec<f64>, Vec<f64>, f64) {
    let l = model.layout();
    let (x, mut u, t) = random_point(model, rng);
    if l.implicit {
        for k in 0..l.muscles {
            let m = &model.muscles[k].params;
            let vmax = 0.999 * m.shortening_rate / m.hill_a;
            u.push(rng.random_range(-vmax..vmax));
        }
    }
    assert_eq!(u.len(), l.num_controls());
    (x, u, t)
}

/// Random multipliers of f and of the force-velocity residuals.
pub fn random_multipliers(model: &Model, rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<f64>) {
    let l = model.layout();
    let nc = if l.implicit { l.muscles } else { 0 };
    let mu = (0..l.num_states())
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    let nu = (0..nc).map(|_| rng.random_range(-1.0..1.0)).collect();
    (mu, nu)
}

pub fn with_ce_dynamics(model: &Model, implicit: bool) -> colloc::model::Model {
    let mut m = model.clone();
    m.ce_dynamics = if implicit {
        colloc::model::system::CeDynamics::Implicit
    } else {
        colloc::model::system::CeDynamics::Explicit
    };
    m
}

/// Compares an exact sparse Jacobian (duplicates summed) with central
/// differences of `eval`; returns the worst error, measured as
/// |exact - fd| / max(|exact|, |fd|, floor), the floor ("absolute near
/// zero") being FLOOR times the largest |entry| of the row or the row's
/// |value| (an entry far below the value it differentiates is below what a
/// finite difference resolves), and at least 1e-6,
/// and the entries the structure misses (fd above `hole_tol`).
/// Entries below this fraction of their row's largest entry (or value) are
/// compared absolutely, against that fraction.
pub const FLOOR: f64 = 1e-2;

pub fn compare_jacobian(
    structure: &[(usize, usize)],
    exact: &[f64],
    rows: usize,
    z: &[f64],
    mut eval: impl FnMut(&[f64], &mut [f64]),
    hole_tol: f64,
) -> (f64, Vec<(usize, usize, f64)>) {
    let cols = z.len();
    let mut dense_exact = vec![vec![0.0; cols]; rows];
    let mut listed = vec![vec![false; cols]; rows];
    for (k, &(r, c)) in structure.iter().enumerate() {
        dense_exact[r][c] += exact[k];
        listed[r][c] = true;
    }
    let mut f0 = vec![0.0; rows];
    eval(z, &mut f0);
    let mut fd = vec![vec![0.0; cols]; rows];
    let mut zp = z.to_vec();
    let mut fp = vec![0.0; rows];
    let mut fm = vec![0.0; rows];
    // Central differences with one Richardson step, (4 D(h/2) - D(h)) / 3,
    // at step sizes from 1e-2 down to 1e-8 (times 1 + |z|): per entry, the
    // estimate that agrees best with the next smaller step is kept. No one
    // step suits every entry: steep exponentials want small steps, entries
    // small against their row's value want large ones.
    const LEVELS: usize = 7;
    let mut est = vec![vec![0.0; rows]; LEVELS];
    for c in 0..cols {
        for (lv, e) in est.iter_mut().enumerate() {
            let h = 10f64.powi(-2 - lv as i32) * (1.0 + z[c].abs());
            let mut d = [vec![0.0; rows], vec![0.0; rows]];
            for (pass, hh) in [h, 0.5 * h].into_iter().enumerate() {
                zp[c] = z[c] + hh;
                eval(&zp, &mut fp);
                zp[c] = z[c] - hh;
                eval(&zp, &mut fm);
                zp[c] = z[c];
                for r in 0..rows {
                    d[pass][r] = (fp[r] - fm[r]) / (2.0 * hh);
                }
            }
            for r in 0..rows {
                e[r] = (4.0 * d[1][r] - d[0][r]) / 3.0;
            }
        }
        for r in 0..rows {
            let mut best = (f64::INFINITY, est[LEVELS - 1][r]);
            for lv in 0..LEVELS - 1 {
                let spread = (est[lv][r] - est[lv + 1][r]).abs();
                if spread < best.0 {
                    best = (spread, est[lv + 1][r]);
                }
            }
            fd[r][c] = best.1;
        }
    }
    let mut worst: f64 = 0.0;
    let mut holes = Vec::new();
    for r in 0..rows {
        let row_scale = (0..cols).fold(0.0f64, |a, c| {
            a.max(dense_exact[r][c].abs()).max(fd[r][c].abs())
        });
        for c in 0..cols {
            let (a, b) = (dense_exact[r][c], fd[r][c]);
            if listed[r][c] {
                let s = a
                    .abs()
                    .max(b.abs())
                    .max(FLOOR * row_scale.max(f0[r].abs()))
                    .max(1e-6);
                let e = (a - b).abs() / s;
                if e > 1e-6 && std::env::var("COLLOC_DEBUG").is_ok() {
                    eprintln!("over 1e-6: row {r} col {c}: exact {a:e} fd {b:e} (row scale {row_scale:e}, value {:e}, err {e:e})", f0[r]);
                }
                worst = worst.max(e);
            } else if b.abs() > hole_tol * (1.0 + row_scale) + 1e-7 * f0[r].abs() {
                // (the last term: what rounding in a large row value lets a
                // finite difference show where the derivative is zero)
                holes.push((r, c, b));
            }
        }
    }
    (worst, holes)
}
