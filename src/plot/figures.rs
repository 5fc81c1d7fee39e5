//! The paper's figures from solutions: joint angles against the reference
//! (Fig. 3), joint moments against the inverse-dynamics moments (Fig. 4),
//! stimulations (Fig. 5) and muscle forces (Fig. 6); one panel per joint or
//! muscle, every input overlaid in its own colour (static against dynamic
//! as in Figs. 9-11, one back-end or mesh against another).
//!
//! Toe-off and heel strike are the first and last time of each input's
//! grid (dotted grey verticals). The inverse-dynamics moment is a static
//! solution's `joint_moments[*].total`: from the first static input, or
//! given separately ([`Figures::inverse_dynamics`]).

use super::draw::{
    letter, series_style, Figure, LegendEntry, Line, LineStyle, Panel, EVENT, REFERENCE,
};
use crate::backend::BackendKind;
use crate::report::compare::{order, JOINT_ORDER, MUSCLE_ORDER};
use crate::solution::Solution;

/// One solution to draw, with its legend label.
#[derive(Debug, Clone)]
pub struct Input {
    pub label: String,
    pub sol: Solution,
}

/// Inverse-dynamics moments per joint on their time grid, N m.
#[derive(Debug, Clone)]
pub struct InverseDynamics {
    pub time: Vec<f64>,
    pub moments: Vec<(String, Vec<f64>)>,
}

impl InverseDynamics {
    /// The inverse-dynamics moments of a static solution (`total`).
    pub fn of_static(sol: &Solution) -> Option<InverseDynamics> {
        if !sol.solver.is(BackendKind::Static) {
            return None;
        }
        let moments: Vec<(String, Vec<f64>)> = sol
            .joint_moments
            .iter()
            .filter(|(_, m)| m.total.len() == sol.time.len())
            .map(|(j, m)| (j.clone(), m.total.clone()))
            .collect();
        (!moments.is_empty()).then(|| InverseDynamics {
            time: sol.time.clone(),
            moments,
        })
    }
}

/// The figures of a set of solutions.
#[derive(Debug, Clone)]
pub struct Figures {
    pub inputs: Vec<Input>,
    pub inverse_dynamics: Option<InverseDynamics>,
}

/// The figure files' names, in the paper's order.
pub const SOLUTION_FIGURES: [&str; 4] = ["angles", "moments", "stimulations", "forces"];

const TIME: &str = "time (s)";

/// A readable name: `biceps_femoris_sh` -> `biceps femoris (short head)`.
pub fn pretty(name: &str) -> String {
    let base = name
        .strip_suffix("_sh")
        .map(|b| format!("{b} (short head)"));
    base.unwrap_or_else(|| name.to_string()).replace('_', " ")
}

/// A joint's name with its sign convention, where the flagship's is known
/// (OpenSim's: hip flexion, knee extension, ankle dorsiflexion positive).
fn joint_title(name: &str) -> String {
    match name {
        "hip" => "hip (flexion +)".into(),
        "knee" => "knee (flexion \u{2212})".into(),
        "ankle" => "ankle (dorsiflexion +)".into(),
        other => pretty(other),
    }
}

fn union(names: impl Iterator<Item = String>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for n in names {
        if !out.contains(&n) {
            out.push(n);
        }
    }
    out
}

fn series(time: &[f64], v: &[f64], scale: f64) -> Vec<(f64, f64)> {
    time.iter()
        .zip(v)
        .map(|(&t, &y)| (t, scale * y))
        .filter(|(_, y)| y.is_finite())
        .collect()
}

/// Whether a solution's joint moment to set against inverse dynamics is
/// its muscles' plus the passive one: always for a dynamic solution (the
/// joint equations have both); for static optimization only if it
/// subtracted the passive moments before sharing (otherwise its muscles
/// carry the whole inverse-dynamics moment).
fn adds_passive(sol: &Solution) -> bool {
    match sol.static_opt() {
        Some(st) => st.subtract_passive,
        None => true,
    }
}

/// Columns for n panels: one row up to three, then three per row.
fn columns(n: usize) -> usize {
    n.clamp(1, 3)
}

impl Figures {
    /// The figures of `inputs`; the inverse dynamics from the first static one.
    pub fn new(inputs: Vec<Input>) -> Figures {
        let inverse_dynamics = inputs
            .iter()
            .find_map(|i| InverseDynamics::of_static(&i.sol));
        Figures {
            inputs,
            inverse_dynamics,
        }
    }

    fn style(&self, i: usize) -> LineStyle {
        series_style(i)
    }

    fn events(&self) -> Vec<f64> {
        let mut ev: Vec<f64> = Vec::new();
        for i in &self.inputs {
            if let (Some(&a), Some(&b)) = (i.sol.time.first(), i.sol.time.last()) {
                for t in [a, b] {
                    if !ev.iter().any(|&e| (e - t).abs() < 1e-9) {
                        ev.push(t);
                    }
                }
            }
        }
        ev
    }

    fn legend(&self, which: impl Fn(&Solution) -> bool) -> Vec<LegendEntry> {
        self.inputs
            .iter()
            .enumerate()
            .filter(|(_, i)| which(&i.sol))
            .map(|(k, i)| LegendEntry {
                label: i.label.clone(),
                style: self.style(k),
            })
            .collect()
    }

    fn event_entry() -> LegendEntry {
        LegendEntry {
            label: "toe-off, heel strike".into(),
            style: EVENT,
        }
    }

    /// The joints of every input, in the paper's order (a solution read
    /// back from JSON has its names sorted).
    fn joints(&self) -> Vec<String> {
        order(
            union(self.inputs.iter().flat_map(|i| i.sol.joint_names())),
            JOINT_ORDER,
        )
    }

    fn muscles(&self) -> Vec<String> {
        order(
            union(self.inputs.iter().flat_map(|i| i.sol.muscle_names())),
            MUSCLE_ORDER,
        )
    }

    fn title(&self, what: &str) -> String {
        let problem = self
            .inputs
            .iter()
            .find_map(|i| i.sol.problem.clone())
            .unwrap_or_default();
        if problem.is_empty() {
            what.to_string()
        } else {
            format!("{what}: {problem}")
        }
    }

    /// Fig. 3: joint angles (deg) against the reference.
    pub fn angles(&self) -> Figure {
        let joints = self.joints();
        let mut panels = Vec::new();
        for (p, j) in joints.iter().enumerate() {
            let mut panel = Panel::new(
                format!("{} {}", letter(p), joint_title(j)),
                TIME,
                "angle (deg)",
            );
            panel.events = self.events();
            panel.min_y_span = 5.0;
            for (k, i) in self.inputs.iter().enumerate() {
                if let Some(a) = i.sol.angles.get(j) {
                    panel.lines.push(Line::new(
                        self.style(k),
                        series(&i.sol.time, a, 180.0 / std::f64::consts::PI),
                    ));
                }
            }
            if let Some(i) = self.inputs.iter().find(|i| i.sol.reference.contains_key(j)) {
                panel.lines.push(Line::new(
                    REFERENCE,
                    series(
                        &i.sol.time,
                        &i.sol.reference[j],
                        180.0 / std::f64::consts::PI,
                    ),
                ));
            }
            panels.push(panel);
        }
        let mut legend = self.legend(|s| !s.angles.is_empty());
        legend.push(LegendEntry {
            label: "reference (measured)".into(),
            style: REFERENCE,
        });
        legend.push(Self::event_entry());
        Figure {
            title: self.title("Joint angles"),
            legend,
            cols: columns(panels.len()),
            panels,
            panel_size: (450, 380),
        }
    }

    /// Fig. 4: each input's muscle plus passive moment, and the
    /// inverse-dynamics moment (N m).
    pub fn moments(&self) -> Figure {
        let joints = self.joints();
        let mut panels = Vec::new();
        for (p, j) in joints.iter().enumerate() {
            // How closely the first dynamic input's moment follows inverse
            // dynamics (the paper's Figs. 4 and 9), in the panel's title.
            let fit = self.inverse_dynamics.as_ref().and_then(|id| {
                let (_, m) = id.moments.iter().find(|(n, _)| n == j)?;
                let dynamic = self.inputs.iter().find(|i| i.sol.controls.is_some())?;
                let total = &dynamic.sol.joint_moments.get(j)?.total;
                crate::solution::findings::correlation(total, m)
            });
            let title = match fit {
                Some(r) => format!("{} {}, r = {r:.2}", letter(p), joint_title(j)),
                None => format!("{} {}", letter(p), joint_title(j)),
            };
            let mut panel = Panel::new(title, TIME, "moment (N m)");
            panel.events = self.events();
            panel.min_y_span = 2.0;
            panel.include_y = vec![0.0];
            for (k, i) in self.inputs.iter().enumerate() {
                if let Some(m) = i.sol.joint_moments.get(j) {
                    let passive = adds_passive(&i.sol);
                    let net: Vec<f64> = m
                        .muscle
                        .iter()
                        .enumerate()
                        .map(|(n, &v)| {
                            v + if passive {
                                m.passive.get(n).copied().unwrap_or(0.0)
                            } else {
                                0.0
                            }
                        })
                        .collect();
                    panel
                        .lines
                        .push(Line::new(self.style(k), series(&i.sol.time, &net, 1.0)));
                }
            }
            if let Some(id) = &self.inverse_dynamics {
                if let Some((_, m)) = id.moments.iter().find(|(n, _)| n == j) {
                    panel
                        .lines
                        .push(Line::new(REFERENCE, series(&id.time, m, 1.0)));
                }
            }
            panels.push(panel);
        }
        let mut legend: Vec<LegendEntry> = self
            .legend(|_| true)
            .into_iter()
            .zip(&self.inputs)
            .map(|(mut e, i)| {
                let what = if adds_passive(&i.sol) {
                    "muscle + passive + damping"
                } else {
                    "muscle"
                };
                e.label = format!("{}: {what}", e.label);
                e
            })
            .collect();
        if self.inverse_dynamics.is_some() {
            legend.push(LegendEntry {
                label: "inverse dynamics".into(),
                style: REFERENCE,
            });
        }
        legend.push(Self::event_entry());
        Figure {
            title: self.title("Joint moments"),
            legend,
            cols: columns(panels.len()),
            panels,
            panel_size: (450, 380),
        }
    }

    /// Fig. 5: the stimulation of each muscle (dynamic inputs only); None
    /// if no input has stimulations.
    pub fn stimulations(&self) -> Option<Figure> {
        if self.inputs.iter().all(|i| i.sol.controls.is_none()) {
            return None;
        }
        let muscles = self.muscles();
        let mut panels = Vec::new();
        for (p, m) in muscles.iter().enumerate() {
            let mut panel = Panel::new(
                format!("{} {}", letter(p), pretty(m)),
                TIME,
                "stimulation (-)",
            );
            panel.events = self.events();
            panel.include_y = vec![0.0];
            panel.min_y_span = 0.1;
            for (k, i) in self.inputs.iter().enumerate() {
                if let Some(s) = i.sol.controls.as_ref().and_then(|c| c.get(m)) {
                    panel
                        .lines
                        .push(Line::new(self.style(k), series(&i.sol.time, s, 1.0)));
                }
            }
            panels.push(panel);
        }
        let mut legend = self.legend(|s| s.controls.is_some());
        legend.push(Self::event_entry());
        Some(Figure {
            title: self.title("Stimulations"),
            legend,
            cols: columns(panels.len()),
            panels,
            panel_size: (450, 330),
        })
    }

    /// Fig. 6: the force of each muscle (N).
    pub fn forces(&self) -> Figure {
        let muscles = self.muscles();
        let mut panels = Vec::new();
        for (p, m) in muscles.iter().enumerate() {
            let mut panel = Panel::new(format!("{} {}", letter(p), pretty(m)), TIME, "force (N)");
            panel.events = self.events();
            panel.include_y = vec![0.0];
            panel.min_y_span = 10.0;
            for (k, i) in self.inputs.iter().enumerate() {
                if let Some(ms) = i.sol.muscles.get(m) {
                    panel.lines.push(Line::new(
                        self.style(k),
                        series(&i.sol.time, &ms.force, 1.0),
                    ));
                }
            }
            panels.push(panel);
        }
        let mut legend = self.legend(|_| true);
        legend.push(Self::event_entry());
        Figure {
            title: self.title("Muscle forces"),
            legend,
            cols: columns(panels.len()),
            panels,
            panel_size: (450, 330),
        }
    }

    /// Every figure there is data for, with its file stem.
    pub fn all(&self) -> Vec<(&'static str, Figure)> {
        let mut out = vec![("angles", self.angles()), ("moments", self.moments())];
        if let Some(f) = self.stimulations() {
            out.push(("stimulations", f));
        }
        out.push(("forces", self.forces()));
        out
    }
}

/// The legend label of a solution: back-end, scheme and nodes.
pub fn label_of(sol: &Solution) -> String {
    let solver = match sol.solver.name() {
        "" => "?",
        name => name,
    };
    let n = if sol.nodes > 0 {
        sol.nodes
    } else {
        sol.time.len()
    };
    match &sol.scheme {
        Some(s) if sol.solver.is(BackendKind::Ipopt) => format!("{solver} {s}, {n} nodes"),
        _ => format!("{solver}, {n} nodes"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_read_as_words() {
        assert_eq!(pretty("biceps_femoris_sh"), "biceps femoris (short head)");
        assert_eq!(pretty("tibialis_anterior"), "tibialis anterior");
        assert_eq!(joint_title("knee"), "knee (flexion \u{2212})");
    }

    #[test]
    fn panels_go_three_per_row() {
        assert_eq!(columns(1), 1);
        assert_eq!(columns(2), 2);
        assert_eq!(columns(9), 3);
    }
}
