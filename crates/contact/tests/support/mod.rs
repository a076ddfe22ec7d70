//! Test fixtures: structured graded boxes split into tetrahedra, and body builders.
#![allow(dead_code, unused_imports, clippy::needless_range_loop)]
use nalgebra::{SVector, Vector3};
use softgrasp_contact::{ElasticBody, Engine, Invariants, Obstacle, Settings};
use softgrasp_fem::Material;
use softgrasp_mesh::TetMesh;

pub use softgrasp_contact::block::{box_tets, feet_block, graded, graded_sym};

/// [`softgrasp_contact::block::body_from_mesh`] for a test (the blocks assemble).
pub fn body_from_mesh(
    mesh: &TetMesh,
    mat: &Material,
    g: [f64; 3],
    fix_axis: impl Fn(&[f64; 3]) -> [bool; 3],
    candidate: impl Fn(&[f64; 3]) -> bool,
) -> ElasticBody<3> {
    softgrasp_contact::block::body_from_mesh(mesh, mat, g, fix_axis, candidate).expect("assembly")
}

/// The stiffness triplets of axial springs of stiffness `k` (N/m) along `edges` between the
/// nodes at `x` (3 dofs per node, node-major).
pub fn spring_triplets(
    x: &[SVector<f64, 3>],
    edges: &[(usize, usize)],
    k: f64,
) -> Vec<(usize, usize, f64)> {
    let mut trip = Vec::new();
    for &(i, j) in edges {
        let e = (x[j] - x[i]).normalize();
        for a in 0..3 {
            for b in 0..3 {
                let v = k * e[a] * e[b];
                trip.push((3 * i + a, 3 * i + b, v));
                trip.push((3 * j + a, 3 * j + b, v));
                trip.push((3 * i + a, 3 * j + b, -v));
                trip.push((3 * j + a, 3 * i + b, -v));
            }
        }
    }
    trip
}

pub fn v3(x: f64, y: f64, z: f64) -> SVector<f64, 3> {
    Vector3::new(x, y, z)
}

/// Asserts the SPEC §7 invariants on a stage's worst values.
pub fn assert_invariants(w: &Invariants, what: &str) {
    if let Err(e) = w.within_spec() {
        panic!("{what}: {e}");
    }
}

pub fn engine(body: ElasticBody<3>, obstacles: Vec<Obstacle<3>>) -> Engine<3> {
    Engine::new(
        body.condense().expect("condense"),
        obstacles,
        Settings::default(),
    )
    .expect("engine")
}

/// The table: the plane z = 0, normal +z, friction μ.
pub fn table(mu: f64) -> Obstacle<3> {
    Obstacle {
        name: "table".into(),
        shape: softgrasp_contact::Shape::Plane {
            point: v3(0.0, 0.0, 0.0),
            normal: v3(0.0, 0.0, 1.0),
        },
        friction: mu,
        group: None,
    }
}

/// A frictionless rigid sphere of radius `r` touching the plane z = 0 from above at the
/// origin (the indenter of the Hertz-type tests).
pub fn indenter(r: f64) -> Obstacle<3> {
    Obstacle {
        name: "indenter".into(),
        shape: softgrasp_contact::Shape::Sphere {
            center: v3(0.0, 0.0, r),
            radius: r,
        },
        friction: 0.0,
        group: Some(0),
    }
}

/// A flat 6 × 6 × 1.5 cm block whose 25 base nodes rest on the table: enough stick dofs
/// (75) for the partitioned solve and its cached Cholesky factor.
pub fn flat_block(mu: f64) -> Engine<3> {
    let xs: Vec<f64> = (0..=4).map(|i| 0.015 * i as f64).collect();
    let zs: Vec<f64> = vec![0.0, 0.0075, 0.015];
    floating_on_table(&box_tets(&xs, &xs, &zs), 1e5, mu, 1e-9)
}

/// A floating body of `mesh` (Young's modulus `young`, ν = 0.3, ρ = 1000 kg/m³, gravity
/// along −z) over a table of friction μ at z = 0; the nodes with z ≤ `zc` are the candidates.
pub fn floating_on_table(mesh: &TetMesh, young: f64, mu: f64, zc: f64) -> Engine<3> {
    let mat = Material::new(young, 0.3, 1000.0).unwrap();
    let body = body_from_mesh(mesh, &mat, [0.0, 0.0, -9.8], |_| [false; 3], |x| x[2] <= zc);
    Engine::new(
        body.condense().unwrap(),
        vec![table(mu)],
        Settings::default(),
    )
    .unwrap()
}

/// A sideways body force per unit β: `(fx, fy)` times each node's weight (gravity along −z),
/// distributed as the weight is (a body force, not a nodal pull).
pub fn weight_pull(eng: &Engine<3>, fx: f64, fy: f64) -> Vec<f64> {
    eng.body
        .load
        .chunks(3)
        .flat_map(|f| [fx * f[2].abs(), fy * f[2].abs(), 0.0])
        .collect()
}
