//! Local refinement of a tet mesh by conforming longest-edge bisection (Rivara 1991; the
//! closure of Arnold, Mukherjee & Pouly 2000 in its simplest form).
//!
//! One level: every edge of the marked tets is marked; the marks are closed so that every tet
//! with a marked edge also has its longest edge marked (ties broken by node ids), which makes
//! each tet's first cut a longest-edge bisection and keeps the quality bounded; then every tet
//! is bisected at the midpoints of its marked edges, longest first in one global order. A face
//! shared by two tets is cut by the same edges in the same order from both sides, so the result
//! is conforming. Midpoints of boundary edges lie on the boundary facet: the geometry (volume,
//! surface) is exactly the input's, only finer.
//!
//! Written here because no maintained Rust crate refines an existing tet mesh locally.
use crate::TetMesh;
use std::collections::HashMap;

fn edge_key(a: usize, b: usize) -> (usize, usize) {
    if a < b {
        (a, b)
    } else {
        (b, a)
    }
}

const EDGES: [(usize, usize); 6] = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)];

/// Refines the tets for which `mark(centroid, touches_boundary)` holds, `levels` times (the
/// predicate is evaluated again on the refined mesh at each level; `touches_boundary`: the tet
/// has a boundary node). Returns the refined mesh; node ids of the input are kept (new nodes
/// are appended).
pub fn refine_where(
    mesh: &TetMesh,
    levels: usize,
    mark: impl Fn([f64; 3], bool) -> bool,
) -> TetMesh {
    let mut m = mesh.clone();
    for _ in 0..levels {
        let mut on_bnd = vec![false; m.nodes.len()];
        for &n in &crate::boundary::boundary(&m).nodes {
            on_bnd[n] = true;
        }
        let marked: Vec<usize> = (0..m.tets.len())
            .filter(|&e| {
                let t = m.tets[e];
                let mut c = [0.0; 3];
                for &n in &t {
                    for (cd, x) in c.iter_mut().zip(m.nodes[n]) {
                        *cd += 0.25 * x;
                    }
                }
                mark(c, t.iter().any(|&n| on_bnd[n]))
            })
            .collect();
        if marked.is_empty() {
            break;
        }
        m = refine_once(&m, &marked);
    }
    m
}

/// One level of conforming bisection of the tets `marked` (indices into `mesh.tets`).
pub fn refine_once(mesh: &TetMesh, marked: &[usize]) -> TetMesh {
    let len2 = |(a, b): (usize, usize)| -> f64 {
        let (p, q) = (mesh.nodes[a], mesh.nodes[b]);
        (0..3).map(|d| (p[d] - q[d]).powi(2)).sum()
    };
    // Global order: longer first, then by node ids (deterministic).
    let before = |x: (usize, usize), y: (usize, usize)| -> bool {
        let (lx, ly) = (len2(x), len2(y));
        lx > ly || (lx == ly && x < y)
    };
    let longest = |t: &[usize; 4]| -> (usize, usize) {
        let mut best = edge_key(t[0], t[1]);
        for &(i, j) in &EDGES[1..] {
            let e = edge_key(t[i], t[j]);
            if before(e, best) {
                best = e;
            }
        }
        best
    };
    let mut marks: std::collections::HashSet<(usize, usize)> = std::collections::HashSet::new();
    for &e in marked {
        let t = mesh.tets[e];
        for &(i, j) in &EDGES {
            marks.insert(edge_key(t[i], t[j]));
        }
    }
    // Edge → tets, for the closure.
    let mut edge_tets: HashMap<(usize, usize), Vec<usize>> = HashMap::new();
    for (e, t) in mesh.tets.iter().enumerate() {
        for &(i, j) in &EDGES {
            edge_tets.entry(edge_key(t[i], t[j])).or_default().push(e);
        }
    }
    let mut queue: Vec<(usize, usize)> = marks.iter().copied().collect();
    queue.sort_unstable();
    while let Some(edge) = queue.pop() {
        for &e in &edge_tets[&edge] {
            let l = longest(&mesh.tets[e]);
            if marks.insert(l) {
                queue.push(l);
            }
        }
    }
    // Midpoints in a deterministic order.
    let mut order: Vec<(usize, usize)> = marks.iter().copied().collect();
    order.sort_unstable();
    let mut nodes = mesh.nodes.clone();
    let mut mid: HashMap<(usize, usize), usize> = HashMap::with_capacity(order.len());
    for &(a, b) in &order {
        let (p, q) = (mesh.nodes[a], mesh.nodes[b]);
        mid.insert((a, b), nodes.len());
        nodes.push([
            0.5 * (p[0] + q[0]),
            0.5 * (p[1] + q[1]),
            0.5 * (p[2] + q[2]),
        ]);
    }
    let mut tets = Vec::with_capacity(mesh.tets.len() + 4 * marked.len());
    let mut stack: Vec<[usize; 4]> = Vec::new();
    for t in &mesh.tets {
        stack.push(*t);
        while let Some(t) = stack.pop() {
            // the first marked original edge of t in the global order
            let mut cut: Option<(usize, usize)> = None;
            for &(i, j) in &EDGES {
                let e = edge_key(t[i], t[j]);
                if mid.contains_key(&e) && cut.map_or(true, |c| before(e, c)) {
                    cut = Some(e);
                }
            }
            match cut {
                None => tets.push(t),
                Some(e) => {
                    let m = mid[&e];
                    let (mut t1, mut t2) = (t, t);
                    for k in 0..4 {
                        if t[k] == e.0 {
                            t1[k] = m;
                        }
                        if t[k] == e.1 {
                            t2[k] = m;
                        }
                    }
                    stack.push(t2);
                    stack.push(t1);
                }
            }
        }
    }
    TetMesh { nodes, tets }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refinement_keeps_volume_orientation_and_conformity() {
        let xs = [0.0, 0.5, 1.0];
        let m = crate::generate::tensor_box(&xs, &xs, &xs);
        let r = refine_where(&m, 2, |c, _| c[0] < 0.5 && c[1] < 0.5);
        assert!(r.tets.len() > m.tets.len() * 2);
        assert!(
            (r.volume() - m.volume()).abs() < 1e-12,
            "{} vs {}",
            r.volume(),
            m.volume()
        );
        assert!((0..r.tets.len()).all(|e| r.tet_volume(e) > 0.0));
        // conforming: every interior face is shared by exactly two tets, and the boundary
        // has the box's area
        let mut mm = r.clone();
        crate::validate::validate_tet_mesh(&mut mm).expect("a valid, closed, manifold mesh");
        let b = crate::boundary::boundary(&r);
        assert!((b.area(&r) - 6.0).abs() < 1e-12);
    }
}
