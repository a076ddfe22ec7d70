//! The pickup drivers (settle, squeeze, lift test, lift) on a small floating block, and the
//! replay of their scripts.
use softgrasp_contact::nalgebra::{SVector, Vector3};
use softgrasp_contact::problem::{BodySpec, ContactProblem, Step};
use softgrasp_contact::{EventKind, Obstacle, Shape, Stage, Status};
use softgrasp_fem::Material;
use softgrasp_grasp::drivers::{self, LiftOutcome, Role, Run};

fn v3(x: f64, y: f64, z: f64) -> SVector<f64, 3> {
    Vector3::new(x, y, z)
}

fn box_tets(xs: &[f64], ys: &[f64], zs: &[f64]) -> softgrasp_mesh::TetMesh {
    softgrasp_mesh::generate::tensor_box(xs, ys, zs)
}

fn assert_invariants(w: &softgrasp_contact::Invariants, what: &str) {
    if let Err(e) = w.within_spec() {
        panic!("{what}: {e}");
    }
}

/// What the obstacles of [`pickup_problem`] are for, in order.
const GRASP_ROLES: [Role; 3] = [Role::Finger(0), Role::Finger(1), Role::Table];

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
        group: Some(f),
    };
    let table = Obstacle {
        name: "table".into(),
        shape: Shape::Plane {
            point: v3(0.0, 0.0, 0.0),
            normal: v3(0.0, 0.0, 1.0),
        },
        friction: mu,
        group: None,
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
/// the lift the fingers alone carry it.
#[test]
fn settle_squeeze_lift_test_and_lift() {
    let prob = pickup_problem(0.003);
    let mut run = Run::new(prob.engine().unwrap(), GRASP_ROLES.to_vec()).unwrap();
    // Algorithm 1: settle; the table carries the weight.
    let r = drivers::settle(&mut run).unwrap();
    assert_eq!(r.status, Status::Completed);
    assert_invariants(&r.worst, "settle");
    let w = drivers::total_load(&run.eng);
    let ft = run.eng.obstacle_force(&run.st, 2);
    assert!((ft + w).norm() < 1e-9 * w.norm());
    assert!(run.contact_sets().finger_i.is_empty());
    // Lift test before squeezing: no finger contact, nothing liftable, and the body cannot be
    // held (a physical outcome, not a breakdown).
    let (t0, _) = drivers::lift_test(&mut run, 2, 1.0).unwrap();
    assert!(
        !t0.passed() && t0.liftable_weight < 1e-9 * w.norm(),
        "{t0:?}"
    );
    assert!(
        !matches!(t0.outcome, LiftOutcome::Breakdown { .. }),
        "{t0:?}"
    );
    // Squeeze in steps; the liftable weight grows with the depth.
    let mut last = 0.0;
    let mut passed_at = None;
    for step in 0..6 {
        let r = drivers::translate(
            &mut run,
            &[(0, v3(1.0, 0.0, 0.0)), (1, v3(-1.0, 0.0, 0.0))],
            0.0005,
        )
        .unwrap();
        assert_eq!(r.status, Status::Completed, "squeeze step {step}");
        assert_invariants(&r.worst, "squeeze");
        let sets = run.contact_sets();
        assert!(!sets.finger_i.is_empty() && !sets.finger_j.is_empty());
        let (t, script) = drivers::lift_test(&mut run, 2, 2.0).unwrap();
        assert_invariants(&t.invariants, "lift test");
        assert!(
            t.liftable_weight >= last - 1e-9,
            "liftable weight fell: {} < {last}",
            t.liftable_weight
        );
        last = t.liftable_weight;
        if t.passed() {
            passed_at = Some(step);
            assert!(t.liftable_weight >= t.weight * (1.0 - 1e-9));
            // The test's script replays to the same liftable weight.
            let replay = ContactProblem {
                steps: script,
                ..prob.clone()
            }
            .run()
            .unwrap();
            let held: SVector<f64, 3> = replay.obstacle_forces[0] + replay.obstacle_forces[1];
            assert!((held.norm() - t.liftable_weight).abs() <= 1e-12 * t.liftable_weight);
            break;
        }
    }
    let step = passed_at.expect("the squeeze should become liftable within 3 mm");
    // Lift: the table contacts break and the fingers hold the block.
    let (r, ok) = drivers::lift(&mut run, v3(0.0, 0.0, 1.0), 0.002).unwrap();
    assert!(ok, "lift after step {step}: {:?}", r.status);
    assert_invariants(&r.worst, "lift");
    assert!(r
        .events
        .iter()
        .any(|e| e.kind == EventKind::B && e.obstacle == 2));
    let held = run.finger_force(&run.st);
    assert!(
        (held + w).norm() < 1e-9 * w.norm(),
        "fingers carry the weight"
    );
    assert!(run.eng.invariants(&run.st).dissipation >= 0.0);
    assert_invariants(&run.worst, "whole run");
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
        let mut run = Run::new(prob.engine().unwrap(), GRASP_ROLES.to_vec()).unwrap();
        let r = drivers::settle(&mut run).unwrap();
        assert_eq!(r.status, Status::Completed, "μ = {mu}: settle");
        for step in 0..8 {
            let r = drivers::translate(
                &mut run,
                &[(0, v3(1.0, 0.0, 0.0)), (1, v3(-1.0, 0.0, 0.0))],
                0.00025,
            )
            .unwrap();
            assert_eq!(r.status, Status::Completed, "μ = {mu}, squeeze step {step}");
            assert_invariants(&r.worst, "high-friction squeeze");
        }
        let sets = run.contact_sets();
        assert!(!sets.finger_i.is_empty() && !sets.finger_j.is_empty());
    }
}

/// A placed obstacle must not swallow a node, a loaded one cannot be moved or disabled, and a
/// transferred support is an equal load (the state does not jump).
#[test]
fn scripted_moves_are_checked() {
    let prob = pickup_problem(0.003);
    let mut run = Run::new(prob.engine().unwrap(), GRASP_ROLES.to_vec()).unwrap();
    drivers::settle(&mut run).unwrap();
    // finger 0 moved 5 mm into the block: refused, the error names the obstacle
    let e = run
        .step(Step::SetOffset {
            obstacle: 0,
            offset: vec![0.015, 0.0, 0.0],
        })
        .unwrap_err()
        .to_string();
    assert!(e.contains("left") && e.contains("contain"), "{e}");
    let e = run
        .step(Step::SetEnabled {
            obstacle: 2,
            enabled: false,
        })
        .unwrap_err()
        .to_string();
    assert!(e.contains("table"), "{e}");
    let before = run.eng.invariants(&run.st);
    run.step(Step::TransferToLoad { obstacle: 2 }).unwrap();
    let after = run.eng.invariants(&run.st);
    assert!(after.equilibrium <= 1e-12 && before.equilibrium <= 1e-12);
    assert!(run.contact_sets().table.is_empty());
}

/// Issue #11: a stuffed round mesh stands on ONE lowest node (its centre of mass off that
/// node's vertical by round-off). Settled on the table as generated — without the pickup's
/// resting facet — it must end physically: settled (completed, invariants) or `Unsupported`
/// (the ball rolls/slides off its node); before the increments 16 of 20 preset refinements
/// ended in `CorrectorFailed` or `ModeSearchFailed`.
#[test]
fn round_preset_on_its_lowest_node_settles_or_is_unsupported() {
    for (name, edge) in [
        ("orange", 0.0099),
        ("orange", 0.00842),
        ("orange", 0.00713),
        ("tomato", 0.009),
        ("tomato", 0.00765),
        ("tomato", 0.00648),
    ] {
        let preset = softgrasp_grasp::objects::preset(name).unwrap();
        let mesh = preset.mesh(Some(edge)).unwrap();
        let zmin = mesh.nodes.iter().fold(f64::INFINITY, |m, p| m.min(p[2]));
        let zmax = mesh
            .nodes
            .iter()
            .fold(f64::NEG_INFINITY, |m, p| m.max(p[2]));
        let candidates: Vec<usize> = (0..mesh.nodes.len())
            .filter(|&i| mesh.nodes[i][2] <= zmin + 0.15 * (zmax - zmin))
            .collect();
        let table = Obstacle {
            name: "table".into(),
            shape: Shape::Plane {
                point: v3(0.0, 0.0, zmin),
                normal: v3(0.0, 0.0, 1.0),
            },
            friction: 0.5,
            group: None,
        };
        let prob = ContactProblem {
            body: BodySpec::Tet {
                mesh,
                material: preset.material,
                gravity: [0.0, 0.0, -9.8],
            },
            fixed_dofs: vec![],
            candidates,
            obstacles: vec![table],
            settings: Default::default(),
            steps: vec![],
        };
        let mut run = Run::new(prob.engine().unwrap(), vec![Role::Table]).unwrap();
        let r = drivers::settle(&mut run).unwrap();
        eprintln!(
            "{name} edge {edge}: {:?}, {} events, {} increments",
            r.status,
            r.events.len(),
            r.increments
        );
        match r.status {
            Status::Completed => assert_invariants(&r.worst, name),
            Status::Unsupported { .. } => {}
            other => panic!("{name} edge {edge}: breakdown {other:?}"),
        }
    }
}
