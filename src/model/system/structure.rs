//! The sparsity structures of the model's Jacobians and Hessian, in the
//! order their values are written.

use super::Model;

impl Model {
    /// Structure of df/dz: (state row, z column), in the order values are written.
    pub fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        let l = self.layout();
        let mut s = Vec::new();
        for j in 0..l.joints {
            s.push((l.angle(j), l.velocity(j)));
        }
        for r in 0..l.joints {
            for j in 0..l.joints {
                s.push((l.velocity(r), l.angle(j)));
            }
            for j in 0..l.joints {
                s.push((l.velocity(r), l.velocity(j)));
            }
            for k in 0..l.muscles {
                s.push((l.velocity(r), l.ce_length(k)));
            }
        }
        for k in 0..l.muscles {
            s.push((l.calcium(k), l.calcium(k)));
            s.push((l.calcium(k), l.stimulation(k)));
        }
        for k in 0..l.muscles {
            if l.implicit {
                s.push((l.ce_length(k), l.ce_velocity(k)));
                continue;
            }
            for j in self.crossed_joints(k) {
                s.push((l.ce_length(k), l.angle(j)));
            }
            s.push((l.ce_length(k), l.calcium(k)));
            s.push((l.ce_length(k), l.ce_length(k)));
        }
        s
    }

    /// Whether state equation `row` is linear in z (its Jacobian row is
    /// constant): q' = omega, g' = b9 (s - g) and, in the implicit form, eps' = v.
    pub fn is_linear_row(&self, row: usize) -> bool {
        let l = self.layout();
        row < l.joints || (row >= 2 * l.joints && (row < l.ce_length(0) || l.implicit))
    }

    /// Structure of the Jacobian of the implicit form's force-velocity
    /// residuals: (muscle, z column). Empty for the explicit form.
    pub fn path_jacobian_structure(&self) -> Vec<(usize, usize)> {
        let l = self.layout();
        let mut s = Vec::new();
        if !l.implicit {
            return s;
        }
        for k in 0..l.muscles {
            for j in self.crossed_joints(k) {
                s.push((k, l.angle(j)));
            }
            s.push((k, l.calcium(k)));
            s.push((k, l.ce_length(k)));
            s.push((k, l.ce_velocity(k)));
        }
        s
    }

    /// Structure of the Hessian of any weighted sum of f and E in z, lower
    /// triangle (row >= column): the joint angles and velocities couple with
    /// each other; a muscle's calcium and CE length couple only with the
    /// joint angles and with themselves; the stimulation enters linearly.
    pub fn hessian_structure(&self) -> Vec<(usize, usize)> {
        let l = self.layout();
        let mut s = Vec::new();
        for a in 0..2 * l.joints {
            for b in 0..=a {
                s.push((a, b));
            }
        }
        for k in 0..l.muscles {
            for j in self.crossed_joints(k) {
                s.push((l.calcium(k), l.angle(j)));
            }
            s.push((l.calcium(k), l.calcium(k)));
        }
        for k in 0..l.muscles {
            for j in 0..l.joints {
                s.push((l.ce_length(k), l.angle(j)));
            }
            s.push((l.ce_length(k), l.calcium(k)));
            s.push((l.ce_length(k), l.ce_length(k)));
        }
        if l.implicit {
            for k in 0..l.muscles {
                for j in self.crossed_joints(k) {
                    s.push((l.ce_velocity(k), l.angle(j)));
                }
                s.push((l.ce_velocity(k), l.calcium(k)));
                s.push((l.ce_velocity(k), l.ce_length(k)));
                s.push((l.ce_velocity(k), l.ce_velocity(k)));
            }
        }
        s
    }

    /// Variables of z in which f or E is nonlinear (directions of the
    /// second-derivative passes).
    pub fn nonlinear_variables(&self) -> Vec<usize> {
        let l = self.layout();
        let mut v: Vec<usize> = (0..l.num_states()).collect();
        if l.implicit {
            v.extend((0..l.muscles).map(|k| l.ce_velocity(k)));
        }
        v
    }
}
