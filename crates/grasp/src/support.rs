//! One default support for the commands that hold a body still (`static`, `rest-shape`), and
//! the check that a linear-elastic answer is still within linear elasticity.
//!
//! **Support.** A body standing on a table is held by a patch of its base, not by a few
//! nodes: [`base_patch`] fixes every node with `z ≤ z_min + BASE_FRACTION · height` (height =
//! the z extent). When that band holds fewer than three non-collinear nodes (a rounded bottom
//! meshed coarsely touches the table in one node, like the orange), the band is raised to the
//! next node height, lowest first, until the fixed nodes hold every rigid motion. The patch is
//! always exactly `{ i : z_i ≤ height }` for the returned `height`, so the predicate
//! `z<=HEIGHT` (printed with [`BaseSupport::predicate`], shortest round-trip digits) selects
//! the same nodes again.
//!
//! **Linearity.** Linear elasticity is a small-strain model: [`linearity`] reports the largest
//! principal strain (largest |eigenvalue| of the element strain tensor, compression counts)
//! and the largest displacement, and flags the answer as *beyond linear elasticity* when the
//! strain passes [`STRAIN_LIMIT`] or the displacement passes [`DISPLACEMENT_LIMIT`] times the
//! object's size (the largest side of its bounding box).
//!
//! Units: m.
use crate::GraspError;
use serde::Serialize;
use softgrasp_fem::solve::FixedDofs;
use softgrasp_mesh::TetMesh;

/// Height of the default base patch as a fraction of the object's z extent (default: 0.03).
pub const BASE_FRACTION: f64 = 0.03;

/// Largest principal strain a linear-elastic answer may reach before it is flagged (0.2).
pub const STRAIN_LIMIT: f64 = 0.2;

/// Largest displacement, as a fraction of the object's size, before an answer is flagged (0.1).
pub const DISPLACEMENT_LIMIT: f64 = 0.1;

/// The default support of a body on a table: the nodes of a patch of its base.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BaseSupport {
    /// Upper z of the patch (m): the fixed nodes are exactly those with `z ≤ height`.
    pub height: f64,
    /// `height − z_min` (m).
    pub band: f64,
    /// The fixed nodes, ascending (0-based).
    pub nodes: Vec<usize>,
    /// Whether the band had to be raised above `BASE_FRACTION · height` to hold every rigid
    /// motion (a rounded or coarsely meshed bottom).
    pub raised: bool,
}

impl BaseSupport {
    /// The node predicate that selects this patch again, e.g. `z<=-4.7e-2` (shortest digits
    /// that round-trip, so it reproduces `height` exactly).
    pub fn predicate(&self) -> String {
        format!("z<={:e}", self.height)
    }
}

/// The nodes with `z ≤ height`, ascending.
pub fn nodes_at_or_below(mesh: &TetMesh, height: f64) -> Vec<usize> {
    (0..mesh.nodes.len())
        .filter(|&i| mesh.nodes[i][2] <= height)
        .collect()
}

/// The default support of `mesh` (see the module doc). Errors: an empty mesh, or nodes that
/// hold no rigid motion even all together (all collinear).
pub fn base_patch(mesh: &TetMesh) -> Result<BaseSupport, GraspError> {
    let (lo, hi) = mesh
        .bounding_box()
        .ok_or_else(|| GraspError::input("the mesh has no nodes"))?;
    let target = lo[2] + BASE_FRACTION * (hi[2] - lo[2]);
    let mut heights: Vec<f64> = mesh.nodes.iter().map(|p| p[2]).collect();
    heights.sort_by(f64::total_cmp);
    heights.dedup();
    // first candidate height: the highest node height within the band
    let mut k = heights.partition_point(|&z| z <= target).max(1) - 1;
    let mut raised = false;
    loop {
        let height = if raised { heights[k] } else { target };
        let nodes = nodes_at_or_below(mesh, height);
        let mut fixed = FixedDofs::for_mesh(mesh);
        fixed.fix_nodes(&nodes)?;
        if fixed.free_rigid_motions().is_empty() {
            return Ok(BaseSupport {
                height,
                band: height - lo[2],
                nodes,
                raised,
            });
        }
        if k + 1 >= heights.len() {
            return Err(GraspError::input(format!(
                "no support: even all {} nodes together leave a rigid motion free",
                mesh.nodes.len()
            )));
        }
        k += 1;
        raised = true;
    }
}

/// Largest Euclidean length of `v` and its index (0 and index 0 when empty), computed scaled
/// (`hypot`), so that neither tiny (1e-199) nor huge components underflow or overflow.
pub fn max_norm(v: &[[f64; 3]]) -> (f64, usize) {
    let mut best = (0.0, 0);
    for (i, x) in v.iter().enumerate() {
        let n = x[0].hypot(x[1]).hypot(x[2]);
        // `!(n <= best)` keeps a NaN, so that it cannot hide behind a finite maximum
        if !(n <= best.0) {
            best = (n, i);
        }
    }
    best
}

/// Whether a linear-elastic answer stays within the small-strain model (see the module doc).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Linearity {
    /// Largest principal strain magnitude over the elements (dimensionless).
    pub max_principal_strain: f64,
    /// The element where it occurs (0-based).
    pub max_principal_strain_element: usize,
    /// Largest displacement magnitude (m).
    pub max_displacement: f64,
    /// The object's size: the largest side of its bounding box (m).
    pub size: f64,
    /// `max_principal_strain > STRAIN_LIMIT` or `max_displacement > DISPLACEMENT_LIMIT · size`.
    pub beyond_linear_elasticity: bool,
}

impl Linearity {
    /// The warning to print when the answer is beyond linear elasticity.
    pub fn warning(&self) -> Option<String> {
        self.beyond_linear_elasticity.then(|| {
            format!(
                "warning: beyond linear elasticity: largest principal strain {:.3e} (limit {STRAIN_LIMIT}) in tet {}, max |u| = {:.3e} m = {:.3e} × the object's size {:.3e} m (limit {DISPLACEMENT_LIMIT}); the linear model is not accurate here (stiffer material, or a lighter load)",
                self.max_principal_strain,
                self.max_principal_strain_element,
                self.max_displacement,
                self.max_displacement / self.size,
                self.size,
            )
        })
    }
}

/// The linearity check of the displacement `u` (m, one vector per node) on `mesh`.
pub fn linearity(mesh: &TetMesh, u: &[[f64; 3]]) -> Result<Linearity, GraspError> {
    let flat: Vec<f64> = u.iter().flatten().copied().collect();
    let strains = softgrasp_fem::post::element_strains(mesh, &flat)?;
    let (mut emax, mut elem) = (0.0, 0);
    for (e, s) in strains.iter().enumerate() {
        // Voigt with engineering shears: the tensor has γ/2 off the diagonal
        let t = nalgebra::Matrix3::new(
            s[0],
            0.5 * s[3],
            0.5 * s[5],
            0.5 * s[3],
            s[1],
            0.5 * s[4],
            0.5 * s[5],
            0.5 * s[4],
            s[2],
        );
        let m = t.symmetric_eigenvalues().amax();
        if !(m <= emax) {
            emax = m;
            elem = e;
        }
    }
    let (umax, _) = max_norm(u);
    let size = match mesh.bounding_box() {
        Some((lo, hi)) => (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max),
        None => 0.0,
    };
    Ok(Linearity {
        max_principal_strain: emax,
        max_principal_strain_element: elem,
        max_displacement: umax,
        size,
        beyond_linear_elasticity: emax > STRAIN_LIMIT || umax > DISPLACEMENT_LIMIT * size,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use softgrasp_mesh::generate::{tensor_box, uniform_ticks};

    #[test]
    fn a_flat_base_is_fixed_whole_and_the_predicate_reselects_it() {
        let m = tensor_box(
            &uniform_ticks(0.0, 0.1, 4),
            &uniform_ticks(0.0, 0.1, 4),
            &uniform_ticks(0.0, 0.2, 8),
        );
        let s = base_patch(&m).unwrap();
        assert_eq!(s.nodes.len(), 25, "the 5 × 5 base nodes");
        assert!(!s.raised);
        let h: f64 = s.predicate()["z<=".len()..].parse().unwrap();
        assert_eq!(h, s.height);
        assert_eq!(nodes_at_or_below(&m, h), s.nodes);
    }

    #[test]
    fn max_norm_does_not_underflow() {
        let (n, i) = max_norm(&[[0.0; 3], [3e-200, 4e-200, 0.0]]);
        assert_eq!(i, 1);
        assert!((n / 5e-200 - 1.0).abs() < 1e-15, "{n}");
    }
}
