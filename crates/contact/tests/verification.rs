//! Verification of the contact engine against analytic contact mechanics and invariants.
mod support;
use support::*;

use softgrasp_contact::{
    Engine, EventKind, Invariants, Mode, Obstacle, Settings, Shape, Stage, StageResult, State,
    Status,
};
use softgrasp_fem::Material;

/// A small floating block on the table (no fixed node) settling under gravity at angle θ
/// (gravity tilted in the x–z plane); returns (status, table force, weight vector).
fn block_on_incline(
    theta: f64,
    mu: f64,
) -> (Status, [f64; 3], [f64; 3], softgrasp_contact::Invariants) {
    let mesh = feet_block();
    let mat = Material::new(1e6, 0.3, 1000.0).unwrap();
    let g = [9.8 * theta.sin(), 0.0, -9.8 * theta.cos()];
    let body = body_from_mesh(&mesh, &mat, g, |_| [false; 3], |x| x[2] <= 0.001);
    let w: Vec<f64> = body.load.clone();
    let eng = engine(body, vec![table(mu)]);
    let mut st = eng.initial_state();
    eng.reset_energy(&mut st);
    let res = eng.run_stage(&mut st, &Stage::load(1.0));
    let f = eng.obstacle_force(&st, 0);
    let mut wsum = [0.0; 3];
    for (i, x) in w.iter().enumerate() {
        wsum[i % 3] += x;
    }
    if res.status.completed() {
        let fr = eng.full_residual(&st);
        let umax = st.u.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(
            fr < 1e-9,
            "θ = {theta}: full residual {fr:e}, max |u| {umax:e}"
        );
    }
    assert!(
        res.events.iter().all(|e| e.param == 0.0),
        "proportional loading: modes settle at λ = 0⁺"
    );
    (res.status, [f[0], f[1], f[2]], wsum, res.worst)
}

#[test]
fn floating_block_settles_with_table_force_equal_to_weight() {
    let (status, f, w, inv) = block_on_incline(0.0, 0.5);
    assert_eq!(status, Status::Completed);
    for d in 0..3 {
        assert!(
            (f[d] + w[d]).abs() <= 1e-9 * w[2].abs(),
            "axis {d}: table {} vs weight {}",
            f[d],
            w[d]
        );
    }
    assert_invariants(&inv, "settle");
}

/// A spring triangle (three nodes, three edge springs: exactly six rigid modes) standing on
/// a plane tilted by θ (gravity tilted), each node carrying a third of the weight.
fn triangle_on_incline(theta: f64, mu: f64) -> Status {
    use softgrasp_contact::ElasticBody;
    let x = [v3(0.0, 0.0, 0.0), v3(0.03, 0.0, 0.0), v3(0.01, 0.025, 0.0)];
    let trip = spring_triplets(&x, &[(0, 1), (1, 2), (0, 2)], 500.0);
    let w = 0.1;
    let mut load = vec![0.0; 9];
    for i in 0..3 {
        load[3 * i] = w * theta.sin();
        load[3 * i + 2] = -w * theta.cos();
    }
    let body =
        ElasticBody::from_triplets(9, &trip, x.to_vec(), vec![], load, vec![0, 1, 2]).unwrap();
    let eng = engine(body, vec![table(mu)]);
    let mut st = eng.initial_state();
    eng.reset_energy(&mut st);
    let res = eng.run_stage(&mut st, &Stage::load(1.0));
    if res.status.completed() {
        assert_invariants(&res.worst, "triangle");
        let f = eng.obstacle_force(&st, 0);
        assert!(
            (f[0] + 3.0 * w * theta.sin()).abs() < 1e-12
                && (f[2] - 3.0 * w * theta.cos()).abs() < 1e-12
        );
    }
    res.status
}

#[test]
fn body_on_tilted_plane_sticks_below_atan_mu_and_slides_beyond() {
    let mu: f64 = 0.4;
    let theta_c = mu.atan();
    // Spring triangle: the threshold is exactly atan μ; find it by bisection.
    assert_eq!(triangle_on_incline(theta_c - 0.05, mu), Status::Completed);
    let (mut lo, mut hi) = (theta_c - 0.05, theta_c + 0.05);
    assert!(matches!(
        triangle_on_incline(hi, mu),
        Status::Unsupported {
            would: softgrasp_contact::Would::Slide,
            ..
        }
    ));
    while hi - lo > 1e-4 {
        let mid = 0.5 * (lo + hi);
        if triangle_on_incline(mid, mu).completed() {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let found = 0.5 * (lo + hi);
    assert!(
        (found - theta_c).abs() < 1e-3,
        "threshold {found} vs atan μ = {theta_c}"
    );
    // FEM block on four feet: the same threshold (a body cannot slide rigidly while
    // tan θ < μ: the friction it would dissipate exceeds the work of gravity), found by
    // bisection to within 1e-3 rad; partial slip of the feet is allowed below it. (The
    // bracket is asymmetric so that no probe lands on tan θ = μ itself, where the feet would
    // slide without end: the rigid slide needed to align their slip directions grows without
    // bound as tan θ → μ.)
    let (mut lo, mut hi) = (theta_c - 0.0437, theta_c + 0.0291);
    while hi - lo > 5e-4 {
        let mid = 0.5 * (lo + hi);
        let (status, _, _, inv) = block_on_incline(mid, mu);
        if status.completed() {
            assert_invariants(&inv, "incline bisection");
            lo = mid;
        } else {
            assert!(
                matches!(
                    status,
                    Status::Unsupported {
                        would: softgrasp_contact::Would::Slide,
                        ..
                    }
                ),
                "θ = {mid}: {status:?}"
            );
            hi = mid;
        }
    }
    let found = 0.5 * (lo + hi);
    println!("FEM block threshold {found:.6} rad vs atan μ = {theta_c:.6} rad");
    assert!(
        (found - theta_c).abs() < 1e-3,
        "FEM block threshold {found} vs atan μ = {theta_c}"
    );
    let (s_stick, f, w, inv) = block_on_incline(theta_c - 0.05, mu);
    assert_eq!(s_stick, Status::Completed);
    assert_invariants(&inv, "incline stick");
    for d in 0..3 {
        assert!((f[d] + w[d]).abs() <= 1e-9 * w[2].abs(), "axis {d}");
    }
    let (s_slide, _, _, _) = block_on_incline(theta_c + 0.05, mu);
    let Status::Unsupported {
        would: softgrasp_contact::Would::Slide,
        motion: Some(m),
        ..
    } = s_slide
    else {
        panic!("{s_slide:?}")
    };
    // The named motion: down the slope (gravity is tilted toward +x), no turn.
    let t = m.translation;
    let nt = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
    assert!(t[0] / nt > 1.0 - 1e-6 && m.rotation == [0.0; 3], "{m:?}");
}

struct HertzRun {
    a_fem: f64,
    a_hertz: f64,
    delta: f64,
    delta_hertz: f64,
    p: f64,
    events: Vec<softgrasp_contact::Event>,
    max_tangential: f64,
}

/// Rigid sphere (radius R) pressed by δ into a quarter block [0, L]² × [−L, 0] (symmetry
/// planes x = 0, y = 0; bottom fixed), frictionless, mesh graded from size `a_target/cells`.
fn hertz_quarter(cells_per_a: usize, mu: f64) -> HertzRun {
    let r = 0.05;
    let a_t = 0.005;
    let delta = a_t * a_t / r;
    let h0 = a_t / cells_per_a as f64;
    let nu = (1.5 * cells_per_a as f64).ceil() as usize;
    let l = 25.0 * a_t;
    let ratio: f64 = std::env::var("RATIO")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1.45);
    let xs = graded(h0, nu, ratio, l);
    let zs: Vec<f64> = graded(h0, nu, ratio, l).iter().rev().map(|z| -z).collect();
    let mesh = box_tets(&xs, &xs, &zs);
    let (e, nuu) = (1e5, 0.3);
    let mat = Material::new(e, nuu, 1000.0).unwrap();
    let body = body_from_mesh(
        &mesh,
        &mat,
        [0.0, 0.0, 0.0],
        |x| {
            if x[2] <= -l + 1e-12 {
                [true; 3]
            } else {
                [x[0] == 0.0, x[1] == 0.0, false]
            }
        },
        |x| x[2] == 0.0 && (x[0] * x[0] + x[1] * x[1]).sqrt() <= 1.6 * a_t,
    );
    let sphere = Obstacle {
        name: "indenter".into(),
        shape: Shape::Sphere {
            center: v3(0.0, 0.0, r),
            radius: r,
        },
        friction: mu,
        group: Some(0),
    };
    let eng = engine(body, vec![sphere]);
    let mut st = eng.initial_state();
    eng.reset_energy(&mut st);
    let res = eng.run_stage(&mut st, &Stage::translate(vec![v3(0.0, 0.0, -1.0)], delta));
    assert_eq!(res.status, Status::Completed);
    assert_invariants(&res.worst, "hertz");
    assert!(eng.full_residual(&st) < 1e-9);
    // Quarter model: nodal forces on the symmetry planes are already halved by their
    // tributary areas, so the full load is 4 Σ f_z.
    let (mut p, mut m2, mut tmax) = (0.0, 0.0, 0.0f64);
    for (a, c) in st.contacts.iter().enumerate() {
        if c.mode == Mode::Free {
            continue;
        }
        let x = eng.body.x0[a];
        let rr = x[0] * x[0] + x[1] * x[1];
        p -= c.force[2];
        m2 -= c.force[2] * rr;
        let n = eng.obstacles[0].normal(&eng.position(&st, a), &st.offsets[0]);
        tmax = tmax.max((c.force - n * c.force.dot(&n)).norm());
    }
    // Second moment of the Hertz pressure: ∫ p r² dA / ∫ p dA = 2 a² / 5.
    let a_fem = (2.5 * m2 / p).sqrt();
    let p_full = 4.0 * p;
    let estar = e / (1.0 - nuu * nuu);
    let a_hertz = (3.0 * p_full * r / (4.0 * estar)).cbrt();
    // The block is fixed at depth L instead of extending to infinity: the half-space approach
    // also contains the Boussinesq displacement of the axis point at depth L,
    // u_z = P (1 + ν)(3 − 2ν) / (2π E L), which the fixed base suppresses; add it back.
    let u_base = p_full * (1.0 + nuu) * (3.0 - 2.0 * nuu) / (2.0 * std::f64::consts::PI * e * l);
    HertzRun {
        a_fem,
        a_hertz,
        delta: delta + u_base,
        delta_hertz: a_hertz * a_hertz / r,
        p: p_full,
        events: res.events,
        max_tangential: tmax / p,
    }
}

#[test]
#[ignore = "study: prints the Hertz errors over refinements (slow); run with --ignored --nocapture"]
fn hertz_study() {
    for c in [4usize, 6] {
        let t = std::time::Instant::now();
        let h = hertz_quarter(c, 0.0);
        eprintln!(
            "cells/a {c}: P {:.4e} a_fem {:.4e} a_H {:.4e} ({:+.2}%) δ {:.4e} δ_H {:.4e} ({:+.2}%) events {} t {:.2}s",
            h.p, h.a_fem, h.a_hertz, 100.0 * (h.a_fem / h.a_hertz - 1.0), h.delta, h.delta_hertz,
            100.0 * (h.delta / h.delta_hertz - 1.0), h.events.len(), t.elapsed().as_secs_f64()
        );
    }
}

#[test]
fn hertz_frictionless_indentation_converges_to_the_analytic_contact() {
    let mut errs = Vec::new();
    for c in [3usize, 6] {
        let h = hertz_quarter(c, 0.0);
        let ea = (h.a_fem / h.a_hertz - 1.0).abs();
        let ed = (h.delta / h.delta_hertz - 1.0).abs();
        errs.push((ea, ed));
        // Frictionless: no tangential force, only new contacts, a growing contact set.
        assert!(
            h.max_tangential < 1e-12,
            "tangential force {:e} P",
            h.max_tangential
        );
        assert!(!h.events.is_empty());
        assert!(
            h.events.iter().all(|e| e.kind == EventKind::A),
            "non-A event in a monotone indentation"
        );
        assert!(h.events.windows(2).all(|w| w[0].param <= w[1].param));
    }
    let (fine_a, fine_d) = errs[1];
    assert!(
        fine_a < 0.05 && fine_d < 0.05,
        "finest mesh: a error {fine_a:.4}, δ error {fine_d:.4}"
    );
    assert!(
        errs[1].0 < errs[0].0 && errs[1].1 < errs[0].1,
        "errors must shrink: {errs:?}"
    );
}

/// Cattaneo–Mindlin on a half model (symmetry plane y = 0): frictionless indentation, then
/// friction μ and a tangential translation of the sphere along +x.
fn mindlin(dt: f64, to_gross: bool) -> (f64, f64, f64, f64, Status) {
    let r = 0.05;
    let a_t = 0.005;
    let delta = a_t * a_t / r;
    let cpa = 5usize;
    let h0 = a_t / cpa as f64;
    let l = 15.0 * a_t;
    let xs = graded_sym(h0, 8, 1.45, l);
    let ys = graded(h0, 8, 1.45, l);
    let zs: Vec<f64> = graded(h0, 8, 1.45, l).iter().rev().map(|z| -z).collect();
    let mesh = box_tets(&xs, &ys, &zs);
    let (e, nu, mu) = (1e5, 0.3, 0.3);
    let mat = Material::new(e, nu, 1000.0).unwrap();
    let body = body_from_mesh(
        &mesh,
        &mat,
        [0.0; 3],
        |x| {
            if x[2] <= -l + 1e-12 {
                [true; 3]
            } else {
                [false, x[1] == 0.0, false]
            }
        },
        |x| x[2] == 0.0 && (x[0] * x[0] + x[1] * x[1]).sqrt() <= 1.5 * a_t,
    );
    let sphere = indenter(r);
    let mut eng = engine(body, vec![sphere]);
    let mut st = eng.initial_state();
    eng.reset_energy(&mut st);
    let r1 = eng.run_stage(&mut st, &Stage::translate(vec![v3(0.0, 0.0, -1.0)], delta));
    assert_eq!(r1.status, Status::Completed);
    assert_invariants(&r1.worst, "mindlin normal");
    // Contact radius of this mesh from the pressure's second moment (as in the Hertz test).
    let (mut p, mut m2) = (0.0, 0.0);
    for (k, c) in st.contacts.iter().enumerate() {
        let x = eng.body.x0[k];
        p -= c.force[2];
        m2 -= c.force[2] * (x[0] * x[0] + x[1] * x[1]);
    }
    let a = (2.5 * m2 / p).sqrt();
    eng.set_friction(0, mu, &mut st).unwrap();
    let mut stage = Stage::translate(vec![v3(1.0, 0.0, 0.0)], dt);
    if to_gross {
        stage.stop_on_gross_slip = vec![0];
    }
    let r2 = eng.run_stage(&mut st, &stage);
    assert_invariants(&r2.worst, "mindlin tangential");
    let wscale: f64 = st.energy.obstacle_work.iter().map(|w| w.abs()).sum();
    eprintln!(
        "dissipation {:e} min segment {:e} work {:e}",
        st.energy.dissipation, st.energy.min_segment_dissipation, wscale
    );
    assert!(st.energy.dissipation >= 0.0 && st.energy.min_segment_dissipation >= -1e-9 * wscale);
    let f = eng.obstacle_force(&st, 0);
    let (q, pn) = (f[0], f[2].abs());
    // Stick area from the nodal tributary areas (uniform spacing h0 near the contact; half on y = 0).
    let mut area = 0.0;
    for (k, c) in st.contacts.iter().enumerate() {
        if matches!(c.mode, Mode::Stick { .. }) {
            let x = eng.body.x0[k];
            area += if x[1] == 0.0 { 0.5 * h0 * h0 } else { h0 * h0 };
        }
    }
    let c_fem = (2.0 * area / std::f64::consts::PI).sqrt();
    (q / (mu * pn), a, c_fem, pn, r2.status)
}

#[test]
fn cattaneo_mindlin_stick_radius_and_gross_slip() {
    let (ratio, a, c_fem, _p, status) = mindlin(7e-5, false);
    assert_eq!(status, Status::Completed);
    assert!(ratio > 0.25 && ratio < 0.8, "Q/μP = {ratio}");
    let c = a * (1.0 - ratio).cbrt();
    assert!(
        (c_fem / c - 1.0).abs() < 0.10,
        "stick radius {c_fem:.4e} vs Mindlin {c:.4e} (Q/μP {ratio:.3}, a {a:.4e})"
    );
    // Keep pulling: gross slip (every contact slipping) exactly when Q reaches μP.
    let (ratio, _, _, _, status) = mindlin(1e-3, true);
    assert!(matches!(status, Status::Stopped { .. }), "{status:?}");
    assert!(
        ratio > 0.99 && ratio <= 1.0 + 1e-9,
        "Q/μP at gross slip = {ratio}"
    );
}

/// A sphere (R = 50 mm) pressed frictionlessly into a graded block to the Hertz radius
/// a = 5 mm (h0 = a/3 near the contact), then given μ = 0.3: the half model (symmetry plane
/// y = 0) or the full block. Returns the engine and the indented state.
fn indented_block(full: bool, settings: Settings) -> (Engine<3>, State<3>) {
    let (r, a_t) = (0.05, 0.005);
    let delta = a_t * a_t / r;
    let h0 = a_t / 3.0;
    let l = 8.0 * a_t;
    let xs = graded_sym(h0, 5, 1.6, l);
    let ys = if full {
        xs.clone()
    } else {
        graded(h0, 5, 1.6, l)
    };
    let zs: Vec<f64> = graded(h0, 5, 1.6, l).iter().rev().map(|z| -z).collect();
    let mesh = box_tets(&xs, &ys, &zs);
    let mat = Material::new(1e5, 0.3, 1000.0).unwrap();
    let body = body_from_mesh(
        &mesh,
        &mat,
        [0.0; 3],
        |x| {
            if x[2] <= -l + 1e-12 {
                [true; 3]
            } else {
                [false, !full && x[1] == 0.0, false]
            }
        },
        |x| x[2] == 0.0 && (x[0] * x[0] + x[1] * x[1]).sqrt() <= 1.5 * a_t,
    );
    let mut eng = Engine::new(body.condense().unwrap(), vec![indenter(r)], settings).unwrap();
    let mut st = eng.initial_state();
    eng.reset_energy(&mut st);
    let r1 = eng.run_stage(&mut st, &Stage::translate(vec![v3(0.0, 0.0, -1.0)], delta));
    assert_eq!(r1.status, Status::Completed);
    eng.set_friction(0, 0.3, &mut st).unwrap();
    (eng, st)
}

/// Small frictional sphere-on-block drag (half model): a tangential translation into partial
/// slip after [`indented_block`], with the given settings.
fn small_drag(settings: Settings) -> (Engine<3>, State<3>, StageResult<3>) {
    let (eng, mut st) = indented_block(false, settings);
    let r2 = eng.run_stage(&mut st, &Stage::translate(vec![v3(1.0, 0.0, 0.0)], 4e-5));
    (eng, st, r2)
}

/// The homotopy fallback of the slip-angle Newton (Newton capped at one iteration, so it
/// "fails" on every slipping step) reproduces the Newton path: same events, same state to
/// 1e-9, invariants hold; with the default settings Newton never needs the fallback.
#[test]
fn homotopy_fallback_reproduces_the_newton_slip_path() {
    let (eng, st_n, r_n) = small_drag(Settings::default());
    let forced = Settings {
        max_direction_iterations: 1,
        ..Settings::default()
    };
    let (_, st_h, r_h) = small_drag(forced);
    assert_eq!(r_n.status, Status::Completed);
    assert_eq!(r_h.status, Status::Completed);
    assert_invariants(&r_n.worst, "newton drag");
    assert_invariants(&r_h.worst, "homotopy drag");
    let n_slip = st_n
        .contacts
        .iter()
        .filter(|c| matches!(c.mode, Mode::Slip { .. }))
        .count();
    assert!(n_slip > 0, "the drag must reach partial slip");
    assert_eq!(r_n.homotopy_fallbacks + r_n.homotopy_failures, 0);
    assert!(r_h.homotopy_fallbacks > 0, "{r_h:?}");
    let modes = |s: &State<3>| s.contacts.iter().map(|c| c.mode).collect::<Vec<_>>();
    assert_eq!(modes(&st_n), modes(&st_h));
    let us = st_n.u.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let du = st_n
        .u
        .iter()
        .zip(&st_h.u)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    let fs = st_n
        .contacts
        .iter()
        .fold(0.0f64, |m, c| m.max(c.force.amax()));
    let df = st_n
        .contacts
        .iter()
        .zip(&st_h.contacts)
        .fold(0.0f64, |m, (a, b)| m.max((a.force - b.force).amax()));
    eprintln!(
        "slip nodes {n_slip}, fallbacks {} (failures {}), events {} vs {}, |Δu|/|u| {:e}, |ΔR|/|R| {:e}",
        r_h.homotopy_fallbacks,
        r_h.homotopy_failures,
        r_n.events.len(),
        r_h.events.len(),
        du / us,
        df / fs
    );
    assert!(du <= 1e-9 * us && df <= 1e-9 * fs);
    let _ = eng;
    // Above `homotopy_max_unknowns` the fallback is not tried (the step is shortened at
    // once, as after a failed try). Over the drag's first two events with the same forced
    // Newton: tries under the default cap, none with the cap at 0.
    let tries = |cap: usize| {
        let forced = Settings {
            max_direction_iterations: 1,
            ..Settings::default()
        };
        let (mut eng, mut st) = indented_block(false, forced);
        eng.settings.homotopy_max_unknowns = cap;
        eng.settings.max_events = 2;
        let r = eng.run_stage(&mut st, &Stage::translate(vec![v3(1.0, 0.0, 0.0)], 4e-5));
        r.homotopy_fallbacks + r.homotopy_failures
    };
    assert!(tries(Settings::default().homotopy_max_unknowns) > 0);
    let r_c = tries(0);
    assert_eq!(r_c, 0);
}

/// A rigid circle (cylinder, radius R = 50 mm) above a plane-stress block (E = 1e5 Pa,
/// ν = 0.3, 10 mm thick, fixed base, graded towards the contact with `cells_per_b` uniform
/// cells per 2 mm): a half model (symmetry line x = 0, candidates 0 ≤ x ≤ 4 mm) or the full
/// block (candidates |x| ≤ 4 mm), indented frictionlessly by δ = b_t²/R (b_t = 2 mm). Returns
/// the engine, the indented state, the indentation's invariants, the cell size h0 and the
/// thickness.
fn indented_cylinder(
    cells_per_b: usize,
    full: bool,
) -> (Engine<2>, softgrasp_contact::State<2>, Invariants, f64, f64) {
    use softgrasp_contact::nalgebra::Vector2;
    use softgrasp_mesh::TriMesh;
    let (r, b_t, thick, e) = (0.05, 0.002, 0.01, 1e5);
    let h0 = b_t / cells_per_b as f64;
    let l = 25.0 * b_t;
    let xs = if full {
        graded_sym(h0, 2 * cells_per_b, 1.3, l)
    } else {
        graded(h0, 2 * cells_per_b, 1.3, l)
    };
    let ys: Vec<f64> = graded(h0, 2 * cells_per_b, 1.3, l)
        .iter()
        .rev()
        .map(|y| -y)
        .collect();
    let (nx, ny) = (xs.len(), ys.len());
    let id = |i: usize, j: usize| j * nx + i;
    let mut nodes = Vec::new();
    for y in &ys {
        for x in &xs {
            nodes.push([*x, *y]);
        }
    }
    let mut tris = Vec::new();
    for j in 0..ny - 1 {
        for i in 0..nx - 1 {
            tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    let mesh = TriMesh { nodes, tris };
    let mat = Material::new(e, 0.3, 1000.0).unwrap();
    let k = softgrasp_fem::assembly::assemble_stiffness_2d(&mesh, &mat, thick).unwrap();
    let mut fixed = Vec::new();
    let mut candidates = Vec::new();
    for (i, p) in mesh.nodes.iter().enumerate() {
        if p[1] <= -l + 1e-12 {
            fixed.extend([2 * i, 2 * i + 1]);
        } else if !full && p[0] == 0.0 {
            fixed.push(2 * i);
        }
        if p[1] == 0.0 && p[0].abs() <= 2.0 * b_t {
            candidates.push(i);
        }
    }
    let body = softgrasp_contact::ElasticBody::<2> {
        stiffness: k,
        positions: mesh
            .nodes
            .iter()
            .map(|p| Vector2::new(p[0], p[1]))
            .collect(),
        fixed_dofs: fixed,
        load: vec![0.0; 2 * mesh.nodes.len()],
        candidates,
    };
    let circle = Obstacle {
        name: "cylinder".into(),
        shape: Shape::Sphere {
            center: Vector2::new(0.0, r),
            radius: r,
        },
        friction: 0.0,
        group: Some(0),
    };
    let eng = Engine::new(body.condense().unwrap(), vec![circle], Settings::default()).unwrap();
    let mut st = eng.initial_state();
    eng.reset_energy(&mut st);
    let res = eng.run_stage(
        &mut st,
        &Stage::translate(vec![Vector2::new(0.0, -1.0)], b_t * b_t / r),
    );
    assert_eq!(res.status, Status::Completed);
    (eng, st, res.worst, h0, thick)
}

/// 2D Hertz: a rigid circle (cylinder, radius R) pressed frictionlessly into a plane-stress
/// block (half model, symmetry line x = 0, fixed base). Returns (FEM half-width from the
/// pressure's second moment, Hertz half-width `√(4 P' R / (π E))` at the measured force per
/// thickness P', and the stage's invariants).
fn hertz_cylinder(cells_per_b: usize) -> (f64, f64, Invariants) {
    let (r, e) = (0.05, 1e5);
    let (eng, st, worst, _, thick) = indented_cylinder(cells_per_b, false);
    // Half model: full force = 2 Σ R_y; second moment ∫x²p / ∫p = Σ x² R_y / Σ R_y = b²/4.
    let (mut p, mut m2) = (0.0, 0.0);
    for (a, c) in st.contacts.iter().enumerate() {
        let x = eng.body.x0[a][0];
        p -= c.force[1];
        m2 -= c.force[1] * x * x;
    }
    let b_fem = 2.0 * (m2 / p).sqrt();
    let p_per_thickness = 2.0 * p / thick;
    let b_hertz = (4.0 * p_per_thickness * r / (std::f64::consts::PI * e)).sqrt();
    (b_fem, b_hertz, worst)
}

#[test]
fn hertz_cylinder_plane_stress_half_width_converges() {
    let mut errs = Vec::new();
    for c in [4usize, 8, 16] {
        let (b, bh, inv) = hertz_cylinder(c);
        assert_invariants(&inv, "hertz cylinder");
        let err = (b / bh - 1.0).abs();
        eprintln!("cells per b_t {c}: b_fem {b:.5e}, b_hertz {bh:.5e}, rel. error {err:.4}");
        assert!(err < 0.10, "{c} cells: half-width error {err}");
        errs.push(err);
    }
    // Plane strain (E* = E/(1 − ν²)) would give a b about 5 % smaller: the finest mesh must tell them apart.
    assert!(errs[2] < 0.03, "finest mesh: half-width error {}", errs[2]);
    assert!(
        errs.windows(2).all(|w| w[1] < w[0]),
        "error must shrink: {errs:?}"
    );
}

/// An L-shaped drag (full model): indentation, μ = 0.3, a pull along x into partial slip, then
/// a pull along y, so that every slip direction in the slip annulus turns by up to 90°.
/// Returns the final sphere force, the dissipation and the number of segments.
fn l_drag(max_slip_turn: f64) -> ([f64; 3], f64, usize) {
    let settings = Settings {
        max_slip_turn,
        ..Settings::default()
    };
    let (eng, mut st) = indented_block(true, settings);
    let mut segments = 0;
    for dir in [v3(1.0, 0.0, 0.0), v3(0.0, 1.0, 0.0)] {
        let r = eng.run_stage(&mut st, &Stage::translate(vec![dir], 6e-5));
        assert_eq!(r.status, Status::Completed, "turn {max_slip_turn}");
        assert_invariants(&r.worst, "L drag");
        assert!(r.worst.dissipation >= 0.0);
        segments += r.segments;
    }
    let f = eng.obstacle_force(&st, 0);
    ([f[0], f[1], f[2]], st.energy.dissipation, segments)
}

/// The 3D slip path converges as the turn limit shrinks (implicit slip directions, first
/// order): the errors of the final tangential force and of the dissipation against a 4× finer
/// limit fall with the limit, and the default limit is close to the finest.
#[test]
fn slip_path_converges_with_the_turn_limit() {
    let runs: Vec<_> = [0.2, 0.05, 0.0125].iter().map(|&t| l_drag(t)).collect();
    let (f_ref, d_ref, _) = runs[2];
    let tang = |f: [f64; 3]| (f[0] * f[0] + f[1] * f[1]).sqrt();
    let err_f: Vec<f64> = runs[..2]
        .iter()
        .map(|(f, _, _)| {
            ((f[0] - f_ref[0]).powi(2) + (f[1] - f_ref[1]).powi(2)).sqrt() / tang(f_ref)
        })
        .collect();
    let err_d: Vec<f64> = runs[..2]
        .iter()
        .map(|(_, d, _)| (d - d_ref).abs() / d_ref)
        .collect();
    for (t, (f, d, s)) in [0.2, 0.05, 0.0125].iter().zip(&runs) {
        println!("turn {t}: force {f:?} N, dissipation {d:e} J, {s} segments");
    }
    println!("errors vs 0.0125 rad: force {err_f:?}, dissipation {err_d:?}");
    assert!(runs[1].2 > runs[0].2, "a smaller limit takes more steps");
    assert!(err_f[1] < err_f[0] && err_d[1] < err_d[0]);
    assert!(
        err_f[1] < 1e-2 && err_d[1] < 1e-2,
        "default limit: {err_f:?} {err_d:?}"
    );
}

/// Planar (plane stress) Cattaneo–Mindlin for a rigid cylinder: after a frictionless
/// indentation to the Hertz half-width b, μ = 0.3 and the cylinder moves along x in small
/// stages. Returns, for each stage end, (Q/μP, stick half-width from the nodes, b from the
/// pressure's second moment), and the final status.
fn mindlin_cylinder(cells_per_b: usize, stages: usize, dx: f64) -> (Vec<(f64, f64, f64)>, Status) {
    use softgrasp_contact::nalgebra::Vector2;
    let mu = 0.3;
    let (mut eng, mut st, worst, h0, _) = indented_cylinder(cells_per_b, true);
    assert_invariants(&worst, "cylinder normal");
    // b from the pressure's second moment ∫x²p / ∫p = b²/4.
    let (mut p, mut m2) = (0.0, 0.0);
    for (a, c) in st.contacts.iter().enumerate() {
        let x = eng.body.x0[a][0];
        p -= c.force[1];
        m2 -= c.force[1] * x * x;
    }
    let b = 2.0 * (m2 / p).sqrt();
    eng.set_friction(0, mu, &mut st).unwrap();
    let mut out = Vec::new();
    let mut status = Status::Completed;
    for _ in 0..stages {
        let mut stage = Stage::translate(vec![Vector2::new(1.0, 0.0)], dx);
        stage.stop_on_gross_slip = vec![0];
        let r2 = eng.run_stage(&mut st, &stage);
        assert_invariants(&r2.worst, "cylinder tangential");
        let work: f64 = st.energy.obstacle_work.iter().map(|w| w.abs()).sum();
        assert!(
            st.energy.dissipation >= -1e-9 * work,
            "dissipation {:e} (work {work:e})",
            st.energy.dissipation
        );
        let f = eng.obstacle_force(&st, 0);
        let (q, pn) = (-f[0], f[1].abs());
        // Stick half-width: half the extent of the sticking nodes, each node standing for a
        // cell width h0 (the zone may be off-centre: a rigid cylinder on a compressible body
        // couples the normal and tangential tractions).
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (a, c) in st.contacts.iter().enumerate() {
            if matches!(c.mode, Mode::Stick { .. }) {
                lo = lo.min(eng.body.x0[a][0]);
                hi = hi.max(eng.body.x0[a][0]);
            }
        }
        let c_fem = if hi >= lo { 0.5 * (hi - lo + h0) } else { 0.0 };
        out.push((q.abs() / (mu * pn), c_fem, b));
        status = r2.status;
        if !status.completed() {
            break;
        }
    }
    (out, status)
}

/// 2D friction with partial slip (events C, slip directions as signs): the stick zone of a
/// rigid cylinder under a tangential load Q < μP has the half-width c = b (1 − Q/μP)^{1/2}
/// (Cattaneo–Mindlin for line contact) within 10 % of b (the mesh has ~5.4 cells per b, so
/// that is about half a cell) for 0.2 < Q/μP < 0.9; the cylinder slides as a whole (every
/// contact slipping) only when Q reaches μP (0.99 < Q/μP ≤ 1: the normals of a curved contact
/// tilt the global force components by O(x/R)).
#[test]
fn planar_cattaneo_mindlin_stick_zone_and_gross_slip() {
    let (rows, status) = mindlin_cylinder(8, 30, 4e-6);
    let mut checked = 0;
    for &(ratio, c_fem, b) in &rows {
        let c_th = b * (1.0 - ratio.min(1.0)).sqrt();
        println!("Q/μP {ratio:.4}: stick half-width {c_fem:.4e} vs {c_th:.4e} (b = {b:.4e})");
        if ratio > 0.2 && ratio < 0.9 {
            assert!(
                (c_fem - c_th).abs() <= 0.1 * b,
                "Q/μP = {ratio}: c = {c_fem} vs {c_th}"
            );
            checked += 1;
        }
        assert!(ratio <= 1.0 + 1e-9, "tangential load beyond μP: {ratio}");
    }
    assert!(checked >= 3, "too few partial-slip states: {rows:?}");
    let last = rows.last().expect("stages").0;
    assert!(
        matches!(status, Status::Stopped { .. }) && last > 0.99,
        "gross slip at Q/μP = {last}: {status:?}"
    );
}
