//! Warm starts: the NLP's point and multipliers, kept in `solution.json`
//! (`ipopt.point`), brought onto another transcription of the problem (the
//! same grid, or another one: interpolated in time), as Ipopt's start.
//!
//! Interpolation in time treats each quantity as a function of time: the
//! variables of every point; the defects' multipliers, which approximate
//! the costate p(t) (a defect is about h (x' - f), so its multiplier
//! carries no factor of h), matched by kind (trapezoidal; Hermite-Simpson's
//! interpolation and Simpson defects) at the defect's mean time; the
//! force-velocity and bound multipliers, which scale with the point's
//! quadrature weight (the point's share of the integral they enforce),
//! divided by it before and multiplied after.
//!
//! Across schemes (a trapezoidal solution as a Hermite-Simpson start, or
//! back) the costate is carried by the trapezoidal and the Simpson
//! defects, which both span an interval: their multipliers map onto each
//! other; the Hermite-Simpson interpolation defects' multipliers, of order
//! h (stationarity at a midpoint: lambda_I = (2h/3) f_x' lambda_S - w_m
//! dL/dx), start at 0.

use serde::{Deserialize, Serialize};

use crate::backend::WarmStart;
use crate::ocp::trajectory::interpolate;
use crate::transcription::{Scheme, Transcription};

/// The NLP's point and multipliers, per collocation point and defect.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NlpPoint {
    pub scheme: String,
    pub muscle_dynamics: String,
    /// Time and quadrature weight of each collocation point.
    pub point_time: Vec<f64>,
    pub point_weight: Vec<f64>,
    /// The variables of each point: states, stimulations, CE velocities.
    pub x: Vec<Vec<f64>>,
    pub z_lower: Vec<Vec<f64>>,
    pub z_upper: Vec<Vec<f64>>,
    /// Mean time and kind of each defect block (0 trapezoidal or
    /// Hermite-Simpson interpolation, 1 Simpson), and its multipliers.
    pub defect_time: Vec<f64>,
    pub defect_kind: Vec<u8>,
    pub defect_lambda: Vec<Vec<f64>>,
    /// The force-velocity residuals' multipliers at each point (implicit form).
    pub path_lambda: Vec<Vec<f64>>,
}

fn rows(v: &[f64], width: usize) -> Vec<Vec<f64>> {
    v.chunks(width).map(|c| c.to_vec()).collect()
}

impl Transcription<'_> {
    /// The point `x` and multipliers of this NLP, per point and defect.
    pub fn nlp_point(&self, x: &[f64], lambda: &[f64], zl: &[f64], zu: &[f64]) -> NlpPoint {
        let nz = self.layout.num_z();
        let nx = self.layout.num_states();
        let nm = self.layout.muscles;
        let nd = self.defect_count() * nx;
        let (defect_time, defect_kind) = self.defect_times_and_kinds();
        NlpPoint {
            scheme: self.scheme.name().into(),
            muscle_dynamics: self.model.ce_dynamics.name().into(),
            point_time: self.points.iter().map(|p| p.time).collect(),
            point_weight: self.points.iter().map(|p| p.weight).collect(),
            x: rows(x, nz),
            z_lower: rows(zl, nz),
            z_upper: rows(zu, nz),
            defect_time,
            defect_kind,
            defect_lambda: rows(&lambda[..nd], nx),
            path_lambda: if self.layout.implicit {
                rows(&lambda[nd..], nm)
            } else {
                Vec::new()
            },
        }
    }

    /// Ipopt's start from a previous solution: its NLP point and
    /// multipliers when it has them and they fit this NLP's form (the same
    /// CE dynamics; either scheme), interpolated onto this grid; else its
    /// states and controls (primal only).
    pub fn warm_start(&self, from: &WarmStart) -> colloc_ipopt::Start {
        match from.point.as_ref() {
            Some(p) if p.muscle_dynamics == self.model.ce_dynamics.name() => {
                self.start_from_point(p)
            }
            Some(p) => {
                colloc_ipopt::Start::primal(self.interpolate_points(&p.point_time, &p.x, None))
            }
            None => colloc_ipopt::Start::primal(self.primal_from_series(from)),
        }
    }

    /// Per-point rows (each `nz` long, at times `tb`) interpolated onto this
    /// NLP's points, divided by the source's weights `wb` and multiplied by
    /// this NLP's when given; flattened.
    fn interpolate_points(&self, tb: &[f64], rows: &[Vec<f64>], wb: Option<&[f64]>) -> Vec<f64> {
        let nz = self.layout.num_z();
        let mut out = Vec::with_capacity(self.points.len() * nz);
        let mut col = vec![0.0; tb.len()];
        let mut per_point = vec![vec![0.0; nz]; self.points.len()];
        for c in 0..nz {
            for (i, r) in rows.iter().enumerate() {
                col[i] = r[c] / wb.map_or(1.0, |w| w[i].max(f64::MIN_POSITIVE));
            }
            for (p, pt) in self.points.iter().enumerate() {
                let v = interpolate(tb, &col, pt.time);
                per_point[p][c] = if wb.is_some() { v * pt.weight } else { v };
            }
        }
        for r in per_point {
            out.extend(r);
        }
        out
    }

    fn start_from_point(&self, p: &NlpPoint) -> colloc_ipopt::Start {
        let same = p.scheme == self.scheme.name()
            && p.point_time.len() == self.points.len()
            && p.point_time
                .iter()
                .zip(&self.points)
                .all(|(a, b)| (a - b.time).abs() < 1e-12);
        let flat = |r: &[Vec<f64>]| r.iter().flatten().copied().collect::<Vec<f64>>();
        if same {
            let mut lambda = flat(&p.defect_lambda);
            lambda.extend(flat(&p.path_lambda));
            return colloc_ipopt::Start::primal(flat(&p.x)).with_multipliers(
                flat(&p.z_lower),
                flat(&p.z_upper),
                lambda,
            );
        }
        let x = self.interpolate_points(&p.point_time, &p.x, None);
        let zl = self.interpolate_points(&p.point_time, &p.z_lower, Some(&p.point_weight));
        let zu = self.interpolate_points(&p.point_time, &p.z_upper, Some(&p.point_weight));
        let nx = self.layout.num_states();
        let nm = self.layout.muscles;
        let (times, kinds) = self.defect_times_and_kinds();
        let mut lambda = Vec::with_capacity(times.len() * nx + self.points.len() * nm);
        let cross = p.scheme != self.scheme.name();
        for (t, kind) in times.iter().zip(&kinds) {
            // The source's defect kind whose multipliers this defect takes
            // (module comment); None: it starts at 0.
            let want: Option<u8> = match (cross, self.scheme) {
                (false, _) => Some(*kind),
                (true, Scheme::HermiteSimpson) => (*kind == 1).then_some(0),
                (true, Scheme::Trapezoidal) => Some(1),
            };
            let src: Vec<usize> = (0..p.defect_time.len())
                .filter(|&d| Some(p.defect_kind[d]) == want)
                .collect();
            let tb: Vec<f64> = src.iter().map(|&d| p.defect_time[d]).collect();
            for r in 0..nx {
                let vb: Vec<f64> = src.iter().map(|&d| p.defect_lambda[d][r]).collect();
                lambda.push(if tb.len() >= 2 {
                    interpolate(&tb, &vb, *t)
                } else {
                    0.0
                });
            }
        }
        if self.layout.implicit && !p.path_lambda.is_empty() {
            for pt in &self.points {
                for k in 0..nm {
                    let vb: Vec<f64> = p
                        .path_lambda
                        .iter()
                        .zip(&p.point_weight)
                        .map(|(r, w)| r[k] / w.max(f64::MIN_POSITIVE))
                        .collect();
                    lambda.push(interpolate(&p.point_time, &vb, pt.time) * pt.weight);
                }
            }
        } else if self.layout.implicit {
            lambda.resize(lambda.len() + self.points.len() * nm, 0.0);
        }
        colloc_ipopt::Start::primal(x).with_multipliers(zl, zu, lambda)
    }

    /// This NLP's variables from a previous solution's node trajectory
    /// (any back-end's): states, stimulations and, in the implicit form, the
    /// CE velocities, interpolated onto the points; the NLP's own start
    /// where the trajectory has no value.
    fn primal_from_series(&self, from: &WarmStart) -> Vec<f64> {
        let l = self.layout;
        let nz = l.num_z();
        let tr = &from.trajectory;
        let mut x = vec![0.0; self.points.len() * nz];
        self.initial_point_into(&mut x);
        if tr.len() < 2 {
            return x;
        }
        let mut series: Vec<(usize, Vec<f64>)> = (0..l.num_states())
            .map(|i| (i, tr.state_series(i)))
            .collect();
        series.extend((0..l.muscles).map(|k| (l.stimulation(k), tr.control_series(k))));
        if let (true, Some(v)) = (l.implicit, &from.ce_velocity) {
            series.extend(
                (0..l.muscles).map(|k| (l.ce_velocity(k), v.iter().map(|r| r[k]).collect())),
            );
        }
        for (pi, p) in self.points.iter().enumerate() {
            for (i, s) in &series {
                let v = interpolate(&tr.time, s, p.time);
                if v.is_finite() {
                    x[pi * nz + i] = v;
                }
            }
        }
        self.clamp_into_bounds(&mut x);
        x
    }
}
