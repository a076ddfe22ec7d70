//! Planar soft objects squeezed by two rigid fingers (SPEC §8, thesis §2.2.2).
//!
//! A plane-stress triangle mesh (no gravity, as in the thesis) is held only by its contacts
//! with two rigid fingers — flat segments by default, round tips as an option — that
//! translate under specified displacements. The contact engine (`softgrasp_contact`) follows
//! the path exactly, event by event: contact regions grow into segments whose nodes stick or
//! slip, and every event A–D is logged with the squeeze value and the node.
//!
//! **Squeeze.** A squeeze of magnitude `s` along the unit direction `v = (d₀, d₁) ∈ ℝ⁴`
//! translates finger k by `s d_k`. The magnitude is the Euclidean norm of the stacked finger
//! translations, `s = (|s d₀|² + |s d₁|²)^{1/2}`: it does not depend on the frame or on which
//! finger is called 0, and in the linear regime it makes the stable squeeze an eigenvector of
//! the finger stiffness (the Rayleigh quotient `U/s²`). A symmetric squeeze along the grip line
//! moves each finger by `s/√2`, so the fingers approach by `√2 s` (reported as `approach`).
//!
//! **Rigid-motion component** (eq. 2.13). The displacement field `δ` is projected onto
//! `t_x`, `t_y` and `r = (−(y − c_y), x − c_x)` in the inner product `⟨a, b⟩ = Σ_i w_i a_i·b_i`
//! with lumped nodal areas `w_i` (the discrete `∬ a·b dA`), about the area centroid `c`, where
//! the three are orthogonal so that eq. 2.13's separate projections are exact. The reported
//! component is `‖δ_rigid‖ / ‖δ‖` in that norm. A rigid motion that no contact resists — one
//! that keeps every sticking node in place and every slipping node on its finger, such as a
//! slide along two frictionless plates — is not determined by the physics; it is removed from
//! `δ` before the projection and counted in `indeterminate_modes`.
//!
//! **Pure squeeze** (Definition 1): the unit direction `v` whose squeeze of magnitude `s` has
//! no rigid-motion component, found by Newton's method on the three projections (finite-
//! difference Jacobian, each evaluation a complete event-driven squeeze) from the symmetric
//! squeeze along the grip line.
//!
//! **Stable squeeze** (Definition 2): among squeezes of magnitude `s`, the one with the least
//! potential energy. Under displacement control with rigid fingers the potential energy at
//! equilibrium is `Π = U − Σ_k F_k·(s d_k) = −U` in the linear regime, so the stable squeeze
//! maximizes the strain energy `U`. A common translation of both fingers moves a sticking
//! grasp rigidly and stores no energy, so the search runs over relative motions `d₁ = −d₀`,
//! the angle φ of `d₀` from the grip line: a sweep, then golden-section refinement.
//!
//! **Third force** ([`resist_third_force`]): a push `f₃` at `p₃` applied in proportion with
//! the finger translations; among the translations that hold the object in place (no
//! rigid-motion component at the end) and keep every contact in its cone without a finger
//! slipping as a whole, the one with the least finger work. That work is the grasp quality
//! (Jia, Guo, Lin, IJRR 2014); the finger forces are compared with the rigid optimum of
//! §2.2.1 (`softgrasp_rigid::two_finger_2d`) at the same contact points.
//!
//! Units: SI (m, N, Pa, J); forces are per body of thickness `thickness`.
use crate::GraspError;
use nalgebra::{Matrix3, Vector2};
use serde::{Deserialize, Serialize};
use softgrasp_contact::engine::worst_of;
use softgrasp_contact::{
    ElasticBody, Engine, EventKind, Invariants, Mode, Obstacle, Settings, Shape, Stage, State,
    Status,
};
use softgrasp_fem::Material;
use softgrasp_mesh::generate::planar::Planar;
use softgrasp_mesh::generate::Size;
use softgrasp_mesh::TriMesh;
use std::path::PathBuf;

type V2 = Vector2<f64>;

/// Finger geometry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum FingerKind {
    /// A flat segment (the thesis's fingers), of half-length `finger_size`.
    #[default]
    Flat,
    /// A round tip (a circle) of radius `finger_size`.
    Round,
}

/// What the squeeze direction is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SqueezeMode {
    /// The given `direction` (default: toward each other along the grip line).
    #[default]
    Given,
    /// The pure squeeze (Definition 1).
    Pure,
    /// The stable squeeze (Definition 2).
    Stable,
}

/// Everything a planar squeeze needs; every field has a default (given in its doc), and a TOML
/// scenario maps onto it key for key (docs/commands/squeeze2d.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Squeeze2dSettings {
    /// Built-in object: `disc` (radius 50 mm), `ring` (30/50 mm), `ellipse` (60 × 40 mm)
    /// [`disc` unless `shape` or `mesh` is given].
    pub example: Option<String>,
    /// A planar shape instead (`{ shape = "polygon", vertices = [...] }`, disc, ellipse, ring).
    pub shape: Option<Planar>,
    /// A 2D mesh file instead (.msh, .vtk, .vtu, .mesh; triangles in a plane z = const).
    pub mesh: Option<PathBuf>,
    /// Edge length of a generated mesh (m) [half the mesher's default for the shape: radius /
    /// 16 for a disc — at radius / 8 the lattice's asymmetry gives a sticking disc a mean
    /// rotation of 12 % of its displacement, at radius / 32 of 1e-9].
    pub edge: Option<f64>,
    /// Young's modulus E (Pa) [1e5].
    pub young: f64,
    /// Poisson's ratio ν [0.3].
    pub poisson: f64,
    /// Thickness of the plane-stress body (m) [0.01].
    pub thickness: f64,
    /// Finger–object friction coefficient μ [0.3].
    pub mu: f64,
    /// Finger geometry [flat].
    pub finger: FingerKind,
    /// Flat: half-length; round: radius (m) [flat: 0.6 × the object's half-width across the
    /// grip line, at least 0.6 × a flat side it rests on; round: 0.5 × its half-width along it].
    pub finger_size: Option<f64>,
    /// Direction of the grip line, degrees from +x [0]: finger 0 touches the object's
    /// extreme point against it, finger 1 the extreme point along it.
    pub axis: f64,
    /// Contact points instead of the grip line (m): each finger touches the object at the
    /// nearest boundary node, its face along the boundary there [none].
    pub contacts: Option<[[f64; 2]; 2]>,
    /// Squeeze magnitude `s` (m), the norm of the stacked finger translations [a symmetric
    /// approach of 5 % of the width along the grip line: 0.05 w / √2].
    pub squeeze: Option<f64>,
    /// How the direction is chosen [given].
    pub mode: SqueezeMode,
    /// Finger translation directions `[d₀, d₁]` for `mode = given`, scaled jointly to unit
    /// norm [toward each other along the grip line].
    pub direction: Option<[[f64; 2]; 2]>,
    /// A push to resist with the least finger work ([`resist_third_force`]); replaces the
    /// squeeze of `mode` [none].
    pub third_force: Option<ThirdForce>,
    /// Contact engine settings (docs/contact.md).
    pub engine: Settings,
}

impl Default for Squeeze2dSettings {
    fn default() -> Self {
        Squeeze2dSettings {
            example: None,
            shape: None,
            mesh: None,
            edge: None,
            young: 1e5,
            poisson: 0.3,
            thickness: 0.01,
            mu: 0.3,
            finger: FingerKind::Flat,
            finger_size: None,
            axis: 0.0,
            contacts: None,
            squeeze: None,
            mode: SqueezeMode::Given,
            direction: None,
            third_force: None,
            engine: Settings::default(),
        }
    }
}

/// The built-in examples.
pub const EXAMPLES: [&str; 3] = ["disc", "ring", "ellipse"];

/// The shape of a built-in example.
pub fn example_shape(name: &str) -> Result<Planar, GraspError> {
    match name {
        "disc" => Ok(Planar::Disc { radius: 0.05 }),
        "ring" => Ok(Planar::Ring {
            inner_radius: 0.03,
            outer_radius: 0.05,
        }),
        "ellipse" => Ok(Planar::Ellipse {
            semi_axes: [0.06, 0.04],
        }),
        other => Err(GraspError::input(format!(
            "unknown example '{other}' (known: {})",
            EXAMPLES.join(", ")
        ))),
    }
}

fn finite_pos(name: &str, v: f64) -> Result<(), GraspError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(GraspError::input(format!(
            "{name} = {v} must be finite and > 0"
        )))
    }
}

fn finite_vec(name: &str, v: &[f64]) -> Result<(), GraspError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(GraspError::input(format!("{name} = {v:?} must be finite")))
    }
}

impl Squeeze2dSettings {
    /// Parses a TOML scenario; an unknown or mistyped key is an error naming it.
    pub fn from_toml(text: &str) -> Result<Self, GraspError> {
        let s: Squeeze2dSettings =
            toml::from_str(text).map_err(|e| GraspError::input(e.to_string()))?;
        Ok(s)
    }

    /// Checks every value, naming the key.
    pub fn validate(&self) -> Result<(), GraspError> {
        let given = [
            self.example.is_some(),
            self.shape.is_some(),
            self.mesh.is_some(),
        ]
        .iter()
        .filter(|b| **b)
        .count();
        if given > 1 {
            return Err(GraspError::input(
                "give one of example, shape and mesh".to_string(),
            ));
        }
        if let Some(e) = &self.example {
            example_shape(e)?;
        }
        if let Some(e) = self.edge {
            finite_pos("edge", e)?;
        }
        finite_pos("young", self.young)?;
        finite_pos("thickness", self.thickness)?;
        if !(self.poisson.is_finite() && self.poisson > -1.0 && self.poisson < 0.5) {
            return Err(GraspError::input(format!(
                "poisson = {} must lie in (-1, 0.5)",
                self.poisson
            )));
        }
        if !(self.mu.is_finite() && self.mu >= 0.0) {
            return Err(GraspError::input(format!(
                "mu = {} must be finite and ≥ 0",
                self.mu
            )));
        }
        if let Some(f) = self.finger_size {
            finite_pos("finger_size", f)?;
        }
        finite_vec("axis", &[self.axis])?;
        if let Some(c) = &self.contacts {
            finite_vec("contacts", &[c[0][0], c[0][1], c[1][0], c[1][1]])?;
        }
        if let Some(s) = self.squeeze {
            finite_pos("squeeze", s)?;
        }
        if let Some(d) = &self.direction {
            finite_vec("direction", &[d[0][0], d[0][1], d[1][0], d[1][1]])?;
            if d.iter().flatten().all(|x| *x == 0.0) {
                return Err(GraspError::input("direction must not be zero".to_string()));
            }
            if self.mode != SqueezeMode::Given {
                return Err(GraspError::input(
                    "direction is only used with mode = \"given\"".to_string(),
                ));
            }
        }
        if let Some(t) = &self.third_force {
            finite_vec("third_force.point", &t.point)?;
            finite_vec("third_force.force", &t.force)?;
            if t.force == [0.0, 0.0] {
                return Err(GraspError::input(
                    "third_force.force must not be zero".to_string(),
                ));
            }
            if self.mode != SqueezeMode::Given || self.direction.is_some() || self.squeeze.is_some()
            {
                return Err(GraspError::input(
                    "third_force finds its own squeeze: leave mode, direction and squeeze out"
                        .to_string(),
                ));
            }
        }
        self.engine.validate()?;
        Ok(())
    }
}

/// A boundary node of the mesh with its outward normal (average of its two edges').
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BoundaryNode {
    /// Node index.
    pub node: usize,
    /// Unit outward normal.
    pub normal: [f64; 2],
}

/// Boundary nodes and their outward normals of a counter-clockwise triangle mesh (edges used
/// by one triangle; with counter-clockwise triangles the interior lies left of such an edge).
pub fn boundary_nodes(mesh: &TriMesh) -> Vec<BoundaryNode> {
    use std::collections::HashMap;
    let mut count: HashMap<(usize, usize), (usize, usize)> = HashMap::new();
    for t in &mesh.tris {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let key = (a.min(b), a.max(b));
            let e = count.entry(key).or_insert((0, 0));
            e.0 += 1;
            e.1 = if a < b { 0 } else { 1 };
        }
    }
    let mut normal = vec![[0.0f64; 2]; mesh.nodes.len()];
    let mut on = vec![false; mesh.nodes.len()];
    let mut edges: Vec<_> = count.into_iter().filter(|(_, v)| v.0 == 1).collect();
    edges.sort_unstable_by_key(|e| e.0);
    for ((lo, hi), (_, dir)) in edges {
        let (a, b) = if dir == 0 { (lo, hi) } else { (hi, lo) };
        let (pa, pb) = (mesh.nodes[a], mesh.nodes[b]);
        // Outward normal of the directed edge a → b (interior on its left).
        let n = [pb[1] - pa[1], -(pb[0] - pa[0])];
        for v in [a, b] {
            normal[v][0] += n[0];
            normal[v][1] += n[1];
            on[v] = true;
        }
    }
    (0..mesh.nodes.len())
        .filter(|&v| on[v])
        .map(|v| {
            let l = normal[v][0].hypot(normal[v][1]).max(1e-300);
            BoundaryNode {
                node: v,
                normal: [normal[v][0] / l, normal[v][1] / l],
            }
        })
        .collect()
}

/// Lumped nodal areas (a third of each adjacent triangle's area).
pub fn nodal_areas(mesh: &TriMesh) -> Vec<f64> {
    let mut w = vec![0.0; mesh.nodes.len()];
    for t in &mesh.tris {
        let p = t.map(|i| mesh.nodes[i]);
        let a = 0.5
            * ((p[1][0] - p[0][0]) * (p[2][1] - p[0][1])
                - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]))
                .abs();
        for &i in t {
            w[i] += a / 3.0;
        }
    }
    w
}

/// The planar body, the two fingers and the engine built from a [`Squeeze2dSettings`].
pub struct Squeeze2dSetup {
    /// The mesh (reference shape).
    pub mesh: TriMesh,
    /// What it is ("disc", a file name, …).
    pub label: String,
    /// Material (density unused: no gravity).
    pub material: Material,
    /// Boundary nodes with outward normals.
    pub boundary: Vec<BoundaryNode>,
    /// Lumped nodal areas (m²).
    pub areas: Vec<f64>,
    /// Area centroid (m).
    pub centroid: [f64; 2],
    /// The fingers in their reference (touching) position: index 0 and 1.
    pub fingers: [Obstacle<2>; 2],
    /// Node each finger first touches.
    pub touch: [usize; 2],
    /// Unit normal of each finger's face, pointing into the object.
    pub finger_normal: [[f64; 2]; 2],
    /// Unit vector from finger 0's contact to finger 1's (the grip line).
    pub grip: [f64; 2],
    /// Width of the object along the grip line (m).
    pub width: f64,
    /// Default edge length used (m), or the mean edge of a file mesh.
    pub edge: f64,
    /// Squeeze magnitude `s` (m).
    pub squeeze: f64,
    /// The settings it was built from.
    pub settings: Squeeze2dSettings,
    stiffness: faer::sparse::SparseColMat<usize, f64>,
    engines: std::cell::RefCell<Vec<(Vec<usize>, std::rc::Rc<Engine<2>>)>>,
}

fn mean_edge(mesh: &TriMesh) -> f64 {
    let mut s = 0.0;
    let mut n = 0usize;
    for t in &mesh.tris {
        for k in 0..3 {
            let (a, b) = (mesh.nodes[t[k]], mesh.nodes[t[(k + 1) % 3]]);
            s += (a[0] - b[0]).hypot(a[1] - b[1]);
            n += 1;
        }
    }
    s / n.max(1) as f64
}

impl Squeeze2dSetup {
    /// Meshes or reads the object, assembles it and places the fingers touching it.
    pub fn new(settings: &Squeeze2dSettings) -> Result<Self, GraspError> {
        settings.validate()?;
        let (mesh, label, edge) = if let Some(p) = &settings.mesh {
            let m = softgrasp_mesh::io::read_tri_mesh(p)?;
            let e = mean_edge(&m);
            (m, p.display().to_string(), e)
        } else {
            let (shape, label) = match (&settings.shape, &settings.example) {
                (Some(s), _) => (s.clone(), s_name(s).to_string()),
                (None, Some(e)) => (example_shape(e)?, e.clone()),
                (None, None) => (example_shape("disc")?, "disc".to_string()),
            };
            let h = settings.edge.unwrap_or_else(|| 0.5 * shape.default_edge());
            (shape.mesh(Size::Edge(h))?, label, h)
        };
        let material = Material::new(settings.young, settings.poisson, 1000.0)?;
        let stiffness =
            softgrasp_fem::assembly::assemble_stiffness_2d(&mesh, &material, settings.thickness)?;
        let boundary = boundary_nodes(&mesh);
        if boundary.len() < 3 {
            return Err(GraspError::input(format!(
                "{label}: the mesh has {} boundary nodes",
                boundary.len()
            )));
        }
        let areas = nodal_areas(&mesh);
        let atot: f64 = areas.iter().sum();
        let mut centroid = [0.0; 2];
        for (p, w) in mesh.nodes.iter().zip(&areas) {
            centroid[0] += w * p[0] / atot;
            centroid[1] += w * p[1] / atot;
        }
        let pos = |i: usize| V2::new(mesh.nodes[i][0], mesh.nodes[i][1]);
        // Finger normals (into the body) and the nodes they first touch: the support point of
        // the body in the direction −n.
        // The support set of the body in the direction −n (a point on a smooth body, a whole
        // side of a polygon) and the point of the face the finger is centred on: the middle of
        // that set. The touch node is the support node nearest to it.
        let size_scale = {
            let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
            for p in &mesh.nodes {
                for d in 0..2 {
                    lo[d] = lo[d].min(p[d]);
                    hi[d] = hi[d].max(p[d]);
                }
            }
            (hi[0] - lo[0]).hypot(hi[1] - lo[1])
        };
        let support_set = |n: V2| -> (usize, V2, f64) {
            let hmin = boundary
                .iter()
                .map(|b| n.dot(&pos(b.node)))
                .fold(f64::INFINITY, f64::min);
            let set: Vec<usize> = boundary
                .iter()
                .map(|b| b.node)
                .filter(|&a| n.dot(&pos(a)) <= hmin + 1e-9 * size_scale)
                .collect();
            let t = V2::new(-n[1], n[0]);
            let (tlo, thi) = set.iter().fold((f64::MAX, f64::MIN), |(l, h), &a| {
                let v = t.dot(&pos(a));
                (l.min(v), h.max(v))
            });
            let centre = n * hmin + t * (0.5 * (tlo + thi));
            let touch = *set
                .iter()
                .min_by(|&&a, &&b| {
                    (pos(a) - centre)
                        .norm()
                        .total_cmp(&(pos(b) - centre).norm())
                })
                .expect("the support set is not empty");
            (touch, centre, thi - tlo)
        };
        let support = |n: V2| support_set(n).0;
        let normals: [V2; 2] = match &settings.contacts {
            None => {
                let a = settings.axis.to_radians();
                let e = V2::new(a.cos(), a.sin());
                [e, -e]
            }
            Some(c) => {
                let mut out = [V2::zeros(); 2];
                for k in 0..2 {
                    let q = V2::new(c[k][0], c[k][1]);
                    let b = boundary
                        .iter()
                        .min_by(|a, b| {
                            (pos(a.node) - q)
                                .norm()
                                .total_cmp(&(pos(b.node) - q).norm())
                        })
                        .expect("boundary is not empty");
                    out[k] = -V2::new(b.normal[0], b.normal[1]);
                }
                out
            }
        };
        let touch = [support(normals[0]), support(normals[1])];
        if touch[0] == touch[1] {
            return Err(GraspError::input(
                "both fingers would touch the same node: choose other contact points".to_string(),
            ));
        }
        let gl = pos(touch[1]) - pos(touch[0]);
        let grip = gl / gl.norm().max(1e-300);
        let width = {
            let (lo, hi) = boundary.iter().fold((f64::MAX, f64::MIN), |(lo, hi), b| {
                let t = grip.dot(&pos(b.node));
                (lo.min(t), hi.max(t))
            });
            hi - lo
        };
        let across = {
            let g = V2::new(-grip[1], grip[0]);
            let (lo, hi) = boundary.iter().fold((f64::MAX, f64::MIN), |(lo, hi), b| {
                let t = g.dot(&pos(b.node));
                (lo.min(t), hi.max(t))
            });
            hi - lo
        };
        // A flat finger shorter than a flat side it rests on would pass between the side's
        // nodes (node-to-surface contact): the default covers the side with a margin.
        let side = support_set(normals[0]).2.max(support_set(normals[1]).2);
        let size = settings.finger_size.unwrap_or(match settings.finger {
            FingerKind::Flat => (0.6 * 0.5 * across).max(0.6 * side),
            FingerKind::Round => 0.5 * 0.5 * width,
        });
        let fingers: [Obstacle<2>; 2] = std::array::from_fn(|k| {
            let n = normals[k];
            let p = support_set(n).1;
            let shape = match settings.finger {
                FingerKind::Flat => Shape::BoundedPlane {
                    point: p,
                    normal: n,
                    extent: size,
                },
                FingerKind::Round => Shape::Sphere {
                    center: p - size * n,
                    radius: size,
                },
            };
            Obstacle {
                name: format!("finger{k}"),
                shape,
                friction: settings.mu,
                group: Some(k),
            }
        });
        let squeeze = settings
            .squeeze
            .unwrap_or(0.05 * width / std::f64::consts::SQRT_2);
        Ok(Squeeze2dSetup {
            mesh,
            label,
            material,
            boundary,
            areas,
            centroid,
            fingers,
            touch,
            finger_normal: [
                [normals[0][0], normals[0][1]],
                [normals[1][0], normals[1][1]],
            ],
            grip: [grip[0], grip[1]],
            width,
            edge,
            squeeze,
            settings: settings.clone(),
            stiffness,
            engines: std::cell::RefCell::new(Vec::new()),
        })
    }

    fn pos(&self, i: usize) -> V2 {
        V2::new(self.mesh.nodes[i][0], self.mesh.nodes[i][1])
    }

    /// Boundary nodes within reach of a finger that travels at most `travel`: reference gap
    /// to it at most `2 travel + 2 edge` (a node beyond that cannot close its gap; the run
    /// checks every other boundary node for penetration and widens the set if one does).
    fn candidates(&self, travel: f64, all: bool, extra: Option<usize>) -> Vec<usize> {
        let reach = 2.0 * travel + 2.0 * self.edge;
        let mut c: Vec<usize> = self
            .boundary
            .iter()
            .map(|b| b.node)
            .filter(|&a| {
                all || self.fingers.iter().any(|f| {
                    let x = self.pos(a);
                    match &f.shape {
                        Shape::BoundedPlane { point, normal, .. }
                        | Shape::Plane { point, normal } => normal.dot(&(x - point)) <= reach,
                        Shape::Sphere { center, radius } => (x - center).norm() - radius <= reach,
                    }
                })
            })
            .collect();
        c.extend(extra);
        c.sort_unstable();
        c.dedup();
        c
    }

    fn engine(&self, candidates: &[usize]) -> Result<std::rc::Rc<Engine<2>>, GraspError> {
        if let Some((_, e)) = self
            .engines
            .borrow()
            .iter()
            .find(|(c, _)| c.as_slice() == candidates)
        {
            return Ok(e.clone());
        }
        let body = ElasticBody::<2> {
            stiffness: self.stiffness.clone(),
            positions: (0..self.mesh.nodes.len()).map(|i| self.pos(i)).collect(),
            fixed_dofs: vec![],
            load: vec![0.0; 2 * self.mesh.nodes.len()],
            candidates: candidates.to_vec(),
        };
        let mut settings = self.settings.engine.clone();
        settings.record_states = true;
        let eng = std::rc::Rc::new(Engine::new(
            body.condense()?,
            self.fingers.to_vec(),
            settings,
        )?);
        self.engines
            .borrow_mut()
            .push((candidates.to_vec(), eng.clone()));
        Ok(eng)
    }

    /// The symmetric squeeze along the grip line: `d₀ = g/√2`, `d₁ = −g/√2`.
    pub fn symmetric_direction(&self) -> [[f64; 2]; 2] {
        let h = std::f64::consts::FRAC_1_SQRT_2;
        [
            [h * self.grip[0], h * self.grip[1]],
            [-h * self.grip[0], -h * self.grip[1]],
        ]
    }
}

fn s_name(s: &Planar) -> &'static str {
    match s {
        Planar::Disc { .. } => "disc",
        Planar::Ellipse { .. } => "ellipse",
        Planar::Ring { .. } => "ring",
        Planar::Polygon { .. } => "polygon",
    }
}

/// One sub-segment of a contact segment: consecutive contact nodes (along the finger) in the
/// same mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SubSegment {
    /// `stick` or `slip`.
    pub mode: String,
    /// Mesh nodes, in order along the finger.
    pub nodes: Vec<usize>,
    /// Deformed position of the first and last node (m).
    pub ends: [[f64; 2]; 2],
}

/// The contact segment of one finger.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct ContactSegment {
    /// Contact nodes in order along the finger's face.
    pub nodes: Vec<usize>,
    /// Deformed positions of the end nodes (m); absent without contact.
    pub ends: Option<[[f64; 2]; 2]>,
    /// Length along the finger's face (m); 0 for a single node.
    pub length: f64,
    /// Stick and slip runs.
    pub parts: Vec<SubSegment>,
    /// Contact force on each node of `nodes` (N).
    pub forces: Vec<[f64; 2]>,
}

/// One logged event.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EventRecord {
    /// A new contact, B break, C stick → slip, D slip → stick.
    pub kind: String,
    /// Mesh node.
    pub node: usize,
    /// Finger 0 or 1.
    pub finger: usize,
    /// Squeeze value `s` at the event (m).
    pub squeeze: f64,
}

/// The state after a batch of events at one squeeze value (or at the end).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    /// Squeeze value `s` (m).
    pub squeeze: f64,
    /// Indices into `events` of the events at this value.
    pub events: Vec<usize>,
    /// Contact segment per finger.
    pub contact_segments: [ContactSegment; 2],
    /// Total contact force on the object from each finger (N).
    pub finger_forces: [[f64; 2]; 2],
    /// Strain energy (J).
    pub strain_energy: f64,
    /// Work done by the fingers so far (J).
    pub work: f64,
    /// Full displacement (2 per node), for the `.vtu` series.
    #[serde(skip)]
    pub displacement: Vec<f64>,
}

/// The rigid-motion part of a displacement field (eq. 2.13).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct RigidComponent {
    /// Projection on `t_x`: mean x-displacement (m).
    pub tx: f64,
    /// Projection on `t_y` (m).
    pub ty: f64,
    /// Projection on `r` about the area centroid: mean rotation (rad).
    pub r: f64,
    /// `‖δ_rigid‖ / ‖δ‖` in the area-weighted norm (0 for δ = 0).
    pub relative: f64,
    /// Rigid motions no contact resists, removed before the projection (module docs).
    pub indeterminate_modes: usize,
}

/// Result of one squeeze.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SqueezeRun {
    /// The engine's outcome (`completed`, or where the contacts stopped holding).
    pub status: Status,
    /// Unit direction `[d₀, d₁]`.
    pub direction: [[f64; 2]; 2],
    /// Squeeze magnitude reached (m).
    pub squeeze: f64,
    /// Events in order.
    pub events: Vec<EventRecord>,
    /// The state after each batch of events, and at the end.
    pub history: Vec<Snapshot>,
    /// Rigid-motion component of the final displacement.
    pub rigid_motion_component: RigidComponent,
    /// Worst invariants over the path (SPEC §7).
    pub invariants: Invariants,
    /// Friction dissipation (J).
    pub dissipation: f64,
    /// Number of contact candidates (boundary nodes within reach).
    pub candidates: usize,
    /// Whether both fingers still press on the object at the end (a squeeze can complete
    /// with the object turned out of the grip).
    pub held: bool,
}

impl SqueezeRun {
    /// The final snapshot.
    pub fn last(&self) -> &Snapshot {
        self.history
            .last()
            .expect("a run has at least its final snapshot")
    }
}

fn kind_name(k: EventKind) -> &'static str {
    match k {
        EventKind::A => "A",
        EventKind::B => "B",
        EventKind::C => "C",
        EventKind::D => "D",
    }
}

impl Squeeze2dSetup {
    fn segments(&self, eng: &Engine<2>, st: &State<2>, u: &[f64]) -> [ContactSegment; 2] {
        std::array::from_fn(|k| {
            let n = V2::new(self.finger_normal[k][0], self.finger_normal[k][1]);
            let t = V2::new(-n[1], n[0]);
            let x = |node: usize| self.pos(node) + V2::new(u[2 * node], u[2 * node + 1]);
            let mut cs: Vec<(f64, usize, bool, [f64; 2])> = st
                .contacts
                .iter()
                .enumerate()
                .filter(|(_, c)| c.mode.obstacle() == Some(k))
                .map(|(a, c)| {
                    let node = eng.body.nodes[a];
                    (
                        t.dot(&x(node)),
                        node,
                        matches!(c.mode, Mode::Stick { .. }),
                        [c.force[0], c.force[1]],
                    )
                })
                .collect();
            cs.sort_by(|a, b| a.0.total_cmp(&b.0));
            if cs.is_empty() {
                return ContactSegment::default();
            }
            let p = |node: usize| {
                let v = x(node);
                [v[0], v[1]]
            };
            let mut parts: Vec<SubSegment> = Vec::new();
            for &(_, node, stick, _) in &cs {
                let mode = if stick { "stick" } else { "slip" };
                match parts.last_mut() {
                    Some(last) if last.mode == mode => {
                        last.nodes.push(node);
                        last.ends[1] = p(node);
                    }
                    _ => parts.push(SubSegment {
                        mode: mode.into(),
                        nodes: vec![node],
                        ends: [p(node), p(node)],
                    }),
                }
            }
            let (first, last) = (cs[0], cs[cs.len() - 1]);
            ContactSegment {
                nodes: cs.iter().map(|c| c.1).collect(),
                ends: Some([p(first.1), p(last.1)]),
                length: last.0 - first.0,
                parts,
                forces: cs.iter().map(|c| c.3).collect(),
            }
        })
    }

    fn snapshot(&self, eng: &Engine<2>, st: &State<2>, events: Vec<usize>) -> Snapshot {
        let u = eng.full_displacement(st);
        let f = |k: usize| {
            let v = eng.obstacle_force(st, k);
            [v[0], v[1]]
        };
        Snapshot {
            squeeze: st.param,
            events,
            contact_segments: self.segments(eng, st, &u),
            finger_forces: [f(0), f(1)],
            strain_energy: eng.strain_energy(st),
            work: st.energy.obstacle_work.iter().sum(),
            displacement: u,
        }
    }

    /// The rigid motions (coefficients on `t_x`, `t_y`, `r` about the centroid) that no
    /// contact of `st` resists: they keep sticking nodes in place and slipping nodes on their
    /// finger to first order.
    fn indeterminate(&self, eng: &Engine<2>, st: &State<2>) -> Vec<[f64; 3]> {
        let c = self.centroid;
        let mut ata = Matrix3::<f64>::zeros();
        let mut add = |row: [f64; 3]| {
            let r = nalgebra::Vector3::from(row);
            ata += r * r.transpose();
        };
        let mut any = false;
        for (a, ct) in st.contacts.iter().enumerate() {
            let Some(k) = ct.mode.obstacle() else {
                continue;
            };
            any = true;
            let x = eng.body.x0[a];
            let rot = [-(x[1] - c[1]), x[0] - c[0]];
            let mut dirs: Vec<V2> = Vec::new();
            match ct.mode {
                Mode::Stick { .. } => dirs.extend([V2::new(1.0, 0.0), V2::new(0.0, 1.0)]),
                _ => {
                    let xn = eng.position(st, a);
                    let n = self.fingers[k].normal(&xn, &st.offsets[k]);
                    dirs.push(n);
                }
            }
            for d in dirs {
                add([d[0], d[1], (d[0] * rot[0] + d[1] * rot[1]) / self.width]);
            }
        }
        if !any {
            return vec![];
        }
        let eig = ata.symmetric_eigen();
        let top = eig.eigenvalues.amax().max(1e-300);
        (0..3)
            .filter(|&i| eig.eigenvalues[i] <= 1e-10 * top)
            .map(|i| {
                let v = eig.eigenvectors.column(i);
                [v[0], v[1], v[2] / self.width]
            })
            .collect()
    }

    /// Rigid-motion component of a displacement field (module docs), with the rigid motions
    /// in `free` (coefficients on `t_x`, `t_y`, `r`) removed first.
    pub fn rigid_component(&self, u: &[f64], free: &[[f64; 3]]) -> RigidComponent {
        let c = self.centroid;
        let (mut gx, mut gy, mut gr) = (0.0, 0.0, 0.0);
        let (mut px, mut py, mut pr) = (0.0, 0.0, 0.0);
        let mut uu = 0.0;
        for (i, p) in self.mesh.nodes.iter().enumerate() {
            let w = self.areas[i];
            let r = [-(p[1] - c[1]), p[0] - c[0]];
            let (ux, uy) = (u[2 * i], u[2 * i + 1]);
            gx += w;
            gy += w;
            gr += w * (r[0] * r[0] + r[1] * r[1]);
            px += w * ux;
            py += w * uy;
            pr += w * (ux * r[0] + uy * r[1]);
            uu += w * (ux * ux + uy * uy);
        }
        // Coefficients of the rigid part and the Gram matrix G = diag(gx, gy, gr).
        let g = nalgebra::Vector3::new(gx, gy, gr);
        let mut p = nalgebra::Vector3::new(px / gx, py / gy, pr / gr);
        let p0 = p;
        if !free.is_empty() {
            // p ← p − Z (Zᵀ G Z)⁻¹ Zᵀ G p.
            let z = nalgebra::DMatrix::from_fn(3, free.len(), |i, j| free[j][i]);
            let gm = nalgebra::DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(
                g.as_slice(),
            ));
            let ztgz = z.transpose() * &gm * &z;
            if let Some(inv) = ztgz.try_inverse() {
                let pv = nalgebra::DVector::from_column_slice(p.as_slice());
                let beta = inv * (z.transpose() * &gm * &pv);
                let q = &z * beta;
                p -= nalgebra::Vector3::new(q[0], q[1], q[2]);
            }
        }
        // ‖δ'‖² = ‖δ‖² − ‖removed rigid part‖² + …: recompute from the pieces. δ' = δ − R(p0 − p).
        let d = p0 - p;
        let rig2_removed = gx * d[0] * (2.0 * p0[0] - d[0])
            + gy * d[1] * (2.0 * p0[1] - d[1])
            + gr * d[2] * (2.0 * p0[2] - d[2]);
        let norm2 = (uu - rig2_removed).max(0.0);
        let rig2 = gx * p[0] * p[0] + gy * p[1] * p[1] + gr * p[2] * p[2];
        RigidComponent {
            tx: p[0],
            ty: p[1],
            r: p[2],
            relative: if norm2 > 0.0 {
                (rig2 / norm2).sqrt().min(1.0)
            } else {
                0.0
            },
            indeterminate_modes: free.len(),
        }
    }

    /// Squeezes from the touching position along the direction `dir` (scaled to unit norm)
    /// to magnitude `s`.
    pub fn run(&self, dir: [[f64; 2]; 2], s: f64) -> Result<SqueezeRun, GraspError> {
        self.run_pushed(dir, s, None)
    }

    /// [`Self::run`] with a push `(node, force)` ramped from 0 to its full value over the
    /// squeeze, stopping when a finger slips as a whole.
    pub fn run_pushed(
        &self,
        dir: [[f64; 2]; 2],
        s: f64,
        push: Option<(usize, [f64; 2])>,
    ) -> Result<SqueezeRun, GraspError> {
        let norm = (dir.iter().flatten().map(|x| x * x).sum::<f64>()).sqrt();
        if !(norm > 0.0 && norm.is_finite()) {
            return Err(GraspError::input(format!(
                "squeeze direction {dir:?} must be finite and non-zero"
            )));
        }
        let dir = dir.map(|d| d.map(|x| x / norm));
        let travel = s * dir.iter().map(|d| d[0].hypot(d[1])).fold(0.0, f64::max);
        let mut all = false;
        loop {
            let cands = self.candidates(travel, all, push.map(|p| p.0));
            let eng = self.engine(&cands)?;
            let run = self.run_with(&eng, dir, s, push)?;
            // A state that breaks the invariants is a numerical failure, never a result (seen:
            // an ellipse turning out of round fingers, every contact broken, reported as
            // completed with an equilibrium residual of 1e286).
            if let Err(e) = run.invariants.within_spec() {
                return Err(GraspError::Breakdown {
                    reason: format!(
                        "squeeze along {:?} to s = {s:e} m: the contact engine's state breaks \
                         the invariants ({e}; status {:?})",
                        run.direction, run.status
                    ),
                });
            }
            // A boundary node outside the candidate set that ends inside a finger means the
            // set was too small: widen it to the whole boundary.
            if !all && self.penetrating_outsider(&eng, &run) {
                all = true;
                continue;
            }
            return Ok(run);
        }
    }

    fn penetrating_outsider(&self, eng: &Engine<2>, run: &SqueezeRun) -> bool {
        for h in &run.history {
            for b in &self.boundary {
                if eng.body.nodes.binary_search(&b.node).is_ok() {
                    continue;
                }
                let x = self.pos(b.node)
                    + V2::new(h.displacement[2 * b.node], h.displacement[2 * b.node + 1]);
                for k in 0..2 {
                    let off = V2::new(run.direction[k][0], run.direction[k][1]) * h.squeeze;
                    if let Some(g) = self.fingers[k].gap(&x, &off) {
                        if g < -1e-9 {
                            return true;
                        }
                    }
                }
            }
        }
        false
    }

    fn run_with(
        &self,
        eng: &Engine<2>,
        dir: [[f64; 2]; 2],
        s: f64,
        push: Option<(usize, [f64; 2])>,
    ) -> Result<SqueezeRun, GraspError> {
        let mut st = eng.initial_state();
        eng.reset_energy(&mut st);
        let mut stage = Stage::translate(
            vec![V2::new(dir[0][0], dir[0][1]), V2::new(dir[1][0], dir[1][1])],
            s,
        );
        if let Some((node, f)) = push {
            let a = eng
                .body
                .nodes
                .binary_search(&node)
                .map_err(|_| GraspError::input(format!("push node {node} is no candidate")))?;
            let mut extra = vec![0.0; eng.body.m];
            for d in 0..2 {
                if let Some(p) = eng.body.dof[a][d] {
                    extra[p] = f[d];
                }
            }
            eng.set_extra_load(&mut st, extra);
            stage.extra_rate = 1.0 / s;
            stage.stop_on_gross_slip = vec![0, 1];
        }
        let res = eng.run_stage(&mut st, &stage);
        let events: Vec<EventRecord> = res
            .events
            .iter()
            .map(|e| EventRecord {
                kind: kind_name(e.kind).into(),
                node: e.node,
                finger: e.obstacle,
                squeeze: e.param,
            })
            .collect();
        let tol = 1e-12 * s.max(1e-300);
        // Snapshots: the touching state at s = 0 (zero force; the modes its contacts take in
        // the first recorded state), every recorded state (the end of a segment with events),
        // the end. An event belongs to the snapshot at its squeeze value: events located at a
        // segment's end to that segment's state, mode switches at a segment's start to the
        // state before (the same squeeze value; forces are continuous).
        let mut history: Vec<Snapshot> = Vec::new();
        if events.iter().any(|e| e.squeeze <= tol) {
            let mut st0 = eng.initial_state();
            let first = res.states.first().unwrap_or(&st);
            for e in events.iter().filter(|e| e.squeeze <= tol && e.kind == "A") {
                if let Ok(a) = eng.body.nodes.binary_search(&e.node) {
                    st0.contacts[a].mode = match first.contacts[a].mode {
                        Mode::Free => Mode::Stick { obstacle: e.finger },
                        m => m,
                    };
                }
            }
            history.push(self.snapshot(eng, &st0, vec![]));
        }
        for rs in &res.states {
            history.push(self.snapshot(eng, rs, vec![]));
        }
        if history.last().map(|h| h.squeeze < st.param).unwrap_or(true) {
            history.push(self.snapshot(eng, &st, vec![]));
        }
        let fin_u = history
            .last()
            .expect("at least the final state")
            .displacement
            .clone();
        let mut cursor = 0usize;
        for (id, e) in events.iter().enumerate() {
            let mut i = cursor;
            while i + 1 < history.len() && history[i].squeeze < e.squeeze - tol {
                i += 1;
            }
            if i > 0
                && history[i].squeeze > e.squeeze + tol
                && history[i - 1].squeeze >= e.squeeze - tol
            {
                i -= 1;
            }
            history[i].events.push(id);
            cursor = i;
        }
        let free = self.indeterminate(eng, &st);
        let rigid = self.rigid_component(&fin_u, &free);
        Ok(SqueezeRun {
            status: res.status,
            direction: dir,
            squeeze: st.param,
            events,
            history,
            rigid_motion_component: rigid,
            invariants: worst_of(res.worst, eng.invariants(&st)),
            dissipation: st.energy.dissipation,
            candidates: eng.body.nodes.len(),
            held: (0..2).all(|k| eng.obstacle_force(&st, k).norm() > 0.0),
        })
    }
}

/// How the pure squeeze was found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PureSearch {
    /// Newton iterations.
    pub iterations: usize,
    /// Squeezes run (each Jacobian costs four).
    pub evaluations: usize,
    /// Relative rigid-motion component reached.
    pub residual: f64,
}

/// How the stable squeeze was found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StableSearch {
    /// Angle φ of `d₀` from the grip line at the optimum (degrees).
    pub angle_deg: f64,
    /// The sweep: `(φ in degrees, strain energy in J)`; squeezes that lost contact are left
    /// out.
    pub sweep: Vec<(f64, f64)>,
    /// Squeezes run.
    pub evaluations: usize,
}

/// Tolerance on the relative rigid-motion component of a pure squeeze.
pub const PURE_TOL: f64 = 1e-11;

fn rigid_vec(r: &RigidComponent, scale: f64, s: f64) -> nalgebra::Vector3<f64> {
    nalgebra::Vector3::new(r.tx / s, r.ty / s, r.r * scale / s)
}

/// The pure squeeze of magnitude `s` (module docs): Newton on the rigid-motion projections of
/// the final displacement over the unit direction, from the symmetric squeeze.
pub fn pure_squeeze(
    setup: &Squeeze2dSetup,
    s: f64,
) -> Result<(SqueezeRun, PureSearch), GraspError> {
    use nalgebra::{Matrix4, Vector4};
    let l = setup.width;
    let d = setup.symmetric_direction();
    let mut v = Vector4::new(d[0][0], d[0][1], d[1][0], d[1][1]);
    let to_dir = |v: &Vector4<f64>| [[v[0], v[1]], [v[2], v[3]]];
    let mut evals = 0usize;
    // A squeeze that does not complete (the contacts stop holding, or the engine breaks down
    // on a direction far from the answer) is `None`: the line search backs off from it.
    let mut eval = |v: &Vector4<f64>| -> Result<Option<(SqueezeRun, Vector4<f64>)>, GraspError> {
        evals += 1;
        let run = match setup.run(to_dir(v), s) {
            Ok(r) => r,
            Err(GraspError::Breakdown { .. }) => return Ok(None),
            Err(e) => return Err(e),
        };
        if !run.status.completed() || !run.held {
            return Ok(None);
        }
        let r = rigid_vec(&run.rigid_motion_component, l, s);
        let f = Vector4::new(r[0], r[1], r[2], 0.5 * (v.norm_squared() - 1.0));
        Ok(Some((run, f)))
    };
    let Some((mut run, mut f)) = eval(&v)? else {
        return Err(GraspError::Breakdown {
            reason: format!(
                "pure-squeeze search: the symmetric squeeze {d:?} does not complete, so there \
                 is no start for the search"
            ),
        });
    };
    let mut it = 0usize;
    while run.rigid_motion_component.relative > PURE_TOL {
        if it >= 30 {
            return Err(GraspError::Breakdown {
                reason: format!(
                    "pure-squeeze search: no convergence in {it} Newton iterations (relative \
                     rigid component {:.3e}, tolerance {PURE_TOL:e})",
                    run.rigid_motion_component.relative
                ),
            });
        }
        it += 1;
        let h = 1e-7;
        let mut j = Matrix4::<f64>::zeros();
        for c in 0..4 {
            let mut vp = v;
            vp[c] += h;
            let Some((_, fp)) = eval(&vp)? else {
                return Err(GraspError::Breakdown {
                    reason: format!(
                        "pure-squeeze search: a finite-difference squeeze next to {:?} does not \
                         complete (the direction is at the edge of those that hold)",
                        to_dir(&v)
                    ),
                });
            };
            for r in 0..4 {
                j[(r, c)] = (fp[r] - f[r]) / h;
            }
        }
        let svd = j.svd(true, true);
        let mut step = svd
            .solve(&(-f), 1e-12 * svd.singular_values.amax())
            .map_err(|e| GraspError::Breakdown {
                reason: format!("pure-squeeze search: singular Jacobian ({e})"),
            })?;
        // Trust region: the direction turns by at most ~0.25 rad per iteration.
        let sn = step.norm();
        if sn > 0.25 {
            step *= 0.25 / sn;
        }
        // Backtracking on ‖F‖.
        let mut t = 1.0;
        let mut accepted = false;
        for _ in 0..12 {
            let vn = (v + t * step).normalize();
            if let Some((rn, fnew)) = eval(&vn)? {
                if fnew.norm() < f.norm() {
                    v = vn;
                    run = rn;
                    f = fnew;
                    accepted = true;
                    break;
                }
            }
            t *= 0.5;
        }
        if !accepted {
            return Err(GraspError::Breakdown {
                reason: format!(
                    "pure-squeeze search: no decrease along the Newton step at iteration {it} \
                     (relative rigid component {:.3e})",
                    run.rigid_motion_component.relative
                ),
            });
        }
    }
    let residual = run.rigid_motion_component.relative;
    Ok((
        run,
        PureSearch {
            iterations: it,
            evaluations: evals,
            residual,
        },
    ))
}

/// The relative squeeze `d₀ = −d₁` at angle `phi` (rad) from the grip line.
pub fn relative_direction(setup: &Squeeze2dSetup, phi: f64) -> [[f64; 2]; 2] {
    let g = V2::new(setup.grip[0], setup.grip[1]);
    let p = V2::new(-g[1], g[0]);
    let d = (g * phi.cos() + p * phi.sin()) * std::f64::consts::FRAC_1_SQRT_2;
    [[d[0], d[1]], [-d[0], -d[1]]]
}

/// The stable squeeze of magnitude `s` (module docs): the relative squeeze of largest strain
/// energy, by a sweep of φ over ±80° in 10° steps and golden-section refinement.
pub fn stable_squeeze(
    setup: &Squeeze2dSetup,
    s: f64,
) -> Result<(SqueezeRun, StableSearch), GraspError> {
    let mut evals = 0usize;
    let mut energy = |phi: f64| -> Result<Option<(f64, SqueezeRun)>, GraspError> {
        evals += 1;
        let run = match setup.run(relative_direction(setup, phi), s) {
            Ok(r) => r,
            Err(GraspError::Breakdown { .. }) => return Ok(None),
            Err(e) => return Err(e),
        };
        Ok(if run.status.completed() && run.held {
            Some((run.last().strain_energy, run))
        } else {
            None
        })
    };
    let mut sweep = Vec::new();
    let mut best: Option<(f64, f64)> = None;
    for k in -8..=8 {
        let phi = (10.0 * k as f64).to_radians();
        if let Some((u, _)) = energy(phi)? {
            sweep.push((10.0 * k as f64, u));
            if best.map(|b| u > b.1).unwrap_or(true) {
                best = Some((phi, u));
            }
        }
    }
    let Some((phi0, _)) = best else {
        return Err(GraspError::Breakdown {
            reason: "stable-squeeze search: no squeeze of the sweep completed".into(),
        });
    };
    let step = 10f64.to_radians();
    let (mut a, mut b) = (phi0 - step, phi0 + step);
    let gr = 0.5 * (5f64.sqrt() - 1.0);
    let val = |r: Option<(f64, SqueezeRun)>| r.map(|x| x.0).unwrap_or(f64::NEG_INFINITY);
    let mut c = b - gr * (b - a);
    let mut d = a + gr * (b - a);
    let mut fc = val(energy(c)?);
    let mut fd = val(energy(d)?);
    while b - a > 1e-6 {
        if fc > fd {
            b = d;
            d = c;
            fd = fc;
            c = b - gr * (b - a);
            fc = val(energy(c)?);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + gr * (b - a);
            fd = val(energy(d)?);
        }
    }
    let phi = 0.5 * (a + b);
    let Some((_, run)) = energy(phi)? else {
        return Err(GraspError::Breakdown {
            reason: format!(
                "stable-squeeze search: the squeeze at the optimum φ = {:.4}° did not complete",
                phi.to_degrees()
            ),
        });
    };
    Ok((
        run,
        StableSearch {
            angle_deg: phi.to_degrees(),
            sweep,
            evaluations: evals,
        },
    ))
}

/// A known push on the object (the §2.2.1 "third force").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThirdForce {
    /// Point of application (m); the nearest boundary node takes the force.
    pub point: [f64; 2],
    /// The force (N).
    pub force: [f64; 2],
}

/// The rigid optimum of §2.2.1 at the soft grasp's contact points, for comparison.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RigidComparison {
    /// Least total normal force (`Σ f_n`): forces of fingers 0 and 1 (N).
    pub least_squeeze_forces: Option<[[f64; 2]; 2]>,
    /// The thesis's objective `Σ f_n²`: forces (N).
    pub sum_normal_squared_forces: Option<[[f64; 2]; 2]>,
    /// Largest relative difference of the soft finger forces from the least-squeeze ones.
    pub relative_difference: Option<f64>,
}

/// Result of [`resist_third_force`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ThirdForceResult {
    /// The push as given.
    pub push: ThirdForce,
    /// Node taking it, and its position (m).
    pub node: usize,
    /// Its position (m).
    pub node_position: [f64; 2],
    /// The relative approach σ along the grip line at the optimum (m).
    pub sigma: f64,
    /// Finger translations `[s d₀, s d₁]` at the optimum (m).
    pub translations: [[f64; 2]; 2],
    /// Least finger work (J): the grasp quality.
    pub work: f64,
    /// Finger forces at the end (N).
    pub finger_forces: [[f64; 2]; 2],
    /// Smallest σ that resists the push (m).
    pub sigma_min: f64,
    /// `(σ, work)` of the resisting squeezes tried.
    pub sweep: Vec<(f64, f64)>,
    /// Squeezes run.
    pub evaluations: usize,
    /// The rigid optimum at the same contact points.
    pub rigid: RigidComparison,
}

/// The finger translations that resist a push `f₃` at `p₃` with the least finger work.
///
/// The push is applied in proportion with the finger translations (both ramp from zero). Of
/// the translations, the relative approach σ along the grip line is the parameter; the common
/// translation and the relative motion across the grip line (three numbers) are found by
/// Newton's method so that the object ends where it started (no rigid-motion component: the
/// fingers hold it in place). A squeeze resists when the path completes with both fingers
/// pressing and neither slipping as a whole. σ_min, the least resisting σ, is bracketed by
/// doubling and bisection (to 1e-7 relative); the work is then scanned on [σ_min, 4 σ_min]
/// and the least is kept.
pub fn resist_third_force(
    setup: &Squeeze2dSetup,
    push: ThirdForce,
) -> Result<(ThirdForceResult, SqueezeRun), GraspError> {
    use nalgebra::{Matrix3, Vector3};
    let q = V2::new(push.point[0], push.point[1]);
    let node = setup
        .boundary
        .iter()
        .min_by(|a, b| {
            (setup.pos(a.node) - q)
                .norm()
                .total_cmp(&(setup.pos(b.node) - q).norm())
        })
        .expect("boundary is not empty")
        .node;
    if setup.touch.contains(&node) {
        return Err(GraspError::input(format!(
            "third_force.point {:?}: its nearest boundary node {node} is a finger's contact",
            push.point
        )));
    }
    let g = V2::new(setup.grip[0], setup.grip[1]);
    let p = V2::new(-g[1], g[0]);
    let l = setup.width;
    let trans = |sigma: f64, c: &Vector3<f64>| -> [[f64; 2]; 2] {
        let d0 = V2::new(c[0], c[1]) + g * (0.5 * sigma) + p * (0.5 * c[2]);
        let d1 = V2::new(c[0], c[1]) - g * (0.5 * sigma) - p * (0.5 * c[2]);
        [[d0[0], d0[1]], [d1[0], d1[1]]]
    };
    let mut evals = 0usize;
    let mut eval = |t: [[f64; 2]; 2]| -> Result<Option<SqueezeRun>, GraspError> {
        evals += 1;
        let norm = t.iter().flatten().map(|x| x * x).sum::<f64>().sqrt();
        let r = match setup.run_pushed(t, norm, Some((node, push.force))) {
            Ok(r) => r,
            Err(GraspError::Breakdown { .. }) => return Ok(None),
            Err(e) => return Err(e),
        };
        Ok((r.status.completed() && r.held).then_some(r))
    };
    let rig = |r: &SqueezeRun| {
        let c = &r.rigid_motion_component;
        Vector3::new(c.tx, c.ty, c.r * l)
    };
    // The held squeeze at σ: Newton on the common and across-grip translations.
    let warm = Vector3::<f64>::zeros();
    let mut held_at =
        |sigma: f64, warm: &mut Vector3<f64>| -> Result<Option<SqueezeRun>, GraspError> {
            let mut c = *warm;
            let Some(mut run) = eval(trans(sigma, &c))? else {
                return Ok(None);
            };
            for _ in 0..25 {
                let f = rig(&run);
                if run.rigid_motion_component.relative <= 1e-10 {
                    *warm = c;
                    return Ok(Some(run));
                }
                let h = 1e-6 * sigma;
                let mut j = Matrix3::<f64>::zeros();
                for k in 0..3 {
                    let mut cp = c;
                    cp[k] += h;
                    let Some(rp) = eval(trans(sigma, &cp))? else {
                        return Ok(None);
                    };
                    let fp = rig(&rp);
                    for r in 0..3 {
                        j[(r, k)] = (fp[r] - f[r]) / h;
                    }
                }
                let Some(step) = j.lu().solve(&(-f)) else {
                    return Ok(None);
                };
                let mut t = 1.0;
                let mut ok = false;
                for _ in 0..8 {
                    let cn = c + t * step;
                    if let Some(rn) = eval(trans(sigma, &cn))? {
                        if rig(&rn).norm() < f.norm() {
                            c = cn;
                            run = rn;
                            ok = true;
                            break;
                        }
                    }
                    t *= 0.5;
                }
                if !ok {
                    return Ok(None);
                }
            }
            Ok(None)
        };
    // Bracket σ_min.
    let mut lo = 0.0;
    let mut hi = 1e-4 * l;
    let mut best: Option<(f64, SqueezeRun, Vector3<f64>)> = None;
    for _ in 0..24 {
        let mut w = warm;
        if let Some(r) = held_at(hi, &mut w)? {
            best = Some((hi, r, w));
            break;
        }
        lo = hi;
        hi *= 2.0;
    }
    let Some((mut s_hi, mut r_hi, mut w_hi)) = best else {
        return Err(GraspError::Breakdown {
            reason: format!(
                "third force: no squeeze up to σ = {hi:.3e} m resists the push {:?} at node {node}",
                push.force
            ),
        });
    };
    while s_hi - lo > 1e-7 * s_hi {
        let mid = 0.5 * (lo + s_hi);
        let mut w = w_hi;
        match held_at(mid, &mut w)? {
            Some(r) => {
                s_hi = mid;
                r_hi = r;
                w_hi = w;
            }
            None => lo = mid,
        }
    }
    let sigma_min = s_hi;
    let work = |r: &SqueezeRun| r.last().work;
    let mut sweep = vec![(sigma_min, work(&r_hi))];
    let mut opt = (sigma_min, r_hi);
    let mut w = w_hi;
    for k in 1..=8 {
        let sigma = sigma_min * (1.0 + 3.0 * k as f64 / 8.0);
        if let Some(r) = held_at(sigma, &mut w)? {
            sweep.push((sigma, work(&r)));
            if work(&r) < work(&opt.1) {
                opt = (sigma, r);
            }
        }
    }
    let (sigma, run) = opt;
    let translations = {
        let d = run.direction;
        [
            [run.squeeze * d[0][0], run.squeeze * d[0][1]],
            [run.squeeze * d[1][0], run.squeeze * d[1][1]],
        ]
    };
    let finger_forces = run.last().finger_forces;
    // The rigid optimum of §2.2.1 at the same points.
    let contacts: [softgrasp_rigid::Contact2; 2] = std::array::from_fn(|k| {
        let x = setup.pos(setup.touch[k]);
        softgrasp_rigid::Contact2 {
            position: [x[0], x[1]],
            normal: setup.finger_normal[k],
            mu: setup.settings.mu,
        }
    });
    let pn = setup.pos(node);
    let loads = [softgrasp_rigid::Load2::Force {
        point: [pn[0], pn[1]],
        force: push.force,
    }];
    let forces_of = |obj: softgrasp_rigid::Objective| -> Option<[[f64; 2]; 2]> {
        let sol = softgrasp_rigid::two_finger_2d(&contacts, &loads, obj, 1e-9).ok()?;
        if sol.contacts.len() != 2 {
            return None;
        }
        Some(std::array::from_fn(|k| {
            [sol.contacts[k].force[0], sol.contacts[k].force[1]]
        }))
    };
    let least = forces_of(softgrasp_rigid::Objective::SumNormal);
    let sq = forces_of(softgrasp_rigid::Objective::SumNormalSquared);
    let relative_difference = least.map(|rf| {
        let scale = rf
            .iter()
            .map(|f| f[0].hypot(f[1]))
            .fold(0.0f64, f64::max)
            .max(1e-300);
        (0..2)
            .map(|k| (finger_forces[k][0] - rf[k][0]).hypot(finger_forces[k][1] - rf[k][1]) / scale)
            .fold(0.0f64, f64::max)
    });
    Ok((
        ThirdForceResult {
            push,
            node,
            node_position: [pn[0], pn[1]],
            sigma,
            translations,
            work: work(&run),
            finger_forces,
            sigma_min,
            sweep,
            evaluations: evals,
            rigid: RigidComparison {
                least_squeeze_forces: least,
                sum_normal_squared_forces: sq,
                relative_difference,
            },
        },
        run,
    ))
}

/// Result of [`run`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Squeeze2dResult {
    /// What was squeezed.
    pub object: String,
    /// Mesh size.
    pub nodes: usize,
    /// Mesh size.
    pub triangles: usize,
    /// How the direction was chosen.
    pub mode: SqueezeMode,
    /// Approach of the fingers along the grip line, `(s d₀ − s d₁)·g` (m).
    pub approach: f64,
    /// The squeeze.
    pub run: SqueezeRun,
    /// The pure-squeeze search (mode = pure).
    pub pure: Option<PureSearch>,
    /// The stable-squeeze search (mode = stable).
    pub stable: Option<StableSearch>,
    /// The least-work resistance of a third force (`third_force` given); `run` is its squeeze.
    pub third_force: Option<ThirdForceResult>,
}

/// Runs the squeeze the settings ask for.
pub fn run(setup: &Squeeze2dSetup) -> Result<Squeeze2dResult, GraspError> {
    let s = setup.squeeze;
    if let Some(push) = setup.settings.third_force {
        let (t, run) = resist_third_force(setup, push)?;
        let g = setup.grip;
        let d = t.translations;
        let approach = (d[0][0] - d[1][0]) * g[0] + (d[0][1] - d[1][1]) * g[1];
        return Ok(Squeeze2dResult {
            object: setup.label.clone(),
            nodes: setup.mesh.nodes.len(),
            triangles: setup.mesh.tris.len(),
            mode: setup.settings.mode,
            approach,
            pure: None,
            stable: None,
            third_force: Some(t),
            run,
        });
    }
    let (run, pure, stable) = match setup.settings.mode {
        SqueezeMode::Given => {
            let d = setup
                .settings
                .direction
                .unwrap_or_else(|| setup.symmetric_direction());
            (setup.run(d, s)?, None, None)
        }
        SqueezeMode::Pure => {
            let (r, p) = pure_squeeze(setup, s)?;
            (r, Some(p), None)
        }
        SqueezeMode::Stable => {
            let (r, p) = stable_squeeze(setup, s)?;
            (r, None, Some(p))
        }
    };
    let g = setup.grip;
    let d = run.direction;
    let approach = run.squeeze * ((d[0][0] - d[1][0]) * g[0] + (d[0][1] - d[1][1]) * g[1]);
    Ok(Squeeze2dResult {
        object: setup.label.clone(),
        nodes: setup.mesh.nodes.len(),
        triangles: setup.mesh.tris.len(),
        mode: setup.settings.mode,
        approach,
        run,
        pure,
        stable,
        third_force: None,
    })
}
