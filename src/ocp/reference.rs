//! The reference trajectories x_d(t) of eq. (1): the measured joint angles,
//! one natural cubic spline per joint, with their velocities and
//! accelerations.

/// The measured joint angles as smooth functions of time.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    /// One spline per joint, angles in rad.
    splines: Vec<CubicSpline>,
    /// First and last time of the measured table, s (the splines are
    /// meaningful inside it; NERD pads the grid with samples up to it).
    table_range: (f64, f64),
    /// The filtered accelerations the acceleration-tracking term follows,
    /// rad/s^2: node times and, per joint, a value per time (linear in
    /// between); `None` unless the objective weights accelerations.
    filtered_acceleration: Option<(Vec<f64>, Vec<Vec<f64>>)>,
}

impl Reference {
    /// Splines through `angles_rad[j]` at `time` (at least 2 strictly
    /// increasing times, checked by the caller).
    pub fn new(time: &[f64], angles_rad: &[Vec<f64>]) -> Self {
        Reference {
            splines: angles_rad
                .iter()
                .map(|a| CubicSpline::new(time, a))
                .collect(),
            table_range: (time[0], time[time.len() - 1]),
            filtered_acceleration: None,
        }
    }

    /// Sets the filtered accelerations: `time` strictly increasing (at least
    /// 2), `per_joint[j][i]` joint j's acceleration at `time[i]`, rad/s^2.
    pub fn set_filtered_acceleration(&mut self, time: Vec<f64>, per_joint: Vec<Vec<f64>>) {
        self.filtered_acceleration = Some((time, per_joint));
    }

    /// Joint j's filtered acceleration at t, rad/s^2 (linear between the
    /// table's times, its end values outside); 0 without a table.
    pub fn filtered_acceleration(&self, j: usize, t: f64) -> f64 {
        let Some((time, values)) = &self.filtered_acceleration else {
            return 0.0;
        };
        let v = &values[j];
        let n = time.len();
        if t <= time[0] {
            return v[0];
        }
        if t >= time[n - 1] {
            return v[n - 1];
        }
        let i = time.partition_point(|&x| x <= t).clamp(1, n - 1) - 1;
        let u = (t - time[i]) / (time[i + 1] - time[i]);
        v[i] + u * (v[i + 1] - v[i])
    }

    /// Number of joints.
    pub fn joints(&self) -> usize {
        self.splines.len()
    }

    /// Angle, velocity and acceleration of joint j at t (rad, rad/s, rad/s^2).
    pub fn at(&self, j: usize, t: f64) -> (f64, f64, f64) {
        self.splines[j].eval(t)
    }

    /// Reference angles and velocities at t, written into the first 2n
    /// entries of `x_ref` (the state's layout: angles, then velocities).
    pub fn state_at(&self, t: f64, x_ref: &mut [f64]) {
        let n = self.splines.len();
        for j in 0..n {
            let (a, v, _) = self.splines[j].eval(t);
            x_ref[j] = a;
            x_ref[n + j] = v;
        }
    }

    /// First and last time of the measured table, s.
    pub fn table_range(&self) -> (f64, f64) {
        self.table_range
    }
}

/// A natural cubic spline through (t_i, y_i), t strictly increasing.
#[derive(Debug, Clone, PartialEq)]
pub struct CubicSpline {
    t: Vec<f64>,
    y: Vec<f64>,
    /// Second derivatives at the knots.
    m: Vec<f64>,
}

impl CubicSpline {
    /// Needs at least 2 points and strictly increasing t (checked by the caller).
    pub fn new(t: &[f64], y: &[f64]) -> Self {
        let n = t.len();
        let mut m = vec![0.0; n];
        if n > 2 {
            // Tridiagonal system for interior second derivatives (Thomas algorithm).
            let mut a = vec![0.0; n];
            let mut b = vec![0.0; n];
            let mut c = vec![0.0; n];
            let mut d = vec![0.0; n];
            for i in 1..n - 1 {
                let h0 = t[i] - t[i - 1];
                let h1 = t[i + 1] - t[i];
                a[i] = h0;
                b[i] = 2.0 * (h0 + h1);
                c[i] = h1;
                d[i] = 6.0 * ((y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0);
            }
            for i in 2..n - 1 {
                let w = a[i] / b[i - 1];
                b[i] -= w * c[i - 1];
                d[i] -= w * d[i - 1];
            }
            m[n - 2] = d[n - 2] / b[n - 2];
            for i in (1..n - 2).rev() {
                m[i] = (d[i] - c[i] * m[i + 1]) / b[i];
            }
        }
        CubicSpline {
            t: t.to_vec(),
            y: y.to_vec(),
            m,
        }
    }

    fn interval(&self, x: f64) -> usize {
        let n = self.t.len();
        match self
            .t
            .binary_search_by(|v| v.partial_cmp(&x).unwrap_or(std::cmp::Ordering::Less))
        {
            Ok(i) => i.min(n - 2),
            Err(i) => i.saturating_sub(1).min(n - 2),
        }
    }

    /// Value, first and second derivative at x.
    pub fn eval(&self, x: f64) -> (f64, f64, f64) {
        let i = self.interval(x);
        let (t0, t1) = (self.t[i], self.t[i + 1]);
        let h = t1 - t0;
        let a = (t1 - x) / h;
        let b = (x - t0) / h;
        let (m0, m1) = (self.m[i], self.m[i + 1]);
        let (y0, y1) = (self.y[i], self.y[i + 1]);
        let v = a * y0 + b * y1 + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * h * h / 6.0;
        let d = (y1 - y0) / h + (-(3.0 * a * a - 1.0) * m0 + (3.0 * b * b - 1.0) * m1) * h / 6.0;
        let dd = a * m0 + b * m1;
        (v, d, dd)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reproduces_a_cubic_in_the_interior_and_passes_through_knots() {
        let t: Vec<f64> = (0..40).map(|i| i as f64 * 0.05).collect();
        let y: Vec<f64> = t.iter().map(|&x| (3.0 * x).sin()).collect();
        let s = CubicSpline::new(&t, &y);
        for (i, &ti) in t.iter().enumerate() {
            assert!((s.eval(ti).0 - y[i]).abs() < 1e-12);
        }
        let (v, d, _) = s.eval(1.0123);
        assert!((v - (3.0f64 * 1.0123).sin()).abs() < 1e-5);
        assert!((d - 3.0 * (3.0f64 * 1.0123).cos()).abs() < 1e-3);
    }
}
