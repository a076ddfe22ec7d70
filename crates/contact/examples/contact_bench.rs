//! Timing of the contact engine: frictionless sphere indentation of a graded quarter block,
//! sweeping the mesh (cells per contact radius) — setup (assembly + condensation) and the
//! event-driven run separately, time per event, and the number of candidates.
//!
//! `cargo run --release -p softgrasp-contact --example contact_bench -- 3 4 6`
use nalgebra::Vector3;
use softgrasp_contact::block::{box_tets, graded};
use softgrasp_contact::{Engine, Obstacle, Settings, Shape, Stage};
use softgrasp_fem::Material;
use std::time::Instant;

fn main() {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|s| s.parse().ok())
        .collect();
    let sweep = if args.is_empty() { vec![3, 4, 6] } else { args };
    println!("| cells/a | tets | dofs | candidates | events | setup s | run s | ms/event |");
    println!("|---|---|---|---|---|---|---|---|");
    for c in sweep {
        let (r, a) = (0.05, 0.005);
        let h0 = a / c as f64;
        let nu = (1.5 * c as f64).ceil() as usize;
        let l = 15.0 * a;
        let xs = graded(h0, nu, 1.45, l);
        let zs: Vec<f64> = graded(h0, nu, 1.45, l).iter().rev().map(|z| -z).collect();
        let mesh = box_tets(&xs, &xs, &zs);
        let mat = Material::new(1e5, 0.3, 1000.0).unwrap();
        let t0 = Instant::now();
        // bottom clamped, symmetry planes x = 0 and y = 0, no gravity
        let body = softgrasp_contact::block::body_from_mesh(
            &mesh,
            &mat,
            [0.0; 3],
            |p| {
                if p[2] <= -l + 1e-12 {
                    [true; 3]
                } else {
                    [p[0] == 0.0, p[1] == 0.0, false]
                }
            },
            |p| p[2] == 0.0 && (p[0] * p[0] + p[1] * p[1]).sqrt() <= 1.6 * a,
        )
        .unwrap();
        let cand = body.candidates.clone();
        let n = mesh.nodes.len();
        let sphere = Obstacle {
            name: "indenter".into(),
            shape: Shape::Sphere {
                center: Vector3::new(0.0, 0.0, r),
                radius: r,
            },
            friction: 0.0,
            group: Some(0),
        };
        let eng = Engine::new(body.condense().unwrap(), vec![sphere], Settings::default()).unwrap();
        let setup = t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        let mut st = eng.initial_state();
        eng.reset_energy(&mut st);
        let res = eng.run_stage(
            &mut st,
            &Stage::translate(vec![Vector3::new(0.0, 0.0, -1.0)], a * a / r),
        );
        let run = t1.elapsed().as_secs_f64();
        assert!(res.status.completed());
        println!(
            "| {c} | {} | {} | {} | {} | {setup:.2} | {run:.3} | {:.2} |",
            mesh.tets.len(),
            3 * n,
            cand.len(),
            res.events.len(),
            1e3 * run / res.events.len().max(1) as f64
        );
    }
}
