//! A full-length extra load on the whole body ([`Engine::set_body_load`]): condensed onto
//! the candidates with its interior couplings, so displacements, strain energy, load work and
//! residuals are those of the full model.
mod support;
use support::*;

use softgrasp_contact::{Engine, Stage, State, Status};

/// A floating 4 × 4 × 2 cm block on four corner feet, gravity along −z.
fn block(mu: f64) -> Engine<3> {
    let mesh = feet_block();
    floating_on_table(&mesh, 1e6, mu, 0.001)
}

/// `½ uᵀ K u` straight from the full stiffness and the recovered displacement.
fn direct_strain_energy(eng: &Engine<3>, st: &State<3>) -> f64 {
    let u = eng.full_displacement(st);
    let k = eng.body.stiffness.as_ref();
    let cp = k.symbolic().col_ptr();
    let ri = k.symbolic().row_idx();
    let v = k.val();
    let mut e = 0.0;
    for j in 0..u.len() {
        for p in cp[j]..cp[j + 1] {
            e += 0.5 * u[ri[p]] * v[p] * u[j];
        }
    }
    e
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
}

/// Gravity applied as a body load and ramped by β is the reference load ramped by λ: same
/// forces, displacements and strain energy, and the energy balance holds with the interior
/// coupling κ_ee.
#[test]
fn gravity_as_a_body_load_equals_the_load_factor_path() {
    let eng = block(0.5);
    let mut by_lambda = eng.initial_state();
    eng.reset_energy(&mut by_lambda);
    let r = eng.run_stage(&mut by_lambda, &Stage::load(1.0));
    assert_eq!(r.status, Status::Completed);

    let mut by_beta = eng.initial_state();
    let g = eng.body.load.clone();
    eng.set_body_load(&mut by_beta, &g).unwrap();
    eng.reset_energy(&mut by_beta);
    let r2 = eng.run_stage(&mut by_beta, &Stage::extra(1.0));
    assert_eq!(r2.status, Status::Completed);
    assert_invariants(&r2.worst, "body-load ramp");
    assert!((by_beta.extra_factor - 1.0).abs() < 1e-12);

    let fs = by_lambda
        .contacts
        .iter()
        .fold(0.0f64, |m, c| m.max(c.force.amax()));
    for (a, b) in by_lambda.contacts.iter().zip(&by_beta.contacts) {
        assert_eq!(a.mode, b.mode);
        assert!((a.force - b.force).amax() <= 1e-9 * fs);
    }
    let ua = eng.full_displacement(&by_lambda);
    let ub = eng.full_displacement(&by_beta);
    let umax = ua.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let du = ua
        .iter()
        .zip(&ub)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(
        du <= 1e-9 * umax,
        "displacements differ by {du:e} of {umax:e}"
    );
    let (ea, eb) = (eng.strain_energy(&by_lambda), eng.strain_energy(&by_beta));
    assert!(rel(ea, eb) < 1e-9, "strain energy {ea:e} vs {eb:e}");
    assert!(rel(eb, direct_strain_energy(&eng, &by_beta)) < 1e-9);
    assert!(eng.full_residual(&by_beta) < 1e-9);
}

/// A sideways body load on the settled block (gravity at λ = 1, the pull ramped by β): the
/// table carries weight and pull (resultant 1e-9), the strain energy from condensed data
/// (with the cross coupling κ_fe) equals ½ uᵀ K u of the full model, and the energy balance
/// holds; beyond μ the block slides away.
#[test]
fn a_sideways_body_pull_is_carried_by_the_table_until_it_slides() {
    let eng = block(0.5);
    let mut st = eng.initial_state();
    eng.reset_energy(&mut st);
    assert_eq!(
        eng.run_stage(&mut st, &Stage::load(1.0)).status,
        Status::Completed
    );
    // Per unit β: 0.3 of each node's weight along +x (a body force, not a nodal pull).
    let pull = weight_pull(&eng, 0.3, 0.0);
    eng.set_body_load(&mut st, &pull).unwrap();
    let r = eng.run_stage(&mut st, &Stage::extra(1.0));
    assert_eq!(r.status, Status::Completed, "{:?}", r.status);
    assert_invariants(&r.worst, "sideways pull");
    let weight: f64 = eng.body.load.iter().skip(2).step_by(3).sum();
    let f = eng.obstacle_force(&st, 0);
    assert!(
        (f[0] + 0.3 * weight.abs()).abs() <= 1e-9 * weight.abs(),
        "{f:?}"
    );
    assert!((f[2] + weight).abs() <= 1e-9 * weight.abs(), "{f:?}");
    let e = eng.strain_energy(&st);
    assert!(rel(e, direct_strain_energy(&eng, &st)) < 1e-9);
    assert!(eng.full_residual(&st) < 1e-9);
    // Pull on to 0.8 of the weight: past μ = 0.5 the block slides (a physical outcome).
    let r = eng.run_stage(&mut st, &Stage::extra(1.7));
    assert!(
        matches!(r.status, Status::Unsupported { .. }),
        "{:?}",
        r.status
    );
    let beta = st.extra_factor;
    assert!(
        (beta * 0.3 - 0.5).abs() < 1e-6,
        "slides at a pull of {} weights, μ = 0.5",
        beta * 0.3
    );
}

/// A body load cannot replace an extra load that acts; the step checks its length.
#[test]
fn a_body_load_is_checked() {
    let eng = block(0.5);
    let mut st = eng.initial_state();
    let e = eng.set_body_load(&mut st, &[1.0, 2.0]).unwrap_err();
    assert!(e.to_string().contains("length"), "{e}");
    let mut bad = eng.body.load.clone();
    bad[4] = f64::NAN;
    let e = eng.set_body_load(&mut st, &bad).unwrap_err();
    assert!(e.to_string().contains("entry 4"), "{e}");
    let g = eng.body.load.clone();
    eng.set_body_load(&mut st, &g).unwrap();
    st.extra_factor = 0.5;
    let e = eng.set_body_load(&mut st, &g).unwrap_err();
    assert!(e.to_string().contains("extra load acts"), "{e}");
}

/// A flat block pulled sideways along x by a body force past μ W: every base node slips at
/// 0.97 of the limit, and the path reaches the limit point at a pull of exactly μ W, where the
/// slip per unit load diverges. The stage ends there as `Unsupported` (the block slides away,
/// the motion named a translation along the pull)
/// with every state on the path within the SPEC §7 bounds. (Regression: steps were accepted at
/// an equilibrium error of 1e-6, so the states crowding the limit point carried a resultant
/// error of 3e-8 and an energy-balance error of 2e-4 into the stage's worst invariants.)
#[test]
fn a_block_pulled_past_mu_w_reaches_the_limit_point_within_spec() {
    let mu = 0.4;
    let eng = flat_block(mu);
    let mut st = eng.initial_state();
    eng.reset_energy(&mut st);
    let r = eng.run_stage(&mut st, &Stage::load(1.0));
    assert_eq!(r.status, Status::Completed, "{:?}", r.status);
    let frac = 0.3;
    let pull = weight_pull(&eng, frac, 0.0);
    eng.set_body_load(&mut st, &pull).unwrap();
    let r = eng.run_stage(&mut st, &Stage::extra(2.0));
    let Status::Unsupported {
        motion: Some(m), ..
    } = r.status
    else {
        panic!("{:?}", r.status)
    };
    assert_invariants(&r.worst, "pull to the limit point");
    // every base node slips: the free motions are the table's plane ones (x, y, turn about z),
    // and the pull along x drives a translation along +x
    assert_eq!(m.free, 3, "{m:?}");
    assert_eq!(m.rotation, [0.0; 3], "{m:?}");
    let t = m.translation;
    let nt = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
    assert!(t[0] / nt > 1.0 - 1e-9, "{m:?}");
    let beta = st.extra_factor;
    assert!(
        (beta * frac - mu).abs() < 1e-5,
        "slides at a pull of {} weights, μ = {mu}",
        beta * frac
    );
}
