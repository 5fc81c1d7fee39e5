//! The XML of `model.osim`: the bodies, the joints (the pelvis prescribed,
//! pins or CustomJoints below it), the muscles and their paths, every
//! function from its definition and every number by [`num`].

use std::fmt::Write as _;

use super::*;
use crate::model::function::{Curve, CurveDef};
use crate::model::geometry::PathPoint;

impl OsimModel {
    /// The model as OpenSim 4.6 XML.
    pub fn xml(&self) -> String {
        let mut x = Xml::default();
        x.raw(r#"<?xml version="1.0" encoding="UTF-8" ?>"#);
        x.comment(&format!(
            "Exported by colloc {} from the problem `{}`: the planar pelvis-thigh-shank-foot \
             linkage, its prescribed hip motion and its muscles' paths, for geometry, playback, \
             inspection and forward integration. The pelvis has a mass of 1 g (its coordinates \
             are prescribed; a massless pelvis makes the mass matrix singular). The muscles are \
             {MUSCLE_CLASS}s with colloc's maximum isometric force, optimal fibre length, tendon \
             slack length, tendon strain at that force and fastest shortening; they do not \
             reproduce colloc's four-element muscle (calcium and active state, length-tension \
             and force-velocity curves, exponential tendon, parallel element and damper across \
             the whole muscle-tendon unit): their forces differ from colloc's. \
             The x and y moments of inertia are set equal to the z one, which is the problem's; \
             they enter no planar motion.",
            env!("CARGO_PKG_VERSION"),
            self.name
        ));
        x.open(&format!(r#"OpenSimDocument Version="{DOCUMENT_VERSION}""#));
        x.open(&format!(
            r#"Model name="{}""#,
            escape(&model_name(&self.name))
        ));
        x.leaf(
            "credits",
            &format!(
                "Exported by colloc {} from the problem `{}`",
                env!("CARGO_PKG_VERSION"),
                self.name
            ),
        );
        x.leaf(
            "publications",
            "Davy DT, Audu ML (1987) A dynamic optimization technique for predicting muscle \
             forces in the swing phase of gait. J Biomech 20(2):187-201",
        );
        x.leaf("length_units", "meters");
        x.leaf("force_units", "N");
        x.leaf("gravity", &vec3(0.0, -self.model.linkage.gravity));
        x.open(&format!(r#"Ground name="{GROUND}""#));
        x.close("Ground");
        self.bodies(&mut x);
        self.joints(&mut x);
        self.forces(&mut x);
        x.close("Model");
        x.close("OpenSimDocument");
        x.s
    }

    fn bodies(&self, x: &mut Xml) {
        x.open(r#"BodySet name="bodyset""#);
        x.open("objects");
        // The pelvis: prescribed, with the small mass and inertia that keep
        // OpenSim's mass matrix regular (PELVIS_MASS), a sphere at the hip.
        x.open(&format!(r#"Body name="{PELVIS}""#));
        sphere(x, &format!("{PELVIS}_hip"), 0.03);
        x.leaf("mass", &num(PELVIS_MASS));
        x.leaf("mass_center", &vec3(0.0, 0.0));
        let i = num(PELVIS_INERTIA);
        x.leaf("inertia", &format!("{i} {i} {i} 0 0 0"));
        x.close("Body");
        let segs = &self.model.linkage.segments;
        for (i, seg) in segs.iter().enumerate() {
            let name = &self.segment_names[i];
            x.open(&format!(r#"Body name="{}""#, escape(name)));
            sphere(x, &format!("{name}_joint"), 0.025);
            // A bone from the proximal joint to the distal one (the last
            // segment: to twice its centre of mass), for the visualizer.
            let end = if i + 1 < segs.len() {
                seg.distal_joint
            } else {
                [2.0 * seg.com[0], 2.0 * seg.com[1]]
            };
            let len = end[0].hypot(end[1]);
            if len > 0.0 {
                x.open("components");
                x.open(&format!(
                    r#"PhysicalOffsetFrame name="{}_bone""#,
                    escape(name)
                ));
                x.open("attached_geometry");
                x.open(&format!(
                    r#"Cylinder name="{}_bone_geometry""#,
                    escape(name)
                ));
                x.leaf("socket_frame", "..");
                x.leaf("radius", "0.012");
                x.leaf("half_height", &num(0.5 * len));
                x.close("Cylinder");
                x.close("attached_geometry");
                x.leaf("socket_parent", &format!("/bodyset/{name}"));
                x.leaf("translation", &vec3(0.5 * end[0], 0.5 * end[1]));
                // The cylinder's axis is its frame's y: turn y onto the bone.
                let phi = (-end[0]).atan2(end[1]);
                x.leaf("orientation", &format!("0 0 {}", num(phi)));
                x.close("PhysicalOffsetFrame");
                x.close("components");
            }
            x.leaf("mass", &num(seg.mass));
            x.leaf("mass_center", &vec3(seg.com[0], seg.com[1]));
            let i = num(seg.inertia);
            x.leaf("inertia", &format!("{i} {i} {i} 0 0 0"));
            x.close("Body");
        }
        x.close("objects");
        x.leaf_empty("groups");
        x.close("BodySet");
    }

    fn joints(&self, x: &mut Xml) {
        x.open(r#"JointSet name="jointset""#);
        x.open("objects");
        if let Some(m) = &self.model.linkage.pelvis_motion {
            self.prescribed_pelvis(x, m);
        } else {
            self.sine_pelvis(x);
        }
        for (j, joint) in self.model.joint_names.iter().enumerate() {
            self.joint(x, j, joint);
        }
        x.close("objects");
        x.leaf_empty("groups");
        x.close("JointSet");
    }

    /// Joint j: a PinJoint, or a CustomJoint when it translates with its
    /// angle; its one coordinate, and its parent's offset frame at the
    /// parent segment's distal joint.
    fn joint(&self, x: &mut Xml, j: usize, joint: &str) {
        let l = &self.model.linkage;
        let translation = l.joint_translation.get(j).and_then(|t| t.as_ref());
        let class = if translation.is_some() {
            "CustomJoint"
        } else {
            "PinJoint"
        };
        x.open(&format!(r#"{class} name="{}""#, escape(joint)));
        let parent = self.body_name(j).to_string();
        let child = self.body_name(j + 1);
        // Joint j sits at the parent's origin (the hip, at the pelvis
        // origin) or at the parent segment's distal joint.
        let offset = (j > 0).then(|| l.segments[j - 1].distal_joint);
        match offset {
            Some(_) => x.leaf("socket_parent_frame", &format!("{parent}_offset")),
            None => x.leaf("socket_parent_frame", &format!("/bodyset/{parent}")),
        }
        x.leaf("socket_child_frame", &format!("/bodyset/{child}"));
        self.joint_coordinate(x, j, joint);
        if let Some(d) = offset {
            x.open("frames");
            x.open(&format!(
                r#"PhysicalOffsetFrame name="{}_offset""#,
                escape(&parent)
            ));
            x.leaf("socket_parent", &format!("/bodyset/{parent}"));
            x.leaf("translation", &vec3(d[0], d[1]));
            x.leaf("orientation", "0 0 0");
            x.close("PhysicalOffsetFrame");
            x.close("frames");
        }
        if let Some([tx, ty]) = translation {
            spatial_transform(x, &coordinate_name(joint), tx, ty);
        }
        x.close(class);
    }

    /// Joint j's coordinate `<joint>_angle`, its range the clamping range
    /// of the joint's moving points or -pi..pi.
    fn joint_coordinate(&self, x: &mut Xml, j: usize, joint: &str) {
        x.open("coordinates");
        x.open(&format!(
            r#"Coordinate name="{}""#,
            escape(&coordinate_name(joint))
        ));
        x.leaf("default_value", "0");
        x.leaf("default_speed_value", "0");
        match self.coordinate_range(j).ok().flatten() {
            Some(r) => x.leaf("range", &format!("{} {}", num(r[0]), num(r[1]))),
            None => x.leaf("range", "-3.1415926535897931 3.1415926535897931"),
        }
        x.leaf("clamped", "false");
        x.leaf("locked", "false");
        x.close("Coordinate");
        x.close("coordinates");
    }

    /// The pelvis joint of the paper's hip path (18): the pelvis body's
    /// origin, the hip centre, moves on the sine at the constant tilt.
    fn sine_pelvis(&self, x: &mut Xml) {
        let l = &self.model.linkage;
        x.open(&format!(r#"PlanarJoint name="{PELVIS_JOINT}""#));
        x.leaf("socket_parent_frame", &format!("/{GROUND}"));
        x.leaf("socket_child_frame", &format!("/bodyset/{PELVIS}"));
        x.open("coordinates");
        let s0 = self.pelvis_state(0.0);
        let funcs = [
            format!("<Constant><value>{}</value></Constant>", num(l.pelvis_tilt)),
            format!(
                "<LinearFunction><coefficients>{} 0</coefficients></LinearFunction>",
                num(l.hip.forward_speed)
            ),
            format!(
                "<Sine><amplitude>{}</amplitude><omega>{}</omega><phase>{}</phase><offset>0</offset></Sine>",
                num(l.hip.amplitude),
                num(l.hip.omega()),
                num(l.hip.phase)
            ),
        ];
        let ranges = ["-1.5707963267948966 1.5707963267948966", "-5 5", "-1 1"];
        for (c, name) in PELVIS_COORDINATES.iter().enumerate() {
            x.open(&format!(r#"Coordinate name="{name}""#));
            x.leaf("default_value", &num(s0[c].0));
            x.leaf("default_speed_value", &num(s0[c].1));
            x.leaf("range", ranges[c]);
            x.leaf("clamped", "false");
            x.leaf("locked", "false");
            x.open("prescribed_function");
            x.raw(&funcs[c]);
            x.close("prescribed_function");
            x.leaf("prescribed", "true");
            x.close("Coordinate");
        }
        x.close("coordinates");
        x.close("PlanarJoint");
    }

    /// The pelvis joint of a prescribed `pelvis_motion`: the PlanarJoint's
    /// child is the frame [`PELVIS_ORIGIN`] on the pelvis body at
    /// -hip_in_pelvis (the OpenSim pelvis origin; the body's own origin
    /// stays the hip centre, so the pelvis path points are written as
    /// colloc has them), and its coordinates are the motion's functions of
    /// time, written as they are: the tilt turns the frame about z, and tx,
    /// ty place its origin in ground (the hip centre is then origin +
    /// R(tilt) hip_in_pelvis, as `PelvisMotion::at`).
    fn prescribed_pelvis(&self, x: &mut Xml, m: &crate::model::linkage::PelvisMotion) {
        x.open(&format!(r#"PlanarJoint name="{PELVIS_JOINT}""#));
        x.leaf("socket_parent_frame", &format!("/{GROUND}"));
        x.leaf("socket_child_frame", PELVIS_ORIGIN);
        x.open("coordinates");
        let s0 = self.pelvis_state(0.0);
        let funcs = [&m.tilt, &m.origin_x, &m.origin_y];
        let ranges = [
            "-3.1415926535897931 3.1415926535897931",
            "-100 100",
            "-100 100",
        ];
        for (c, name) in PELVIS_COORDINATES.iter().enumerate() {
            x.open(&format!(r#"Coordinate name="{name}""#));
            x.leaf("default_value", &num(s0[c].0));
            x.leaf("default_speed_value", &num(s0[c].1));
            x.leaf("range", ranges[c]);
            x.leaf("clamped", "false");
            x.leaf("locked", "false");
            x.open("prescribed_function");
            function(x, funcs[c].definition(), None);
            x.close("prescribed_function");
            x.leaf("prescribed", "true");
            x.close("Coordinate");
        }
        x.close("coordinates");
        x.open("frames");
        x.open(&format!(r#"PhysicalOffsetFrame name="{PELVIS_ORIGIN}""#));
        x.leaf("socket_parent", &format!("/bodyset/{PELVIS}"));
        let h = m.hip_in_pelvis;
        x.leaf("translation", &vec3(-h[0], -h[1]));
        x.leaf("orientation", "0 0 0");
        x.close("PhysicalOffsetFrame");
        x.close("frames");
        x.close("PlanarJoint");
    }

    fn forces(&self, x: &mut Xml) {
        x.open(r#"ForceSet name="forceset""#);
        x.open("objects");
        for m in &self.model.muscles {
            let name = &m.params.name;
            let d = DgfParams::from_colloc(&m.params);
            x.open(&format!(r#"{MUSCLE_CLASS} name="{}""#, escape(name)));
            x.leaf("min_control", "0");
            x.leaf("max_control", "1");
            x.open(r#"GeometryPath name="path""#);
            x.open("PathPointSet");
            x.open("objects");
            for (i, pt) in m.path.points.iter().enumerate() {
                self.path_point(x, &format!("{name}-P{}", i + 1), pt);
            }
            x.close("objects");
            x.leaf_empty("groups");
            x.close("PathPointSet");
            x.close("GeometryPath");
            for (k, v) in [
                ("max_isometric_force", d.max_isometric_force),
                ("optimal_fiber_length", d.optimal_fiber_length),
                ("tendon_slack_length", d.tendon_slack_length),
                ("pennation_angle_at_optimal", 0.0),
                ("max_contraction_velocity", d.max_contraction_velocity),
            ] {
                x.leaf(k, &num(v));
            }
            x.leaf("ignore_tendon_compliance", "false");
            x.leaf("ignore_activation_dynamics", "false");
            for (k, v) in [
                ("activation_time_constant", d.activation_time_constant),
                ("deactivation_time_constant", d.deactivation_time_constant),
                ("default_activation", DEFAULT_ACTIVATION),
                ("fiber_damping", 0.0),
                (
                    "passive_fiber_strain_at_one_norm_force",
                    d.passive_fiber_strain_at_one_norm_force.unwrap_or(0.6),
                ),
                (
                    "tendon_strain_at_one_norm_force",
                    d.tendon_strain_at_one_norm_force,
                ),
            ] {
                x.leaf(k, &num(v));
            }
            x.leaf(
                "ignore_passive_fiber_force",
                if d.passive_fiber_strain_at_one_norm_force.is_some() {
                    "false"
                } else {
                    "true"
                },
            );
            x.leaf("tendon_compliance_dynamics_mode", "explicit");
            x.close(MUSCLE_CLASS);
        }
        x.close("objects");
        x.leaf_empty("groups");
        x.close("ForceSet");
    }

    /// One path point: a `PathPoint` at (x, y, lateral) in its body; a
    /// `ConditionalPathPoint` there with its joint's coordinate and range;
    /// a `MovingPathPoint` whose x and y are the point's functions of its
    /// joint's coordinate and whose z is the constant lateral coordinate
    /// (the three sockets name that coordinate, as OpenSim requires).
    fn path_point(&self, x: &mut Xml, name: &str, pt: &PathPoint) {
        let frame = format!("/bodyset/{}", self.body_name(pt.segment));
        let coord = |j: usize| coordinate_path(&self.model.joint_names[j]);
        if let Some(mv) = &pt.moving {
            x.open(&format!(r#"MovingPathPoint name="{}""#, escape(name)));
            x.leaf("socket_parent_frame", &frame);
            for s in ["x", "y", "z"] {
                x.leaf(&format!("socket_{s}_coordinate"), &coord(mv.joint));
            }
            for (tag, def) in [
                ("x_location", mv.x.definition()),
                ("y_location", mv.y.definition()),
                ("z_location", &CurveDef::Constant(pt.lateral)),
            ] {
                x.open(tag);
                function(x, def, None);
                x.close(tag);
            }
            x.close("MovingPathPoint");
            return;
        }
        let class = if pt.active_when.is_some() {
            "ConditionalPathPoint"
        } else {
            "PathPoint"
        };
        x.open(&format!(r#"{class} name="{}""#, escape(name)));
        x.leaf("socket_parent_frame", &frame);
        x.leaf(
            "location",
            &format!(
                "{} {} {}",
                num(pt.local[0]),
                num(pt.local[1]),
                num(pt.lateral)
            ),
        );
        if let Some(a) = &pt.active_when {
            x.leaf("socket_coordinate", &coord(a.joint));
            x.leaf("range", &format!("{} {}", num(a.range[0]), num(a.range[1])));
        }
        x.close(class);
    }
}

/// OpenSim's CustomJoint: the child frame turns by the coordinate `q`
/// about z and its origin moves by the translation functions of it along
/// the parent frame's x and y (which is colloc's joint_translation, added to
/// distal_joint).
fn spatial_transform(x: &mut Xml, q: &str, tx: &Curve, ty: &Curve) {
    let zero = Curve::constant(0.0);
    x.open("SpatialTransform");
    for (axis, axis_dir, coord, f) in [
        ("rotation1", "0 0 1", Some(q), &Curve::linear(1.0, 0.0)),
        ("rotation2", "0 1 0", None, &zero),
        ("rotation3", "1 0 0", None, &zero),
        ("translation1", "1 0 0", Some(q), tx),
        ("translation2", "0 1 0", Some(q), ty),
        ("translation3", "0 0 1", None, &zero),
    ] {
        x.open(&format!(r#"TransformAxis name="{axis}""#));
        x.leaf("coordinates", coord.unwrap_or(""));
        x.leaf("axis", axis_dir);
        function(x, f.definition(), Some("function"));
        x.close("TransformAxis");
    }
    x.close("SpatialTransform");
}

/// An OpenSim function element for a curve's definition, every number as
/// written in the problem (`name`: the element's name attribute, as a
/// TransformAxis's `function` property is written).
fn function(x: &mut Xml, def: &CurveDef, name: Option<&str>) {
    let open = |x: &mut Xml, class: &str| match name {
        Some(n) => x.open(&format!(r#"{class} name="{n}""#)),
        None => x.open(class),
    };
    let list = |v: &[f64]| v.iter().map(|&a| num(a)).collect::<Vec<_>>().join(" ");
    let class = match def {
        CurveDef::Constant(v) => {
            open(x, "Constant");
            x.leaf("value", &num(*v));
            "Constant"
        }
        CurveDef::Linear { slope, intercept } => {
            open(x, "LinearFunction");
            x.leaf("coefficients", &list(&[*slope, *intercept]));
            "LinearFunction"
        }
        CurveDef::Polynomial(c) => {
            open(x, "PolynomialFunction");
            x.leaf("coefficients", &list(c));
            "PolynomialFunction"
        }
        CurveDef::SimmSpline { x: xs, y } | CurveDef::NaturalCubicSpline { x: xs, y } => {
            let class = if matches!(def, CurveDef::SimmSpline { .. }) {
                "SimmSpline"
            } else {
                "NaturalCubicSpline"
            };
            open(x, class);
            x.leaf("x", &list(xs));
            x.leaf("y", &list(y));
            class
        }
        CurveDef::Multiplier { scale, inner } => {
            open(x, "MultiplierFunction");
            x.open("function");
            function(x, inner, None);
            x.close("function");
            x.leaf("scale", &num(*scale));
            "MultiplierFunction"
        }
    };
    x.close(class);
}

/// A sphere of radius `r` at its frame's origin, in `attached_geometry`.
fn sphere(x: &mut Xml, name: &str, r: f64) {
    x.open("attached_geometry");
    x.open(&format!(r#"Sphere name="{}""#, escape(name)));
    x.leaf("socket_frame", "..");
    x.leaf("radius", &num(r));
    x.close("Sphere");
    x.close("attached_geometry");
}

/// A planar vector as an OpenSim Vec3 (z = 0).
fn vec3(a: f64, b: f64) -> String {
    format!("{} {} 0", num(a), num(b))
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// An indented XML text.
#[derive(Default)]
struct Xml {
    s: String,
    depth: usize,
}

impl Xml {
    fn indent(&mut self) {
        for _ in 0..self.depth {
            self.s.push('\t');
        }
    }
    fn raw(&mut self, line: &str) {
        self.indent();
        self.s.push_str(line);
        self.s.push('\n');
    }
    fn comment(&mut self, text: &str) {
        // `--` may not appear in an XML comment.
        self.raw(&format!("<!-- {} -->", text.replace("--", "- -")));
    }
    /// `<tag attrs>`: `head` is the tag and its attributes.
    fn open(&mut self, head: &str) {
        self.raw(&format!("<{head}>"));
        self.depth += 1;
    }
    fn close(&mut self, tag: &str) {
        self.depth -= 1;
        self.raw(&format!("</{tag}>"));
    }
    fn leaf(&mut self, tag: &str, value: &str) {
        self.indent();
        let _ = writeln!(self.s, "<{tag}>{}</{tag}>", escape(value));
    }
    fn leaf_empty(&mut self, tag: &str) {
        self.raw(&format!("<{tag} />"));
    }
}
