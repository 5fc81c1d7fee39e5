//! The muscles of the leg: their paths as colloc's (fixed, conditional and
//! moving points on the segments, or a polynomial of the joint angles),
//! the paper's constants (`paper.rs`), the groups of `--muscles` lumped
//! (`groups.rs`), and the notes that name the muscles each approximation
//! of the chain touches.

use crate::interop::opensim::osim::{
    OsimFunction, OsimModel, OsimMuscle, OsimPath, OsimPathPoint, PointAxis,
};
use crate::problem::schema::{
    ActiveRangeSpec, MovingPointSpec, MuscleSpec, PathPointSpec, PathPolynomialSpec,
};

use super::chain::Leg;
use super::groups::{self, lump, parse_selection, Entry};
use super::paper;
use super::planar::Placement;
use super::planar::{function_spec, local_point, mat_vec, xy};
use super::{fail, ImportArgs, ImportError};

/// The imported muscles, the parsed `--muscles` and, when it lumps groups,
/// the members' own specs (to measure what the lumping costs).
pub(super) struct Muscles {
    pub muscles: Vec<MuscleSpec>,
    pub selection: Option<Vec<Entry>>,
    pub lumped_from: Option<Vec<MuscleSpec>>,
}

/// What the paths are read against: the leg, its joints' names, the hip
/// centre in the pelvis, and (`--hold motion`) the thigh's held turn.
struct Context<'a> {
    model: &'a OsimModel,
    model_label: &'a str,
    leg: &'a Leg<'a>,
    joint_names: Vec<String>,
    hip_in_pelvis: [f64; 2],
    hip_turn: Option<[[f64; 3]; 3]>,
    /// The hip centre's lateral (z) coordinate.
    hip_lateral: f64,
}

/// A geometry path on the leg's bodies, or the first body off the leg.
enum OnLeg {
    Path {
        points: Vec<PathPointSpec>,
        segments: Vec<usize>,
        lumped: Vec<String>,
    },
    Off(String),
}

/// The muscles of `side` (or of `--muscles`) whose paths lie on the leg.
pub(super) fn muscles(
    model: &OsimModel,
    model_label: &str,
    side: &str,
    leg: &Leg,
    hip_turn: Option<[[f64; 3]; 3]>,
    args: &ImportArgs,
    notes: &mut Vec<String>,
) -> Result<Muscles, ImportError> {
    let selection = match &args.muscles {
        Some(entries) => Some(parse_selection(entries, model, model_label)?),
        None => None,
    };
    let wanted: Option<Vec<String>> = selection
        .as_ref()
        .map(|s| s.iter().flat_map(|e| e.members.iter().cloned()).collect());
    let suffix = format!("_{side}");
    let cx = Context::new(model, model_label, leg, hip_turn);
    let mut muscles = Vec::new();
    let mut skipped = Vec::new();
    let mut crossing: Vec<groups::Crossing> = Vec::new();
    let selected = |m: &&OsimMuscle| match &wanted {
        Some(w) => w.contains(&m.name),
        None => m.name.ends_with(&suffix),
    };
    for m in model.muscles.iter().filter(selected) {
        match &m.path {
            OsimPath::Geometry {
                points,
                wrap_objects,
            } => {
                if !wrap_objects.is_empty() {
                    notes.push(format!(
                        "{}: wrapping over {} is not computed by colloc: the path goes straight between its points",
                        m.element,
                        wrap_objects.join(", ")
                    ));
                }
                match cx.geometry_path(m, points)? {
                    OnLeg::Path {
                        points,
                        segments,
                        lumped,
                    } => {
                        muscles.push(paper::muscle(m, points, notes));
                        crossing.push((m.name.clone(), segments, lumped));
                    }
                    OnLeg::Off(b) => skipped.push(format!("{} (a point on {b})", m.name)),
                }
            }
            OsimPath::FunctionBased {
                coordinates,
                order,
                coefficients,
                unread,
            } => {
                let (spec, segments) =
                    cx.polynomial_path(m, coordinates, *order, coefficients, unread, notes)?;
                muscles.push(spec);
                crossing.push((m.name.clone(), segments, Vec::new()));
            }
        }
    }
    let lumped_from = match &selection {
        Some(sel) => lump_groups(sel, model, &mut muscles, &mut crossing, &skipped)?,
        None => None,
    };
    approximation_notes(leg, &crossing, notes);
    if !skipped.is_empty() {
        notes.push(format!(
            "muscles with points off the leg, not imported: {}",
            skipped.join(", ")
        ));
    }
    if muscles.is_empty() {
        return fail(format!(
            "{model_label}: no muscle of side {side} lies on the leg's bodies"
        ));
    }
    Ok(Muscles {
        muscles,
        selection,
        lumped_from,
    })
}

/// Lumped groups (--muscles GROUP=A+B): one muscle each, in the place of
/// its first member; the notes name the groups. The members' own specs are
/// returned to measure what the lumping costs (after the file is built);
/// None when no entry is a group.
fn lump_groups(
    sel: &[Entry],
    model: &OsimModel,
    muscles: &mut Vec<MuscleSpec>,
    crossing: &mut Vec<groups::Crossing>,
    skipped: &[String],
) -> Result<Option<Vec<MuscleSpec>>, ImportError> {
    if !sel.iter().any(|e| e.grouped) {
        return Ok(None);
    }
    for e in sel.iter().filter(|e| e.grouped) {
        if let Some(off) = e
            .members
            .iter()
            .find(|n| !muscles.iter().any(|m: &MuscleSpec| m.name == **n))
        {
            return fail(format!(
                "--muscles: group `{}`: member `{off}` is not on the leg ({}), so it cannot be lumped",
                e.name,
                skipped
                    .iter()
                    .find(|s| s.starts_with(&format!("{off} (")))
                    .map(String::as_str)
                    .unwrap_or("not imported")
            ));
        }
    }
    let (grouped, grouped_crossing) = lump(sel, model, muscles, crossing)?;
    *crossing = grouped_crossing;
    Ok(Some(std::mem::replace(muscles, grouped)))
}

/// Which muscles each approximation touches (--hold, --oblique-as-z, joints
/// lumped below the foot at their defaults): named, measured in
/// docs/import.md.
fn approximation_notes(leg: &Leg, crossing: &[groups::Crossing], notes: &mut Vec<String>) {
    for (k, c) in leg.chain.iter().enumerate() {
        if c.approximated.is_empty() {
            continue;
        }
        let names: Vec<&str> = crossing
            .iter()
            .filter(|(_, segs, _)| segs.iter().any(|&s| s <= k) && segs.iter().any(|&s| s > k))
            .map(|(n, _, _)| n.as_str())
            .collect();
        notes.push(format!(
            "{}: {}: the lengths and moment arms differ from OpenSim's for the muscles crossing it ({}): {}",
            c.joint.element,
            c.approximated.join("; "),
            names.len(),
            if names.is_empty() { "none".to_string() } else { names.join(", ") }
        ));
    }
    let mut lumped_coords: Vec<&String> = crossing.iter().flat_map(|(_, _, l)| l).collect();
    lumped_coords.sort();
    lumped_coords.dedup();
    for coord in lumped_coords {
        let names: Vec<&str> = crossing
            .iter()
            .filter(|(_, _, l)| l.contains(coord))
            .map(|(n, _, _)| n.as_str())
            .collect();
        notes.push(format!(
            "{coord} held at its default value (a joint lumped into the foot): exact where the trial's {coord} equals it; the muscles with points beyond it ({}): {}",
            names.len(),
            names.join(", ")
        ));
    }
}

fn body_of(pt: &OsimPathPoint) -> &str {
    match pt {
        OsimPathPoint::Fixed { body, .. }
        | OsimPathPoint::Conditional { body, .. }
        | OsimPathPoint::Moving { body, .. } => body,
    }
}

impl<'a> Context<'a> {
    fn new(
        model: &'a OsimModel,
        model_label: &'a str,
        leg: &'a Leg<'a>,
        hip_turn: Option<[[f64; 3]; 3]>,
    ) -> Self {
        let thigh = &leg.chain[0].joint.child;
        Context {
            model,
            model_label,
            leg,
            joint_names: leg.chain.iter().map(|c| c.joint.name.clone()).collect(),
            hip_in_pelvis: leg.hip_in_pelvis(),
            hip_turn,
            hip_lateral: leg.place(&thigh.body).expect("the thigh is placed").lateral
                + thigh.translation[2],
        }
    }

    /// Which joint of the chain `c` is the angle of.
    fn joint_of_coordinate(&self, c: &str) -> Option<usize> {
        self.leg.chain.iter().position(|j| j.coordinate == c)
    }

    /// OpenSim evaluates a MovingPathPoint at its coordinate clamped to the
    /// coordinate's range: the point's range_rad.
    fn coordinate_range(&self, c: &str) -> Result<[f64; 2], ImportError> {
        let (j, k) = self.model.coordinate(c).ok_or_else(|| {
            ImportError(format!(
                "{}: no coordinate {c} in the model",
                self.model_label
            ))
        })?;
        if !(k.range[0].is_finite() && k.range[1].is_finite() && k.range[0] < k.range[1]) {
            return fail(format!(
                "{}/coordinates/{c}: range {:?}: expected finite lo < hi (a MovingPathPoint is evaluated at its coordinate clamped to it)",
                j.element, k.range
            ));
        }
        Ok(k.range)
    }

    /// A FunctionBasedPath: the muscle with its length polynomial, and the
    /// segments on either side of the joints it is a function of.
    fn polynomial_path(
        &self,
        m: &OsimMuscle,
        coordinates: &[String],
        order: usize,
        coefficients: &[f64],
        unread: &[String],
        notes: &mut Vec<String>,
    ) -> Result<(MuscleSpec, Vec<usize>), ImportError> {
        let el = format!("{}/FunctionBasedPath", m.element);
        if !unread.is_empty() {
            notes.push(format!(
                "{el}: its {} not read: colloc's moment arms and lengthening speed are the length function's derivatives, where OpenSim uses those functions",
                unread.join(" and ")
            ));
        }
        let chain = &self.leg.chain;
        let mut joints = Vec::new();
        let mut on_segments = Vec::new();
        for c in coordinates {
            let Some(ji) = self.joint_of_coordinate(c) else {
                return fail(format!(
                    "{el}: a function of {c}, which is not the angle of a joint of the leg ({})",
                    chain
                        .iter()
                        .map(|j| j.coordinate.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
            };
            joints.push(chain[ji].joint.name.clone());
            on_segments.extend([ji, ji + 1]);
        }
        let mut spec = paper::muscle(m, Vec::new(), notes);
        spec.path_polynomial = Some(PathPolynomialSpec {
            joints,
            order,
            coefficients: coefficients.to_vec(),
        });
        if let Some(s) = &mut spec.source {
            s.push_str(&format!(
                "; length: {el}, a MultivariatePolynomialFunction of {} of order {order}",
                coordinates.join(", ")
            ));
        }
        Ok((spec, on_segments))
    }

    /// A muscle between the pelvis and the thigh only (no moving point on
    /// the thigh): with --hold motion its thigh points turn with the held
    /// hip rotations (exact).
    fn between_pelvis_and_thigh(&self, points: &[OsimPathPoint]) -> bool {
        let segs: Vec<Option<&str>> = points
            .iter()
            .map(|pt| self.leg.place(body_of(pt)).map(|p| p.segment.as_str()))
            .collect();
        segs.iter().all(|s| matches!(s, Some("pelvis" | "thigh")))
            && segs.contains(&Some("thigh"))
            && !points.iter().any(|pt| {
                matches!(pt, OsimPathPoint::Moving { .. })
                    && self
                        .leg
                        .place(body_of(pt))
                        .is_some_and(|p| p.segment == "thigh")
            })
    }

    /// A GeometryPath's points in their segments, the segments they lie on
    /// and the coordinates of joints lumped at their defaults below them;
    /// or the first body off the leg.
    fn geometry_path(
        &self,
        m: &OsimMuscle,
        points: &[OsimPathPoint],
    ) -> Result<OnLeg, ImportError> {
        let turn = self
            .hip_turn
            .filter(|_| self.between_pelvis_and_thigh(points));
        let mut path = Vec::new();
        let mut on_segments = Vec::new();
        let mut on_lumped = Vec::new();
        for (k, pt) in points.iter().enumerate() {
            let body = body_of(pt);
            let Some(p) = self.leg.place(body) else {
                return Ok(OnLeg::Off(body.to_string()));
            };
            on_segments.push(
                ["pelvis", "thigh", "shank", "foot"]
                    .iter()
                    .position(|s| *s == p.segment)
                    .expect("a placed body is on a segment"),
            );
            on_lumped.extend(p.lumped_at_default.iter().cloned());
            path.push(self.path_point(m, k, pt, p, turn.as_ref())?);
        }
        Ok(OnLeg::Path {
            points: path,
            segments: on_segments,
            lumped: on_lumped,
        })
    }

    /// Point `k` of `m`'s path, on the body placed at `p`; a point on the
    /// thigh turned by `turn` (--hold motion).
    fn path_point(
        &self,
        m: &OsimMuscle,
        k: usize,
        pt: &OsimPathPoint,
        p: &Placement,
        turn: Option<&[[f64; 3]; 3]>,
    ) -> Result<PathPointSpec, ImportError> {
        let name = match pt {
            OsimPathPoint::Fixed { name, .. }
            | OsimPathPoint::Conditional { name, .. }
            | OsimPathPoint::Moving { name, .. } => name,
        };
        let el = format!("{}/path point {} ({name})", m.element, k + 1);
        let mut spec = match pt {
            OsimPathPoint::Fixed { location, .. } | OsimPathPoint::Conditional { location, .. } => {
                PathPointSpec {
                    segment: p.segment.clone(),
                    point_m: local_point(p, xy(location), &self.hip_in_pelvis),
                    lateral_m: p.lateral + location[2],
                    moving: None,
                    active_when: None,
                    source: Some(el.clone()),
                }
            }
            OsimPathPoint::Moving { x, y, z, .. } => self.moving_point([x, y, z], p, &el)?,
        };
        if let OsimPathPoint::Conditional {
            coordinate, range, ..
        } = pt
        {
            let Some(ji) = self.joint_of_coordinate(coordinate) else {
                return fail(format!(
                    "{el}: conditional on {coordinate}, which is not a joint of the leg"
                ));
            };
            spec.active_when = Some(ActiveRangeSpec {
                joint: self.joint_names[ji].clone(),
                range_rad: *range,
            });
            spec.source = Some(format!("{el}, a ConditionalPathPoint on {coordinate}"));
        }
        if let (Some(r), "thigh") = (turn, p.segment.as_str()) {
            let v = [
                spec.point_m[0],
                spec.point_m[1],
                spec.lateral_m - self.hip_lateral,
            ];
            let w = mat_vec(r, &v);
            spec.point_m = [w[0], w[1]];
            spec.lateral_m = self.hip_lateral + w[2];
            if let Some(src) = &mut spec.source {
                src.push_str(", turned by the hip's held rotations (--hold motion)");
            }
        }
        Ok(spec)
    }

    /// A MovingPathPoint: x and y functions of one joint angle of the leg,
    /// z constant, on a body whose origin is its segment's joint.
    fn moving_point(
        &self,
        [x, y, z]: [&PointAxis; 3],
        p: &Placement,
        el: &str,
    ) -> Result<PathPointSpec, ImportError> {
        let zc = z
            .function
            .curve()
            .map_err(|e| ImportError(format!("{el}: z_location: {e}")))?;
        let z0 = zc.eval(0.0)[0];
        if z.coordinate.is_some() && !zc.is_constant() {
            return fail(format!("{el}: z_location varies with the coordinate: the point leaves the sagittal plane, not representable"));
        }
        if p.offset != [0.0, 0.0] {
            return fail(format!("{el}: a moving point on a body whose origin is not its segment's joint ({:?} m): not representable", p.offset));
        }
        let coord = x
            .coordinate
            .clone()
            .or(y.coordinate.clone())
            .ok_or_else(|| ImportError(format!("{el}: a MovingPathPoint without a coordinate")))?;
        for a in [x, y] {
            if a.coordinate.as_ref().is_some_and(|c| *c != coord) {
                return fail(format!("{el}: x and y move with different coordinates"));
            }
        }
        let Some(ji) = self.joint_of_coordinate(&coord) else {
            return fail(format!(
                "{el}: moves with {coord}, which is not a joint of the leg"
            ));
        };
        let at_zero = |f: &OsimFunction| -> Result<f64, ImportError> {
            Ok(f.curve()
                .map_err(|e| ImportError(format!("{el}: {e}")))?
                .eval(0.0)[0])
        };
        let x0 = at_zero(&x.function)?;
        let y0 = at_zero(&y.function)?;
        Ok(PathPointSpec {
            segment: p.segment.clone(),
            point_m: [x0, y0],
            lateral_m: p.lateral + z0,
            moving: Some(MovingPointSpec {
                joint: self.joint_names[ji].clone(),
                x_m: function_spec(&x.function),
                y_m: function_spec(&y.function),
                range_rad: Some(self.coordinate_range(&coord)?),
            }),
            active_when: None,
            source: Some(format!("{el}, a MovingPathPoint (z dropped)")),
        })
    }
}
