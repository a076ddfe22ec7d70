//! Structured tetrahedral blocks graded toward a corner or a plane: the reference geometry of
//! the indentation tests and benchmarks (a large block refined near the contact).
use nalgebra::Vector3;
use softgrasp_fem::Material;
use softgrasp_mesh::TetMesh;

use crate::{ContactError, ElasticBody};

/// Node coordinates `0 = x₀ < x₁ < …`: `n_uniform` cells of size `h0`, then cells growing by
/// `ratio` until `total` (the last cell is stretched to end exactly at `total`).
pub fn graded(h0: f64, n_uniform: usize, ratio: f64, total: f64) -> Vec<f64> {
    let mut xs = vec![0.0];
    let mut x = 0.0;
    for _ in 0..n_uniform {
        x += h0;
        xs.push(x);
    }
    let mut h = h0;
    let ratio = ratio.max(1.0);
    while x < total - 1e-12 * total.abs().max(1.0) {
        h *= ratio;
        if x + h * 1.5 > total {
            x = total;
        } else {
            x += h;
        }
        xs.push(x);
    }
    xs
}

/// [`graded`] mirrored about 0: `−total … 0 … total`, finest at 0.
pub fn graded_sym(h0: f64, n_uniform: usize, ratio: f64, total: f64) -> Vec<f64> {
    let g = graded(h0, n_uniform, ratio, total);
    let mut out: Vec<f64> = g.iter().rev().map(|x| -x).collect();
    out.extend(g.iter().skip(1));
    out
}

/// Tensor-product box with nodes at `xs × ys × zs` (each strictly increasing), every
/// hexahedron split into 6 tetrahedra around its main diagonal (Freudenthal–Kuhn: conforming
/// across cells), all positively oriented.
pub fn box_tets(xs: &[f64], ys: &[f64], zs: &[f64]) -> TetMesh {
    softgrasp_mesh::generate::tensor_box(xs, ys, zs)
}

/// A 4 × 4 × 2 cm box of 1 cm cells standing on four feet: its base is raised by 1 mm except
/// at the four corners, so that on a table it rests on four nodes (the raised ones stay clear).
/// The test block of the incline, settling and increment checks.
pub fn feet_block() -> TetMesh {
    let xs: Vec<f64> = (0..=4).map(|i| 0.01 * i as f64).collect();
    let zs: Vec<f64> = (0..=2).map(|i| 0.01 * i as f64).collect();
    let mut mesh = box_tets(&xs, &xs, &zs);
    for p in mesh.nodes.iter_mut() {
        let corner = (p[0] == 0.0 || p[0] == 0.04) && (p[1] == 0.0 || p[1] == 0.04);
        if p[2] == 0.0 && !corner {
            p[2] = 0.001;
        }
    }
    mesh
}

/// An elastic body on a tet mesh under gravity `g` (m/s²): the dofs of axis `d` of node `x`
/// are fixed where `fix_axis(x)[d]`, and the nodes where `candidate(x)` are the contact
/// candidates. The assembly's error (a degenerate tet) is returned.
pub fn body_from_mesh(
    mesh: &TetMesh,
    mat: &Material,
    g: [f64; 3],
    fix_axis: impl Fn(&[f64; 3]) -> [bool; 3],
    candidate: impl Fn(&[f64; 3]) -> bool,
) -> Result<ElasticBody<3>, ContactError> {
    let k = softgrasp_fem::assembly::assemble_stiffness(mesh, mat)?;
    let load = softgrasp_fem::gravity::lumped_gravity(mesh, mat.density, g);
    let mut fixed = Vec::new();
    let mut cand = Vec::new();
    for (i, x) in mesh.nodes.iter().enumerate() {
        for (d, f) in fix_axis(x).into_iter().enumerate() {
            if f {
                fixed.push(3 * i + d);
            }
        }
        if candidate(x) {
            cand.push(i);
        }
    }
    Ok(ElasticBody {
        stiffness: k,
        positions: mesh
            .nodes
            .iter()
            .map(|p| Vector3::new(p[0], p[1], p[2]))
            .collect(),
        fixed_dofs: fixed,
        load,
        candidates: cand,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn graded_box_fills_its_volume() {
        let xs = graded(0.1, 3, 1.5, 2.0);
        assert_eq!(*xs.last().unwrap(), 2.0);
        assert!(xs.windows(2).all(|w| w[1] > w[0]));
        let m = box_tets(&xs, &graded_sym(0.1, 2, 1.3, 1.0), &[0.0, 0.5, 1.0]);
        assert!((m.volume() - 2.0 * 2.0 * 1.0).abs() < 1e-12);
        assert!((0..m.tets.len()).all(|e| m.tet_volume(e) > 0.0));
    }
}
