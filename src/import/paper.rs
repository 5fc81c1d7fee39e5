//! What an OpenSim model has no counterpart for, from Davy & Audu (1987)
//! as colloc's flagship problem uses it (docs/model.md sections 3 and 5):
//! the passive joints (Table 2), the muscles' activation, Hill, parallel
//! and heat constants (Table 1), and the flagship's objective weights and
//! solver settings. docs/import.md lists the mapping.

use crate::interop::opensim::osim::{OsimModel, OsimMuscle};
use crate::problem::schema::*;

/// Table 2 (hip, knee, ankle): k1, k2, k3, k4, theta1, theta2, damping;
/// the ankle's thetas moved to colloc's convention (0 at neutral), as the
/// flagship does.
const PASSIVE: [(&str, [f64; 7]); 3] = [
    ("hip", [2.6, 5.8, 8.7, 1.3, -0.52, 1.92, 1.09]),
    ("knee", [3.1, 5.9, 10.5, 11.8, -1.92, 0.1, 3.17]),
    ("ankle", [2.0, 5.0, 9.0, 5.0, -1.050796, 0.349204, 0.943]),
];

pub fn passive_joint(i: usize, name: &str, coordinate: &str) -> JointSpec {
    let (paper, v) = PASSIVE[i];
    JointSpec {
        name: name.to_string(),
        k1_N_m: v[0],
        k2_per_rad: v[1],
        k3_N_m: v[2],
        k4_per_rad: v[3],
        theta1_rad: v[4],
        theta2_rad: v[5],
        damping_N_m_s_per_rad: v[6],
        source: Some(format!(
            "angle: the model's coordinate {coordinate} (its sign convention); passive moment (15) and damping (16): Davy & Audu (1987) Table 2, the {paper} (no counterpart in the OpenSim model){}",
            if paper == "ankle" { "; theta1, theta2 = the paper's - pi/2 (0 at neutral), as the flagship" } else { "" }
        )),
    }
}

/// Table 1 per muscle group, as the flagship problem has them: b1, b2, b9,
/// b13, yield ratio, k5 (N), k6 (1/m), c (N s/m), density, f_A, f_m (W/kg).
const GROUPS: [(&str, &[&str], [f64; 11]); 9] = [
    (
        "iliopsoas",
        &["iliopsoas", "psoas", "iliacus"],
        [
            9.6, 0.11, 11.5, 0.25, 1.33, 5.85, 15.0, 275.0, 1000.0, 35.6, 53.4,
        ],
    ),
    (
        "hamstrings",
        &["hamstring", "semimem", "semiten", "bifemlh"],
        [
            9.6, 0.12, 11.5, 0.25, 1.33, 5.4, 15.0, 300.0, 1000.0, 35.6, 53.4,
        ],
    ),
    (
        "rectus femoris",
        &["rect_fem", "recfem"],
        [
            11.6, 0.11, 15.5, 0.23, 1.33, 8.25, 15.0, 275.0, 1000.0, 45.84, 68.76,
        ],
    ),
    (
        "gastrocnemius",
        &["gastroc", "gas"],
        [
            6.9, 0.13, 11.5, 0.21, 1.33, 1.3, 15.0, 200.0, 1000.0, 35.6, 53.4,
        ],
    ),
    (
        "biceps femoris short head",
        &["bifemsh", "bfsh"],
        [
            9.6, 0.13, 9.5, 0.22, 1.33, 1.6, 15.0, 200.0, 1000.0, 25.36, 38.04,
        ],
    ),
    (
        "vasti",
        &["vas"],
        [
            11.6, 0.14, 15.5, 0.25, 1.33, 6.8, 15.0, 200.0, 1000.0, 45.84, 68.76,
        ],
    ),
    (
        "tibialis anterior",
        &["tib_ant", "tibant"],
        [
            6.9, 0.12, 9.5, 0.24, 1.33, 6.5, 15.0, 200.0, 1000.0, 25.36, 38.04,
        ],
    ),
    (
        "soleus",
        &["soleus", "sol"],
        [
            6.9, 0.11, 9.5, 0.23, 1.33, 9.1, 15.0, 275.0, 1000.0, 25.36, 38.04,
        ],
    ),
    (
        "gluteus maximus",
        &["glut_max", "glmax"],
        [
            9.6, 0.13, 11.5, 0.24, 1.33, 5.85, 15.0, 275.0, 1000.0, 35.6, 53.4,
        ],
    ),
];

/// Stress at the maximum isometric force, Pa (the flagship's A = P / 0.3 MPa).
const SPECIFIC_TENSION_PA: f64 = 0.3e6;

/// The paper's group whose name a muscle's name contains, if any.
fn named_group(name: &str) -> Option<(String, [f64; 11])> {
    let n = name.to_ascii_lowercase();
    GROUPS
        .iter()
        .find(|(_, keys, _)| keys.iter().any(|k| n.contains(k)))
        .map(|(g, _, v)| (format!("Davy & Audu (1987) Table 1, {g}"), *v))
}

/// The name whose Table 1 group a lumped muscle takes: the group's own
/// name if it names one (`hamstrings`, `vasti`), else its path's member's.
pub fn constants_name<'a>(group: &'a str, member: &'a str) -> &'a str {
    if named_group(group).is_some() {
        group
    } else {
        member
    }
}

/// The paper's group whose name a muscle's name contains, or the mean of
/// the nine groups.
fn group(name: &str) -> (String, [f64; 11]) {
    if let Some(g) = named_group(name) {
        return g;
    }
    let mut mean = [0.0; 11];
    for (_, _, v) in GROUPS {
        for i in 0..11 {
            mean[i] += v[i] / GROUPS.len() as f64;
        }
    }
    (
        "the mean of Davy & Audu (1987) Table 1's nine groups (the name matches none of them)"
            .into(),
        mean,
    )
}

/// Tendon strain at the maximum isometric force and where it came from: a
/// Thelen2003Muscle's own `FmaxTendonStrain` (0.04 when missing), a
/// DeGrooteFregly2016Muscle's `tendon_strain_at_one_norm_force` (0.049
/// when missing), else the class's default (Millard2012 0.049; its tendon
/// curve is not read).
fn tendon_strain(m: &OsimMuscle) -> (f64, String) {
    let property = if m.class == "DeGrooteFregly2016Muscle" {
        "tendon_strain_at_one_norm_force"
    } else {
        "FmaxTendonStrain"
    };
    match m.fmax_tendon_strain {
        Some(s) => (s, format!("{}/{property}", m.element)),
        None => (
            0.049,
            format!("{}'s tendon strain at the maximum isometric force", m.class),
        ),
    }
}

pub fn muscle(m: &OsimMuscle, path: Vec<PathPointSpec>, notes: &mut Vec<String>) -> MuscleSpec {
    muscle_as(m, &m.name, path, notes)
}

/// [`muscle`] with the Table 1 constants of the group `constants_of` names.
pub fn muscle_as(
    m: &OsimMuscle,
    constants_of: &str,
    path: Vec<PathPointSpec>,
    notes: &mut Vec<String>,
) -> MuscleSpec {
    let (gsrc, v) = group(constants_of);
    let pen = m.pennation_angle_at_optimal;
    let lce0 = m.optimal_fiber_length * pen.cos();
    let lsr = m.tendon_slack_length;
    let (strain, strain_src) = tendon_strain(m);
    let b13 = v[3];
    // The fastest shortening is b11/b13 optimum CE lengths per second; the
    // model's is max_contraction_velocity optimal fibre lengths per second
    // along the fibre, 1/cos^2(pennation) of that along the line of the CE.
    let b11 = b13 * m.max_contraction_velocity / (pen.cos() * pen.cos());
    let b12 = 0.33 * b11 / (1.0 + b13);
    if !m.defaulted.is_empty() {
        notes.push(format!(
            "{}: OpenSim's class defaults taken for {}",
            m.element,
            m.defaulted.join(", ")
        ));
    }
    let e = &m.element;
    MuscleSpec {
        name: m.name.clone(),
        max_isometric_force_N: m.max_isometric_force,
        optimal_ce_length_m: lce0,
        tendon_slack_length_m: lsr,
        tendon_stretch_at_max_force_m: strain * lsr,
        active_state_rate: v[0],
        length_tension_width: v[1],
        excitation_rate_per_s: v[2],
        shortening_rate_per_s: b11,
        lengthening_rate_per_s: b12,
        hill_a_over_p0: b13,
        yield_force_ratio: v[4],
        parallel_scale_N: v[5],
        parallel_exponent_per_m: v[6],
        rest_length_m: lce0 + lsr,
        damping_N_s_per_m: v[7],
        cross_section_area_m2: m.max_isometric_force / SPECIFIC_TENSION_PA,
        density_kg_per_m3: v[8],
        activation_heat_W_per_kg: v[9],
        maintenance_heat_W_per_kg: v[10],
        path,
        path_polynomial: None,
        source: Some(format!(
            "{} {e}: P = {e}/max_isometric_force; L_CE0 = optimal_fiber_length {} m x cos(pennation_angle_at_optimal {pen}); L_SR = tendon_slack_length; \
             SE stretch at P = {strain} L_SR ({strain_src}); b11 = b13 x max_contraction_velocity {} / cos^2(pennation) \
             (the same fastest shortening), b12 = 0.33 b11 / (1 + b13); L0 = L_CE0 + L_SR; A = P / 0.3 MPa. \
             b1, b2, b9, b13, yield ratio, k5, k6, c, density and heat rates: {gsrc} (no counterpart in OpenSim's muscle)",
            m.class, m.optimal_fiber_length, m.max_contraction_velocity
        )),
    }
}

pub const HEIGHT_NOTE: &str = "not in the model: estimated as the standing hip height \
    (pelvis_ty's default value plus the hip's offset in the pelvis) / 0.530 (Winter's \
    greater-trochanter height ratio); colloc uses it for nothing but reports";

/// The subject's height estimated from the model's standing hip height.
pub fn height_from_model(model: &OsimModel) -> f64 {
    let ty = model
        .coordinate("pelvis_ty")
        .map(|(_, c)| c.default_value)
        .unwrap_or(0.95);
    let hip = model
        .joints
        .iter()
        .find(|j| j.name.starts_with("hip"))
        .map(|j| j.parent.translation[1])
        .unwrap_or(0.0);
    let h = (ty + hip) / 0.530;
    if h.is_finite() && h > 0.5 {
        h
    } else {
        1.75
    }
}

/// The flagship's objective (tools/make_problems.py: tracking dominates).
pub fn objective(n: usize) -> ObjectiveSpec {
    ObjectiveSpec {
        angle_weight: vec![1000.0; n],
        velocity_weight: Some(vec![1.0; n]),
        terminal_angle_weight: Some(vec![10.0; n]),
        terminal_velocity_weight: Some(vec![0.1; n]),
        energy_weight: 0.001,
        lengthening_energy: crate::model::energy::LengtheningEnergy::PositivePart,
        muscle_mass_length: crate::model::energy::MassLength::OptimalFibre,
        positive_part_width_W: 1.0,
        stimulation_rate_weight: 1e-4,
        acceleration_weight: None,
        source: Some(
            "the flagship problem's weights (problems/davy_audu_1987.json): the paper gives none"
                .into(),
        ),
    }
}

/// The flagship's solver settings.
pub fn solver() -> SolverSpec {
    let mut s: SolverSpec = serde_json::from_value(serde_json::json!({
        "name": "ipopt",
        "scheme": "trapezoidal",
        "muscle_dynamics": "implicit",
        "ipopt": {"tol": 1e-6, "max_iter": 1000, "mu_strategy": "adaptive", "mumps_pivot_order": 0},
        "start_stimulation": 0.02
    }))
    .expect("the flagship's solver section parses");
    s.warm_start = None;
    s
}
