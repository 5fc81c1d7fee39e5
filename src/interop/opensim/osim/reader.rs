//! The model's sets as typed data: bodies, joints (their frames,
//! coordinates and a CustomJoint's SpatialTransform), coupler constraints,
//! and the forces (muscles in `paths.rs`); every defaulted property listed.

use roxmltree::Node;

use super::check::check_references;
use super::xml::{elements, function, last_component, name_of, single_element, tag, Cx, R};
use super::{
    FrameRef, JointKind, MotionType, OsimBody, OsimCoordinate, OsimCoupler, OsimFunction,
    OsimJoint, OsimModel, TransformAxis, MUSCLE_CLASSES,
};

pub(super) struct ModelReader<'a, 'i> {
    pub cx: Cx<'a, 'i>,
    pub defaulted: Vec<String>,
}

/// Known joint classes whose coordinates are all rotations (in order).
fn class_rotations(class: &str, count: usize) -> Option<Vec<bool>> {
    Some(match class {
        "PinJoint" | "BallJoint" | "GimbalJoint" | "UniversalJoint" | "EllipsoidJoint" => {
            vec![true; count]
        }
        "SliderJoint" => vec![false; count],
        "PlanarJoint" => vec![true, false, false],
        "FreeJoint" => vec![true, true, true, false, false, false],
        "WeldJoint" => vec![],
        _ => return None,
    })
}

impl<'a, 'i> ModelReader<'a, 'i> {
    /// An optional number, OpenSim's default when missing.
    pub(super) fn number_or(
        &mut self,
        n: Node<'a, 'i>,
        t: &str,
        path: &str,
        default: f64,
    ) -> R<f64> {
        match self.cx.child(n, t) {
            Some(c) => self
                .cx
                .number(c, &format!("{path}/{t}"), self.cx.text(c), t),
            None => {
                self.defaulted.push(format!("{path}/{t}"));
                Ok(default)
            }
        }
    }

    pub(super) fn fixed_or<const N: usize>(
        &mut self,
        n: Node<'a, 'i>,
        t: &str,
        path: &str,
        default: [f64; N],
    ) -> R<[f64; N]> {
        match self.cx.child(n, t) {
            Some(c) => self.cx.fixed(c, &format!("{path}/{t}")),
            None => {
                self.defaulted.push(format!("{path}/{t}"));
                Ok(default)
            }
        }
    }

    pub(super) fn bool_or(
        &mut self,
        n: Node<'a, 'i>,
        t: &str,
        path: &str,
        default: bool,
    ) -> R<bool> {
        match self.cx.child(n, t) {
            Some(c) => self.cx.boolean(c, &format!("{path}/{t}")),
            None => {
                self.defaulted.push(format!("{path}/{t}"));
                Ok(default)
            }
        }
    }

    /// The objects of a set (`<BodySet><objects>...`), or none.
    fn set_objects(&self, model: Node<'a, 'i>, set: &str) -> Vec<Node<'a, 'i>> {
        self.cx
            .child(model, set)
            .and_then(|s| self.cx.child(s, "objects"))
            .map(|o| elements(o).collect())
            .unwrap_or_default()
    }

    pub(super) fn model(&mut self, model: Node<'a, 'i>) -> R<OsimModel> {
        let cx = self.cx;
        let name = name_of(model).to_string();
        let text_of = |t: &str| {
            cx.child(model, t)
                .map(|c| cx.text(c).to_string())
                .unwrap_or_default()
        };
        let credits = text_of("credits");
        let publications = text_of("publications");
        let gravity = self.fixed_or(model, "gravity", "", [0.0, -9.80665, 0.0])?;

        let mut bodies = Vec::new();
        for b in self.set_objects(model, "BodySet") {
            let path = format!("/bodyset/{}", name_of(b));
            if tag(b) != "Body" {
                return Err(cx.err(
                    b,
                    &path,
                    format!("<{}> in the BodySet: only <Body> is read", tag(b)),
                ));
            }
            bodies.push(self.body(b, &path)?);
        }
        let mut joints = Vec::new();
        for j in self.set_objects(model, "JointSet") {
            let path = format!("/jointset/{}", name_of(j));
            joints.push(self.joint(j, &path)?);
        }
        let mut coupler_constraints = Vec::new();
        let mut other_constraints = Vec::new();
        for c in self.set_objects(model, "ConstraintSet") {
            let path = format!("/constraintset/{}", name_of(c));
            if tag(c) == "CoordinateCouplerConstraint" {
                coupler_constraints.push(self.coupler(c, &path)?);
            } else {
                other_constraints.push((tag(c).to_string(), name_of(c).to_string()));
            }
        }
        let mut muscles = Vec::new();
        let mut other_forces = Vec::new();
        for f in self.set_objects(model, "ForceSet") {
            let path = format!("/forceset/{}", name_of(f));
            let class = tag(f);
            if MUSCLE_CLASSES.contains(&class) {
                muscles.push(self.muscle(f, &path)?);
            } else if class.ends_with("Muscle") || class.contains("Muscle_") {
                // (Muscle_: e.g. Schutte1993Muscle_Deprecated.)
                return Err(cx.err(
                    f,
                    &path,
                    format!(
                        "muscle class {class} is not read; the supported classes are {}",
                        MUSCLE_CLASSES.join(", ")
                    ),
                ));
            } else {
                other_forces.push((class.to_string(), name_of(f).to_string()));
            }
        }
        let m = OsimModel {
            name,
            credits,
            publications,
            gravity,
            bodies,
            joints,
            muscles,
            coupler_constraints,
            other_constraints,
            other_forces,
            defaulted: std::mem::take(&mut self.defaulted),
        };
        check_references(&m, self.cx.file)?;
        Ok(m)
    }

    fn body(&mut self, b: Node<'a, 'i>, path: &str) -> R<OsimBody> {
        let mass_el = self.cx.required(b, "mass", path)?;
        let mass = self.cx.number(
            mass_el,
            &format!("{path}/mass"),
            self.cx.text(mass_el),
            "mass",
        )?;
        let mass_center = self.fixed_or(b, "mass_center", path, [0.0; 3])?;
        let inertia = self.fixed_or(b, "inertia", path, [0.0; 6])?;
        Ok(OsimBody {
            name: name_of(b).to_string(),
            element: path.to_string(),
            mass,
            mass_center,
            inertia,
        })
    }

    /// A frame named by a joint's socket: one of the joint's offset frames,
    /// or a body or ground directly.
    fn frame(&mut self, j: Node<'a, 'i>, socket: &str, path: &str) -> R<FrameRef> {
        let cx = self.cx;
        let s = cx.required(j, socket, path)?;
        let spath = format!("{path}/{socket}");
        let target = cx.text(s);
        if target.is_empty() {
            return Err(cx.err(s, &spath, "empty frame name"));
        }
        let frame_name = last_component(target);
        let frames: Vec<Node> = cx
            .child(j, "frames")
            .map(|f| {
                // <frames> holds the frames directly (or in <objects>).
                let mut v: Vec<Node> = elements(f).filter(|c| tag(*c) != "objects").collect();
                if let Some(o) = cx.child(f, "objects") {
                    v.extend(elements(o));
                }
                v
            })
            .unwrap_or_default();
        if let Some(fr) = frames.iter().find(|f| name_of(**f) == frame_name) {
            let fpath = format!("{path}/frames/{}[{}]", tag(*fr), frame_name);
            if tag(*fr) != "PhysicalOffsetFrame" {
                return Err(cx.err(
                    *fr,
                    &fpath,
                    format!(
                        "<{}> as a joint frame: only PhysicalOffsetFrame is read",
                        tag(*fr)
                    ),
                ));
            }
            let p = cx.required(*fr, "socket_parent", &fpath)?;
            let body = self.body_of(p, &format!("{fpath}/socket_parent"))?;
            let translation = self.fixed_or(*fr, "translation", &fpath, [0.0; 3])?;
            let orientation = self.fixed_or(*fr, "orientation", &fpath, [0.0; 3])?;
            return Ok(FrameRef {
                body,
                translation,
                orientation,
            });
        }
        Ok(FrameRef {
            body: self.body_of(s, &spath)?,
            translation: [0.0; 3],
            orientation: [0.0; 3],
        })
    }

    /// "ground" or the body name of a frame path ("/ground",
    /// "/bodyset/femur_r", "../bodyset/femur_r").
    pub(super) fn body_of(&self, n: Node<'a, 'i>, path: &str) -> R<String> {
        let p = self.cx.text(n);
        let parts: Vec<&str> = p
            .split('/')
            .filter(|s| !s.is_empty() && *s != "..")
            .collect();
        match parts.as_slice() {
            ["ground"] => Ok("ground".into()),
            ["bodyset", b] => Ok((*b).to_string()),
            _ => Err(self.cx.err(
                n,
                path,
                format!("frame \"{p}\" is not ground or a body (/ground or /bodyset/<body>)"),
            )),
        }
    }

    fn joint(&mut self, j: Node<'a, 'i>, path: &str) -> R<OsimJoint> {
        let class = tag(j);
        let kind = match class {
            "PinJoint" => JointKind::Pin,
            "CustomJoint" => JointKind::Custom,
            "WeldJoint" => JointKind::Weld,
            other => JointKind::Other(other.to_string()),
        };
        let parent = self.frame(j, "socket_parent_frame", path)?;
        let child = self.frame(j, "socket_child_frame", path)?;
        let mut coordinates = self.coordinates(j, path)?;
        let mut transform = None;
        if kind == JointKind::Custom {
            transform = Some(self.spatial_transform(j, path, &mut coordinates)?);
        } else if let Some(rot) = class_rotations(class, coordinates.len()) {
            if rot.len() != coordinates.len() {
                return Err(self.cx.err(
                    j,
                    path,
                    format!(
                        "a {class} has {} coordinates, found {}",
                        rot.len(),
                        coordinates.len()
                    ),
                ));
            }
            for (c, r) in coordinates.iter_mut().zip(rot) {
                c.rotational = r;
                c.motion_type = if r {
                    MotionType::Rotational
                } else {
                    MotionType::Translational
                };
            }
        }
        Ok(OsimJoint {
            name: name_of(j).to_string(),
            element: path.to_string(),
            kind,
            parent,
            child,
            coordinates,
            transform,
        })
    }

    /// A joint's coordinates (in `<coordinates>` or its `<objects>`), their
    /// kind of motion not yet known.
    fn coordinates(&mut self, j: Node<'a, 'i>, path: &str) -> R<Vec<OsimCoordinate>> {
        let cx = self.cx;
        let mut coordinates = Vec::new();
        let Some(cs) = cx.child(j, "coordinates") else {
            return Ok(coordinates);
        };
        let mut list: Vec<Node> = elements(cs).filter(|c| tag(*c) != "objects").collect();
        if let Some(o) = cx.child(cs, "objects") {
            list.extend(elements(o));
        }
        for c in list {
            let cpath = format!("{path}/{}", name_of(c));
            if tag(c) != "Coordinate" {
                return Err(cx.err(
                    c,
                    &cpath,
                    format!("<{}> among the coordinates: expected <Coordinate>", tag(c)),
                ));
            }
            if name_of(c).is_empty() {
                return Err(cx.err(c, &cpath, "a Coordinate without a name"));
            }
            let default_value = self.number_or(c, "default_value", &cpath, 0.0)?;
            let range = self.fixed_or(c, "range", &cpath, [-10.0, 10.0])?;
            let clamped = self.bool_or(c, "clamped", &cpath, false)?;
            let locked = self.bool_or(c, "locked", &cpath, false)?;
            coordinates.push(OsimCoordinate {
                name: name_of(c).to_string(),
                default_value,
                range,
                locked,
                clamped,
                rotational: false,
                motion_type: MotionType::Undefined,
            });
        }
        Ok(coordinates)
    }

    /// A CustomJoint's six TransformAxes, each of the joint's own
    /// coordinates; the coordinates' kinds of motion from them.
    fn spatial_transform(
        &mut self,
        j: Node<'a, 'i>,
        path: &str,
        coordinates: &mut [OsimCoordinate],
    ) -> R<Vec<TransformAxis>> {
        let cx = self.cx;
        let stpath = format!("{path}/SpatialTransform");
        let st = cx.required(j, "SpatialTransform", path)?;
        let mut axes = Vec::new();
        for axis_name in [
            "rotation1",
            "rotation2",
            "rotation3",
            "translation1",
            "translation2",
            "translation3",
        ] {
            let apath = format!("{stpath}/{axis_name}");
            let a = elements(st)
                .find(|c| tag(*c) == "TransformAxis" && name_of(*c) == axis_name)
                .ok_or_else(|| {
                    cx.err(st, &stpath, format!("no TransformAxis named {axis_name}"))
                })?;
            axes.push(self.transform_axis(a, &apath)?);
        }
        for c in coordinates.iter_mut() {
            c.rotational = axes[..3].iter().any(|a| a.coordinates.contains(&c.name));
            c.motion_type = custom_motion_type(&axes, &c.name);
        }
        for a in &axes {
            for name in &a.coordinates {
                if !coordinates.iter().any(|c| &c.name == name) {
                    return Err(cx.err(
                        st,
                        &format!("{stpath}/{}", a.name),
                        format!("coordinate {name} is not a coordinate of the joint"),
                    ));
                }
            }
        }
        Ok(axes)
    }

    fn transform_axis(&mut self, a: Node<'a, 'i>, path: &str) -> R<TransformAxis> {
        let cx = self.cx;
        let coordinates: Vec<String> = cx
            .child(a, "coordinates")
            .map(|c| cx.text(c).split_whitespace().map(String::from).collect())
            .unwrap_or_default();
        let axis_el = cx.required(a, "axis", path)?;
        let axis = cx.fixed(axis_el, &format!("{path}/axis"))?;
        // The function: <function><Class/></function>, or <Class name="function">.
        let f = if let Some(w) = cx.child(a, "function") {
            Some((
                single_element(cx, w, &format!("{path}/function"))?,
                format!("{path}/function"),
            ))
        } else {
            elements(a)
                .find(|c| name_of(*c) == "function")
                .map(|c| (c, path.to_string()))
        };
        let function = match f {
            Some((node, fpath)) => function(cx, node, &fpath)?,
            None if coordinates.is_empty() => {
                self.defaulted.push(format!("{path}/function"));
                OsimFunction::Constant(0.0)
            }
            None => {
                return Err(cx.err(a, path, "a TransformAxis with coordinates but no function"));
            }
        };
        if coordinates.len() > 1 {
            return Err(cx.err(
                a,
                path,
                format!(
                    "a function of {} coordinates ({}): only functions of one coordinate are read",
                    coordinates.len(),
                    coordinates.join(" ")
                ),
            ));
        }
        Ok(TransformAxis {
            name: name_of(a).to_string(),
            coordinates,
            axis,
            function,
        })
    }

    fn coupler(&mut self, c: Node<'a, 'i>, path: &str) -> R<OsimCoupler> {
        let cx = self.cx;
        let fw = cx.required(c, "coupled_coordinates_function", path)?;
        let fpath = format!("{path}/coupled_coordinates_function");
        let function = function(cx, single_element(cx, fw, &fpath)?, &fpath)?;
        let ind = cx.required(c, "independent_coordinate_names", path)?;
        let independent: Vec<String> = cx.text(ind).split_whitespace().map(String::from).collect();
        if independent.len() != 1 {
            return Err(cx.err(
                ind,
                &format!("{path}/independent_coordinate_names"),
                format!(
                    "{} independent coordinates: only a function of one coordinate is read",
                    independent.len()
                ),
            ));
        }
        let dep = cx.required(c, "dependent_coordinate_name", path)?;
        let dependent = cx.text(dep).to_string();
        if dependent.is_empty() {
            return Err(cx.err(
                dep,
                &format!("{path}/dependent_coordinate_name"),
                "empty coordinate name",
            ));
        }
        let scale_factor = self.number_or(c, "scale_factor", path, 1.0)?;
        let enforced = self.bool_or(c, "isEnforced", path, true)?;
        Ok(OsimCoupler {
            name: name_of(c).to_string(),
            dependent,
            independent,
            function,
            scale_factor,
            enforced,
        })
    }
}

/// The motion type of a CustomJoint coordinate (CustomJoint.cpp).
fn custom_motion_type(axes: &[TransformAxis], name: &str) -> MotionType {
    let mut mt = MotionType::Undefined;
    for (j, a) in axes.iter().enumerate() {
        if a.coordinates.iter().any(|c| c == name) {
            match a.function {
                OsimFunction::Linear { slope, .. } if slope == 1.0 || slope == -1.0 => {
                    mt = if j < 3 {
                        MotionType::Rotational
                    } else {
                        MotionType::Translational
                    };
                }
                _ => {
                    if mt == MotionType::Undefined {
                        mt = MotionType::Coupled;
                    }
                }
            }
        }
    }
    mt
}
