//! Studies of SPEC §9 built on the pickup: (a) Table 2.1 rerun, (b) Table 2.2 / Fig. 2.6 —
//! finger work against Young's modulus, (c) soft against rigid, and the convergence of the
//! required squeeze under mesh refinement. Each case is an independent pickup; cases run in
//! parallel (rayon) and come back in input order, so the rows are deterministic.
use crate::pickup::{self, PickupResult, PickupSettings, PickupSetup};
use crate::GraspError;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// One pickup summarized for a study table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Object name.
    pub object: String,
    /// What was varied (its value), e.g. E in Pa or the edge length in m.
    pub parameter: f64,
    /// Nodes, tets of the mesh.
    pub nodes: usize,
    /// Tetrahedra.
    pub tets: usize,
    /// Resting facet rank and its contact triangle.
    pub rest_facet: [usize; 4],
    /// Lifted and held.
    pub success: bool,
    /// The failure reason's name (`depth_limit`, …), if any.
    pub reason: Option<String>,
    /// Squeeze depth at the pass, m.
    pub squeeze_depth: Option<f64>,
    /// Contact nodes at the pass (or the end): finger 1, finger 2, table.
    pub contact_nodes: [usize; 3],
    /// Mean squeeze force of the two fingers at the pass (or the end), N.
    pub squeeze_force: f64,
    /// Finger work up to the pass (or the end), J.
    pub work: f64,
    /// The rigid object's least squeeze force between the first finger contacts, N.
    pub rigid_squeeze_force: Option<f64>,
    /// Weight, N.
    pub weight: f64,
    /// Whether the rigid check found force closure.
    pub force_closure: bool,
    /// Per squeeze step: (depth m, mean squeeze force N, liftable weight N, test passed).
    pub curve: Vec<(f64, f64, f64, bool)>,
    /// Wall-clock time of the pickup, s (not deterministic).
    pub time_s: f64,
}

fn row(parameter: f64, r: &PickupResult) -> Row {
    let last = r.steps.last();
    Row {
        object: r.object.clone(),
        parameter,
        nodes: r.mesh[0],
        tets: r.mesh[1],
        rest_facet: [
            r.rest_facet.facet.rank,
            r.rest_facet.facet.triangle[0],
            r.rest_facet.facet.triangle[1],
            r.rest_facet.facet.triangle[2],
        ],
        success: r.success,
        reason: r.reason.as_ref().map(|x| x.name().to_string()),
        squeeze_depth: r.squeeze_depth,
        contact_nodes: [
            r.contact_nodes.finger1.len(),
            r.contact_nodes.finger2.len(),
            r.contact_nodes.table.len(),
        ],
        squeeze_force: last
            .map(|s| 0.5 * (s.squeeze_forces[0] + s.squeeze_forces[1]))
            .unwrap_or(0.0),
        work: r.work,
        rigid_squeeze_force: r.rigid.least_squeeze_force,
        weight: r.weight,
        force_closure: r.rigid.force_closure,
        curve: r
            .steps
            .iter()
            .map(|s| {
                let t = s.lift_test.as_ref();
                (
                    s.depth,
                    0.5 * (s.squeeze_forces[0] + s.squeeze_forces[1]),
                    t.map(|t| t.liftable_weight).unwrap_or(0.0),
                    t.is_some_and(|t| t.passed()),
                )
            })
            .collect(),
        time_s: r.time_s,
    }
}

/// Runs the pickups of `cases` (parameter value, settings) in parallel, in order. The rows
/// report no grasp margins, so none are computed.
pub fn run_cases(cases: Vec<(f64, PickupSettings)>) -> Result<Vec<Row>, GraspError> {
    cases
        .into_par_iter()
        .map(|(p, mut s)| {
            s.margins = false;
            let setup = PickupSetup::new(&s)?;
            let r = pickup::run(&setup, &s, &mut |_| {})?;
            Ok(row(p, &r))
        })
        .collect()
}

/// (a) Table 2.1: the four presets with `base` settings (object replaced).
pub fn table_2_1(base: &PickupSettings) -> Result<Vec<Row>, GraspError> {
    let cases = crate::objects::NAMES
        .iter()
        .map(|n| {
            let mut s = base.clone();
            s.body = crate::BodySpec {
                object: Some(n.to_string()),
                ..base.body.clone()
            };
            s.body.mesh = None;
            (0.0, s)
        })
        .collect();
    run_cases(cases)
}

/// The Young's moduli of study (b): 1e3 … 6e4 Pa, 13 values (the thesis's five among them).
pub const YOUNG_VALUES: [f64; 13] = [
    1e3, 2e3, 4e3, 6e3, 9e3, 1.2e4, 1.6e4, 2e4, 3e4, 3.5e4, 4e4, 5e4, 6e4,
];

/// (b) Table 2.2 / Fig. 2.6: the football shape at about 332 surface nodes (edge 13.5 mm:
/// 318), ν = 0.3, ρ = 200 kg/m³, μ = 0.5, E from `values`.
pub fn young_vs_work(base: &PickupSettings, values: &[f64]) -> Result<Vec<Row>, GraspError> {
    let cases = values
        .iter()
        .map(|&e| {
            let mut s = base.clone();
            s.body = crate::BodySpec {
                object: Some("football".into()),
                edge: Some(base.body.edge.unwrap_or(0.0135)),
                young: Some(e),
                poisson: Some(0.3),
                density: Some(200.0),
                ..Default::default()
            };
            (e, s)
        })
        .collect();
    run_cases(cases)
}

/// Convergence under refinement: the preset `object` at each edge length of `edges`.
pub fn convergence(
    base: &PickupSettings,
    object: &str,
    edges: &[f64],
) -> Result<Vec<Row>, GraspError> {
    let cases = edges
        .iter()
        .map(|&h| {
            let mut s = base.clone();
            s.body = crate::BodySpec {
                object: Some(object.into()),
                edge: Some(h),
                ..base.body.clone()
            };
            s.body.mesh = None;
            (h, s)
        })
        .collect();
    run_cases(cases)
}
