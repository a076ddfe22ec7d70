//! The finite increment with every contact mode an unknown (Alart–Curnier semismooth Newton):
//! against the event-driven path where both apply, and on the breakdowns it replaces.
mod support;
use support::*;

use softgrasp_contact::{AnyProblem, Engine, Mode, Settings, Stage, State, Status};
use softgrasp_fem::Material;

/// A floating 4 × 4 × 2 cm block standing on four corner feet on the table, gravity tilted by
/// θ in the x–z plane (as in the verification suite's incline test).
fn block(theta: f64, mu: f64, settings: Settings) -> Engine<3> {
    block_with(theta, mu, settings, |x| x[2] <= 0.001)
}

/// [`block`] with the candidate nodes chosen by `candidate`.
fn block_with(
    theta: f64,
    mu: f64,
    settings: Settings,
    candidate: impl Fn(&[f64; 3]) -> bool,
) -> Engine<3> {
    let mesh = feet_block();
    let mat = Material::new(1e6, 0.3, 1000.0).unwrap();
    let g = [9.8 * theta.sin(), 0.0, -9.8 * theta.cos()];
    let body = body_from_mesh(&mesh, &mat, g, |_| [false; 3], candidate);
    Engine::new(body.condense().unwrap(), vec![table(mu)], settings).unwrap()
}

fn max_force_diff(a: &State<3>, b: &State<3>) -> (f64, f64) {
    let fs = a.contacts.iter().fold(0.0f64, |m, c| m.max(c.force.amax()));
    let df = a
        .contacts
        .iter()
        .zip(&b.contacts)
        .fold(0.0f64, |m, (x, y)| m.max((x.force - y.force).amax()));
    (df, fs)
}

/// Below atan μ the block sticks on its feet under proportional loading, a linear problem:
/// one increment, and four, land on the event-driven state (forces to 1e-9), with the same
/// modes and the invariants of SPEC §7.
#[test]
fn sticking_block_one_increment_equals_the_event_path() {
    let eng = block(0.2, 0.5, Settings::default());
    let mut st_e = eng.initial_state();
    eng.reset_energy(&mut st_e);
    let r_e = eng.run_stage(&mut st_e, &Stage::load(1.0));
    assert_eq!(r_e.status, Status::Completed);
    assert_eq!(r_e.increments, 0, "the event path needs no increment here");
    for n in [1, 4] {
        let mut st_i = eng.initial_state();
        eng.reset_energy(&mut st_i);
        let r_i = eng.run_stage_incremental(&mut st_i, &Stage::load(1.0), n);
        assert_eq!(r_i.status, Status::Completed, "{n} increments");
        assert_eq!(r_i.increments, n);
        assert_invariants(&r_i.worst, "incremental settle");
        let modes = |s: &State<3>| s.contacts.iter().map(|c| c.mode).collect::<Vec<_>>();
        assert_eq!(modes(&st_e), modes(&st_i), "{n} increments");
        let (df, fs) = max_force_diff(&st_e, &st_i);
        assert!(df <= 1e-9 * fs, "{n} increments: |ΔR| {df:e} of {fs:e}");
        // The feet carry the weight: 4 A events, logged in the first increment.
        assert_eq!(r_i.events.len(), 4);
        assert!(r_i.events.iter().all(|e| e.param == r_i.events[0].param));
    }
}

/// Beyond atan μ there is no equilibrium on the table: the event path reports the slide; an
/// increment has no solution and says so (never a "completed" state off equilibrium).
#[test]
fn sliding_block_has_no_increment() {
    let eng = block(0.7, 0.5, Settings::default());
    let mut st = eng.initial_state();
    eng.reset_energy(&mut st);
    let r = eng.run_stage_incremental(&mut st, &Stage::load(1.0), 2);
    assert!(
        matches!(r.status, Status::CorrectorFailed { .. }),
        "{:?}",
        r.status
    );
    let mut st = eng.initial_state();
    let r = eng.run_stage(&mut st, &Stage::load(1.0));
    assert!(
        matches!(r.status, Status::Unsupported { .. }),
        "{:?}",
        r.status
    );
}

/// Frictional drag of a sphere on an indented block (half model with a symmetry plane: fixed
/// candidate dofs) into partial slip, a path-dependent problem: the incremental path, with 2
/// to 32 increments, ends in the event-driven path's modes with its tangential force to 1e-4
/// (both are first-order accurate in the slip direction's turn: the event path's own error
/// is of that order, see docs/contact.md), meets the invariants at every increment, and
/// releases no spurious snap energy on this smooth path.
#[test]
fn incremental_drag_agrees_with_the_event_path() {
    let (r, a_t) = (0.05, 0.005);
    let delta = a_t * a_t / r;
    let h0 = a_t / 3.0;
    let l = 8.0 * a_t;
    let xs = graded_sym(h0, 5, 1.6, l);
    let ys = graded(h0, 5, 1.6, l);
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
                [false, x[1] == 0.0, false]
            }
        },
        |x| x[2] == 0.0 && (x[0] * x[0] + x[1] * x[1]).sqrt() <= 1.5 * a_t,
    );
    let mut eng = Engine::new(
        body.condense().unwrap(),
        vec![indenter(r)],
        Settings::default(),
    )
    .unwrap();
    let mut st0 = eng.initial_state();
    eng.reset_energy(&mut st0);
    let press = Stage::translate(vec![v3(0.0, 0.0, -1.0)], delta);
    let r1 = eng.run_stage(&mut st0, &press);
    assert_eq!(r1.status, Status::Completed);
    // The frictionless indentation is path independent: 3 increments land on it too.
    let mut st_p = eng.initial_state();
    eng.reset_energy(&mut st_p);
    let rp = eng.run_stage_incremental(&mut st_p, &press, 3);
    assert_eq!(rp.status, Status::Completed);
    let (df, fs) = max_force_diff(&st0, &st_p);
    assert!(df <= 1e-8 * fs, "indentation: |ΔR| {df:e} of {fs:e}");
    eng.set_friction(0, 0.3, &mut st0).unwrap();
    let drag = Stage::translate(vec![v3(1.0, 0.0, 0.0)], 4e-5);
    let mut st_e = st0.clone();
    let r_e = eng.run_stage(&mut st_e, &drag);
    assert_eq!(r_e.status, Status::Completed);
    let q_e = eng.obstacle_force(&st_e, 0)[0];
    for n in [2, 8, 32] {
        let mut st_i = st0.clone();
        let r_i = eng.run_stage_incremental(&mut st_i, &drag, n);
        assert_eq!(r_i.status, Status::Completed, "{n} increments");
        assert_invariants(&r_i.worst, "incremental drag");
        let q_i = eng.obstacle_force(&st_i, 0)[0];
        let n_slip = st_i
            .contacts
            .iter()
            .filter(|c| matches!(c.mode, Mode::Slip { .. }))
            .count();
        let n_stick = st_i
            .contacts
            .iter()
            .filter(|c| matches!(c.mode, Mode::Stick { .. }))
            .count();
        eprintln!("{n} increments: Q {q_i:e} vs {q_e:e}, stick {n_stick}, slip {n_slip}");
        assert!(n_slip > 0 && n_stick > 0, "partial slip expected");
        let modes = |s: &State<3>| s.contacts.iter().map(|c| c.mode).collect::<Vec<_>>();
        assert_eq!(modes(&st_i), modes(&st_e), "{n} increments: final modes");
        let err = (q_i - q_e).abs() / q_e.abs();
        assert!(
            err < 1e-4,
            "{n} increments: tangential force off by {err:e}"
        );
        let snap = st_i.energy.snap_dissipation - st0.energy.snap_dissipation;
        let diss = st_i.energy.dissipation - st0.energy.dissipation;
        assert!(
            snap.abs() <= 1e-3 * diss,
            "{n} increments: snap {snap:e} vs dissipation {diss:e}"
        );
    }
}

/// Replays a dumped problem of a stage that broke down once (committed fixture).
fn replay(name: &str) -> softgrasp_contact::RunResult<3> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name);
    let text = std::fs::read_to_string(&path).unwrap();
    let AnyProblem::D3(p) = serde_json::from_str::<AnyProblem>(&text).unwrap() else {
        panic!("3D fixture expected");
    };
    p.run().unwrap()
}

/// Regression (pickup sweep, football preset at a 14.5 mm edge, μ = 0.34, 15th squeeze
/// step): a slipping table node whose slip reversed for every positive step ended the stage
/// in `CorrectorFailed` at t = 1.00736; an increment takes it through, the stage completes,
/// and every state meets the invariants.
#[test]
fn football_squeeze_breakdown_now_completes() {
    let r = replay("football_squeeze_slip_reversal.json");
    let last = r.stages.last().unwrap();
    assert_eq!(last.status, Status::Completed, "{:?}", r.stages);
    assert!(last.increments >= 1, "the increment is what carries it");
    assert_invariants(&r.worst, "football squeeze");
}

/// Regression (pickup sweep, tomato at a 5.58 mm edge, μ = 1, R = 10 mm: the lift test after
/// the first squeeze step, two nodes per fingertip): the transfer of the table's reaction onto
/// the fingers has no quasi-static continuation at t = 1.43508 — every increment stalls with a
/// residual ∝ its length from 1e-3 down to 1e-6 of the stage, then at a round-off floor — and
/// ended in `CorrectorFailed` because only the last three (shortest) stalls were read. It is a
/// limit point: the stage ends `Unsupported` (the grip cannot hold the body) at the last good
/// state, within the invariants, with no rigid motion named.
#[test]
fn tomato_lift_test_limit_point_is_unsupported() {
    let r = replay("tomato_lift_test_limit_point.json");
    let last = r.stages.last().unwrap();
    let Status::Unsupported { param, motion, .. } = last.status else {
        panic!("{:?}", last.status);
    };
    // Finger nodes still stick at the limit: no rigid motion is free with these modes, so
    // none is named (the loss of equilibrium goes through the body's deformation).
    assert_eq!(motion, None);
    assert!((param - 1.4350751719310744).abs() < 1e-9, "at {param}");
    assert_invariants(&r.worst, "tomato lift test");
}

/// Regression (pickup sweep v7, orange at a 6.14 mm edge, μ = 0.1, R = 5 mm, the lift test
/// after the 6th squeeze step: the table's share ramped onto the fingers): `CorrectorFailed`
/// at t = 1.28159. Every increment from that state stalls with a
/// residual ∝ its length (×4 per quartering from 1.6e-2 to 2.4e-7 of the stage) in the
/// contact rows — the contacts hold every rigid motion — the Tresca fixed point diverges from
/// each, and no longer increment reaches a later equilibrium: no quasi-static continuation,
/// reported as the outcome `Unsupported { would: Jump }` at the last good state (no rigid
/// motion is free, so none is named), every state within the invariants.
#[test]
fn orange_squeeze_without_continuation_is_a_jump() {
    let r = replay("orange_squeeze_no_continuation.json");
    let last = r.stages.last().unwrap();
    let Status::Unsupported {
        would,
        param,
        motion,
    } = last.status
    else {
        panic!("{:?}", last.status);
    };
    assert_eq!(would, softgrasp_contact::Would::Jump);
    assert_eq!(motion, None);
    assert!((param - 1.28158755927).abs() < 1e-9, "at {param}");
    assert_invariants(&r.worst, "orange squeeze");
}

/// Same physics, more candidates: the block's feet alone, or the feet plus every node of its
/// top face (far from any obstacle), give the same settled forces to 1e-9 relative.
#[test]
fn far_away_candidates_do_not_change_the_settled_forces() {
    let forces = |with_top: bool| {
        let eng = block_with(0.2, 0.5, Settings::default(), |x| {
            x[2] <= 0.001 || (with_top && x[2] >= 0.02)
        });
        let mut st = eng.initial_state();
        eng.reset_energy(&mut st);
        let r = eng.run_stage(&mut st, &Stage::load(1.0));
        assert_eq!(r.status, Status::Completed);
        assert_invariants(&r.worst, "settle");
        let mut out: Vec<(usize, [f64; 3])> = eng
            .body
            .nodes
            .iter()
            .zip(&st.contacts)
            .filter(|(_, c)| c.mode != Mode::Free)
            .map(|(&n, c)| (n, [c.force[0], c.force[1], c.force[2]]))
            .collect();
        out.sort_by_key(|x| x.0);
        out
    };
    let a = forces(false);
    let b = forces(true);
    assert_eq!(
        a.iter().map(|x| x.0).collect::<Vec<_>>(),
        b.iter().map(|x| x.0).collect::<Vec<_>>()
    );
    let fs = a.iter().fold(0.0f64, |m, x| {
        m.max(x.1.iter().fold(0.0f64, |m, v| m.max(v.abs())))
    });
    for (x, y) in a.iter().zip(&b) {
        for d in 0..3 {
            assert!(
                (x.1[d] - y.1[d]).abs() <= 1e-9 * fs,
                "node {}: {:?} vs {:?}",
                x.0,
                x.1,
                y.1
            );
        }
    }
}

/// The gap tolerance scales with the body (issue #11 item 3): the block on its four feet,
/// one foot 2e-12 of the block's size above the table (within the tolerance, 1e-10 of the
/// size: it touches from the start), settled at three scales — 0.4 mm, 4 cm and 40 m, Young's
/// modulus ∝ size so that the strains are the same — has the same events at the same load
/// factors, and the same table forces relative to the weight. (With the former absolute
/// 1e-11 m the 40 m block's raised foot was a gap: it touched down later, an event at
/// λ ≈ 1e-7 the others do not have.)
#[test]
fn the_same_block_at_three_scales_has_the_same_events() {
    /// (events as kind, node, λ; contact forces per weight)
    type Settled = (Vec<(String, usize, f64)>, Vec<[f64; 3]>);
    let settle = |s: f64, gap_tol: Option<f64>| {
        let xs: Vec<f64> = (0..=4).map(|i| 0.01 * s * i as f64).collect();
        let zs: Vec<f64> = (0..=2).map(|i| 0.01 * s * i as f64).collect();
        let mut mesh = box_tets(&xs, &xs, &zs);
        let size = (0.04f64.powi(2) * 2.0 + 0.02f64.powi(2)).sqrt() * s;
        for p in mesh.nodes.iter_mut() {
            let corner = (p[0] == 0.0 || p[0] == xs[4]) && (p[1] == 0.0 || p[1] == xs[4]);
            if p[2] == 0.0 && !corner {
                p[2] = 0.001 * s;
            }
            if p[2] == 0.0 && p[0] == xs[4] && p[1] == xs[4] {
                p[2] = 2e-12 * size;
            }
        }
        let mat = Material::new(1e6 * s, 0.3, 1000.0).unwrap();
        let body = body_from_mesh(
            &mesh,
            &mat,
            [0.0, 0.0, -9.8],
            |_| [false; 3],
            |x| x[2] <= 0.001 * s * 0.5,
        );
        let settings = Settings {
            gap_tol,
            ..Settings::default()
        };
        let eng = Engine::new(body.condense().unwrap(), vec![table(0.5)], settings).unwrap();
        let mut st = eng.initial_state();
        eng.reset_energy(&mut st);
        let r = eng.run_stage(&mut st, &Stage::load(1.0));
        assert_eq!(r.status, Status::Completed, "scale {s}: {:?}", r.status);
        assert_invariants(&r.worst, "settle at scale");
        let w: f64 = eng
            .body
            .load
            .iter()
            .skip(2)
            .step_by(3)
            .map(|f| f.abs())
            .sum();
        let ev: Vec<(String, usize, f64)> = r
            .events
            .iter()
            .map(|e| (format!("{:?}", e.kind), e.node, e.lambda))
            .collect();
        let f: Vec<[f64; 3]> = st
            .contacts
            .iter()
            .map(|c| [c.force[0] / w, c.force[1] / w, c.force[2] / w])
            .collect();
        (ev, f)
    };
    let same = |a: &Settled, b: &Settled| {
        a.0.len() == b.0.len()
            && a.0
                .iter()
                .zip(&b.0)
                .all(|(x, y)| x.0 == y.0 && x.1 == y.1 && (x.2 - y.2).abs() <= 1e-9)
            && a.1
                .iter()
                .zip(&b.1)
                .all(|(x, y)| (0..3).all(|d| (x[d] - y[d]).abs() <= 1e-9))
    };
    let base = settle(1.0, None);
    for s in [1e-2, 1e3] {
        let r = settle(s, None);
        assert!(same(&base, &r), "scale {s}: {:?}\nvs {:?}", r.0, base.0);
    }
    // the test can fail: an absolute 1e-11 m at 40 m is a gap of 2e-9 m
    let abs = settle(1e3, Some(1e-11));
    assert!(!same(&base, &abs), "{:?}", abs.0);
}

/// Breakdown of the pickup sweep v7 (orange preset at a 9.9 mm edge, μ = 0.1, R = 5 mm, 5th
/// squeeze step): the stage ended in `CorrectorFailed` at t = 1.00242 after 92 events, 44 of
/// them stick → slip and 39 slip → stick — the C ↔ D cycle of issue #11 — because every
/// increment's Alart–Curnier Newton stalled at a local minimum of its merit function (1e-2 of
/// the force scale, every length and augmentation tried). From the Tresca fixed point's
/// convex start it converges: the squeeze completes.
#[test]
fn orange_squeeze_stick_slip_cycle_now_completes() {
    let r = replay("orange_squeeze_stick_slip_cycle.json");
    let last = r.stages.last().unwrap();
    assert_eq!(last.status, Status::Completed, "{:?}", last.status);
    assert!(last.increments >= 1, "the increments are what carry it");
    assert_invariants(&r.worst, "orange squeeze");
}

/// Open (issue #11; docs/contact.md, limitations): the lift test of a steamed bun (pickup
/// sweep v7/v10, 2.6k tets at an 8.8 mm edge, μ = 1, R = 5 mm, after squeeze 7) on a grip of
/// one sticking node per fingertip. The rotation about the line through the two is held only by
/// a slipping node at 5.5e-8 N (1e-6 of the grip force) while gravity's torque about that line
/// grows with the table's transfer; that node cycles C ↔ D in the mode search and the
/// increments stall on the mechanism, so the stage ends `ModeSearchFailed` at t = 1.05575.
/// Whether the body turns in the grip (a loss of support) or friction wedges that node is not
/// decided by anything the engine has yet. The test states what a fix must give: a physical
/// status within the invariants.
#[test]
#[ignore = "open: the one-node-per-fingertip lift test still breaks down (docs/contact.md, limitations)"]
fn bun_lift_test_on_a_one_node_grip_ends_physically() {
    let r = replay("bun_lift_test_one_node_grip.json");
    let last = r.stages.last().unwrap();
    assert!(
        matches!(
            last.status,
            Status::Completed | Status::Stopped { .. } | Status::Unsupported { .. }
        ),
        "{:?}",
        last.status
    );
    assert_invariants(&r.worst, "bun lift test");
}
