//! The rigid motion an unsupported body would make (issue #11, item 2): when a stage ends
//! `Unsupported`, the engine names the rigid motion that its active contacts leave free and
//! that the stage's load drives, so that "the grip cannot hold the body" says *how* it goes:
//! a rotation about the grip axis, a slide down between the fingers, a fall.
//!
//! Method (a small dense computation on the rigid modes, done once per `Unsupported`):
//! 1. The rigid velocity fields `v(x) = t + ω × (x − c)` about the centroid `c` of the nodes,
//!    in the unknowns `w = (t, L ω)` (`L`: the engine's length scale, so that both parts have
//!    the unit of a velocity).
//! 2. Constraint rows: a sticking node moves with its obstacle (`D` rows), a slipping node
//!    keeps its normal gap rate (1 row: `n · v(x_a) = 0`), a fixed dof does not move. Motions
//!    are relative to the obstacles touched (taken as fixed). The free motions are the null
//!    space of these rows (eigenvalues of `CᵀC` below 1e-10 of the largest, rows of unit
//!    norm).
//! 3. The drive: the resultant force and moment of the stage's load *rate* (`λ̇ f + β̇ e`, what
//!    the contacts cannot keep balancing); where that is zero or does no work on the free
//!    motions, the load itself (`λ f + β e`).
//! 4. The motion: the free motion along which the drive does the most work per unit kinetic
//!    energy, every node weighted equally (`w ∝ P (Pᵀ W P)⁻¹ Pᵀ g`, `P` a basis of the free
//!    motions, `W` the nodes' rigid-mode Gram matrix): the direction the body would start to
//!    move in, were its mass spread evenly over its nodes.
//!
//! If the contacts with their modes admit no driven rigid motion, the motion is not named
//! (`None`): the loss of equilibrium then involves the body's deformation and its sticking
//! contacts (e.g. a limit point of a lift test reached with some finger nodes still sticking).
//! A guess — the motion that would be free if every contact slipped — was tried and dropped:
//! on the tomato lift-test fixture it named a screw about an axis 15 cm from the body, which
//! says nothing a user can act on.
use nalgebra::{DMatrix, DVector, SVector};
use serde::{Deserialize, Serialize};

use super::{Engine, Mode, Stage, State};

/// A rigid motion of the body, `v(x) = translation + rotation × (x − point)`, scaled so that
/// its fastest node moves at unit speed. `point` lies on the screw axis when the motion turns
/// (then `translation` is the slide along the axis), else it is the nodes' centroid. In 2D the
/// third components of `translation` and `point` are 0 and `rotation` is `(0, 0, ω)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RigidMotion {
    /// Velocity of `point` (m per unit motion).
    pub translation: [f64; 3],
    /// Angular velocity (rad per unit motion).
    pub rotation: [f64; 3],
    /// Reference point (m): on the screw axis for a turning motion.
    pub point: [f64; 3],
    /// Dimension of the rigid motions left free (of 6 in 3D, 3 in 2D).
    pub free: usize,
}

impl RigidMotion {
    /// Whether the motion turns (a rotation moving some node by more than 1e-3 of the
    /// fastest node's speed is kept; a smaller one is set to zero).
    pub fn turns(&self) -> bool {
        norm3(&self.rotation) > 0.0
    }

    /// A sentence naming the motion, e.g. "rotation about (+0.000, +1.000, +0.000) through
    /// (0.0123, 0.0000, 0.0350) m" or "translation along (+0.707, +0.000, -0.707)".
    pub fn describe(&self) -> String {
        // components that print as ±0.000 are written as +0.000
        let z = |x: f64| if x.abs() < 5e-4 { 0.0 } else { x };
        let v = |a: &[f64; 3]| format!("({:+.3}, {:+.3}, {:+.3})", z(a[0]), z(a[1]), z(a[2]));
        let zp = |x: f64| if x.abs() < 5e-5 { 0.0 } else { x };
        if !self.turns() {
            let t = unit3(&self.translation);
            return format!("translation along {}", v(&t));
        }
        let axis = unit3(&self.rotation);
        let mut s = format!(
            "rotation about {} through ({:.4}, {:.4}, {:.4}) m",
            v(&axis),
            zp(self.point[0]),
            zp(self.point[1]),
            zp(self.point[2])
        );
        let slide = norm3(&self.translation);
        if slide > 1e-3 {
            s.push_str(&format!(
                " with a slide along the axis ({:.3} of the fastest node's speed)",
                slide
            ));
        }
        s
    }
}

fn norm3(a: &[f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

fn unit3(a: &[f64; 3]) -> [f64; 3] {
    let n = norm3(a);
    if n > 0.0 {
        [a[0] / n, a[1] / n, a[2] / n]
    } else {
        [0.0; 3]
    }
}

/// Number of rigid modes in `D` dimensions.
fn n_rigid(d: usize) -> usize {
    if d == 2 {
        3
    } else {
        6
    }
}

/// The `D × r` map from `w = (t, L ω)` to the velocity at offset `y = x − c`.
fn jacobian<const D: usize>(y: &SVector<f64, D>, l: f64) -> DMatrix<f64> {
    let r = n_rigid(D);
    let mut j = DMatrix::zeros(D, r);
    for d in 0..D {
        j[(d, d)] = 1.0;
    }
    if D == 2 {
        // ω × y = ω (−y₁, y₀)
        j[(0, 2)] = -y[1] / l;
        j[(1, 2)] = y[0] / l;
    } else if D == 3 {
        // (ω × y)_i = ε_ijk ω_j y_k
        j[(0, 4)] = y[2] / l;
        j[(0, 5)] = -y[1] / l;
        j[(1, 3)] = -y[2] / l;
        j[(1, 5)] = y[0] / l;
        j[(2, 3)] = y[1] / l;
        j[(2, 4)] = -y[0] / l;
    }
    j
}

impl<const D: usize> Engine<D> {
    /// The rigid motion a body that the contacts cannot hold would make at `st` in `stage`
    /// (module docs); `None` where no driven rigid motion is free.
    pub(super) fn free_motion(&self, st: &State<D>, stage: &Stage<D>) -> Option<RigidMotion> {
        let l = self.length_scale;
        let pos = &self.body.positions;
        let n = pos.len();
        if n == 0 {
            return None;
        }
        let mut c = SVector::<f64, D>::zeros();
        for p in pos {
            c += p;
        }
        c /= n as f64;
        let r = n_rigid(D);
        // Gram matrix of the rigid modes over the nodes (equal weights).
        let mut w = DMatrix::<f64>::zeros(r, r);
        for p in pos {
            let j = jacobian::<D>(&(p - c), l);
            w += j.transpose() * &j;
        }
        // The drive: generalized rigid force of a load given per global dof / per candidate.
        let resultant = |f_global: &dyn Fn(usize) -> f64, cand: &[f64], cand_scale: f64| {
            let mut g = DVector::<f64>::zeros(r);
            for (i, p) in pos.iter().enumerate() {
                let f = SVector::<f64, D>::from_fn(|d, _| f_global(D * i + d));
                if f != SVector::<f64, D>::zeros() {
                    g += jacobian::<D>(&(p - c), l).transpose()
                        * DVector::from_column_slice(f.as_slice());
                }
            }
            if cand_scale != 0.0 {
                for (a, x0) in self.body.x0.iter().enumerate() {
                    let mut f = SVector::<f64, D>::zeros();
                    for d in 0..D {
                        if let Some(k) = self.body.dof[a][d] {
                            f[d] = cand_scale * cand[k];
                        }
                    }
                    if f != SVector::<f64, D>::zeros() {
                        g += jacobian::<D>(&(x0 - c), l).transpose()
                            * DVector::from_column_slice(f.as_slice());
                    }
                }
            }
            g
        };
        let load = &self.body.load;
        let body_extra = !st.extra_body.is_empty();
        let drive = |lam: f64, beta: f64| {
            let f = |k: usize| {
                lam * load[k]
                    + if body_extra {
                        beta * st.extra_body[k]
                    } else {
                        0.0
                    }
            };
            resultant(&f, &st.extra_load, if body_extra { 0.0 } else { beta })
        };
        let drives = [
            drive(stage.load_rate, stage.extra_rate),
            drive(st.lambda, st.extra_factor),
        ];
        // Constraint rows: fixed dofs, then the contacts.
        let mut fixed_rows: Vec<DVector<f64>> = Vec::new();
        if !self.body.floating {
            let mut free = vec![false; self.body.n_dof()];
            for k in 0..self.body.m {
                free[self.body.global_dof(k)] = true;
            }
            for &g in self.body.interior_dofs() {
                free[g] = true;
            }
            for (g, f) in free.iter().enumerate() {
                if !f {
                    let j = jacobian::<D>(&(pos[g / D] - c), l);
                    fixed_rows.push(j.row(g % D).transpose());
                }
            }
        }
        {
            let mut rows = fixed_rows;
            for (a, ct) in st.contacts.iter().enumerate() {
                let (k, stick) = match ct.mode {
                    Mode::Free => continue,
                    Mode::Stick { obstacle } => (obstacle, true),
                    Mode::Slip { obstacle } => (obstacle, false),
                };
                let j = jacobian::<D>(&(self.position(st, a) - c), l);
                if stick {
                    for d in 0..D {
                        rows.push(j.row(d).transpose());
                    }
                } else {
                    let nrm = self.active_normal(st, a, k);
                    let nv = DVector::from_column_slice(nrm.as_slice());
                    rows.push(j.transpose() * nv);
                }
            }
            let mut ctc = DMatrix::<f64>::zeros(r, r);
            for row in &rows {
                let nr = row.norm();
                if nr > 0.0 {
                    ctc += row * row.transpose() / (nr * nr);
                }
            }
            let eig = ctc.symmetric_eigen();
            let top = eig.eigenvalues.iter().fold(0.0f64, |m, &x| m.max(x));
            let basis: Vec<usize> = (0..r)
                .filter(|&i| eig.eigenvalues[i] <= 1e-10 * top.max(1.0))
                .collect();
            if basis.is_empty() {
                return None;
            }
            let p = DMatrix::from_fn(r, basis.len(), |i, j| eig.eigenvectors[(i, basis[j])]);
            let pwp = p.transpose() * &w * &p;
            let pwp_inv = pwp.try_inverse()?;
            for g in &drives {
                let gp = p.transpose() * g;
                if !(gp.norm() > 1e-9 * g.norm()) {
                    continue;
                }
                let z = &p * (&pwp_inv * gp);
                let t = SVector::<f64, D>::from_fn(|d, _| z[d]);
                let omega: Vec<f64> = (D..r).map(|i| z[i] / l).collect();
                return Some(self.named(t, &omega, c, basis.len()));
            }
        }
        None
    }

    /// Normalises the motion `t + ω × (x − c)` to unit top speed over the nodes and moves its
    /// reference point onto the screw axis.
    fn named(
        &self,
        t: SVector<f64, D>,
        omega: &[f64],
        c: SVector<f64, D>,
        free: usize,
    ) -> RigidMotion {
        let to3 = |v: &[f64]| {
            let mut o = [0.0; 3];
            o[..v.len().min(3)].copy_from_slice(&v[..v.len().min(3)]);
            o
        };
        let mut t3 = to3(t.as_slice());
        let om3 = if D == 2 {
            [0.0, 0.0, omega[0]]
        } else {
            to3(omega)
        };
        let c3 = to3(c.as_slice());
        // top speed over the nodes
        let mut top: f64 = 0.0;
        for p in &self.body.positions {
            let y = to3((p - c).as_slice());
            let v = [
                t3[0] + om3[1] * y[2] - om3[2] * y[1],
                t3[1] + om3[2] * y[0] - om3[0] * y[2],
                t3[2] + om3[0] * y[1] - om3[1] * y[0],
            ];
            top = top.max(norm3(&v));
        }
        let s = if top > 0.0 { 1.0 / top } else { 1.0 };
        let mut om = om3.map(|x| x * s);
        t3 = t3.map(|x| x * s);
        let w2 = om[0] * om[0] + om[1] * om[1] + om[2] * om[2];
        let mut point = c3;
        if w2 > 0.0 && w2.sqrt() * self.length_scale > 1e-3 {
            // axis point closest to c: p = c + ω × t / |ω|²; slide along the axis (ω̂·t) ω̂
            let cr = [
                om[1] * t3[2] - om[2] * t3[1],
                om[2] * t3[0] - om[0] * t3[2],
                om[0] * t3[1] - om[1] * t3[0],
            ];
            for i in 0..3 {
                point[i] = c3[i] + cr[i] / w2;
            }
            let along = (om[0] * t3[0] + om[1] * t3[1] + om[2] * t3[2]) / w2;
            t3 = om.map(|x| x * along);
        } else {
            om = [0.0; 3];
        }
        RigidMotion {
            translation: t3,
            rotation: om,
            point,
            free,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_jacobian_is_the_cross_product() {
        let y = SVector::<f64, 3>::new(0.3, -0.2, 0.5);
        let l = 2.0;
        let j = jacobian::<3>(&y, l);
        let omega = [0.7, -1.1, 0.4];
        let w = DVector::from_vec(vec![
            0.0,
            0.0,
            0.0,
            l * omega[0],
            l * omega[1],
            l * omega[2],
        ]);
        let v = &j * w;
        let cross = [
            omega[1] * y[2] - omega[2] * y[1],
            omega[2] * y[0] - omega[0] * y[2],
            omega[0] * y[1] - omega[1] * y[0],
        ];
        for i in 0..3 {
            assert!((v[i] - cross[i]).abs() < 1e-15);
        }
        let y2 = SVector::<f64, 2>::new(0.3, -0.2);
        let j2 = jacobian::<2>(&y2, l);
        let v2 = &j2 * DVector::from_vec(vec![0.0, 0.0, l * 0.5]);
        assert!((v2[0] - 0.5 * 0.2).abs() < 1e-15 && (v2[1] - 0.5 * 0.3).abs() < 1e-15);
    }

    #[test]
    fn describe_names_translations_and_rotations() {
        let m = RigidMotion {
            translation: [0.0, 0.0, -1.0],
            rotation: [0.0; 3],
            point: [0.0; 3],
            free: 6,
        };
        assert_eq!(m.describe(), "translation along (+0.000, +0.000, -1.000)");
        let r = RigidMotion {
            translation: [0.0; 3],
            rotation: [0.0, 20.0, 0.0],
            point: [0.01, 0.0, 0.035],
            free: 1,
        };
        assert_eq!(
            r.describe(),
            "rotation about (+0.000, +1.000, +0.000) through (0.0100, 0.0000, 0.0350) m"
        );
    }
}
