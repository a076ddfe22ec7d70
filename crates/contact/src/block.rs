//! Structured tetrahedral blocks graded toward a corner or a plane: the reference geometry of
//! the indentation tests and benchmarks (a large block refined near the contact).
use softgrasp_mesh::TetMesh;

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
