//! The rigid motion named in `Unsupported` (issue #11, item 2): a grip whose axis misses the
//! centre of mass lets the body turn about that axis; a body with no contact falls along the
//! load. (The slide of a block pulled past μW and of a triangle on a steep incline are checked
//! in `body_load.rs` and `verification.rs`.)
mod support;

use softgrasp_contact::{ElasticBody, Obstacle, RigidMotion, Shape, Stage, Status, Would};
use support::{assert_invariants, engine, spring_triplets, v3};

/// A rigid spring tetrahedron (six edge springs, 500 N/m): nodes 0 and 1 on the x axis,
/// 3 cm apart, the other two off it; each node carries `w` along −z per unit load factor.
fn spring_tet(w: f64) -> ElasticBody<3> {
    let x = [
        v3(0.0, 0.0, 0.0),
        v3(0.03, 0.0, 0.0),
        v3(0.015, 0.02, -0.01),
        v3(0.012, -0.01, -0.015),
    ];
    let edges = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)];
    let trip = spring_triplets(&x, &edges, 500.0);
    let mut load = vec![0.0; 12];
    for i in 0..4 {
        load[3 * i + 2] = -w;
    }
    ElasticBody::from_triplets(12, &trip, x.to_vec(), vec![], load, vec![0, 1, 2, 3]).unwrap()
}

fn wall(name: &str, x: f64, nx: f64, mu: f64, group: usize) -> Obstacle<3> {
    Obstacle {
        name: name.into(),
        shape: Shape::Plane {
            point: v3(x, 0.0, 0.0),
            normal: v3(nx, 0.0, 0.0),
        },
        friction: mu,
        group: Some(group),
    }
}

fn unit(a: [f64; 3]) -> [f64; 3] {
    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    [a[0] / n, a[1] / n, a[2] / n]
}

/// Squeezed between two walls at nodes 0 and 1 (friction 1, squeeze force 0.1 N against a
/// weight of 0.04 N: the grip holds the weight in translation), the tetrahedron cannot resist
/// a turn about the line through its two contacts, which its weight drives: the load ends
/// `Unsupported` at its start, the motion named a rotation about the x axis (the grip axis)
/// through a point on it.
#[test]
fn a_grip_whose_axis_misses_the_centre_of_mass_turns_about_the_axis() {
    let eng = engine(
        spring_tet(0.01),
        vec![
            wall("left", 0.0, 1.0, 1.0, 0),
            wall("right", 0.03, -1.0, 1.0, 1),
        ],
    );
    let mut st = eng.initial_state();
    eng.reset_energy(&mut st);
    let d = 1e-4;
    let squeeze = Stage {
        velocity: vec![v3(d, 0.0, 0.0), v3(-d, 0.0, 0.0)],
        ..Stage::load(1.0)
    };
    let squeeze = Stage {
        load_rate: 0.0,
        ..squeeze
    };
    let r = eng.run_stage(&mut st, &squeeze);
    assert_eq!(r.status, Status::Completed, "{:?}", r.status);
    assert_invariants(&r.worst, "squeeze");
    let r = eng.run_stage(&mut st, &Stage::load(1.0));
    let Status::Unsupported {
        would: Would::Slide,
        motion: Some(m),
        ..
    } = r.status
    else {
        panic!("{:?}", r.status)
    };
    check_turn_about_x(&m);
    assert!(
        m.describe()
            .starts_with("rotation about (+1.000, +0.000, +0.000)")
            || m.describe()
                .starts_with("rotation about (-1.000, +0.000, +0.000)"),
        "{}",
        m.describe()
    );
}

fn check_turn_about_x(m: &RigidMotion) {
    let a = unit(m.rotation);
    assert!(a[0].abs() > 1.0 - 1e-9, "axis {a:?}");
    // through the grip axis (y = z = 0, to the squeeze's deformation: 0.1 N / 500 N/m
    // along x only), no slide along it
    assert!(
        m.point[1].abs() < 1e-9 && m.point[2].abs() < 1e-9,
        "point {:?}",
        m.point
    );
    let t = m.translation;
    assert!(
        (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt() < 1e-9,
        "{t:?}"
    );
    assert_eq!(m.free, 1);
}

/// With no contact at all, the body under its weight falls: `Fall`, a translation along −z.
#[test]
fn a_body_without_contact_falls_along_its_load() {
    let eng = engine(spring_tet(0.01), vec![wall("far", -1.0, 1.0, 0.5, 0)]);
    let mut st = eng.initial_state();
    let r = eng.run_stage(&mut st, &Stage::load(1.0));
    let Status::Unsupported {
        would: Would::Fall,
        motion: Some(m),
        ..
    } = r.status
    else {
        panic!("{:?}", r.status)
    };
    assert_eq!(m.free, 6);
    assert_eq!(m.rotation, [0.0; 3], "{m:?}");
    let t = unit(m.translation);
    assert!(t[2] < -1.0 + 1e-12, "{t:?}");
    assert_eq!(m.describe(), "translation along (+0.000, +0.000, -1.000)");
}
