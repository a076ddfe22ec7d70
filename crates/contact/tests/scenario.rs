//! The pickup drivers on a small block, and dump/replay of contact problems.
mod support;
use support::*;

use softgrasp_contact::problem::{AnyProblem, BodySpec, ContactProblem, Step};
use softgrasp_contact::{scenario, Obstacle, Role, Shape, Stage, Status};
use softgrasp_fem::Material;

fn pickup_problem(depth: f64) -> ContactProblem<3> {
    pickup_problem_with(depth, 0.8, Material::new(2e4, 0.3, 1000.0).unwrap())
}

/// The pickup block with friction μ on the fingertips and the table, of the given material.
fn pickup_problem_with(depth: f64, mu: f64, material: Material) -> ContactProblem<3> {
    let xs: Vec<f64> = (0..=6).map(|i| 0.005 * i as f64).collect();
    let yz: Vec<f64> = (0..=8).map(|i| 0.0025 * i as f64).collect();
    let mesh = box_tets(&xs, &yz, &yz);
    let mut candidates = Vec::new();
    for (i, p) in mesh.nodes.iter().enumerate() {
        let side = (p[0] == 0.0 || p[0] == 0.03)
            && ((p[1] - 0.01).powi(2) + (p[2] - 0.01).powi(2)).sqrt() <= 0.006;
        if p[2] == 0.0 || side {
            candidates.push(i);
        }
    }
    let r = 0.01;
    let finger = |name: &str, cx: f64, f: usize| Obstacle {
        name: name.into(),
        shape: Shape::Sphere {
            center: v3(cx, 0.01, 0.01),
            radius: r,
        },
        friction: mu,
        role: Role::Finger(f),
    };
    let table = Obstacle {
        name: "table".into(),
        shape: Shape::Plane {
            point: v3(0.0, 0.0, 0.0),
            normal: v3(0.0, 0.0, 1.0),
        },
        friction: mu,
        role: Role::Table,
    };
    let z = v3(0.0, 0.0, 0.0);
    ContactProblem {
        body: BodySpec::Tet {
            mesh,
            material,
            gravity: [0.0, 0.0, -9.8],
        },
        fixed_dofs: vec![],
        candidates,
        obstacles: vec![
            finger("left", -r - 2e-4, 0),
            finger("right", 0.03 + r + 2e-4, 1),
            table,
        ],
        settings: Default::default(),
        steps: vec![
            Step::Run(Stage::load(1.0)),
            Step::Run(Stage::translate(
                vec![v3(1.0, 0.0, 0.0), v3(-1.0, 0.0, 0.0), z],
                depth,
            )),
        ],
    }
}

/// Full pickup of a 2 304-tet block at μ = 0.8 (settle, squeeze in steps with lift tests,
/// lift): the table carries the weight, the liftable weight grows with the squeeze, and after
/// the lift the fingers alone carry it. The slowest test of the crate (~30 s).
#[test]
fn settle_squeeze_lift_test_and_lift() {
    let prob = pickup_problem(0.003);
    let eng = prob.engine().unwrap();
    let mut st = eng.initial_state();
    eng.reset_energy(&mut st);
    // Algorithm 1: settle; the table carries the weight.
    let r = scenario::settle(&eng, &mut st, 1.0);
    assert_eq!(r.status, Status::Completed);
    assert_invariants(&r.worst, "settle");
    let w = scenario::total_load(&eng);
    let ft = eng.obstacle_force(&st, 2);
    assert!((ft + w).norm() < 1e-9 * w.norm());
    assert!(eng.contact_sets(&st).finger_i.is_empty());
    // Lift test before squeezing: no finger contact, nothing liftable.
    let t0 = scenario::lift_test(&eng, &st, 2, 2.0);
    assert!(!t0.passed && t0.liftable_weight < 1e-9 * w.norm(), "{t0:?}");
    // Squeeze in steps; the liftable weight grows with the depth.
    let mut last = 0.0;
    let mut passed_at = None;
    for step in 0..6 {
        let r = scenario::translate(
            &eng,
            &mut st,
            &[(0, v3(1.0, 0.0, 0.0)), (1, v3(-1.0, 0.0, 0.0))],
            0.0005,
        );
        assert_eq!(r.status, Status::Completed, "squeeze step {step}");
        assert_invariants(&r.worst, "squeeze");
        let sets = eng.contact_sets(&st);
        assert!(!sets.finger_i.is_empty() && !sets.finger_j.is_empty());
        let t = scenario::lift_test(&eng, &st, 2, 2.0);
        assert!(
            t.liftable_weight >= last - 1e-9,
            "liftable weight fell: {} < {last}",
            t.liftable_weight
        );
        last = t.liftable_weight;
        if t.passed {
            passed_at = Some(step);
            assert!(t.liftable_weight >= t.weight * (1.0 - 1e-9));
            break;
        }
    }
    let step = passed_at.expect("the squeeze should become liftable within 3 mm");
    println!(
        "liftable after squeeze step {step} ({} mm per finger)",
        0.5 * (step + 1) as f64
    );
    // Lift: the table contacts break and the fingers hold the block.
    let (r, ok) = scenario::lift(&eng, &mut st, &[0, 1], v3(0.0, 0.0, 1.0), 0.002);
    assert!(ok, "lift after step {step}: {:?}", r.status);
    assert_invariants(&r.worst, "lift");
    assert!(r
        .events
        .iter()
        .any(|e| e.kind == softgrasp_contact::EventKind::B && e.obstacle == 2));
    let held = eng.obstacle_force(&st, 0) + eng.obstacle_force(&st, 1);
    assert!(
        (held + w).norm() < 1e-9 * w.norm(),
        "fingers carry the weight"
    );
    let inv = eng.invariants(&st);
    assert!(inv.dissipation >= 0.0);
}

/// Settling and a 2 mm squeeze at high friction (μ = 1 and 1.5) complete with all invariants.
/// Table nodes near the fingertips lift off and touch down again; a node that approaches the
/// table when free but is pulled off it when sticking used to make the mode search cycle
/// (activate ↔ release, `ModeSearchFailed`): it now touches down slipping.
#[test]
fn high_friction_squeeze_completes() {
    for mu in [1.0, 1.5] {
        // The benchmark object's material (docs/benchmarks/contact.md).
        let prob = pickup_problem_with(0.003, mu, Material::new(1e5, 0.4, 1000.0).unwrap());
        let eng = prob.engine().unwrap();
        let mut st = eng.initial_state();
        eng.reset_energy(&mut st);
        let r = scenario::settle(&eng, &mut st, 1.0);
        assert_eq!(r.status, Status::Completed, "μ = {mu}: settle");
        for step in 0..8 {
            let r = scenario::translate(
                &eng,
                &mut st,
                &[(0, v3(1.0, 0.0, 0.0)), (1, v3(-1.0, 0.0, 0.0))],
                0.00025,
            );
            assert_eq!(r.status, Status::Completed, "μ = {mu}, squeeze step {step}");
            assert_invariants(&r.worst, "high-friction squeeze");
        }
        let sets = eng.contact_sets(&st);
        assert!(!sets.finger_i.is_empty() && !sets.finger_j.is_empty());
    }
}

/// A small frictional sphere indentation of a pinned block (then a tangential pull).
fn indentation_problem() -> ContactProblem<3> {
    let a = 0.005;
    let h0 = a / 3.0;
    let xs = softgrasp_contact::block::graded_sym(h0, 5, 1.6, 6.0 * a);
    let zs: Vec<f64> = softgrasp_contact::block::graded(h0, 4, 1.6, 6.0 * a)
        .iter()
        .rev()
        .map(|z| -z)
        .collect();
    let mesh = box_tets(&xs, &xs, &zs);
    let mut fixed = Vec::new();
    let mut candidates = Vec::new();
    for (i, p) in mesh.nodes.iter().enumerate() {
        if p[2] <= -6.0 * a + 1e-12 {
            fixed.extend([3 * i, 3 * i + 1, 3 * i + 2]);
        }
        if p[2] == 0.0 && (p[0] * p[0] + p[1] * p[1]).sqrt() <= 1.5 * a {
            candidates.push(i);
        }
    }
    let sphere = Obstacle {
        name: "indenter".into(),
        shape: Shape::Sphere {
            center: v3(0.0, 0.0, 0.05),
            radius: 0.05,
        },
        friction: 0.0,
        role: Role::Finger(0),
    };
    ContactProblem {
        body: BodySpec::Tet {
            mesh,
            material: Material::new(1e5, 0.3, 1000.0).unwrap(),
            gravity: [0.0, 0.0, -9.8],
        },
        fixed_dofs: fixed,
        candidates,
        obstacles: vec![sphere],
        settings: Default::default(),
        steps: vec![
            Step::Run(Stage::load(1.0)),
            Step::Run(Stage::translate(vec![v3(0.0, 0.0, -1.0)], 5e-4)),
            Step::SetFriction {
                obstacle: 0,
                friction: 0.5,
            },
            Step::Run(Stage::translate(vec![v3(1.0, 0.0, 0.0)], 3e-5)),
        ],
    }
}

#[test]
fn a_dumped_problem_replays_to_the_same_result() {
    let prob = AnyProblem::D3(indentation_problem());
    let json = prob.to_json().unwrap();
    let back: AnyProblem = serde_json::from_str(&json).unwrap();
    assert!(
        back == prob,
        "the problem must survive a JSON round trip exactly"
    );
    let (AnyProblem::D3(p1), AnyProblem::D3(p2)) = (&prob, &back) else {
        unreachable!()
    };
    let r1 = p1.run().unwrap();
    let r2 = p2.run().unwrap();
    assert!(
        r1.stages.iter().all(|s| s.status.completed()),
        "{:?}",
        r1.stages
    );
    assert_invariants(&r1.worst, "replay");
    assert_eq!(
        serde_json::to_string(&r1).unwrap(),
        serde_json::to_string(&r2).unwrap()
    );
    assert!(!r1.events.is_empty());
}

/// 2D (plane stress): a floating block on a line under tilted gravity holds well below
/// atan μ (table force = weight, invariants) and is reported sliding well above.
/// (Regression: above atan μ the mode search used to cycle — `ModeSearchFailed` at λ = 0⁺ —
/// re-sticking the released trailing-edge node after the all-slip system proved inconsistent.)
#[test]
fn planar_block_on_an_inclined_line() {
    use softgrasp_contact::nalgebra::Vector2;
    use softgrasp_mesh::TriMesh;
    let (nx, ny, h) = (6usize, 3usize, 0.005);
    let mut nodes = Vec::new();
    for j in 0..=ny {
        for i in 0..=nx {
            nodes.push([i as f64 * h, j as f64 * h]);
        }
    }
    let id = |i: usize, j: usize| j * (nx + 1) + i;
    let mut tris = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    let mesh = TriMesh { nodes, tris };
    let candidates: Vec<usize> = (0..=nx).map(|i| id(i, 0)).collect();
    let mu: f64 = 0.5;
    let run = |theta: f64| {
        let prob = ContactProblem::<2> {
            body: BodySpec::Tri {
                mesh: mesh.clone(),
                material: Material::new(1e5, 0.3, 1000.0).unwrap(),
                thickness: 0.01,
                gravity: [9.8 * theta.sin(), -9.8 * theta.cos()],
            },
            fixed_dofs: vec![],
            candidates: candidates.clone(),
            obstacles: vec![Obstacle {
                name: "floor".into(),
                shape: Shape::Plane {
                    point: Vector2::new(0.0, 0.0),
                    normal: Vector2::new(0.0, 1.0),
                },
                friction: mu,
                role: Role::Table,
            }],
            settings: Default::default(),
            steps: vec![Step::Run(Stage::load(1.0))],
        };
        let r = prob.run().unwrap();
        let eng = prob.engine().unwrap();
        (r, scenario::total_load(&eng))
    };
    let (r, w) = run(mu.atan() - 0.1);
    assert!(r.stages[0].status.completed(), "{:?}", r.stages[0].status);
    assert_invariants(&r.worst, "2d incline");
    assert!((r.obstacle_forces[0] + w).norm() < 1e-9 * w.norm());
    let (r, _) = run(mu.atan() + 0.1);
    assert!(
        matches!(
            r.stages[0].status,
            Status::Unsupported {
                would: softgrasp_contact::Would::Slide,
                ..
            }
        ),
        "{:?}",
        r.stages[0].status
    );
}
