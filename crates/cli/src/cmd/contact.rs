//! `softgrasp contact`: quasi-static frictional contact runs (SPEC §7). `indent` presses a
//! rigid sphere into a graded elastic block (Hertz, optionally followed by a tangential pull,
//! Cattaneo–Mindlin); `replay` runs a dumped contact problem (JSON). See docs/commands/contact.md.
use crate::common::{ensure_finite, outcome, write_json, Ctx};
use anyhow::{bail, Context};
use serde::Serialize;
use softgrasp::contact::block::{box_tets, graded, graded_sym};
use softgrasp::contact::problem::{AnyProblem, BodySpec, ContactProblem, RunResult, Step};
use softgrasp::contact::{Event, Invariants, Obstacle, Shape, Stage};
use softgrasp::fem::Material;
use softgrasp::mesh::io::vtu::{write_pvd, write_vtu, Field, FieldData};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// Arguments of `softgrasp contact`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    pub what: What,
}

/// Contact runs.
#[derive(clap::Subcommand, Debug)]
pub enum What {
    /// Press a rigid sphere into a large elastic block (graded mesh), optionally pull it sideways.
    Indent(IndentArgs),
    /// Run a contact problem dumped as JSON (`--dump` of `indent`, or written by the library).
    Replay(ReplayArgs),
}

/// Arguments of `softgrasp contact indent`.
#[derive(clap::Args, Debug, Clone, Serialize)]
pub struct IndentArgs {
    /// Sphere radius R in m.
    #[arg(long, default_value_t = 0.05)]
    pub radius: f64,
    /// Indentation depth δ in m (default: a²/R for a contact radius a = R/10).
    #[arg(long)]
    pub depth: Option<f64>,
    /// Young's modulus E of the block in Pa.
    #[arg(long, default_value_t = 1e5)]
    pub young: f64,
    /// Poisson's ratio ν of the block (dimensionless).
    #[arg(long, default_value_t = 0.3)]
    pub poisson: f64,
    /// Friction coefficient μ during the indentation (dimensionless; 0 = frictionless).
    #[arg(long, default_value_t = 0.0)]
    pub friction: f64,
    /// Tangential pull of the sphere along +x after the indentation, in m (0: none).
    #[arg(long, default_value_t = 0.0)]
    pub pull: f64,
    /// Friction coefficient μ during the pull (dimensionless).
    #[arg(long, default_value_t = 0.3)]
    pub pull_friction: f64,
    /// Mesh cells per expected contact radius near the contact (dimensionless count).
    #[arg(long, default_value_t = 4)]
    pub cells: usize,
    /// Block half-width and depth in units of the expected contact radius (dimensionless).
    #[arg(long, default_value_t = 15.0)]
    pub size: f64,
    /// Growth ratio of the mesh cells away from the contact (dimensionless, ≥ 1).
    #[arg(long, default_value_t = 1.45)]
    pub grading: f64,
    /// Largest turn of a slip direction within one step, in rad (smaller: more, shorter
    /// steps on frictional paths; the path converges as it goes to 0).
    #[arg(long, default_value_t = softgrasp::contact::Settings::default().max_slip_turn)]
    pub max_slip_turn: f64,
    /// Write the JSON result here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write the contact problem (JSON, replayable) here.
    #[arg(long)]
    pub dump: Option<PathBuf>,
    /// Output folder for the .vtu series (one file per event batch) and its .pvd.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Arguments of `softgrasp contact replay`.
#[derive(clap::Args, Debug, Clone, Serialize)]
pub struct ReplayArgs {
    /// The problem file (JSON, `{"dimension": "3d", …}`).
    pub problem: PathBuf,
    /// Write the JSON result here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Output folder for the .vtu series of a 3D tet problem.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the engine's step-by-step trace to stderr (steps, mode searches, corrector and
    /// increment failures): `Settings::trace` for this replay.
    #[arg(long)]
    pub trace: bool,
}

/// Deterministic results written to JSON.
#[derive(Serialize)]
struct Results {
    success: bool,
    stages: Vec<softgrasp::contact::problem::StageSummary>,
    events: Vec<Event>,
    event_counts: [usize; 4],
    worst_invariants: Invariants,
    obstacle_forces: Vec<Vec<f64>>,
    contact_nodes: usize,
    sliding_nodes: usize,
    finger_work: f64,
    dissipation: f64,
    hertz: Option<HertzCheck>,
}

#[derive(Serialize)]
struct HertzCheck {
    load: f64,
    contact_radius_fem: f64,
    contact_radius_hertz: f64,
    approach: f64,
    approach_hertz: f64,
}

/// Runs the subcommand.
pub fn run(args: Args, ctx: &Ctx) -> anyhow::Result<ExitCode> {
    match args.what {
        What::Indent(a) => indent(a, ctx),
        What::Replay(a) => replay(a, ctx),
    }
}

fn indent(a: IndentArgs, ctx: &Ctx) -> anyhow::Result<ExitCode> {
    if a.radius.is_nan() || a.radius <= 0.0 || a.radius.is_infinite() {
        bail!("--radius {} must be > 0 (m)", a.radius);
    }
    if a.cells == 0 || a.size.is_nan() || a.size < 2.0 || a.grading.is_nan() || a.grading < 1.0 {
        bail!("--cells must be ≥ 1, --size ≥ 2, --grading ≥ 1");
    }
    if !(a.friction >= 0.0 && a.pull_friction >= 0.0 && a.pull >= 0.0) {
        bail!("--friction, --pull-friction and --pull must be ≥ 0");
    }
    let material = Material::new(a.young, a.poisson, 1000.0).context("block material")?;
    let r = a.radius;
    let at = r / 10.0;
    let depth = a.depth.unwrap_or(at * at / r);
    if !(depth > 0.0 && depth < 0.5 * r) {
        bail!("--depth {depth} must be in (0, R/2) m");
    }
    let at = (r * depth).sqrt();
    let h0 = at / a.cells as f64;
    let nu = (1.5 * a.cells as f64).ceil() as usize;
    let l = a.size * at;
    let half = a.pull == 0.0;
    // Quarter model (x, y ≥ 0) for a pure indentation; half model (y ≥ 0) with a pull along x.
    let xs = if half {
        graded(h0, nu, a.grading, l)
    } else {
        graded_sym(h0, nu, a.grading, l)
    };
    let ys = graded(h0, nu, a.grading, l);
    let zs: Vec<f64> = graded(h0, nu, a.grading, l)
        .iter()
        .rev()
        .map(|z| -z)
        .collect();
    let mesh = box_tets(&xs, &ys, &zs);
    let mut fixed = Vec::new();
    let mut candidates = Vec::new();
    for (i, p) in mesh.nodes.iter().enumerate() {
        if p[2] <= -l + 1e-12 * l {
            fixed.extend([3 * i, 3 * i + 1, 3 * i + 2]);
            continue;
        }
        if half && p[0] == 0.0 {
            fixed.push(3 * i);
        }
        if p[1] == 0.0 {
            fixed.push(3 * i + 1);
        }
        if p[2] == 0.0 && (p[0] * p[0] + p[1] * p[1]).sqrt() <= 1.6 * at {
            candidates.push(i);
        }
    }
    fixed.sort_unstable();
    let v = |x: f64, y: f64, z: f64| softgrasp::contact::nalgebra::Vector3::new(x, y, z);
    let sphere = Obstacle {
        name: "indenter".into(),
        shape: Shape::Sphere {
            center: v(0.0, 0.0, r),
            radius: r,
        },
        friction: a.friction,
        group: Some(0),
    };
    let mut steps = vec![Step::Run(Stage::translate(vec![v(0.0, 0.0, -1.0)], depth))];
    if a.pull > 0.0 {
        steps.push(Step::SetFriction {
            obstacle: 0,
            friction: a.pull_friction,
        });
        steps.push(Step::Run(Stage::translate(vec![v(1.0, 0.0, 0.0)], a.pull)));
    }
    if !(a.max_slip_turn.is_finite() && a.max_slip_turn > 0.0) {
        bail!("--max-slip-turn {} must be > 0 (rad)", a.max_slip_turn);
    }
    let settings = softgrasp::contact::Settings {
        record_states: a.out.is_some(),
        max_slip_turn: a.max_slip_turn,
        ..Default::default()
    };
    let prob = ContactProblem::<3> {
        body: BodySpec::Tet {
            mesh: mesh.clone(),
            material,
            gravity: [0.0, 0.0, 0.0],
        },
        fixed_dofs: fixed,
        candidates,
        obstacles: vec![sphere],
        settings,
        steps,
    };
    if let Some(p) = &a.dump {
        let any = AnyProblem::D3(prob.clone());
        softgrasp::report::write_atomic(p, any.to_json()?.as_bytes())
            .with_context(|| format!("writing {}", p.display()))?;
    }
    ctx.say(format!(
        "indent: {} nodes, {} tets, {} candidates, R = {r} m, δ = {depth:.4e} m",
        mesh.nodes.len(),
        mesh.tets.len(),
        prob.candidates.len()
    ));
    let sp = ctx.spinner("contact");
    let t = Instant::now();
    let res = prob.run().context("contact run")?;
    sp.finish_and_clear();
    let secs = t.elapsed().as_secs_f64();
    // Hertz comparison: full load from the symmetric model (×4 quarter, ×2 half).
    let sym = if half { 4.0 } else { 2.0 };
    let eng = prob.engine()?;
    let (mut p, mut m2) = (0.0, 0.0);
    for (k, c) in res.state.contacts.iter().enumerate() {
        let x = eng.body.x0[k];
        p -= c.force[2];
        m2 -= c.force[2] * (x[0] * x[0] + x[1] * x[1]);
    }
    let hertz = (a.pull == 0.0 && p > 0.0).then(|| {
        let estar = a.young / (1.0 - a.poisson * a.poisson);
        let load = sym * p;
        let ah = (3.0 * load * r / (4.0 * estar)).cbrt();
        let u_base = load * (1.0 + a.poisson) * (3.0 - 2.0 * a.poisson)
            / (2.0 * std::f64::consts::PI * a.young * l);
        HertzCheck {
            load,
            contact_radius_fem: (2.5 * m2 / p).sqrt(),
            contact_radius_hertz: ah,
            approach: depth + u_base,
            approach_hertz: ah * ah / r,
        }
    });
    if let Some(h) = &hertz {
        ctx.say(format!(
            "Hertz: P = {:.4e} N, a = {:.4e} m (Hertz {:.4e}), δ = {:.4e} m (Hertz {:.4e})",
            h.load, h.contact_radius_fem, h.contact_radius_hertz, h.approach, h.approach_hertz
        ));
    }
    finish(
        &prob,
        &res,
        hertz,
        a.json.as_deref(),
        a.out.as_deref(),
        &a,
        "contact indent",
        secs,
        ctx,
    )
}

/// The engine's trace of each stage (`--trace`), to stderr.
fn print_trace(stages: &[softgrasp::contact::problem::StageSummary]) {
    for (i, s) in stages.iter().enumerate() {
        if s.trace.is_empty() {
            continue;
        }
        eprintln!("--- stage {i}: {:?}", s.status);
        for line in &s.trace {
            eprintln!("{line}");
        }
    }
}

fn replay(a: ReplayArgs, ctx: &Ctx) -> anyhow::Result<ExitCode> {
    let mut prob = AnyProblem::read(&a.problem).context("reading the contact problem")?;
    if a.trace {
        match &mut prob {
            AnyProblem::D3(p) => p.settings.trace = true,
            AnyProblem::D2(p) => p.settings.trace = true,
        }
    }
    let t = Instant::now();
    match prob {
        AnyProblem::D3(p) => {
            let res = p.run().context("contact run")?;
            let secs = t.elapsed().as_secs_f64();
            print_trace(&res.stages);
            finish(
                &p,
                &res,
                None,
                a.json.as_deref(),
                a.out.as_deref(),
                &a,
                "contact replay",
                secs,
                ctx,
            )
        }
        AnyProblem::D2(p) => {
            let res = p.run().context("contact run")?;
            let secs = t.elapsed().as_secs_f64();
            print_trace(&res.stages);
            if a.out.is_some() {
                bail!("--out is only available for 3D tet problems");
            }
            finish(
                &p,
                &res,
                None,
                a.json.as_deref(),
                None,
                &a,
                "contact replay",
                secs,
                ctx,
            )
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn finish<const D: usize, I: Serialize>(
    prob: &ContactProblem<D>,
    res: &RunResult<D>,
    hertz: Option<HertzCheck>,
    json: Option<&Path>,
    out: Option<&Path>,
    inputs: &I,
    command: &str,
    secs: f64,
    ctx: &Ctx,
) -> anyhow::Result<ExitCode> {
    use softgrasp::contact::EventKind;
    let mut counts = [0usize; 4];
    for e in &res.events {
        counts[match e.kind {
            EventKind::A => 0,
            EventKind::B => 1,
            EventKind::C => 2,
            EventKind::D => 3,
        }] += 1;
    }
    let success = res.stages.iter().all(|s| s.status.completed());
    let active = res
        .state
        .contacts
        .iter()
        .filter(|c| c.mode.obstacle().is_some())
        .count();
    let results = Results {
        success,
        stages: res.stages.clone(),
        events: res.events.clone(),
        event_counts: counts,
        worst_invariants: res.worst,
        obstacle_forces: res
            .obstacle_forces
            .iter()
            .map(|f| f.iter().copied().collect())
            .collect(),
        contact_nodes: active,
        sliding_nodes: res.active_sets.sliding.len(),
        finger_work: res.state.energy.obstacle_work.iter().sum(),
        dissipation: res.state.energy.dissipation,
        hertz,
    };
    ensure_finite(command, &results)?;
    ctx.say(format!(
        "{command}: {} ({} events: A {} B {} C {} D {}), {active} contact nodes, {} sliding, {:.3} s",
        if success { "completed" } else { "did not complete" },
        res.events.len(),
        counts[0],
        counts[1],
        counts[2],
        counts[3],
        results.sliding_nodes,
        secs
    ));
    let w = &res.worst;
    ctx.say(format!(
        "invariants: equilibrium {:.1e}, cone {:.1e}, penetration {:.1e} m, energy {:.1e}, dissipation {:.3e} J",
        w.equilibrium, w.cone, w.penetration, w.energy, results.dissipation
    ));
    for s in &res.stages {
        if !s.status.completed() {
            ctx.say(format!("stage stopped: {:?}", s.status));
        }
    }
    if let Some(dir) = out {
        if let BodySpec::Tet { mesh, .. } = &prob.body {
            write_series(prob, res, mesh, dir)?;
            ctx.say(format!("wrote {}", dir.join("contact.pvd").display()));
        }
    }
    let env = softgrasp::report::Envelope::new(command, inputs, &results).with_timing("run", secs);
    write_json(json, env)?;
    Ok(outcome(success))
}

fn write_series<const D: usize>(
    prob: &ContactProblem<D>,
    res: &RunResult<D>,
    mesh: &softgrasp::mesh::TetMesh,
    dir: &Path,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let eng = prob.engine()?;
    let mut entries = Vec::new();
    let mut states: Vec<&softgrasp::contact::State<D>> = res.history.iter().collect();
    states.push(&res.state);
    for (i, st) in states.iter().enumerate() {
        let u = eng.full_displacement(st);
        let n = mesh.nodes.len();
        let disp: Vec<[f64; 3]> = (0..n)
            .map(|k| {
                let mut v = [0.0; 3];
                for d in 0..D.min(3) {
                    v[d] = u[D * k + d];
                }
                v
            })
            .collect();
        let mut force = vec![[0.0; 3]; n];
        let mut mode = vec![0.0; n];
        for (a, c) in st.contacts.iter().enumerate() {
            let node = eng.body.nodes[a];
            for (d, f) in force[node].iter_mut().enumerate().take(D.min(3)) {
                *f = c.force[d];
            }
            mode[node] = match c.mode {
                softgrasp::contact::Mode::Free => 0.0,
                softgrasp::contact::Mode::Stick { .. } => 1.0,
                softgrasp::contact::Mode::Slip { .. } => 2.0,
            };
        }
        let name = format!("contact_{i:04}.vtu");
        write_vtu(
            &dir.join(&name),
            mesh,
            &[
                Field {
                    name: "displacement",
                    data: FieldData::Vector(&disp),
                },
                Field {
                    name: "contact_force",
                    data: FieldData::Vector(&force),
                },
                Field {
                    name: "mode (0 free, 1 stick, 2 slip)",
                    data: FieldData::Scalar(&mode),
                },
            ],
            &[],
        )
        .with_context(|| format!("writing {name}"))?;
        entries.push((st.param, PathBuf::from(name)));
    }
    write_pvd(&dir.join("contact.pvd"), &entries).context("writing contact.pvd")?;
    Ok(())
}
