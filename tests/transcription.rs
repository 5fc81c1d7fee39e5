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
