//! `--muscles GROUP=A+B+...`: several OpenSim muscles lumped into one
//! colloc muscle.
//!
//! The group's maximum isometric force is the members' sum; its optimal
//! fibre length, pennation at optimum, tendon slack length, maximum
//! contraction velocity and tendon strain at that force are the members'
//! means weighted by their forces (w_i = P_i / P). Its path is the path of
//! its strongest member (largest P; the first named on a tie), kept as
//! OpenSim has it: a real path, which `export-osim` writes and OpenSim
//! checks exactly. That path is compared with the members' force-weighted
//! mean length sum_i w_i L_i(q) and moment arms sum_i w_i r_i(q) (the arm
//! at which the members' forces, shared in proportion to P_i, act
//! together) over the motion's samples in the window: the mean difference
//! of the lengths is added to the tendon slack length (so that the group's
//! CE works at its members' mean length, not at the strongest member's),
//! and what remains, and the moment arms' difference, are written into the
//! group's `source` and a note.

use crate::interop::opensim::osim::OsimModel;
use crate::problem::schema::{MuscleSpec, ProblemFile};

use super::{fail, paper, ImportError};

/// One entry of `--muscles`: a muscle as it is, or a group of muscles.
#[derive(Debug, Clone)]
pub struct Entry {
    /// The colloc muscle's name.
    pub name: String,
    /// The OpenSim muscles it is made of (one for a plain entry).
    pub members: Vec<String>,
    /// Written GROUP=A+B (even with one member: then a renamed muscle).
    pub grouped: bool,
}

/// Which joints each muscle's points lie across: (name, segments, coordinates
/// of joints lumped at their defaults below its points).
pub type Crossing = (String, Vec<usize>, Vec<String>);

/// `--muscles` parsed and checked against the model: every member a muscle
/// of the model, named once; every entry's name distinct.
pub fn parse_selection(
    entries: &[String],
    model: &OsimModel,
    model_label: &str,
) -> Result<Vec<Entry>, ImportError> {
    let mut out: Vec<Entry> = Vec::new();
    for raw in entries {
        let entry = parse_entry(raw.trim())?;
        check_members(&entry, &out, model, model_label)?;
        if out.iter().any(|e| e.name == entry.name) {
            return fail(format!(
                "--muscles: two entries are named `{}`; each colloc muscle needs its own name",
                entry.name
            ));
        }
        out.push(entry);
    }
    // A group named as another entry's muscle would give two muscles of one name.
    for e in out.iter().filter(|e| e.grouped) {
        if let Some(o) = out
            .iter()
            .find(|o| !std::ptr::eq(*o, e) && o.members.contains(&e.name))
        {
            return fail(format!(
                "--muscles: group `{}` has the name of a muscle of entry `{}`; choose another group name",
                e.name, o.name
            ));
        }
    }
    Ok(out)
}

/// One entry of `--muscles`: NAME, or GROUP=A+B+...
fn parse_entry(item: &str) -> Result<Entry, ImportError> {
    if item.is_empty() {
        return fail("--muscles: an empty entry (two commas in a row, or one at an end); expected NAME or GROUP=A+B+...");
    }
    let Some((g, rest)) = item.split_once('=') else {
        return Ok(Entry {
            name: item.to_string(),
            members: vec![item.to_string()],
            grouped: false,
        });
    };
    let g = g.trim();
    if g.is_empty() {
        return fail(format!(
            "--muscles: `{item}`: a group without a name; expected GROUP=A+B+..."
        ));
    }
    if rest.trim().is_empty() {
        return fail(format!(
            "--muscles: group `{g}` has no members; expected {g}=A+B+..."
        ));
    }
    let members: Vec<String> = rest.split('+').map(|m| m.trim().to_string()).collect();
    if members.iter().any(|m| m.is_empty() || m.contains('=')) {
        return fail(format!(
            "--muscles: group `{g}`: `{rest}` is not a list of muscle names joined by +"
        ));
    }
    Ok(Entry {
        name: g.to_string(),
        members,
        grouped: true,
    })
}

/// Every member of `entry` a muscle of the model, and in no entry before
/// it (`out`) nor twice in it.
fn check_members(
    entry: &Entry,
    out: &[Entry],
    model: &OsimModel,
    model_label: &str,
) -> Result<(), ImportError> {
    for m in &entry.members {
        if model.muscle(m).is_none() {
            let what = if entry.grouped {
                format!("group `{}`: no muscle `{m}`", entry.name)
            } else {
                format!("no muscle `{m}`")
            };
            return fail(format!(
                "--muscles: {what} in {model_label}; its muscles: {}",
                model
                    .muscles
                    .iter()
                    .map(|m| m.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
        let before = out
            .iter()
            .chain(std::iter::once(entry))
            .flat_map(|e| e.members.iter().map(move |n| (e, n)))
            .filter(|(_, n)| *n == m)
            .map(|(e, _)| e.name.clone())
            .collect::<Vec<_>>();
        if before.len() > 1 {
            return fail(format!(
                "--muscles: `{m}` is named more than once (in {}); each OpenSim muscle belongs to one entry",
                before
                    .iter()
                    .map(|n| format!("`{n}`"))
                    .collect::<Vec<_>>()
                    .join(" and ")
            ));
        }
    }
    Ok(())
}

/// The members' force weights P_i / P and the index of the path's member
/// (the largest P, the first named on a tie).
fn weights(e: &Entry, model: &OsimModel) -> (Vec<f64>, usize) {
    let p: Vec<f64> = e
        .members
        .iter()
        .map(|n| model.muscle(n).expect("checked").max_isometric_force)
        .collect();
    let total: f64 = p.iter().sum();
    let mut rep = 0;
    for (k, v) in p.iter().enumerate() {
        if *v > p[rep] {
            rep = k;
        }
    }
    (p.iter().map(|v| v / total).collect(), rep)
}

/// The muscles with each group in the place of its first member (in the
/// model's order), and their crossings.
pub fn lump(
    sel: &[Entry],
    model: &OsimModel,
    muscles: &[MuscleSpec],
    crossing: &[Crossing],
) -> Result<(Vec<MuscleSpec>, Vec<Crossing>), ImportError> {
    let mut out = Vec::new();
    let mut out_crossing = Vec::new();
    for (m, c) in muscles.iter().zip(crossing) {
        let e = sel
            .iter()
            .find(|e| e.members.contains(&m.name))
            .expect("only selected muscles are imported");
        if !e.grouped {
            out.push(m.clone());
            out_crossing.push(c.clone());
            continue;
        }
        if out.iter().any(|o: &MuscleSpec| o.name == e.name) {
            continue;
        }
        out.push(group_spec(e, model, muscles)?);
        let mut segs = Vec::new();
        let mut lumped = Vec::new();
        for (_, s, l) in crossing.iter().filter(|(n, _, _)| e.members.contains(n)) {
            segs.extend(s.iter().copied());
            lumped.extend(l.iter().cloned());
        }
        segs.sort();
        segs.dedup();
        lumped.sort();
        lumped.dedup();
        out_crossing.push((e.name.clone(), segs, lumped));
    }
    Ok((out, out_crossing))
}

fn group_spec(
    e: &Entry,
    model: &OsimModel,
    muscles: &[MuscleSpec],
) -> Result<MuscleSpec, ImportError> {
    let (w, rep) = weights(e, model);
    let members: Vec<_> = e
        .members
        .iter()
        .map(|n| model.muscle(n).expect("checked"))
        .collect();
    let mean = |f: &dyn Fn(&crate::interop::opensim::osim::OsimMuscle) -> f64| -> f64 {
        members.iter().zip(&w).map(|(m, w)| w * f(m)).sum()
    };
    let mut g = members[rep].clone();
    g.name = e.name.clone();
    g.max_isometric_force = members.iter().map(|m| m.max_isometric_force).sum();
    g.optimal_fiber_length = mean(&|m| m.optimal_fiber_length);
    g.pennation_angle_at_optimal = mean(&|m| m.pennation_angle_at_optimal);
    g.tendon_slack_length = mean(&|m| m.tendon_slack_length);
    g.max_contraction_velocity = mean(&|m| m.max_contraction_velocity);
    // Members without a FmaxTendonStrain (Millard, DeGroote) at their
    // classes' 0.049, as paper::muscle takes them.
    g.fmax_tendon_strain = members
        .iter()
        .any(|m| m.fmax_tendon_strain.is_some())
        .then(|| mean(&|m| m.fmax_tendon_strain.unwrap_or(0.049)));
    g.defaulted = Vec::new();
    let rep_spec = muscles
        .iter()
        .find(|m| m.name == members[rep].name)
        .expect("the members are imported");
    let constants = paper::constants_name(&e.name, &members[rep].name);
    let mut spec = paper::muscle_as(&g, constants, rep_spec.path.clone(), &mut Vec::new());
    spec.path_polynomial = rep_spec.path_polynomial.clone();
    let paper_part = spec
        .source
        .as_deref()
        .and_then(|s| s.find("b1, b2, b9, b13").map(|k| s[k..].to_string()))
        .unwrap_or_default();
    let strain = g.fmax_tendon_strain.unwrap_or(0.049);
    spec.source = Some(format!(
        "{} (--muscles {}={}): P = the sum of their max_isometric_force; optimal_fiber_length {:.6} m, \
         pennation_angle_at_optimal {:.6} rad, tendon_slack_length {:.6} m, max_contraction_velocity {:.4}, \
         tendon strain at P {:.4}: their means weighted by P_i / P; L_CE0 = optimal_fiber_length x cos(pennation); \
         SE stretch at P = strain L_SR; b11 = b13 x max_contraction_velocity / cos^2(pennation), b12 = 0.33 b11 / (1 + b13); \
         L0 = L_CE0 + L_SR; A = P / 0.3 MPa. Path: {}'s ({}, the largest force). {paper_part}",
        group_members(e, model, &w),
        e.name,
        e.members.join("+"),
        g.optimal_fiber_length,
        g.pennation_angle_at_optimal,
        g.tendon_slack_length,
        g.max_contraction_velocity,
        strain,
        members[rep].name,
        members[rep].element,
    ));
    Ok(spec)
}

/// "a group of A (/forceset/A, 1000 N, weight 0.4), B (...)".
fn group_members(e: &Entry, model: &OsimModel, w: &[f64]) -> String {
    format!(
        "a group of {} OpenSim muscles, {}",
        e.members.len(),
        e.members
            .iter()
            .zip(w)
            .map(|(n, w)| {
                let m = model.muscle(n).expect("checked");
                format!(
                    "{n} ({}, {} N, weight {w:.4})",
                    m.element, m.max_isometric_force
                )
            })
            .collect::<Vec<_>>()
            .join(", ")
    )
}

/// What each group's path costs, over the window's motion samples: the
/// largest |L_group - sum_i w_i L_i| and, per joint, the largest
/// |r_group - sum_i w_i r_i|, m; colloc's geometry of each member (`file`
/// with the members in place of the groups). Written into the group's
/// `source` and a note.
pub fn measure(
    file: &mut ProblemFile,
    sel: &[Entry],
    model: &OsimModel,
    members: Vec<MuscleSpec>,
) -> Result<(), ImportError> {
    let mut probe = file.clone();
    probe.muscles = members;
    let m = crate::problem::model_of(&probe).map_err(|e| {
        ImportError(format!(
            "--muscles: the members' geometry does not build: {e}"
        ))
    })?;
    let joints: Vec<String> = file.joints.iter().map(|j| j.name.clone()).collect();
    let tf = file.grid.tf_s;
    let rows: Vec<usize> = (0..file.reference.time_s.len())
        .filter(|&i| (0.0..=tf).contains(&file.reference.time_s[i]))
        .collect();
    for e in sel.iter().filter(|e| e.grouped) {
        let (w, rep) = weights(e, model);
        let idx: Vec<usize> = e
            .members
            .iter()
            .map(|n| {
                probe
                    .muscles
                    .iter()
                    .position(|m| m.name == *n)
                    .expect("members are imported")
            })
            .collect();
        let (diff, dr) = differences(&m, file, &joints, &rows, &idx, &w, rep);
        // The tendon slack length takes the mean difference, so that the
        // group's CE length L - L_SR is its members' mean on average.
        let offset = diff.iter().sum::<f64>() / diff.len().max(1) as f64;
        let dl = diff.iter().fold(0.0f64, |a, d| a.max((d - offset).abs()));
        let raw = diff.iter().fold(0.0f64, |a, d| a.max(d.abs()));
        let text = format!(
            "over the window's {} motion samples the path's length minus the members' force-weighted mean length is {:.2} mm on average (added to L_SR) and differs from that by at most {:.2} mm (at most {:.2} mm without the shift); its moment arms differ from the members' force-weighted mean by at most {} (colloc's geometry of each member)",
            rows.len(),
            offset * 1e3,
            dl * 1e3,
            raw * 1e3,
            dr.iter()
                .zip(&joints)
                .map(|(d, j)| format!("{:.2} mm ({j})", d * 1e3))
                .collect::<Vec<_>>()
                .join(", ")
        );
        let spec = file
            .muscles
            .iter_mut()
            .find(|m| m.name == e.name)
            .expect("every group is a muscle");
        let strain = spec.tendon_stretch_at_max_force_m / spec.tendon_slack_length_m;
        spec.tendon_slack_length_m += offset;
        spec.tendon_stretch_at_max_force_m = strain * spec.tendon_slack_length_m;
        spec.rest_length_m = spec.optimal_ce_length_m + spec.tendon_slack_length_m;
        if let Some(src) = &mut spec.source {
            src.push_str(&format!(
                ". Lumping: {text}; so L_SR = {:.6} m.",
                spec.tendon_slack_length_m
            ));
        }
        file.notes.push(format!(
            "--muscles {}={}: one muscle with the path of {} and the members' summed force: {text}",
            e.name,
            e.members.join("+"),
            e.members[rep]
        ));
    }
    Ok(())
}

/// Per sample `rows` of the reference: the path's length (member `rep`'s)
/// minus the members' (`idx`, weights `w`) force-weighted mean length; and
/// per joint the largest difference of the moment arms, m.
fn differences(
    m: &crate::model::Model,
    file: &ProblemFile,
    joints: &[String],
    rows: &[usize],
    idx: &[usize],
    w: &[f64],
    rep: usize,
) -> (Vec<f64>, Vec<f64>) {
    let mut diff = Vec::with_capacity(rows.len());
    let mut dr = vec![0.0f64; joints.len()];
    for &i in rows {
        let q: Vec<f64> = joints
            .iter()
            .map(|j| file.reference.angles_deg[j][i].to_radians())
            .collect();
        let kin = m.linkage.kinematics(&q);
        let states: Vec<_> = idx
            .iter()
            .map(|&k| m.muscles[k].path.evaluate(&kin))
            .collect();
        let mean_l: f64 = states.iter().zip(w).map(|(s, w)| w * s.length).sum();
        diff.push(states[rep].length - mean_l);
        for (j, d) in dr.iter_mut().enumerate() {
            let mean_r: f64 = states.iter().zip(w).map(|(s, w)| w * s.moment_arm(j)).sum();
            *d = d.max((states[rep].moment_arm(j) - mean_r).abs());
        }
    }
    (diff, dr)
}
