//! `softgrasp pickup`: pick up a soft object with two hemispherical fingertips (SPEC §9,
//! thesis Algorithms 1–2). Parses flags or a TOML scenario, calls `grasp::pickup::run`,
//! prints a summary and writes the JSON, the `.vtu` series, plots and a picture of the grasp.
//! See docs/commands/pickup.md.
use crate::common::{ensure_finite, outcome, write_json, Ctx};
use anyhow::Context;
use softgrasp::grasp::pickup::{self, PickupResult, PickupSettings, PickupSetup};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `softgrasp pickup`. Every flag overrides the scenario file's value; without
/// either, the default of `PickupSettings` applies (given in brackets).
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// TOML scenario file (keys of `PickupSettings`, see docs/commands/pickup.md).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Print a commented example scenario and exit.
    #[arg(long)]
    pub print_example: bool,
    /// Built-in object: tomato, orange, steamed-bun, football [tomato].
    #[arg(long)]
    pub object: Option<String>,
    /// Mesh file (.msh, .vtk, .vtu, .mesh, .node) or closed surface (.stl, .obj, .ply).
    #[arg(long, short = 'm')]
    pub mesh: Option<PathBuf>,
    /// Edge length of a generated mesh, m [the preset's].
    #[arg(long, allow_negative_numbers = true)]
    pub edge: Option<f64>,
    #[command(flatten)]
    pub units: crate::body::FileUnits,
    /// Young's modulus E, Pa [the preset's; 2.5e5 for a file].
    #[arg(long, allow_negative_numbers = true)]
    pub young: Option<f64>,
    /// Poisson's ratio ν [the preset's; 0.3 for a file].
    #[arg(long, allow_negative_numbers = true)]
    pub poisson: Option<f64>,
    /// Density ρ, kg/m³ [the preset's; 1000 for a file].
    #[arg(long, allow_negative_numbers = true, conflicts_with = "weight")]
    pub density: Option<f64>,
    /// Total weight, N (sets the density) [from the density].
    #[arg(long, allow_negative_numbers = true)]
    pub weight: Option<f64>,
    /// Friction coefficient of finger and table contacts [the preset's μ; 0.5 for a file].
    #[arg(long, allow_negative_numbers = true)]
    pub mu: Option<f64>,
    /// Object–finger friction μ_F [--mu].
    #[arg(long, allow_negative_numbers = true)]
    pub mu_finger: Option<f64>,
    /// Object–table friction μ_p [--mu].
    #[arg(long, allow_negative_numbers = true)]
    pub mu_table: Option<f64>,
    /// Fingertip radius R, m [0.01].
    #[arg(long, allow_negative_numbers = true)]
    pub radius: Option<f64>,
    /// Height of the grip axis above the table, m [the settled centre of mass].
    #[arg(long, allow_negative_numbers = true)]
    pub height: Option<f64>,
    /// Azimuth of the grip axis, degrees from +x [across the narrowest width].
    #[arg(long, allow_negative_numbers = true)]
    pub axis: Option<f64>,
    /// Downward tilt of the squeeze directions, degrees [10].
    #[arg(long, allow_negative_numbers = true)]
    pub tilt: Option<f64>,
    /// Squeeze step per finger, m [5e-4].
    #[arg(long, allow_negative_numbers = true)]
    pub step: Option<f64>,
    /// Largest finger travel, m [0.35 × the object's half-width along the axis].
    #[arg(long, allow_negative_numbers = true)]
    pub max_depth: Option<f64>,
    /// Largest principal strain before the squeeze stops [0.2].
    #[arg(long, allow_negative_numbers = true)]
    pub max_strain: Option<f64>,
    /// Lift height after a passed lift test, m [0.005].
    #[arg(long, allow_negative_numbers = true)]
    pub lift_height: Option<f64>,
    /// Levels of local refinement of the mesh near the fingertips' paths (each halves the
    /// edge there; more nodes under each fingertip, several times the time) [0].
    #[arg(long)]
    pub refine: Option<usize>,
    /// Resting facet by stability rank, 0 = most stable [keep a resting body, else 0].
    #[arg(long)]
    pub rest_facet: Option<usize>,
    /// Rest on the stable facet whose outward normal is nearest to this direction "x,y,z".
    #[arg(long, value_delimiter = ',', num_args = 1, allow_hyphen_values = true)]
    pub orientation: Option<Vec<f64>>,
    /// Treat the mesh as a sagged scan on its resting facet: recover the gravity-free shape
    /// first (SPEC §4), then pick it up [off].
    #[arg(long)]
    pub rest_shape: bool,
    /// Skip the grasp margins after the lift (extra body force along ±x, ±y, ±z and twist
    /// about the grip axis before the grip fails) [margins on].
    #[arg(long)]
    pub no_margins: bool,
    /// Cap of the margin ramps, object weights (twists: × W × radius of gyration) [5].
    #[arg(long, allow_negative_numbers = true)]
    pub margin_cap: Option<f64>,
    /// Slip (twists: motion of any node) that ends a margin test, m [0.05 × radius].
    #[arg(long, allow_negative_numbers = true)]
    pub margin_slip: Option<f64>,
    /// Write the JSON result here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Output folder: .vtu + .pvd series, PNG + SVG plots, a picture of the grasp.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write the replayable contact problem here (`softgrasp contact replay FILE`): the
    /// failing stage on a breakdown (of the pickup or of a margin test), else the whole pickup.
    #[arg(long)]
    pub dump: Option<PathBuf>,
}

/// The built-in example scenario (printed by `--print-example`).
pub const EXAMPLE: &str = r#"# softgrasp pickup scenario: every key is optional (defaults in brackets).
# Top-level keys first: in TOML every key after a [table] header belongs to that table.
mu = 0.34                  # finger and table friction                   [the preset's]
# mu_finger = 0.34         #                                             [mu]
# mu_table = 0.5           #                                             [mu]
radius = 0.01              # fingertip radius, m                         [0.01]
# height = 0.036           # grip height above the table, m              [settled centre of mass]
# axis = 0.0               # grip azimuth, degrees from +x               [narrowest width]
tilt = 10.0                # squeeze tilt below horizontal, degrees      [10]
step = 0.0005              # squeeze step per finger, m                  [5e-4]
# max_depth = 0.01         # largest finger travel, m                    [0.35 x half-width]
max_strain = 0.2           # stop when the strain passes this            [0.2]
strain_measure = "fingertip" # or "element" (docs/commands/pickup.md)    [fingertip]
lift_height = 0.005        # m                                           [0.005]
# margins = false          # grasp margins after the lift                [true]
# margin_cap = 5.0         # margin ramps up to this many weights        [5]
# margin_slip = 0.0005     # slip that ends a margin test, m             [0.05 x radius]
# rest_facet = 0           # stability rank of the resting facet         [keep, else 0]
# refine = 1               # levels of local refinement near the fingertips [0]
# rest_shape = true        # the mesh is a sagged scan: recover its gravity-free shape first [false]

[body]
object = "orange"          # tomato | orange | steamed-bun | football    [tomato]
# mesh = "scan.stl"        # or a mesh file (exclusive with object)
# edge = 0.008             # m, generated meshes                         [the preset's]
# young = 1.4e5            # Pa                                          [the preset's]
# poisson = 0.4            #                                             [the preset's]
# weight = 1.868           # N (or density = 950, kg/m^3)                [the preset's]

[engine]                   # contact engine (docs/contact.md)
max_slip_turn = 0.05       # rad                                         [0.05]
"#;

fn settings_from(a: &Args) -> anyhow::Result<PickupSettings> {
    let mut s = match &a.scenario {
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            PickupSettings::from_toml(&text).map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?
        }
        None => PickupSettings::default(),
    };
    if a.object.is_some() || a.mesh.is_some() {
        s.body.object = a.object.clone();
        s.body.mesh = a.mesh.clone();
    }
    macro_rules! set {
        ($field:expr, $flag:expr) => {
            if let Some(v) = $flag.clone() {
                $field = v;
            }
        };
    }
    macro_rules! set_opt {
        ($field:expr, $flag:expr) => {
            if $flag.is_some() {
                $field = $flag.clone();
            }
        };
    }
    set_opt!(s.body.edge, a.edge);
    set_opt!(s.body.units, a.units.units);
    set_opt!(s.body.scale, a.units.scale);
    set_opt!(s.body.young, a.young);
    set_opt!(s.body.poisson, a.poisson);
    if a.density.is_some() {
        s.body.density = a.density;
        s.body.weight = None;
    }
    if a.weight.is_some() {
        s.body.weight = a.weight;
        s.body.density = None;
    }
    set_opt!(s.mu, a.mu);
    set_opt!(s.mu_finger, a.mu_finger);
    set_opt!(s.mu_table, a.mu_table);
    set!(s.radius, a.radius);
    set_opt!(s.height, a.height);
    set_opt!(s.axis, a.axis);
    set!(s.tilt, a.tilt);
    set!(s.step, a.step);
    set_opt!(s.max_depth, a.max_depth);
    set!(s.max_strain, a.max_strain);
    set!(s.lift_height, a.lift_height);
    set!(s.refine, a.refine);
    if a.rest_facet.is_some() {
        s.rest_facet = a.rest_facet;
        s.orientation = None;
    }
    if let Some(o) = &a.orientation {
        if o.len() != 3 {
            anyhow::bail!(
                "--orientation: expected 3 comma-separated numbers, got {}",
                o.len()
            );
        }
        s.orientation = Some([o[0], o[1], o[2]]);
        s.rest_facet = None;
    }
    if a.rest_shape {
        s.rest_shape = true;
    }
    if a.no_margins {
        s.margins = false;
    }
    set!(s.margin_cap, a.margin_cap);
    set_opt!(s.margin_slip, a.margin_slip);
    s.keep_states = a.out.is_some();
    s.validate()?;
    Ok(s)
}

/// Runs `softgrasp pickup`.
pub fn run(a: Args, ctx: &Ctx) -> anyhow::Result<ExitCode> {
    if a.print_example {
        ctx.print(EXAMPLE);
        return Ok(ExitCode::SUCCESS);
    }
    let settings = settings_from(&a)?;
    let t0 = std::time::Instant::now();
    let setup = PickupSetup::new(&settings)?;
    let t_setup = t0.elapsed().as_secs_f64();
    ctx.say(format!(
        "pickup: {} — {} nodes, {} tets, {} contact candidates; weight {:.4} N, μ finger {} table {}",
        setup.name,
        setup.mesh.nodes.len(),
        setup.mesh.tets.len(),
        setup.candidates.len(),
        setup.weight,
        setup.mu_finger,
        setup.mu_table
    ));
    let f = &setup.rest.facet;
    ctx.say(format!(
        "resting facet: rank {} of {} (nodes {:?}), stability margin {:.3e} m{}",
        f.rank,
        setup.rest.stable_facets,
        f.triangle,
        f.margin,
        if setup.rest.rotated {
            ", object rotated onto it"
        } else {
            ", as given"
        }
    ));
    let steps = (setup.travel_cap / settings.step).ceil() as u64;
    let pb = ctx.progress(steps, "squeeze");
    let mut on_progress = |p: &pickup::Progress| {
        pb.set_position(((p.depth / settings.step).round() as u64).min(steps));
        pb.set_message(format!("{} w={:.3}N", p.stage, p.liftable));
    };
    let res = pickup::run(&setup, &settings, &mut on_progress)?;
    pb.finish_and_clear();
    let secs = t0.elapsed().as_secs_f64();
    ensure_finite(&format!("pickup of {}", setup.name), &res)?;
    summarize(&res, &setup, ctx);
    if let Some(dir) = &a.out {
        let files = write_outputs(dir, &setup, &res)?;
        ctx.say(format!("wrote {} files to {}", files, dir.display()));
    }
    if let Some(p) = &a.dump {
        if let Some(prob) = &res.problem {
            let any = softgrasp::contact::AnyProblem::D3(prob.clone());
            softgrasp::report::write_atomic(p, any.to_json()?.as_bytes())
                .with_context(|| format!("writing {}", p.display()))?;
            ctx.say(format!("wrote the replayable problem to {}", p.display()));
        }
    } else if matches!(res.reason, Some(pickup::FailReason::SolverBreakdown { .. })) {
        ctx.say("rerun with --dump FILE to keep the failing stage for `softgrasp contact replay`");
    }
    if let Some(h) = refine_hint(
        res.reason.as_ref(),
        res.steps.last().map(|s| s.contacts),
        settings.refine,
    ) {
        ctx.say(h);
    }
    if res
        .margins
        .as_ref()
        .is_some_and(|m| m.force.iter().chain(&m.torque).any(|t| t.margin.is_none()))
        && a.dump.is_none()
    {
        ctx.say("a margin test broke down: rerun with --dump FILE to keep it for `softgrasp contact replay`");
    }
    let env = softgrasp::report::Envelope::new("pickup", &settings, &res)
        .with_timing("setup_s", t_setup)
        .with_timing("time_s", secs);
    write_json(a.json.as_deref(), env)?;
    Ok(outcome(res.success))
}

/// A hint after a lift test that broke down on a grip of at most four nodes per fingertip
/// (the default meshes' regime) without local refinement: the breakdowns traced there are
/// grips on one sticking node per fingertip, whose rotation about the grip axis is held only by
/// nodes carrying ~1e-6 of the grip force, on which the engine's mode determination fails
/// (docs/contact.md, limitations); `refine = 1` puts more nodes under each fingertip (seen: the
/// steamed bun at an 8.8 mm edge, μ = 1, R = 5 mm, 3 nodes per fingertip of which one sticks,
/// and the football at 7.5 mm, R = 10 mm, then end physically).
fn refine_hint(
    reason: Option<&pickup::FailReason>,
    contacts: Option<[usize; 3]>,
    refine: usize,
) -> Option<String> {
    let Some(pickup::FailReason::SolverBreakdown { stage, .. }) = reason else {
        return None;
    };
    let [c1, c2, _] = contacts?;
    (stage.starts_with("lift test") && refine == 0 && c1.min(c2) <= 4).then(|| {
        format!(
            "hint: the grip rests on {c1} and {c2} node(s) per fingertip; `--refine 1` puts more \
             nodes under each (docs/commands/pickup.md, \"Local refinement\")"
        )
    })
}

fn summarize(res: &PickupResult, setup: &PickupSetup, ctx: &Ctx) {
    if !setup.rigid.force_closure {
        ctx.say(format!(
            "FAIL no_force_closure: the first finger contacts and the table triangle are not a force closure (margin {:.3e})",
            setup.rigid.closure_margin
        ));
        return;
    }
    for s in &res.steps {
        let lt = s.lift_test.as_ref().map(|t| {
            let what = match &t.outcome {
                softgrasp::grasp::drivers::LiftOutcome::Passed => "passed".to_string(),
                softgrasp::grasp::drivers::LiftOutcome::GrossSlip { finger } => {
                    format!("gross slip of finger {}", finger + 1)
                }
                softgrasp::grasp::drivers::LiftOutcome::CannotHold { would, motion } => {
                    format!("cannot hold (would {})", would_text(*would, motion))
                }
                softgrasp::grasp::drivers::LiftOutcome::Slid { slip } => {
                    format!("slid {:.2} mm", 1e3 * slip)
                }
                softgrasp::grasp::drivers::LiftOutcome::Breakdown { status } => {
                    format!("SOLVER BREAKDOWN {status:?}")
                }
            };
            format!("liftable {:.4} N — {what}", t.liftable_weight)
        });
        ctx.say(format!(
            "  depth {:6.2} mm: squeeze force {:.3} / {:.3} N, contacts {}/{}/{} (finger 1/finger 2/table), {}",
            1e3 * s.depth,
            s.squeeze_forces[0],
            s.squeeze_forces[1],
            s.contacts[0],
            s.contacts[1],
            s.contacts[2],
            lt.unwrap_or_else(|| "no lift test".into())
        ));
    }
    match &res.reason {
        None => ctx.say(format!(
            "SUCCESS: lifted at squeeze depth {:.2} mm; {} + {} finger contact nodes; finger work {:.4e} J; held to {:.1e}; {:.2} s",
            1e3 * res.squeeze_depth.unwrap_or(0.0),
            res.contact_nodes.finger1.len(),
            res.contact_nodes.finger2.len(),
            res.work,
            res.held_residual.unwrap_or(0.0),
            res.time_s
        )),
        Some(r) => ctx.say(format!("FAIL {}: {}", r.name(), describe(r))),
    }
    if let Some(m) = &res.margins {
        let line = |t: &softgrasp::grasp::drivers::MarginTest, unit: &str| {
            use softgrasp::grasp::drivers::LiftOutcome::*;
            let v = t.margin.map(|b| format!("{b:.3e} {unit}"));
            match (&t.outcome, v) {
                (Passed, Some(v)) => format!("{} ≥ {v} (held to the cap)", t.load),
                (GrossSlip { finger }, Some(v)) => {
                    format!("{} {v} (finger {} slips)", t.load, finger + 1)
                }
                (CannotHold { would, motion }, Some(v)) => {
                    format!("{} {v} (would {})", t.load, would_text(*would, motion))
                }
                (Slid { slip }, Some(v)) => {
                    format!("{} {v} (slid {:.2} mm in the grip)", t.load, 1e3 * slip)
                }
                (o, _) => format!("{} SOLVER BREAKDOWN {o:?} (not a margin)", t.load),
            }
        };
        let force: Vec<String> = m.force.iter().map(|t| line(t, "W")).collect();
        let torque: Vec<String> = m.torque.iter().map(|t| line(t, "N·m")).collect();
        ctx.say(format!(
            "grasp margins, extra load held before the grip fails: {}",
            force.join(", ")
        ));
        ctx.say(format!(
            "  twist about the grip axis: {}",
            torque.join(", ")
        ));
    }
    ctx.say(format!(
        "events A {} B {} C {} D {}; invariants: equilibrium {:.1e}, cone {:.1e}, penetration {:.1e} m, energy {:.1e}",
        res.event_counts[0],
        res.event_counts[1],
        res.event_counts[2],
        res.event_counts[3],
        res.invariants.equilibrium,
        res.invariants.cone,
        res.invariants.penetration,
        res.invariants.energy
    ));
}

/// "slide: translation along (…)", "fall", … : what an unsupported body would do.
fn would_text(
    would: softgrasp::contact::Would,
    motion: &Option<softgrasp::contact::RigidMotion>,
) -> String {
    let what = match would {
        softgrasp::contact::Would::Slide => "slide",
        softgrasp::contact::Would::Fall => "fall",
        softgrasp::contact::Would::Jump => "jump (no quasi-static continuation)",
    };
    match motion {
        Some(m) => format!("{what}: {}", m.describe()),
        None => what.to_string(),
    }
}

fn describe(r: &pickup::FailReason) -> String {
    use pickup::FailReason::*;
    match r {
        NoForceClosure => "no force closure".into(),
        DepthLimit { by } if by == "strain" => {
            "the largest principal strain passed max_strain before a lift test passed".into()
        }
        DepthLimit { .. } => "the fingers reached max_depth before a lift test passed".into(),
        Unsupported {
            stage,
            would,
            motion,
        } => format!("{stage}: the body would {}", would_text(*would, motion)),
        SlippedDuringLift {
            status,
            table_contacts,
        } => format!(
            "the lift did not bring the object off the table ({table_contacts} table contacts left, lift stage {status:?}): it slid in or turned in the grip"
        ),
        SolverBreakdown { stage, status } => {
            format!("{stage}: {status:?} (a numerical failure, not a physical outcome)")
        }
    }
}

/// Writes the `.vtu` series, the plots and the picture; returns the number of files.
fn write_outputs(dir: &Path, setup: &PickupSetup, res: &PickupResult) -> anyhow::Result<usize> {
    use softgrasp::mesh::io::vtu::{write_pvd, write_vtu, Field, FieldData};
    use softgrasp::report::plot::{LinePlot, Series};
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut files = 0;
    let mut entries = Vec::new();
    let n = setup.mesh.nodes.len();
    for (i, s) in res.snapshots.iter().enumerate() {
        let disp: Vec<[f64; 3]> = (0..n)
            .map(|k| {
                [
                    s.displacement[3 * k],
                    s.displacement[3 * k + 1],
                    s.displacement[3 * k + 2],
                ]
            })
            .collect();
        let vm = element_von_mises(setup, &s.displacement);
        let name = format!("pickup_{i:04}.vtu");
        write_vtu(
            &dir.join(&name),
            &setup.mesh,
            &[
                Field {
                    name: "displacement",
                    data: FieldData::Vector(&disp),
                },
                Field {
                    name: "contact_force",
                    data: FieldData::Vector(&s.force),
                },
                Field {
                    name: "mode (0 free, 1 stick, 2 slip)",
                    data: FieldData::Scalar(&s.mode),
                },
            ],
            &[Field {
                name: "von_mises",
                data: FieldData::Scalar(&vm),
            }],
        )
        .with_context(|| format!("writing {name}"))?;
        entries.push((i as f64, PathBuf::from(name)));
        files += 1;
    }
    if !entries.is_empty() {
        write_pvd(&dir.join("pickup.pvd"), &entries).context("writing pickup.pvd")?;
        files += 1;
    }
    let mm = |d: f64| 1e3 * d;
    // one series over the squeeze steps: (depth in mm, value)
    let per_step = |label: &str, value: fn(&pickup::SqueezeStep) -> f64| {
        Series::line(
            label,
            res.steps.iter().map(|s| (mm(s.depth), value(s))).collect(),
        )
    };
    let w = setup.weight;
    let depths: Vec<f64> = res.steps.iter().map(|s| mm(s.depth)).collect();
    let (d0, d1) = (
        depths.first().copied().unwrap_or(0.0),
        depths.last().copied().unwrap_or(1.0),
    );
    let lift = LinePlot::new(
        &format!("{}: liftable weight", setup.name),
        "squeeze depth per finger (mm)",
        "liftable weight (N)",
    )
    .series(
        Series::line(
            "liftable weight",
            res.liftable_weight
                .iter()
                .map(|&(d, l)| (mm(d), l))
                .collect(),
        )
        .with_markers(),
    )
    .series(Series::line("object weight", vec![(d0, w), (d1, w)]));
    let target = w / (2.0 * setup.mu_finger);
    let force = LinePlot::new(
        &format!("{}: finger squeeze force", setup.name),
        "squeeze depth per finger (mm)",
        "squeeze force (N)",
    )
    .series(per_step("finger 1", |s| s.squeeze_forces[0]).with_markers())
    .series(per_step("finger 2", |s| s.squeeze_forces[1]).with_markers())
    .series(Series::line(
        "W / (2 μ_F)",
        vec![(d0, target), (d1, target)],
    ));
    let counts = LinePlot::new(
        &format!("{}: contact nodes", setup.name),
        "squeeze depth per finger (mm)",
        "contact nodes",
    )
    .series(per_step("finger 1", |s| s.contacts[0] as f64).with_markers())
    .series(per_step("finger 2", |s| s.contacts[1] as f64).with_markers())
    .series(per_step("table", |s| s.contacts[2] as f64).with_markers())
    .series(per_step("sliding", |s| s.sliding as f64));
    for (plot, stem) in [
        (&lift, "liftable_weight"),
        (&force, "finger_force"),
        (&counts, "contacts"),
    ] {
        files += write_png_svg(dir, stem, |p| plot.write(p))?;
    }
    if let Some(plot) = margins_plot(setup, res) {
        files += write_png_svg(dir, "margins", |p| plot.write(p))?;
    }
    files += write_picture(dir, setup, res)?;
    Ok(files)
}

/// Writes `DIR/STEM.png` and `DIR/STEM.svg` with `write` (which picks the format from the
/// extension); returns the number of files written.
fn write_png_svg(
    dir: &Path,
    stem: &str,
    write: impl Fn(&Path) -> Result<(), softgrasp::report::ReportError>,
) -> anyhow::Result<usize> {
    for ext in ["png", "svg"] {
        let p = dir.join(format!("{stem}.{ext}"));
        write(&p).with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(2)
}

/// The grasp margins as bars: the forces in object weights W, the twists divided by W·r_g
/// (r_g the radius of gyration about the grip axis) so that the one cap line serves both;
/// each bar coloured by how its test ended. A breakdown gets no bar: it is not a margin.
fn margins_plot(
    setup: &PickupSetup,
    res: &PickupResult,
) -> Option<softgrasp::report::plot::BarPlot> {
    use softgrasp::grasp::drivers::{LiftOutcome::*, MarginTest};
    use softgrasp::report::plot::{Bar, BarClass, BarPlot};
    let m = res.margins.as_ref()?;
    let class = |label: &str, rgb| BarClass {
        label: label.into(),
        rgb,
    };
    let classes = vec![
        class("held to the cap", (40, 160, 70)),
        class("finger slips", (240, 140, 0)),
        class("slid in the grip", (60, 110, 200)),
        class("cannot hold", (210, 40, 40)),
        class("solver breakdown (not a margin)", (150, 150, 150)),
    ];
    let twist_unit = setup.weight * m.gyration_radius;
    // a test's bar on the plotted scale (its margin / `per`), the note saying how it ended
    let bar = |t: &MarginTest, per: f64, twist: bool| {
        let (class, how) = match (&t.outcome, t.margin) {
            (Breakdown { .. }, _) | (_, None) => (4, String::new()),
            (Passed, _) => (0, "held to the cap".into()),
            (GrossSlip { finger }, _) => (1, format!("finger {} slips", finger + 1)),
            (Slid { slip }, _) => (2, format!("slid {:.2} mm", 1e3 * slip)),
            (CannotHold { would, .. }, _) => (3, format!("would {would:?}")),
        };
        let (value, note) = match t.margin.filter(|_| class != 4) {
            None => (None, "breakdown".to_string()),
            Some(b) => {
                let raw = if twist {
                    format!("{b:.2e} N·m, ")
                } else {
                    String::new()
                };
                let v = b / per;
                let at_least = if class == 0 { "≥ " } else { "" };
                (Some(v), format!("{at_least}{v:.2} ({raw}{how})"))
            }
        };
        Bar {
            label: t.load.clone(),
            value,
            class,
            note: Some(note),
        }
    };
    let cap = m.force.first().or(m.torque.first()).map_or(5.0, |t| t.cap);
    let mut plot = BarPlot::new(
        &format!(
            "{}: grasp margins (extra load held before the grip fails)",
            setup.name
        ),
        &format!(
            "forces: object weights W; twists: N·m / (W·r_g), r_g = {:.1} mm",
            1e3 * m.gyration_radius
        ),
        classes,
    )
    .reference(cap, &format!("cap ({cap} W; twists {cap} W·r_g)"));
    for t in &m.force {
        plot = plot.bar(bar(t, 1.0, false));
    }
    for t in &m.torque {
        plot = plot.bar(bar(t, twist_unit, true));
    }
    Some(plot)
}

fn element_von_mises(setup: &PickupSetup, u: &[f64]) -> Vec<f64> {
    let eps = softgrasp::fem::post::element_strains(&setup.mesh, u).unwrap_or_default();
    softgrasp::fem::post::stresses_from_strains(&setup.material, &eps)
        .iter()
        .map(softgrasp::fem::post::von_mises)
        .collect()
}

/// The grasp at the pass (the last squeeze snapshot): deformed surface coloured by von Mises,
/// contact nodes by mode, fingertips drawn.
fn write_picture(dir: &Path, setup: &PickupSetup, res: &PickupResult) -> anyhow::Result<usize> {
    use softgrasp::report::render::{Marker, SurfaceView};
    let Some(s) = res
        .snapshots
        .iter()
        .rev()
        .find(|s| s.label != "lifted")
        .or(res.snapshots.last())
    else {
        return Ok(0);
    };
    let n = setup.mesh.nodes.len();
    let x: Vec<[f64; 3]> = (0..n)
        .map(|k| {
            let p = setup.mesh.nodes[k];
            [
                p[0] + s.displacement[3 * k],
                p[1] + s.displacement[3 * k + 1],
                p[2] + s.displacement[3 * k + 2],
            ]
        })
        .collect();
    let vm = element_von_mises(setup, &s.displacement);
    // per face: the von Mises stress of its tet
    let bnd = softgrasp::mesh::boundary::boundary(&setup.mesh);
    let faces: Vec<[[f64; 3]; 3]> = bnd
        .faces
        .iter()
        .map(|f| [x[f[0]], x[f[1]], x[f[2]]])
        .collect();
    let values: Vec<f64> = bnd.face_tets.iter().map(|&t| vm[t]).collect();
    let markers: Vec<Marker> = x
        .iter()
        .zip(&s.mode)
        .filter(|(_, &m)| m > 0.0)
        .map(|(&position, &m)| Marker {
            position,
            kind: if m > 1.5 { 1 } else { 0 },
        })
        .collect();
    let view = SurfaceView {
        title: format!(
            "{} at {}, depth {:.2} mm (von Mises, Pa)",
            setup.name,
            s.label,
            1e3 * s.depth
        ),
        faces,
        values,
        markers,
        marker_labels: vec!["stick".into(), "slip".into()],
        spheres: s.finger_centers.iter().map(|&c| (c, res.radius)).collect(),
        // Across the grip axis a, from above and a little to one side, so that neither
        // fingertip hides the contact (for a along +x: the former fixed view).
        view_dir: {
            let a = res.axis;
            [a[1] - 0.55 * a[0], -a[0] - 0.55 * a[1], 0.45]
        },
        size: (900, 700),
    };
    let mut files = 0;
    for ext in ["png", "svg"] {
        let p = dir.join(format!("grasp.{ext}"));
        view.write(&p)
            .with_context(|| format!("writing {}", p.display()))?;
        files += 1;
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lift_test_breakdown_on_a_one_node_grip_hints_at_refinement() {
        let breakdown = |stage: &str| pickup::FailReason::SolverBreakdown {
            stage: stage.into(),
            status: softgrasp::contact::Status::CorrectorFailed { param: 1.0 },
        };
        let lift = breakdown("lift test after squeeze 7");
        let hint = refine_hint(Some(&lift), Some([3, 3, 0]), 0).expect("a hint");
        assert!(
            hint.contains("3 and 3 node(s)") && hint.contains("--refine 1"),
            "{hint}"
        );
        // not with refinement on, not on a many-node grip, not for another stage or reason
        assert!(refine_hint(Some(&lift), Some([1, 1, 0]), 1).is_none());
        assert!(refine_hint(Some(&lift), Some([5, 9, 0]), 0).is_none());
        assert!(refine_hint(Some(&breakdown("squeeze 3")), Some([1, 1, 9]), 0).is_none());
        let depth = pickup::FailReason::DepthLimit {
            by: "travel".into(),
        };
        assert!(refine_hint(Some(&depth), Some([1, 1, 0]), 0).is_none());
        assert!(refine_hint(None, Some([1, 1, 0]), 0).is_none());
    }
}
