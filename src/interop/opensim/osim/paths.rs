//! A muscle's properties (OpenSim's defaults where missing) and its path: a
//! GeometryPath's fixed, conditional and moving points and wrap objects, or
//! a FunctionBasedPath's MultivariatePolynomialFunction.

use roxmltree::Node;

use super::reader::ModelReader;
use super::xml::{elements, function, last_component, name_of, single_element, tag, R};
use super::{binomial, OsimFunction, OsimMuscle, OsimPath, OsimPathPoint, PointAxis};

impl<'a, 'i> ModelReader<'a, 'i> {
    pub(super) fn muscle(&mut self, f: Node<'a, 'i>, path: &str) -> R<OsimMuscle> {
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
            points.push(self.path_point(pt, &spath)?);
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

    /// A point of a PathPointSet (`spath`): a PathPoint, ConditionalPathPoint
    /// or MovingPathPoint on a body or ground.
    fn path_point(&mut self, pt: Node<'a, 'i>, spath: &str) -> R<OsimPathPoint> {
        let cx = self.cx;
        let name = name_of(pt).to_string();
        let ppath = format!("{spath}/{}[{name}]", tag(pt));
        let frame = cx.required(pt, "socket_parent_frame", &ppath)?;
        let body = self.body_of(frame, &format!("{ppath}/socket_parent_frame"))?;
        Ok(match tag(pt) {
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
                let [x, y, z] = self.moving_axes(pt, &ppath)?;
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
        })
    }

    /// A MovingPathPoint's x, y and z: each a coordinate (the same for all
    /// three, as OpenSim requires) and a function of it (0 when missing).
    fn moving_axes(&mut self, pt: Node<'a, 'i>, ppath: &str) -> R<[PointAxis; 3]> {
        let cx = self.cx;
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
                ppath,
                "the x, y and z components name different coordinates; OpenSim requires \
                 x_coordinate == y_coordinate == z_coordinate (MovingPathPoint.cpp)",
            ));
        }
        Ok([x, y, z])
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
