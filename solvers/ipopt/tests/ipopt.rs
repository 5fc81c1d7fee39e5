//! Real Ipopt solves (Debian's Ipopt 3.11.9 with MUMPS).

use std::sync::atomic::{AtomicBool, Ordering};

use colloc_ipopt::{
    solve, solve_with_observer, FileOptionFault, IpoptError, OptionFault, OptionValue, Options,
    SolveStatus, Solver, Start, StartFault, StartPart, Unsupported, ValueType,
};
use colloc_nlp::{Nlp, Scaling};

/// Hock-Schittkowski problem 71.
#[derive(Default)]
struct Hs071 {
    /// Panic in the objective on this call (1-based), if set.
    panic_on_objective_call: Option<usize>,
    /// Panic in the Hessian on its first call.
    panic_in_hessian: bool,
    calls: usize,
    scaled: bool,
}

const HS071_JAC: [(usize, usize); 8] = [
    (0, 0),
    (0, 1),
    (0, 2),
    (0, 3),
    (1, 0),
    (1, 1),
    (1, 2),
    (1, 3),
];
const HS071_HESS: [(usize, usize); 10] = [
    (0, 0),
    (1, 0),
    (1, 1),
    (2, 0),
    (2, 1),
    (2, 2),
    (3, 0),
    (3, 1),
    (3, 2),
    (3, 3),
];

impl Nlp for Hs071 {
    fn num_variables(&self) -> usize {
        4
    }
    fn num_constraints(&self) -> usize {
        2
    }
    fn variable_bounds(&self, l: &mut [f64], u: &mut [f64]) {
        l.fill(1.0);
        u.fill(5.0);
    }
    fn constraint_bounds(&self, l: &mut [f64], u: &mut [f64]) {
        l[0] = 25.0;
        u[0] = f64::INFINITY;
        l[1] = 40.0;
        u[1] = 40.0;
    }
    fn initial_point(&self, x: &mut [f64]) {
        x.copy_from_slice(&[1.0, 5.0, 5.0, 1.0]);
    }
    fn objective(&mut self, x: &[f64]) -> Option<f64> {
        self.calls += 1;
        if self.panic_on_objective_call == Some(self.calls) {
            panic!("deliberate panic in objective");
        }
        Some(x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2])
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> bool {
        g[0] = x[0] * x[3] + x[3] * (x[0] + x[1] + x[2]);
        g[1] = x[0] * x[3];
        g[2] = x[0] * x[3] + 1.0;
        g[3] = x[0] * (x[0] + x[1] + x[2]);
        true
    }
    fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> bool {
        g[0] = x[0] * x[1] * x[2] * x[3];
        g[1] = x.iter().map(|v| v * v).sum();
        true
    }
    fn jacobian_structure(&self) -> &[(usize, usize)] {
        &HS071_JAC
    }
    fn jacobian_values(&mut self, x: &[f64], v: &mut [f64]) -> bool {
        v[0] = x[1] * x[2] * x[3];
        v[1] = x[0] * x[2] * x[3];
        v[2] = x[0] * x[1] * x[3];
        v[3] = x[0] * x[1] * x[2];
        for i in 0..4 {
            v[4 + i] = 2.0 * x[i];
        }
        true
    }
    fn hessian_structure(&self) -> &[(usize, usize)] {
        &HS071_HESS
    }
    fn hessian_values(&mut self, x: &[f64], s: f64, l: &[f64], v: &mut [f64]) -> bool {
        if self.panic_in_hessian {
            panic!("deliberate panic in hessian");
        }
        v[0] = s * 2.0 * x[3] + l[1] * 2.0;
        v[1] = s * x[3] + l[0] * x[2] * x[3];
        v[2] = l[1] * 2.0;
        v[3] = s * x[3] + l[0] * x[1] * x[3];
        v[4] = l[0] * x[0] * x[3];
        v[5] = l[1] * 2.0;
        v[6] = s * (2.0 * x[0] + x[1] + x[2]) + l[0] * x[1] * x[2];
        v[7] = s * x[0] + l[0] * x[0] * x[2];
        v[8] = s * x[0] + l[0] * x[0] * x[1];
        v[9] = l[1] * 2.0;
        true
    }
    fn scaling(&self) -> Option<Scaling> {
        self.scaled.then(|| Scaling {
            objective: 0.1,
            variables: vec![1.0, 0.5, 0.5, 1.0],
            constraints: vec![0.01, 0.05],
        })
    }
}

const X_STAR: [f64; 4] = [1.0, 4.7429994, 3.8211503, 1.3794082];
const F_STAR: f64 = 17.0140173;

fn quiet() -> Options {
    Options::new().with("print_level", 0)
}

fn assert_hs071_optimum(sol: &colloc_ipopt::IpoptSolution) {
    assert!(sol.status.is_success(), "status {}", sol.status);
    assert!(
        (sol.objective - F_STAR).abs() < 1e-6,
        "f = {}",
        sol.objective
    );
    for (x, xs) in sol.x.iter().zip(X_STAR) {
        assert!((x - xs).abs() < 1e-6, "x = {:?}", sol.x);
    }
    assert!(sol.iterations > 0);
    assert!(!sol.history.is_empty());
    assert_eq!(sol.history.last().unwrap().iter, sol.iterations);
    assert!(sol.final_inf_pr < 1e-6 && sol.final_inf_du < 1e-6);
    assert!(sol.finalized);
    assert_eq!(sol.g.len(), 2);
    assert!((sol.g[1] - 40.0).abs() < 1e-6 && sol.g[0] >= 25.0 - 1e-6);
    assert_eq!(sol.lambda.len(), 2);
    assert_eq!(sol.z_lower.len(), 4);
    assert!(
        sol.z_lower[0] > 1.0,
        "x0 sits on its lower bound: {:?}",
        sol.z_lower
    );
}

#[test]
fn hs071_exact_hessian() {
    let sol = solve(&mut Hs071::default(), &quiet().with("tol", 1e-9)).unwrap();
    assert_hs071_optimum(&sol);
    assert_eq!(sol.status, SolveStatus::SolveSucceeded);
    assert_eq!(sol.status.name(), "Solve_Succeeded");
    let t = sol.eval_times;
    assert!(t.objective_calls > 0 && t.gradient_calls > 0 && t.constraints_calls > 0);
    assert!(t.jacobian_calls > 0 && t.hessian_calls > 0);
    assert!(t.total_s() > 0.0 && t.total_s() <= sol.solve_time_s);
    assert!(sol.history.windows(2).all(|w| w[0].time_s <= w[1].time_s));
    assert!(sol.callback_panic.is_none());
}

#[test]
fn hs071_limited_memory() {
    let opts = quiet()
        .with("tol", 1e-9)
        .with("hessian_approximation", "limited-memory");
    let sol = solve(&mut Hs071::default(), &opts).unwrap();
    assert_hs071_optimum(&sol);
    assert_eq!(sol.eval_times.hessian_calls, 0);
}

#[test]
fn hs071_user_scaling() {
    let sol = solve(
        &mut Hs071 {
            scaled: true,
            ..Default::default()
        },
        &quiet().with("tol", 1e-9),
    )
    .unwrap();
    assert_hs071_optimum(&sol);
}

#[test]
fn rejected_options_name_the_option() {
    for (name, value) in [
        ("tol", OptionValue::Num(-1.0)),
        ("no_such_option", OptionValue::Num(1.0)),
        ("max_iter", OptionValue::Num(10.0)), // integer option given as a float
        ("mu_strategy", OptionValue::Str("sideways".into())),
    ] {
        let err = solve(&mut Hs071::default(), &quiet().with(name, value.clone())).unwrap_err();
        assert!(
            matches!(&err, IpoptError::RejectedOption { name: n, value: v, fault }
                if n == name && *v == value && Some(*fault) == err.option_fault()),
            "{err:?}"
        );
        assert!(err.to_string().contains(name), "{err}");
    }
}

#[test]
fn number_typing_helper() {
    assert_eq!(
        OptionValue::from_number("max_iter", 100.0),
        OptionValue::Int(100)
    );
    assert_eq!(
        OptionValue::from_number("print_level", 0.0),
        OptionValue::Int(0)
    );
    assert_eq!(OptionValue::from_number("tol", 1.0), OptionValue::Num(1.0));
    assert_eq!(
        OptionValue::from_number("max_iter", 2.5),
        OptionValue::Num(2.5)
    );
    let mut o = Options::new();
    o.set_number("max_iter", 50.0)
        .set_number("acceptable_tol", 1e-4);
    let sol = solve(&mut Hs071::default(), &o.with("print_level", 0)).unwrap();
    assert!(sol.status.is_success());
    // User values replace defaults in place.
    let eff = Options::new().with("tol", 1e-3).effective();
    assert_eq!(eff.get("tol"), Some(&OptionValue::Num(1e-3)));
    assert_eq!(eff.iter().filter(|(n, _)| *n == "tol").count(), 1);
}

#[test]
fn other_linear_solvers_rejected_before_ipopt() {
    for s in ["ma27", "ma57", "ma97", "pardiso"] {
        let mut nlp = Hs071::default();
        let err = solve(&mut nlp, &quiet().with("linear_solver", s)).unwrap_err();
        assert_eq!(
            err,
            IpoptError::Unsupported(Unsupported::LinearSolver(s.into()))
        );
        assert!(err.to_string().contains("only mumps"));
        assert_eq!(nlp.calls, 0, "Ipopt must not have run");
    }
    let sol = solve(
        &mut Hs071::default(),
        &quiet().with("linear_solver", "mumps"),
    )
    .unwrap();
    assert!(sol.status.is_success());
}

#[test]
fn panicking_callback_gives_failed_status() {
    // Panic on the first call (the start point), mid-solve, and in the Hessian.
    for nlp in [
        Hs071 {
            panic_on_objective_call: Some(1),
            ..Default::default()
        },
        Hs071 {
            panic_on_objective_call: Some(5),
            ..Default::default()
        },
        Hs071 {
            panic_in_hessian: true,
            ..Default::default()
        },
    ] {
        let mut nlp = nlp;
        let sol = solve(&mut nlp, &quiet()).unwrap();
        assert!(!sol.status.is_success(), "status {}", sol.status);
        let msg = sol.callback_panic.as_deref().unwrap_or("");
        assert!(msg.contains("deliberate panic"), "{msg:?}");
        assert_eq!(sol.x.len(), 4);
        eprintln!(
            "panic case: status {} ({}), finalized {}",
            sol.status,
            sol.status.code(),
            sol.finalized
        );
    }
    // Ipopt is still usable afterwards.
    assert!(solve(&mut Hs071::default(), &quiet())
        .unwrap()
        .status
        .is_success());
}

#[test]
fn two_threads_at_once() {
    let handles: Vec<_> = (0..2)
        .map(|_| {
            std::thread::spawn(|| {
                (0..5)
                    .map(|_| solve(&mut Hs071::default(), &quiet().with("tol", 1e-9)).unwrap())
                    .collect::<Vec<_>>()
            })
        })
        .collect();
    for h in handles {
        for sol in h.join().unwrap() {
            assert_hs071_optimum(&sol);
        }
    }
}

/// min x^2  s.t.  x^2 + 1 = 0 (never satisfiable).
struct Infeasible;
impl Nlp for Infeasible {
    fn num_variables(&self) -> usize {
        1
    }
    fn num_constraints(&self) -> usize {
        1
    }
    fn variable_bounds(&self, l: &mut [f64], u: &mut [f64]) {
        l[0] = f64::NEG_INFINITY;
        u[0] = 1e20;
    }
    fn constraint_bounds(&self, l: &mut [f64], u: &mut [f64]) {
        l[0] = 0.0;
        u[0] = 0.0;
    }
    fn initial_point(&self, x: &mut [f64]) {
        x[0] = 2.0;
    }
    fn objective(&mut self, x: &[f64]) -> Option<f64> {
        Some(x[0] * x[0])
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> bool {
        g[0] = 2.0 * x[0];
        true
    }
    fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> bool {
        g[0] = x[0] * x[0] + 1.0;
        true
    }
    fn jacobian_structure(&self) -> &[(usize, usize)] {
        &[(0, 0)]
    }
    fn jacobian_values(&mut self, x: &[f64], v: &mut [f64]) -> bool {
        v[0] = 2.0 * x[0];
        true
    }
    fn hessian_structure(&self) -> &[(usize, usize)] {
        &[(0, 0)]
    }
    fn hessian_values(&mut self, _x: &[f64], s: f64, l: &[f64], v: &mut [f64]) -> bool {
        v[0] = 2.0 * s + 2.0 * l[0];
        true
    }
}

#[test]
fn infeasible_problem_reports_ipopt_status() {
    let sol = solve(&mut Infeasible, &quiet()).unwrap();
    assert!(!sol.status.is_success());
    eprintln!(
        "infeasible: {} ({}) after {} iterations",
        sol.status,
        sol.status.code(),
        sol.iterations
    );
    assert_eq!(sol.status, SolveStatus::InfeasibleProblemDetected);
    assert_eq!(sol.status.name(), "Infeasible_Problem_Detected");
    assert_eq!(sol.x.len(), 1);
    assert!(sol.final_inf_pr > 0.5);
}

#[test]
fn max_iter_two() {
    let sol = solve(&mut Hs071::default(), &quiet().with("max_iter", 2)).unwrap();
    assert_eq!(sol.status, SolveStatus::MaximumIterationsExceeded);
    assert_eq!(sol.status.name(), "Maximum_Iterations_Exceeded");
    assert_eq!(sol.status.code(), -1);
    assert_eq!(sol.iterations, 2);
    assert_eq!(sol.history.len(), 3, "iterates 0, 1, 2");
    assert!(sol.finalized);
    assert_eq!(sol.x.len(), 4);
    assert!(
        sol.x != [1.0, 5.0, 5.0, 1.0],
        "x moved from the start point"
    );
    assert!(sol.x.iter().all(|v| (1.0..=5.0).contains(v)));
}

#[test]
fn observer_can_stop_the_solve() {
    let mut seen = Vec::new();
    let mut obs = |it: &colloc_nlp::Iterate| {
        seen.push(it.iter);
        it.iter < 3
    };
    let sol = solve_with_observer(&mut Hs071::default(), &quiet(), &mut obs).unwrap();
    assert_eq!(sol.status, SolveStatus::UserRequestedStop);
    assert_eq!(seen, vec![0, 1, 2, 3]);
    assert_eq!(sol.history.len(), 4);
    assert!(sol.callback_panic.is_none());
}

#[test]
fn bad_structure_is_an_error() {
    struct Bad(Hs071);
    impl Nlp for Bad {
        fn num_variables(&self) -> usize {
            4
        }
        fn num_constraints(&self) -> usize {
            2
        }
        fn variable_bounds(&self, l: &mut [f64], u: &mut [f64]) {
            self.0.variable_bounds(l, u)
        }
        fn constraint_bounds(&self, l: &mut [f64], u: &mut [f64]) {
            self.0.constraint_bounds(l, u)
        }
        fn initial_point(&self, x: &mut [f64]) {
            self.0.initial_point(x)
        }
        fn objective(&mut self, x: &[f64]) -> Option<f64> {
            self.0.objective(x)
        }
        fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> bool {
            self.0.gradient(x, g)
        }
        fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> bool {
            self.0.constraints(x, g)
        }
        fn jacobian_structure(&self) -> &[(usize, usize)] {
            &[(2, 0)]
        }
        fn jacobian_values(&mut self, _: &[f64], _: &mut [f64]) -> bool {
            true
        }
        fn hessian_structure(&self) -> &[(usize, usize)] {
            &[]
        }
        fn hessian_values(&mut self, _: &[f64], _: f64, _: &[f64], _: &mut [f64]) -> bool {
            true
        }
    }
    let err = solve(&mut Bad(Hs071::default()), &quiet()).unwrap_err();
    assert!(matches!(err, IpoptError::InvalidProblem(_)), "{err}");
}

// ---------------------------------------------------------------------------
// Warm start
// ---------------------------------------------------------------------------

#[test]
fn warm_start_from_own_solution_takes_few_iterations() {
    let cold = solve(&mut Hs071::default(), &quiet()).unwrap();
    assert!(cold.status.is_success());
    let start = Start::from_solution(&cold);
    assert!(start.has_multipliers());
    let mut nlp = Hs071::default();
    let warm = Solver::new(&quiet()).start(&start).solve(&mut nlp).unwrap();
    eprintln!(
        "HS071: cold {} iterations, warm {}",
        cold.iterations, warm.iterations
    );
    assert_hs071_optimum(&warm);
    // Measured: 2 warm (8 cold) with Start::warm_start_options.
    assert!(warm.iterations <= 3, "{} iterations", warm.iterations);
    assert!(warm.iterations < cold.iterations);
    for (a, b) in warm.lambda.iter().zip(&cold.lambda) {
        assert!(
            (a - b).abs() < 1e-5,
            "{:?} vs {:?}",
            warm.lambda,
            cold.lambda
        );
    }
    // The warm-start settings are there, and a caller's own setting wins.
    let eff = quiet().effective_with_start(Some(&start));
    assert_eq!(
        eff.get("warm_start_init_point"),
        Some(&OptionValue::Str("yes".into()))
    );
    assert_eq!(eff.get("mu_init"), Some(&OptionValue::Num(1e-6)));
    let mine = quiet()
        .with("mu_init", 0.1)
        .effective_with_start(Some(&start));
    assert_eq!(mine.get("mu_init"), Some(&OptionValue::Num(0.1)));
    assert_eq!(quiet().effective().get("warm_start_init_point"), None);
    // Without multipliers, Ipopt's ordinary initialisation (no warm start).
    let primal = Start::primal(cold.x.clone());
    assert_eq!(
        quiet()
            .effective_with_start(Some(&primal))
            .get("warm_start_init_point"),
        None
    );
    let p = Solver::new(&quiet())
        .start(&primal)
        .solve(&mut Hs071::default())
        .unwrap();
    assert_hs071_optimum(&p);
}

#[test]
fn a_start_that_does_not_fit_is_an_error() {
    let good = solve(&mut Hs071::default(), &quiet()).unwrap();
    let cases = [
        (
            Start::primal(vec![1.0; 3]),
            StartFault::WrongLength {
                part: StartPart::X,
                len: 3,
                expected: 4,
            },
        ),
        (
            Start::from_solution(&good).with_multipliers(vec![0.0; 4], vec![0.0; 4], vec![0.0]),
            StartFault::WrongLength {
                part: StartPart::Lambda,
                len: 1,
                expected: 2,
            },
        ),
        (
            Start {
                z_upper: Some(vec![0.0; 5]),
                ..Start::primal(good.x.clone())
            },
            StartFault::WrongLength {
                part: StartPart::ZUpper,
                len: 5,
                expected: 4,
            },
        ),
        (
            Start {
                z_lower: Some(vec![0.0, -1.0, 0.0, 0.0]),
                ..Start::primal(good.x.clone())
            },
            StartFault::NegativeMultiplier {
                part: StartPart::ZLower,
                index: 1,
                value: -1.0,
            },
        ),
    ];
    for (start, fault) in cases {
        let mut nlp = Hs071::default();
        let err = Solver::new(&quiet())
            .start(&start)
            .solve(&mut nlp)
            .unwrap_err();
        assert_eq!(err, IpoptError::InvalidStart(fault));
        assert_eq!(nlp.calls, 0, "Ipopt must not have run");
        eprintln!("{err}");
    }
    let mut x = good.x.clone();
    x[2] = f64::NAN;
    let err = Solver::new(&quiet())
        .start(&Start::primal(x))
        .solve(&mut Hs071::default())
        .unwrap_err();
    assert!(
        matches!(
            err,
            IpoptError::InvalidStart(StartFault::NotFinite {
                part: StartPart::X,
                index: 2,
                ..
            })
        ),
        "{err}"
    );
    assert_eq!(
        IpoptError::InvalidStart(StartFault::WrongLength {
            part: StartPart::X,
            len: 3,
            expected: 4
        })
        .to_string(),
        "invalid start for Ipopt: x has 3 entries, the NLP needs 4"
    );
}

// ---------------------------------------------------------------------------
// Stop on request
// ---------------------------------------------------------------------------

#[test]
fn stop_flag_stops_at_the_next_iteration_with_the_last_iterate() {
    let stop = AtomicBool::new(false);
    let mut seen = Vec::new();
    let mut obs = |it: &colloc_nlp::Iterate| {
        seen.push(it.iter);
        if it.iter == 2 {
            stop.store(true, Ordering::SeqCst);
        }
        true
    };
    let mut nlp = Hs071::default();
    let sol = Solver::new(&quiet())
        .observer(&mut obs)
        .stop_flag(&stop)
        .solve(&mut nlp)
        .unwrap();
    assert_eq!(sol.status, SolveStatus::UserRequestedStop);
    assert_eq!(seen, vec![0, 1, 2]);
    assert_eq!(sol.iterations, 2);
    assert!(sol.callback_panic.is_none());
    assert!(sol.finalized, "Ipopt hands back the iterate it stopped at");
    assert_eq!(sol.x.len(), 4);
    assert_eq!(
        (sol.z_lower.len(), sol.z_upper.len(), sol.lambda.len()),
        (4, 4, 2)
    );
    for v in sol
        .x
        .iter()
        .chain(&sol.z_lower)
        .chain(&sol.z_upper)
        .chain(&sol.lambda)
    {
        assert!(v.is_finite(), "{sol:?}");
    }
    // The last iterate: the one Ipopt reported at iteration 2, which is where
    // a run with max_iter 2 ends too.
    let f = nlp.objective(&sol.x).unwrap();
    assert!(
        (f - sol.objective).abs() < 1e-12,
        "{f} vs {}",
        sol.objective
    );
    assert!((sol.history.last().unwrap().objective - sol.objective).abs() < 1e-12);
    let two = solve(&mut Hs071::default(), &quiet().with("max_iter", 2)).unwrap();
    assert_eq!(two.iterations, 2);
    for (a, b) in [
        (&sol.x, &two.x),
        (&sol.z_lower, &two.z_lower),
        (&sol.z_upper, &two.z_upper),
        (&sol.lambda, &two.lambda),
    ] {
        for (u, v) in a.iter().zip(b) {
            assert!((u - v).abs() <= 1e-12 * (1.0 + v.abs()), "{a:?} vs {b:?}");
        }
    }
    assert!((sol.objective - F_STAR).abs() > 1e-3, "not yet converged");
}

#[test]
fn stop_flag_set_before_the_solve_stops_at_iteration_zero() {
    let stop = AtomicBool::new(true);
    let sol = Solver::new(&quiet())
        .stop_flag(&stop)
        .solve(&mut Hs071::default())
        .unwrap();
    assert_eq!(sol.status, SolveStatus::UserRequestedStop);
    assert_eq!(sol.history.len(), 1);
    assert_eq!(sol.iterations, 0);
    assert!(sol.x.iter().all(|v| v.is_finite()));
    // An unset flag changes nothing.
    let go = AtomicBool::new(false);
    let sol = Solver::new(&quiet())
        .stop_flag(&go)
        .solve(&mut Hs071::default())
        .unwrap();
    assert_hs071_optimum(&sol);
}

// ---------------------------------------------------------------------------
// Option checking
// ---------------------------------------------------------------------------

fn option_error(opts: &Options) -> IpoptError {
    let mut nlp = Hs071::default();
    let err = solve(&mut nlp, opts).unwrap_err();
    assert_eq!(nlp.calls, 0, "Ipopt must not have run");
    // (Compared as text: NaN values are not equal to themselves.)
    let checked = opts.check().expect_err("check() refuses too");
    assert_eq!(
        checked.to_string(),
        err.to_string(),
        "check() agrees with solve"
    );
    eprintln!("{err}");
    err
}

#[test]
fn unknown_option_name_is_a_name_fault() {
    let err = option_error(&quiet().with("max_iters", 10));
    let fault = err.option_fault().unwrap();
    assert_eq!(
        fault,
        OptionFault::UnknownName {
            suggestion: Some("max_iter")
        }
    );
    assert!(fault.is_name_fault());
    let msg = err.to_string();
    assert!(
        msg.contains("max_iters") && msg.contains("wrong name"),
        "{msg}"
    );
    assert!(msg.contains("did you mean max_iter?"), "{msg}");
}

#[test]
fn wrong_option_type_is_a_value_fault() {
    let err = option_error(&quiet().with("tol", "small"));
    let fault = err.option_fault().unwrap();
    assert!(
        matches!(
            fault,
            OptionFault::WrongType {
                given: ValueType::String,
                ..
            }
        ),
        "{fault:?}"
    );
    assert!(!fault.is_name_fault());
    let msg = err.to_string();
    assert!(
        msg.contains("tol") && msg.contains("\"small\"") && msg.contains("wrong value type"),
        "{msg}"
    );
    assert!(msg.contains("expected a finite real number > 0"), "{msg}");
    let err = option_error(&quiet().with("max_iter", 2.5));
    assert!(matches!(
        err.option_fault(),
        Some(OptionFault::WrongType {
            given: ValueType::Number,
            ..
        })
    ));
}

#[test]
fn out_of_range_and_non_finite_values_are_refused() {
    for (name, value, want) in [
        ("tol", OptionValue::Num(-1.0), "out of range"),
        ("tol", OptionValue::Num(f64::NAN), "not finite"),
        ("tol", OptionValue::Num(f64::INFINITY), "not finite"),
        ("acceptable_tol", OptionValue::Num(0.0), "out of range"),
        ("print_level", OptionValue::Int(99), "out of range"),
        ("max_iter", OptionValue::Int(-1), "out of range"),
        (
            "mu_strategy",
            OptionValue::Str("sideways".into()),
            "not a valid setting",
        ),
    ] {
        let err = option_error(&quiet().with(name, value.clone()));
        assert!(matches!(&err, IpoptError::RejectedOption { name: n, .. } if n == name));
        let fault = err.option_fault().unwrap();
        assert!(!fault.is_name_fault());
        let msg = err.to_string();
        assert!(msg.contains(name) && msg.contains(want), "{msg}");
    }
    let msg = option_error(&quiet().with("print_level", 99)).to_string();
    assert!(
        msg.contains("= 99") && msg.contains("an integer with 0 <= value <= 12"),
        "{msg}"
    );
    let msg = option_error(&quiet().with("mu_strategy", "sideways")).to_string();
    assert!(msg.contains("one of: monotone, adaptive"), "{msg}");
    // Within range, of the right type, any case for a setting: accepted.
    let ok = quiet()
        .with("tol", 1e-7)
        .with("print_level", 0)
        .with("mu_strategy", "ADAPTIVE")
        .with("resto.tol", 1e-3);
    assert_eq!(ok.check(), Ok(()));
    assert!(solve(&mut Hs071::default(), &ok)
        .unwrap()
        .status
        .is_success());
}

/// A fresh, empty directory under the system's temporary directory.
fn scratch_dir(tag: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("colloc-ipopt-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn file_options_are_refused_without_an_output_dir() {
    let dir = scratch_dir("refused");
    let keep = dir.join("keep.json");
    std::fs::write(&keep, "{\"precious\": true}").unwrap();
    let target = keep.to_str().unwrap();
    let err = option_error(&quiet().with("output_file", target));
    assert_eq!(
        err,
        IpoptError::FileOption {
            name: "output_file".into(),
            value: target.into(),
            fault: FileOptionFault::NoOutputDir,
        }
    );
    assert!(err.to_string().contains("output_file"), "{err}");
    // Allowed into a directory, but not as a path.
    for bad in [target, "../keep.json", "sub/ipopt.out", "."] {
        let err = option_error(&quiet().with("output_file", bad).allow_output_dir(&dir));
        assert!(
            matches!(
                err,
                IpoptError::FileOption {
                    fault: FileOptionFault::NotAPlainName,
                    ..
                }
            ),
            "{bad}: {err}"
        );
    }
    let err = option_error(
        &quiet()
            .with("output_file", "x.out")
            .allow_output_dir(dir.join("missing")),
    );
    assert!(matches!(
        err,
        IpoptError::FileOption {
            fault: FileOptionFault::OutputDirMissing { .. },
            ..
        }
    ));
    let err = option_error(&quiet().with("option_file_name", "ipopt.opt"));
    assert_eq!(
        err,
        IpoptError::FileOption {
            name: "option_file_name".into(),
            value: "ipopt.opt".into(),
            fault: FileOptionFault::OptionsFileRefused,
        }
    );
    let err = option_error(&quiet().with("output_file", 3));
    assert!(matches!(
        err.option_fault(),
        Some(OptionFault::WrongType { .. })
    ));
    assert_eq!(
        std::fs::read_to_string(&keep).unwrap(),
        "{\"precious\": true}"
    );
    // Empty names are Ipopt's "no file": always fine.
    let none = quiet().with("output_file", "").with("option_file_name", "");
    assert_eq!(none.check(), Ok(()));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn output_file_is_written_inside_the_allowed_dir() {
    let dir = scratch_dir("allowed");
    let opts = quiet()
        .with("output_file", "Ipopt.Log")
        .with("file_print_level", 5)
        .allow_output_dir(&dir);
    assert_eq!(opts.check(), Ok(()));
    let sol = solve(&mut Hs071::default(), &opts).unwrap();
    assert!(sol.status.is_success());
    let files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(files, vec!["Ipopt.Log".to_string()]);
    let log = std::fs::read_to_string(dir.join("Ipopt.Log")).unwrap();
    assert!(log.contains("EXIT: Optimal Solution Found"), "{log}");
    // A symbolic link in the directory is not followed.
    #[cfg(unix)]
    {
        let outside = dir.join("outside.txt");
        std::fs::write(&outside, "keep").unwrap();
        let sub = dir.join("sub");
        std::fs::create_dir(&sub).unwrap();
        std::os::unix::fs::symlink(&outside, sub.join("link.out")).unwrap();
        let err = option_error(
            &quiet()
                .with("output_file", "link.out")
                .allow_output_dir(&sub),
        );
        assert!(matches!(
            err,
            IpoptError::FileOption {
                fault: FileOptionFault::NotARegularFile { .. },
                ..
            }
        ));
        assert_eq!(std::fs::read_to_string(&outside).unwrap(), "keep");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn option_table_agrees_with_the_linked_ipopt() {
    // Every option's default, given explicitly, passes both the table's
    // check and Ipopt's own (which refuses by name and range when it
    // disagrees: the solve would then fail with RefusedByIpopt).
    use colloc_ipopt::{option_specs, OptionKind};
    let mut opts = quiet();
    for s in option_specs() {
        let skip = [
            // Output and files, set by the wrapper or the tests.
            "print_level",
            "output_file",
            "option_file_name",
            "print_options_documentation",
            "print_options_latex_mode",
            // Outside its own range in Ipopt 3.11.9 (default 0, range > 0).
            "neg_curv_test_tol",
            // Not built in: only MUMPS.
            "linear_solver",
        ];
        if skip.contains(&s.name) {
            continue;
        }
        match s.kind {
            OptionKind::Number { default, .. } => opts.set(s.name, default),
            OptionKind::Integer { default, .. } => opts.set(s.name, default),
            OptionKind::Choice { default, .. } => opts.set(s.name, default),
            OptionKind::AnyString { .. } => continue,
        };
    }
    assert!(opts.iter().count() > 250);
    assert_eq!(opts.check(), Ok(()));
    let sol = solve(&mut Hs071::default(), &opts).unwrap();
    assert!(sol.status.is_success(), "{}", sol.status);
}
