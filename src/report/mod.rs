//! Findings: the paper's qualitative claims (MODEL.md section 10), each
//! computed from a dynamic solution so a run says how far it agrees.
pub mod bench;
pub mod compare;

use serde_json::{json, Map, Value};

use crate::model::NodeEval;
use crate::problem::Problem;
use crate::solution::Solution;

/// A stimulation above this counts as active.
pub const ACTIVE: f64 = 0.05;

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
    let centred = |v: &[f64]| -> Vec<f64> {
        let m = mean(v);
        v.iter().map(|x| x - m).collect()
    };
    let (sc, fc) = (centred(s), centred(f));
    let lo = -(0.1 / dt).round() as isize;
    let hi = (0.15 / dt).round() as isize;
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

/// Findings of a dynamic solution (states and controls on its nodes).
pub fn findings(problem: &Problem, sol: &Solution) -> Value {
    let model = &problem.model;
    let l = model.layout();
    let n = sol.time.len();
    let t0 = sol.time[0];
    let dur = sol.time[n - 1] - t0;
    let frac = |i: usize| (sol.time[i] - t0) / dur;
    let muscles = problem.muscle_names();
    let joints = problem.joint_names();
    // Forces and moments on the nodes.
    let mut ev = NodeEval::<f64>::new(model);
    let mut force = vec![vec![0.0; n]; l.muscles];
    let mut moment = vec![vec![0.0; n]; l.joints];
    let mut contrib = vec![vec![vec![0.0; n]; l.joints]; l.muscles];
    for i in 0..n {
        if model
            .eval(
                &sol.states[i],
                &sol.controls[i],
                sol.time[i],
                false,
                &mut ev,
            )
            .is_err()
        {
            continue;
        }
        for k in 0..l.muscles {
            force[k][i] = ev.muscles[k].force;
            for j in 0..l.joints {
                contrib[k][j][i] = ev.muscles[k].path.moment_arm(j) * ev.muscles[k].force;
            }
        }
        for j in 0..l.joints {
            moment[j][i] = ev.muscle_moment[j];
        }
    }
    let stim = |k: usize| -> Vec<f64> { sol.controls.iter().map(|u| u[k]).collect() };
    let idx = |name: &str| muscles.iter().position(|m| m == name);
    let jdx = |name: &str| joints.iter().position(|m| m == name);
    let window = |lo: f64, hi: f64| -> Vec<usize> {
        (0..n).filter(|&i| frac(i) >= lo && frac(i) <= hi).collect()
    };

    let mut per_muscle = Map::new();
    for (k, name) in muscles.iter().enumerate() {
        let s = stim(k);
        let active = s.iter().filter(|&&v| v > ACTIVE).count() as f64 / n as f64;
        let ip = argmax(&force[k]);
        let is = argmax(&s);
        let active_in = |lo: f64, hi: f64| {
            let w = window(lo, hi);
            w.iter().filter(|&&i| s[i] > ACTIVE).count() as f64 / w.len().max(1) as f64
        };
        let (early, late) = (active_in(0.0, 0.6), active_in(0.6, 1.0));
        per_muscle.insert(
            name.clone(),
            json!({
                "active_fraction": active,
                "max_stimulation": s.iter().cloned().fold(0.0, f64::max),
                "peak_force_N": force[k][ip],
                "peak_force_time_s": sol.time[ip],
                "peak_stimulation_time_s": sol.time[is],
                "peak_force_after_peak_stimulation_s": sol.time[ip] - sol.time[is],
                "force_lags_stimulation_s": lag_by_correlation(&sol.time, &s, &force[k]),
                "active_fraction_first_60pct": early,
                "active_fraction_last_40pct": late,
            }),
        );
    }
    let mut claims = Vec::new();
    let mut claim = |text: &str, holds: Option<bool>, detail: String| {
        claims.push(json!({"paper": text, "holds": holds, "measured": detail}));
    };
    let silent = |name: &str| idx(name).map(|k| stim(k).iter().all(|&v| v <= ACTIVE));
    for name in ["vasti", "gastrocnemius", "soleus"] {
        if let Some(k) = idx(name) {
            let m = stim(k).iter().cloned().fold(0.0, f64::max);
            claim(
                &format!("{name} silent throughout swing"),
                silent(name),
                format!("max stimulation {m:.3}"),
            );
        }
    }
    for name in ["iliopsoas", "rectus_femoris"] {
        if let Some(k) = idx(name) {
            let s = stim(k);
            let early = window(0.0, 0.6);
            let late = window(0.6, 1.0);
            let e = mean(&early.iter().map(|&i| s[i]).collect::<Vec<_>>());
            let lt = mean(&late.iter().map(|&i| s[i]).collect::<Vec<_>>());
            claim(
                &format!("{name} active in the first 50-60 % of swing"),
                Some(early.iter().any(|&i| s[i] > ACTIVE) && e > lt),
                format!("mean stimulation first 60 %: {e:.3}, last 40 %: {lt:.3}"),
            );
        }
    }
    if let Some(h) = jdx("hip") {
        let early = window(0.0, 0.4);
        let late = window(0.75, 1.0);
        let e = mean(&early.iter().map(|&i| moment[h][i]).collect::<Vec<_>>());
        let lt = mean(&late.iter().map(|&i| moment[h][i]).collect::<Vec<_>>());
        claim(
            "early hip flexor muscle moment",
            Some(e > 0.0),
            format!("mean hip muscle moment first 40 %: {e:.2} N m (flexion positive)"),
        );
        claim(
            "late hip extensor muscle moment (braking before heel strike)",
            Some(lt < 0.0),
            format!("mean hip muscle moment last 25 %: {lt:.2} N m"),
        );
        let ext: f64 = ["gluteus_maximus", "hamstrings"]
            .iter()
            .filter_map(|m| idx(m))
            .map(|k| flexing_share(&contrib[k][h], &late))
            .sum();
        let all: f64 = (0..l.muscles)
            .map(|k| flexing_share(&contrib[k][h], &late))
            .sum();
        if all < 0.0 {
            claim(
                "gluteus maximus and hamstrings give the late hip extensor moment",
                Some(ext / all > 0.5),
                format!(
                    "their share of the extensor moment in the last 25 %: {:.0} %",
                    100.0 * ext / all
                ),
            );
        }
    }
    if let Some(kn) = jdx("knee") {
        let late = window(0.75, 1.0);
        let flex: f64 = ["hamstrings", "biceps_femoris_sh"]
            .iter()
            .filter_map(|m| idx(m))
            .map(|k| flexing_share(&contrib[k][kn], &late))
            .sum();
        let lt = mean(&late.iter().map(|&i| moment[kn][i]).collect::<Vec<_>>());
        claim(
            "late knee flexor moment from hamstrings and short head of biceps",
            Some(lt < 0.0 && flex < 0.0),
            format!("mean knee muscle moment last 25 %: {lt:.2} N m (flexion negative); hamstrings + biceps sh: {flex:.2} N m"),
        );
    }
    if let Some(ta) = idx("tibialis_anterior") {
        let others_silent = ["gastrocnemius", "soleus"]
            .iter()
            .all(|m| silent(m).unwrap_or(true));
        let ta_active = stim(ta).iter().any(|&v| v > ACTIVE);
        claim("at the ankle only tibialis anterior is active", Some(ta_active && others_silent), format!("tibialis anterior active: {ta_active}, gastrocnemius and soleus silent: {others_silent}"));
    }
    for name in ["iliopsoas", "biceps_femoris_sh"] {
        if idx(name).is_some() {
            let lag = per_muscle[name]["force_lags_stimulation_s"]
                .as_f64()
                .unwrap_or(0.0);
            claim(
                &format!("{name}: stimulation leads force (excitation-contraction lag)"),
                Some(lag > 0.0),
                format!(
                    "force follows stimulation by {:.3} s (shift of best correlation)",
                    lag
                ),
            );
        }
    }
    // Tracking, overall and split at 20 % of swing.
    let mut tracking = Map::new();
    let mut xr = vec![0.0; l.num_states()];
    let ocp = crate::ocp::Ocp::new(problem);
    let mut err = vec![vec![0.0; n]; l.joints];
    for i in 0..n {
        ocp.reference(sol.time[i], &mut xr);
        for j in 0..l.joints {
            err[j][i] = (sol.states[i][j] - xr[j]).to_degrees();
        }
    }
    let early = window(0.0, 0.2);
    let rest: Vec<usize> = (0..n).filter(|&i| frac(i) > 0.2).collect();
    for (j, name) in joints.iter().enumerate() {
        let pick = |w: &[usize]| w.iter().map(|&i| err[j][i]).collect::<Vec<_>>();
        tracking.insert(
            name.clone(),
            json!({
                "rms_deg": rms(&err[j]),
                "rms_first_20pct_deg": rms(&pick(&early)),
                "rms_rest_deg": rms(&pick(&rest)),
                "mean_error_first_20pct_deg": mean(&pick(&early)),
            }),
        );
    }
    json!({
        "active_threshold": ACTIVE,
        "muscles": per_muscle,
        "claims": claims,
        "tracking": tracking,
    })
}
