//! `colloc export-osim` and the model.osim beside a solution, without
//! OpenSim (tests/opensim.rs runs OpenSim itself): the XML parses; bodies,
//! joints, prescribed pelvis functions and muscles carry the problem's
//! numbers exactly; muscle-tendon lengths computed from the XML's frames and
//! path points (an independent forward kinematics) equal colloc's; every
//! label of states.sto names a state of the model; names OpenSim cannot take
//! are refused with the problem file; the subcommand refuses bad targets.
//! The imported subject01 problem exports its prescribed pelvis, CustomJoint
//! knee, moving, conditional and lateral path points number for number.

mod common;

use std::collections::BTreeMap;

use colloc::interop::osim::{OsimModel, PELVIS_COORDINATES, PELVIS_JOINT};
use colloc::problem::Problem;
use common::cli::{colloc, stdout_and_stderr};
use rand::Rng;
use roxmltree::{Document, Node};

fn child<'a, 'i>(n: Node<'a, 'i>, tag: &str) -> Node<'a, 'i> {
    n.children()
        .find(|c| c.has_tag_name(tag))
        .unwrap_or_else(|| panic!("<{}> has no <{tag}>", n.tag_name().name()))
}

fn text<'a>(n: Node<'a, '_>, tag: &str) -> &'a str {
    child(n, tag).text().unwrap_or("")
}

fn nums(n: Node, tag: &str) -> Vec<f64> {
    text(n, tag)
        .split_whitespace()
        .map(|x| x.parse().unwrap_or_else(|_| panic!("<{tag}> `{x}`")))
        .collect()
}

fn objects<'a, 'i>(set: Node<'a, 'i>) -> Vec<Node<'a, 'i>> {
    child(set, "objects")
        .children()
        .filter(|c| c.is_element())
        .collect()
}

fn name<'a>(n: Node<'a, '_>) -> &'a str {
    n.attribute("name").unwrap_or("")
}

/// A rigid transform in the plane: rotation angle and translation.
#[derive(Clone, Copy)]
struct Frame {
    angle: f64,
    origin: [f64; 2],
}

impl Frame {
    fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.angle.sin_cos();
        [
            self.origin[0] + c * p[0] - s * p[1],
            self.origin[1] + s * p[0] + c * p[1],
        ]
    }
    fn then(&self, inner: Frame) -> Frame {
        Frame {
            angle: self.angle + inner.angle,
            origin: self.apply(inner.origin),
        }
    }
}

/// Ground frames of the bodies at joint angles q (pelvis tilt from the
/// Constant, pelvis position 0), from the XML alone: the PlanarJoint, then
/// each PinJoint's parent frame (a body or an offset frame in it) rotated by
/// its coordinate.
fn body_frames(model: Node, q: &[f64]) -> BTreeMap<String, Frame> {
    let joints = objects(child(model, "JointSet"));
    let mut frames = BTreeMap::new();
    frames.insert(
        "/ground".to_string(),
        Frame {
            angle: 0.0,
            origin: [0.0, 0.0],
        },
    );
    let planar = joints
        .iter()
        .find(|j| j.has_tag_name("PlanarJoint"))
        .expect("a PlanarJoint");
    let tilt_coord = objects_of(child(*planar, "coordinates"))[0];
    let tilt: f64 = text(
        child(child(tilt_coord, "prescribed_function"), "Constant"),
        "value",
    )
    .parse()
    .unwrap();
    frames.insert(
        text(*planar, "socket_child_frame").to_string(),
        Frame {
            angle: tilt,
            origin: [0.0, 0.0],
        },
    );
    let pins: Vec<_> = joints
        .iter()
        .filter(|j| j.has_tag_name("PinJoint"))
        .collect();
    assert_eq!(pins.len(), q.len());
    for (j, pin) in pins.iter().enumerate() {
        let parent = text(**pin, "socket_parent_frame");
        let parent_frame = if parent.starts_with("/bodyset/") {
            frames[parent]
        } else {
            let off = pin
                .descendants()
                .find(|d| d.has_tag_name("PhysicalOffsetFrame") && name(*d) == parent)
                .unwrap_or_else(|| panic!("offset frame {parent}"));
            let t = nums(off, "translation");
            let o = nums(off, "orientation");
            assert_eq!((t[2], o[0], o[1]), (0.0, 0.0, 0.0), "planar offset");
            frames[text(off, "socket_parent")].then(Frame {
                angle: o[2],
                origin: [t[0], t[1]],
            })
        };
        frames.insert(
            text(**pin, "socket_child_frame").to_string(),
            parent_frame.then(Frame {
                angle: q[j],
                origin: [0.0, 0.0],
            }),
        );
    }
    frames
}

fn objects_of<'a, 'i>(n: Node<'a, 'i>) -> Vec<Node<'a, 'i>> {
    n.children().filter(|c| c.is_element()).collect()
}

#[test]
fn the_exported_model_carries_the_problems_numbers() {
    let p = common::flagship();
    let xml = OsimModel::from_problem(&p).xml();
    let doc = Document::parse(&xml).expect("model.osim is XML");
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "OpenSimDocument");
    assert_eq!(root.attribute("Version"), Some("40600"));
    let model = child(root, "Model");
    assert_eq!(name(model), p.name);
    let l = &p.ocp.model.linkage;
    assert_eq!(nums(model, "gravity"), vec![0.0, -l.gravity, 0.0]);

    // Bodies: the pelvis (1 g, inertia 1e-5 kg m^2: a massless one makes
    // OpenSim's mass matrix singular) and the moving segments, exactly.
    let bodies = objects(child(model, "BodySet"));
    let names: Vec<&str> = bodies.iter().map(|b| name(*b)).collect();
    assert_eq!(names, ["pelvis", "thigh", "shank", "foot"]);
    assert_eq!(nums(bodies[0], "mass"), vec![1e-3]);
    assert_eq!(
        nums(bodies[0], "inertia"),
        vec![1e-5, 1e-5, 1e-5, 0.0, 0.0, 0.0]
    );
    for (i, seg) in l.segments.iter().enumerate() {
        let b = bodies[i + 1];
        assert_eq!(nums(b, "mass"), vec![seg.mass]);
        assert_eq!(nums(b, "mass_center"), vec![seg.com[0], seg.com[1], 0.0]);
        let inertia = nums(b, "inertia");
        assert_eq!(inertia[2], seg.inertia, "z moment of inertia");
        assert_eq!(&inertia[3..], [0.0; 3], "no products of inertia");
        // x and y: the z value, which keeps the triangle inequality.
        assert_eq!((inertia[0], inertia[1]), (seg.inertia, seg.inertia));
    }

    // The pelvis joint: three prescribed coordinates, the hip path (18).
    let joints = objects(child(model, "JointSet"));
    assert_eq!(name(joints[0]), PELVIS_JOINT);
    assert!(joints[0].has_tag_name("PlanarJoint"));
    let coords = objects_of(child(joints[0], "coordinates"));
    let cnames: Vec<&str> = coords.iter().map(|c| name(*c)).collect();
    assert_eq!(cnames, PELVIS_COORDINATES);
    for c in &coords {
        assert_eq!(text(*c, "prescribed"), "true");
    }
    let f = |i: usize| {
        child(coords[i], "prescribed_function")
            .first_element_child()
            .unwrap()
    };
    assert_eq!(nums(f(0), "value"), vec![l.pelvis_tilt]);
    assert_eq!(nums(f(1), "coefficients"), vec![l.hip.forward_speed, 0.0]);
    let sine = f(2);
    assert!(sine.has_tag_name("Sine"));
    let (amp, omega, phase, offset) = (
        nums(sine, "amplitude")[0],
        nums(sine, "omega")[0],
        nums(sine, "phase")[0],
        nums(sine, "offset")[0],
    );
    for t in p.grid_times() {
        // OpenSim's Sine: amplitude sin(omega t + phase) + offset.
        let y = amp * (omega * t + phase).sin() + offset;
        assert!((y - l.hip.height(t)).abs() <= 1e-16, "hip height at {t}");
    }
    // Pin joints named as the problem's, coordinates <joint>_angle.
    for (j, jn) in p.joint_names().iter().enumerate() {
        let pin = joints[j + 1];
        assert!(pin.has_tag_name("PinJoint"));
        assert_eq!(name(pin), jn);
        let c = objects_of(child(pin, "coordinates"));
        assert_eq!(c.len(), 1);
        assert_eq!(name(c[0]), format!("{jn}_angle"));
        assert_eq!(text(c[0], "clamped"), "false");
    }

    // Muscles: DeGrooteFregly2016Muscle, the problem's path points and lengths.
    let forces = objects(child(model, "ForceSet"));
    assert_eq!(forces.len(), p.ocp.model.muscles.len());
    for (f, m) in forces.iter().zip(&p.ocp.model.muscles) {
        assert!(f.has_tag_name("DeGrooteFregly2016Muscle"));
        assert_eq!(name(*f), m.params.name);
        let mp = &m.params;
        for (tag, want) in [
            ("max_isometric_force", mp.max_isometric_force),
            ("optimal_fiber_length", mp.optimal_ce_length),
            ("tendon_slack_length", mp.tendon_slack_length),
            ("pennation_angle_at_optimal", 0.0),
            ("activation_time_constant", 1.0 / mp.excitation_rate),
            ("deactivation_time_constant", 1.0 / mp.excitation_rate),
            ("fiber_damping", 0.0),
            (
                "passive_fiber_strain_at_one_norm_force",
                4.0 / (mp.parallel_exponent * mp.optimal_ce_length),
            ),
            ("min_control", 0.0),
            ("max_control", 1.0),
        ] {
            assert_eq!(nums(*f, tag), vec![want], "{} {tag}", mp.name);
        }
        for (tag, want) in [
            ("ignore_tendon_compliance", "false"),
            ("ignore_activation_dynamics", "false"),
            ("ignore_passive_fiber_force", "false"),
            ("tendon_compliance_dynamics_mode", "explicit"),
        ] {
            assert_eq!(text(*f, tag), want, "{} {tag}", mp.name);
        }
        let strain = nums(*f, "tendon_strain_at_one_norm_force")[0];
        assert!(
            (strain * mp.tendon_slack_length - mp.tendon_stretch_at_max_force).abs() < 1e-15,
            "{} tendon strain",
            mp.name
        );
        let vmax = nums(*f, "max_contraction_velocity")[0];
        assert!((vmax * mp.hill_a - mp.shortening_rate).abs() < 1e-14);
        let points = objects(child(child(*f, "GeometryPath"), "PathPointSet"));
        assert_eq!(points.len(), m.path.points.len());
        for (x, pt) in points.iter().zip(&m.path.points) {
            let seg = ["pelvis", "thigh", "shank", "foot"][pt.segment];
            assert_eq!(text(*x, "socket_parent_frame"), format!("/bodyset/{seg}"));
            assert_eq!(nums(*x, "location"), vec![pt.local[0], pt.local[1], 0.0]);
        }
    }
}

#[test]
fn lengths_from_the_xml_frames_equal_collocs() {
    let p = common::flagship();
    let model = &p.ocp.model;
    let xml = OsimModel::from_problem(&p).xml();
    let doc = Document::parse(&xml).unwrap();
    let m = child(doc.root_element(), "Model");
    let forces = objects(child(m, "ForceSet"));
    let mut rng = common::rng(13);
    let mut worst: f64 = 0.0;
    for _ in 0..200 {
        let q = [
            rng.random_range(-0.5..0.8),
            rng.random_range(-1.3..0.05),
            rng.random_range(-0.35..0.3),
        ];
        let frames = body_frames(m, &q);
        let kin = model.linkage.kinematics(&q);
        for (f, mu) in forces.iter().zip(&model.muscles) {
            let pts: Vec<[f64; 2]> = objects(child(child(*f, "GeometryPath"), "PathPointSet"))
                .iter()
                .map(|x| {
                    let loc = nums(*x, "location");
                    frames[text(*x, "socket_parent_frame")].apply([loc[0], loc[1]])
                })
                .collect();
            let len: f64 = pts
                .windows(2)
                .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
                .sum();
            worst = worst.max((len - mu.path.evaluate(&kin).length).abs());
        }
        // Joint centres too: the knee and ankle frames' origins.
        for (j, seg) in ["shank", "foot"].iter().enumerate() {
            let o = frames[&format!("/bodyset/{seg}")].origin;
            let c = kin.joint[j + 1];
            worst = worst.max((o[0] - c[0]).abs()).max((o[1] - c[1]).abs());
        }
    }
    assert!(
        worst < 1e-15,
        "largest length or joint-centre difference {worst:e} m"
    );
}

#[test]
fn every_states_label_names_a_state_of_the_model() {
    let p = common::flagship();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sim");
    let r = colloc(
        &[
            "simulate",
            common::flagship_path().to_str().unwrap(),
            "--stimulation",
            "0.05",
            "--out",
            out.to_str().unwrap(),
        ],
        &common::path(""),
    );
    assert!(r.status.success(), "{}", stdout_and_stderr(&r));
    let xml = std::fs::read_to_string(out.join("model.osim")).unwrap();
    assert_eq!(xml, OsimModel::from_problem(&p).xml());
    let doc = Document::parse(&xml).unwrap();
    let m = child(doc.root_element(), "Model");
    let mut states = Vec::new();
    for j in objects(child(m, "JointSet")) {
        for c in objects_of(child(j, "coordinates")) {
            for v in ["value", "speed"] {
                states.push(format!("/jointset/{}/{}/{v}", name(j), name(c)));
            }
        }
    }
    for f in objects(child(m, "ForceSet")) {
        // DeGrooteFregly2016Muscle's states (tendon compliance, explicit,
        // and activation dynamics on, as written).
        for v in ["activation", "normalized_tendon_force"] {
            states.push(format!("/forceset/{}/{v}", name(f)));
        }
    }
    let sto = std::fs::read_to_string(out.join("states.sto")).unwrap();
    let labels: Vec<&str> = sto
        .lines()
        .skip_while(|l| *l != "endheader")
        .nth(1)
        .unwrap()
        .split('\t')
        .collect();
    assert_eq!(labels[0], "time");
    // Every state, once, and nothing else (createFromStatesTable's default).
    let mut got: Vec<String> = labels[1..].iter().map(|s| s.to_string()).collect();
    got.sort();
    states.sort();
    assert_eq!(got, states);
    let controls = std::fs::read_to_string(out.join("controls.sto")).unwrap();
    let clabels: Vec<&str> = controls
        .lines()
        .skip_while(|l| *l != "endheader")
        .nth(1)
        .unwrap()
        .split('\t')
        .collect();
    let muscles: Vec<String> = objects(child(m, "ForceSet"))
        .iter()
        .map(|f| format!("/forceset/{}", name(*f)))
        .collect();
    assert_eq!(clabels[1..], muscles[..]);
}

#[test]
fn every_shipped_problem_exports_with_names_opensim_takes() {
    let mut n = 0;
    for e in std::fs::read_dir(common::path("problems")).unwrap() {
        let path = e.unwrap().path();
        if path.extension().and_then(|x| x.to_str()) != Some("json") {
            continue;
        }
        let p = Problem::load(&path).unwrap();
        let xml = OsimModel::from_problem(&p).xml();
        let doc = Document::parse(&xml).unwrap();
        let m = child(doc.root_element(), "Model");
        // OpenSim refuses these in any component's name.
        for node in doc.descendants().filter(|d| d.attribute("name").is_some()) {
            let nm = name(node);
            assert!(
                !nm.is_empty()
                    && !nm.chars().all(|c| c == '.')
                    && !nm.chars().any(|c| c.is_whitespace() || "/\\*+".contains(c)),
                "{}: name `{nm}`",
                path.display()
            );
        }
        assert!(text(m, "credits").contains(&p.name));
        n += 1;
    }
    assert!(n >= 3, "{n} problems");
    assert_eq!(colloc::interop::osim::model_name("a b/c"), "a_b_c");
    assert_eq!(colloc::interop::osim::model_name(".."), "model");
}

/// The flagship with one edit of its JSON.
fn flagship_with(edit: impl FnOnce(&mut serde_json::Value)) -> Result<Problem, String> {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(common::flagship_path()).unwrap()).unwrap();
    edit(&mut v);
    Problem::from_json(&v.to_string()).map_err(|e| e.to_string())
}

#[test]
fn names_the_model_cannot_take_are_refused() {
    let e = flagship_with(|v| {
        v["linkage"]["segments"][2]["name"] = "ground".into();
    })
    .unwrap_err();
    assert!(
        e.contains("linkage.segments[2].name") && e.contains("`ground`"),
        "{e}"
    );
    let e = flagship_with(|v| v["joints"][0]["name"] = "ground_pelvis".into()).unwrap_err();
    assert!(
        e.contains("joints[0].name") && e.contains("ground_pelvis"),
        "{e}"
    );
    let e = flagship_with(|v| v["muscles"][3]["name"] = "..".into()).unwrap_err();
    assert!(e.contains("muscles[3].name") && e.contains("`..`"), "{e}");
    // Still fine: a dot inside a name.
    flagship_with(|v| v["muscles"][3]["name"] = "gastroc.med".into()).unwrap();
}

#[test]
fn export_osim_writes_the_file_and_refuses_bad_targets() {
    let dir = tempfile::tempdir().unwrap();
    let problem = dir.path().join("p.json");
    std::fs::copy(common::flagship_path(), &problem).unwrap();
    let out = dir.path().join("m.osim");
    let run = |out: &std::path::Path| {
        colloc(
            &[
                "export-osim",
                problem.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
            dir.path(),
        )
    };
    let r = run(&out);
    assert!(r.status.success(), "{}", stdout_and_stderr(&r));
    assert!(
        stdout_and_stderr(&r).contains("9 DeGrooteFregly2016Muscles, total mass 12.881 kg"),
        "{}",
        stdout_and_stderr(&r)
    );
    assert_eq!(
        std::fs::read_to_string(&out).unwrap(),
        OsimModel::from_problem(&common::flagship()).xml()
    );
    // The problem file itself, a directory: refused, the problem untouched.
    let before = std::fs::read(&problem).unwrap();
    for bad in [problem.clone(), dir.path().to_path_buf()] {
        let r = run(&bad);
        assert_eq!(r.status.code(), Some(2), "{}", stdout_and_stderr(&r));
        assert!(stdout_and_stderr(&r).contains("error: "));
    }
    assert_eq!(std::fs::read(&problem).unwrap(), before);
    // A bad problem file: its error, exit 2, nothing written.
    std::fs::write(&problem, "{").unwrap();
    let fresh = dir.path().join("n.osim");
    let r = run(&fresh);
    assert_eq!(r.status.code(), Some(2));
    assert!(!fresh.exists());
}

/// The numbers of an OpenSim function element, as the curve definition
/// they must equal.
fn curve_def(f: Node) -> colloc::model::function::CurveDef {
    use colloc::model::function::CurveDef;
    match f.tag_name().name() {
        "Constant" => CurveDef::Constant(nums(f, "value")[0]),
        "LinearFunction" => {
            let c = nums(f, "coefficients");
            assert_eq!(c.len(), 2);
            CurveDef::Linear {
                slope: c[0],
                intercept: c[1],
            }
        }
        "PolynomialFunction" => CurveDef::Polynomial(nums(f, "coefficients")),
        "SimmSpline" => CurveDef::SimmSpline {
            x: nums(f, "x"),
            y: nums(f, "y"),
        },
        "NaturalCubicSpline" => CurveDef::NaturalCubicSpline {
            x: nums(f, "x"),
            y: nums(f, "y"),
        },
        "MultiplierFunction" => CurveDef::Multiplier {
            scale: nums(f, "scale")[0],
            inner: Box::new(curve_def(
                child(f, "function").first_element_child().unwrap(),
            )),
        },
        other => panic!("function class {other}"),
    }
}

const IMPORTED: &str = "problems/gait10dof18musc_subject01_right_swing.json";

#[test]
fn the_imported_problem_exports_its_pelvis_knee_and_points_exactly() {
    let p = Problem::load(&common::path(IMPORTED)).unwrap();
    let m = OsimModel::from_problem(&p);
    assert_eq!(m.unexported(), None);
    let xml = m.xml();
    let doc = Document::parse(&xml).expect("model.osim is XML");
    let model = child(doc.root_element(), "Model");
    for class in [
        "CustomJoint",
        "MovingPathPoint",
        "ConditionalPathPoint",
        "PolynomialFunction",
        "SimmSpline",
        "MultiplierFunction",
    ] {
        assert!(
            doc.descendants().any(|d| d.has_tag_name(class)),
            "no <{class}>"
        );
    }
    let l = &p.ocp.model.linkage;
    let motion = l.pelvis_motion.as_ref().expect("a prescribed pelvis");

    // The pelvis joint: the motion's own polynomials, moving the frame at
    // -hip_in_pelvis on the pelvis (whose origin is the hip centre).
    let joints = objects(child(model, "JointSet"));
    let planar = joints[0];
    assert!(planar.has_tag_name("PlanarJoint"));
    assert_eq!(text(planar, "socket_child_frame"), "pelvis_origin");
    let origin = planar
        .descendants()
        .find(|d| d.has_tag_name("PhysicalOffsetFrame") && name(*d) == "pelvis_origin")
        .expect("the pelvis_origin frame");
    assert_eq!(text(origin, "socket_parent"), "/bodyset/pelvis");
    let to = nums(origin, "translation");
    assert_eq!(
        to,
        vec![-motion.hip_in_pelvis[0], -motion.hip_in_pelvis[1], 0.0]
    );
    assert_eq!(nums(origin, "orientation"), vec![0.0; 3]);
    let coords = objects_of(child(planar, "coordinates"));
    let funcs: Vec<_> = coords
        .iter()
        .map(|c| {
            curve_def(
                child(*c, "prescribed_function")
                    .first_element_child()
                    .unwrap(),
            )
        })
        .collect();
    assert_eq!(funcs[0], *motion.tilt.definition());
    assert_eq!(funcs[1], *motion.origin_x.definition());
    assert_eq!(funcs[2], *motion.origin_y.definition());
    assert!(matches!(
        funcs[0],
        colloc::model::function::CurveDef::Polynomial(_)
    ));
    // The hip centre the XML places, origin(t) + R(tilt(t)) (-translation),
    // is colloc's prescribed hip; the coordinates' values are what
    // states.sto writes (OsimModel::pelvis_state).
    let curves: Vec<_> = funcs.iter().map(|d| d.curve().unwrap()).collect();
    for t in p.grid_times() {
        let [a, ox, oy] = [0, 1, 2].map(|k| curves[k].eval(t));
        let (s, c) = a[0].sin_cos();
        let hip = [
            ox[0] + c * -to[0] - s * -to[1],
            oy[0] + s * -to[0] + c * -to[1],
        ];
        let want = l.pelvis_at(t);
        assert!(
            (hip[0] - want.hip[0][0]).abs() <= 1e-15 && (hip[1] - want.hip[0][1]).abs() <= 1e-15,
            "hip at {t}: {hip:?} vs {:?}",
            want.hip[0]
        );
        assert_eq!(a[0], want.tilt[0]);
        let st = m.pelvis_state(t);
        assert_eq!(st, [(a[0], a[1]), (ox[0], ox[1]), (oy[0], oy[1])]);
    }

    // The knee: a CustomJoint whose translations are the problem's functions.
    let knee = joints[2];
    assert!(knee.has_tag_name("CustomJoint"));
    assert_eq!(name(knee), "knee_r");
    assert_eq!(text(knee, "socket_parent_frame"), "thigh_offset");
    let axes: Vec<_> = objects_of(child(knee, "SpatialTransform"));
    let axis_names: Vec<&str> = axes.iter().map(|a| name(*a)).collect();
    assert_eq!(
        axis_names,
        [
            "rotation1",
            "rotation2",
            "rotation3",
            "translation1",
            "translation2",
            "translation3"
        ]
    );
    let fun = |a: Node| curve_def(a.children().find(|c| name(*c) == "function").unwrap());
    use colloc::model::function::CurveDef;
    assert_eq!(text(axes[0], "coordinates"), "knee_r_angle");
    assert_eq!(nums(axes[0], "axis"), vec![0.0, 0.0, 1.0]);
    assert_eq!(
        fun(axes[0]),
        CurveDef::Linear {
            slope: 1.0,
            intercept: 0.0
        }
    );
    let [tx, ty] = l.joint_translation[1]
        .as_ref()
        .expect("the knee translates");
    assert_eq!(nums(axes[3], "axis"), vec![1.0, 0.0, 0.0]);
    assert_eq!(nums(axes[4], "axis"), vec![0.0, 1.0, 0.0]);
    assert_eq!(fun(axes[3]), *tx.definition());
    assert_eq!(fun(axes[4]), *ty.definition());
    for k in [1, 2, 5] {
        assert_eq!(text(axes[k], "coordinates"), "");
        assert_eq!(fun(axes[k]), CurveDef::Constant(0.0));
    }
    assert!(joints[1].has_tag_name("PinJoint") && joints[3].has_tag_name("PinJoint"));

    // Every path point: its class, frame, (x, y, lateral) or functions.
    let forces = objects(child(model, "ForceSet"));
    let (mut moving, mut conditional) = (0, 0);
    for (f, mu) in forces.iter().zip(&p.ocp.model.muscles) {
        let points = objects(child(child(*f, "GeometryPath"), "PathPointSet"));
        assert_eq!(points.len(), mu.path.points.len());
        for (x, pt) in points.iter().zip(&mu.path.points) {
            let seg = ["pelvis", "thigh", "shank", "foot"][pt.segment];
            assert_eq!(text(*x, "socket_parent_frame"), format!("/bodyset/{seg}"));
            if let Some(mv) = &pt.moving {
                moving += 1;
                assert!(x.has_tag_name("MovingPathPoint"));
                let c = format!("/jointset/{0}/{0}_angle", p.joint_names()[mv.joint]);
                for s in ["x", "y", "z"] {
                    assert_eq!(text(*x, &format!("socket_{s}_coordinate")), c);
                }
                let loc = |t: &str| curve_def(child(*x, t).first_element_child().unwrap());
                assert_eq!(loc("x_location"), *mv.x.definition());
                assert_eq!(loc("y_location"), *mv.y.definition());
                assert_eq!(loc("z_location"), CurveDef::Constant(pt.lateral));
                continue;
            }
            assert_eq!(
                nums(*x, "location"),
                vec![pt.local[0], pt.local[1], pt.lateral]
            );
            match &pt.active_when {
                Some(a) => {
                    conditional += 1;
                    assert!(x.has_tag_name("ConditionalPathPoint"));
                    assert_eq!(
                        text(*x, "socket_coordinate"),
                        format!("/jointset/{0}/{0}_angle", p.joint_names()[a.joint])
                    );
                    assert_eq!(nums(*x, "range"), a.range.to_vec());
                }
                None => assert!(x.has_tag_name("PathPoint")),
            }
        }
    }
    assert_eq!((moving, conditional), (2, 4));
}

#[test]
fn export_osim_writes_the_imported_model_and_refuses_a_moving_conditional_point() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m.osim");
    let problem = common::path(IMPORTED);
    let r = colloc(
        &[
            "export-osim",
            problem.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        dir.path(),
    );
    assert!(r.status.success(), "{}", stdout_and_stderr(&r));
    let p = Problem::load(&problem).unwrap();
    assert_eq!(
        std::fs::read_to_string(&out).unwrap(),
        OsimModel::from_problem(&p).xml()
    );
    // A point that both moves and is conditional: OpenSim has no such
    // point, so the export refuses it, exit 2, nothing written.
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&problem).unwrap()).unwrap();
    let rf = v["muscles"]
        .as_array_mut()
        .unwrap()
        .iter_mut()
        .find(|m| m["name"] == "rect_fem_r")
        .unwrap();
    rf["path"][2]["active_when"] = serde_json::json!({"joint": "knee_r", "range_rad": [-2.0, 0.5]});
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, v.to_string()).unwrap();
    let fresh = dir.path().join("n.osim");
    let r = colloc(
        &[
            "export-osim",
            bad.to_str().unwrap(),
            "--out",
            fresh.to_str().unwrap(),
        ],
        dir.path(),
    );
    assert_eq!(r.status.code(), Some(2), "{}", stdout_and_stderr(&r));
    assert!(
        stdout_and_stderr(&r).contains("rect_fem_r's path point 3 both moves and is conditional"),
        "{}",
        stdout_and_stderr(&r)
    );
    assert!(!fresh.exists());
}
