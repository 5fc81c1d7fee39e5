//! The NLP of the transcription (`colloc::transcription::Transcription`), for
//! both schemes and both forms of the CE dynamics (explicit, implicit), on the
//! small problem and on a coarse flagship (11 nodes):
//!
//! - constraint Jacobian and objective gradient against Richardson-extrapolated
//!   central differences of the NLP's own constraints and objective, at random
//!   points near the start point: every structural nonzero (duplicates summed,
//!   as Ipopt does) and no entry missing from the structure;
//! - the Hessian of the Lagrangian (lower triangle, duplicates summed, mirrored)
//!   against central differences of sigma grad f + J' lambda, built from the
//!   exact gradient and Jacobian;
//! - the checks themselves catch a spoiled value and a dropped entry;
//! - the small problem solved end to end by Ipopt (`colloc::run::run` with the
//!   file's settings, both schemes): converged, defects at the returned x below
//!   1e-8, final dual infeasibility below the tolerance;
//! - two solves give bit-identical objectives, states and controls.

mod common;

use colloc::backend::{BackendKind, Silent, Status};
use colloc::model::system::CeDynamics;
use colloc::ocp::{Grid, Ocp};
use colloc::problem::Problem;
use colloc::run::{run, RunSettings};
use colloc::transcription::{Scheme, Transcription};
use colloc_ipopt::OptionValue;
use colloc_nlp::Nlp;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Structure entries a finite-difference check found missing: (row, column, value).
type Holes = Vec<(usize, usize, f64)>;

const TOL: f64 = 1e-6;
/// A finite-difference entry above this (relative to its row, see
/// `compare_jacobian`) where the structure lists nothing is a hole.
const HOLE_TOL: f64 = 1e-7;
const SCHEMES: [Scheme; 2] = [Scheme::Trapezoidal, Scheme::HermiteSimpson];
/// Node count of the flagship in the derivative tests (the file has 101).
const FLAGSHIP_NODES: usize = 11;

struct Case {
    name: &'static str,
    problem: Problem,
    nodes: usize,
    points: usize,
}

fn cases() -> Vec<Case> {
    // Its initial state free: the derivatives of the free initial state
    // and its cost are checked too (the flagship's is fixed).
    let small = common::small_free();
    let nodes = small.file.grid.nodes;
    vec![
        Case {
            name: "knee_small",
            problem: small,
            nodes,
            points: 4,
        },
        Case {
            name: "davy_audu_1987",
            problem: common::flagship(),
            nodes: FLAGSHIP_NODES,
            points: 2,
        },
    ]
}

fn transcription<'a>(
    problem: &'a Problem,
    scheme: Scheme,
    nodes: usize,
    ce: CeDynamics,
) -> Transcription<'a> {
    let ocp: &Ocp = &problem.ocp;
    Transcription::new(
        ocp,
        scheme,
        &Grid::new(ocp.t0, ocp.tf, nodes),
        problem.solver.collocation.start_stimulation,
        ce,
    )
}

/// Both forms of the CE dynamics.
const CE_FORMS: [CeDynamics; 2] = [CeDynamics::Explicit, CeDynamics::Implicit];

fn ce_name(ce: CeDynamics) -> &'static str {
    match ce {
        CeDynamics::Explicit => "explicit",
        CeDynamics::Implicit => "implicit",
    }
}

/// The start point with random perturbations of a few percent: 3 % of each
/// value, at least 3 % of 1 rad (angles), 1 rad/s (velocities), 0.5
/// (calcium, stimulation) or a tenth of the half-range of the bounds (other
/// controls), then kept within the variable bounds, calcium and stimulation
/// at least 0.001 (states stay physiological: activations in [0, 1]).
fn perturbed_start(nlp: &Transcription, rng: &mut ChaCha8Rng) -> Vec<f64> {
    let n = nlp.num_variables();
    let mut x = vec![0.0; n];
    nlp.initial_point(&mut x);
    let (mut lo, mut hi) = (vec![0.0; n], vec![0.0; n]);
    nlp.variable_bounds(&mut lo, &mut hi);
    let l = nlp.layout;
    let activations: Vec<usize> = (0..l.muscles)
        .flat_map(|k| [l.calcium(k), l.stimulation(k)])
        .collect();
    let ce_lengths: Vec<usize> = (0..l.muscles).map(|k| l.ce_length(k)).collect();
    for p in &nlp.points {
        for i in 0..l.num_z() {
            let v = p.offset + i;
            let floor = if i < 2 * l.joints {
                1.0
            } else if activations.contains(&i) {
                0.5
            } else if ce_lengths.contains(&i) {
                0.0
            } else if lo[v].is_finite() && hi[v].is_finite() && hi[v] < 1e19 && lo[v] > -1e19 {
                0.05 * (hi[v] - lo[v])
            } else {
                1.0
            };
            let scale = x[v].abs().max(floor);
            x[v] += 0.03 * scale * rng.random_range(-1.0..1.0);
            if activations.contains(&i) {
                x[v] = x[v].clamp(1e-3, 1.0);
            }
            if i >= 2 * l.joints && lo[v] < hi[v] {
                x[v] = x[v].clamp(
                    lo[v].max(if activations.contains(&i) {
                        1e-3
                    } else {
                        lo[v]
                    }),
                    hi[v],
                );
            }
        }
    }
    x
}

/// Jacobian and gradient of `nlp` at x against finite differences: (worst
/// Jacobian error, Jacobian holes, worst gradient error, gradient holes).
fn check_first_derivatives<N: Nlp>(nlp: &mut N, x: &[f64]) -> (f64, Holes, f64, Holes) {
    let n = nlp.num_variables();
    let m = nlp.num_constraints();
    let structure = nlp.jacobian_structure().to_vec();
    for &(r, c) in &structure {
        assert!(
            r < m && c < n,
            "Jacobian entry ({r}, {c}) outside {m} x {n}"
        );
    }
    let mut jac = vec![0.0; structure.len()];
    assert!(
        nlp.jacobian_values(x, &mut jac),
        "Jacobian fails at a perturbed start"
    );
    let mut grad = vec![0.0; n];
    assert!(
        nlp.gradient(x, &mut grad),
        "gradient fails at a perturbed start"
    );
    let (jac_err, jac_holes) = common::compare_jacobian(
        &structure,
        &jac,
        m,
        x,
        |z, out| {
            assert!(
                nlp.constraints(z, out),
                "constraints fail near a perturbed start"
            );
        },
        HOLE_TOL,
    );
    let grad_structure: Vec<(usize, usize)> = (0..n).map(|c| (0, c)).collect();
    let (grad_err, grad_holes) = common::compare_jacobian(
        &grad_structure,
        &grad,
        1,
        x,
        |z, out| {
            out[0] = nlp
                .objective(z)
                .expect("objective fails near a perturbed start");
        },
        HOLE_TOL,
    );
    (jac_err, jac_holes, grad_err, grad_holes)
}

/// Hessian of the Lagrangian of `nlp` at (x, sigma, lambda) against finite
/// differences of sigma grad f + J' lambda: (worst error, holes).
fn check_hessian<N: Nlp>(
    nlp: &mut N,
    x: &[f64],
    sigma: f64,
    lambda: &[f64],
) -> (f64, Vec<(usize, usize, f64)>) {
    let n = nlp.num_variables();
    let hs = nlp.hessian_structure().to_vec();
    for &(r, c) in &hs {
        assert!(
            r < n && c <= r,
            "Hessian entry ({r}, {c}) not in the lower triangle"
        );
    }
    let mut h = vec![0.0; hs.len()];
    assert!(
        nlp.hessian_values(x, sigma, lambda, &mut h),
        "Hessian fails at a perturbed start"
    );
    // Mirror the lower triangle: the finite differences see the full matrix,
    // so symmetry is checked too.
    let mut full = Vec::with_capacity(2 * hs.len());
    let mut exact = Vec::with_capacity(2 * hs.len());
    for (k, &(r, c)) in hs.iter().enumerate() {
        full.push((r, c));
        exact.push(h[k]);
        if r != c {
            full.push((c, r));
            exact.push(h[k]);
        }
    }
    let jac_structure = nlp.jacobian_structure().to_vec();
    let mut jac = vec![0.0; jac_structure.len()];
    common::compare_jacobian(
        &full,
        &exact,
        n,
        x,
        |z, out| {
            assert!(
                nlp.gradient(z, out),
                "gradient fails near a perturbed start"
            );
            for v in out.iter_mut() {
                *v *= sigma;
            }
            assert!(
                nlp.jacobian_values(z, &mut jac),
                "Jacobian fails near a perturbed start"
            );
            for (k, &(r, c)) in jac_structure.iter().enumerate() {
                out[c] += lambda[r] * jac[k];
            }
        },
        HOLE_TOL,
    )
}

#[test]
fn constraint_jacobian_and_gradient_match_finite_differences() {
    for case in cases() {
        for (si, (scheme, ce)) in SCHEMES
            .into_iter()
            .flat_map(|s| CE_FORMS.map(|c| (s, c)))
            .enumerate()
        {
            let mut nlp = transcription(&case.problem, scheme, case.nodes, ce);
            let mut rng = common::rng(10 + si as u64);
            let (mut worst_jac, mut worst_grad) = (0.0f64, 0.0f64);
            for _ in 0..case.points {
                let x = perturbed_start(&nlp, &mut rng);
                let (je, jh, ge, gh) = check_first_derivatives(&mut nlp, &x);
                assert!(
                    jh.is_empty(),
                    "{} {} {}: Jacobian entries missing from the structure: {jh:?}",
                    case.name,
                    scheme.name(),
                    ce_name(ce)
                );
                assert!(
                    gh.is_empty(),
                    "{} {} {}: gradient holes {gh:?}",
                    case.name,
                    scheme.name(),
                    ce_name(ce)
                );
                worst_jac = worst_jac.max(je);
                worst_grad = worst_grad.max(ge);
            }
            println!(
                "{} {} {} ({} nodes, {} variables, {} constraints, {} Jacobian nonzeros): worst relative error Jacobian {worst_jac:.2e}, gradient {worst_grad:.2e} over {} points",
                case.name,
                scheme.name(),
                ce_name(ce),
                case.nodes,
                nlp.num_variables(),
                nlp.num_constraints(),
                nlp.jacobian_structure().len(),
                case.points
            );
            assert!(
                worst_jac < TOL,
                "{} {} {}: Jacobian worst relative error {worst_jac:e}",
                case.name,
                scheme.name(),
                ce_name(ce)
            );
            assert!(
                worst_grad < TOL,
                "{} {} {}: gradient worst relative error {worst_grad:e}",
                case.name,
                scheme.name(),
                ce_name(ce)
            );
        }
    }
}

#[test]
fn hessian_of_the_lagrangian_matches_finite_differences() {
    for case in cases() {
        for (si, (scheme, ce)) in SCHEMES
            .into_iter()
            .flat_map(|s| CE_FORMS.map(|c| (s, c)))
            .enumerate()
        {
            let mut nlp = transcription(&case.problem, scheme, case.nodes, ce);
            let m = nlp.num_constraints();
            let mut rng = common::rng(20 + si as u64);
            let mut worst = 0.0f64;
            for _ in 0..case.points {
                let x = perturbed_start(&nlp, &mut rng);
                let sigma: f64 = rng.random_range(0.5..2.0);
                let lambda: Vec<f64> = (0..m).map(|_| rng.random_range(-1.0..1.0)).collect();
                let (err, holes) = check_hessian(&mut nlp, &x, sigma, &lambda);
                assert!(
                    holes.is_empty(),
                    "{} {} {}: Hessian entries missing from the structure: {holes:?}",
                    case.name,
                    scheme.name(),
                    ce_name(ce)
                );
                worst = worst.max(err);
            }
            println!(
                "{} {} {} ({} nodes, {} Hessian nonzeros): worst relative error of the Lagrangian Hessian {worst:.2e} over {} points",
                case.name,
                scheme.name(),
                ce_name(ce),
                case.nodes,
                nlp.hessian_structure().len(),
                case.points
            );
            assert!(
                worst < TOL,
                "{} {} {}: Hessian worst relative error {worst:e}",
                case.name,
                scheme.name(),
                ce_name(ce)
            );
        }
    }
}

/// The transcription with one derivative entry spoiled: dropped from the
/// structure (with its value), or its value off by a relative 1e-4.
struct Spoiled<'s, 'a> {
    inner: &'s mut Transcription<'a>,
    jacobian: bool,
    entry: usize,
    drop: bool,
    jac: Vec<(usize, usize)>,
    hess: Vec<(usize, usize)>,
    buf: Vec<f64>,
}

impl<'s, 'a> Spoiled<'s, 'a> {
    fn new(inner: &'s mut Transcription<'a>, jacobian: bool, entry: usize, drop: bool) -> Self {
        let mut jac = inner.jacobian_structure().to_vec();
        let mut hess = inner.hessian_structure().to_vec();
        if drop {
            if jacobian {
                jac.remove(entry);
            } else {
                hess.remove(entry);
            }
        }
        Spoiled {
            inner,
            jacobian,
            entry,
            drop,
            jac,
            hess,
            buf: Vec::new(),
        }
    }
    fn spoil(&mut self, values: &mut [f64]) {
        if self.drop {
            let mut i = 0;
            for (k, v) in self.buf.iter().enumerate() {
                if k != self.entry {
                    values[i] = *v;
                    i += 1;
                }
            }
        } else {
            values.copy_from_slice(&self.buf);
            values[self.entry] *= 1.0 + 1e-4;
        }
    }
}

impl Nlp for Spoiled<'_, '_> {
    fn num_variables(&self) -> usize {
        self.inner.num_variables()
    }
    fn num_constraints(&self) -> usize {
        self.inner.num_constraints()
    }
    fn variable_bounds(&self, l: &mut [f64], u: &mut [f64]) {
        self.inner.variable_bounds(l, u)
    }
    fn constraint_bounds(&self, l: &mut [f64], u: &mut [f64]) {
        self.inner.constraint_bounds(l, u)
    }
    fn initial_point(&self, x: &mut [f64]) {
        self.inner.initial_point(x)
    }
    fn objective(&mut self, x: &[f64]) -> Option<f64> {
        self.inner.objective(x)
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> bool {
        self.inner.gradient(x, g)
    }
    fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> bool {
        self.inner.constraints(x, g)
    }
    fn jacobian_structure(&self) -> &[(usize, usize)] {
        &self.jac
    }
    fn jacobian_values(&mut self, x: &[f64], values: &mut [f64]) -> bool {
        if !self.jacobian {
            return self.inner.jacobian_values(x, values);
        }
        self.buf.resize(self.inner.jacobian_structure().len(), 0.0);
        let mut buf = std::mem::take(&mut self.buf);
        let ok = self.inner.jacobian_values(x, &mut buf);
        self.buf = buf;
        self.spoil(values);
        ok
    }
    fn hessian_structure(&self) -> &[(usize, usize)] {
        &self.hess
    }
    fn hessian_values(
        &mut self,
        x: &[f64],
        sigma: f64,
        lambda: &[f64],
        values: &mut [f64],
    ) -> bool {
        if self.jacobian {
            return self.inner.hessian_values(x, sigma, lambda, values);
        }
        self.buf.resize(self.inner.hessian_structure().len(), 0.0);
        let mut buf = std::mem::take(&mut self.buf);
        let ok = self.inner.hessian_values(x, sigma, lambda, &mut buf);
        self.buf = buf;
        self.spoil(values);
        ok
    }
}

/// The index of the largest |value| among the structure's entries that occur
/// once and lie off the diagonal (row != column).
fn largest_unique_off_diagonal(structure: &[(usize, usize)], values: &[f64]) -> usize {
    let mut count = std::collections::HashMap::new();
    for &rc in structure {
        *count.entry(rc).or_insert(0) += 1;
    }
    (0..structure.len())
        .filter(|&k| count[&structure[k]] == 1 && structure[k].0 != structure[k].1)
        .max_by(|&a, &b| values[a].abs().total_cmp(&values[b].abs()))
        .unwrap()
}

/// The checks above catch a wrong value and a missing entry, in the
/// Jacobian and in the Hessian.
#[test]
fn a_spoiled_derivative_fails_the_checks() {
    let p = common::small();
    for ce in CE_FORMS {
        let mut nlp = transcription(&p, Scheme::HermiteSimpson, p.file.grid.nodes, ce);
        let mut rng = common::rng(30);
        let x = perturbed_start(&nlp, &mut rng);
        let m = nlp.num_constraints();
        let sigma = 1.0;
        let lambda: Vec<f64> = (0..m).map(|_| rng.random_range(-1.0..1.0)).collect();
        let js = nlp.jacobian_structure().to_vec();
        let mut jv = vec![0.0; js.len()];
        assert!(nlp.jacobian_values(&x, &mut jv));
        let hs = nlp.hessian_structure().to_vec();
        let mut hv = vec![0.0; hs.len()];
        assert!(nlp.hessian_values(&x, sigma, &lambda, &mut hv));
        let jk = largest_unique_off_diagonal(&js, &jv);
        let hk = largest_unique_off_diagonal(&hs, &hv);
        for drop in [false, true] {
            let mut s = Spoiled::new(&mut nlp, true, jk, drop);
            let (err, holes, _, _) = check_first_derivatives(&mut s, &x);
            println!(
                "{} Jacobian entry {:?} {}: worst error {err:.2e}, holes {holes:?}",
                ce_name(ce),
                js[jk],
                if drop { "dropped" } else { "off by 1e-4" }
            );
            if drop {
                assert_eq!(holes.len(), 1, "a dropped Jacobian entry is a hole");
                assert_eq!((holes[0].0, holes[0].1), js[jk]);
            } else {
                assert!(
                    err > TOL && holes.is_empty(),
                    "a wrong Jacobian value is caught"
                );
            }
            let mut s = Spoiled::new(&mut nlp, false, hk, drop);
            let (err, holes) = check_hessian(&mut s, &x, sigma, &lambda);
            println!(
                "{} Hessian entry {:?} {}: worst error {err:.2e}, holes {holes:?}",
                ce_name(ce),
                hs[hk],
                if drop { "dropped" } else { "off by 1e-4" }
            );
            if drop {
                // Both (r, c) and its mirror (c, r) are missing.
                let (r, c) = hs[hk];
                let mut got: Vec<(usize, usize)> = holes.iter().map(|h| (h.0, h.1)).collect();
                got.sort();
                let mut want = vec![(r, c), (c, r)];
                want.sort();
                assert_eq!(got, want, "a dropped Hessian entry is a hole, mirrored");
            } else {
                assert!(
                    err > TOL && holes.is_empty(),
                    "a wrong Hessian value is caught"
                );
            }
        }
    }
}

/// The small problem's settings, with the given scheme and no Ipopt output.
fn quiet_settings(problem: &Problem, scheme: Scheme) -> RunSettings {
    let mut s = RunSettings::from_problem(problem);
    s.solver.backend = BackendKind::Ipopt;
    s.solver.collocation.scheme = scheme;
    s.set_ipopt("print_level", OptionValue::Int(0));
    s
}

#[test]
fn small_problem_solves_with_ipopt_for_both_schemes() {
    let p = common::small();
    let tol = p
        .solver
        .collocation
        .ipopt_options()
        .effective()
        .get("tol")
        .map(|v| match v {
            OptionValue::Num(x) => *x,
            OptionValue::Int(i) => *i as f64,
            OptionValue::Str(s) => panic!("tol is a string: {s}"),
        })
        .unwrap();
    let mut failures = Vec::new();
    for scheme in SCHEMES {
        let sol = run(&p, &quiet_settings(&p, scheme), &mut Silent).expect("the run starts");
        let ip = sol.ipopt().expect("an Ipopt report");
        let max_defect = ip.max_defect;
        let inf_du = ip.final_inf_du;
        let inf_pr = ip.final_inf_pr;
        println!(
            "knee_small {}: {} after {} iterations, objective {:.9}, max defect {max_defect:.2e}, Ipopt's inf_pr {inf_pr:.2e}, KKT residual (final inf_du) {inf_du:.2e} (tol {tol:e})",
            scheme.name(),
            ip.status,
            sol.iterations,
            sol.objective.unwrap().total
        );
        assert_eq!(
            sol.status,
            Status::Solved,
            "{}: {}",
            scheme.name(),
            sol.message
        );
        assert!(
            inf_du < tol,
            "{}: final inf_du {inf_du:e} not below tol {tol:e}",
            scheme.name()
        );
        if max_defect.is_nan() || max_defect >= 1e-8 {
            failures.push(format!(
                "{}: max defect {max_defect:e} at the returned x (Ipopt's own inf_pr {inf_pr:e})",
                scheme.name()
            ));
        }
    }
    // (Ipopt's default honor_original_bounds moves bound-active variables
    // after its last constraint evaluation; its tol bounds only the scaled
    // violation.)
    assert!(
        failures.is_empty(),
        "defects at the solution not below 1e-8: {}",
        failures.join("; ")
    );
}

#[test]
fn two_solves_are_bit_identical() {
    let p = common::small();
    for scheme in SCHEMES {
        let a = run(&p, &quiet_settings(&p, scheme), &mut Silent).expect("the run starts");
        let b = run(&p, &quiet_settings(&p, scheme), &mut Silent).expect("the run starts");
        let (ta, tb) = (a.trajectory().unwrap(), b.trajectory().unwrap());
        let (oa, ob) = (a.objective.unwrap(), b.objective.unwrap());
        assert_eq!(a.status, Status::Solved, "{}: {}", scheme.name(), a.message);
        assert_eq!(
            a.iterations,
            b.iterations,
            "{}: iteration counts differ",
            scheme.name()
        );
        assert_eq!(
            oa.total.to_bits(),
            ob.total.to_bits(),
            "{}: objectives differ: {:e} vs {:e}",
            scheme.name(),
            oa.total,
            ob.total
        );
        assert_eq!(ta.states.len(), tb.states.len());
        for (i, (sa, sb)) in ta.states.iter().zip(&tb.states).enumerate() {
            let ba: Vec<u64> = sa.iter().map(|v| v.to_bits()).collect();
            let bb: Vec<u64> = sb.iter().map(|v| v.to_bits()).collect();
            assert_eq!(
                ba,
                bb,
                "{}: states at node {i} differ: {sa:?} vs {sb:?}",
                scheme.name()
            );
        }
        for (i, (ua, ub)) in ta.controls.iter().zip(&tb.controls).enumerate() {
            let ba: Vec<u64> = ua.iter().map(|v| v.to_bits()).collect();
            let bb: Vec<u64> = ub.iter().map(|v| v.to_bits()).collect();
            assert_eq!(ba, bb, "{}: controls at node {i} differ", scheme.name());
        }
        println!(
            "knee_small {}: two solves identical bit for bit (objective {:e}, {} iterations)",
            scheme.name(),
            oa.total,
            a.iterations
        );
    }
}

/// The flagship with the acceleration-tracking term on (a different weight
/// per joint, large enough that the term is a sizeable part of the
/// objective) and the initial forces sharing the moments minus the passive
/// ones.
fn flagship_tracking_accelerations() -> Problem {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(common::flagship_path()).unwrap()).unwrap();
    v["objective"]["acceleration_weight"] = serde_json::json!([0.03, 0.01, 0.002]);
    v["initial_state"]["from_static_subtract_passive"] = serde_json::json!(true);
    Problem::from_json(&v.to_string()).expect("the flagship with acceleration tracking loads")
}

/// Nodes of the acceleration-tracking derivative check (few, so that it can
/// check more points).
const ACC_NODES: usize = 6;

/// The acceleration-tracking term's gradient and Hessian (new velocity
/// couplings between consecutive points) against finite differences, both
/// schemes, at random points; with the term off the Hessian's structure is
/// the flagship's as it was (no velocity couplings).
#[test]
fn acceleration_tracking_derivatives_match_finite_differences() {
    let problem = flagship_tracking_accelerations();
    let plain = common::flagship();
    for (si, scheme) in SCHEMES.into_iter().enumerate() {
        let ce = CeDynamics::Implicit;
        let mut nlp = transcription(&problem, scheme, ACC_NODES, ce);
        let off = transcription(&plain, scheme, ACC_NODES, ce);
        let points = match scheme {
            Scheme::Trapezoidal => ACC_NODES,
            Scheme::HermiteSimpson => 2 * ACC_NODES - 1,
        };
        assert_eq!(
            nlp.hessian_structure().len(),
            off.hessian_structure().len() + 3 * (points - 1),
            "{}: one velocity coupling per joint and consecutive pair",
            scheme.name()
        );
        let m = nlp.num_constraints();
        let mut rng = common::rng(40 + si as u64);
        let (mut worst_grad, mut worst_hess, mut share) = (0.0f64, 0.0f64, 0.0f64);
        for _ in 0..4 {
            let x = perturbed_start(&nlp, &mut rng);
            let (_, _, ge, gh) = check_first_derivatives(&mut nlp, &x);
            assert!(gh.is_empty(), "{}: gradient holes {gh:?}", scheme.name());
            let sigma: f64 = rng.random_range(0.5..2.0);
            let lambda: Vec<f64> = (0..m).map(|_| rng.random_range(-1.0..1.0)).collect();
            let (he, holes) = check_hessian(&mut nlp, &x, sigma, &lambda);
            assert!(
                holes.is_empty(),
                "{}: Hessian holes {holes:?}",
                scheme.name()
            );
            worst_grad = worst_grad.max(ge);
            worst_hess = worst_hess.max(he);
            // The term is really there: the tracking part with it exceeds
            // the one without by a sizeable amount at this point.
            let with = nlp.objective_parts(&x).unwrap().tracking;
            let mut plain_nlp = transcription(&plain, scheme, ACC_NODES, ce);
            let without = plain_nlp.objective_parts(&x).unwrap().tracking;
            share = share.max((with - without) / with);
        }
        println!(
            "acceleration tracking, {}: worst relative error gradient {worst_grad:.2e}, Hessian {worst_hess:.2e}; the term's largest share of tracking {share:.2}",
            scheme.name()
        );
        assert!(
            worst_grad < TOL,
            "{}: gradient {worst_grad:e}",
            scheme.name()
        );
        assert!(
            worst_hess < TOL,
            "{}: Hessian {worst_hess:e}",
            scheme.name()
        );
        assert!(
            share > 0.1,
            "{}: the term is {share:.3} of tracking",
            scheme.name()
        );
    }
}

/// The term as the transcription scores it equals the formula
/// sum_j W_j (v_b - v_a - h a)^2 / h over the node pairs, with a the mean
/// of the filtered accelerations at the pair's ends, computed here from the
/// NERD accelerations static optimization reports on the same grid; and
/// `Ocp::objective_on_nodes` counts it the same.
#[test]
fn acceleration_tracking_scores_the_filtered_accelerations() {
    let problem = flagship_tracking_accelerations();
    let plain = common::flagship();
    let ocp = &problem.ocp;
    let grid = Grid::new(ocp.t0, ocp.tf, problem.grid.nodes);
    let nlp = transcription(
        &problem,
        Scheme::Trapezoidal,
        grid.nodes,
        CeDynamics::Implicit,
    );
    let mut rng = common::rng(50);
    let x = perturbed_start(&nlp, &mut rng);
    let traj = nlp.node_trajectory(&x);
    let kin = colloc::backend::static_opt::smoothed_kinematics(
        ocp,
        &grid,
        &problem.solver.static_opt.design_filter().unwrap(),
    )
    .unwrap();
    let w = [0.03, 0.01, 0.002];
    let mut expected = 0.0;
    for i in 0..traj.len() - 1 {
        let h = traj.time[i + 1] - traj.time[i];
        for j in 0..3 {
            let a = 0.5 * (kin.accelerations[i][j] + kin.accelerations[i + 1][j]);
            let d = traj.states[i + 1][3 + j] - traj.states[i][3 + j] - h * a;
            expected += w[j] * d * d / h;
        }
    }
    let with = ocp.objective_on_nodes(&traj);
    let without = plain.ocp.objective_on_nodes(&traj);
    let got = with.tracking - without.tracking;
    println!("acceleration term {got:.6} (formula {expected:.6})");
    assert!(expected > 1e-3);
    assert!(
        (got - expected).abs() <= 1e-9 * expected,
        "objective_on_nodes: {got} against {expected}"
    );
}
