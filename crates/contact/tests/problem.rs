//! Dump/replay of contact problems (the pickup drivers are tested in softgrasp-grasp).
mod support;
use support::*;

use softgrasp_contact::problem::{AnyProblem, BodySpec, ContactProblem, Step};
use softgrasp_contact::{Obstacle, Shape, Stage, Status};
use softgrasp_fem::Material;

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
        group: Some(0),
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
                group: None,
            }],
            settings: Default::default(),
            steps: vec![Step::Run(Stage::load(1.0))],
        };
        let r = prob.run().unwrap();
        let eng = prob.engine().unwrap();
        (r, total_load(&eng))
    };
    let (r, w) = run(mu.atan() - 0.1);
    assert!(r.stages[0].status.completed(), "{:?}", r.stages[0].status);
    assert_invariants(&r.worst, "2d incline");
    assert!((r.obstacle_forces[0] + w).norm() < 1e-9 * w.norm());
    let (r, _) = run(mu.atan() + 0.1);
    let Status::Unsupported {
        would: softgrasp_contact::Would::Slide,
        motion: Some(m),
        ..
    } = r.stages[0].status
    else {
        panic!("{:?}", r.stages[0].status)
    };
    // 2D: the free motion on the sliding line is the translation along it, down the slope (+x)
    assert_eq!(m.free, 1, "{m:?}");
    assert!(m.translation[0] > 0.0 && m.translation[1].abs() < 1e-12 * m.translation[0]);
    assert_eq!((m.translation[2], m.rotation), (0.0, [0.0; 3]), "{m:?}");
}

/// Σ of the reference load over all nodes (the weight vector per unit λ), N.
fn total_load(eng: &softgrasp_contact::Engine<2>) -> softgrasp_contact::nalgebra::SVector<f64, 2> {
    let mut w = softgrasp_contact::nalgebra::SVector::<f64, 2>::zeros();
    for (i, v) in eng.body.load.iter().enumerate() {
        w[i % 2] += v;
    }
    w
}

/// The tolerances that used to be constants are settings with their former values as
/// defaults; a non-positive one is refused naming the key, and a scenario can set them.
#[test]
fn engine_tolerances_are_settings() {
    let d = softgrasp_contact::Settings::default();
    assert_eq!(
        (
            d.singular_pivot_ratio,
            d.min_norm_residual,
            d.rate_tol,
            d.max_stuck_retries,
            d.max_angle_step
        ),
        (1e-11, 1e-8, 1e-9, 20, 0.5)
    );
    for key in [
        "singular_pivot_ratio",
        "min_norm_residual",
        "rate_tol",
        "max_angle_step",
    ] {
        let s: softgrasp_contact::Settings =
            serde_json::from_str(&format!("{{\"{key}\": 0.0}}")).unwrap();
        let e = s.validate().unwrap_err().to_string();
        assert!(e.contains(key), "{e}");
    }
    let s: softgrasp_contact::Settings = serde_json::from_str("{\"rate_tol\": 1e-7}").unwrap();
    assert_eq!(s.rate_tol, 1e-7);
    assert!(s.validate().is_ok());
    // The trace is a setting too (off by default and then absent from dumps).
    assert!(!d.trace);
    assert!(!serde_json::to_string(&d).unwrap().contains("trace"));
    let t: softgrasp_contact::Settings = serde_json::from_str("{\"trace\": true}").unwrap();
    assert!(
        t.trace
            && serde_json::to_string(&t)
                .unwrap()
                .contains("\"trace\":true")
    );
}

/// The run's worst invariants are over the stages' states: an obstacle that overlaps the body
/// at its reference position but is disabled by the script before any stage is no
/// penetration of the run (a pickup's fingers are placed for the settled shape and disabled
/// while it settles; a refined mesh's surface node inside one was once reported as a 0.19 mm
/// penetration, a breakdown of that pickup). Enabled in a stage, the same overlap is reported.
#[test]
fn an_obstacle_disabled_before_the_first_stage_is_no_penetration() {
    let mut p = indentation_problem();
    // a plane cutting 1 mm into the block's top face
    p.obstacles.push(Obstacle {
        name: "overlap".into(),
        shape: Shape::Plane {
            point: v3(0.0, 0.0, -1e-3),
            normal: v3(0.0, 0.0, -1.0),
        },
        friction: 0.0,
        group: None,
    });
    let steps = p.steps.clone();
    p.steps = vec![Step::SetEnabled {
        obstacle: 1,
        enabled: false,
    }];
    p.steps.extend(steps.iter().take(1).cloned());
    let r = p.run().unwrap();
    assert!(r.stages.iter().all(|s| s.status.completed()));
    assert!(
        r.worst.penetration < 1e-12,
        "penetration {:e} m of an obstacle out of the problem",
        r.worst.penetration
    );
    // kept in the problem, the overlap is the run's (1 mm at the top face's candidates)
    p.steps = steps.iter().take(1).cloned().collect();
    let r = p.run().unwrap();
    assert!(
        (r.worst.penetration - 1e-3).abs() < 1e-4,
        "penetration {:e} m",
        r.worst.penetration
    );
}
