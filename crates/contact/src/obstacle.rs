//! Rigid obstacles: plane / line (the table, a flat finger), sphere / circle (a hemispherical
//! fingertip, a round finger), and bounded planes (a 2D segment, a 3D disc).
//!
//! Conventions: an obstacle is a rigid *solid*; the body lives outside it. The signed gap of a
//! point `x` is ≥ 0 outside, < 0 inside (penetration), in metres. The contact normal `n` is
//! the unit outward normal of the obstacle surface at the closest point: it points *into the
//! body*, so a compressive contact force on the body is `ρ n` with `ρ ≥ 0`. Obstacles only
//! translate: the current shape is the reference shape shifted by an offset vector.
use nalgebra::SVector;
use serde::{Deserialize, Serialize};

/// Geometry of a rigid obstacle in its reference position.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Shape<const D: usize> {
    /// The half-space `n·(x − p) ≤ 0` is solid (3D: a plane such as the table; 2D: a line).
    Plane {
        /// A point of the surface (m).
        point: SVector<f64, D>,
        /// Unit normal pointing toward the body.
        normal: SVector<f64, D>,
    },
    /// A plane that only acts within `extent` of `point` measured in the plane (2D: a flat
    /// finger segment of length `2 extent`; 3D: a disc).
    BoundedPlane {
        /// Centre of the segment/disc (m).
        point: SVector<f64, D>,
        /// Unit normal pointing toward the body.
        normal: SVector<f64, D>,
        /// Half-length (2D) or radius (3D) of the active part (m).
        extent: f64,
    },
    /// A solid ball (3D: sphere, a hemispherical fingertip; 2D: a disc/circle).
    Sphere {
        /// Centre (m).
        center: SVector<f64, D>,
        /// Radius (m), > 0.
        radius: f64,
    },
}

/// A rigid obstacle with its friction coefficient. Unknown fields are refused (a problem file
/// from before `group` replaced `role` must be updated, not read with its gross-slip groups
/// silently gone).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Obstacle<const D: usize> {
    /// Name used in event logs and reports.
    pub name: String,
    /// Geometry in the reference position.
    pub shape: Shape<D>,
    /// Coulomb friction coefficient μ ≥ 0 between body and obstacle (0: frictionless).
    pub friction: f64,
    /// The rigid part this obstacle belongs to, if any: a stage's gross-slip stop names groups
    /// ([`crate::Stage::stop_on_gross_slip`]: every contact of the group slips). The engine
    /// knows nothing else of what an obstacle is for (fingers and tables are the grasp
    /// layer's).
    #[serde(default)]
    pub group: Option<usize>,
}

/// Smallest `h > 0` with `a h² + b h + c = 0` for `c > 0` (a function positive at 0).
pub(crate) fn positive_root(a: f64, b: f64, c: f64) -> Option<f64> {
    if a.abs() <= 1e-300 {
        if b < 0.0 {
            return Some(-c / b);
        }
        return None;
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    // Numerically stable pair of roots.
    let q = -0.5 * (b + b.signum() * sq);
    let mut roots = [f64::INFINITY; 2];
    if q != 0.0 {
        roots[0] = q / a;
        roots[1] = c / q;
    } else {
        roots[0] = 0.0;
    }
    roots
        .iter()
        .copied()
        .filter(|r| r.is_finite() && *r > 0.0)
        .min_by(|x, y| x.total_cmp(y))
}

impl<const D: usize> Obstacle<D> {
    /// Checks the geometry and friction (finite values, unit-able normal, positive radius).
    pub fn validate(&self) -> Result<(), String> {
        if !(self.friction.is_finite() && self.friction >= 0.0) {
            return Err(format!(
                "obstacle '{}': friction μ = {} must be finite and ≥ 0",
                self.name, self.friction
            ));
        }
        let finite = |v: &SVector<f64, D>| v.iter().all(|x| x.is_finite());
        match &self.shape {
            Shape::Plane { point, normal } | Shape::BoundedPlane { point, normal, .. } => {
                if !finite(point) || !finite(normal) || normal.norm() < 1e-12 {
                    return Err(format!(
                        "obstacle '{}': plane point/normal must be finite with a non-zero normal",
                        self.name
                    ));
                }
                if let Shape::BoundedPlane { extent, .. } = &self.shape {
                    if !(extent.is_finite() && *extent > 0.0) {
                        return Err(format!(
                            "obstacle '{}': extent {} must be finite and > 0",
                            self.name, extent
                        ));
                    }
                }
            }
            Shape::Sphere { center, radius } => {
                if !finite(center) || !(radius.is_finite() && *radius > 0.0) {
                    return Err(format!(
                        "obstacle '{}': sphere centre must be finite and radius {} > 0",
                        self.name, radius
                    ));
                }
            }
        }
        Ok(())
    }

    /// The shape with unit normals (normalizes plane normals).
    pub fn normalized(mut self) -> Self {
        match &mut self.shape {
            Shape::Plane { normal, .. } | Shape::BoundedPlane { normal, .. } => {
                *normal = normal.normalize()
            }
            Shape::Sphere { .. } => {}
        }
        self
    }

    /// Whether the obstacle's contact normal is the same everywhere (a plane).
    pub fn is_flat(&self) -> bool {
        !matches!(self.shape, Shape::Sphere { .. })
    }

    /// Signed gap of point `x` with the obstacle shifted by `offset` (m); `None` when `x` is
    /// outside the active extent of a bounded plane.
    pub fn gap(&self, x: &SVector<f64, D>, offset: &SVector<f64, D>) -> Option<f64> {
        match &self.shape {
            Shape::Plane { point, normal } => Some(normal.dot(&(x - point - offset))),
            Shape::BoundedPlane {
                point,
                normal,
                extent,
            } => {
                let d = x - point - offset;
                let g = normal.dot(&d);
                let t = d - normal * g;
                (t.norm() <= *extent).then_some(g)
            }
            Shape::Sphere { center, radius } => Some((x - center - offset).norm() - radius),
        }
    }

    /// Unit contact normal at the surface point closest to `x` (points toward the body).
    pub fn normal(&self, x: &SVector<f64, D>, offset: &SVector<f64, D>) -> SVector<f64, D> {
        match &self.shape {
            Shape::Plane { normal, .. } | Shape::BoundedPlane { normal, .. } => *normal,
            Shape::Sphere { center, .. } => {
                let y = x - center - offset;
                let n = y.norm();
                if n > 0.0 {
                    y / n
                } else {
                    let mut e = SVector::<f64, D>::zeros();
                    e[D - 1] = 1.0;
                    e
                }
            }
        }
    }

    /// Closest surface point to `x` (m).
    pub fn project(&self, x: &SVector<f64, D>, offset: &SVector<f64, D>) -> SVector<f64, D> {
        match &self.shape {
            Shape::Plane { point, normal } | Shape::BoundedPlane { point, normal, .. } => {
                x - normal * normal.dot(&(x - point - offset))
            }
            Shape::Sphere { center, radius } => {
                let c = center + offset;
                c + self.normal(x, offset) * *radius
            }
        }
    }

    /// Smallest `h > 0` at which a point moving relative to the obstacle as `y(h) = x + h v`
    /// (obstacle at `offset`) reaches the surface; exact for planes (linear) and spheres
    /// (quadratic). `None` when it never does.
    pub fn first_contact(
        &self,
        x: &SVector<f64, D>,
        v: &SVector<f64, D>,
        offset: &SVector<f64, D>,
    ) -> Option<f64> {
        match &self.shape {
            Shape::Plane { point, normal } | Shape::BoundedPlane { point, normal, .. } => {
                let g0 = normal.dot(&(x - point - offset));
                let rate = normal.dot(v);
                if rate < 0.0 && g0 > 0.0 {
                    let h = -g0 / rate;
                    if let Shape::BoundedPlane { extent, .. } = &self.shape {
                        let d = x + v * h - point - offset;
                        let t = d - normal * normal.dot(&d);
                        if t.norm() > *extent {
                            return None;
                        }
                    }
                    Some(h)
                } else {
                    None
                }
            }
            Shape::Sphere { center, radius } => {
                let y0 = x - center - offset;
                let c = y0.norm_squared() - radius * radius;
                if c <= 0.0 {
                    return None;
                }
                positive_root(v.norm_squared(), 2.0 * y0.dot(v), c)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn sphere_gap_and_first_contact() {
        let s = Obstacle::<3> {
            name: "tip".into(),
            shape: Shape::Sphere {
                center: Vector3::new(0.0, 0.0, 2.0),
                radius: 1.0,
            },
            friction: 0.0,
            group: None,
        };
        let x = Vector3::new(0.5, 0.0, 0.0);
        let off = Vector3::zeros();
        let g = s.gap(&x, &off).unwrap();
        assert!((g - (0.25f64 + 4.0).sqrt() + 1.0).abs() < 1e-15);
        // Moving up by h: |(0.5, 0, h − 2)| = 1 → (2 − h)² = 0.75.
        let h = s
            .first_contact(&x, &Vector3::new(0.0, 0.0, 1.0), &off)
            .unwrap();
        assert!((h - (2.0 - 0.75f64.sqrt())).abs() < 1e-14);
        let p = s.project(&x, &off);
        assert!(s.gap(&p, &off).unwrap().abs() < 1e-15);
    }

    #[test]
    fn bounded_plane_extent() {
        let s = Obstacle::<2> {
            name: "finger".into(),
            shape: Shape::BoundedPlane {
                point: nalgebra::Vector2::new(0.0, 0.0),
                normal: nalgebra::Vector2::new(0.0, 1.0),
                extent: 1.0,
            },
            friction: 0.3,
            group: Some(0),
        };
        let off = nalgebra::Vector2::zeros();
        assert_eq!(s.gap(&nalgebra::Vector2::new(0.5, 0.2), &off), Some(0.2));
        assert_eq!(s.gap(&nalgebra::Vector2::new(1.5, 0.2), &off), None);
    }
}
