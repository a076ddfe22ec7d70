//! `softgrasp grasp2d` / `softgrasp grasp3d`: rigid grasp analysis of a TOML scenario —
//! optimal contact forces with exact friction cones (KKT residuals, active cones), force
//! closure, the Ferrari–Canny ε quality, and in 2D the exact two-finger reduction of
//! thesis eqs. 2.4–2.5 and a Fig. 2.1-like drawing. See docs/commands/grasp.md.

use crate::common::{ensure_finite, outcome, write_json, Ctx};
use anyhow::{bail, Context};
use serde::{Deserialize, Serialize};
use softgrasp::report::diagram::{DiagramContact, DiagramLoad, ForceDiagram, Outline};
use softgrasp::report::Envelope;
use softgrasp::rigid::{
    epsilon_quality, external_wrench_2d, external_wrench_3d, force_closure, optimal_forces,
    two_finger_2d, ClosureMethod, ClosureSettings, Contact2, Contact3, EpsilonQuality,
    ForceClosure, ForceSettings, ForceSolution, ForceStatus, GraspModel, Load2, Load3, Objective,
    SolverSettings, TwoFingerSolution,
};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// The built-in §2.2.1 disc scenario (printed by `grasp2d --print-example`).
pub const EXAMPLE_DISC: &str = r#"# softgrasp grasp2d scenario: the disc example of thesis §2.2.1 (Fig. 2.1).
# Units: m, N. Normals point INTO the object; mu is the Coulomb coefficient
# (friction-cone half-angle arctan(mu)).
title = "Thesis §2.2.1: disc r = 2, two fingers resisting a third force"

[object]                 # optional, only for the drawing
shape = "circle"         # "circle" (center, radius) or "polygon" (vertices)
center = [0.0, 0.0]
radius = 2.0

[[contact]]              # finger 1: p1 = (-1, -sqrt 3)
position = [-1.0, -1.7320508075688772]
normal = [0.5, 0.8660254037844386]
mu = 0.8

[[contact]]              # finger 2: p2 = (0, 2)
position = [0.0, 2.0]
normal = [0.0, -1.0]
mu = 0.8

[[load]]                 # the third force f3 = (-2, 0) at p3 = (2, 0)
kind = "force"           # "force" (point, force), "gravity" (com, mass, g), "wrench" (force, torque)
point = [2.0, 0.0]
force = [-2.0, 0.0]

[settings]               # every key optional; these are the defaults
objective = "sum_normal_squared"   # | "sum_force_squared" | "max_normal" | "sum_normal"
method = "both"          # 2D two fingers: "conic", "reduced" (eqs. 2.4-2.5) or "both"
closure = "exact"        # force-closure test: "exact" (SOCP) or "linearized" (LP)
facets = 8               # edges per linearized 3D cone (2D cones are exact)
active_tol = 1e-6        # relative tolerance for "on the cone edge"
# torque_length = 2.0    # L [m] for wrench coordinates (f, tau/L); default: max distance
                         # of a contact from the contacts' centroid
"#;

/// A built-in 3D scenario: three fingers at 120° on a sphere's equator holding its weight.
pub const EXAMPLE_TRIPOD: &str = r#"# softgrasp grasp3d scenario: three fingertips on the equator of a 0.04 m sphere
# holding its weight (0.2 kg). Units: m, N, kg. Normals point INTO the object.
title = "Tripod grasp of a sphere under gravity"

[[contact]]
position = [0.04, 0.0, 0.0]
normal = [-1.0, 0.0, 0.0]
mu = 0.5

[[contact]]
position = [-0.02, 0.034641016151377546, 0.0]
normal = [0.5, -0.8660254037844386, 0.0]
mu = 0.5

[[contact]]
position = [-0.02, -0.034641016151377546, 0.0]
normal = [0.5, 0.8660254037844386, 0.0]
mu = 0.5

[[load]]
kind = "gravity"
com = [0.0, 0.0, 0.0]
mass = 0.2
g = [0.0, 0.0, -9.8]

[settings]
objective = "max_normal"
"#;

/// Which 2D solution method(s).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// The conic (Clarabel) solver, any number of contacts.
    Conic,
    /// The exact one-parameter reduction (2D, exactly two contacts).
    Reduced,
    /// Both, cross-checked (the reduction only when there are two contacts).
    #[default]
    Both,
}

/// Scenario settings (`[settings]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScenarioSettings {
    /// Objective (default: sum_normal_squared).
    pub objective: Objective,
    /// Method in 2D (default: both).
    pub method: Method,
    /// Force-closure test (default: exact).
    pub closure: ClosureMethod,
    /// Edges per linearized 3D cone (default: 8).
    pub facets: usize,
    /// Relative tolerance for an active cone (default: 1e-6).
    pub active_tol: f64,
    /// Characteristic length L in m (default: max distance of a contact from the centroid).
    pub torque_length: Option<f64>,
    /// Conic solver tolerances (default: tol 1e-10, 200 iterations).
    pub solver: SolverSettings,
}

impl Default for ScenarioSettings {
    fn default() -> Self {
        ScenarioSettings {
            objective: Objective::default(),
            method: Method::default(),
            closure: ClosureMethod::default(),
            facets: 8,
            active_tol: 1e-6,
            torque_length: None,
            solver: SolverSettings::default(),
        }
    }
}

impl ScenarioSettings {
    fn force(&self) -> ForceSettings {
        ForceSettings {
            objective: self.objective,
            active_tol: self.active_tol,
            solver: self.solver,
        }
    }
    fn closure(&self) -> ClosureSettings {
        ClosureSettings {
            method: self.closure,
            facets: self.facets,
            solver: self.solver,
            ..ClosureSettings::default()
        }
    }
    /// Checks every setting.
    pub fn validate(&self) -> anyhow::Result<()> {
        self.force().validate()?;
        self.closure().validate()?;
        if let Some(l) = self.torque_length {
            if !l.is_finite() || l <= 0.0 {
                bail!("settings.torque_length must be finite and > 0, got {l}");
            }
        }
        Ok(())
    }
}

/// Object outline for the 2D drawing (`[object]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum ObjectShape {
    /// A circle.
    Circle {
        /// Centre [m].
        center: [f64; 2],
        /// Radius [m].
        radius: f64,
    },
    /// A polygon.
    Polygon {
        /// Vertices [m].
        vertices: Vec<[f64; 2]>,
    },
}

/// A 2D scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario2d {
    /// Title (default: none).
    #[serde(default)]
    pub title: Option<String>,
    /// Object outline (drawing only).
    #[serde(default)]
    pub object: Option<ObjectShape>,
    /// Contacts.
    pub contact: Vec<Contact2>,
    /// External loads (default: none).
    #[serde(default)]
    pub load: Vec<Load2>,
    /// Settings.
    #[serde(default)]
    pub settings: ScenarioSettings,
}

/// A 3D scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario3d {
    /// Title (default: none).
    #[serde(default)]
    pub title: Option<String>,
    /// Contacts.
    pub contact: Vec<Contact3>,
    /// External loads (default: none).
    #[serde(default)]
    pub load: Vec<Load3>,
    /// Settings.
    #[serde(default)]
    pub settings: ScenarioSettings,
}

/// Arguments of `softgrasp grasp2d`.
#[derive(clap::Args, Debug)]
pub struct Args2d {
    /// Scenario file (TOML; format in docs/commands/grasp.md).
    #[arg(required_unless_present_any = ["example", "print_example"], conflicts_with = "example")]
    pub scenario: Option<PathBuf>,
    /// Run a built-in scenario: `disc` (thesis §2.2.1).
    #[arg(long, value_parser = ["disc"])]
    pub example: Option<String>,
    /// Print the built-in disc scenario (a commented TOML template) and exit.
    #[arg(long)]
    pub print_example: bool,
    /// Override the objective (unitless choice): sum_normal_squared, sum_force_squared,
    /// max_normal, sum_normal.
    #[arg(long)]
    pub objective: Option<String>,
    /// Write the JSON result here (unit: file path).
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write a Fig. 2.1-like force diagram here (.svg or .png; lengths in m, arrows to scale).
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

/// Arguments of `softgrasp grasp3d`.
#[derive(clap::Args, Debug)]
pub struct Args3d {
    /// Scenario file (TOML; format in docs/commands/grasp.md).
    #[arg(required_unless_present_any = ["example", "print_example"], conflicts_with = "example")]
    pub scenario: Option<PathBuf>,
    /// Run a built-in scenario: `tripod` (three fingers on a sphere under gravity).
    #[arg(long, value_parser = ["tripod"])]
    pub example: Option<String>,
    /// Print the built-in tripod scenario (a commented TOML template) and exit.
    #[arg(long)]
    pub print_example: bool,
    /// Override the objective (unitless choice): sum_normal_squared, sum_force_squared,
    /// max_normal, sum_normal.
    #[arg(long)]
    pub objective: Option<String>,
    /// Write the JSON result here (unit: file path).
    #[arg(long)]
    pub json: Option<PathBuf>,
}

fn parse<T: for<'de> Deserialize<'de>>(text: &str, origin: &str) -> anyhow::Result<T> {
    toml::from_str(text).map_err(|e| anyhow::anyhow!("{origin}: {e}"))
}

fn read_scenario<T: for<'de> Deserialize<'de>>(
    path: Option<&Path>,
    example: Option<(&str, &str)>,
) -> anyhow::Result<T> {
    match (path, example) {
        (_, Some((name, text))) => parse(text, &format!("built-in example {name}")),
        (Some(p), None) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            parse(&text, &p.display().to_string())
        }
        (None, None) => bail!("give a scenario file or --example"),
    }
}

fn objective_override(s: &mut ScenarioSettings, o: Option<&str>) -> anyhow::Result<()> {
    if let Some(o) = o {
        s.objective = serde_json::from_value(serde_json::Value::String(o.into())).map_err(|_| {
            anyhow::anyhow!(
                "--objective: unknown objective {o:?} (sum_normal_squared, sum_force_squared, max_normal, sum_normal)"
            )
        })?;
    }
    Ok(())
}

/// Agreement of the conic and reduced solutions.
#[derive(Debug, Serialize)]
struct CrossCheck {
    /// |objective_conic − objective_reduced| [N² or N].
    objective_difference: f64,
    /// Largest difference of a force component [N].
    max_force_difference: f64,
    /// Same status and same active cones.
    agree: bool,
}

#[derive(Debug, Serialize)]
struct Results<'a> {
    status: ForceStatus,
    objective_kind: Objective,
    objective: Option<f64>,
    /// Contact forces in global coordinates [N].
    forces: Vec<Vec<f64>>,
    active_cones: &'a [usize],
    contacts: &'a [softgrasp::rigid::ContactForce],
    kkt: Option<softgrasp::rigid::KktResiduals>,
    balance_multipliers: &'a [f64],
    iterations: u32,
    /// Whether the active-set polish improved the conic solution.
    polished: bool,
    /// External wrench (f, τ about the origin) [N, N·m].
    external_wrench: Vec<f64>,
    /// Characteristic length used [m].
    torque_length: f64,
    force_closure: ForceClosure,
    epsilon: EpsilonQuality,
    #[serde(skip_serializing_if = "Option::is_none")]
    reduced: Option<TwoFingerSolution>,
    #[serde(skip_serializing_if = "Option::is_none")]
    cross_check: Option<CrossCheck>,
}

fn fmt_vec(v: &[f64]) -> String {
    // `+ 0.0` turns −0.0 into 0.0 so that the summary never shows "-0.000000".
    let parts: Vec<String> = v
        .iter()
        .map(|x| {
            let r = (x * 1e6).round() / 1e6 + 0.0;
            format!("{r:.6}")
        })
        .collect();
    format!("({})", parts.join(", "))
}

fn summarize(
    ctx: &Ctx,
    model: &GraspModel,
    sol: &ForceSolution,
    fc: &ForceClosure,
    eps: &EpsilonQuality,
) {
    ctx.say(format!(
        "{} contacts, objective {:?}: status {:?}",
        model.contacts.len(),
        sol.objective_kind,
        sol.status
    ));
    if let Some(o) = sol.objective {
        ctx.say(format!("  objective = {o:.6}"));
    }
    for (i, (c, f)) in model.contacts.iter().zip(&sol.contacts).enumerate() {
        ctx.say(format!(
            "  contact {i}: f = {} N, f_n = {:.6} N, |f_t|/f_n = {:.4} (mu {}), {:?}",
            fmt_vec(&f.force),
            f.normal,
            f.friction_ratio,
            c.mu,
            f.state
        ));
    }
    if let Some(k) = sol.kkt {
        ctx.say(format!(
            "  active cones: {:?}; KKT residuals: balance {:.1e}, cone {:.1e}, stationarity {:.1e}, dual cone {:.1e}, complementarity {:.1e}",
            sol.active_cones, k.balance, k.cone_violation, k.stationarity, k.dual_cone_violation, k.complementarity
        ));
    }
    ctx.say(format!(
        "  force closure ({:?}{}): {} (margin {:.4e}, rank {}/{}); epsilon = {:.6} (upper bound {:.6}, L = {:.4} m)",
        fc.method,
        fc.facets.map(|k| format!(", {k} edges per cone")).unwrap_or_default(),
        if fc.force_closure { "yes" } else { "no" },
        fc.margin,
        fc.rank,
        fc.wrench_dim,
        eps.epsilon,
        eps.upper_bound,
        eps.torque_length
    ));
}

fn model_with_length(model: GraspModel, s: &ScenarioSettings) -> anyhow::Result<GraspModel> {
    Ok(match s.torque_length {
        Some(l) => model.with_torque_length(l)?,
        None => model,
    })
}

/// Runs `grasp2d`.
pub fn run_2d(args: Args2d, ctx: &Ctx) -> anyhow::Result<ExitCode> {
    if args.print_example {
        ctx.print(EXAMPLE_DISC);
        return Ok(ExitCode::SUCCESS);
    }
    let t0 = Instant::now();
    let mut sc: Scenario2d = read_scenario(
        args.scenario.as_deref(),
        args.example.as_deref().map(|n| (n, EXAMPLE_DISC)),
    )?;
    objective_override(&mut sc.settings, args.objective.as_deref())?;
    sc.settings.validate()?;
    let s = sc.settings;
    let model = model_with_length(GraspModel::planar(&sc.contact)?, &s)?;
    let w = external_wrench_2d(&sc.load)?;
    let two = sc.contact.len() == 2;
    if s.method == Method::Reduced && !two {
        bail!(
            "settings.method = \"reduced\" needs exactly 2 contacts, got {}",
            sc.contact.len()
        );
    }
    if let Some(t) = &sc.title {
        ctx.say(t);
    }
    let sol = optimal_forces(&model, &w, &s.force())?;
    let reduced = if two && s.method != Method::Conic {
        Some(two_finger_2d(
            &[sc.contact[0], sc.contact[1]],
            &sc.load,
            s.objective,
            s.active_tol,
        )?)
    } else {
        None
    };
    let cross_check = match (&reduced, s.method) {
        (Some(r), Method::Both) => {
            let mut dmax: f64 = 0.0;
            for (a, b) in sol.contacts.iter().zip(&r.contacts) {
                for (x, y) in a.force.iter().zip(&b.force) {
                    dmax = dmax.max((x - y).abs());
                }
            }
            let od = match (sol.objective, r.objective) {
                (Some(a), Some(b)) => (a - b).abs(),
                _ => 0.0,
            };
            let same_status =
                (sol.status == ForceStatus::Infeasible) == (r.status == ForceStatus::Infeasible);
            Some(CrossCheck {
                objective_difference: od,
                max_force_difference: dmax,
                agree: same_status && sol.active_cones == r.active_cones,
            })
        }
        _ => None,
    };
    let fc = force_closure(&model, &s.closure())?;
    let eps = epsilon_quality(&model, s.facets)?;
    // The forces to report and draw: the conic ones unless only the reduction was asked.
    let (status, objective, contacts, active) = match (&reduced, s.method) {
        (Some(r), Method::Reduced) => (
            r.status,
            r.objective,
            r.contacts.clone(),
            r.active_cones.clone(),
        ),
        _ => (
            sol.status,
            sol.objective,
            sol.contacts.clone(),
            sol.active_cones.clone(),
        ),
    };
    let results = Results {
        status,
        objective_kind: s.objective,
        objective,
        forces: contacts.iter().map(|c| c.force.clone()).collect(),
        active_cones: &active,
        contacts: &contacts,
        kkt: sol.kkt,
        balance_multipliers: &sol.balance_multipliers,
        iterations: sol.iterations,
        polished: sol.polished,
        external_wrench: w.to_vec(),
        torque_length: model.torque_length,
        force_closure: fc,
        epsilon: eps,
        reduced,
        cross_check,
    };
    ensure_finite("grasp2d", &results)?;
    summarize(ctx, &model, &sol, &results.force_closure, &results.epsilon);
    if let Some(r) = &results.reduced {
        if let (Some(o), Some(l), Some(f1x)) = (r.objective, r.squeeze, r.f1x) {
            ctx.say(format!(
                "  reduction (eqs. 2.4-2.5): objective = {o:.6}, f1x = {f1x:.6} N, squeeze = {l:.6} N, active cones {:?}",
                r.active_cones
            ));
        } else {
            ctx.say(format!("  reduction (eqs. 2.4-2.5): {:?}", r.status));
        }
    }
    if let Some(c) = &results.cross_check {
        ctx.say(format!(
            "  cross-check conic vs reduction: |d objective| = {:.2e}, max |d f| = {:.2e} N, {}",
            c.objective_difference,
            c.max_force_difference,
            if c.agree { "agree" } else { "DISAGREE" }
        ));
    }
    if let Some(p) = &args.plot {
        let mut d = ForceDiagram::new(sc.title.as_deref().unwrap_or("grasp2d"));
        d.outline = sc.object.as_ref().map(|o| match o {
            ObjectShape::Circle { center, radius } => Outline::Circle {
                center: (center[0], center[1]),
                radius: *radius,
            },
            ObjectShape::Polygon { vertices } => {
                Outline::Polygon(vertices.iter().map(|v| (v[0], v[1])).collect())
            }
        });
        for (i, c) in model.contacts.iter().enumerate() {
            let f = contacts.get(i);
            d.contacts.push(DiagramContact {
                position: (c.position[0], c.position[1]),
                normal: (c.normal[0], c.normal[1]),
                mu: c.mu,
                force: f.map(|f| (f.force[0], f.force[1])),
                active: active.contains(&i),
                label: format!("f{}", i + 1),
            });
        }
        let mut k = sc.contact.len();
        for l in &sc.load {
            match *l {
                Load2::Force { point, force } => {
                    k += 1;
                    d.loads.push(DiagramLoad {
                        point: (point[0], point[1]),
                        force: (force[0], force[1]),
                        label: format!("f{k}"),
                    });
                }
                Load2::Gravity { com, mass, g } => d.loads.push(DiagramLoad {
                    point: (com[0], com[1]),
                    force: (mass * g[0], mass * g[1]),
                    label: "m g".into(),
                }),
                // A general wrench has no point of application to draw.
                Load2::Wrench { .. } => {}
            }
        }
        d.write(p)?;
        ctx.say(format!("  wrote {}", p.display()));
    }
    let env =
        Envelope::new("grasp2d", &sc, &results).with_timing("total_s", t0.elapsed().as_secs_f64());
    write_json(args.json.as_deref(), env)?;
    Ok(outcome(status == ForceStatus::Optimal))
}

/// Runs `grasp3d`.
pub fn run_3d(args: Args3d, ctx: &Ctx) -> anyhow::Result<ExitCode> {
    if args.print_example {
        ctx.print(EXAMPLE_TRIPOD);
        return Ok(ExitCode::SUCCESS);
    }
    let t0 = Instant::now();
    let mut sc: Scenario3d = read_scenario(
        args.scenario.as_deref(),
        args.example.as_deref().map(|n| (n, EXAMPLE_TRIPOD)),
    )?;
    objective_override(&mut sc.settings, args.objective.as_deref())?;
    sc.settings.validate()?;
    let s = sc.settings;
    if s.method == Method::Reduced {
        bail!("settings.method = \"reduced\" exists only in 2D (grasp2d)");
    }
    let model = model_with_length(GraspModel::spatial(&sc.contact)?, &s)?;
    let w = external_wrench_3d(&sc.load)?;
    if let Some(t) = &sc.title {
        ctx.say(t);
    }
    let sol = optimal_forces(&model, &w, &s.force())?;
    let fc = force_closure(&model, &s.closure())?;
    let eps = epsilon_quality(&model, s.facets)?;
    let results = Results {
        status: sol.status,
        objective_kind: s.objective,
        objective: sol.objective,
        forces: sol.contacts.iter().map(|c| c.force.clone()).collect(),
        active_cones: &sol.active_cones,
        contacts: &sol.contacts,
        kkt: sol.kkt,
        balance_multipliers: &sol.balance_multipliers,
        iterations: sol.iterations,
        polished: sol.polished,
        external_wrench: w.to_vec(),
        torque_length: model.torque_length,
        force_closure: fc,
        epsilon: eps,
        reduced: None,
        cross_check: None,
    };
    ensure_finite("grasp3d", &results)?;
    summarize(ctx, &model, &sol, &results.force_closure, &results.epsilon);
    let env =
        Envelope::new("grasp3d", &sc, &results).with_timing("total_s", t0.elapsed().as_secs_f64());
    write_json(args.json.as_deref(), env)?;
    Ok(outcome(sol.status == ForceStatus::Optimal))
}
