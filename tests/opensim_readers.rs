//! The OpenSim readers (`interop::opensim`) on the public files in
//! data/opensim/ (values read off the XML by hand) and on small malformed
//! files, one per error class, whose messages must name the element.

// The numbers are written as the files write them (17 digits, and the
// knee spline's rounded -pi/3).
#![allow(clippy::excessive_precision, clippy::approx_constant)]

use std::path::PathBuf;

use colloc::interop::opensim::osim::monomial_exponents;
use colloc::interop::opensim::{
    grf::parse_external_loads, parse_osim, parse_storage, read_external_loads, read_osim,
    read_storage, swing_windows, JointKind, MotionType, OsimError, OsimFunction, OsimPath,
    OsimPathPoint,
};

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("data/opensim")
        .join(name)
}

fn spline(f: &OsimFunction) -> (&[f64], &[f64]) {
    match f {
        OsimFunction::SimmSpline { x, y } => (x, y),
        other => panic!("not a SimmSpline: {other:?}"),
    }
}

fn multiplier(f: &OsimFunction) -> (f64, &OsimFunction) {
    match f {
        OsimFunction::Multiplier { scale, inner } => (*scale, inner),
        other => panic!("not a MultiplierFunction: {other:?}"),
    }
}

#[test]
fn subject01_bodies_joints_and_knee() {
    let m = read_osim(&data("subject01.osim")).unwrap();
    assert_eq!(m.name, "walk_subject01");
    assert_eq!(m.gravity, [0.0, -9.8066499999999994, 0.0]);
    assert!(m.credits.contains("CCBY 3.0"), "{}", m.credits);
    assert!(m.publications.starts_with("Delp, S.L."));
    assert_eq!(m.bodies.len(), 12);
    let femur = m.body("femur_r").unwrap();
    assert_eq!(femur.element, "/bodyset/femur_r");
    assert_eq!(femur.mass, 8.9840382307628808);
    assert_eq!(femur.mass_center, [0.0, -0.19503100000000001, 0.0]);
    assert_eq!(
        femur.inertia,
        [
            0.17022100000000001,
            0.044621000000000001,
            0.17950099999999999,
            0.0,
            0.0,
            0.0
        ]
    );

    // 5 pins, 4 welds, 3 custom joints.
    assert_eq!(m.joints.len(), 12);
    let count = |k: JointKind| m.joints.iter().filter(|j| j.kind == k).count();
    assert_eq!(count(JointKind::Pin), 5);
    assert_eq!(count(JointKind::Weld), 4);
    assert_eq!(count(JointKind::Custom), 3);

    let hip = m.joint_of_child("femur_r").unwrap();
    assert_eq!(hip.name, "hip_r");
    assert_eq!(hip.kind, JointKind::Pin);
    assert_eq!(hip.parent.body, "pelvis");
    assert_eq!(
        hip.parent.translation,
        [
            -0.072437799999999997,
            -0.067724699999999999,
            0.085552400000000001
        ]
    );
    assert_eq!(hip.child.body, "femur_r");
    assert_eq!(hip.child.translation, [0.0; 3]);
    let ankle = m.joint_of_child("talus_r").unwrap();
    assert_eq!(ankle.parent.body, "tibia_r");
    assert_eq!(ankle.parent.translation, [0.0, -0.42506500000000003, 0.0]);
    assert!(ankle.transform.is_none());
    let pelvis = m.joint_of_child("pelvis").unwrap();
    assert_eq!(pelvis.parent.body, "ground");
    assert_eq!(pelvis.coordinates[2].name, "pelvis_ty");
    assert_eq!(pelvis.coordinates[2].default_value, 1.0149999999999999);
    assert!(pelvis.coordinates[0].rotational && !pelvis.coordinates[1].rotational);
    assert_eq!(pelvis.coordinates[1].motion_type, MotionType::Translational);

    let (knee, c) = m.coordinate("knee_angle_r").unwrap();
    assert_eq!(knee.name, "knee_r");
    assert_eq!(knee.element, "/jointset/knee_r");
    assert_eq!(knee.kind, JointKind::Custom);
    assert_eq!(c.range, [-2.0943950999999998, 0.17453293]);
    assert_eq!(c.default_value, 0.0);
    assert!(!c.locked && !c.clamped && c.rotational);
    assert_eq!(c.motion_type, MotionType::Rotational);
    assert_eq!(
        (knee.parent.body.as_str(), knee.child.body.as_str()),
        ("femur_r", "tibia_r")
    );
    let axes = knee.transform.as_ref().unwrap();
    let names: Vec<&str> = axes.iter().map(|a| a.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "rotation1",
            "rotation2",
            "rotation3",
            "translation1",
            "translation2",
            "translation3"
        ]
    );
    assert_eq!(axes[0].coordinates, ["knee_angle_r"]);
    assert_eq!(axes[0].axis, [0.0, 0.0, 1.0]);
    assert_eq!(
        axes[0].function,
        OsimFunction::Linear {
            slope: 1.0,
            intercept: 0.0
        }
    );
    assert_eq!(axes[1].function, OsimFunction::Constant(0.0));
    assert!(axes[1].coordinates.is_empty());
    assert_eq!(axes[3].axis, [1.0, 0.0, 0.0]);
    let (scale, inner) = multiplier(&axes[3].function);
    assert_eq!(scale, 1.14724);
    let (x, y) = spline(inner);
    assert_eq!(
        x,
        [
            -2.0944, -1.74533, -1.39626, -1.0472, -0.698132, -0.349066, -0.174533, 0.197344,
            0.337395, 0.490178, 1.52146, 2.0944
        ]
    );
    assert_eq!(
        y,
        [
            -0.0032, 0.00179, 0.00411, 0.0041, 0.00212, -0.001, -0.0031, -0.005227, -0.005435,
            -0.005574, -0.005435, -0.00525
        ]
    );
    let (scale, inner) = multiplier(&axes[4].function);
    assert_eq!(scale, 1.14724);
    let (x, y) = spline(inner);
    assert_eq!(
        x,
        [-2.0944, -1.22173, -0.523599, -0.349066, -0.174533, 0.159149, 2.0944]
    );
    assert_eq!(
        y,
        [-0.4226, -0.4082, -0.399, -0.3976, -0.3966, -0.395264, -0.396]
    );
    // The compiled curve at a knot: scale * y.
    let v = axes[4].function.curve().unwrap().eval(-0.349066f64);
    assert!((v[0] - 1.14724 * -0.3976).abs() < 1e-15, "{v:?}");
    let (_, inner) = multiplier(&axes[5].function);
    assert_eq!(*inner, OsimFunction::Constant(0.0));
    assert!(m.coordinate("no_such").is_none());
    assert!(m.other_forces.is_empty() && m.coupler_constraints.is_empty());
}

#[test]
fn subject01_muscles() {
    let m = read_osim(&data("subject01.osim")).unwrap();
    // name, max isometric force, optimal fibre length, tendon slack length,
    // pennation, and the kinds of its path points (F fixed, C conditional,
    // M moving), read off the file.
    let table: [(&str, f64, f64, f64, f64, &str); 9] = [
        (
            "hamstrings",
            2700.0,
            0.12363108064316,
            0.36975901183183701,
            0.0,
            "FFF",
        ),
        (
            "bifemsh",
            804.0,
            0.19144488517712899,
            0.098488987172048806,
            0.40142572999999998,
            "FFF",
        ),
        (
            "glut_max",
            1944.0,
            0.159394708751813,
            0.13770835381959401,
            0.0,
            "FFFF",
        ),
        (
            "iliopsoas",
            2342.0,
            0.105172289885285,
            0.16827566381645701,
            0.13962633999999999,
            "FFCFF",
        ),
        (
            "rect_fem",
            1169.0,
            0.13046234788986899,
            0.354766033735608,
            0.087266460000000004,
            "FCM",
        ),
        (
            "vasti",
            5000.0,
            0.101374267400811,
            0.15847011915529099,
            0.052359879999999998,
            "FFCM",
        ),
        (
            "gastroc",
            2500.0,
            0.060085802237479398,
            0.39055771454361599,
            0.29670596999999999,
            "FCF",
        ),
        (
            "soleus",
            5137.0,
            0.05028880287293,
            0.25144401436465003,
            0.43633231,
            "FF",
        ),
        (
            "tib_ant",
            3000.0,
            0.097912627971379396,
            0.22280118405732299,
            0.087266460000000004,
            "FFF",
        ),
    ];
    assert_eq!(m.muscles.len(), 18);
    let mut seen = 0;
    for side in ["r", "l"] {
        for (name, fmax, lopt, lts, penn, kinds) in table {
            let full = format!("{name}_{side}");
            let mu = m
                .muscle(&full)
                .unwrap_or_else(|| panic!("no muscle {full}"));
            seen += 1;
            assert_eq!(mu.class, "Millard2012EquilibriumMuscle", "{full}");
            assert_eq!(mu.element, format!("/forceset/{full}"));
            assert_eq!(mu.max_isometric_force, fmax, "{full}");
            assert_eq!(mu.optimal_fiber_length, lopt, "{full}");
            assert_eq!(mu.tendon_slack_length, lts, "{full}");
            assert_eq!(mu.pennation_angle_at_optimal, penn, "{full}");
            assert_eq!(mu.max_contraction_velocity, 10.0, "{full}");
            assert_eq!(mu.activation_time_constant, Some(0.01), "{full}");
            assert_eq!(
                mu.deactivation_time_constant,
                Some(0.040000000000000001),
                "{full}"
            );
            assert!(mu.applies, "{full}");
            assert!(mu.defaulted.is_empty(), "{full}: {:?}", mu.defaulted);
            let OsimPath::Geometry {
                points,
                wrap_objects,
            } = &mu.path
            else {
                panic!("{full}: not a GeometryPath")
            };
            assert!(wrap_objects.is_empty(), "{full}");
            let got: String = points
                .iter()
                .map(|p| match p {
                    OsimPathPoint::Fixed { .. } => 'F',
                    OsimPathPoint::Conditional { .. } => 'C',
                    OsimPathPoint::Moving { .. } => 'M',
                })
                .collect();
            assert_eq!(got, kinds, "{full}");
        }
    }
    assert_eq!(seen, 18);

    let OsimPath::Geometry { points, .. } = &m.muscle("rect_fem_r").unwrap().path else {
        panic!()
    };
    assert_eq!(
        points[0],
        OsimPathPoint::Fixed {
            name: "rect_fem_r-P1".into(),
            body: "pelvis".into(),
            location: [
                -0.030224999999999998,
                -0.031864299999999998,
                0.099179100000000006
            ],
        }
    );
    assert_eq!(
        points[1],
        OsimPathPoint::Conditional {
            name: "rect_fem_r-P2".into(),
            body: "femur_r".into(),
            location: [
                0.038317799999999999,
                -0.46233800000000003,
                0.0021797600000000002
            ],
            coordinate: "knee_angle_r".into(),
            range: [-2.6179899999999998, -1.45997],
        }
    );
    let OsimPathPoint::Moving {
        name,
        body,
        x,
        y,
        z,
    } = &points[2]
    else {
        panic!("{:?}", points[2])
    };
    assert_eq!((name.as_str(), body.as_str()), ("rect_fem_r-P3", "tibia_r"));
    for a in [x, y, z] {
        assert_eq!(a.coordinate.as_deref(), Some("knee_angle_r"));
        assert_eq!(multiplier(&a.function).0, 0.98852300000000004);
    }
    let (xs, ys) = spline(multiplier(&x.function).1);
    assert_eq!(xs.len(), 17);
    assert_eq!((xs[0], xs[16]), (-2.0944, 2.0944));
    assert_eq!((ys[0], ys[10], ys[16]), (0.0155805, 0.0617576, 0.0573481));
    let (zs, zy) = spline(multiplier(&z.function).1);
    assert_eq!((zs, zy), (&[-2.0944, 0.1745][..], &[0.0014, 0.0014][..]));
    assert!(z.function.curve().unwrap().is_constant());
    assert!(!x.function.curve().unwrap().is_constant());
}

#[test]
fn leg6dof9musc_coupler_and_thelen_muscles() {
    let m = read_osim(&data("leg6dof9musc.osim")).unwrap();
    assert_eq!(m.coupler_constraints.len(), 1);
    let c = &m.coupler_constraints[0];
    assert_eq!(c.name, "pat_angle_r");
    assert_eq!(c.dependent, "knee_angle_pat_r");
    assert_eq!(c.independent, ["knee_angle_r"]);
    assert_eq!(
        c.function,
        OsimFunction::Linear {
            slope: 1.0,
            intercept: 0.0
        }
    );
    assert_eq!(c.scale_factor, 1.0);
    assert!(c.enforced);
    assert!(m.coordinate("knee_angle_pat_r").is_some());
    assert_eq!(m.muscles.len(), 9);
    assert!(m.muscles.iter().all(|mu| mu.class == "Thelen2003Muscle"));
    // Thelen's own tendon strain at the maximum isometric force.
    assert_eq!(
        m.muscle("bifemlh_r").unwrap().fmax_tendon_strain,
        Some(0.033000000000000002)
    );
    assert_eq!(
        m.joints
            .iter()
            .filter(|j| j.kind == JointKind::Custom)
            .count(),
        5
    );
    assert_eq!(
        m.joints
            .iter()
            .filter(|j| j.kind == JointKind::Weld)
            .count(),
        2
    );

    // The 3-D gait2354: 54 Thelen muscles, 12 custom joints, no errors.
    let g = read_osim(&data("gait2354_simbody.osim")).unwrap();
    assert_eq!(g.muscles.len(), 54);
    assert_eq!(g.joints.len(), 12);
    assert!(g.joints.iter().all(|j| j.kind == JointKind::Custom));
    let (_, hip_add) = g.coordinate("hip_adduction_r").unwrap();
    assert!(hip_add.rotational);
}

#[test]
fn ik_motion_and_grf_swing_windows() {
    let ik = read_storage(&data("subject01_walk_IK.mot")).unwrap();
    assert_eq!(ik.in_degrees, Some(true));
    assert_eq!(ik.columns.len(), 10);
    assert_eq!(ik.columns[0], "pelvis_tilt");
    assert_eq!(ik.columns[9], "lumbar_extension");
    assert_eq!(ik.time.len(), 151);
    assert_eq!(ik.time[1], 0.01666667);
    let knee = ik.column("knee_angle_r").unwrap();
    assert_eq!((knee[0], knee[1]), (-5.12860733, -6.95176330));
    assert_eq!(ik.column("hip_flexion_r").unwrap()[3], -28.55138332);
    assert!(ik.column("time").is_none() && ik.column("nope").is_none());

    let grf = read_storage(&data("subject01_walk_grf.mot")).unwrap();
    assert_eq!(grf.in_degrees, Some(true));
    assert_eq!(grf.time.len(), 1501);
    assert_eq!(grf.columns.len(), 18);
    assert_eq!(grf.column("ground_force_vy").unwrap()[0], 745.4661142);
    let loads = read_external_loads(&data("subject01_walk_grf.xml")).unwrap();
    assert_eq!(loads.len(), 2);
    let right = loads
        .iter()
        .find(|f| f.applied_to_body == "calcn_r")
        .unwrap();
    assert_eq!(right.name, "right");
    assert_eq!(right.force_identifier, "ground_force_v");
    assert_eq!(right.point_identifier, "ground_force_p");
    assert_eq!(right.torque_identifier, "ground_torque_");
    assert_eq!(right.force_expressed_in_body, "ground");
    assert_eq!(loads[1].force_identifier, "1_ground_force_v");

    let w = swing_windows(&grf, &format!("{}y", right.force_identifier), 20.0).unwrap();
    println!("right swing windows: {w:?}");
    assert_eq!(w.len(), 2, "{w:?}");
    let near = |a: f64, b: f64| (a - b).abs() < 0.003;
    assert!(near(w[0].0, 0.165) && near(w[0].1, 0.618), "{w:?}");
    assert!(near(w[1].0, 1.41) && near(w[1].1, 1.853), "{w:?}");
    // The crossings are interpolated: the force there is the threshold.
    let f = grf.column("ground_force_vy").unwrap();
    for &(s, e) in &w {
        for t in [s, e] {
            let i = grf.time.iter().position(|&ti| ti > t).unwrap();
            let (t0, t1) = (grf.time[i - 1], grf.time[i]);
            let v = f[i - 1] + (f[i] - f[i - 1]) * (t - t0) / (t1 - t0);
            assert!((v - 20.0).abs() < 1e-9, "{t}: {v}");
        }
    }
    let e = swing_windows(&grf, "ground_force_zz", 20.0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("no column ground_force_zz"), "{e}");
}

#[test]
fn swing_windows_only_complete_intervals() {
    let s = parse_storage(
        "x\nendheader\ntime\tf\n0 5\n1 30\n2 10\n3 10\n4 40\n5 0\n",
        "t.mot",
    )
    .unwrap();
    // Starts below (incomplete), one complete window 1..4, ends below.
    let w = swing_windows(&s, "f", 20.0).unwrap();
    assert_eq!(w.len(), 1);
    assert!(
        (w[0].0 - 1.5).abs() < 1e-15 && (w[0].1 - (3.0 + 1.0 / 3.0)).abs() < 1e-15,
        "{w:?}"
    );
    assert!(swing_windows(&s, "f", f64::NAN).is_err());
}

// ---- malformed files: each error names the element ----

/// A small valid model: ground, one body, a pin joint with offset frames,
/// one muscle with a fixed, a conditional and a moving point.
const BASE: &str = r#"<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000">
  <Model name="tiny">
    <Ground name="ground"/>
    <gravity>0 -9.81 0</gravity>
    <BodySet name="bodyset"><objects>
      <Body name="femur_r"><mass>8.5</mass><mass_center>0 -0.2 0</mass_center><inertia>0.1 0.02 0.1 0 0 0</inertia></Body>
      <Body name="tibia_r"><mass>3.5</mass><mass_center>0 -0.2 0</mass_center><inertia>0.05 0.005 0.05 0 0 0</inertia></Body>
    </objects></BodySet>
    <JointSet name="jointset"><objects>
      <PinJoint name="hip_r">
        <socket_parent_frame>ground_offset</socket_parent_frame>
        <socket_child_frame>femur_r_offset</socket_child_frame>
        <coordinates><Coordinate name="hip_flexion_r"><range>-2 2</range></Coordinate></coordinates>
        <frames>
          <PhysicalOffsetFrame name="ground_offset"><socket_parent>/ground</socket_parent><translation>0 1 0</translation><orientation>0 0 0</orientation></PhysicalOffsetFrame>
          <PhysicalOffsetFrame name="femur_r_offset"><socket_parent>/bodyset/femur_r</socket_parent><translation>0 0 0</translation><orientation>0 0 0</orientation></PhysicalOffsetFrame>
        </frames>
      </PinJoint>
      <CustomJoint name="knee_r">
        <socket_parent_frame>/bodyset/femur_r</socket_parent_frame>
        <socket_child_frame>/bodyset/tibia_r</socket_child_frame>
        <coordinates><Coordinate name="knee_angle_r"><range>-2 0.1</range></Coordinate></coordinates>
        <SpatialTransform>
          <TransformAxis name="rotation1"><coordinates>knee_angle_r</coordinates><axis>0 0 1</axis><LinearFunction name="function"><coefficients>1 0</coefficients></LinearFunction></TransformAxis>
          <TransformAxis name="rotation2"><coordinates></coordinates><axis>0 1 0</axis><Constant name="function"><value>0</value></Constant></TransformAxis>
          <TransformAxis name="rotation3"><coordinates></coordinates><axis>1 0 0</axis><Constant name="function"><value>0</value></Constant></TransformAxis>
          <TransformAxis name="translation1"><coordinates>knee_angle_r</coordinates><axis>1 0 0</axis><SimmSpline name="function"><x>-2 -1 0 0.1</x><y>0 0.01 0 0.002</y></SimmSpline></TransformAxis>
          <TransformAxis name="translation2"><coordinates></coordinates><axis>0 1 0</axis><Constant name="function"><value>-0.4</value></Constant></TransformAxis>
          <TransformAxis name="translation3"><coordinates></coordinates><axis>0 0 1</axis></TransformAxis>
        </SpatialTransform>
      </CustomJoint>
    </objects></JointSet>
    <ForceSet name="forceset"><objects>
      <Thelen2003Muscle name="vasti_r">
        <GeometryPath name="geometrypath"><PathPointSet><objects>
          <PathPoint name="vas_int_r-P1"><socket_parent_frame>/bodyset/femur_r</socket_parent_frame><location>0.03 -0.2 0.03</location></PathPoint>
          <ConditionalPathPoint name="vas_int_r-P3"><socket_parent_frame>/bodyset/femur_r</socket_parent_frame><location>0.04 -0.46 0.006</location><socket_coordinate>/jointset/knee_r/knee_angle_r</socket_coordinate><range>-2.6 -1.4</range></ConditionalPathPoint>
          <MovingPathPoint name="vas_int_r-P4"><socket_parent_frame>/bodyset/tibia_r</socket_parent_frame>
            <socket_x_coordinate>/jointset/knee_r/knee_angle_r</socket_x_coordinate>
            <socket_y_coordinate>/jointset/knee_r/knee_angle_r</socket_y_coordinate>
            <socket_z_coordinate>/jointset/knee_r/knee_angle_r</socket_z_coordinate>
            <x_location><SimmSpline><x>-2 0 0.1</x><y>0.01 0.02 0.03</y></SimmSpline></x_location>
            <y_location><Constant><value>0.02</value></Constant></y_location>
          </MovingPathPoint>
        </objects></PathPointSet></GeometryPath>
        <max_isometric_force>5000</max_isometric_force>
        <optimal_fiber_length>0.1</optimal_fiber_length>
      </Thelen2003Muscle>
      <CoordinateActuator name="hip_motor"/>
    </objects></ForceSet>
  </Model>
</OpenSimDocument>
"#;

fn bad(from: &str, to: &str) -> OsimError {
    assert!(BASE.contains(from), "the base model has no {from:?}");
    let text = BASE.replacen(from, to, 1);
    let e = parse_osim(&text, "bad.osim").expect_err("the malformed model was accepted");
    let shown = e.to_string();
    assert!(shown.starts_with("bad.osim: "), "{shown}");
    assert_eq!(shown, format!("{}: {}: {}", e.file, e.element, e.message));
    e
}

fn has(e: &OsimError, element: &str, words: &[&str]) {
    println!("{e}");
    assert_eq!(e.element, element, "{e}");
    for w in words {
        assert!(e.message.contains(w), "{e}: no {w:?}");
    }
}

#[test]
fn base_model_reads_with_defaults() {
    let m = parse_osim(BASE, "base.osim").unwrap();
    assert_eq!(m.gravity, [0.0, -9.81, 0.0]);
    let mu = m.muscle("vasti_r").unwrap();
    assert_eq!(mu.class, "Thelen2003Muscle");
    assert_eq!(mu.max_isometric_force, 5000.0);
    // Thelen2003Muscle's defaults.
    assert_eq!(mu.tendon_slack_length, 0.2);
    assert_eq!(mu.fmax_tendon_strain, Some(0.04));
    assert_eq!(mu.pennation_angle_at_optimal, 0.0);
    assert_eq!(mu.max_contraction_velocity, 10.0);
    assert_eq!(mu.activation_time_constant, Some(0.015));
    assert_eq!(mu.deactivation_time_constant, Some(0.050));
    assert!(mu.applies);
    assert_eq!(
        mu.defaulted,
        [
            "tendon_slack_length",
            "pennation_angle_at_optimal",
            "max_contraction_velocity",
            "activation_time_constant",
            "deactivation_time_constant",
            "FmaxTendonStrain",
            "appliesForce"
        ]
    );
    let OsimPath::Geometry { points, .. } = &mu.path else {
        panic!()
    };
    let OsimPathPoint::Moving { z, .. } = &points[2] else {
        panic!()
    };
    assert_eq!(z.function, OsimFunction::Constant(0.0)); // missing z_location
    assert!(m
        .defaulted
        .iter()
        .any(|d| d.ends_with("MovingPathPoint[vas_int_r-P4]/z_location")));
    assert!(m
        .defaulted
        .iter()
        .any(|d| d == "/jointset/knee_r/SpatialTransform/translation3/function"));
    assert!(m
        .defaulted
        .iter()
        .any(|d| d == "/jointset/hip_r/hip_flexion_r/default_value"));
    assert_eq!(
        m.other_forces,
        [("CoordinateActuator".to_string(), "hip_motor".to_string())]
    );
    let hip = m.joint_of_child("femur_r").unwrap();
    assert_eq!(hip.parent.body, "ground");
    assert_eq!(hip.parent.translation, [0.0, 1.0, 0.0]);
    let knee = m.joint_of_child("tibia_r").unwrap();
    assert_eq!(knee.parent.body, "femur_r"); // a body path, no offset frame
    assert_eq!(knee.coordinates[0].motion_type, MotionType::Rotational);
}

#[test]
fn opensim_double_colon_element_names_are_read() {
    // OpenSim writes <HuntCrossleyForce::ContactParametersSet>, not an XML
    // name; the reader takes it as OpenSim does.
    let text = BASE.replace(
        r#"<CoordinateActuator name="hip_motor"/>"#,
        r#"<HuntCrossleyForce name="foot_contact"><HuntCrossleyForce::ContactParametersSet name="contact_parameters"><objects><HuntCrossleyForce::ContactParameters><stiffness>1e8</stiffness></HuntCrossleyForce::ContactParameters></objects></HuntCrossleyForce::ContactParametersSet></HuntCrossleyForce>"#,
    );
    assert!(text.contains("::ContactParametersSet"));
    let m = parse_osim(&text, "contact.osim").unwrap();
    assert_eq!(
        m.other_forces,
        [("HuntCrossleyForce".to_string(), "foot_contact".to_string())]
    );
    // Line numbers are unchanged: an error after it still names its line.
    let e = parse_osim(
        &text.replace("<mass>3.5</mass>", "<mass>x</mass>"),
        "c.osim",
    )
    .unwrap_err();
    assert!(e.message.ends_with("(line 8)"), "{e}");
}

#[test]
fn malformed_xml_names_line_and_column() {
    let e = parse_osim(
        "<OpenSimDocument Version=\"40000\">\n<Model>\n</Modl>",
        "x.osim",
    )
    .unwrap_err();
    assert!(e.element.starts_with("line 3, column"), "{e}");
    assert!(e.message.contains("malformed XML"), "{e}");
}

#[test]
fn version_3_is_refused() {
    let e = bad("Version=\"40000\"", "Version=\"30000\"");
    has(&e, "/OpenSimDocument", &["3.x", "OpenSim 4", "save"]);
    let e = bad("Version=\"40000\"", "Version=\"four\"");
    has(&e, "/OpenSimDocument", &["not a version number"]);
}

#[test]
fn number_and_missing_element_errors() {
    let e = bad("<mass>8.5</mass>", "<mass>8,5</mass>");
    has(&e, "/bodyset/femur_r/mass", &["\"8,5\" is not a number"]);
    let e = bad("<mass>8.5</mass>", "<mass>NaN</mass>");
    has(&e, "/bodyset/femur_r/mass", &["not a finite number"]);
    let e = bad("<mass>8.5</mass>", "");
    has(&e, "/bodyset/femur_r", &["missing required element <mass>"]);
    let e = bad(
        "<mass_center>0 -0.2 0</mass_center>",
        "<mass_center>0 -0.2</mass_center>",
    );
    has(
        &e,
        "/bodyset/femur_r/mass_center",
        &["expected 3 numbers, found 2"],
    );
    let e = bad("<range>-2 0.1</range>", "<range>-2 x</range>");
    has(
        &e,
        "/jointset/knee_r/knee_angle_r/range",
        &["value 2", "\"x\""],
    );
    let e = bad(
        "<max_isometric_force>5000</max_isometric_force>",
        "<max_isometric_force>5e3N</max_isometric_force>",
    );
    has(
        &e,
        "/forceset/vasti_r/max_isometric_force",
        &["not a number"],
    );
    let e = bad("<range>-2.6 -1.4</range>", "<range>-2.6 -1.4 3</range>");
    has(
        &e,
        "/forceset/vasti_r/GeometryPath/PathPointSet/ConditionalPathPoint[vas_int_r-P3]/range",
        &["expected 2 numbers, found 3"],
    );
    let e = bad(
        "<socket_child_frame>femur_r_offset</socket_child_frame>",
        "",
    );
    has(&e, "/jointset/hip_r", &["<socket_child_frame>"]);
}

#[test]
fn unknown_classes_are_errors() {
    let e = bad(
        "<x_location><SimmSpline><x>-2 0 0.1</x><y>0.01 0.02 0.03</y></SimmSpline></x_location>",
        "<x_location><GCVSpline><x>-2 0 0.1</x><y>0.01 0.02 0.03</y></GCVSpline></x_location>",
    );
    has(
        &e,
        "/forceset/vasti_r/GeometryPath/PathPointSet/MovingPathPoint[vas_int_r-P4]/x_location/GCVSpline",
        &["GCVSpline is not read", "SimmSpline", "MultiplierFunction"],
    );
    let e = bad(
        "Thelen2003Muscle name=\"vasti_r\">",
        "RigidTendonMuscle name=\"vasti_r\">",
    )
    .to_string();
    // (the closing tag still says Thelen2003Muscle: malformed XML)
    assert!(e.contains("malformed XML"), "{e}");
    let text = BASE.replace("Thelen2003Muscle", "Schutte1993Muscle_Deprecated");
    let e = parse_osim(&text, "bad.osim").unwrap_err();
    has(
        &e,
        "/forceset/vasti_r",
        &["Schutte1993Muscle_Deprecated is not read"],
    );
    let text = BASE.replace("Thelen2003Muscle", "RigidTendonMuscle");
    let e = parse_osim(&text, "bad.osim").unwrap_err();
    has(
        &e,
        "/forceset/vasti_r",
        &[
            "RigidTendonMuscle is not read",
            "Thelen2003Muscle",
            "Millard2012EquilibriumMuscle",
            "DeGrooteFregly2016Muscle",
        ],
    );
    let text = BASE.replace("ConditionalPathPoint", "ViaPoint");
    let e = parse_osim(&text, "bad.osim").unwrap_err();
    has(
        &e,
        "/forceset/vasti_r/GeometryPath/PathPointSet/ViaPoint[vas_int_r-P3]",
        &["path point class ViaPoint is not read"],
    );
    let e = bad(
        "<LinearFunction name=\"function\"><coefficients>1 0</coefficients></LinearFunction>",
        "<StepFunction name=\"function\"/>",
    );
    has(
        &e,
        "/jointset/knee_r/SpatialTransform/rotation1/StepFunction",
        &["function class StepFunction is not read"],
    );
}

#[test]
fn bad_functions_are_errors() {
    let e = bad("<x>-2 -1 0 0.1</x>", "<x>-2 -1 -1 0.1</x>");
    has(
        &e,
        "/jointset/knee_r/SpatialTransform/translation1/SimmSpline",
        &["not strictly increasing"],
    );
    let e = bad("<x>-2 0 0.1</x>", "<x>-2 0</x>");
    has(
        &e,
        "/forceset/vasti_r/GeometryPath/PathPointSet/MovingPathPoint[vas_int_r-P4]/x_location/SimmSpline",
        &["x has 2 values and y 3"],
    );
    let e = bad(
        "<coefficients>1 0</coefficients>",
        "<coefficients>1 0 2</coefficients>",
    );
    has(
        &e,
        "/jointset/knee_r/SpatialTransform/rotation1/LinearFunction/coefficients",
        &["3 coefficients", "2 (slope, intercept)"],
    );
    let e = bad(
        "<socket_z_coordinate>/jointset/knee_r/knee_angle_r</socket_z_coordinate>",
        "",
    );
    has(
        &e,
        "/forceset/vasti_r/GeometryPath/PathPointSet/MovingPathPoint[vas_int_r-P4]",
        &["different coordinates"],
    );
}

#[test]
fn dangling_references_are_errors() {
    let e = bad(
        "<socket_parent_frame>/bodyset/tibia_r</socket_parent_frame>\n            <socket_x",
        "<socket_parent_frame>/bodyset/fibula_r</socket_parent_frame>\n            <socket_x",
    );
    assert_eq!(
        e.element, "/forceset/vasti_r/GeometryPath/PathPointSet/MovingPathPoint[vas_int_r-P4]",
        "{e}"
    );
    assert!(
        e.message.contains("body fibula_r is not in the BodySet"),
        "{e}"
    );
    let e = bad(
        "<socket_coordinate>/jointset/knee_r/knee_angle_r</socket_coordinate>",
        "<socket_coordinate>/jointset/knee_r/knee_flexion</socket_coordinate>",
    );
    assert_eq!(
        e.element, "/forceset/vasti_r/GeometryPath/PathPointSet/ConditionalPathPoint[vas_int_r-P3]",
        "{e}"
    );
    assert!(
        e.message
            .contains("coordinate knee_flexion is not a coordinate"),
        "{e}"
    );
    let e = bad(
        "<socket_parent>/ground</socket_parent>",
        "<socket_parent>/somewhere/else</socket_parent>",
    );
    has(
        &e,
        "/jointset/hip_r/frames/PhysicalOffsetFrame[ground_offset]/socket_parent",
        &["not ground or a body"],
    );
}

#[test]
fn function_based_path() {
    let text = BASE.replace(
        r#"<GeometryPath name="geometrypath"><PathPointSet><objects>"#,
        r#"<FunctionBasedPath name="path"><coordinate_paths>/jointset/hip_r/hip_flexion_r /jointset/knee_r/knee_angle_r</coordinate_paths>
        <length_function><MultivariatePolynomialFunction><coefficients>0.3 0.01 0.002 -0.02 0.001 0.004</coefficients><dimension>2</dimension><order>2</order></MultivariatePolynomialFunction></length_function></FunctionBasedPath>
        <GeometryPath name="unused"><PathPointSet><objects>"#,
    );
    let m = parse_osim(&text, "fbp.osim").unwrap();
    let OsimPath::FunctionBased {
        coordinates,
        order,
        coefficients,
        ..
    } = &m.muscles[0].path
    else {
        panic!("{:?}", m.muscles[0].path)
    };
    assert_eq!(coordinates, &["hip_flexion_r", "knee_angle_r"]);
    assert_eq!(*order, 2);
    assert_eq!(coefficients.len(), 6);
    // 1, K, K^2, H, HK, H^2 (H the first coordinate).
    assert_eq!(
        monomial_exponents(2, 2),
        [
            vec![0, 0],
            vec![0, 1],
            vec![0, 2],
            vec![1, 0],
            vec![1, 1],
            vec![2, 0]
        ]
    );
    let unread_of = |m: &colloc::interop::opensim::osim::OsimModel| match &m.muscles[0].path {
        OsimPath::FunctionBased { unread, .. } => unread.clone(),
        p => panic!("{p:?}"),
    };
    assert!(unread_of(&m).is_empty());
    // Its own moment-arm functions are noted as not read (colloc
    // differentiates the length); an empty list is nothing.
    let with_arms = text.replace(
        "</length_function>",
        "</length_function><moment_arm_functions><LinearFunction><coefficients>1 0</coefficients></LinearFunction></moment_arm_functions><lengthening_speed_function></lengthening_speed_function>",
    );
    assert_eq!(
        unread_of(&parse_osim(&with_arms, "fbp.osim").unwrap()),
        ["moment_arm_functions"]
    );
    let short = text.replace("0.001 0.004</coefficients>", "0.001</coefficients>");
    let e = parse_osim(&short, "fbp.osim").unwrap_err();
    has(
        &e,
        "/forceset/vasti_r/FunctionBasedPath/length_function/MultivariatePolynomialFunction/coefficients",
        &["5 coefficients", "need 6"],
    );
}

#[test]
fn storage_errors_name_line_and_column() {
    let good = "Coordinates\nversion=1\nnRows=2\nnColumns=3\ninDegrees=no\nendheader\ntime\tknee\thip\n0\t1\t2\n0.5\t3\t4\n";
    let s = parse_storage(good, "m.mot").unwrap();
    assert_eq!(s.in_degrees, Some(false));
    assert_eq!(s.columns, ["knee", "hip"]);
    assert_eq!(s.time, [0.0, 0.5]);
    assert_eq!(s.data, [vec![1.0, 3.0], vec![2.0, 4.0]]);
    assert_eq!(s.column("hip"), Some(&[2.0, 4.0][..]));
    let no_flag = parse_storage("endheader\ntime x\n0 1\n", "m.mot").unwrap();
    assert_eq!(no_flag.in_degrees, None);

    let err = |from: &str, to: &str| {
        assert!(good.contains(from), "{from:?}");
        let e = parse_storage(&good.replacen(from, to, 1), "m.mot").unwrap_err();
        assert!(e.to_string().starts_with("m.mot: "), "{e}");
        e
    };
    let e = err("0.5\t3\t4", "0.5\tx\t4");
    assert_eq!(e.element, "line 9, column knee", "{e}");
    assert!(e.message.contains("\"x\" is not a finite number"), "{e}");
    let e = err("0.5\t3\t4", "0.5\t3\tNaN");
    assert_eq!(e.element, "line 9, column hip", "{e}");
    let e = err("0.5\t3\t4", "0.5\t3\tinf");
    assert_eq!(e.element, "line 9, column hip", "{e}");
    let e = err("0.5\t3\t4", "0.5\t3");
    assert_eq!(e.element, "line 9", "{e}");
    assert!(
        e.message.contains("2 values") && e.message.contains("3 columns"),
        "{e}"
    );
    let e = err("0.5\t3\t4", "0\t3\t4");
    assert_eq!(e.element, "line 9, column time", "{e}");
    assert!(e.message.contains("not after"), "{e}");
    let e = err("time\tknee\thip", "time\tknee\tknee");
    assert_eq!(e.element, "line 7, column 3", "{e}");
    assert!(e.message.contains("column knee appears twice"), "{e}");
    let e = err("0\t1\t2\n0.5\t3\t4\n", "\n");
    assert_eq!(e.element, "line 7", "{e}");
    assert!(e.message.contains("no rows"), "{e}");
    let e = err("endheader\n", "");
    assert!(e.message.contains("no `endheader`"), "{e}");
    let e = err("inDegrees=no", "inDegrees=maybe");
    assert_eq!(e.element, "line 5", "{e}");
    let e = err("time\tknee", "t\tknee");
    assert_eq!(e.element, "line 7, column 1", "{e}");
    assert!(e.message.contains("expected time"), "{e}");
}

#[test]
fn external_loads_errors() {
    let text = std::fs::read_to_string(data("subject01_walk_grf.xml")).unwrap();
    let cut = text.replacen("<force_identifier>ground_force_v</force_identifier>", "", 1);
    let e = parse_external_loads(&cut, "g.xml").unwrap_err();
    assert_eq!(
        e.element, "/ExternalLoads/objects/ExternalForce[right]/force_identifier",
        "{e}"
    );
    assert!(
        e.message
            .contains("missing or empty required element <force_identifier>"),
        "{e}"
    );
    let e =
        parse_external_loads("<OpenSimDocument><Model/></OpenSimDocument>", "g.xml").unwrap_err();
    assert!(e.message.contains("no <ExternalLoads>"), "{e}");
    let e = parse_external_loads("<ExternalLoads><objects>", "g.xml").unwrap_err();
    assert!(e.message.contains("malformed XML"), "{e}");
}

#[test]
fn missing_file_is_an_error() {
    let e = read_osim(&data("no_such.osim")).unwrap_err();
    assert!(
        e.file.ends_with("no_such.osim") && e.message.contains("cannot read"),
        "{e}"
    );
    let e = read_storage(&data("no_such.mot")).unwrap_err();
    assert!(e.message.contains("cannot read"), "{e}");
}

/// Corrupted files give errors, never panics: 3000 deterministic mutations
/// of the small model and of a table (a span deleted, duplicated, or a byte
/// replaced by one of the characters that matter to the readers).
#[test]
fn corrupted_files_never_panic() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2121);
    let table = "Coordinates\nversion=1\ninDegrees=yes\nendheader\ntime\tknee\thip\n0\t1\t2\n0.5\t3\t4\n1\t5\t6\n";
    let loads = std::fs::read_to_string(data("subject01_walk_grf.xml")).unwrap();
    let junk = b"<>/\"= \t\n-.0e9xN:";
    let (mut errors, mut oks) = (0, 0);
    for k in 0..3000 {
        let base = match k % 3 {
            0 => BASE,
            1 => table,
            _ => loads.as_str(),
        };
        let mut b = base.as_bytes().to_vec();
        for _ in 0..rng.random_range(1..4) {
            let i = rng.random_range(0..b.len());
            let j = (i + rng.random_range(1..40)).min(b.len());
            match rng.random_range(0..3) {
                0 => {
                    b.drain(i..j);
                }
                1 => {
                    let span = b[i..j].to_vec();
                    b.splice(i..i, span);
                }
                _ => b[i] = junk[rng.random_range(0..junk.len())],
            }
            if b.is_empty() {
                b.push(b'<');
            }
        }
        let text = String::from_utf8_lossy(&b);
        let ok = match k % 3 {
            0 => parse_osim(&text, "m.osim").is_ok(),
            1 => parse_storage(&text, "m.mot").is_ok(),
            _ => parse_external_loads(&text, "g.xml").is_ok(),
        };
        if ok {
            oks += 1
        } else {
            errors += 1
        }
    }
    println!("{errors} errors, {oks} accepted");
    assert!(errors > 1000, "{errors} errors, {oks} accepted");
}
