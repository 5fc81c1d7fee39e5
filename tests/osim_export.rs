//! `colloc export-osim` and the model.osim beside a solution, without
//! OpenSim (tests/opensim.rs runs OpenSim itself): the XML parses; bodies,
//! joints, prescribed pelvis functions and muscles carry the problem's
//! numbers exactly; muscle-tendon lengths computed from the XML's frames and
//! path points (an independent forward kinematics) equal colloc's; every
//! label of states.sto names a state of the model; names OpenSim cannot take
//! are refused with the problem file; the subcommand refuses bad targets.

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

    // Bodies: the pelvis (massless) and the moving segments, exactly.
    let bodies = objects(child(model, "BodySet"));
    let names: Vec<&str> = bodies.iter().map(|b| name(*b)).collect();
    assert_eq!(names, ["pelvis", "thigh", "shank", "foot"]);
    assert_eq!(nums(bodies[0], "mass"), vec![0.0]);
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

    // Muscles: Thelen2003Muscle, the problem's path points and lengths.
    let forces = objects(child(model, "ForceSet"));
    assert_eq!(forces.len(), p.ocp.model.muscles.len());
    for (f, m) in forces.iter().zip(&p.ocp.model.muscles) {
        assert!(f.has_tag_name("Thelen2003Muscle"));
        assert_eq!(name(*f), m.params.name);
        let mp = &m.params;
        for (tag, want) in [
            ("max_isometric_force", mp.max_isometric_force),
            ("optimal_fiber_length", mp.optimal_ce_length),
            ("tendon_slack_length", mp.tendon_slack_length),
            ("KshapeActive", mp.length_tension_width),
            ("Af", mp.hill_a),
            ("Flen", mp.yield_ratio),
            ("pennation_angle_at_optimal", 0.0),
        ] {
            assert_eq!(nums(*f, tag), vec![want], "{} {tag}", mp.name);
        }
        let strain = nums(*f, "FmaxTendonStrain")[0];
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
        // Thelen2003Muscle's states (tendon compliance and activation
        // dynamics on, as written).
        for v in ["activation", "fiber_length"] {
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
        stdout_and_stderr(&r).contains("9 Thelen2003Muscles, total mass 12.88 kg"),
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
