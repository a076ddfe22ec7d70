//! The resting pose of a rigid object on a table (SPEC §9 step 0).
//!
//! A rigid convex body on a horizontal plane rests on a face of its convex hull; it is in
//! equilibrium there iff the vertical projection of its centre of mass falls inside that face
//! (the support polygon). Such a face is a *stable resting facet*. Its **stability margin** is
//! the height the centre of mass must rise to tip the body over the nearest edge of the face:
//! `min over edges (distance from the centre of mass to the edge line) − (its height above the
//! face)` (m; multiplied by the weight it is the work needed to tip it). Facets are ranked by
//! that margin, largest first.
//!
//! Coplanar hull triangles (a flat base) are merged into one face whose support polygon is
//! their union; its *contact triangle* is the hull triangle that contains the projection of
//! the centre of mass — Algorithm 2's initial table contact triangle.
//!
//! The hull is computed exactly (big-integer predicates, crate `chull`) on the boundary nodes.
use crate::GraspError;
use serde::{Deserialize, Serialize};
use softgrasp_mesh::TetMesh;
use std::collections::HashMap;

/// A stable resting facet of a body (in the frame of the mesh it was computed on).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RestFacet {
    /// Rank by stability margin (0 = most stable).
    pub rank: usize,
    /// The contact triangle: three mesh nodes whose triangle contains the projection of the
    /// centre of mass.
    pub triangle: [usize; 3],
    /// Every boundary node on the face's plane, sorted.
    pub face_nodes: Vec<usize>,
    /// Outward unit normal of the face (the direction that points down when resting on it).
    pub normal: [f64; 3],
    /// Stability margin: rise of the centre of mass needed to tip over the nearest edge, m.
    pub margin: f64,
    /// In-plane distance from the projected centre of mass to the nearest face edge, m.
    pub edge_distance: f64,
    /// Height of the centre of mass above the face, m.
    pub com_height: f64,
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// Hull triangles of `points` (indices into `points`), outward by the right-hand rule.
fn hull_triangles(points: &[[f64; 3]]) -> Result<Vec<[usize; 3]>, GraspError> {
    let pts: Vec<Vec<f64>> = points.iter().map(|p| p.to_vec()).collect();
    let hull = chull::ConvexHullWrapper::try_new(&pts, None)
        .map_err(|e| GraspError::input(format!("convex hull of the boundary nodes: {e}")))?;
    let (verts, idx) = hull.vertices_indices();
    // Map hull vertices back to the input points: exact up to the integer conversion, so
    // look up the nearest point in a fine grid (bins of 1e-9 of the body size).
    let (mut lo, mut hi) = (points[0], points[0]);
    for p in points {
        for d in 0..3 {
            lo[d] = lo[d].min(p[d]);
            hi[d] = hi[d].max(p[d]);
        }
    }
    let size = norm(sub(hi, lo)).max(1e-300);
    let q = 1e-9 * size;
    let key = |p: &[f64]| -> [i64; 3] {
        [
            ((p[0] - lo[0]) / q).round() as i64,
            ((p[1] - lo[1]) / q).round() as i64,
            ((p[2] - lo[2]) / q).round() as i64,
        ]
    };
    let mut grid: HashMap<[i64; 3], usize> = HashMap::new();
    for (i, p) in points.iter().enumerate() {
        grid.entry(key(p)).or_insert(i);
    }
    let find = |v: &[f64]| -> Option<usize> {
        let k = key(v);
        let mut best: Option<(f64, usize)> = None;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(&i) = grid.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) {
                        let d = norm(sub(points[i], [v[0], v[1], v[2]]));
                        if best.map_or(true, |b| d < b.0) {
                            best = Some((d, i));
                        }
                    }
                }
            }
        }
        best.map(|b| b.1)
    };
    let map: Vec<usize> = verts
        .iter()
        .map(|v| {
            find(v).ok_or_else(|| {
                GraspError::input("convex hull: a hull vertex matches no boundary node")
            })
        })
        .collect::<Result<_, _>>()?;
    let c = {
        let mut c = [0.0; 3];
        for &i in &map {
            for d in 0..3 {
                c[d] += points[i][d] / map.len() as f64;
            }
        }
        c
    };
    let mut tris = Vec::with_capacity(idx.len() / 3);
    for t in idx.chunks_exact(3) {
        let mut f = [map[t[0]], map[t[1]], map[t[2]]];
        let n = cross(
            sub(points[f[1]], points[f[0]]),
            sub(points[f[2]], points[f[0]]),
        );
        if dot(n, sub(points[f[0]], c)) < 0.0 {
            f.swap(1, 2);
        }
        tris.push(f);
    }
    Ok(tris)
}

/// The stable resting facets of a rigid body with centre of mass `com`, most stable first.
/// Only the boundary nodes of `mesh` can be on the hull, so only they are passed to it.
pub fn stable_facets(mesh: &TetMesh, com: [f64; 3]) -> Result<Vec<RestFacet>, GraspError> {
    let bnd = softgrasp_mesh::boundary::boundary(mesh);
    if bnd.nodes.len() < 4 {
        return Err(GraspError::input(
            "the body has fewer than 4 boundary nodes",
        ));
    }
    let pts: Vec<[f64; 3]> = bnd.nodes.iter().map(|&i| mesh.nodes[i]).collect();
    let (lo, hi) = mesh
        .bounding_box()
        .ok_or_else(|| GraspError::input("empty mesh"))?;
    let size = norm(sub(hi, lo));
    let tol = 1e-9 * size;
    let tris = hull_triangles(&pts)?;
    // Plane of each hull triangle; group coplanar ones (same normal and offset).
    let planes: Vec<([f64; 3], f64)> = tris
        .iter()
        .map(|f| {
            let n = cross(sub(pts[f[1]], pts[f[0]]), sub(pts[f[2]], pts[f[0]]));
            let l = norm(n).max(1e-300);
            let n = [n[0] / l, n[1] / l, n[2] / l];
            (n, dot(n, pts[f[0]]))
        })
        .collect();
    let mut group = vec![usize::MAX; tris.len()];
    let mut reps: Vec<usize> = Vec::new();
    for t in 0..tris.len() {
        let (n, d) = planes[t];
        // Coplanar: the triangle's vertices lie on the representative's plane.
        let g = reps.iter().position(|&r| {
            let (nr, dr) = planes[r];
            dot(n, nr) > 1.0 - 1e-9
                && tris[t].iter().all(|&v| (dot(nr, pts[v]) - dr).abs() <= tol)
                && (d - dr).abs() <= tol
        });
        group[t] = match g {
            Some(g) => g,
            None => {
                reps.push(t);
                reps.len() - 1
            }
        };
    }
    let mut out = Vec::new();
    for (g, &r) in reps.iter().enumerate() {
        let (n_rep, _) = planes[r];
        let members: Vec<usize> = (0..tris.len()).filter(|&t| group[t] == g).collect();
        // Boundary edges of the face: directed edges whose reverse is not in the face.
        let mut edges: HashMap<(usize, usize), usize> = HashMap::new();
        for &t in &members {
            let f = tris[t];
            for k in 0..3 {
                *edges.entry((f[k], f[(k + 1) % 3])).or_insert(0) += 1;
            }
        }
        let mut rim: Vec<(usize, usize)> = edges
            .keys()
            .filter(|(a, b)| !edges.contains_key(&(*b, *a)))
            .copied()
            .collect();
        // The face's plane from its rim alone (Newell's formula, edges in a fixed order): it
        // does not depend on how the hull triangulated the face or in which order it built it,
        // so the same body gives the same facet to the last bit.
        rim.sort_unstable_by_key(|&(a, b)| (bnd.nodes[a], bnd.nodes[b]));
        let mut nn = [0.0; 3];
        for &(a, b) in &rim {
            let c = cross(pts[a], pts[b]);
            for k in 0..3 {
                nn[k] += c[k];
            }
        }
        let l = norm(nn);
        let n = if l > 0.0 && dot(nn, n_rep) > 0.0 {
            [nn[0] / l, nn[1] / l, nn[2] / l]
        } else {
            n_rep
        };
        let d = rim
            .iter()
            .map(|&(a, _)| dot(n, pts[a]))
            .fold(f64::NEG_INFINITY, f64::max);
        let h = d - dot(n, com); // height of the centre of mass above the face
        let q = [com[0] + h * n[0], com[1] + h * n[1], com[2] + h * n[2]];
        // Signed in-plane distance of q to each rim edge (positive inside).
        let mut edge_distance = f64::INFINITY;
        let mut tip = f64::INFINITY;
        for &(a, b) in &rim {
            let e = sub(pts[b], pts[a]);
            let l = norm(e);
            if l == 0.0 {
                continue;
            }
            let s = dot(cross(e, sub(q, pts[a])), n) / l;
            edge_distance = edge_distance.min(s);
            // distance from the centre of mass to the edge line
            let dc = norm(cross(e, sub(com, pts[a]))) / l;
            tip = tip.min(dc - h);
        }
        if !(edge_distance > tol) {
            continue;
        }
        // The contact triangle: among the face's corners (the rim's vertices, which do not
        // depend on how the hull triangulated a flat face), the triangle with the largest
        // smallest barycentric coordinate of q; ties to the smallest node ids.
        let mut corners: Vec<usize> = rim.iter().flat_map(|&(a, b)| [a, b]).collect();
        corners.sort_unstable_by_key(|&v| bnd.nodes[v]);
        corners.dedup();
        let bary_min = |f: [usize; 3]| -> f64 {
            let area = dot(
                cross(sub(pts[f[1]], pts[f[0]]), sub(pts[f[2]], pts[f[0]])),
                n,
            );
            if area.abs() <= tol * tol {
                return f64::NEG_INFINITY;
            }
            let mut bmin = f64::INFINITY;
            for k in 0..3 {
                let (a, b) = (pts[f[(k + 1) % 3]], pts[f[(k + 2) % 3]]);
                bmin = bmin.min(dot(cross(sub(b, a), sub(q, a)), n) / area);
            }
            bmin
        };
        let mut best = (f64::NEG_INFINITY, [corners[0], corners[0], corners[0]]);
        for i in 0..corners.len() {
            for j in i + 1..corners.len() {
                for k in j + 1..corners.len() {
                    let f = [corners[i], corners[j], corners[k]];
                    let b = bary_min(f);
                    if b > best.0 {
                        best = (b, f);
                    }
                }
            }
        }
        // orient it outward (right-hand rule along n)
        let mut f = best.1;
        if dot(
            cross(sub(pts[f[1]], pts[f[0]]), sub(pts[f[2]], pts[f[0]])),
            n,
        ) < 0.0
        {
            f.swap(1, 2);
        }
        // Every boundary node on the face's plane (the hull keeps only its corners).
        let face_nodes: Vec<usize> = (0..pts.len())
            .filter(|&v| (dot(n, pts[v]) - d).abs() <= tol)
            .map(|v| bnd.nodes[v])
            .collect();
        out.push(RestFacet {
            rank: 0,
            triangle: [bnd.nodes[f[0]], bnd.nodes[f[1]], bnd.nodes[f[2]]],
            face_nodes,
            normal: n,
            margin: tip,
            edge_distance,
            com_height: h,
        });
    }
    if out.is_empty() {
        return Err(GraspError::input(
            "no stable resting facet: the centre of mass projects outside every hull face",
        ));
    }
    // Most stable first; exact ties (symmetric facets) by their node ids, so the choice does
    // not depend on the order in which the hull was built.
    // Margins within 1e-9 of the body size are ties (mirror-image facets of a symmetric body
    // differ by round-off only), so the choice is not decided by the last bits.
    let bin = |m: f64| (m / tol).round() as i64;
    out.sort_by(|a, b| {
        bin(b.margin)
            .cmp(&bin(a.margin))
            .then(a.face_nodes.cmp(&b.face_nodes))
    });
    for (k, f) in out.iter_mut().enumerate() {
        f.rank = k;
    }
    Ok(out)
}

/// A rotation (row-major 3×3) taking unit vector `n` to −z (the smallest such rotation).
pub fn rotation_to_down(n: [f64; 3]) -> [[f64; 3]; 3] {
    let down = [0.0, 0.0, -1.0];
    let c = dot(n, down);
    let v = cross(n, down);
    let s2 = dot(v, v);
    if s2 < 1e-30 {
        if c > 0.0 {
            return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        }
        // n = +z: half turn about x
        return [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]];
    }
    // Rodrigues: R = I + [v]× + [v]×² (1 − c)/s²
    let k = (1.0 - c) / s2;
    let vx = [[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]];
    let mut r = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            let mut vx2 = 0.0;
            for l in 0..3 {
                vx2 += vx[i][l] * vx[l][j];
            }
            r[i][j] = if i == j { 1.0 } else { 0.0 } + vx[i][j] + k * vx2;
        }
    }
    r
}

/// Applies `x ↦ R (x − com) + com` to every node, then shifts the mesh vertically so that the
/// lowest node is at z = 0; nodes within 1e-9 of the body size of the table are put on it
/// exactly (the rotated face is flat only to round-off).
pub fn rotate_onto_table(mesh: &mut TetMesh, r: &[[f64; 3]; 3], com: [f64; 3]) {
    for p in &mut mesh.nodes {
        let x = sub(*p, com);
        let mut y = [0.0; 3];
        for i in 0..3 {
            y[i] = com[i] + r[i][0] * x[0] + r[i][1] * x[1] + r[i][2] * x[2];
        }
        *p = y;
    }
    drop_to_table(mesh);
}

/// Shifts the mesh vertically so its lowest node is at z = 0 and snaps nodes within 1e-9 of
/// the body size onto the table.
pub fn drop_to_table(mesh: &mut TetMesh) {
    let Some((lo, hi)) = mesh.bounding_box() else {
        return;
    };
    let tol = 1e-9 * norm(sub(hi, lo));
    for p in &mut mesh.nodes {
        p[2] -= lo[2];
        if p[2] <= tol {
            p[2] = 0.0;
        }
    }
}

/// Whether the body already rests on a facet: at least three non-collinear nodes on its
/// lowest plane whose support polygon contains the projection of the centre of mass (the
/// facet whose normal is −z).
pub fn resting_facet_index(facets: &[RestFacet]) -> Option<usize> {
    facets.iter().position(|f| {
        f.normal[2] < -1.0 + 1e-12 && f.normal[0].abs() < 1e-6 && f.normal[1].abs() < 1e-6
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_rests_on_its_largest_face_and_the_rotation_is_proper() {
        // 4 × 2 × 1 box: resting on the 4 × 2 face tips at the smallest rise.
        let m =
            softgrasp_mesh::generate::tensor_box(&[0.0, 2.0, 4.0], &[0.0, 1.0, 2.0], &[0.0, 1.0]);
        let c = crate::body::center_of_mass(&m);
        let f = stable_facets(&m, c).unwrap();
        assert_eq!(f.len(), 6, "every face of a box is stable");
        // Largest face (normal ±z): COM 0.5 high, nearest edge 1 away in plane: rise √1.25 − 0.5.
        assert!(f[0].normal[2].abs() > 1.0 - 1e-12, "{:?}", f[0]);
        assert!((f[0].margin - (1.25f64.sqrt() - 0.5)).abs() < 1e-12);
        assert!((f[0].com_height - 0.5).abs() < 1e-12);
        // Smallest face (2 × 1, normal ±x): COM 2 high, nearest edge 0.5: rise √4.25 − 2.
        assert!((f[5].margin - (4.25f64.sqrt() - 2.0)).abs() < 1e-12);
        assert_eq!(f[0].face_nodes.len(), 9, "{:?}", f[0].face_nodes);
        let r = rotation_to_down([1.0, 0.0, 0.0]);
        let det = r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1])
            - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
            + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]);
        assert!((det - 1.0).abs() < 1e-14);
        assert!((r[2][0] + 1.0).abs() < 1e-14, "x goes to −z");
        assert!(
            resting_facet_index(&f).is_some(),
            "the box already rests on z = 0"
        );
    }
}
