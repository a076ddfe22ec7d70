//! `softgrasp squeeze2d`: squeeze a planar soft object between two rigid fingers (SPEC §8,
//! thesis §2.2.2): a given, pure or stable squeeze, every contact event, the contact segments
//! with their stick and slip parts. Parses flags or a TOML scenario, calls
//! `grasp::squeeze2d`, prints a summary and writes the JSON, the `.vtu` series, plots and a
//! picture. See docs/commands/squeeze2d.md.
use crate::common::{ensure_finite, write_json, Ctx};
use anyhow::Context;
use softgrasp::grasp::squeeze2d::{
    self, FingerKind, Squeeze2dResult, Squeeze2dSettings, Squeeze2dSetup, SqueezeMode,
};
use softgrasp::grasp::GraspError;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `softgrasp squeeze2d`. Every flag overrides the scenario file's value; without
/// either, the default of `Squeeze2dSettings` applies (given in brackets).
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// TOML scenario file (keys of `Squeeze2dSettings`, see docs/commands/squeeze2d.md).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Print a commented example scenario and exit.
    #[arg(long)]
    pub print_example: bool,
    /// Built-in object: disc, ring, ellipse [disc].
    #[arg(long, conflicts_with = "mesh")]
    pub object: Option<String>,
    /// 2D mesh file (.msh, .vtk, .vtu, .mesh; triangles in a plane z = const), in metres.
    #[arg(long, short = 'm')]
    pub mesh: Option<PathBuf>,
    /// Edge length of a generated mesh, m [half the mesher's default: radius / 16 for the disc].
    #[arg(long, allow_negative_numbers = true)]
    pub edge: Option<f64>,
    /// Young's modulus E, Pa [1e5].
    #[arg(long, allow_negative_numbers = true)]
    pub young: Option<f64>,
    /// Poisson's ratio ν [0.3].
    #[arg(long, allow_negative_numbers = true)]
    pub poisson: Option<f64>,
    /// Thickness of the plane-stress body, m [0.01].
    #[arg(long, allow_negative_numbers = true)]
    pub thickness: Option<f64>,
    /// Finger–object friction coefficient μ [0.3].
    #[arg(long, allow_negative_numbers = true)]
    pub mu: Option<f64>,
    /// Finger shape: flat or round [flat].
    #[arg(long)]
    pub finger: Option<String>,
    /// Flat: half-length; round: radius, m [flat 0.6 × half-width across the grip line; round
    /// 0.5 × half-width along it].
    #[arg(long, allow_negative_numbers = true)]
    pub finger_size: Option<f64>,
    /// Direction of the grip line, degrees from +x [0].
    #[arg(long, allow_negative_numbers = true)]
    pub axis: Option<f64>,
    /// Contact points "x0,y0,x1,y1" (m) instead of the grip line: each finger touches the
    /// nearest boundary node, its face along the boundary there.
    #[arg(long, value_delimiter = ',', num_args = 1, allow_hyphen_values = true)]
    pub contacts: Option<Vec<f64>>,
    /// Squeeze magnitude s, m: the norm of the stacked finger translations [an approach of
    /// 5 % of the width along the grip line].
    #[arg(long, allow_negative_numbers = true)]
    pub squeeze: Option<f64>,
    /// given, pure (no rigid-motion component) or stable (least potential energy) [given].
    #[arg(long)]
    pub mode: Option<String>,
    /// Finger translation directions "dx0,dy0,dx1,dy1" for --mode given, scaled to unit norm
    /// [toward each other along the grip line].
    #[arg(long, value_delimiter = ',', num_args = 1, allow_hyphen_values = true)]
    pub direction: Option<Vec<f64>>,
    /// A third force "px,py,fx,fy" (point in m, force in N) to resist with the least finger
    /// work; the squeeze is then found, not given [none].
    #[arg(long, value_delimiter = ',', num_args = 1, allow_hyphen_values = true)]
    pub push: Option<Vec<f64>>,
    /// Write the JSON result here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Output folder: .vtu + .pvd series, PNG + SVG picture and plots.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// The built-in example scenario (printed by `--print-example`).
pub const EXAMPLE: &str = r#"# softgrasp squeeze2d scenario: every key is optional (defaults in brackets).
example = "ellipse"        # disc | ring | ellipse                          [disc]
# shape = { shape = "polygon", vertices = [[0.0, 0.0], [0.08, 0.0], [0.04, 0.06]] }
# mesh = "part.msh"        # a 2D mesh file instead, in metres
# edge = 0.005             # m                                              [shape's default]
young = 1.0e5              # Pa                                             [1e5]
poisson = 0.3              #                                                [0.3]
thickness = 0.01           # m                                              [0.01]
mu = 0.3                   # finger friction                                [0.3]
finger = "flat"            # flat | round                                   [flat]
# finger_size = 0.03       # flat: half-length, round: radius, m            [from the object]
axis = 30.0                # grip line, degrees from +x                     [0]
# contacts = [[-0.05, 0.0], [0.05, 0.0]]   # contact points instead of the grip line
# squeeze = 0.004          # magnitude of the stacked finger translations, m [5 % approach]
mode = "pure"              # given | pure | stable                          [given]
# direction = [[1.0, 0.0], [-1.0, 0.0]]    # mode = "given": d0, d1         [toward each other]
# third_force = { point = [0.05, 0.0], force = [-0.5, 0.0] }  # resist it with least work (no mode)

[engine]                   # contact engine (docs/contact.md)
max_slip_turn = 0.05       # rad                                            [0.05]
"#;

fn pair(flag: &str, v: &[f64]) -> anyhow::Result<[[f64; 2]; 2]> {
    if v.len() != 4 {
        anyhow::bail!(
            "{flag}: expected 4 comma-separated numbers, got {}",
            v.len()
        );
    }
    Ok([[v[0], v[1]], [v[2], v[3]]])
}

fn settings_from(a: &Args) -> anyhow::Result<Squeeze2dSettings> {
    let mut s = match &a.scenario {
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            Squeeze2dSettings::from_toml(&text)
                .map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?
        }
        None => Squeeze2dSettings::default(),
    };
    if let Some(o) = &a.object {
        squeeze2d::example_shape(o)?;
        s.example = Some(o.clone());
        s.shape = None;
        s.mesh = None;
    }
    if let Some(m) = &a.mesh {
        s.mesh = Some(m.clone());
        s.example = None;
        s.shape = None;
    }
    macro_rules! set {
        ($($f:ident),*) => { $( if let Some(v) = a.$f { s.$f = v; } )* };
    }
    set!(young, poisson, thickness, mu, axis);
    if a.edge.is_some() {
        s.edge = a.edge;
    }
    if a.finger_size.is_some() {
        s.finger_size = a.finger_size;
    }
    if a.squeeze.is_some() {
        s.squeeze = a.squeeze;
    }
    if let Some(f) = &a.finger {
        s.finger = match f.as_str() {
            "flat" => FingerKind::Flat,
            "round" => FingerKind::Round,
            other => anyhow::bail!("--finger {other}: expected flat or round"),
        };
    }
    if let Some(m) = &a.mode {
        s.mode = match m.as_str() {
            "given" => SqueezeMode::Given,
            "pure" => SqueezeMode::Pure,
            "stable" => SqueezeMode::Stable,
            other => anyhow::bail!("--mode {other}: expected given, pure or stable"),
        };
    }
    if let Some(c) = &a.contacts {
        s.contacts = Some(pair("--contacts", c)?);
    }
    if let Some(d) = &a.direction {
        s.direction = Some(pair("--direction", d)?);
    }
    if let Some(p) = &a.push {
        let v = pair("--push", p)?;
        s.third_force = Some(squeeze2d::ThirdForce {
            point: v[0],
            force: v[1],
        });
    }
    s.validate()?;
    Ok(s)
}

/// Runs `softgrasp squeeze2d`.
pub fn run(a: Args, ctx: &Ctx) -> anyhow::Result<ExitCode> {
    if a.print_example {
        ctx.print(EXAMPLE);
        return Ok(ExitCode::SUCCESS);
    }
    let settings = settings_from(&a)?;
    let t0 = std::time::Instant::now();
    let setup = Squeeze2dSetup::new(&settings)?;
    ctx.say(format!(
        "squeeze2d: {} — {} nodes, {} triangles, E {} Pa, ν {}, μ {}, {:?} fingers; width {:.4} m along the grip line",
        setup.label,
        setup.mesh.nodes.len(),
        setup.mesh.tris.len(),
        settings.young,
        settings.poisson,
        settings.mu,
        settings.finger,
        setup.width
    ));
    let sp = ctx.spinner(match settings.mode {
        _ if settings.third_force.is_some() => "least-work resistance of the push",
        SqueezeMode::Given => "squeeze",
        SqueezeMode::Pure => "pure-squeeze search",
        SqueezeMode::Stable => "stable-squeeze search",
    });
    let res = squeeze2d::run(&setup);
    sp.finish_and_clear();
    let res = match res {
        Ok(r) => r,
        Err(GraspError::Breakdown { reason }) => {
            eprintln!("error: numerical breakdown (not a physical outcome): {reason}");
            return Ok(ExitCode::from(1));
        }
        Err(e) => return Err(e.into()),
    };
    let secs = t0.elapsed().as_secs_f64();
    ensure_finite(&format!("squeeze of {}", setup.label), &res)?;
    summarize(&res, ctx, secs);
    if let Some(dir) = &a.out {
        let files = write_outputs(dir, &setup, &res)?;
        ctx.say(format!("wrote {} files to {}", files, dir.display()));
    }
    let env =
        softgrasp::report::Envelope::new("squeeze2d", &settings, &res).with_timing("time_s", secs);
    write_json(a.json.as_deref(), env)?;
    if res.run.status.completed() && !res.run.held {
        ctx.say("FAIL: the squeeze completed but a finger does not press on the object at the end (it never touched it — a flat finger shorter than the side it faces passes between the side's nodes — or the object turned out of the grip)");
    }
    Ok(if res.run.status.completed() && res.run.held {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

fn summarize(res: &Squeeze2dResult, ctx: &Ctx, secs: f64) {
    let r = &res.run;
    let d = r.direction;
    let what = if res.third_force.is_some() {
        "Least-work resisting".to_string()
    } else {
        format!("{:?}", res.mode)
    };
    ctx.say(format!(
        "{what} squeeze: s = {:.4e} m along d0 = ({:.5}, {:.5}), d1 = ({:.5}, {:.5}); approach {:.4e} m",
        r.squeeze, d[0][0], d[0][1], d[1][0], d[1][1], res.approach
    ));
    if let Some(p) = &res.pure {
        ctx.say(format!(
            "  pure search: {} Newton iterations, {} squeezes, rigid component {:.2e}",
            p.iterations, p.evaluations, p.residual
        ));
    }
    if let Some(t) = &res.third_force {
        ctx.say(format!(
            "  push ({:.4}, {:.4}) N at node {} ({:.4}, {:.4}): least finger work {:.4e} J at σ = {:.4e} m (σ_min {:.4e}), {} squeezes",
            t.push.force[0],
            t.push.force[1],
            t.node,
            t.node_position[0],
            t.node_position[1],
            t.work,
            t.sigma,
            t.sigma_min,
            t.evaluations
        ));
        if let (Some(rf), Some(d)) = (&t.rigid.least_squeeze_forces, t.rigid.relative_difference) {
            ctx.say(format!(
                "  rigid optimum at the same points (§2.2.1): f0 ({:.4}, {:.4}) N, f1 ({:.4}, {:.4}) N; soft differs by {:.2e} (relative)",
                rf[0][0], rf[0][1], rf[1][0], rf[1][1], d
            ));
        }
    }
    if let Some(s) = &res.stable {
        ctx.say(format!(
            "  stable search: φ = {:.4}° from the grip line, {} squeezes",
            s.angle_deg, s.evaluations
        ));
    }
    let mut counts = [0usize; 4];
    for e in &r.events {
        let i = match e.kind.as_str() {
            "A" => 0,
            "B" => 1,
            "C" => 2,
            _ => 3,
        };
        counts[i] += 1;
    }
    ctx.say(format!(
        "  events A {} B {} C {} D {} in {} batches; status {:?}",
        counts[0],
        counts[1],
        counts[2],
        counts[3],
        r.history.len(),
        r.status
    ));
    let l = r.last();
    for k in 0..2 {
        let seg = &l.contact_segments[k];
        let stick: usize = seg
            .parts
            .iter()
            .filter(|p| p.mode == "stick")
            .map(|p| p.nodes.len())
            .sum();
        let f = l.finger_forces[k];
        ctx.say(format!(
            "  finger {k}: force ({:.4}, {:.4}) N, contact segment {:.3} mm, {} nodes ({} stick, {} slip)",
            f[0],
            f[1],
            1e3 * seg.length,
            seg.nodes.len(),
            stick,
            seg.nodes.len() - stick
        ));
    }
    let rc = &r.rigid_motion_component;
    ctx.say(format!(
        "  work {:.4e} J, strain energy {:.4e} J, dissipation {:.2e} J; rigid-motion component {:.2e} (t_x {:.2e} m, t_y {:.2e} m, r {:.2e} rad{})",
        l.work,
        l.strain_energy,
        r.dissipation,
        rc.relative,
        rc.tx,
        rc.ty,
        rc.r,
        if rc.indeterminate_modes > 0 {
            format!(", {} unresisted mode(s) removed", rc.indeterminate_modes)
        } else {
            String::new()
        }
    ));
    ctx.say(format!(
        "  invariants: equilibrium {:.1e}, resultant {:.1e}, cone {:.1e}, penetration {:.1e} m, energy {:.1e}; {:.2} s",
        r.invariants.equilibrium,
        r.invariants.resultant,
        r.invariants.cone,
        r.invariants.penetration,
        r.invariants.energy,
        secs
    ));
}

/// Writes the `.vtu` series, the picture and the plots; returns the number of files.
fn write_outputs(
    dir: &Path,
    setup: &Squeeze2dSetup,
    res: &Squeeze2dResult,
) -> anyhow::Result<usize> {
    use softgrasp::mesh::io::vtu::{write_pvd, write_vtu_tri, Field, FieldData};
    use softgrasp::report::plot::{LinePlot, Series};
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut files = 0;
    let n = setup.mesh.nodes.len();
    let mut entries = Vec::new();
    for (i, h) in res.run.history.iter().enumerate() {
        let disp: Vec<[f64; 3]> = (0..n)
            .map(|k| [h.displacement[2 * k], h.displacement[2 * k + 1], 0.0])
            .collect();
        let mut mode = vec![0.0; n];
        let mut force = vec![[0.0; 3]; n];
        for seg in &h.contact_segments {
            for p in &seg.parts {
                for &a in &p.nodes {
                    mode[a] = if p.mode == "stick" { 1.0 } else { 2.0 };
                }
            }
            for (a, f) in seg.nodes.iter().zip(&seg.forces) {
                force[*a] = [f[0], f[1], 0.0];
            }
        }
        let name = format!("squeeze2d_{i:04}.vtu");
        write_vtu_tri(
            &dir.join(&name),
            &setup.mesh,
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
        entries.push((h.squeeze, PathBuf::from(name)));
        files += 1;
    }
    write_pvd(&dir.join("squeeze2d.pvd"), &entries).context("writing squeeze2d.pvd")?;
    files += 1;
    files += write_picture(dir, setup, res)?;
    let mm = 1e3;
    let hist = &res.run.history;
    let series = |label: &str, f: &dyn Fn(&squeeze2d::Snapshot) -> f64| {
        Series::line(label, hist.iter().map(|h| (mm * h.squeeze, f(h))).collect()).with_markers()
    };
    let force = LinePlot::new(
        &format!("{}: finger force", setup.label),
        "squeeze s (mm)",
        "finger force |F| (N)",
    )
    .series(series("finger 0", &|h| {
        h.finger_forces[0][0].hypot(h.finger_forces[0][1])
    }))
    .series(series("finger 1", &|h| {
        h.finger_forces[1][0].hypot(h.finger_forces[1][1])
    }));
    let seg = LinePlot::new(
        &format!("{}: contact segment length", setup.label),
        "squeeze s (mm)",
        "contact segment length (mm)",
    )
    .series(series("finger 0", &|h| mm * h.contact_segments[0].length))
    .series(series("finger 1", &|h| mm * h.contact_segments[1].length));
    let mut plots = vec![(force, "finger_force"), (seg, "contact_segments")];
    if let Some(st) = &res.stable {
        plots.push((
            LinePlot::new(
                &format!("{}: strain energy of relative squeezes", setup.label),
                "angle φ of d0 from the grip line (°)",
                "strain energy U (J)",
            )
            .series(Series::line("U(φ)", st.sweep.clone()).with_markers())
            .series(
                Series::line(
                    "stable squeeze",
                    vec![(st.angle_deg, res.run.last().strain_energy)],
                )
                .with_markers(),
            ),
            "stable_sweep",
        ));
    }
    for (plot, stem) in &plots {
        for ext in ["png", "svg"] {
            let p = dir.join(format!("{stem}.{ext}"));
            plot.write(&p)
                .with_context(|| format!("writing {}", p.display()))?;
            files += 1;
        }
    }
    Ok(files)
}

fn write_picture(
    dir: &Path,
    setup: &Squeeze2dSetup,
    res: &Squeeze2dResult,
) -> anyhow::Result<usize> {
    use softgrasp::contact::Shape;
    use softgrasp::report::planar::{ContactMark, FingerOutline, SqueezePicture};
    let l = res.run.last();
    let u = &l.displacement;
    let x = |a: usize| {
        let p = setup.mesh.nodes[a];
        (p[0] + u[2 * a], p[1] + u[2 * a + 1])
    };
    let mut pic = SqueezePicture::new(&format!(
        "{}: {} squeeze s = {:.2} mm, μ = {}",
        setup.label,
        if res.third_force.is_some() {
            "least-work resisting".to_string()
        } else {
            format!("{:?}", res.mode)
        },
        1e3 * res.run.squeeze,
        setup.settings.mu
    ));
    pic.triangles = setup.mesh.tris.iter().map(|t| t.map(x)).collect();
    for (k, f) in setup.fingers.iter().enumerate() {
        let off = [
            res.run.squeeze * res.run.direction[k][0],
            res.run.squeeze * res.run.direction[k][1],
        ];
        pic.fingers.push(match &f.shape {
            Shape::BoundedPlane {
                point,
                normal,
                extent,
            } => {
                let t = (-normal[1], normal[0]);
                let c = (point[0] + off[0], point[1] + off[1]);
                FingerOutline::Segment([
                    (c.0 - extent * t.0, c.1 - extent * t.1),
                    (c.0 + extent * t.0, c.1 + extent * t.1),
                ])
            }
            Shape::Sphere { center, radius } => {
                FingerOutline::Circle((center[0] + off[0], center[1] + off[1]), *radius)
            }
            Shape::Plane { point, normal } => {
                let t = (-normal[1], normal[0]);
                let c = (point[0] + off[0], point[1] + off[1]);
                let e = setup.width;
                FingerOutline::Segment([
                    (c.0 - e * t.0, c.1 - e * t.1),
                    (c.0 + e * t.0, c.1 + e * t.1),
                ])
            }
        });
        let seg = &l.contact_segments[k];
        for p in &seg.parts {
            for &a in &p.nodes {
                pic.contacts.push(ContactMark {
                    position: x(a),
                    stick: p.mode == "stick",
                });
            }
        }
        if let Some(e) = seg.ends {
            let mid = (0.5 * (e[0][0] + e[1][0]), 0.5 * (e[0][1] + e[1][1]));
            pic.arrows
                .push((mid, (l.finger_forces[k][0], l.finger_forces[k][1])));
        }
    }
    if let Some(t) = &res.third_force {
        let n = t.node;
        pic.arrows.push((x(n), (t.push.force[0], t.push.force[1])));
    }
    let mut files = 0;
    for ext in ["png", "svg"] {
        let p = dir.join(format!("squeeze.{ext}"));
        pic.write(&p)
            .with_context(|| format!("writing {}", p.display()))?;
        files += 1;
    }
    Ok(files)
}
