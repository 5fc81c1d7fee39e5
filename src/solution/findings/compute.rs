//! Findings: the paper's qualitative claims (docs/model.md section 10), each
//! computed from a dynamic solution so a run says how far it agrees.

use super::{Claim, Findings, MuscleFindings, NegativeForce, TrackingFindings};
use crate::solution::{Named, Solution};

/// A stimulation above this counts as active.
pub const ACTIVE: f64 = 0.05;

/// Net metabolic cost of walking at 1.3 m/s, W/kg of body mass (Doke,
/// Donelan & Kuo 2005, J Exp Biol 208:439-445: 2.8 +- 0.8 W/kg).
pub const WALKING_NET_W_PER_KG: f64 = 2.8;
/// Share of walking's muscular cost spent on leg swing, both legs
/// (Umberger 2010, J R Soc Interface 7:1329-1340: 29 %).
pub const SWING_SHARE: f64 = 0.29;
/// The energy of a swing counts as plausible within this factor of the
/// published estimate.
pub const PLAUSIBLE_ENERGY_FACTOR: f64 = 1.5;
/// Torques follow inverse dynamics where their correlation exceeds this at
/// every joint.
pub const TORQUE_CORRELATION: f64 = 0.9;

/// The published metabolic energy of one leg's swing, J: walking's net cost
/// over one stride, its swing share, halved for one leg of two
/// (SWING_SHARE x WALKING_NET_W_PER_KG x mass x stride period / 2).
pub fn published_swing_energy(body_mass_kg: f64, stride_period_s: f64) -> f64 {
    SWING_SHARE * WALKING_NET_W_PER_KG * body_mass_kg * stride_period_s / 2.0
}

/// Pearson's correlation of two series of the same length (None if either
/// is constant, not finite or shorter than 2).
pub fn correlation(a: &[f64], b: &[f64]) -> Option<f64> {
    let n = a.len();
    if n < 2 || b.len() != n {
        return None;
    }
    let (ma, mb) = (mean(a), mean(b));
    let (mut ab, mut aa, mut bb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        ab += (x - ma) * (y - mb);
        aa += (x - ma) * (x - ma);
        bb += (y - mb) * (y - mb);
    }
    let r = ab / (aa * bb).sqrt();
    r.is_finite().then_some(r)
}

fn rms(v: &[f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        0.0
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

fn argmax(v: &[f64]) -> usize {
    v.iter()
        .enumerate()
        .fold(0, |b, (i, x)| if *x > v[b] { i } else { b })
}

/// Mean over the nodes `window` of the negative part of a muscle's moment
/// contribution (its extensor share at the hip, flexor share at the knee).
fn flexing_share(contribution: &[f64], window: &[usize]) -> f64 {
    mean(
        &window
            .iter()
            .map(|&i| contribution[i].min(0.0))
            .collect::<Vec<_>>(),
    )
}

/// The shift tau in [-0.1, 0.15] s that best correlates the stimulation
/// s(t) with the force F(t + tau) (positive: the force follows), on the
/// solution's nodes; 0 when either is constant.
pub fn lag_by_correlation(time: &[f64], s: &[f64], f: &[f64]) -> f64 {
    let n = time.len();
    if n < 3 {
        return 0.0;
    }
    let dt = (time[n - 1] - time[0]) / (n - 1) as f64;
    if !(dt.is_finite() && dt > 0.0) || s.len() < n || f.len() < n {
        return 0.0;
    }
    let centred = |v: &[f64]| -> Vec<f64> {
        let m = mean(&v[..n]);
        v[..n].iter().map(|x| x - m).collect()
    };
    let (sc, fc) = (centred(s), centred(f));
    // Shifts beyond the series share no node: the loop runs over at most
    // 2n - 1 shifts whatever the node spacing (a grid of 1e-9 s would
    // otherwise ask for 1e8 of them, 1e-300 s for an endless range).
    let most = (n - 1) as f64;
    let lo = -(0.1 / dt).round().min(most) as isize;
    let hi = (0.15 / dt).round().min(most) as isize;
    let mut best = (f64::NEG_INFINITY, 0isize);
    for k in lo..=hi {
        let (mut num, mut ss, mut ff) = (0.0, 0.0, 0.0);
        for i in 0..n as isize {
            let j = i + k;
            if j < 0 || j >= n as isize {
                continue;
            }
            num += sc[i as usize] * fc[j as usize];
            ss += sc[i as usize] * sc[i as usize];
            ff += fc[j as usize] * fc[j as usize];
        }
        if ss > 0.0 && ff > 0.0 {
            let r = num / (ss * ff).sqrt();
            if r > best.0 {
                best = (r, k);
            }
        }
    }
    best.1 as f64 * dt
}

/// The series the findings read, from a dynamic solution.
struct View<'a> {
    sol: &'a Solution,
    n: usize,
    muscles: Vec<String>,
    joints: Vec<String>,
    /// contrib[k][j][i]: muscle k's moment at joint j, N m.
    contrib: Vec<Vec<Vec<f64>>>,
}

impl<'a> View<'a> {
    fn new(sol: &'a Solution) -> Self {
        let n = sol.time.len();
        let muscles = sol.muscle_names();
        let joints: Vec<String> = sol.angles.keys().cloned().collect();
        let contrib = sol
            .muscles
            .values()
            .map(|m| {
                joints
                    .iter()
                    .map(|j| match m.moment_arm.get(j) {
                        Some(r) => r.iter().zip(&m.force).map(|(r, f)| r * f).collect(),
                        None => vec![0.0; n],
                    })
                    .collect()
            })
            .collect();
        View {
            sol,
            n,
            muscles,
            joints,
            contrib,
        }
    }
    fn frac(&self, i: usize) -> f64 {
        let t = &self.sol.time;
        (t[i] - t[0]) / (t[self.n - 1] - t[0])
    }
    fn window(&self, lo: f64, hi: f64) -> Vec<usize> {
        (0..self.n)
            .filter(|&i| self.frac(i) >= lo && self.frac(i) <= hi)
            .collect()
    }
    fn stim(&self, k: usize) -> &[f64] {
        match &self.sol.controls {
            Some(c) => &c[k],
            None => &[],
        }
    }
    fn idx(&self, name: &str) -> Option<usize> {
        self.muscles.iter().position(|m| m == name)
    }
    fn jdx(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|m| m == name)
    }
    fn force(&self, k: usize) -> &[f64] {
        &self.sol.muscles[k].force
    }
    fn moment(&self, j: usize) -> &[f64] {
        &self.sol.joint_moments[j].muscle
    }
    fn silent(&self, name: &str) -> Option<bool> {
        self.idx(name)
            .map(|k| self.stim(k).iter().all(|&v| v <= ACTIVE))
    }
    fn mean_over(&self, v: &[f64], w: &[usize]) -> f64 {
        mean(&w.iter().map(|&i| v[i]).collect::<Vec<_>>())
    }
}

/// Findings of a dynamic solution (one with controls), and of its
/// comparison with the static solution of the same problem where given;
/// the energy of the swing against the published estimate for a stride of
/// `stride_period_s` where given; `None` for solutions without controls.
pub fn findings(
    sol: &Solution,
    statics: Option<&Solution>,
    stride_period_s: Option<f64>,
) -> Option<Findings> {
    sol.controls.as_ref()?;
    if sol.time.len() < 2 {
        return None;
    }
    let v = View::new(sol);
    let muscles = muscle_findings(&v);
    let mut claims = Vec::new();
    silence_and_early_claims(&v, &mut claims);
    hip_claims(&v, &mut claims);
    knee_and_ankle_claims(&v, &mut claims);
    for name in ["iliopsoas", "biceps_femoris_sh"] {
        if let Some(m) = muscles.get(name) {
            let lag = m.force_lags_stimulation_s;
            claims.push(claim(
                &format!("{name}: stimulation leads force (excitation-contraction lag)"),
                Some(lag > 0.0),
                format!("force follows stimulation by {lag:.3} s (shift of best correlation)"),
            ));
        }
    }
    lag_claims(&v, &mut claims);
    if let Some(st) = statics {
        static_claims(&v, st, &mut claims);
        torque_claim(&v, st, &mut claims);
    }
    energy_claim(sol, stride_period_s, &mut claims);
    Some(Findings {
        active_threshold: ACTIVE,
        muscles,
        claims_holding: claims.iter().filter(|c| c.holds == Some(true)).count(),
        claims,
        tracking: tracking(&v),
        negative_forces: negative_forces(&v),
    })
}

fn claim(text: &str, holds: Option<bool>, measured: String) -> Claim {
    Claim {
        paper: text.to_string(),
        holds,
        measured,
    }
}

fn muscle_findings(v: &View) -> Named<MuscleFindings> {
    let time = &v.sol.time;
    let n = v.n;
    let mut out = Named::new();
    for (k, name) in v.muscles.iter().enumerate() {
        let s = v.stim(k);
        let force = v.force(k);
        let active = s.iter().filter(|&&x| x > ACTIVE).count() as f64 / n as f64;
        let ip = argmax(force);
        let is = argmax(s);
        let active_in = |lo: f64, hi: f64| {
            let w = v.window(lo, hi);
            w.iter().filter(|&&i| s[i] > ACTIVE).count() as f64 / w.len().max(1) as f64
        };
        out.insert(
            name.clone(),
            MuscleFindings {
                active_fraction: active,
                max_stimulation: s.iter().cloned().fold(0.0, f64::max),
                peak_force_N: force[ip],
                peak_force_time_s: time[ip],
                peak_stimulation_time_s: time[is],
                peak_force_after_peak_stimulation_s: time[ip] - time[is],
                force_lags_stimulation_s: lag_by_correlation(time, s, force),
                active_fraction_first_60pct: active_in(0.0, 0.6),
                active_fraction_last_40pct: active_in(0.6, 1.0),
            },
        );
    }
    out
}

fn silence_and_early_claims(v: &View, claims: &mut Vec<Claim>) {
    for name in ["vasti", "gastrocnemius", "soleus"] {
        if let Some(k) = v.idx(name) {
            let m = v.stim(k).iter().cloned().fold(0.0, f64::max);
            claims.push(claim(
                &format!("{name} silent throughout swing"),
                v.silent(name),
                format!("max stimulation {m:.3}"),
            ));
        }
    }
    for name in ["iliopsoas", "rectus_femoris"] {
        if let Some(k) = v.idx(name) {
            let s = v.stim(k);
            let early = v.window(0.0, 0.6);
            let late = v.window(0.6, 1.0);
            let e = v.mean_over(s, &early);
            let lt = v.mean_over(s, &late);
            claims.push(claim(
                &format!("{name} active in the first 50-60 % of swing"),
                Some(early.iter().any(|&i| s[i] > ACTIVE) && e > lt),
                format!("mean stimulation first 60 %: {e:.3}, last 40 %: {lt:.3}"),
            ));
        }
    }
}

fn hip_claims(v: &View, claims: &mut Vec<Claim>) {
    let Some(h) = v.jdx("hip") else { return };
    let early = v.window(0.0, 0.4);
    let late = v.window(0.75, 1.0);
    let e = v.mean_over(v.moment(h), &early);
    let lt = v.mean_over(v.moment(h), &late);
    claims.push(claim(
        "early hip flexor muscle moment",
        Some(e > 0.0),
        format!("mean hip muscle moment first 40 %: {e:.2} N m (flexion positive)"),
    ));
    claims.push(claim(
        "late hip extensor muscle moment (braking before heel strike)",
        Some(lt < 0.0),
        format!("mean hip muscle moment last 25 %: {lt:.2} N m"),
    ));
    let ext: f64 = ["gluteus_maximus", "hamstrings"]
        .iter()
        .filter_map(|m| v.idx(m))
        .map(|k| flexing_share(&v.contrib[k][h], &late))
        .sum();
    let all: f64 = (0..v.muscles.len())
        .map(|k| flexing_share(&v.contrib[k][h], &late))
        .sum();
    if all < 0.0 {
        claims.push(claim(
            "gluteus maximus and hamstrings give the late hip extensor moment",
            Some(ext / all > 0.5),
            format!(
                "their share of the extensor moment in the last 25 %: {:.0} %",
                100.0 * ext / all
            ),
        ));
    }
}

fn knee_and_ankle_claims(v: &View, claims: &mut Vec<Claim>) {
    if let Some(kn) = v.jdx("knee") {
        let late = v.window(0.75, 1.0);
        let flex: f64 = ["hamstrings", "biceps_femoris_sh"]
            .iter()
            .filter_map(|m| v.idx(m))
            .map(|k| flexing_share(&v.contrib[k][kn], &late))
            .sum();
        let lt = v.mean_over(v.moment(kn), &late);
        claims.push(claim(
            "late knee flexor moment from hamstrings and short head of biceps",
            Some(lt < 0.0 && flex < 0.0),
            format!("mean knee muscle moment last 25 %: {lt:.2} N m (flexion negative); hamstrings + biceps sh: {flex:.2} N m"),
        ));
    }
    if let Some(ta) = v.idx("tibialis_anterior") {
        let others_silent = ["gastrocnemius", "soleus"]
            .iter()
            .all(|m| v.silent(m).unwrap_or(true));
        let ta_active = v.stim(ta).iter().any(|&x| x > ACTIVE);
        claims.push(claim(
            "at the ankle only tibialis anterior is active",
            Some(ta_active && others_silent),
            format!("tibialis anterior active: {ta_active}, gastrocnemius and soleus silent: {others_silent}"),
        ));
    }
}

/// Tracking, overall and split at 20 % of swing.
fn tracking(v: &View) -> Named<TrackingFindings> {
    let early = v.window(0.0, 0.2);
    let rest: Vec<usize> = (0..v.n).filter(|&i| v.frac(i) > 0.2).collect();
    let mut out = Named::new();
    for name in &v.joints {
        let (Some(a), Some(r)) = (v.sol.angles.get(name), v.sol.reference.get(name)) else {
            continue;
        };
        let err: Vec<f64> = a.iter().zip(r).map(|(x, y)| (x - y).to_degrees()).collect();
        let pick = |w: &[usize]| w.iter().map(|&i| err[i]).collect::<Vec<_>>();
        out.insert(
            name.clone(),
            TrackingFindings {
                rms_deg: rms(&err),
                rms_first_20pct_deg: rms(&pick(&early)),
                rms_rest_deg: rms(&pick(&rest)),
                mean_error_first_20pct_deg: mean(&pick(&early)),
            },
        );
    }
    out
}

/// The lag of the generated angle behind the reference over the nodes `w`,
/// s: the least-squares tau of angle(t) = reference(t - tau), to first
/// order e = -tau x_ref' (e the error, x_ref' the reference's slope by
/// central differences on the nodes).
fn tracking_lag(v: &View, joint: &str, w: &[usize]) -> Option<f64> {
    let a = v.sol.angles.get(joint)?;
    let r = v.sol.reference.get(joint)?;
    let t = &v.sol.time;
    let n = v.n;
    let (mut num, mut den) = (0.0, 0.0);
    for &i in w {
        let (lo, hi) = (i.saturating_sub(1), (i + 1).min(n - 1));
        let slope = (r[hi] - r[lo]) / (t[hi] - t[lo]);
        num += (a[i] - r[i]) * slope;
        den += slope * slope;
    }
    (den > 0.0).then(|| -num / den)
}

/// The paper: "the generated trajectories tend to lag behind the specified
/// trajectories" at the start, and "this lag also appeared toward the end".
fn lag_claims(v: &View, claims: &mut Vec<Claim>) {
    for (text, lo, hi) in [
        (
            "early tracking lag (first 20 % of swing): generated angles lag the specified ones",
            0.0,
            0.2,
        ),
        ("a lag toward the end (last 20 % of swing)", 0.8, 1.0),
    ] {
        let w = v.window(lo, hi);
        let rest: Vec<usize> = (0..v.n).filter(|i| !w.contains(i)).collect();
        let mut lagging = 0;
        let mut parts = Vec::new();
        for j in &v.joints {
            let Some(tau) = tracking_lag(v, j, &w) else {
                continue;
            };
            let err = |w: &[usize]| -> f64 {
                let (a, r) = (&v.sol.angles[j], &v.sol.reference[j]);
                rms(&w
                    .iter()
                    .map(|&i| (a[i] - r[i]).to_degrees())
                    .collect::<Vec<_>>())
            };
            let (e, e_rest) = (err(&w), err(&rest));
            if tau > 0.0 && e > e_rest {
                lagging += 1;
            }
            parts.push(format!(
                "{j} lag {:.1} ms, RMS {e:.2} vs {e_rest:.2} deg elsewhere",
                1e3 * tau
            ));
        }
        claims.push(claim(
            text,
            Some(2 * lagging > v.joints.len()),
            format!(
                "{} of {} joints lag with a larger error there: {}",
                lagging,
                v.joints.len(),
                parts.join("; ")
            ),
        ));
    }
}

/// Node-to-node changes of a force larger than 10 % of its peak: the
/// "sharp discontinuities" a force history without memory shows.
fn jumps(f: &[f64]) -> usize {
    let peak = f.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if peak <= 0.0 {
        return 0;
    }
    f.windows(2)
        .filter(|w| (w[1] - w[0]).abs() > 0.1 * peak)
        .count()
}

/// The comparisons with static optimization on the same problem: "muscle
/// forces predicted by the dynamic optimization algorithm are generally
/// larger", and static forces show "sharp discontinuities" (no memory).
fn static_claims(v: &View, st: &Solution, claims: &mut Vec<Claim>) {
    let mut larger = 0;
    let mut compared = 0;
    let (mut jumps_d, mut jumps_s) = (0, 0);
    for (name, m) in &v.sol.muscles {
        let Some(s) = st.muscles.get(name) else {
            continue;
        };
        let peak = |f: &[f64]| f.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        compared += 1;
        if peak(&m.force) > peak(&s.force) {
            larger += 1;
        }
        jumps_d += jumps(&m.force);
        jumps_s += jumps(&s.force);
    }
    claims.push(claim(
        "dynamic muscle forces generally larger than static ones",
        Some(2 * larger > compared),
        format!("peak dynamic force above the static peak for {larger} of {compared} muscles"),
    ));
    claims.push(claim(
        "static forces show sharp discontinuities (no memory), dynamic ones do not",
        Some(jumps_s > 2 * jumps_d),
        format!(
            "node-to-node changes above 10 % of the muscle's peak, all muscles: static {jumps_s}, dynamic {jumps_d}"
        ),
    ));
}

/// The paper's Figs. 4 and 9: the joint torques of dynamic optimization
/// (muscle + passive + damping, which is the inverse dynamics of the
/// solution's own motion) "in general agreement" with the inverse dynamics
/// of the filtered measured angles (static optimization's, eq. (31)-(32)).
fn torque_claim(v: &View, st: &Solution, claims: &mut Vec<Claim>) {
    let mut parts = Vec::new();
    let mut all = true;
    for j in &v.joints {
        let (Some(m), Some(id)) = (v.sol.joint_moments.get(j), st.inverse_dynamics.get(j)) else {
            return;
        };
        if m.total.len() != id.len() {
            return;
        }
        let r = correlation(&m.total, id);
        let diff: Vec<f64> = m.total.iter().zip(id).map(|(a, b)| a - b).collect();
        all &= r.is_some_and(|r| r > TORQUE_CORRELATION);
        parts.push(format!(
            "{j} {} (RMS difference {:.1} N m, inverse dynamics RMS {:.1} N m)",
            r.map_or("undefined".to_string(), |r| format!("{r:.2}")),
            rms(&diff),
            rms(id)
        ));
    }
    claims.push(claim(
        "joint torques follow the inverse dynamics of the measured motion (Figs. 4, 9)",
        Some(all),
        format!(
            "correlation of muscle + passive + damping moment with static optimization's inverse dynamics (above {TORQUE_CORRELATION} at every joint to hold): {}",
            parts.join("; ")
        ),
    ));
}

/// Not the paper's: the metabolic energy of the swing within
/// [`PLAUSIBLE_ENERGY_FACTOR`] of the published estimate
/// ([`published_swing_energy`]); undecided without a body mass or a
/// stride frequency.
fn energy_claim(sol: &Solution, stride_period_s: Option<f64>, claims: &mut Vec<Claim>) {
    let Some(e) = &sol.energy else { return };
    let text = "plausibility (not the paper's): metabolic energy of the swing within a factor 1.5 of the published estimate";
    let total = e.muscles_J.total;
    let (holds, measured) = match (e.body_mass_kg, stride_period_s) {
        (Some(m), Some(t)) if m > 0.0 && t > 0.0 && total.is_finite() => {
            let est = published_swing_energy(m, t);
            let ratio = total / est;
            (
                Some((1.0 / PLAUSIBLE_ENERGY_FACTOR..=PLAUSIBLE_ENERGY_FACTOR).contains(&ratio)),
                format!(
                    "E {total:.1} J, {ratio:.2} times {est:.1} J (Umberger 2010: swing {:.0} % of walking's cost; Doke et al. 2005: {WALKING_NET_W_PER_KG} W/kg; {m} kg, stride {t:.3} s, one leg)",
                    100.0 * SWING_SHARE
                ),
            )
        }
        _ => (
            None,
            format!(
                "E {total:.1} J; no body mass or stride frequency in the problem to compare with"
            ),
        ),
    };
    claims.push(claim(text, holds, measured));
}

/// Muscles whose total force goes below -1 N, with the part that makes it so.
fn negative_forces(v: &View) -> Vec<NegativeForce> {
    let mut out = Vec::new();
    for (name, m) in &v.sol.muscles {
        let Some(i) = (0..v.n).min_by(|&a, &b| m.force[a].total_cmp(&m.force[b])) else {
            continue;
        };
        if m.force[i] >= -1.0 {
            continue;
        }
        let at = |s: &Option<Vec<f64>>| s.as_ref().map(|s| s[i]);
        let (d, p, t) = (
            at(&m.damper_force),
            at(&m.parallel_force),
            at(&m.tendon_force),
        );
        let slack = t.is_some_and(|t| d.is_some_and(|d| t.abs() < 0.1 * d.abs()));
        let cause = if d.is_some_and(|d| d < 0.0) && slack {
            "the damper (F_DE = c L' < 0) while the muscle shortens with a slack tendon".to_string()
        } else if d.is_some_and(|d| d < 0.0) {
            "the damper (F_DE = c L' < 0) outweighs the elastic parts while the muscle shortens"
                .to_string()
        } else {
            "not the damper: an elastic part below zero".to_string()
        };
        out.push(NegativeForce {
            muscle: name.clone(),
            min_force_N: m.force[i],
            time_s: v.sol.time[i],
            fraction_below_minus_1N: m.force.iter().filter(|&&f| f < -1.0).count() as f64
                / v.n as f64,
            damper_force_N: d,
            parallel_force_N: p,
            tendon_force_N: t,
            cause,
        });
    }
    out
}
