//! Picking up a soft 3D object with two hemispherical fingertips (SPEC §9; thesis §2.3,
//! Algorithms 1 and 2).
//!
//! [`PickupSettings`] (a TOML scenario maps onto it one to one) → [`PickupSetup::new`] (body,
//! resting pose, finger placement, force closure, candidates) → [`run`] → [`PickupResult`].
//!
//! Steps, with the decisions SPEC §9 leaves open:
//! 0. **Resting pose** ([`crate::rest`]): unless the body already rests on a facet (then it
//!    stays as it is), it is rotated about its centre of mass so that the most stable facet
//!    of its convex hull (or the one chosen by `rest_facet` / `orientation`) lies on z = 0.
//! 1. **Force closure** of the two first finger contacts and the facet's contact triangle on
//!    the rigid object (exact cones, [`softgrasp_rigid::force_closure`]); FAIL
//!    `no_force_closure` before any FEM.
//! 2. **Settle** (Algorithm 1) with the fingers out of the problem.
//! 3. **Finger placement** on the settled body: the grip axis is horizontal through the
//!    centre of mass at `height` (default: the settled centre of mass), at azimuth `axis`;
//!    each fingertip centre lies on that axis, `clearance` clear of the nearest boundary node.
//!    The fingers then translate along `d₁,₂ = ±cos(tilt) a − sin(tilt) z` (default tilt 10°
//!    down: "slightly downward against the table").
//! 4. **Squeeze** in steps of `step` per finger; after each, a **lift test** on a copy of the
//!    state ([`crate::drivers::lift_test`]). Its outcome is passed, gross slip of a finger,
//!    cannot hold, or a solver breakdown — a breakdown ends the pickup as `solver_breakdown`
//!    with the stage's replayable problem, never as "not liftable".
//! 5. **Lift** the fingers by `lift_height` on a pass; success when no table contact is left.
//!    FAIL `depth_limit` when the largest principal strain passes `max_strain` (linear
//!    elasticity stops being credible) or the fingers have travelled `max_depth`.
//!
//! Candidates: boundary nodes within a band above the table and near each fingertip's swept
//! path (approach, squeeze up to the travel cap, lift), with a margin. After every stage the
//! gap of *every* boundary node to every obstacle is checked; a non-candidate that penetrates
//! is added and the pickup rerun from the start (at most `max_reruns` times).
use crate::body::{self, center_of_mass, Body, BodySpec};
use crate::drivers::{self, LiftOutcome, LiftTest, Run};
use crate::rest::{self, RestFacet};
use crate::GraspError;
use nalgebra::Vector3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use softgrasp_contact::problem::{BodySpec as ContactBody, ContactProblem, Step};
use softgrasp_contact::{
    Event, EventKind, Invariants, Mode, Obstacle, RigidMotion, Shape, Status, Would,
};
use softgrasp_fem::Material;
use softgrasp_mesh::TetMesh;
use std::ops::ControlFlow;
use std::time::Instant;

/// Gravitational acceleration of the pickup (SPEC §1), m/s².
pub const GRAVITY: [f64; 3] = [0.0, 0.0, -9.8];

/// Settings of a pickup. Every field has a default; a TOML scenario file is this struct.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PickupSettings {
    /// The body: `[body]` table with object / mesh / edge / young / poisson / density /
    /// weight (default: the tomato preset).
    pub body: BodySpec,
    /// Friction coefficient of both finger and table contacts (default: the preset's μ; 0.5
    /// for a mesh file). `mu_finger` / `mu_table` override it.
    pub mu: Option<f64>,
    /// Object–finger friction μ_F (default: `mu`).
    pub mu_finger: Option<f64>,
    /// Object–table friction μ_p (default: `mu`).
    pub mu_table: Option<f64>,
    /// Fingertip radius R, m (default: 0.01).
    pub radius: f64,
    /// Height of the grip axis above the table, m (default: the settled centre of mass).
    pub height: Option<f64>,
    /// Azimuth of the grip axis in the table plane, degrees from +x (default: the direction
    /// across which the resting body is narrowest, whole degrees, preferring 0° within 2 %).
    pub axis: Option<f64>,
    /// Downward tilt of the squeeze directions, degrees (default: 10).
    pub tilt: f64,
    /// Squeeze step per finger, m (default: 5e-4).
    pub step: f64,
    /// Largest finger travel, m (default: 0.35 × the object's half-width along the axis).
    pub max_depth: Option<f64>,
    /// Largest principal strain (absolute) before the squeeze is stopped (default: 0.2),
    /// measured as `strain_measure` says.
    pub max_strain: f64,
    /// Which strain `max_strain` limits (default: `fingertip`).
    pub strain_measure: StrainMeasure,
    /// Lift height after a passed lift test, m (default: 0.005).
    pub lift_height: f64,
    /// Gap left between each fingertip and the settled surface at placement, m (default: 1e-4 R).
    pub clearance: Option<f64>,
    /// Resting facet by stability rank (0 = most stable) (default: keep the pose of a body
    /// that already rests on a facet, else 0).
    pub rest_facet: Option<usize>,
    /// Rest the body on the stable facet whose outward normal is nearest to this body-frame
    /// direction (default: none). Exclusive with `rest_facet`.
    pub orientation: Option<[f64; 3]>,
    /// Load factor on gravity up to which a lift test goes beyond the weight (default: 1:
    /// the test stops once the fingers carry the weight).
    pub lift_test_factor: f64,
    /// Extra margin of the finger candidate region beyond the fingertip radius, m (default:
    /// 0.3 R + 2 × the mean boundary edge).
    pub candidate_margin: Option<f64>,
    /// Treat the mesh as a scan sagged under gravity on its resting facet and recover its
    /// gravity-free shape first (SPEC §4: Newton, the facet's nodes fixed on the table), then
    /// pick that shape up (default: false — the mesh is the gravity-free shape).
    pub rest_shape: bool,
    /// Levels of local refinement (longest-edge bisection, each halving the edge length) of
    /// the surface tets near the fingertips' paths, so that a contact patch spans more nodes
    /// (default: 0, the mesh as given; at most [`MAX_REFINE`]).
    pub refine: usize,
    /// Reruns allowed when a non-candidate node penetrates an obstacle (default: 3).
    pub max_reruns: usize,
    /// Keep a copy of the state after every squeeze step (for `.vtu` output; default: false).
    pub keep_states: bool,
    /// Grasp margins after a successful lift (default: true): the largest extra body force
    /// along ±x, ±y, ±z (object weights) and twist about the grip axis (N·m) the grip holds
    /// before gross slip, each ramped from the held state with the table taken away.
    pub margins: bool,
    /// Cap of the margin ramps (default: 5): forces up to `margin_cap` object weights,
    /// twists up to `margin_cap · W · r_g` (r_g: radius of gyration about the grip axis).
    pub margin_cap: f64,
    /// A margin test also ends once a contact has slipped this far relative to its finger
    /// (a twist test: once any candidate node has moved this far), m (default: 0.05 R): the
    /// object slides or turns in the grip.
    pub margin_slip: Option<f64>,
    /// Contact-engine settings (`[engine]` table; defaults: `softgrasp_contact::Settings`).
    pub engine: softgrasp_contact::Settings,
}

impl Default for PickupSettings {
    fn default() -> Self {
        PickupSettings {
            body: BodySpec::default(),
            mu: None,
            mu_finger: None,
            mu_table: None,
            radius: 0.01,
            height: None,
            axis: None,
            tilt: 10.0,
            step: 5e-4,
            max_depth: None,
            max_strain: 0.2,
            strain_measure: StrainMeasure::Fingertip,
            lift_height: 0.005,
            clearance: None,
            rest_facet: None,
            orientation: None,
            lift_test_factor: 1.0,
            candidate_margin: None,
            rest_shape: false,
            refine: 0,
            max_reruns: 3,
            keep_states: false,
            margins: true,
            margin_cap: 5.0,
            margin_slip: None,
            engine: softgrasp_contact::Settings::default(),
        }
    }
}

/// The strain that `max_strain` limits.
///
/// Under a node-to-sphere contact the element strain is singular: on the presets its largest
/// value at the same squeeze depth doubles when the mesh is refined (docs/pickup.md), so a
/// limit on it stops every squeeze earlier on a finer mesh. The fingertip-scale strain — the
/// volume average of the strain tensor over the elements within 2 R of a fingertip centre —
/// converges with the mesh and measures what "linear elasticity stops being credible" means
/// at the scale of the grasp.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum StrainMeasure {
    /// Largest absolute principal value of the strain averaged over each fingertip's region.
    #[default]
    Fingertip,
    /// Largest absolute principal strain of any element (SPEC §9 literally; mesh-dependent).
    Element,
}

/// The preset used when the settings name neither an object nor a mesh.
pub const DEFAULT_OBJECT: &str = "tomato";

impl PickupSettings {
    /// Parses a TOML scenario (unknown keys and wrong types are errors naming the key).
    pub fn from_toml(text: &str) -> Result<Self, GraspError> {
        let s: PickupSettings =
            toml::from_str(text).map_err(|e| GraspError::input(format!("scenario: {e}")))?;
        Ok(s)
    }

    /// Checks every value; the error names the key.
    pub fn validate(&self) -> Result<(), GraspError> {
        let pos = |v: f64, key: &str, unit: &str| -> Result<(), GraspError> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(GraspError::input(format!(
                    "{key} = {v}: must be finite and > 0 ({unit})"
                )))
            }
        };
        for (v, key) in [
            (self.mu, "mu"),
            (self.mu_finger, "mu_finger"),
            (self.mu_table, "mu_table"),
        ] {
            if let Some(m) = v {
                if !(m.is_finite() && m >= 0.0) {
                    return Err(GraspError::input(format!(
                        "{key} = {m}: a friction coefficient must be finite and ≥ 0"
                    )));
                }
            }
        }
        pos(self.radius, "radius", "m")?;
        pos(self.step, "step", "m")?;
        pos(self.lift_height, "lift_height", "m")?;
        pos(self.max_strain, "max_strain", "dimensionless")?;
        pos(self.margin_cap, "margin_cap", "object weights")?;
        if let Some(s) = self.margin_slip {
            pos(s, "margin_slip", "m")?;
        }
        if let Some(h) = self.height {
            pos(h, "height", "m above the table")?;
        }
        if let Some(d) = self.max_depth {
            pos(d, "max_depth", "m")?;
        }
        if let Some(c) = self.clearance {
            pos(c, "clearance", "m")?;
        }
        if let Some(c) = self.candidate_margin {
            if !(c.is_finite() && c >= 0.0) {
                return Err(GraspError::input(format!(
                    "candidate_margin = {c}: must be finite and ≥ 0 (m)"
                )));
            }
        }
        if !(self.tilt.is_finite() && self.tilt > -80.0 && self.tilt < 80.0) {
            return Err(GraspError::input(format!(
                "tilt = {}: must be between −80 and 80 degrees",
                self.tilt
            )));
        }
        if let Some(a) = self.axis {
            if !a.is_finite() {
                return Err(GraspError::input(format!(
                    "axis = {a}: must be finite (degrees)"
                )));
            }
        }
        if !(self.lift_test_factor.is_finite() && self.lift_test_factor >= 1.0) {
            return Err(GraspError::input(format!(
                "lift_test_factor = {}: must be ≥ 1",
                self.lift_test_factor
            )));
        }
        if self.refine > MAX_REFINE {
            return Err(GraspError::input(format!(
                "refine = {}: at most {MAX_REFINE} levels (each multiplies the tets by about 4: \
                 the tomato has 2.2k at 0, 9.4k at 1 and 40k at 2; 9 levels asked for a \
                 43 GB allocation)",
                self.refine
            )));
        }
        if self.rest_facet.is_some() && self.orientation.is_some() {
            return Err(GraspError::input(
                "rest_facet and orientation are exclusive: give one",
            ));
        }
        if let Some(o) = self.orientation {
            if !(o.iter().all(|x| x.is_finite()) && (o[0] * o[0] + o[1] * o[1] + o[2] * o[2]) > 0.0)
            {
                return Err(GraspError::input(format!(
                    "orientation = {o:?}: must be a finite non-zero direction"
                )));
            }
        }
        self.engine
            .validate()
            .map_err(|e| GraspError::input(format!("engine: {e}")))?;
        Ok(())
    }
}

/// Most levels of local refinement [`PickupSettings::validate`] accepts.
pub const MAX_REFINE: usize = 3;

/// How the body was put on the table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RestPose {
    /// The facet it rests on (in the input mesh's frame; `triangle` and `face_nodes` are
    /// node ids, the same after the rotation).
    pub facet: RestFacet,
    /// Number of stable facets found.
    pub stable_facets: usize,
    /// Whether the body was rotated (false: it already rested on that facet).
    pub rotated: bool,
    /// The rotation applied about the centre of mass (row-major).
    pub rotation: [[f64; 3]; 3],
}

/// Rigid-object checks before any FEM (Algorithm 2 step 2, SPEC §9 study (c)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RigidCheck {
    /// The five contacts: the two first finger contacts, then the table triangle.
    pub contacts: Vec<softgrasp_rigid::Contact3>,
    /// Force closure of those five contacts (exact cones).
    pub force_closure: bool,
    /// Its internal-force margin t* (dimensionless).
    pub closure_margin: f64,
    /// Least squeeze force (max normal force) that holds the rigid object between the two
    /// finger contacts alone, N (None when they cannot hold it).
    pub least_squeeze_force: Option<f64>,
}

/// Everything the pickup runs on.
#[derive(Debug, Clone)]
pub struct PickupSetup {
    /// Object or file name.
    pub name: String,
    /// Mesh in its resting pose on z = 0 (m).
    pub mesh: TetMesh,
    /// Material.
    pub material: Material,
    /// Object–finger friction.
    pub mu_finger: f64,
    /// Object–table friction.
    pub mu_table: f64,
    /// The resting pose.
    pub rest: RestPose,
    /// Centre of mass in the resting pose (m).
    pub com: [f64; 3],
    /// Obstacles: finger 0, finger 1, table (finger reference positions from the undeformed
    /// body; they are placed again after settling).
    pub obstacles: Vec<Obstacle<3>>,
    /// Candidate nodes.
    pub candidates: Vec<usize>,
    /// Unit squeeze directions of the fingers.
    pub directions: [[f64; 3]; 2],
    /// Unit grip axis (horizontal, finger 0 → finger 1).
    pub axis: [f64; 3],
    /// Largest finger travel, m.
    pub travel_cap: f64,
    /// Boundary nodes of the mesh.
    pub boundary_nodes: Vec<usize>,
    /// Boundary faces (for pictures).
    pub boundary_faces: Vec<[usize; 3]>,
    /// Weight, N.
    pub weight: f64,
    /// Clearance of the fingertips at placement, m.
    pub clearance: f64,
    /// The rigid checks.
    pub rigid: RigidCheck,
}

/// Index of the table among the obstacles.
pub const TABLE: usize = 2;

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

/// Where a fingertip of radius `r` on the axis through `g` along `-a` (finger moving along
/// `+a`) first touches one of `points`: its centre `g − s a` with the largest such `s`, and the
/// node that decides it. `None` when the axis misses every point by more than `r`.
fn first_touch(
    points: &[(usize, Vector3<f64>)],
    g: Vector3<f64>,
    a: Vector3<f64>,
    r: f64,
) -> Option<(f64, usize)> {
    let mut best: Option<(f64, usize)> = None;
    for &(i, x) in points {
        let w = x - g;
        let aw = a.dot(&w);
        let disc = aw * aw - w.norm_squared() + r * r;
        if disc >= 0.0 {
            let s = -aw + disc.sqrt();
            if best.map_or(true, |b| s > b.0) {
                best = Some((s, i));
            }
        }
    }
    best
}

impl PickupSetup {
    /// Builds the setup: body, resting pose, candidates, undeformed finger placement, rigid
    /// checks. Bad input is an error naming the key.
    pub fn new(settings: &PickupSettings) -> Result<Self, GraspError> {
        settings.validate()?;
        let body = body::load(&settings.body, Some(DEFAULT_OBJECT))?;
        Self::from_body(body, settings)
    }

    /// As [`PickupSetup::new`] for an already loaded body.
    pub fn from_body(body: Body, settings: &PickupSettings) -> Result<Self, GraspError> {
        settings.validate()?;
        let weight = body.weight();
        let Body {
            name,
            mut mesh,
            material,
            friction,
        } = body;
        let mu = settings.mu.or(friction).unwrap_or(0.5);
        let mu_finger = settings.mu_finger.unwrap_or(mu);
        let mu_table = settings.mu_table.unwrap_or(mu);
        // Step 0: resting pose.
        let com0 = center_of_mass(&mesh);
        let facets = rest::stable_facets(&mesh, com0)?;
        let already = rest::resting_facet_index(&facets);
        let chosen = if let Some(k) = settings.rest_facet {
            if k >= facets.len() {
                return Err(GraspError::input(format!(
                    "rest_facet = {k}: the body has {} stable facets (0..{})",
                    facets.len(),
                    facets.len() - 1
                )));
            }
            k
        } else if let Some(o) = settings.orientation {
            let l = (o[0] * o[0] + o[1] * o[1] + o[2] * o[2]).sqrt();
            let mut best = (f64::NEG_INFINITY, 0);
            for (k, f) in facets.iter().enumerate() {
                let c = (f.normal[0] * o[0] + f.normal[1] * o[1] + f.normal[2] * o[2]) / l;
                if c > best.0 {
                    best = (c, k);
                }
            }
            best.1
        } else {
            already.unwrap_or(0)
        };
        let facet = facets[chosen].clone();
        let rotated = Some(chosen) != already;
        let rotation = if rotated {
            rest::rotation_to_down(facet.normal)
        } else {
            [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
        };
        if rotated {
            rest::rotate_onto_table(&mut mesh, &rotation, com0);
        } else {
            rest::drop_to_table(&mut mesh);
        }
        if settings.rest_shape {
            // the facet's nodes rest on the table: they are the support of the sagged scan
            let r = softgrasp_restshape::recover(
                &mesh,
                &material,
                &facet.face_nodes,
                &softgrasp_restshape::RestShapeSettings {
                    analysis: false,
                    ..Default::default()
                },
            )
            .map_err(|e| GraspError::input(format!("rest_shape: {e}")))?;
            if !r.status.converged() {
                return Err(GraspError::input(format!(
                    "rest_shape: the gravity-free shape recovery ended {:?} after {} iterations \
                     (the object may be too soft for its weight; SPEC §4)",
                    r.status, r.iterations
                )));
            }
            mesh.nodes = r.rest_nodes;
            rest::drop_to_table(&mut mesh);
        }
        let com = center_of_mass(&mesh);
        let bnd = softgrasp_mesh::boundary::boundary(&mesh);
        let (lo, hi) = mesh
            .bounding_box()
            .ok_or_else(|| GraspError::input("empty mesh"))?;
        let mean_edge = mean_boundary_edge(&mesh, &bnd.faces);
        // Grip axis and directions.
        let r = settings.radius;
        let phi = settings
            .axis
            .unwrap_or_else(|| narrowest_azimuth(&mesh, &bnd.nodes))
            .to_radians();
        let a = Vector3::new(phi.cos(), phi.sin(), 0.0);
        let z = Vector3::new(0.0, 0.0, 1.0);
        let t = settings.tilt.to_radians();
        let d0 = a * t.cos() - z * t.sin();
        let d1 = -a * t.cos() - z * t.sin();
        let height = settings.height.unwrap_or(com[2]);
        if height >= hi[2] {
            return Err(GraspError::input(format!(
                "height = {height:.4e} m: the grip axis must cross the object (top at {:.4e} m)",
                hi[2]
            )));
        }
        if height - r <= 0.0 {
            return Err(GraspError::input(format!(
                "height = {height:.4e} m with radius = {r:.4e} m: the fingertips would touch the table"
            )));
        }
        let g = Vector3::new(com[0], com[1], height);
        let pts: Vec<(usize, Vector3<f64>)> =
            bnd.nodes.iter().map(|&i| (i, v3(mesh.nodes[i]))).collect();
        let clearance = settings.clearance.unwrap_or(1e-4 * r);
        let (s0, n0) = first_touch(&pts, g, a, r).ok_or_else(|| {
            GraspError::input(format!(
                "no boundary node lies within the fingertip radius {r:.4e} m of the grip axis at height {height:.4e} m: \
                 the axis misses the object, or the mesh (mean boundary edge {mean_edge:.4e} m) is too coarse for \
                 this fingertip (contacts are node-to-surface): use a smaller edge or a larger radius"
            ))
        })?;
        let (s1, n1) =
            first_touch(&pts, g, -a, r).expect("a line that meets the body meets it twice");
        let c0 = g - a * (s0 + clearance);
        let c1 = g + a * (s1 + clearance);
        // Half-width along the axis from the grip point, for the default travel cap.
        let half_width = 0.5 * (s0 + s1 - 2.0 * r).max(r);
        let travel_cap = settings.max_depth.unwrap_or(0.35 * half_width);
        // Local refinement near the fingertips' paths (the geometry is unchanged).
        let margin0 = settings
            .candidate_margin
            .unwrap_or(0.3 * r + 2.0 * mean_edge);
        let seg_dist = |x: Vector3<f64>, p: Vector3<f64>, q: Vector3<f64>| -> f64 {
            let e = q - p;
            let t = if e.norm_squared() > 0.0 {
                ((x - p).dot(&e) / e.norm_squared()).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (x - (p + e * t)).norm()
        };
        let up = z * settings.lift_height;
        let path_dist = |x: Vector3<f64>| -> f64 {
            let mut dist = f64::INFINITY;
            for (c, d) in [(c0, d0), (c1, d1)] {
                // approach from well outside, squeeze to the cap, lift from there
                let start = c - d * (2.0 * clearance + 0.5 * r);
                let end = c + d * travel_cap;
                dist = dist
                    .min(seg_dist(x, start, end))
                    .min(seg_dist(x, end, end + up));
            }
            dist
        };
        if settings.refine > 0 {
            // a surface layer: the contact patch is resolved by the surface nodes
            mesh = softgrasp_mesh::refine::refine_where(&mesh, settings.refine, |c, surface| {
                surface && path_dist(v3(c)) <= r + margin0
            });
        }
        let bnd = softgrasp_mesh::boundary::boundary(&mesh);
        let pts: Vec<(usize, Vector3<f64>)> =
            bnd.nodes.iter().map(|&i| (i, v3(mesh.nodes[i]))).collect();
        let mean_edge_fine = mean_boundary_edge(&mesh, &bnd.faces);
        // Candidates.
        let size =
            ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2)).sqrt();
        let margin = settings
            .candidate_margin
            .unwrap_or(0.3 * r + 2.0 * mean_edge_fine);
        let band = (0.12 * (hi[2] - lo[2])).max(3.0 * mean_edge);
        let candidates: Vec<usize> = pts
            .iter()
            .filter(|(_, x)| x[2] <= band || path_dist(*x) <= r + margin)
            .map(|&(i, _)| i)
            .collect();
        // Rigid checks on the undeformed body (Algorithm 2 step 2): the contact normal of the
        // rigid object is its inward surface normal at the first-touch node.
        let contact_of = |node: usize, mu: f64| {
            let x = v3(mesh.nodes[node]);
            let o = bnd.normal_of(node).unwrap_or([0.0, 0.0, 1.0]);
            let n = -v3(o);
            softgrasp_rigid::Contact3 {
                position: [x[0], x[1], x[2]],
                normal: [n[0], n[1], n[2]],
                mu,
            }
        };
        let f0 = contact_of(n0, mu_finger);
        let f1 = contact_of(n1, mu_finger);
        let mut contacts = vec![f0, f1];
        for &k in &facet.triangle {
            contacts.push(softgrasp_rigid::Contact3 {
                position: mesh.nodes[k],
                normal: [0.0, 0.0, 1.0],
                mu: mu_table,
            });
        }
        let model = softgrasp_rigid::GraspModel::spatial(&contacts)?.with_torque_length(size)?;
        let fc = softgrasp_rigid::force_closure(&model, &Default::default())?;
        let mass = weight / crate::objects::G;
        let hold = softgrasp_rigid::least_squeeze_force(
            &[f0, f1],
            mass,
            com,
            GRAVITY,
            &Default::default(),
        )?;
        let finger = |name: &str, c: Vector3<f64>, f: usize| Obstacle {
            name: name.into(),
            shape: Shape::Sphere {
                center: c,
                radius: r,
            },
            friction: mu_finger,
            group: Some(f),
        };
        let table = Obstacle {
            name: "table".into(),
            shape: Shape::Plane {
                point: Vector3::zeros(),
                normal: z,
            },
            friction: mu_table,
            group: None,
        };
        Ok(PickupSetup {
            name,
            mesh,
            material,
            mu_finger,
            mu_table,
            rest: RestPose {
                facet,
                stable_facets: facets.len(),
                rotated,
                rotation,
            },
            com,
            obstacles: vec![finger("finger 1", c0, 0), finger("finger 2", c1, 1), table],
            candidates,
            directions: [[d0[0], d0[1], d0[2]], [d1[0], d1[1], d1[2]]],
            axis: [a[0], a[1], a[2]],
            travel_cap,
            boundary_nodes: bnd.nodes.clone(),
            boundary_faces: bnd.faces.clone(),
            weight,
            clearance,
            rigid: RigidCheck {
                contacts,
                force_closure: fc.force_closure,
                closure_margin: fc.margin,
                least_squeeze_force: hold.squeeze,
            },
        })
    }

    /// What the obstacles are for, in their order: finger 0, finger 1, table.
    pub fn roles(&self) -> Vec<drivers::Role> {
        vec![
            drivers::Role::Finger(0),
            drivers::Role::Finger(1),
            drivers::Role::Table,
        ]
    }

    /// The contact problem of this setup with an empty script.
    pub fn problem(&self, settings: &PickupSettings) -> ContactProblem<3> {
        ContactProblem {
            body: ContactBody::Tet {
                mesh: self.mesh.clone(),
                material: self.material,
                gravity: GRAVITY,
            },
            fixed_dofs: vec![],
            candidates: self.candidates.clone(),
            obstacles: self.obstacles.clone(),
            settings: settings.engine.clone(),
            steps: vec![],
        }
    }
}

/// The azimuth (whole degrees in [0, 180)) across which the body's horizontal extent is
/// smallest; 0° when within 2 % of the smallest (round bodies keep the x axis).
fn narrowest_azimuth(mesh: &TetMesh, nodes: &[usize]) -> f64 {
    let width = |deg: f64| {
        let (c, s) = (deg.to_radians().cos(), deg.to_radians().sin());
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &i in nodes {
            let p = mesh.nodes[i];
            let x = c * p[0] + s * p[1];
            lo = lo.min(x);
            hi = hi.max(x);
        }
        hi - lo
    };
    let mut best = (width(0.0), 0.0);
    for k in 1..180 {
        let w = width(k as f64);
        if w < best.0 {
            best = (w, k as f64);
        }
    }
    if width(0.0) <= 1.02 * best.0 {
        0.0
    } else {
        best.1
    }
}

/// Mean edge length of the boundary triangles, m.
fn mean_boundary_edge(mesh: &TetMesh, faces: &[[usize; 3]]) -> f64 {
    let mut s = 0.0;
    for f in faces {
        for k in 0..3 {
            let (a, b) = (mesh.nodes[f[k]], mesh.nodes[f[(k + 1) % 3]]);
            s += ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
        }
    }
    s / (3 * faces.len()).max(1) as f64
}

/// Why a pickup failed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum FailReason {
    /// The first finger contacts and the table triangle are not a force closure of the rigid
    /// object (no FEM was run).
    NoForceClosure,
    /// The squeeze reached its limit without a passed lift test.
    DepthLimit {
        /// `"strain"` (largest principal strain above `max_strain`) or `"travel"`
        /// (`max_depth` reached).
        by: String,
    },
    /// The body could not be held where it is (it slides on or rolls off the table while
    /// settling or squeezing).
    Unsupported {
        /// Stage name.
        stage: String,
        /// What it would do.
        would: Would,
        /// The rigid motion it would make (`None`: none is free, the body's deformation is
        /// part of it).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        motion: Option<RigidMotion>,
    },
    /// The fingers did not bring the object off the table: they slid on it or it turned in
    /// the grip (gross slip, or still touching the table at the end of the lift).
    SlippedDuringLift {
        /// The lift stage's status.
        status: Status,
        /// Table contacts left at its end.
        table_contacts: usize,
    },
    /// The engine broke down: a numerical failure, with the stage's problem kept for replay.
    SolverBreakdown {
        /// Stage name.
        stage: String,
        /// The engine status.
        status: Status,
    },
}

impl FailReason {
    /// The reason's name as in the JSON (`no_force_closure`, `depth_limit`, …).
    pub fn name(&self) -> &'static str {
        match self {
            FailReason::NoForceClosure => "no_force_closure",
            FailReason::DepthLimit { .. } => "depth_limit",
            FailReason::Unsupported { .. } => "unsupported",
            FailReason::SlippedDuringLift { .. } => "slipped_during_lift",
            FailReason::SolverBreakdown { .. } => "solver_breakdown",
        }
    }
}

/// One squeeze step: the state after it and its lift test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SqueezeStep {
    /// Finger travel since placement, m (the squeeze depth).
    pub depth: f64,
    /// Force of each finger on the body, N.
    pub finger_forces: [[f64; 3]; 2],
    /// Squeeze force of each finger: its force component against its horizontal approach
    /// direction, N.
    pub squeeze_forces: [f64; 2],
    /// Contact counts: finger 1, finger 2, table.
    pub contacts: [usize; 3],
    /// Sliding contacts (any obstacle).
    pub sliding: usize,
    /// Work of the fingers since the start, J.
    pub work: f64,
    /// Largest absolute principal strain of any element.
    pub max_strain: f64,
    /// Fingertip-scale strain (see [`StrainMeasure`]).
    pub fingertip_strain: f64,
    /// The lift test after the step (None if the step itself failed).
    pub lift_test: Option<LiftTest>,
}

/// A snapshot for the `.vtu` series.
#[derive(Debug, Clone)]
pub struct Snapshot {
    /// What it is ("settled", "squeeze 3", "lifted").
    pub label: String,
    /// Finger travel, m.
    pub depth: f64,
    /// Full displacement (3 n), m.
    pub displacement: Vec<f64>,
    /// Per node: 0 free / not a candidate, 1 stick, 2 slip.
    pub mode: Vec<f64>,
    /// Per node contact force, N.
    pub force: Vec<[f64; 3]>,
    /// Fingertip centres, m.
    pub finger_centers: [[f64; 3]; 2],
}

/// Contact sets as mesh node ids.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactNodes {
    /// 𝕀: finger 1.
    pub finger1: Vec<usize>,
    /// 𝕁: finger 2.
    pub finger2: Vec<usize>,
    /// 𝕂: table.
    pub table: Vec<usize>,
    /// ℙ: sliding (any obstacle).
    pub sliding: Vec<usize>,
}

impl From<drivers::ContactSets> for ContactNodes {
    fn from(s: drivers::ContactSets) -> Self {
        ContactNodes {
            finger1: s.finger_i,
            finger2: s.finger_j,
            table: s.table,
            sliding: s.sliding,
        }
    }
}

/// The result of a pickup (the JSON's `results`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PickupResult {
    /// Whether the object was lifted and held.
    pub success: bool,
    /// Why not (None on success).
    pub reason: Option<FailReason>,
    /// Object name.
    pub object: String,
    /// Mesh size: nodes, tets, boundary nodes, candidates.
    pub mesh: [usize; 4],
    /// Material.
    pub material: Material,
    /// Weight, N.
    pub weight: f64,
    /// Friction: finger, table.
    pub mu: [f64; 2],
    /// How the body was put on the table.
    pub rest_facet: RestPose,
    /// The rigid checks (force closure; least squeeze force of the rigid object).
    pub rigid: RigidCheck,
    /// Squeeze depth (finger travel) at the passed lift test, m.
    pub squeeze_depth: Option<f64>,
    /// Contact nodes at the passed test (or at the end of a failed run).
    pub contact_nodes: ContactNodes,
    /// Contact nodes after the lift.
    pub contact_nodes_lifted: Option<ContactNodes>,
    /// Force of each finger on the body at the pass (or the end), N.
    pub finger_forces: [[f64; 3]; 2],
    /// Work of the fingers up to the pass (or the end), J.
    pub work: f64,
    /// Work of the fingers during the lift, J.
    pub work_lift: Option<f64>,
    /// Liftable weight against squeeze depth: (m, N).
    pub liftable_weight: Vec<(f64, f64)>,
    /// Every squeeze step with its lift test (JSON key `lift_tests`: one entry per step with
    /// depth, forces, contacts, strains and the test's outcome).
    #[serde(rename = "lift_tests")]
    pub steps: Vec<SqueezeStep>,
    /// Largest von Mises stress at the pass (or the end), Pa.
    pub peak_von_mises: f64,
    /// Strain energy at the pass (or the end), J.
    pub strain_energy: f64,
    /// Events of the main path (settle, squeeze, lift), in order, with the stage of each.
    pub events: Vec<StageEvent>,
    /// Event counts A, B, C, D of the main path.
    pub event_counts: [usize; 4],
    /// Worst invariants over the main path.
    pub invariants: Invariants,
    /// Worst invariants over all lift tests.
    pub lift_test_invariants: Invariants,
    /// |Σ finger forces + weight| / weight after the lift (0 = the fingers carry it exactly).
    pub held_residual: Option<f64>,
    /// Grasp margins of the held object (after a successful lift, when `margins` is on).
    pub margins: Option<GraspMargins>,
    /// Grip axis (unit), squeeze directions (unit).
    pub axis: [f64; 3],
    /// Squeeze directions of the fingers (unit).
    pub directions: [[f64; 3]; 2],
    /// Fingertip radius, m.
    pub radius: f64,
    /// Reruns after a non-candidate node penetrated.
    pub reruns: usize,
    /// Homotopy fallbacks of the slip-angle solves (main path).
    pub homotopy_fallbacks: usize,
    /// Finite increments with every contact mode an unknown, taken where the event-driven
    /// stepper found no consistent mode set (main path; events located to within them).
    pub increments: usize,
    /// Wall-clock time of the pickup, s (not in `results`, which is deterministic: the CLI
    /// writes it under `timing`).
    #[serde(skip)]
    pub time_s: f64,
    /// Snapshots for output (not in the JSON).
    #[serde(skip)]
    pub snapshots: Vec<Snapshot>,
    /// The problem to replay: the failing stage on a breakdown, else the main path.
    #[serde(skip)]
    pub problem: Option<ContactProblem<3>>,
}

/// How much more than its weight the grip holds (the quasi-static counterpart of the shake
/// and twist tests of dynamic simulators): from the held state, with the table taken away,
/// an extra body force is ramped until a finger slips as a whole or the body turns in the
/// grip. Each test's `margin` is the extra load reached; `passed` means the grip held up to
/// the cap.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraspMargins {
    /// Body force along +x, −x, +y, −y, +z, −z (world frame, z up), distributed as the
    /// weight is: `margin` in object weights (−z adds weight, +z pulls upward).
    pub force: Vec<drivers::MarginTest>,
    /// Twist about the grip axis, both senses ("+twist" right-handed about the axis): the
    /// body force of a rigid angular acceleration about the axis through the centre of mass
    /// (zero net force), `margin` in N·m.
    pub torque: Vec<drivers::MarginTest>,
    /// Radius of gyration about the grip axis, m (the twist cap is `margin_cap · W · r_g`).
    pub gyration_radius: f64,
}

/// An event with the stage it happened in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageEvent {
    /// Stage ("settle", "squeeze 3", "lift").
    pub stage: String,
    /// The event.
    #[serde(flatten)]
    pub event: Event,
}

/// What the pickup reports while it runs.
#[derive(Debug, Clone)]
pub struct Progress {
    /// Stage name.
    pub stage: String,
    /// Finger travel, m.
    pub depth: f64,
    /// Travel cap, m.
    pub cap: f64,
    /// Last liftable weight, N.
    pub liftable: f64,
}

/// Runs the pickup (Algorithm 2) on `setup`. `progress` is called after every stage.
pub fn run(
    setup: &PickupSetup,
    settings: &PickupSettings,
    progress: &mut dyn FnMut(&Progress),
) -> Result<PickupResult, GraspError> {
    run_until(setup, settings, &mut |p| {
        progress(p);
        ControlFlow::Continue(())
    })
}

/// [`run`] whose `progress` callback may stop the run: `ControlFlow::Break` after a stage ends
/// the pickup with [`GraspError::Cancelled`] (used to honour Ctrl-C from Python).
pub fn run_until(
    setup: &PickupSetup,
    settings: &PickupSettings,
    progress: &mut dyn FnMut(&Progress) -> ControlFlow<()>,
) -> Result<PickupResult, GraspError> {
    let t0 = Instant::now();
    let mut setup = setup.clone();
    let mut reruns = 0;
    loop {
        match attempt(&setup, settings, progress)? {
            Attempt::Done(mut r) => {
                r.reruns = reruns;
                r.time_s = t0.elapsed().as_secs_f64();
                return Ok(*r);
            }
            Attempt::Missing(nodes) => {
                if reruns >= settings.max_reruns {
                    return Err(GraspError::input(format!(
                        "non-candidate nodes {nodes:?} still penetrate an obstacle after {reruns} reruns; raise candidate_margin"
                    )));
                }
                reruns += 1;
                setup.candidates.extend(nodes);
                setup.candidates.sort_unstable();
                setup.candidates.dedup();
            }
        }
    }
}

/// Reports a finished stage; the callback's `Break` stops the run.
fn tell(
    progress: &mut dyn FnMut(&Progress) -> ControlFlow<()>,
    p: Progress,
) -> Result<(), GraspError> {
    match progress(&p) {
        ControlFlow::Continue(()) => Ok(()),
        ControlFlow::Break(()) => Err(GraspError::Cancelled),
    }
}

enum Attempt {
    Done(Box<PickupResult>),
    Missing(Vec<usize>),
}

/// Boundary nodes that are not candidates and lie inside an enabled obstacle.
fn penetrating(setup: &PickupSetup, run: &Run<3>, u: &[f64]) -> Vec<usize> {
    let tol = run.eng.gap_tol().max(1e-9);
    let mut out = Vec::new();
    for &i in &setup.boundary_nodes {
        if setup.candidates.binary_search(&i).is_ok() {
            continue;
        }
        let p = setup.mesh.nodes[i];
        let x = Vector3::new(p[0] + u[3 * i], p[1] + u[3 * i + 1], p[2] + u[3 * i + 2]);
        for (k, o) in run.eng.obstacles.iter().enumerate() {
            if !run.st.enabled[k] {
                continue;
            }
            if let Some(g) = o.gap(&x, &run.st.offsets[k]) {
                if g < -tol {
                    out.push(i);
                    break;
                }
            }
        }
    }
    out
}

fn principal_abs_max(e: &[f64; 6]) -> f64 {
    let m = nalgebra::Matrix3::new(
        e[0],
        0.5 * e[3],
        0.5 * e[5],
        0.5 * e[3],
        e[1],
        0.5 * e[4],
        0.5 * e[5],
        0.5 * e[4],
        e[2],
    );
    m.symmetric_eigenvalues().amax()
}

/// (largest element principal strain, fingertip-scale strain) of the displacement `u` with
/// the fingertips centred at `centres` (see [`StrainMeasure`]).
fn strains(mesh: &TetMesh, u: &[f64], centres: &[Vector3<f64>], r: f64) -> (f64, f64) {
    let Ok(eps) = softgrasp_fem::post::element_strains(mesh, u) else {
        return (f64::INFINITY, f64::INFINITY);
    };
    let element = eps.iter().map(principal_abs_max).fold(0.0, f64::max);
    let mut tip: f64 = 0.0;
    for c in centres {
        let mut acc = [0.0; 6];
        let mut vol = 0.0;
        for (e, t) in mesh.tets.iter().enumerate() {
            let mut x = Vector3::zeros();
            for &n in t {
                x += v3(mesh.nodes[n]) * 0.25;
            }
            if (x - c).norm() <= 2.0 * r {
                let v = mesh.tet_volume(e);
                vol += v;
                for k in 0..6 {
                    acc[k] += v * eps[e][k];
                }
            }
        }
        if vol > 0.0 {
            tip = tip.max(principal_abs_max(&acc.map(|a| a / vol)));
        }
    }
    (element, tip)
}

fn peak_von_mises(mesh: &TetMesh, material: &Material, u: &[f64]) -> f64 {
    let Ok(eps) = softgrasp_fem::post::element_strains(mesh, u) else {
        return 0.0;
    };
    softgrasp_fem::post::stresses_from_strains(material, &eps)
        .iter()
        .map(softgrasp_fem::post::von_mises)
        .fold(0.0, f64::max)
}

fn snapshot(run: &Run<3>, setup: &PickupSetup, label: &str, depth: f64, u: Vec<f64>) -> Snapshot {
    let n = setup.mesh.nodes.len();
    let mut mode = vec![0.0; n];
    let mut force = vec![[0.0; 3]; n];
    for (a, c) in run.st.contacts.iter().enumerate() {
        let node = run.eng.body.nodes[a];
        mode[node] = match c.mode {
            Mode::Free => 0.0,
            Mode::Stick { .. } => 1.0,
            Mode::Slip { .. } => 2.0,
        };
        force[node] = [c.force[0], c.force[1], c.force[2]];
    }
    let centre = |k: usize| {
        let Shape::Sphere { center, .. } = run.eng.obstacles[k].shape else {
            unreachable!("fingers are spheres")
        };
        let c = center + run.st.offsets[k];
        [c[0], c[1], c[2]]
    };
    Snapshot {
        label: label.into(),
        depth,
        displacement: u,
        mode,
        force,
        finger_centers: [centre(0), centre(1)],
    }
}

fn finger_work(run: &Run<3>) -> f64 {
    run.st.energy.obstacle_work[0] + run.st.energy.obstacle_work[1]
}

fn attempt(
    setup: &PickupSetup,
    settings: &PickupSettings,
    progress: &mut dyn FnMut(&Progress) -> ControlFlow<()>,
) -> Result<Attempt, GraspError> {
    let base = setup.problem(settings);
    let mut result = PickupResult {
        success: false,
        reason: None,
        object: setup.name.clone(),
        mesh: [
            setup.mesh.nodes.len(),
            setup.mesh.tets.len(),
            setup.boundary_nodes.len(),
            setup.candidates.len(),
        ],
        material: setup.material,
        weight: setup.weight,
        mu: [setup.mu_finger, setup.mu_table],
        rest_facet: setup.rest.clone(),
        rigid: setup.rigid.clone(),
        squeeze_depth: None,
        contact_nodes: ContactNodes::default(),
        contact_nodes_lifted: None,
        finger_forces: [[0.0; 3]; 2],
        work: 0.0,
        work_lift: None,
        liftable_weight: vec![],
        steps: vec![],
        peak_von_mises: 0.0,
        strain_energy: 0.0,
        events: vec![],
        event_counts: [0; 4],
        invariants: Invariants::default(),
        lift_test_invariants: Invariants::default(),
        held_residual: None,
        margins: None,
        axis: setup.axis,
        directions: setup.directions,
        radius: settings.radius,
        reruns: 0,
        homotopy_fallbacks: 0,
        increments: 0,
        time_s: 0.0,
        snapshots: vec![],
        problem: None,
    };
    if !setup.rigid.force_closure {
        result.reason = Some(FailReason::NoForceClosure);
        return Ok(Attempt::Done(Box::new(result)));
    }
    let eng = base.engine()?;
    let mut run = Run::new(eng, setup.roles())?;
    let mut stage_of_event: Vec<String> = Vec::new();
    let label_events = |run: &Run<3>, labels: &mut Vec<String>, stage: &str| {
        while labels.len() < run.events.len() {
            labels.push(stage.to_string());
        }
    };
    // Step 2: settle with the fingers out of the problem.
    run.step(Step::SetEnabled {
        obstacle: 0,
        enabled: false,
    })?;
    run.step(Step::SetEnabled {
        obstacle: 1,
        enabled: false,
    })?;
    let r = drivers::settle(&mut run)?;
    label_events(&run, &mut stage_of_event, "settle");
    tell(
        progress,
        Progress {
            stage: "settle".into(),
            depth: 0.0,
            cap: setup.travel_cap,
            liftable: 0.0,
        },
    )?;
    let finish =
        |mut result: PickupResult, run: &Run<3>, labels: &[String], reason: Option<FailReason>| {
            // A run whose states break the SPEC §7 invariants (the stages' or the lift
            // tests') is a numerical failure whatever its stages reported: never a lift, a
            // slip or a limit.
            let broken = run
                .worst
                .within_spec()
                .err()
                .map(|e| ("the run", e))
                .or_else(|| {
                    result
                        .lift_test_invariants
                        .within_spec()
                        .err()
                        .map(|e| ("a lift test", e))
                });
            let reason = match (reason, broken) {
                (r @ Some(FailReason::SolverBreakdown { .. }), _) => r,
                (_, Some((what, e))) => Some(FailReason::SolverBreakdown {
                    stage: format!("invariant check of {what}: {e}"),
                    status: Status::CorrectorFailed {
                        param: run.st.param,
                    },
                }),
                (r, None) => r,
            };
            result.success = reason.is_none();
            result.reason = reason;
            result.events = run
                .events
                .iter()
                .zip(labels)
                .map(|(e, s)| StageEvent {
                    stage: s.clone(),
                    event: e.clone(),
                })
                .collect();
            for e in &run.events {
                result.event_counts[match e.kind {
                    EventKind::A => 0,
                    EventKind::B => 1,
                    EventKind::C => 2,
                    EventKind::D => 3,
                }] += 1;
            }
            result.invariants = run.worst;
            result.homotopy_fallbacks = run.homotopy_fallbacks;
            result.increments = run.increments;
            Box::new(result)
        };
    if !r.status.completed() {
        let reason = stage_failure("settle", r.status);
        result.problem = Some(run.problem(&base, run.script.clone()));
        return Ok(Attempt::Done(finish(
            result,
            &run,
            &stage_of_event,
            Some(reason),
        )));
    }
    let u = run.eng.full_displacement(&run.st);
    let missing = penetrating(setup, &run, &u);
    if !missing.is_empty() {
        return Ok(Attempt::Missing(missing));
    }
    // Step 3: place the fingers on the settled body.
    let n = setup.mesh.nodes.len();
    let deformed: Vec<(usize, Vector3<f64>)> = setup
        .boundary_nodes
        .iter()
        .map(|&i| {
            let p = setup.mesh.nodes[i];
            (
                i,
                Vector3::new(p[0] + u[3 * i], p[1] + u[3 * i + 1], p[2] + u[3 * i + 2]),
            )
        })
        .collect();
    let com_settled = {
        // lumped: ¼ of each tet's volume per vertex
        let mut w = vec![0.0; n];
        for (e, t) in setup.mesh.tets.iter().enumerate() {
            let v = setup.mesh.tet_volume(e);
            for &k in t {
                w[k] += 0.25 * v;
            }
        }
        let tot: f64 = w.iter().sum();
        let mut c = Vector3::zeros();
        for k in 0..n {
            let p = setup.mesh.nodes[k];
            c += Vector3::new(p[0] + u[3 * k], p[1] + u[3 * k + 1], p[2] + u[3 * k + 2])
                * (w[k] / tot);
        }
        c
    };
    let a = v3(setup.axis);
    let height = settings.height.unwrap_or(com_settled[2]);
    let g = Vector3::new(com_settled[0], com_settled[1], height);
    let r_f = settings.radius;
    let (Some((s0, _)), Some((s1, _))) = (
        first_touch(&deformed, g, a, r_f),
        first_touch(&deformed, g, -a, r_f),
    ) else {
        return Err(GraspError::input(format!(
            "no boundary node of the settled object lies within the fingertip radius {r_f:.4e} m of the grip axis at height {height:.4e} m"
        )));
    };
    let c0 = g - a * (s0 + setup.clearance);
    let c1 = g + a * (s1 + setup.clearance);
    for (k, c) in [(0usize, c0), (1usize, c1)] {
        let Shape::Sphere { center, .. } = setup.obstacles[k].shape else {
            unreachable!("fingers are spheres")
        };
        let off = c - center;
        run.step(Step::SetOffset {
            obstacle: k,
            offset: vec![off[0], off[1], off[2]],
        })?;
        run.step(Step::SetEnabled {
            obstacle: k,
            enabled: true,
        })?;
    }
    if settings.keep_states {
        result
            .snapshots
            .push(snapshot(&run, setup, "settled", 0.0, u));
    }
    // Step 4: squeeze with lift tests.
    let d = [v3(setup.directions[0]), v3(setup.directions[1])];
    let mut travel = 0.0;
    let mut k_step = 0usize;
    let mut lift_worst = Invariants::default();
    let reason = loop {
        k_step += 1;
        let h = settings.step.min(setup.travel_cap - travel);
        if h <= 1e-12 * settings.step {
            break Some(FailReason::DepthLimit {
                by: "travel".into(),
            });
        }
        let label = format!("squeeze {k_step}");
        let r = drivers::translate(&mut run, &[(0, d[0]), (1, d[1])], h)?;
        label_events(&run, &mut stage_of_event, &label);
        travel += h;
        if !r.status.completed() {
            result.problem = Some(run.problem(&base, run.script.clone()));
            break Some(stage_failure(&label, r.status));
        }
        let u = run.eng.full_displacement(&run.st);
        let missing = penetrating(setup, &run, &u);
        if !missing.is_empty() {
            return Ok(Attempt::Missing(missing));
        }
        let centres: Vec<Vector3<f64>> = (0..2)
            .map(|k| {
                let Shape::Sphere { center, .. } = run.eng.obstacles[k].shape else {
                    unreachable!("fingers are spheres")
                };
                center + run.st.offsets[k]
            })
            .collect();
        let (strain, tip_strain) = strains(&setup.mesh, &u, &centres, settings.radius);
        let limited = match settings.strain_measure {
            StrainMeasure::Fingertip => tip_strain,
            StrainMeasure::Element => strain,
        };
        let sets = run.contact_sets();
        let ff = [
            run.eng.obstacle_force(&run.st, 0),
            run.eng.obstacle_force(&run.st, 1),
        ];
        let mut rec = SqueezeStep {
            depth: travel,
            finger_forces: [
                [ff[0][0], ff[0][1], ff[0][2]],
                [ff[1][0], ff[1][1], ff[1][2]],
            ],
            // the force on the body points along each finger's approach (+a for finger 1)
            squeeze_forces: [ff[0].dot(&a), -ff[1].dot(&a)],
            contacts: [sets.finger_i.len(), sets.finger_j.len(), sets.table.len()],
            sliding: sets.sliding.len(),
            work: finger_work(&run),
            max_strain: strain,
            fingertip_strain: tip_strain,
            lift_test: None,
        };
        if settings.keep_states {
            result
                .snapshots
                .push(snapshot(&run, setup, &label, travel, u.clone()));
        }
        if limited > settings.max_strain {
            result.steps.push(rec);
            break Some(FailReason::DepthLimit {
                by: "strain".into(),
            });
        }
        let (test, script) = drivers::lift_test(&mut run, TABLE, settings.lift_test_factor)?;
        result.liftable_weight.push((travel, test.liftable_weight));
        let outcome = test.outcome.clone();
        let test_worst = test.invariants;
        rec.lift_test = Some(test);
        result.steps.push(rec);
        tell(
            progress,
            Progress {
                stage: label.clone(),
                depth: travel,
                cap: setup.travel_cap,
                liftable: result.liftable_weight.last().map(|x| x.1).unwrap_or(0.0),
            },
        )?;
        lift_worst = softgrasp_contact::engine::worst_of(lift_worst, test_worst);
        match outcome {
            LiftOutcome::Passed => break None,
            LiftOutcome::Breakdown { status } => {
                result.problem = Some(run.problem(&base, script));
                break Some(FailReason::SolverBreakdown {
                    stage: format!("lift test after {label}"),
                    status,
                });
            }
            _ => {}
        }
    };
    result.lift_test_invariants = lift_worst;
    // State at the pass (or at the end of the squeeze).
    let u = run.eng.full_displacement(&run.st);
    result.contact_nodes = run.contact_sets().into();
    let ff = [
        run.eng.obstacle_force(&run.st, 0),
        run.eng.obstacle_force(&run.st, 1),
    ];
    result.finger_forces = [
        [ff[0][0], ff[0][1], ff[0][2]],
        [ff[1][0], ff[1][1], ff[1][2]],
    ];
    result.work = finger_work(&run);
    result.peak_von_mises = peak_von_mises(&setup.mesh, &setup.material, &u);
    result.strain_energy = run.eng.strain_energy(&run.st);
    if reason.is_some() {
        if result.problem.is_none() {
            result.problem = Some(run.problem(&base, run.script.clone()));
        }
        return Ok(Attempt::Done(finish(result, &run, &stage_of_event, reason)));
    }
    result.squeeze_depth = Some(travel);
    // Step 5: lift.
    let w0 = finger_work(&run);
    let (r, ok) = drivers::lift(&mut run, Vector3::new(0.0, 0.0, 1.0), settings.lift_height)?;
    label_events(&run, &mut stage_of_event, "lift");
    tell(
        progress,
        Progress {
            stage: "lift".into(),
            depth: travel,
            cap: setup.travel_cap,
            liftable: setup.weight,
        },
    )?;
    let u = run.eng.full_displacement(&run.st);
    let missing = penetrating(setup, &run, &u);
    if !missing.is_empty() {
        return Ok(Attempt::Missing(missing));
    }
    result.work_lift = Some(finger_work(&run) - w0);
    result.contact_nodes_lifted = Some(run.contact_sets().into());
    if settings.keep_states {
        result
            .snapshots
            .push(snapshot(&run, setup, "lifted", travel, u));
    }
    result.problem = Some(run.problem(&base, run.script.clone()));
    let reason = if ok {
        let w = drivers::total_load(&run.eng);
        let held = run.finger_force(&run.st);
        result.held_residual = Some((held + w).norm() / w.norm());
        if settings.margins {
            let (m, broken) = grasp_margins(&run, setup, settings)?;
            if let Some(script) = broken {
                result.problem = Some(run.problem(&base, script));
            }
            result.margins = Some(m);
            tell(
                progress,
                Progress {
                    stage: "margins".into(),
                    depth: travel,
                    cap: setup.travel_cap,
                    liftable: setup.weight,
                },
            )?;
        }
        None
    } else {
        match r.status {
            s @ (Status::Completed | Status::Stopped { .. } | Status::Unsupported { .. }) => {
                Some(FailReason::SlippedDuringLift {
                    status: s,
                    table_contacts: run.contact_sets().table.len(),
                })
            }
            s => Some(FailReason::SolverBreakdown {
                stage: "lift".into(),
                status: s,
            }),
        }
    };
    Ok(Attempt::Done(finish(result, &run, &stage_of_event, reason)))
}

/// The margin tests of [`GraspMargins`] on the held run; with the script of the first test
/// that broke down (for the dump).
fn grasp_margins(
    run: &Run<3>,
    setup: &PickupSetup,
    settings: &PickupSettings,
) -> Result<(GraspMargins, Option<Vec<Step<3>>>), GraspError> {
    let load = run.eng.body.load.clone();
    let x = run.eng.body.positions.clone();
    // Each node's share of the weight (the reference load is its lumped gravity).
    let w: Vec<f64> = load
        .chunks(3)
        .map(|f| (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt())
        .collect();
    let total: f64 = w.iter().sum();
    let mut c = Vector3::zeros();
    for (wi, p) in w.iter().zip(&x) {
        c += p * (*wi / total);
    }
    let a = v3(setup.axis);
    let perp = |p: &Vector3<f64>| {
        let r = p - c;
        r - a * r.dot(&a)
    };
    let inertia: f64 = w
        .iter()
        .zip(&x)
        .map(|(wi, p)| wi * perp(p).norm_squared())
        .sum();
    let r_g = (inertia / total).sqrt();
    let slip = settings.margin_slip.unwrap_or(0.05 * settings.radius);
    let mut tests: Vec<(&str, Vec<f64>, f64, bool)> = Vec::new();
    for (label, e) in [
        ("+x", Vector3::<f64>::x()),
        ("-x", -Vector3::x()),
        ("+y", Vector3::y()),
        ("-y", -Vector3::y()),
        ("+z", Vector3::z()),
        ("-z", -Vector3::z()),
    ] {
        let l: Vec<f64> = w
            .iter()
            .flat_map(|wi| [wi * e[0], wi * e[1], wi * e[2]])
            .collect();
        tests.push((label, l, settings.margin_cap, false));
    }
    for (label, sense) in [("+twist", 1.0), ("-twist", -1.0)] {
        // 1 N·m about the axis per unit β: f_i = w_i (a × r_i) / Σ w_j |r_j⊥|².
        let l: Vec<f64> = w
            .iter()
            .zip(&x)
            .flat_map(|(wi, p)| {
                let f = a.cross(&(p - c)) * (sense * wi / inertia);
                [f[0], f[1], f[2]]
            })
            .collect();
        tests.push((label, l, settings.margin_cap * total * r_g, true));
    }
    // The tests are independent copies of the held state: run them in parallel (results in
    // test order, so they do not depend on the thread count).
    let run_ref = run;
    let done: Vec<Result<(drivers::MarginTest, Vec<Step<3>>), GraspError>> = tests
        .into_par_iter()
        .map(|(label, load, cap, twist)| {
            let motion = twist.then_some(slip);
            let (mut t, script) =
                drivers::margin_test(run_ref, TABLE, label, load, cap, slip, motion)?;
            if t.invariants.within_spec().is_err() {
                // States outside the SPEC §7 invariants are a numerical failure, not a margin.
                t.outcome = drivers::LiftOutcome::Breakdown {
                    status: Status::CorrectorFailed {
                        param: t.margin.unwrap_or(0.0),
                    },
                };
                t.margin = None;
            }
            Ok((t, script))
        })
        .collect();
    let mut broken = None;
    let mut force = Vec::new();
    let mut torque = Vec::new();
    for r in done {
        let (t, script) = r?;
        if matches!(t.outcome, drivers::LiftOutcome::Breakdown { .. }) && broken.is_none() {
            broken = Some(script);
        }
        if t.load.ends_with("twist") {
            torque.push(t);
        } else {
            force.push(t);
        }
    }
    Ok((
        GraspMargins {
            force,
            torque,
            gyration_radius: r_g,
        },
        broken,
    ))
}

fn stage_failure(stage: &str, status: Status) -> FailReason {
    match status {
        Status::Unsupported { would, motion, .. } => FailReason::Unsupported {
            stage: stage.into(),
            would,
            motion,
        },
        s => FailReason::SolverBreakdown {
            stage: stage.into(),
            status: s,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scenario_keys_are_checked() {
        let e = PickupSettings::from_toml("radius = 0.01\nfinger_radius = 2").unwrap_err();
        assert!(e.to_string().contains("finger_radius"), "{e}");
        let e = PickupSettings::from_toml("radius = \"big\"").unwrap_err();
        assert!(e.to_string().contains("radius"), "{e}");
        let s = PickupSettings::from_toml("radius = -0.01").unwrap();
        assert!(s.validate().unwrap_err().to_string().contains("radius"));
        let s =
            PickupSettings::from_toml("[body]\nobject = \"orange\"\n[engine]\nmax_slip_turn = 0.1")
                .unwrap();
        assert_eq!(s.body.object.as_deref(), Some("orange"));
        assert_eq!(s.engine.max_slip_turn, 0.1);
    }
}
