//! Property test (issue #11): random sphere-on-block placements and frictions. A floating
//! block settles on a rough table, a rough sphere presses on its top face at a random spot
//! and drags it in a random direction; every stage of every run ends in a physical status
//! (completed, stopped, or unsupported with what the body would do) — never a mode-search or
//! corrector failure — and every accepted state meets the invariants of SPEC §7.
mod support;
use support::*;

use softgrasp_contact::block::box_tets;
use softgrasp_contact::{Engine, Obstacle, Settings, Shape, Stage, Status};
use softgrasp_fem::Material;

/// xorshift64*: a fixed, dependency-free stream of uniform numbers in [0, 1).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

#[derive(Debug)]
struct Case {
    mu_table: f64,
    mu_sphere: f64,
    radius: f64,
    spot: [f64; 2],
    depth: f64,
    tilt: f64,
    drag_angle: f64,
    drag: f64,
}

/// One run of a case; the status of each stage and whether all are physical.
fn run(case: &Case) -> Vec<Status> {
    // 3 × 3 × 1.5 cm block, E = 2e5 Pa, on the table z = 0.
    let xs: Vec<f64> = (0..=6).map(|i| 0.005 * i as f64).collect();
    let zs: Vec<f64> = (0..=3).map(|i| 0.005 * i as f64).collect();
    let mesh = box_tets(&xs, &xs, &zs);
    let mat = Material::new(2e5, 0.3, 1000.0).unwrap();
    let top = 0.015;
    let body = body_from_mesh(
        &mesh,
        &mat,
        [0.0, 0.0, -9.8],
        |_| [false; 3],
        |x| x[2] == 0.0 || x[2] == top,
    );
    let c = [0.015 + case.spot[0], 0.015 + case.spot[1]];
    let sphere = Obstacle {
        name: "sphere".into(),
        shape: Shape::Sphere {
            center: v3(c[0], c[1], top + case.radius),
            radius: case.radius,
        },
        friction: case.mu_sphere,
        group: Some(0),
    };
    let eng = Engine::new(
        body.condense().unwrap(),
        vec![table(case.mu_table), sphere],
        Settings::default(),
    )
    .unwrap();
    let mut st = eng.initial_state();
    eng.reset_energy(&mut st);
    let mut statuses = Vec::new();
    let mut worst = None;
    let mut go = |stage: Stage<3>, st: &mut softgrasp_contact::State<3>| {
        let r = eng.run_stage(st, &stage);
        worst = Some(match worst {
            None => r.worst,
            Some(w) => softgrasp_contact::engine::worst_of(w, r.worst),
        });
        statuses.push(r.status);
        r.status.completed()
    };
    let table_still = v3(0.0, 0.0, 0.0);
    if go(Stage::load(1.0), &mut st) {
        // Press along a direction tilted from −z by `tilt` (in the x–z plane).
        let (s, co) = case.tilt.sin_cos();
        let press = Stage::translate(vec![table_still, v3(s, 0.0, -co)], case.depth);
        if go(press, &mut st) {
            let (s, co) = case.drag_angle.sin_cos();
            let drag = Stage::translate(vec![table_still, v3(co, s, 0.0)], case.drag);
            go(drag, &mut st);
        }
    }
    assert_invariants(&worst.unwrap(), &format!("{case:?}"));
    statuses
}

#[test]
fn random_sphere_on_block_runs_end_physically_within_the_invariants() {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let mut seen = Vec::new();
    for _ in 0..10 {
        let case = Case {
            mu_table: rng.range(0.1, 1.0),
            mu_sphere: rng.range(0.0, 1.0),
            radius: rng.range(0.005, 0.02),
            spot: [rng.range(-0.008, 0.008), rng.range(-0.008, 0.008)],
            depth: rng.range(2e-4, 1.5e-3),
            tilt: rng.range(-0.3, 0.3),
            drag_angle: rng.range(0.0, std::f64::consts::TAU),
            drag: rng.range(5e-4, 5e-3),
        };
        let statuses = run(&case);
        for s in &statuses {
            assert!(
                matches!(
                    s,
                    Status::Completed | Status::Stopped { .. } | Status::Unsupported { .. }
                ),
                "{s:?} in {case:?}"
            );
        }
        eprintln!("{case:?}: {statuses:?}");
        seen.push(statuses);
    }
    // The sample reaches every stage somewhere (the test is not vacuous).
    assert!(seen.iter().any(|s| s.len() == 3), "no run reached its drag");
}
