//! Drivers of the pickup (thesis Algorithms 1 and 2, SPEC §9): settle on the table, squeeze,
//! lift test (liftable weight) and lift, on the contact engine.
//!
//! Every driver goes through [`Run::step`], which applies one scripted
//! [`Step`](softgrasp_contact::Step) and records it, so the script of any run — or of a lift
//! test on a copy of it — is a [`ContactProblem`] that replays exactly (`softgrasp contact
//! replay`). The thesis's contact sets 𝕀, 𝕁 (fingers), 𝕂 (table) and ℙ (sliding) are read
//! off the engine's active sets by what each obstacle is for ([`Role`], [`ContactSets`]): the
//! contact engine itself knows only obstacle groups (the gross-slip stop), not fingers or
//! tables.
use nalgebra::SVector;
use serde::{Deserialize, Serialize};
use softgrasp_contact::problem::{apply_step, ContactProblem, Step};
use softgrasp_contact::{
    ContactError, Engine, Event, Invariants, Mode, RigidMotion, Stage, StageResult, State, Status,
    Would,
};

/// What an obstacle of a grasp is for: the thesis's contact sets are built from this.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// Finger number `0` (set 𝕀) or `1` (set 𝕁); its obstacle is in engine group `Some(i)`.
    Finger(usize),
    /// The supporting table (set 𝕂).
    Table,
    /// Anything else (an indenter, a tilted plane, …).
    Other,
}

/// The contact sets of the thesis (§2.3.1), as mesh node ids.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ContactSets {
    /// 𝕀: nodes touching finger 0.
    pub finger_i: Vec<usize>,
    /// 𝕁: nodes touching finger 1.
    pub finger_j: Vec<usize>,
    /// 𝕂: nodes touching the table.
    pub table: Vec<usize>,
    /// Nodes touching other obstacles.
    pub other: Vec<usize>,
    /// ℙ: sliding nodes (any obstacle).
    pub sliding: Vec<usize>,
}

impl ContactSets {
    /// The sets of the engine's active contacts `a`, obstacle `k` having role `roles[k]`.
    pub fn new(a: softgrasp_contact::ActiveSets, roles: &[Role]) -> Self {
        let mut s = ContactSets {
            sliding: a.sliding,
            ..Default::default()
        };
        for (k, nodes) in a.by_obstacle.into_iter().enumerate() {
            match roles.get(k).copied().unwrap_or(Role::Other) {
                Role::Finger(0) => s.finger_i.extend(nodes),
                Role::Finger(_) => s.finger_j.extend(nodes),
                Role::Table => s.table.extend(nodes),
                Role::Other => s.other.extend(nodes),
            }
        }
        s
    }
}

/// A run of the engine with its script and its accumulated events and invariants.
pub struct Run<const D: usize> {
    /// The engine.
    pub eng: Engine<D>,
    /// What each obstacle of the engine is for (same order).
    pub roles: Vec<Role>,
    /// The current state.
    pub st: State<D>,
    /// Every step applied so far, in order.
    pub script: Vec<Step<D>>,
    /// Every event so far.
    pub events: Vec<Event>,
    /// Worst invariants over every accepted state of the stages run so far (each stage's
    /// start state included). The engine's initial state is not one of them: it has every
    /// obstacle enabled at its reference position, where a finger placed for the settled
    /// shape may overlap the body before the script disables it (seen: 0.19 mm on a refined
    /// bun, reported as a breakdown of its pickup).
    pub worst: Invariants,
    /// Homotopy fallbacks used so far (slip-angle solves Newton could not do).
    pub homotopy_fallbacks: usize,
    /// Finite increments taken so far where the engine found no consistent mode set.
    pub increments: usize,
}

impl<const D: usize> Run<D> {
    /// Starts from the engine's initial state (energy accumulators reset); `roles[k]` says
    /// what obstacle `k` is for. A finger's obstacle must be in the engine group of its number
    /// (the group the gross-slip stops of lift and margin tests name).
    pub fn new(eng: Engine<D>, roles: Vec<Role>) -> Result<Self, ContactError> {
        if roles.len() != eng.obstacles.len() {
            return Err(ContactError::InvalidInput {
                reason: format!(
                    "{} roles for {} obstacles",
                    roles.len(),
                    eng.obstacles.len()
                ),
            });
        }
        for (k, (r, o)) in roles.iter().zip(&eng.obstacles).enumerate() {
            if let Role::Finger(i) = r {
                if o.group != Some(*i) {
                    return Err(ContactError::InvalidInput {
                        reason: format!(
                            "obstacle {k} ({}) is finger {i} but in group {:?}",
                            o.name, o.group
                        ),
                    });
                }
            }
        }
        let mut st = eng.initial_state();
        eng.reset_energy(&mut st);
        let worst = Invariants::default();
        Ok(Run {
            eng,
            roles,
            st,
            script: Vec::new(),
            events: Vec::new(),
            worst,
            homotopy_fallbacks: 0,
            increments: 0,
        })
    }

    /// The thesis's contact sets of the current state.
    pub fn contact_sets(&self) -> ContactSets {
        ContactSets::new(self.eng.active_sets(&self.st), &self.roles)
    }

    /// Applies and records one step; a stage's events and invariants are accumulated.
    pub fn step(&mut self, step: Step<D>) -> Result<Option<StageResult<D>>, ContactError> {
        let r = apply_step(&mut self.eng, &mut self.st, &step)?;
        self.script.push(step);
        if let Some(r) = &r {
            self.events.extend(r.events.iter().cloned());
            self.worst = softgrasp_contact::engine::worst_of(self.worst, r.worst);
            self.homotopy_fallbacks += r.homotopy_fallbacks;
            self.increments += r.increments;
        }
        Ok(r)
    }

    /// Obstacle indices of the fingers, in finger order.
    pub fn fingers(&self) -> Vec<usize> {
        let mut f: Vec<(usize, usize)> = self
            .roles
            .iter()
            .enumerate()
            .filter_map(|(k, r)| match r {
                Role::Finger(i) => Some((*i, k)),
                _ => None,
            })
            .collect();
        f.sort_unstable();
        f.into_iter().map(|(_, k)| k).collect()
    }

    /// The finger numbers (`Role::Finger(i)`) of [`Run::fingers`], in the same order: the
    /// stop groups of a lift or margin test.
    pub fn finger_groups(&self) -> Vec<usize> {
        self.fingers()
            .iter()
            .filter_map(|&k| match self.roles[k] {
                Role::Finger(i) => Some(i),
                _ => None,
            })
            .collect()
    }

    /// Total force of the fingers on the body, N.
    pub fn finger_force(&self, st: &State<D>) -> SVector<f64, D> {
        self.fingers()
            .iter()
            .map(|&k| self.eng.obstacle_force(st, k))
            .sum()
    }

    /// The problem that replays `script` from the initial state (for dumps).
    pub fn problem(&self, base: &ContactProblem<D>, script: Vec<Step<D>>) -> ContactProblem<D> {
        ContactProblem {
            steps: script,
            ..base.clone()
        }
    }
}

/// Σ of the reference load over all nodes (the weight vector per unit λ), N.
pub fn total_load<const D: usize>(eng: &Engine<D>) -> SVector<f64, D> {
    let mut w = SVector::<f64, D>::zeros();
    for (i, v) in eng.body.load.iter().enumerate() {
        w[i % D] += v;
    }
    w
}

/// Algorithm 1: ramps the gravity load factor from the current λ to 1 with the obstacles at
/// rest; table contacts are established (A), slide (C/D) or open (B) as the events dictate.
pub fn settle<const D: usize>(run: &mut Run<D>) -> Result<StageResult<D>, ContactError> {
    let dl = 1.0 - run.st.lambda;
    Ok(run.step(Step::Run(Stage::load(dl)))?.expect("a stage"))
}

/// Translates the given obstacles by `direction · length` (each its own direction, m per
/// unit parameter).
pub fn translate<const D: usize>(
    run: &mut Run<D>,
    moves: &[(usize, SVector<f64, D>)],
    length: f64,
) -> Result<StageResult<D>, ContactError> {
    let mut vel = vec![SVector::<f64, D>::zeros(); run.eng.obstacles.len()];
    for (k, d) in moves {
        vel[*k] = *d;
    }
    Ok(run
        .step(Step::Run(Stage::translate(vel, length)))?
        .expect("a stage"))
}

/// What a lift test found (SPEC §9 step 4). Only `Breakdown` is not physics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "outcome", rename_all = "snake_case")]
pub enum LiftOutcome {
    /// The fingers hold the whole weight without the table.
    Passed,
    /// Every contact of finger `finger` (0 or 1) slips: the finger slides as a whole before
    /// the fingers carry the weight (not yet liftable).
    GrossSlip {
        /// Finger number.
        finger: usize,
    },
    /// Margin tests only: the body slid (or, in a twist test, turned) in the grip by the
    /// test's slip limit before any finger slipped as a whole.
    Slid {
        /// How far the farthest node moved, m.
        slip: f64,
    },
    /// The contacts cannot hold the body at all (e.g. a two-point grip whose axis misses the
    /// centre of mass: the body would rotate about it, or fall away).
    CannotHold {
        /// What the body would do.
        would: Would,
        /// The rigid motion it would make ([`RigidMotion`]; `None` where no rigid motion is
        /// free: the loss of equilibrium involves the body's deformation).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        motion: Option<RigidMotion>,
    },
    /// The engine broke down (a numerical failure, not a physical outcome).
    Breakdown {
        /// The engine's status.
        status: Status,
    },
}

/// Result of a lift test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LiftTest {
    /// The outcome.
    #[serde(flatten)]
    pub outcome: LiftOutcome,
    /// Liftable weight w (N): the magnitude of the net force the fingers carry when the test
    /// ends (the weight when passed).
    pub liftable_weight: f64,
    /// The object's weight (N).
    pub weight: f64,
    /// Fraction of the table's load still on the (virtual) table when the test ended.
    pub table_share_left: f64,
    /// Load factor on gravity reached without the table.
    pub load_factor: f64,
    /// Events during the test.
    pub events: usize,
    /// Worst invariants over the test's stages.
    pub invariants: Invariants,
}

impl LiftTest {
    /// Whether the test passed.
    pub fn passed(&self) -> bool {
        self.outcome == LiftOutcome::Passed
    }
}

/// Step 4 of Algorithm 2 on a copy of the run's state: the table's contact forces are
/// replaced by an equal external load (no jump), which is ramped to zero, so the table's share
/// moves to the fingers; with `max_factor > 1`, gravity is then increased up to `max_factor`.
/// Gross slip of a finger (all its contacts slipping) ends the test. Returns the test and the
/// script that replays it from the run's start (for a dump).
pub fn lift_test<const D: usize>(
    run: &mut Run<D>,
    table: usize,
    max_factor: f64,
) -> Result<(LiftTest, Vec<Step<D>>), ContactError> {
    let fingers = run.fingers();
    let groups = run.finger_groups();
    let mut st = run.st.clone();
    let mut script = run.script.clone();
    let weight = total_load(&run.eng).norm();
    let mut events = 0;
    let mut apply = |eng: &mut Engine<D>, st: &mut State<D>, step: Step<D>| {
        let r = apply_step(eng, st, &step);
        script.push(step);
        r
    };
    apply(
        &mut run.eng,
        &mut st,
        Step::TransferToLoad { obstacle: table },
    )?;
    let transfer = Stage {
        length: 1.0,
        velocity: vec![],
        load_rate: 0.0,
        extra_rate: -1.0,
        stop_on_gross_slip: groups.clone(),
        stop_on_slip: None,
        stop_on_motion: None,
    };
    let r1 = apply(&mut run.eng, &mut st, Step::Run(transfer))?.expect("a stage");
    events += r1.events.len();
    let mut worst = r1.worst;
    let mut status = r1.status;
    if status.completed() && max_factor > st.lambda {
        let over = Stage {
            length: 1.0,
            velocity: vec![],
            load_rate: max_factor - st.lambda,
            extra_rate: 0.0,
            stop_on_gross_slip: groups.clone(),
            stop_on_slip: None,
            stop_on_motion: None,
        };
        let r2 = apply(&mut run.eng, &mut st, Step::Run(over))?.expect("a stage");
        events += r2.events.len();
        worst = softgrasp_contact::engine::worst_of(worst, r2.worst);
        // Gross slip under overload still means the weight (λ = 1) was held.
        status = match r2.status {
            Status::Completed | Status::Stopped { .. } | Status::Unsupported { .. } => {
                Status::Completed
            }
            s => s,
        };
    }
    let held: SVector<f64, D> = fingers
        .iter()
        .map(|&k| run.eng.obstacle_force(&st, k))
        .sum();
    let outcome = classify(&run.eng, &st, &groups, status);
    let test = LiftTest {
        outcome,
        liftable_weight: held.norm(),
        weight,
        table_share_left: if status.completed() {
            0.0
        } else {
            st.extra_factor
        },
        load_factor: st.lambda,
        events,
        invariants: worst,
    };
    Ok((test, script))
}

/// The outcome of a stage ramped against the grip (lift test, margin test): completed is
/// `Passed`; a stop is gross slip of the finger group whose contacts all slip (at the onset of
/// gross slip found by the mode search, state restored to the last accepted one: the group
/// closest to its cones); loss of support is `CannotHold`; anything else a breakdown.
fn classify<const D: usize>(
    eng: &Engine<D>,
    st: &State<D>,
    groups: &[usize],
    status: Status,
) -> LiftOutcome {
    match status {
        Status::Completed => LiftOutcome::Passed,
        Status::Stopped { .. } => {
            let finger = groups
                .iter()
                .copied()
                .find(|&f| gross_slip_of(eng, st, f))
                .unwrap_or_else(|| closest_to_cone(eng, st, groups));
            LiftOutcome::GrossSlip { finger }
        }
        Status::Unsupported { would, motion, .. } => LiftOutcome::CannotHold { would, motion },
        s => LiftOutcome::Breakdown { status: s },
    }
}

/// Result of one grasp-margin test ([`margin_test`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MarginTest {
    /// What was applied ("+x", "−z", "+twist", …).
    pub load: String,
    /// How the test ended: `passed` (held up to the cap), `gross_slip`, `cannot_hold` or
    /// `breakdown`.
    #[serde(flatten)]
    pub outcome: LiftOutcome,
    /// The load factor β reached (in the unit of the test's load); `None` on a breakdown,
    /// which is not a margin.
    pub margin: Option<f64>,
    /// The cap of β.
    pub cap: f64,
    /// Total force of the fingers on the body when the test ended, N (with the weight and
    /// the extra load it balances them: equilibrium of the held body).
    pub held_force: Vec<f64>,
    /// Events during the test.
    pub events: usize,
    /// Worst invariants over the test.
    pub invariants: Invariants,
}

/// A grasp-margin test on a copy of the run's state (the quasi-static counterpart of a shake
/// or twist test): the table is taken out, the full-length body load `load` (N per unit β,
/// `D` per node) is set and β ramped from 0 to `cap`, stopping at gross slip of a finger or
/// loss of support, or once a contact has slipped `slip` (m) relative to its finger (the body
/// slides in the grip: `gross_slip` naming the finger group nearest its cones), or with
/// `motion` once any candidate has moved that far (the body turns in the grip where the
/// contacts barely move: a twist about an axis through them). The margin is the β reached.
/// Returns the test and its script from the run's start (for a dump).
pub fn margin_test<const D: usize>(
    run: &Run<D>,
    table: usize,
    label: &str,
    load: Vec<f64>,
    cap: f64,
    slip: f64,
    motion: Option<f64>,
) -> Result<(MarginTest, Vec<Step<D>>), ContactError> {
    let fingers = run.fingers();
    let groups = run.finger_groups();
    let mut st = run.st.clone();
    let st0 = &run.st;
    let mut script = run.script.clone();
    // Only steps that leave the engine as it is: tests of one run can go in parallel.
    let steps = [
        Step::SetEnabled {
            obstacle: table,
            enabled: false,
        },
        Step::SetBodyLoad { load },
        Step::Run(Stage {
            stop_on_gross_slip: groups.clone(),
            stop_on_slip: Some(slip),
            stop_on_motion: motion,
            ..Stage::extra(cap)
        }),
    ];
    let mut last = None;
    for step in steps {
        match &step {
            Step::SetEnabled { obstacle, enabled } => {
                run.eng.set_enabled(&mut st, *obstacle, *enabled)?
            }
            Step::SetBodyLoad { load } => run.eng.set_body_load(&mut st, load)?,
            Step::Run(stage) => last = Some(run.eng.run_stage(&mut st, stage)),
            _ => unreachable!("margin tests set no friction, offset or transfer"),
        }
        script.push(step);
    }
    let r = last.expect("a stage");
    let mut outcome = classify(&run.eng, &st, &groups, r.status);
    if matches!(r.status, Status::Stopped { .. })
        && !groups.iter().any(|&f| gross_slip_of(&run.eng, &st, f))
    {
        // Stopped by the slip (motion) limit, not by a finger slipping as a whole.
        let moved = (0..st.contacts.len())
            .filter(|&a| motion.is_some() || st0.contacts[a].mode.obstacle().is_some())
            .map(|a| (run.eng.position(&st, a) - run.eng.position(st0, a)).norm())
            .fold(0.0, f64::max);
        if moved >= motion.unwrap_or(slip) * (1.0 - 1e-9) {
            outcome = LiftOutcome::Slid { slip: moved };
        }
    }
    let held: SVector<f64, D> = fingers
        .iter()
        .map(|&k| run.eng.obstacle_force(&st, k))
        .sum();
    let margin = match outcome {
        LiftOutcome::Breakdown { .. } => None,
        _ => Some(st.extra_factor),
    };
    Ok((
        MarginTest {
            load: label.into(),
            outcome,
            margin,
            cap,
            held_force: held.iter().copied().collect(),
            events: r.events.len(),
            invariants: r.worst,
        },
        script,
    ))
}

/// The finger group whose least-loaded contact is nearest to its cone (max over the group of
/// |R_t| / (μ R_n), the group with the largest minimum).
fn closest_to_cone<const D: usize>(eng: &Engine<D>, st: &State<D>, groups: &[usize]) -> usize {
    let mut best = (f64::NEG_INFINITY, groups.first().copied().unwrap_or(0));
    for &f in groups {
        let mut worst = f64::INFINITY;
        for (a, c) in st.contacts.iter().enumerate() {
            let Some(k) = c.mode.obstacle() else { continue };
            if eng.obstacles[k].group != Some(f) {
                continue;
            }
            let x = eng.position(st, a);
            let n = eng.obstacles[k].normal(&x, &st.offsets[k]);
            let rn = c.force.dot(&n);
            let rt = (c.force - n * rn).norm();
            let mu = eng.obstacles[k].friction;
            let ratio = if mu * rn > 0.0 { rt / (mu * rn) } else { 1.0 };
            worst = worst.min(ratio);
        }
        if worst.is_finite() && worst > best.0 {
            best = (worst, f);
        }
    }
    best.1
}

/// Whether every active contact of finger group `f` slips.
fn gross_slip_of<const D: usize>(eng: &Engine<D>, st: &State<D>, f: usize) -> bool {
    let mut n = 0;
    let mut slip = 0;
    for c in &st.contacts {
        if let Some(k) = c.mode.obstacle() {
            if eng.obstacles[k].group == Some(f) {
                n += 1;
                if matches!(c.mode, Mode::Slip { .. }) {
                    slip += 1;
                }
            }
        }
    }
    n > 0 && slip == n
}

/// Step 5 of Algorithm 2: translates the fingers by `up · height`; succeeds (`true`) when the
/// stage completed with no table contact left.
pub fn lift<const D: usize>(
    run: &mut Run<D>,
    up: SVector<f64, D>,
    height: f64,
) -> Result<(StageResult<D>, bool), ContactError> {
    let moves: Vec<(usize, SVector<f64, D>)> = run.fingers().iter().map(|&k| (k, up)).collect();
    let r = translate(run, &moves, height)?;
    let off_table = run.contact_sets().table.is_empty();
    let ok = r.status.completed() && off_table;
    Ok((r, ok))
}
