//! The pickup (Algorithm 2) end to end: invariants, the physics of the liftable weight, the
//! failure reasons, symmetry and the resting pose.
use softgrasp_contact::Status;
use softgrasp_fem::Material;
use softgrasp_grasp::body::{center_of_mass, Body};
use softgrasp_grasp::drivers::{self, LiftOutcome, Run};
use softgrasp_grasp::pickup::{self, FailReason, PickupResult, PickupSettings, PickupSetup};
use softgrasp_grasp::rest;

/// A soft 30 × 20 × 20 mm box resting on its 30 × 20 face (the block of the driver tests).
fn soft_box(density: f64) -> Body {
    let xs: Vec<f64> = (0..=6).map(|i| 0.005 * i as f64 - 0.015).collect();
    let ys: Vec<f64> = (0..=8).map(|i| 0.0025 * i as f64 - 0.01).collect();
    let zs: Vec<f64> = (0..=8).map(|i| 0.0025 * i as f64).collect();
    Body {
        name: "box".into(),
        mesh: softgrasp_mesh::generate::tensor_box(&xs, &ys, &zs),
        material: Material::new(2e4, 0.3, density).unwrap(),
        friction: None,
    }
}

fn box_settings(mu: f64) -> PickupSettings {
    PickupSettings {
        mu: Some(mu),
        radius: 0.008,
        step: 2.5e-4,
        max_depth: Some(0.004),
        ..Default::default()
    }
}

fn pick(body: Body, settings: &PickupSettings) -> PickupResult {
    let setup = PickupSetup::from_body(body, settings).unwrap();
    pickup::run(&setup, settings, &mut |_| {}).unwrap()
}

fn assert_spec(r: &PickupResult) {
    if let Err(e) = r.invariants.within_spec() {
        panic!("{}: main path: {e}", r.object);
    }
    if let Err(e) = r.lift_test_invariants.within_spec() {
        panic!("{}: lift tests: {e}", r.object);
    }
}

fn no_breakdown(r: &PickupResult) {
    assert!(
        !matches!(r.reason, Some(FailReason::SolverBreakdown { .. })),
        "{}: {:?}",
        r.object,
        r.reason
    );
    for s in &r.steps {
        if let Some(t) = &s.lift_test {
            assert!(!matches!(t.outcome, LiftOutcome::Breakdown { .. }), "{t:?}");
        }
    }
}

/// Every preset at its default mesh: a physical outcome, the invariants of SPEC §7 at every
/// accepted state of the main path and of every lift test, and a liftable weight that never
/// falls as the squeeze deepens. Tomato and orange are lifted and held: no table contact is
/// left and the fingers carry the weight to 1e-9.
#[test]
fn every_preset_ends_physically_with_the_invariants() {
    for (name, lifted) in [
        ("tomato", true),
        ("orange", true),
        ("football", false),
        ("steamed-bun", false),
    ] {
        let mut s = PickupSettings::default();
        s.body.object = Some(name.into());
        if !lifted {
            // keep the test short: a few coarse steps
            s.step = 1e-3;
            s.max_depth = Some(3e-3);
        }
        let setup = PickupSetup::new(&s).unwrap();
        let r = pickup::run(&setup, &s, &mut |_| {}).unwrap();
        no_breakdown(&r);
        assert_spec(&r);
        let mut last = 0.0;
        for (d, w) in &r.liftable_weight {
            assert!(
                *w >= last * (1.0 - 1e-9),
                "{name}: liftable weight fell to {w} N at {d} m"
            );
            last = *w;
        }
        if lifted {
            assert!(r.success, "{name}: {:?}", r.reason);
            assert!(r.contact_nodes_lifted.as_ref().unwrap().table.is_empty());
            assert!(
                r.held_residual.unwrap() <= 1e-9,
                "{name}: {:?}",
                r.held_residual
            );
            assert!(r.work > 0.0);
            assert!(r.steps.last().unwrap().lift_test.as_ref().unwrap().passed());
            assert_margins(&r);
        }
    }
}

/// The grasp margins of a lifted object: every test ends physically within SPEC §7, its
/// margin lies in [0, cap], and the fingers balance the weight plus the extra load reached
/// (an extra body force of β weights along e: Σ finger forces = −W (ĝ + β e) to 1e-9; a
/// twist has no net force).
fn assert_margins(r: &PickupResult) {
    let m = r.margins.as_ref().expect("margins after a lift");
    assert_eq!(m.force.len(), 6);
    assert_eq!(m.torque.len(), 2);
    let dirs: [[f64; 3]; 6] = [
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
    ];
    let w = r.weight;
    for (t, e) in m
        .force
        .iter()
        .zip(dirs.iter().map(Some))
        .chain(m.torque.iter().zip([None, None]))
    {
        assert!(
            !matches!(t.outcome, LiftOutcome::Breakdown { .. }),
            "{}: margin {}: {:?}",
            r.object,
            t.load,
            t.outcome
        );
        if let Err(err) = t.invariants.within_spec() {
            panic!("{}: margin {}: {err}", r.object, t.load);
        }
        let beta = t.margin.unwrap();
        assert!(beta >= 0.0 && beta <= t.cap * (1.0 + 1e-12), "{t:?}");
        let extra = e.map(|e| e.map(|x| x * beta * w)).unwrap_or([0.0; 3]);
        for (d, x) in extra.iter().enumerate() {
            let load = x - if d == 2 { w } else { 0.0 };
            assert!(
                (t.held_force[d] + load).abs() <= 1e-9 * w * (1.0 + beta),
                "{}: margin {} axis {d}: fingers {:?} vs load {load}",
                r.object,
                t.load,
                t.held_force
            );
        }
    }
    assert!(m.gyration_radius > 0.0);
}

/// With a horizontal squeeze, holding the weight W by Coulomb friction at two fingers needs a
/// squeeze force of at least W/(2μ) per finger: the passing step's force is at least that.
/// Heavier needs deeper; higher friction shallower.
#[test]
fn liftable_weight_physics_on_a_box() {
    let mut s = box_settings(0.5);
    s.tilt = 0.0;
    let light = pick(soft_box(1000.0), &s);
    assert!(light.success, "{:?}", light.reason);
    assert_spec(&light);
    let w = light.weight;
    let pass = light.steps.last().unwrap();
    for f in pass.squeeze_forces {
        assert!(f >= w / (2.0 * 0.5) * (1.0 - 1e-9), "{f} < W/2μ = {}", w);
    }
    // the step before failed its lift test: it carried less than W
    let before = &light.steps[light.steps.len() - 2];
    assert!(!before.lift_test.as_ref().unwrap().passed());
    assert!(before.lift_test.as_ref().unwrap().liftable_weight < w);
    let heavy = pick(soft_box(2200.0), &s);
    assert!(heavy.success, "{:?}", heavy.reason);
    assert!(
        heavy.squeeze_depth.unwrap() > light.squeeze_depth.unwrap(),
        "heavier {:?} vs lighter {:?}",
        heavy.squeeze_depth,
        light.squeeze_depth
    );
    let mut s2 = s.clone();
    s2.mu = Some(1.0);
    let grippy = pick(soft_box(1000.0), &s2);
    assert!(grippy.success, "{:?}", grippy.reason);
    assert!(grippy.squeeze_depth.unwrap() < light.squeeze_depth.unwrap());
}

/// Too heavy for the travel allowed: `depth_limit`, never a breakdown; frictionless contacts
/// are no force closure, found before any FEM (no event at all).
#[test]
fn failure_reasons() {
    let mut s = box_settings(0.5);
    s.max_depth = Some(1e-3);
    let r = pick(soft_box(20000.0), &s);
    assert_eq!(
        r.reason,
        Some(FailReason::DepthLimit {
            by: "travel".into()
        })
    );
    assert_spec(&r);
    let r = pick(soft_box(1000.0), &box_settings(0.0));
    assert_eq!(r.reason, Some(FailReason::NoForceClosure));
    assert!(r.events.is_empty() && r.steps.is_empty());
    assert!(!r.rigid.force_closure);
}

/// The soft box meshed mirror-symmetrically about y = 0: the half y ≥ 0 and its mirror image
/// (the Kuhn split of a tensor box is not symmetric by itself).
fn mirrored_box() -> Body {
    let xs: Vec<f64> = (0..=6).map(|i| 0.005 * i as f64 - 0.015).collect();
    let ys: Vec<f64> = (0..=4).map(|i| 0.0025 * i as f64).collect();
    let zs: Vec<f64> = (0..=8).map(|i| 0.0025 * i as f64).collect();
    let half = softgrasp_mesh::generate::tensor_box(&xs, &ys, &zs);
    let mut nodes = half.nodes.clone();
    let mut image = vec![0usize; half.nodes.len()];
    for (i, p) in half.nodes.iter().enumerate() {
        if p[1] == 0.0 {
            image[i] = i;
        } else {
            image[i] = nodes.len();
            nodes.push([p[0], -p[1], p[2]]);
        }
    }
    let mut tets = half.tets.clone();
    for t in &half.tets {
        // a reflection reverses the orientation: swap two vertices
        tets.push([image[t[1]], image[t[0]], image[t[2]], image[t[3]]]);
    }
    Body {
        name: "mirrored box".into(),
        mesh: softgrasp_mesh::TetMesh { nodes, tets },
        material: Material::new(2e4, 0.3, 1000.0).unwrap(),
        friction: None,
    }
}

/// A box and a grasp that are mirror-symmetric about y = 0 (the grip axis is y, across the
/// narrow side) give mirror-symmetric finger forces and contact counts.
#[test]
fn mirror_symmetric_grasp_gives_a_mirror_symmetric_result() {
    let r = pick(mirrored_box(), &box_settings(0.5));
    assert!(r.success, "{:?}", r.reason);
    assert!(
        (r.axis[1].abs() - 1.0).abs() < 1e-12,
        "grip across the narrow side: {:?}",
        r.axis
    );
    let [f1, f2] = r.finger_forces;
    let scale = r.weight;
    assert!((f1[0] - f2[0]).abs() <= 1e-8 * scale, "{f1:?} {f2:?}");
    assert!((f1[1] + f2[1]).abs() <= 1e-8 * scale, "{f1:?} {f2:?}");
    assert!((f1[2] - f2[2]).abs() <= 1e-8 * scale, "{f1:?} {f2:?}");
    assert_eq!(r.contact_nodes.finger1.len(), r.contact_nodes.finger2.len());
    for s in &r.steps {
        assert_eq!(s.contacts[0], s.contacts[1]);
    }
    // Pulling the body along +y or −y (along the grip axis, onto one finger or the other)
    // are mirror images: the same margin.
    assert_margins(&r);
    let m = r.margins.as_ref().unwrap();
    let (py, ny) = (m.force[2].margin.unwrap(), m.force[3].margin.unwrap());
    assert!((py - ny).abs() <= 1e-6 * py.max(ny), "+y {py} vs −y {ny}");
    let off = pick(
        mirrored_box(),
        &PickupSettings {
            margins: false,
            ..box_settings(0.5)
        },
    );
    assert!(off.margins.is_none());
    assert_eq!(off.squeeze_depth, r.squeeze_depth);
}

/// An object dropped in a random orientation comes to rest on a facet of its hull that
/// contains the projection of its centre of mass, and settles there: the table carries the
/// weight and the body stays put.
#[test]
fn a_body_in_a_random_orientation_comes_to_rest_on_a_facet() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let preset = softgrasp_grasp::objects::preset("tomato").unwrap();
    for _ in 0..3 {
        let mut mesh = preset.mesh(None).unwrap();
        // a random proper rotation (axis, angle)
        let axis: [f64; 3] = [
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
        ];
        let l = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
        let k = [axis[0] / l, axis[1] / l, axis[2] / l];
        let th: f64 = rng.gen_range(0.0..std::f64::consts::PI);
        let (c, s) = (th.cos(), th.sin());
        let r = [
            [
                c + k[0] * k[0] * (1.0 - c),
                k[0] * k[1] * (1.0 - c) - k[2] * s,
                k[0] * k[2] * (1.0 - c) + k[1] * s,
            ],
            [
                k[1] * k[0] * (1.0 - c) + k[2] * s,
                c + k[1] * k[1] * (1.0 - c),
                k[1] * k[2] * (1.0 - c) - k[0] * s,
            ],
            [
                k[2] * k[0] * (1.0 - c) - k[1] * s,
                k[2] * k[1] * (1.0 - c) + k[0] * s,
                c + k[2] * k[2] * (1.0 - c),
            ],
        ];
        let com = center_of_mass(&mesh);
        rest::rotate_onto_table(&mut mesh, &r, com);
        let body = Body {
            name: "tomato".into(),
            mesh,
            material: preset.material,
            friction: Some(preset.friction_finger),
        };
        let s = PickupSettings::default();
        let setup = PickupSetup::from_body(body, &s).unwrap();
        let m = &setup.mesh;
        let t = setup.rest.facet.triangle;
        assert!(
            t.iter().all(|&n| m.nodes[n][2] == 0.0),
            "facet on the table"
        );
        assert!(
            m.nodes.iter().all(|p| p[2] >= 0.0),
            "nothing below the table"
        );
        // the centre of mass projects into the contact triangle (barycentric ≥ 0)
        let c = center_of_mass(m);
        let p = |i: usize| m.nodes[t[i]];
        let area = |a: [f64; 3], b: [f64; 3], q: [f64; 2]| {
            (b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0])
        };
        let tot = area(p(0), p(1), [p(2)[0], p(2)[1]]);
        for i in 0..3 {
            let bi = area(p((i + 1) % 3), p((i + 2) % 3), [c[0], c[1]]) / tot;
            assert!(bi >= 0.0, "barycentric {bi}");
        }
        // and it settles there
        let mut run = Run::new(setup.problem(&s).engine().unwrap(), setup.roles()).unwrap();
        for k in 0..2 {
            run.step(softgrasp_contact::Step::SetEnabled {
                obstacle: k,
                enabled: false,
            })
            .unwrap();
        }
        let r = drivers::settle(&mut run).unwrap();
        assert_eq!(r.status, Status::Completed);
        let w = drivers::total_load(&run.eng);
        let table = run.eng.obstacle_force(&run.st, pickup::TABLE);
        assert!((table + w).norm() <= 1e-9 * w.norm());
        if let Err(e) = run.worst.within_spec() {
            panic!("settle: {e}");
        }
    }
}

/// The dumped problem of a pickup replays the same events and ends with the fingers carrying
/// the weight.
#[test]
fn the_pickup_script_replays() {
    let s = box_settings(0.5);
    let r = pick(soft_box(1000.0), &s);
    assert!(r.success);
    let prob = r.problem.clone().unwrap();
    let json = softgrasp_contact::AnyProblem::D3(prob.clone())
        .to_json()
        .unwrap();
    let back: softgrasp_contact::AnyProblem = serde_json::from_str(&json).unwrap();
    let softgrasp_contact::AnyProblem::D3(p) = back else {
        unreachable!()
    };
    let rr = p.run().unwrap();
    // the same path: the same events, in the same order
    assert_eq!(rr.events.len(), r.events.len());
    assert!(rr.events.iter().zip(&r.events).all(|(a, b)| *a == b.event));
    let held = rr.obstacle_forces[0] + rr.obstacle_forces[1];
    assert!(
        (held.norm() - r.weight).abs() <= 1e-9 * r.weight,
        "{held:?}"
    );
    assert!(
        rr.active_sets.by_obstacle[2].is_empty(),
        "table contacts left"
    );
}

/// The same input gives the same setup (resting facet, candidates) and the same result, run
/// after run: the exact hull's internal order (hash sets) must not leak into the choice among
/// symmetric facets of equal margin (regression: the orange chose between two mirror-image
/// facets at random and needed 2.5 or 3.0 mm).
#[test]
fn results_are_deterministic() {
    let mut s = PickupSettings::default();
    s.body.object = Some("orange".into());
    let a = PickupSetup::new(&s).unwrap();
    for _ in 0..4 {
        let b = PickupSetup::new(&s).unwrap();
        assert_eq!(a.rest, b.rest);
        assert_eq!(a.candidates, b.candidates);
    }
    let r1 = pickup::run(&a, &s, &mut |_| {}).unwrap();
    let r2 = pickup::run(&PickupSetup::new(&s).unwrap(), &s, &mut |_| {}).unwrap();
    assert_eq!(
        serde_json::to_string(&r1).unwrap(),
        serde_json::to_string(&r2).unwrap()
    );
}

/// Regression (sweep of docs/benchmarks/pickup.md: the orange at μ = 1, R = 10 mm ended in
/// `ModeSearchFailed` in its first lift test): at the onset of gross slip both finger nodes
/// flip to slip, then to stick, and the search cycled. That cycle through a full slip of a
/// finger is the onset of gross slip — a physical outcome — and the orange is lifted.
#[test]
fn gross_slip_onset_in_a_lift_test_is_not_a_breakdown() {
    let mut s = PickupSettings::default();
    s.body.object = Some("orange".into());
    s.mu = Some(1.0);
    let setup = PickupSetup::new(&s).unwrap();
    let r = pickup::run(&setup, &s, &mut |_| {}).unwrap();
    no_breakdown(&r);
    assert_spec(&r);
    assert!(r.success, "{:?}", r.reason);
    assert!(r.steps.iter().any(|st| matches!(
        st.lift_test.as_ref().map(|t| &t.outcome),
        Some(LiftOutcome::GrossSlip { .. })
    )));
}

/// With `rest_shape`, the mesh is taken as a sagged scan on its resting facet: the recovered
/// gravity-free shape is taller (gravity shortened it), keeps the facet on the table, and is
/// picked up.
#[test]
fn rest_shape_recovers_a_taller_shape_and_picks_it_up() {
    let mut s = PickupSettings::default();
    let plain = PickupSetup::new(&s).unwrap();
    s.rest_shape = true;
    let rec = PickupSetup::new(&s).unwrap();
    let top = |m: &softgrasp_mesh::TetMesh| m.nodes.iter().map(|p| p[2]).fold(0.0, f64::max);
    assert!(
        top(&rec.mesh) > top(&plain.mesh),
        "{} vs {}",
        top(&rec.mesh),
        top(&plain.mesh)
    );
    assert!(rec
        .rest
        .facet
        .triangle
        .iter()
        .all(|&n| rec.mesh.nodes[n][2] == 0.0));
    let r = pickup::run(&rec, &s, &mut |_| {}).unwrap();
    assert!(r.success, "{:?}", r.reason);
    assert_spec(&r);
}
