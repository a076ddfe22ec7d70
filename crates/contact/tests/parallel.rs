//! The engine holds no mutable state: stages run from one engine on several threads at once
//! give, each, exactly the result of the same stage run alone — events, forces, solve and
//! fallback counts — so the lift tests and grasp margins of a pickup can run in parallel and
//! count their own fallbacks.
mod support;
use support::*;

use softgrasp_contact::{Engine, Stage, StageResult, State, Status};

/// A sideways pull of `frac` of each node's weight per unit β, ramped to β = `length`.
fn pull_stage(eng: &Engine<3>, st: &mut State<3>, frac: f64, length: f64) -> Stage<3> {
    eng.set_body_load(st, &weight_pull(eng, frac, 0.25 * frac))
        .unwrap();
    Stage::extra(length)
}

fn same(a: &(StageResult<3>, State<3>), b: &(StageResult<3>, State<3>), what: &str) {
    assert_eq!(a.0.status, b.0.status, "{what}: status");
    assert_eq!(a.0.events.len(), b.0.events.len(), "{what}: events");
    assert_eq!(a.0.solves, b.0.solves, "{what}: solves");
    assert_eq!(
        (a.0.homotopy_fallbacks, a.0.homotopy_failures),
        (b.0.homotopy_fallbacks, b.0.homotopy_failures),
        "{what}: fallbacks"
    );
    for (ca, cb) in a.1.contacts.iter().zip(&b.1.contacts) {
        assert_eq!(ca.mode, cb.mode, "{what}: modes");
        assert_eq!(ca.force, cb.force, "{what}: forces (bit for bit)");
    }
    assert_eq!(a.1.u, b.1.u, "{what}: displacements (bit for bit)");
}

#[test]
fn stages_from_one_engine_run_in_parallel_with_their_own_counts() {
    let eng = flat_block(0.4);
    let mut st = eng.initial_state();
    eng.reset_energy(&mut st);
    let r = eng.run_stage(&mut st, &Stage::load(1.0));
    assert_eq!(r.status, Status::Completed, "{:?}", r.status);
    let sticking = st
        .contacts
        .iter()
        .filter(|c| matches!(c.mode, softgrasp_contact::Mode::Stick { .. }))
        .count();
    assert!(
        sticking >= 16,
        "{sticking} stick nodes: too few for the partitioned solve"
    );
    // Two pulls: one held, one past μ (the block slides away).
    let cases = [(0.2, 1.0), (0.5, 1.0)];
    let run = |frac: f64, length: f64| {
        let mut s = st.clone();
        let stage = pull_stage(&eng, &mut s, frac, length);
        let r = eng.run_stage(&mut s, &stage);
        assert_invariants(&r.worst, "pull");
        (r, s)
    };
    let serial: Vec<_> = cases.iter().map(|&(f, l)| run(f, l)).collect();
    assert_eq!(serial[0].0.status, Status::Completed);
    assert!(matches!(serial[1].0.status, Status::Unsupported { .. }));
    // The same stages, all at once from the same engine, twice over.
    let parallel: Vec<_> = std::thread::scope(|sc| {
        let handles: Vec<_> = cases
            .iter()
            .chain(cases.iter())
            .map(|&(f, l)| sc.spawn(move || run(f, l)))
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (i, p) in parallel.iter().enumerate() {
        same(&serial[i % cases.len()], p, &format!("case {i}"));
    }
}

/// `Settings::trace` collects the engine's trace in the stage result (the library prints
/// nothing) and changes nothing else.
#[test]
fn the_trace_is_collected_in_the_stage_result() {
    let plain = flat_block(0.4);
    let mut traced = flat_block(0.4);
    traced.settings.trace = true;
    let (mut s0, mut s1) = (plain.initial_state(), traced.initial_state());
    plain.reset_energy(&mut s0);
    traced.reset_energy(&mut s1);
    let r0 = plain.run_stage(&mut s0, &Stage::load(1.0));
    let r1 = traced.run_stage(&mut s1, &Stage::load(1.0));
    assert!(r0.trace.is_empty());
    assert!(
        r1.trace.iter().any(|l| l.starts_with("mode search"))
            && r1.trace.iter().any(|l| l.starts_with("accepted t=")),
        "{:?}",
        r1.trace
    );
    assert_eq!((r0.status, r0.events.len()), (r1.status, r1.events.len()));
    assert_eq!(s0.u, s1.u);
}
