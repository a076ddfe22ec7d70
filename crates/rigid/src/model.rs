//! Contacts, external loads and the grasp model (contact frames and the grasp map).
//!
//! Conventions: SI units; each contact has a position `p`, an **inward** unit normal `n`
//! (pointing into the object, the direction a finger pushes) and a Coulomb friction
//! coefficient `μ ≥ 0`. A contact force `f = f_n n + f_t` is admissible when
//! `‖f_t‖ ≤ μ f_n` (friction cone of half-angle `arctan μ`). Torques are taken about the
//! origin: in 2D the scalar `τ = p_x f_y − p_y f_x`, in 3D `τ = p × f`. (The thesis's
//! eq. 2.3 writes `f_x p_y − f_y p_x = −τ`; its sum vanishes exactly when ours does.)
//!
//! Wrench coordinates used by the force-closure tests and ε quality are `(f, τ / L)` with a
//! characteristic length `L` (default: the largest distance of a contact from the contacts'
//! centroid), so that forces and torques are measured in the same unit (newtons).

use crate::RigidError;
use serde::{Deserialize, Deserializer, Serialize};

/// Reads `[f64; N]` from a list of exactly `N` numbers. A plain `[f64; N]` field read from
/// TOML silently drops the extra components (`position = [x, y, z]` in a 2D scenario became
/// `[x, y]`); this names the wrong length instead.
fn exactly<'de, D: Deserializer<'de>, const N: usize>(d: D) -> Result<[f64; N], D::Error> {
    let v = Vec::<f64>::deserialize(d)?;
    let len = v.len();
    v.try_into()
        .map_err(|_| serde::de::Error::invalid_length(len, &format!("{N} components").as_str()))
}

/// A frictional point contact in the plane.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Contact2 {
    /// Contact point (m).
    #[serde(deserialize_with = "exactly")]
    pub position: [f64; 2],
    /// Inward normal (into the object); normalized on use, must be non-zero.
    #[serde(deserialize_with = "exactly")]
    pub normal: [f64; 2],
    /// Coulomb friction coefficient μ ≥ 0 (cone half-angle arctan μ).
    pub mu: f64,
}

/// A frictional point contact in space.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Contact3 {
    /// Contact point (m).
    #[serde(deserialize_with = "exactly")]
    pub position: [f64; 3],
    /// Inward normal (into the object); normalized on use, must be non-zero.
    #[serde(deserialize_with = "exactly")]
    pub normal: [f64; 3],
    /// Coulomb friction coefficient μ ≥ 0 (cone half-angle arctan μ).
    pub mu: f64,
}

/// An external load on a planar body (the disturbance the contacts must resist).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Load2 {
    /// A force (N) applied at a point (m) (the thesis's "third force").
    Force {
        /// Point of application (m).
        point: [f64; 2],
        /// Force (N).
        force: [f64; 2],
    },
    /// Gravity `m g` acting at the centre of mass.
    Gravity {
        /// Centre of mass (m).
        com: [f64; 2],
        /// Mass (kg).
        mass: f64,
        /// Gravitational acceleration (m/s²), e.g. `[0, -9.8]`.
        g: [f64; 2],
    },
    /// A general wrench: force (N) and torque about the origin (N·m).
    Wrench {
        /// Force (N).
        force: [f64; 2],
        /// Torque about the origin (N·m) (counter-clockwise positive).
        torque: f64,
    },
}

/// An external load on a spatial body.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Load3 {
    /// A force (N) applied at a point (m).
    Force {
        /// Point of application (m).
        point: [f64; 3],
        /// Force (N).
        force: [f64; 3],
    },
    /// Gravity `m g` acting at the centre of mass.
    Gravity {
        /// Centre of mass (m).
        com: [f64; 3],
        /// Mass (kg).
        mass: f64,
        /// Gravitational acceleration (m/s²), e.g. `[0, 0, -9.8]`.
        g: [f64; 3],
    },
    /// A general wrench: force (N) and torque about the origin (N·m).
    Wrench {
        /// Force (N).
        force: [f64; 3],
        /// Torque about the origin (N·m).
        torque: [f64; 3],
    },
}

/// One contact with its orthonormal frame, as used by every solver in this crate.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactFrame {
    /// Contact point (m) (z = 0 in 2D).
    pub position: [f64; 3],
    /// Unit inward normal.
    pub normal: [f64; 3],
    /// Unit tangents completing the frame: one in 2D (the normal turned by +90°), two in 3D.
    pub tangents: Vec<[f64; 3]>,
    /// Friction coefficient.
    pub mu: f64,
}

impl ContactFrame {
    /// Number of force unknowns of this contact: 1 when frictionless, else the dimension.
    pub fn nvars(&self) -> usize {
        if self.mu > 0.0 {
            1 + self.tangents.len()
        } else {
            1
        }
    }

    /// Direction of local force component `j` (0 = normal, then the tangents).
    pub fn direction(&self, j: usize) -> [f64; 3] {
        if j == 0 {
            self.normal
        } else {
            self.tangents[j - 1]
        }
    }
}

/// A set of point contacts on one rigid body in 2D (`dim = 2`) or 3D (`dim = 3`).
#[derive(Debug, Clone, PartialEq)]
pub struct GraspModel {
    /// Space dimension, 2 or 3.
    pub dim: usize,
    /// The contacts, in input order.
    pub contacts: Vec<ContactFrame>,
    /// Characteristic length L (m) dividing torques in wrench coordinates `(f, τ/L)`.
    pub torque_length: f64,
}

pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(crate) fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn check_mu(index: usize, mu: f64) -> Result<(), RigidError> {
    if !mu.is_finite() || mu < 0.0 {
        return Err(RigidError::BadFriction { contact: index, mu });
    }
    Ok(())
}

fn unit(index: usize, n: [f64; 3]) -> Result<[f64; 3], RigidError> {
    let len = norm(n);
    if !finite(&n) || len.is_nan() {
        return Err(RigidError::BadNormal {
            contact: index,
            reason: "normal is not finite".into(),
        });
    }
    if len < 1e-12 {
        return Err(RigidError::BadNormal {
            contact: index,
            reason: "normal is zero".into(),
        });
    }
    Ok([n[0] / len, n[1] / len, n[2] / len])
}

/// Builds the orthonormal tangents of a 3D contact: `t1` from the axis least aligned with
/// `n`, `t2 = n × t1` (deterministic).
fn tangents_3d(n: [f64; 3]) -> [[f64; 3]; 2] {
    let a = if n[0].abs() <= n[1].abs() && n[0].abs() <= n[2].abs() {
        [1.0, 0.0, 0.0]
    } else if n[1].abs() <= n[2].abs() {
        [0.0, 1.0, 0.0]
    } else {
        [0.0, 0.0, 1.0]
    };
    let t = cross(n, a);
    let l = norm(t);
    let t1 = [t[0] / l, t[1] / l, t[2] / l];
    let t2 = cross(n, t1);
    [t1, t2]
}

impl GraspModel {
    /// A planar grasp. Errors: no contacts, non-finite data, zero normal, μ < 0, two
    /// contacts at the same point (closer than 1e-9 of the grasp's size).
    pub fn planar(contacts: &[Contact2]) -> Result<Self, RigidError> {
        let mut frames = Vec::with_capacity(contacts.len());
        for (i, c) in contacts.iter().enumerate() {
            if !finite(&c.position) {
                return Err(RigidError::NonFinite {
                    what: format!("contact {i} position"),
                });
            }
            check_mu(i, c.mu)?;
            let n = unit(i, [c.normal[0], c.normal[1], 0.0])?;
            frames.push(ContactFrame {
                position: [c.position[0], c.position[1], 0.0],
                normal: n,
                tangents: vec![[-n[1], n[0], 0.0]],
                mu: c.mu,
            });
        }
        Self::finish(2, frames)
    }

    /// A spatial grasp; same checks as [`GraspModel::planar`].
    pub fn spatial(contacts: &[Contact3]) -> Result<Self, RigidError> {
        let mut frames = Vec::with_capacity(contacts.len());
        for (i, c) in contacts.iter().enumerate() {
            if !finite(&c.position) {
                return Err(RigidError::NonFinite {
                    what: format!("contact {i} position"),
                });
            }
            check_mu(i, c.mu)?;
            let n = unit(i, c.normal)?;
            frames.push(ContactFrame {
                position: c.position,
                normal: n,
                tangents: tangents_3d(n).to_vec(),
                mu: c.mu,
            });
        }
        Self::finish(3, frames)
    }

    fn finish(dim: usize, contacts: Vec<ContactFrame>) -> Result<Self, RigidError> {
        if contacts.is_empty() {
            return Err(RigidError::NoContacts);
        }
        let k = contacts.len() as f64;
        let mut c = [0.0; 3];
        for f in &contacts {
            for (a, &p) in c.iter_mut().zip(&f.position) {
                *a += p / k;
            }
        }
        let mut size: f64 = 0.0;
        for f in &contacts {
            let d = [
                f.position[0] - c[0],
                f.position[1] - c[1],
                f.position[2] - c[2],
            ];
            size = size.max(norm(d));
        }
        let scale = size.max(
            contacts
                .iter()
                .map(|f| norm(f.position))
                .fold(0.0, f64::max),
        );
        for i in 0..contacts.len() {
            for j in i + 1..contacts.len() {
                let (a, b) = (contacts[i].position, contacts[j].position);
                let d = norm([a[0] - b[0], a[1] - b[1], a[2] - b[2]]);
                if d <= 1e-9 * scale.max(1e-300) || d == 0.0 {
                    return Err(RigidError::CoincidentContacts {
                        first: i,
                        second: j,
                    });
                }
            }
        }
        // A single contact has size 0: fall back to 1 m so that wrench coordinates exist.
        let torque_length = if size > 0.0 { size } else { 1.0 };
        Ok(GraspModel {
            dim,
            contacts,
            torque_length,
        })
    }

    /// Replaces the characteristic length L (must be finite and > 0).
    pub fn with_torque_length(mut self, length: f64) -> Result<Self, RigidError> {
        if !length.is_finite() || length <= 0.0 {
            return Err(RigidError::BadSetting {
                name: "torque_length".into(),
                reason: format!("must be finite and > 0, got {length}"),
            });
        }
        self.torque_length = length;
        Ok(self)
    }

    /// Dimension of wrench space: 3 in 2D (f_x, f_y, τ_z), 6 in 3D.
    pub fn wrench_dim(&self) -> usize {
        if self.dim == 2 {
            3
        } else {
            6
        }
    }

    /// Wrench `(f, τ)` (physical torque, about the origin) of force `f` at point `p`.
    pub fn wrench_of(&self, p: [f64; 3], f: [f64; 3]) -> Vec<f64> {
        let t = cross(p, f);
        if self.dim == 2 {
            vec![f[0], f[1], t[2]]
        } else {
            vec![f[0], f[1], f[2], t[0], t[1], t[2]]
        }
    }

    /// Total number of force unknowns.
    pub fn nvars(&self) -> usize {
        self.contacts.iter().map(|c| c.nvars()).sum()
    }

    /// Offset of each contact's unknowns in the stacked vector.
    pub fn offsets(&self) -> Vec<usize> {
        let mut o = Vec::with_capacity(self.contacts.len());
        let mut k = 0;
        for c in &self.contacts {
            o.push(k);
            k += c.nvars();
        }
        o
    }

    /// Grasp map columns: wrench `(f, τ / scale)` of each unit local force component, in
    /// the order of the stacked unknowns. `torque_scale = 1` gives physical torques.
    pub fn grasp_columns(&self, torque_scale: f64) -> Vec<Vec<f64>> {
        let m = self.wrench_dim();
        let mut cols = Vec::with_capacity(self.nvars());
        for c in &self.contacts {
            for j in 0..c.nvars() {
                let mut w = self.wrench_of(c.position, c.direction(j));
                for v in w.iter_mut().take(m).skip(self.dim) {
                    *v /= torque_scale;
                }
                cols.push(w);
            }
        }
        cols
    }

    /// Global force vectors from stacked local components.
    pub fn global_forces(&self, x: &[f64]) -> Vec<[f64; 3]> {
        let mut out = Vec::with_capacity(self.contacts.len());
        let mut k = 0;
        for c in &self.contacts {
            let mut f = [0.0; 3];
            for j in 0..c.nvars() {
                let d = c.direction(j);
                for a in 0..3 {
                    f[a] += x[k + j] * d[a];
                }
            }
            k += c.nvars();
            out.push(f);
        }
        out
    }
}

/// Total external wrench `(f, τ)` (torque about the origin) of planar loads.
pub fn external_wrench_2d(loads: &[Load2]) -> Result<[f64; 3], RigidError> {
    let mut w = [0.0; 3];
    for (i, l) in loads.iter().enumerate() {
        let (f, t) = match *l {
            Load2::Force { point, force } => (force, point[0] * force[1] - point[1] * force[0]),
            Load2::Gravity { com, mass, g } => {
                if !mass.is_finite() || mass < 0.0 {
                    return Err(RigidError::BadLoad {
                        load: i,
                        reason: format!("mass must be finite and ≥ 0, got {mass}"),
                    });
                }
                let f = [mass * g[0], mass * g[1]];
                (f, com[0] * f[1] - com[1] * f[0])
            }
            Load2::Wrench { force, torque } => (force, torque),
        };
        if !finite(&f) || !t.is_finite() {
            return Err(RigidError::BadLoad {
                load: i,
                reason: "non-finite value".into(),
            });
        }
        w[0] += f[0];
        w[1] += f[1];
        w[2] += t;
    }
    Ok(w)
}

/// Total external wrench `(f, τ)` (torque about the origin) of spatial loads.
pub fn external_wrench_3d(loads: &[Load3]) -> Result<[f64; 6], RigidError> {
    let mut w = [0.0; 6];
    for (i, l) in loads.iter().enumerate() {
        let (f, t) = match *l {
            Load3::Force { point, force } => (force, cross(point, force)),
            Load3::Gravity { com, mass, g } => {
                if !mass.is_finite() || mass < 0.0 {
                    return Err(RigidError::BadLoad {
                        load: i,
                        reason: format!("mass must be finite and ≥ 0, got {mass}"),
                    });
                }
                let f = [mass * g[0], mass * g[1], mass * g[2]];
                (f, cross(com, f))
            }
            Load3::Wrench { force, torque } => (force, torque),
        };
        if !finite(&f) || !finite(&t) {
            return Err(RigidError::BadLoad {
                load: i,
                reason: "non-finite value".into(),
            });
        }
        for a in 0..3 {
            w[a] += f[a];
            w[3 + a] += t[a];
        }
    }
    Ok(w)
}
