//! OpenSim 4 model files (`.osim`): the bodies, joints, muscles (with their
//! paths), coordinate coupler constraints and other forces, as typed data.
//!
//! What is read, and OpenSim's default where a property is missing (the
//! opensim-org/opensim-core source in brackets):
//!
//! - `<OpenSimDocument Version="4xxxx">`; a 3.x document is refused (open
//!   and save it in OpenSim 4 first).
//! - Model `gravity` (0, -9.80665, 0) [`Simulation/Model/Model.cpp`],
//!   `credits`, `publications`.
//! - Bodies: `mass` (required: its default is NaN), `mass_center` 0,
//!   `inertia` 0 (Ixx Iyy Izz Ixy Ixz Iyz about the centre of mass)
//!   [`Simulation/SimbodyEngine/Body.cpp`].
//! - Joints: the parent and child frames, resolved through the joint's
//!   `<frames>` (PhysicalOffsetFrames on a body or ground) or directly a
//!   body or ground; coordinates with `default_value` 0, `range` [-10, 10],
//!   `clamped` and `locked` false [`Simulation/SimbodyEngine/Coordinate.cpp`];
//!   a CustomJoint's six TransformAxes (`rotation1..3`, `translation1..3`).
//! - Muscles of the classes Thelen2003Muscle, Millard2012EquilibriumMuscle
//!   and DeGrooteFregly2016Muscle, see [`OsimMuscle`]; a force of another
//!   class whose name ends in `Muscle` (or holds `Muscle_`) is an error;
//!   other forces are listed by class and name.
//! - CoordinateCouplerConstraints, see [`OsimCoupler`].
//!
//! Every defaulted property is listed (its element path) in
//! [`OsimModel::defaulted`] and, for a muscle, by name in
//! [`OsimMuscle::defaulted`].

use std::path::Path;

use roxmltree::Node;

use super::{error, opensim_tag_names, parse_xml, read_text, OsimError};

/// A model read from an `.osim` file.
#[derive(Debug, Clone)]
pub struct OsimModel {
    pub name: String,
    pub credits: String,
    pub publications: String,
    /// m/s^2, in ground.
    pub gravity: [f64; 3],
    pub bodies: Vec<OsimBody>,
    pub joints: Vec<OsimJoint>,
    pub muscles: Vec<OsimMuscle>,
    pub coupler_constraints: Vec<OsimCoupler>,
    /// Constraints of other classes: (class, name).
    pub other_constraints: Vec<(String, String)>,
    /// Forces that are not muscles: (class, name).
    pub other_forces: Vec<(String, String)>,
    /// Element paths of the properties that were missing and took OpenSim's
    /// default.
    pub defaulted: Vec<String>,
}

/// A body (`/bodyset/<name>`).
#[derive(Debug, Clone)]
pub struct OsimBody {
    pub name: String,
    /// "/bodyset/femur_r".
    pub element: String,
    /// kg.
    pub mass: f64,
    /// m, in the body frame.
    pub mass_center: [f64; 3],
    /// Ixx Iyy Izz Ixy Ixz Iyz about the centre of mass, body axes, kg m^2.
    pub inertia: [f64; 6],
}

/// The class of a joint.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum JointKind {
    Pin,
    Custom,
    Weld,
    /// Any other class, by name (BallJoint, UniversalJoint, ...).
    Other(String),
}

/// A joint frame: a body (or ground) and the frame's pose in it.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameRef {
    /// "ground" or a body name.
    pub body: String,
    /// m, in the body frame.
    pub translation: [f64; 3],
    /// Body-fixed X-Y-Z rotation angles, rad (OpenSim's `orientation`).
    pub orientation: [f64; 3],
}

/// How a coordinate moves its joint, as OpenSim decides it: for a
/// CustomJoint (`Simulation/SimbodyEngine/CustomJoint.cpp`) Rotational if a
/// rotation axis is a LinearFunction of slope +-1 of it, Translational if a
/// translation axis is, else Coupled; PinJoint and the other rotational
/// joints Rotational, SliderJoint Translational, PlanarJoint and FreeJoint
/// by position. OpenSim converts a motion file's degrees to radians for the
/// Rotational coordinates only (`SimbodyEngine::scaleRotationalDofColumns`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MotionType {
    Rotational,
    Translational,
    Coupled,
    /// A CustomJoint coordinate that drives no axis.
    Undefined,
}

/// A coordinate of a joint.
#[derive(Debug, Clone, PartialEq)]
pub struct OsimCoordinate {
    pub name: String,
    /// rad or m.
    pub default_value: f64,
    /// [min, max], rad or m.
    pub range: [f64; 2],
    pub locked: bool,
    pub clamped: bool,
    /// Whether it drives a rotation axis: always for a PinJoint; for a
    /// CustomJoint, whether it is among the coordinates of `rotation1..3`;
    /// for other classes, whether its position in the class's coordinate
    /// list is a rotation.
    pub rotational: bool,
    pub motion_type: MotionType,
}

/// A joint (`/jointset/<name>`).
#[derive(Debug, Clone)]
pub struct OsimJoint {
    pub name: String,
    /// "/jointset/knee_r".
    pub element: String,
    pub kind: JointKind,
    pub parent: FrameRef,
    pub child: FrameRef,
    pub coordinates: Vec<OsimCoordinate>,
    /// CustomJoint only: rotation1, rotation2, rotation3, translation1,
    /// translation2, translation3.
    pub transform: Option<Vec<TransformAxis>>,
}

/// One axis of a CustomJoint's SpatialTransform: the rotation about (or
/// translation along) `axis` is `function` of `coordinates`.
#[derive(Debug, Clone, PartialEq)]
pub struct TransformAxis {
    /// "rotation1" ... "translation3".
    pub name: String,
    /// The coordinate names (empty: the function is a constant).
    pub coordinates: Vec<String>,
    /// In the parent offset frame.
    pub axis: [f64; 3],
    pub function: OsimFunction,
}

/// An OpenSim function of one variable, as written in the file: the
/// model's own definition of a curve (`curve()` compiles it; see
/// `crate::model::function` for the semantics).
pub use crate::model::function::CurveDef as OsimFunction;

/// The function classes read.
pub const FUNCTION_CLASSES: &str = "Constant, LinearFunction, PolynomialFunction, SimmSpline, \
     NaturalCubicSpline, MultiplierFunction";

/// The muscle classes read.
pub const MUSCLE_CLASSES: [&str; 3] = [
    "Thelen2003Muscle",
    "Millard2012EquilibriumMuscle",
    "DeGrooteFregly2016Muscle",
];

/// A muscle (`/forceset/<name>`). Missing properties take the class's
/// defaults: `max_isometric_force` 1000 N, `optimal_fiber_length` 0.1 m,
/// `tendon_slack_length` 0.2 m, `pennation_angle_at_optimal` 0,
/// `max_contraction_velocity` 10 optimal fibre lengths/s
/// (`Simulation/Model/Muscle.cpp`); activation and deactivation time
/// constants 0.015 and 0.050 s for Thelen2003Muscle
/// (`Actuators/Thelen2003Muscle.cpp`), 0.010 and 0.040 s for
/// Millard2012EquilibriumMuscle (`Actuators/Millard2012EquilibriumMuscle.cpp`),
/// 0.015 and 0.060 s for DeGrooteFregly2016Muscle
/// (`Actuators/DeGrooteFregly2016Muscle.cpp`); `appliesForce` true
/// (`Simulation/Model/Force.cpp`).
#[derive(Debug, Clone)]
pub struct OsimMuscle {
    pub name: String,
    /// "/forceset/rect_fem_r".
    pub element: String,
    /// One of [`MUSCLE_CLASSES`].
    pub class: String,
    /// N.
    pub max_isometric_force: f64,
    /// m.
    pub optimal_fiber_length: f64,
    /// m.
    pub tendon_slack_length: f64,
    /// rad.
    pub pennation_angle_at_optimal: f64,
    /// Optimal fibre lengths per second.
    pub max_contraction_velocity: f64,
    /// s.
    pub activation_time_constant: Option<f64>,
    /// s.
    pub deactivation_time_constant: Option<f64>,
    /// The tendon strain at the maximum isometric force: Thelen2003Muscle's
    /// `FmaxTendonStrain` (default 0.04, `Actuators/Thelen2003Muscle.cpp`),
    /// DeGrooteFregly2016Muscle's `tendon_strain_at_one_norm_force`
    /// (default 0.049, `Actuators/DeGrooteFregly2016Muscle.h`); None for
    /// Millard2012EquilibriumMuscle, whose tendon curve is not read.
    pub fmax_tendon_strain: Option<f64>,
    pub path: OsimPath,
    /// `appliesForce`.
    pub applies: bool,
    /// The properties above that were missing and took the class default.
    pub defaulted: Vec<String>,
}

/// A muscle's path.
#[derive(Debug, Clone, PartialEq)]
pub enum OsimPath {
    /// A GeometryPath: its points in order and the names of the wrap
    /// objects of its PathWrapSet (colloc does not wrap; the import decides).
    Geometry {
        points: Vec<OsimPathPoint>,
        wrap_objects: Vec<String>,
    },
    /// A FunctionBasedPath whose `length_function` is a
    /// MultivariatePolynomialFunction of the coordinates (`coordinate_paths`,
    /// in argument order; given here by name).
    ///
    /// Coefficient i multiplies the monomial `x_0^e_0 ... x_(d-1)^e_(d-1)`
    /// whose exponents are the i-th of all tuples with sum <= `order` in
    /// lexicographic order, the first coordinate's exponent varying
    /// slowest (`MultivariatePolynomial::generateCombinations` of
    /// `Common/MultivariatePolynomialFunction.cpp`; for three coordinates
    /// X, Y, Z of order 3: 1, Z, Z^2, Z^3, Y, YZ, YZ^2, Y^2, Y^2 Z, Y^3, X,
    /// XZ, ...). [`monomial_exponents`] lists them. There are
    /// C(d + order, order) coefficients.
    FunctionBased {
        coordinates: Vec<String>,
        order: usize,
        coefficients: Vec<f64>,
        /// The path's own derivative functions that are present and not
        /// read (`moment_arm_functions`, `lengthening_speed_function`):
        /// OpenSim uses them where colloc differentiates the length.
        unread: Vec<String>,
    },
}

/// The exponents of the monomials of a MultivariatePolynomialFunction of
/// `dimension` variables and `order`, in coefficient order (see
/// [`OsimPath::FunctionBased`]).
pub fn monomial_exponents(dimension: usize, order: usize) -> Vec<Vec<usize>> {
    fn rec(cur: &mut Vec<usize>, sum: usize, d: usize, order: usize, out: &mut Vec<Vec<usize>>) {
        if cur.len() == d {
            out.push(cur.clone());
            return;
        }
        for i in 0..=order - sum {
            cur.push(i);
            rec(cur, sum + i, d, order, out);
            cur.pop();
        }
    }
    let mut out = Vec::new();
    rec(&mut Vec::new(), 0, dimension, order, &mut out);
    out
}

/// C(n, k), or None past usize.
fn binomial(n: usize, k: usize) -> Option<usize> {
    let mut r: usize = 1;
    for i in 0..k.min(n) {
        // r * (n - i) / (i + 1) is C(n, i + 1), an integer.
        r = r.checked_mul(n - i)? / (i + 1);
    }
    (k <= n).then_some(r)
}

/// A point of a GeometryPath.
#[derive(Debug, Clone, PartialEq)]
pub enum OsimPathPoint {
    /// PathPoint: fixed in `body` ("ground" or a body name), m.
    Fixed {
        name: String,
        body: String,
        location: [f64; 3],
    },
    /// ConditionalPathPoint: in the path only while `coordinate` is within
    /// `range` (OpenSim widens it by 1e-5 on each side:
    /// `ConditionalPathPoint::isActive` in
    /// `Simulation/Model/ConditionalPathPoint.cpp`; default range [0, 0]).
    Conditional {
        name: String,
        body: String,
        location: [f64; 3],
        coordinate: String,
        range: [f64; 2],
    },
    /// MovingPathPoint: each component of the location in `body` is a
    /// function of a coordinate (`Simulation/Model/MovingPathPoint.cpp`).
    Moving {
        name: String,
        body: String,
        x: PointAxis,
        y: PointAxis,
        z: PointAxis,
    },
}

/// One component of a MovingPathPoint. `MovingPathPoint::getLocation`
/// evaluates `function` at the coordinate's value clamped to the
/// coordinate's range, or at 0 when `coordinate` is None (no socket); a
/// missing `x_location` (etc.) is `Constant(0)`. OpenSim requires the three
/// components to name the same coordinate (`extendConnectToModel`).
#[derive(Debug, Clone, PartialEq)]
pub struct PointAxis {
    pub coordinate: Option<String>,
    pub function: OsimFunction,
}

/// A CoordinateCouplerConstraint: `dependent = scale_factor *
/// function(independent...)` (`CompoundFunction` in
/// `Simulation/SimbodyEngine/CoordinateCouplerConstraint.cpp`).
#[derive(Debug, Clone, PartialEq)]
pub struct OsimCoupler {
    pub name: String,
    pub dependent: String,
    pub independent: Vec<String>,
    pub function: OsimFunction,
    /// `scale_factor`, default 1.
    pub scale_factor: f64,
    /// `isEnforced`, default true.
    pub enforced: bool,
}

impl OsimModel {
    /// The body of that name.
    pub fn body(&self, name: &str) -> Option<&OsimBody> {
        self.bodies.iter().find(|b| b.name == name)
    }
    /// The joint whose child frame is on that body.
    pub fn joint_of_child(&self, body: &str) -> Option<&OsimJoint> {
        self.joints.iter().find(|j| j.child.body == body)
    }
    /// The coordinate of that name and its joint.
    pub fn coordinate(&self, name: &str) -> Option<(&OsimJoint, &OsimCoordinate)> {
        self.joints.iter().find_map(|j| {
            j.coordinates
                .iter()
                .find(|c| c.name == name)
                .map(|c| (j, c))
        })
    }
    /// The muscle of that name.
    pub fn muscle(&self, name: &str) -> Option<&OsimMuscle> {
        self.muscles.iter().find(|m| m.name == name)
    }
}

/// Reads an OpenSim 4 model file.
pub fn read_osim(path: &Path) -> Result<OsimModel, OsimError> {
    let (text, label) = read_text(path)?;
    parse_osim(&text, &label)
}

/// Parses an OpenSim 4 model; `file_label` names it in errors.
pub fn parse_osim(text: &str, file_label: &str) -> Result<OsimModel, OsimError> {
    let text = opensim_tag_names(text);
    let doc = parse_xml(&text, file_label)?;
    let cx = Cx {
        file: file_label,
        doc: &doc,
    };
    let root = doc.root_element();
    if root.tag_name().name() != "OpenSimDocument" {
        return Err(cx.err(
            root,
            &format!("/{}", root.tag_name().name()),
            "the root element is not <OpenSimDocument>: not an OpenSim model file",
        ));
    }
    let version = root.attribute("Version").unwrap_or("");
    let v: u64 = version.trim().parse().map_err(|_| {
        cx.err(
            root,
            "/OpenSimDocument",
            format!("Version=\"{version}\" is not a version number (expected e.g. \"40000\")"),
        )
    })?;
    if v < 40000 {
        return Err(cx.err(
            root,
            "/OpenSimDocument",
            format!(
                "Version=\"{version}\" is the OpenSim 3.x format, which is not read; \
                 open the model in OpenSim 4 and save it, then import the saved file"
            ),
        ));
    }
    if v >= 50000 {
        return Err(cx.err(
            root,
            "/OpenSimDocument",
            format!("Version=\"{version}\" is newer than OpenSim 4, whose format is read"),
        ));
    }
    let model = cx.required(root, "Model", "/OpenSimDocument")?;
    let mut m = ModelReader {
        cx,
        defaulted: Vec::new(),
    };
    m.model(model)
}

/// The document and its label, for errors with a line number.
#[derive(Clone, Copy)]
struct Cx<'a, 'i> {
    file: &'a str,
    doc: &'a roxmltree::Document<'i>,
}

type R<T> = Result<T, OsimError>;

fn elements<'a, 'i>(n: Node<'a, 'i>) -> impl Iterator<Item = Node<'a, 'i>> {
    n.children().filter(|c| c.is_element())
}

fn tag<'a>(n: Node<'a, '_>) -> &'a str {
    n.tag_name().name()
}

fn name_of<'a>(n: Node<'a, '_>) -> &'a str {
    n.attribute("name").unwrap_or("")
}

/// The last component of a component path: "/jointset/knee_r/knee_angle_r"
/// -> "knee_angle_r".
fn last_component(p: &str) -> &str {
    p.trim()
        .trim_end_matches('/')
        .rsplit('/')
        .next()
        .unwrap_or("")
}

impl<'a, 'i> Cx<'a, 'i> {
    fn err(&self, n: Node, path: &str, msg: impl Into<String>) -> OsimError {
        let pos = self.doc.text_pos_at(n.range().start);
        error(
            self.file,
            path,
            format!("{} (line {})", msg.into(), pos.row),
        )
    }

    fn child(&self, n: Node<'a, 'i>, t: &str) -> Option<Node<'a, 'i>> {
        elements(n).find(|c| tag(*c) == t)
    }

    fn required(&self, n: Node<'a, 'i>, t: &str, path: &str) -> R<Node<'a, 'i>> {
        self.child(n, t)
            .ok_or_else(|| self.err(n, path, format!("missing required element <{t}>")))
    }

    fn text(&self, n: Node<'a, 'i>) -> &'a str {
        n.text().unwrap_or("").trim()
    }

    fn number(&self, n: Node, path: &str, s: &str, what: &str) -> R<f64> {
        match s.trim().parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            Ok(v) => Err(self.err(n, path, format!("{what}: {v} is not a finite number"))),
            Err(_) => Err(self.err(n, path, format!("{what}: \"{}\" is not a number", s.trim()))),
        }
    }

    fn numbers(&self, n: Node<'a, 'i>, path: &str) -> R<Vec<f64>> {
        self.text(n)
            .split_whitespace()
            .enumerate()
            .map(|(i, s)| self.number(n, path, s, &format!("value {}", i + 1)))
            .collect()
    }

    fn fixed<const N: usize>(&self, n: Node<'a, 'i>, path: &str) -> R<[f64; N]> {
        let v = self.numbers(n, path)?;
        v.as_slice()
            .try_into()
            .map_err(|_| self.err(n, path, format!("expected {N} numbers, found {}", v.len())))
    }

    fn boolean(&self, n: Node<'a, 'i>, path: &str) -> R<bool> {
        match self.text(n).to_ascii_lowercase().as_str() {
            "true" | "1" => Ok(true),
            "false" | "0" => Ok(false),
            s => Err(self.err(n, path, format!("\"{s}\" is not true or false"))),
        }
    }
}

struct ModelReader<'a, 'i> {
    cx: Cx<'a, 'i>,
    defaulted: Vec<String>,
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
    fn number_or(&mut self, n: Node<'a, 'i>, t: &str, path: &str, default: f64) -> R<f64> {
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

    fn fixed_or<const N: usize>(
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

    fn bool_or(&mut self, n: Node<'a, 'i>, t: &str, path: &str, default: bool) -> R<bool> {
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

    fn model(&mut self, model: Node<'a, 'i>) -> R<OsimModel> {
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
    fn body_of(&self, n: Node<'a, 'i>, path: &str) -> R<String> {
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
        let cx = self.cx;
        let class = tag(j);
        let kind = match class {
            "PinJoint" => JointKind::Pin,
            "CustomJoint" => JointKind::Custom,
            "WeldJoint" => JointKind::Weld,
            other => JointKind::Other(other.to_string()),
        };
        let parent = self.frame(j, "socket_parent_frame", path)?;
        let child = self.frame(j, "socket_child_frame", path)?;
        let mut coordinates = Vec::new();
        if let Some(cs) = cx.child(j, "coordinates") {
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
        }
        let mut transform = None;
        if kind == JointKind::Custom {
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
            transform = Some(axes);
        } else if let Some(rot) = class_rotations(class, coordinates.len()) {
            if rot.len() != coordinates.len() {
                return Err(cx.err(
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

    fn muscle(&mut self, f: Node<'a, 'i>, path: &str) -> R<OsimMuscle> {
        let class = tag(f);
        let start = self.defaulted.len();
        let max_isometric_force = self.number_or(f, "max_isometric_force", path, 1000.0)?;
        let optimal_fiber_length = self.number_or(f, "optimal_fiber_length", path, 0.1)?;
        let tendon_slack_length = self.number_or(f, "tendon_slack_length", path, 0.2)?;
        let pennation_angle_at_optimal =
            self.number_or(f, "pennation_angle_at_optimal", path, 0.0)?;
        let max_contraction_velocity = self.number_or(f, "max_contraction_velocity", path, 10.0)?;
        let (act, deact) = match class {
            "Thelen2003Muscle" => (0.015, 0.050),
            "Millard2012EquilibriumMuscle" => (0.010, 0.040),
            _ => (0.015, 0.060), // DeGrooteFregly2016Muscle
        };
        let activation_time_constant =
            Some(self.number_or(f, "activation_time_constant", path, act)?);
        let deactivation_time_constant =
            Some(self.number_or(f, "deactivation_time_constant", path, deact)?);
        let fmax_tendon_strain = match class {
            "Thelen2003Muscle" => Some(self.number_or(f, "FmaxTendonStrain", path, 0.04)?),
            "DeGrooteFregly2016Muscle" => {
                Some(self.number_or(f, "tendon_strain_at_one_norm_force", path, 0.049)?)
            }
            _ => None,
        };
        let applies = self.bool_or(f, "appliesForce", path, true)?;
        let defaulted = self.defaulted[start..]
            .iter()
            .map(|p| last_component(p).to_string())
            .collect();
        let path_el = elements(f).find(|c| matches!(tag(*c), "GeometryPath" | "FunctionBasedPath"));
        let Some(p) = path_el else {
            return Err(self
                .cx
                .err(f, path, "no <GeometryPath> or <FunctionBasedPath>"));
        };
        let ppath = format!("{path}/{}", tag(p));
        let mpath = if tag(p) == "GeometryPath" {
            self.geometry_path(p, &ppath)?
        } else {
            self.function_based_path(p, &ppath)?
        };
        Ok(OsimMuscle {
            name: name_of(f).to_string(),
            element: path.to_string(),
            class: class.to_string(),
            max_isometric_force,
            optimal_fiber_length,
            tendon_slack_length,
            pennation_angle_at_optimal,
            max_contraction_velocity,
            activation_time_constant,
            deactivation_time_constant,
            fmax_tendon_strain,
            path: mpath,
            applies,
            defaulted,
        })
    }

    fn geometry_path(&mut self, p: Node<'a, 'i>, path: &str) -> R<OsimPath> {
        let cx = self.cx;
        let set = cx.required(p, "PathPointSet", path)?;
        let spath = format!("{path}/PathPointSet");
        let objects = cx.required(set, "objects", &spath)?;
        let mut points = Vec::new();
        for pt in elements(objects) {
            let name = name_of(pt).to_string();
            let ppath = format!("{spath}/{}[{name}]", tag(pt));
            let frame = cx.required(pt, "socket_parent_frame", &ppath)?;
            let body = self.body_of(frame, &format!("{ppath}/socket_parent_frame"))?;
            let point = match tag(pt) {
                "PathPoint" => {
                    let l = cx.required(pt, "location", &ppath)?;
                    OsimPathPoint::Fixed {
                        name,
                        body,
                        location: cx.fixed(l, &format!("{ppath}/location"))?,
                    }
                }
                "ConditionalPathPoint" => {
                    let l = cx.required(pt, "location", &ppath)?;
                    let location = cx.fixed(l, &format!("{ppath}/location"))?;
                    let c = cx.required(pt, "socket_coordinate", &ppath)?;
                    let coordinate = last_component(cx.text(c)).to_string();
                    if coordinate.is_empty() {
                        return Err(cx.err(
                            c,
                            &format!("{ppath}/socket_coordinate"),
                            "no coordinate named",
                        ));
                    }
                    let range = self.fixed_or(pt, "range", &ppath, [0.0, 0.0])?;
                    OsimPathPoint::Conditional {
                        name,
                        body,
                        location,
                        coordinate,
                        range,
                    }
                }
                "MovingPathPoint" => {
                    let mut axis = |s: &str, l: &str| -> R<PointAxis> {
                        let coordinate = cx
                            .child(pt, s)
                            .map(|c| last_component(cx.text(c)).to_string())
                            .filter(|c| !c.is_empty());
                        let lpath = format!("{ppath}/{l}");
                        let function = match cx.child(pt, l) {
                            Some(w) => function(cx, single_element(cx, w, &lpath)?, &lpath)?,
                            None => {
                                self.defaulted.push(lpath);
                                OsimFunction::Constant(0.0)
                            }
                        };
                        Ok(PointAxis {
                            coordinate,
                            function,
                        })
                    };
                    let x = axis("socket_x_coordinate", "x_location")?;
                    let y = axis("socket_y_coordinate", "y_location")?;
                    let z = axis("socket_z_coordinate", "z_location")?;
                    if x.coordinate != y.coordinate || x.coordinate != z.coordinate {
                        return Err(cx.err(
                            pt,
                            &ppath,
                            "the x, y and z components name different coordinates; OpenSim requires \
                             x_coordinate == y_coordinate == z_coordinate (MovingPathPoint.cpp)",
                        ));
                    }
                    OsimPathPoint::Moving {
                        name,
                        body,
                        x,
                        y,
                        z,
                    }
                }
                other => {
                    return Err(cx.err(
                        pt,
                        &ppath,
                        format!(
                            "path point class {other} is not read; the supported classes are \
                             PathPoint, ConditionalPathPoint, MovingPathPoint"
                        ),
                    ))
                }
            };
            points.push(point);
        }
        let mut wrap_objects = Vec::new();
        if let Some(w) = cx
            .child(p, "PathWrapSet")
            .and_then(|w| cx.child(w, "objects"))
        {
            for pw in elements(w) {
                let wpath = format!("{path}/PathWrapSet/{}[{}]", tag(pw), name_of(pw));
                let o = cx.required(pw, "wrap_object", &wpath)?;
                wrap_objects.push(cx.text(o).to_string());
            }
        }
        Ok(OsimPath::Geometry {
            points,
            wrap_objects,
        })
    }

    fn function_based_path(&mut self, p: Node<'a, 'i>, path: &str) -> R<OsimPath> {
        let cx = self.cx;
        let cp = cx.required(p, "coordinate_paths", path)?;
        let coordinates: Vec<String> = cx
            .text(cp)
            .split_whitespace()
            .map(|s| last_component(s).to_string())
            .collect();
        let lf = cx.required(p, "length_function", path)?;
        let lpath = format!("{path}/length_function");
        let f = single_element(cx, lf, &lpath)?;
        let fpath = format!("{lpath}/{}", tag(f));
        if tag(f) != "MultivariatePolynomialFunction" {
            return Err(cx.err(
                f,
                &fpath,
                format!(
                    "length function class {}: only MultivariatePolynomialFunction is read",
                    tag(f)
                ),
            ));
        }
        let coefficients = cx.numbers(
            cx.required(f, "coefficients", &fpath)?,
            &format!("{fpath}/coefficients"),
        )?;
        let int = |t: &str| -> R<usize> {
            let e = cx.required(f, t, &fpath)?;
            cx.text(e).parse::<usize>().map_err(|_| {
                cx.err(
                    e,
                    &format!("{fpath}/{t}"),
                    format!("\"{}\" is not a non-negative integer", cx.text(e)),
                )
            })
        };
        let dimension = int("dimension")?;
        let order = int("order")?;
        if dimension != coordinates.len() {
            return Err(cx.err(
                f,
                &fpath,
                format!(
                    "dimension {dimension} but {} coordinate paths",
                    coordinates.len()
                ),
            ));
        }
        let want = dimension
            .checked_add(order)
            .and_then(|n| binomial(n, order));
        if want != Some(coefficients.len()) {
            let want = want.map_or("more than can be stored".to_string(), |w| w.to_string());
            return Err(cx.err(
                f,
                &format!("{fpath}/coefficients"),
                format!(
                    "{} coefficients; dimension {dimension} and order {order} need {want}",
                    coefficients.len()
                ),
            ));
        }
        let unread = ["moment_arm_functions", "lengthening_speed_function"]
            .into_iter()
            .filter(|t| cx.child(p, t).is_some_and(|e| elements(e).next().is_some()))
            .map(String::from)
            .collect();
        Ok(OsimPath::FunctionBased {
            coordinates,
            order,
            coefficients,
            unread,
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

/// The one element inside a property element (`<x_location><SimmSpline/>`).
fn single_element<'a, 'i>(cx: Cx<'a, 'i>, w: Node<'a, 'i>, path: &str) -> R<Node<'a, 'i>> {
    let mut it = elements(w);
    match (it.next(), it.next()) {
        (Some(f), None) => Ok(f),
        (None, _) => Err(cx.err(
            w,
            path,
            format!("no function inside; expected one of {FUNCTION_CLASSES}"),
        )),
        (Some(_), Some(_)) => Err(cx.err(
            w,
            path,
            "more than one element inside; expected one function",
        )),
    }
}

/// A function element (its tag is the class); `path` is its parent's path.
fn function<'a, 'i>(cx: Cx<'a, 'i>, f: Node<'a, 'i>, parent: &str) -> R<OsimFunction> {
    let class = tag(f);
    let path = format!("{parent}/{class}");
    let num = |t: &str, default: f64| -> R<f64> {
        match cx.child(f, t) {
            Some(c) => cx.number(c, &format!("{path}/{t}"), cx.text(c), t),
            None => Ok(default),
        }
    };
    let list = |t: &str| -> R<Vec<f64>> {
        match cx.child(f, t) {
            Some(c) => cx.numbers(c, &format!("{path}/{t}")),
            None => Ok(Vec::new()),
        }
    };
    let out = match class {
        // Defaults: Constant.cpp value 0; LinearFunction.cpp [1, 0];
        // PolynomialFunction.h {1}; MultiplierFunction.cpp scale 1.
        "Constant" => OsimFunction::Constant(num("value", 0.0)?),
        "LinearFunction" => {
            let c = match cx.child(f, "coefficients") {
                Some(_) => list("coefficients")?,
                None => vec![1.0, 0.0],
            };
            if c.len() != 2 {
                return Err(cx.err(
                    f,
                    &format!("{path}/coefficients"),
                    format!(
                        "{} coefficients; a LinearFunction has 2 (slope, intercept)",
                        c.len()
                    ),
                ));
            }
            OsimFunction::Linear {
                slope: c[0],
                intercept: c[1],
            }
        }
        "PolynomialFunction" => match cx.child(f, "coefficients") {
            Some(_) => OsimFunction::Polynomial(list("coefficients")?),
            None => OsimFunction::Polynomial(vec![1.0]),
        },
        "SimmSpline" | "NaturalCubicSpline" | "natCubicSpline" => {
            let (x, y) = (list("x")?, list("y")?);
            if class == "SimmSpline" {
                OsimFunction::SimmSpline { x, y }
            } else {
                OsimFunction::NaturalCubicSpline { x, y }
            }
        }
        "MultiplierFunction" => {
            let w = cx.required(f, "function", &path)?;
            let inner_path = format!("{path}/function");
            let inner = function(cx, single_element(cx, w, &inner_path)?, &inner_path)?;
            OsimFunction::Multiplier {
                scale: num("scale", 1.0)?,
                inner: Box::new(inner),
            }
        }
        other => {
            return Err(cx.err(
                f,
                &path,
                format!(
                "function class {other} is not read; the supported classes are {FUNCTION_CLASSES}"
            ),
            ))
        }
    };
    out.curve().map_err(|e| cx.err(f, &path, e))?;
    Ok(out)
}

/// Every body and coordinate a joint, path point or constraint names must
/// exist.
fn check_references(m: &OsimModel, file: &str) -> R<()> {
    let body_ok = |b: &str| b == "ground" || m.body(b).is_some();
    let coord_ok = |c: &str| m.coordinate(c).is_some();
    for j in &m.joints {
        for (side, f) in [
            ("socket_parent_frame", &j.parent),
            ("socket_child_frame", &j.child),
        ] {
            if !body_ok(&f.body) {
                return Err(error(
                    file,
                    &format!("{}/{side}", j.element),
                    format!("body {} is not in the BodySet", f.body),
                ));
            }
        }
    }
    for mu in &m.muscles {
        if let OsimPath::Geometry { points, .. } = &mu.path {
            for p in points {
                let (class, name, body, coords): (&str, &str, &str, Vec<&str>) = match p {
                    OsimPathPoint::Fixed { name, body, .. } => ("PathPoint", name, body, vec![]),
                    OsimPathPoint::Conditional {
                        name,
                        body,
                        coordinate,
                        ..
                    } => ("ConditionalPathPoint", name, body, vec![coordinate]),
                    OsimPathPoint::Moving {
                        name,
                        body,
                        x,
                        y,
                        z,
                    } => (
                        "MovingPathPoint",
                        name,
                        body,
                        [x, y, z]
                            .iter()
                            .filter_map(|a| a.coordinate.as_deref())
                            .collect(),
                    ),
                };
                let el = format!("{}/GeometryPath/PathPointSet/{class}[{name}]", mu.element);
                if !body_ok(body) {
                    return Err(error(
                        file,
                        &el,
                        format!("body {body} is not in the BodySet"),
                    ));
                }
                for c in coords {
                    if !coord_ok(c) {
                        return Err(error(
                            file,
                            &el,
                            format!("coordinate {c} is not a coordinate of any joint"),
                        ));
                    }
                }
            }
        }
        if let OsimPath::FunctionBased { coordinates, .. } = &mu.path {
            for c in coordinates {
                if !coord_ok(c) {
                    return Err(error(
                        file,
                        &format!("{}/FunctionBasedPath/coordinate_paths", mu.element),
                        format!("coordinate {c} is not a coordinate of any joint"),
                    ));
                }
            }
        }
    }
    for c in &m.coupler_constraints {
        for n in c.independent.iter().chain(std::iter::once(&c.dependent)) {
            if !coord_ok(n) {
                return Err(error(
                    file,
                    &format!("/constraintset/{}", c.name),
                    format!("coordinate {n} is not a coordinate of any joint"),
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monomials_in_opensim_order() {
        // The table of MultivariatePolynomialFunction.h (3 variables, order 3).
        let e = monomial_exponents(3, 3);
        assert_eq!(e.len(), 20);
        assert_eq!(binomial(6, 3), Some(20));
        assert_eq!(binomial(5, 0), Some(1));
        assert_eq!(binomial(usize::MAX, 3), None);
        assert_eq!(e[0], vec![0, 0, 0]);
        assert_eq!(e[1], vec![0, 0, 1]);
        assert_eq!(e[3], vec![0, 0, 3]);
        assert_eq!(e[4], vec![0, 1, 0]);
        assert_eq!(e[6], vec![0, 1, 2]);
        assert_eq!(e[9], vec![0, 3, 0]);
        assert_eq!(e[10], vec![1, 0, 0]);
        assert_eq!(e[15], vec![1, 2, 0]);
        assert_eq!(e[19], vec![3, 0, 0]);
        assert_eq!(monomial_exponents(3, 5).len(), 56);
    }
}
