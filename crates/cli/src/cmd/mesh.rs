//! `softgrasp mesh`: generate a primitive, a preset object or a planar domain, or read a
//! volume mesh or tetrahedralize a closed surface file; report counts, volume, bounding box
//! and element quality; write the mesh (`-o`, by extension) and a JSON summary (`--json`).
//! See docs/commands/mesh.md.

use crate::body::FileUnits;
use crate::common::{ensure_finite, write_json, Ctx};
use anyhow::{bail, Context};
use serde::Serialize;
use softgrasp::grasp::body;
use softgrasp::mesh::generate::{self, Planar, Primitive, Size};
use softgrasp::mesh::quality::{tet_quality, tri_quality, TetQuality, TriQuality};
use softgrasp::mesh::{surface_io, TetMesh, TriMesh};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Shapes `--shape` accepts.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ShapeKind {
    /// Ball, centred at the origin (--radius).
    Sphere,
    /// Ellipsoid, centred at the origin (--semi-axes a,b,c).
    Ellipsoid,
    /// Truncated cone on z = 0 (--bottom-radius, --top-radius, --height).
    Frustum,
    /// Box centred at the origin (--size x,y,z).
    Box,
    /// Cylinder on z = 0 (--radius, --height).
    Cylinder,
    /// Half-ellipsoid on a flat base at z = 0 (--radius, --height).
    Dome,
    /// 2D disc (--radius).
    Disc,
    /// 2D ellipse (--semi-axes a,b).
    Ellipse,
    /// 2D annulus (--inner-radius, --outer-radius).
    Ring,
    /// 2D simple polygon (--vertices "x,y;x,y;…").
    Polygon,
}

/// Arguments of `softgrasp mesh`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Primitive to generate (3D: sphere, ellipsoid, frustum, box, cylinder, dome; 2D: disc,
    /// ellipse, ring, polygon).
    #[arg(long, value_enum, conflicts_with_all = ["object", "input"])]
    pub shape: Option<ShapeKind>,
    /// Built-in object of thesis Table 2.1: tomato, orange, steamed-bun, football.
    #[arg(long, conflicts_with = "input")]
    pub object: Option<String>,
    /// Mesh file to read (.msh, .vtk, .vtu, .mesh, .node) or closed surface to tetrahedralize
    /// (.stl ASCII/binary, .obj, .ply ASCII/binary little-endian). `--mesh` as on every other
    /// command; `--input`/`-i` is kept as an alias.
    #[arg(
        long = "mesh",
        short = 'm',
        value_name = "FILE",
        visible_alias = "input",
        short_alias = 'i'
    )]
    pub input: Option<PathBuf>,
    #[command(flatten)]
    pub units: FileUnits,
    /// Radius in m (sphere, cylinder, dome base, disc).
    #[arg(long, allow_negative_numbers = true)]
    pub radius: Option<f64>,
    /// Semi-axes in m: a,b,c for an ellipsoid, a,b for an ellipse.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub semi_axes: Option<Vec<f64>>,
    /// Box edge lengths x,y,z in m.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub size: Option<Vec<f64>>,
    /// Height in m (frustum, cylinder, dome).
    #[arg(long, allow_negative_numbers = true)]
    pub height: Option<f64>,
    /// Frustum radius at z = 0, in m.
    #[arg(long, allow_negative_numbers = true)]
    pub bottom_radius: Option<f64>,
    /// Frustum radius at the top, in m.
    #[arg(long, allow_negative_numbers = true)]
    pub top_radius: Option<f64>,
    /// Ring inner radius in m.
    #[arg(long, allow_negative_numbers = true)]
    pub inner_radius: Option<f64>,
    /// Ring outer radius in m.
    #[arg(long, allow_negative_numbers = true)]
    pub outer_radius: Option<f64>,
    /// Polygon vertices in m, "x,y;x,y;…" (at least 3, simple, either orientation).
    #[arg(long, allow_hyphen_values = true)]
    pub vertices: Option<String>,
    /// Target edge length in m (lattice spacing; default: the shape's or preset's default).
    #[arg(long, conflicts_with = "nodes", allow_negative_numbers = true)]
    pub edge: Option<f64>,
    /// Approximate number of nodes instead of --edge (count, dimensionless).
    #[arg(long)]
    pub nodes: Option<usize>,
    /// Write the mesh: .msh (Gmsh 4.1, 3D only) or .vtu (3D or 2D), by extension.
    #[arg(long, short = 'o')]
    pub output: Option<PathBuf>,
    /// Write the JSON summary (docs/commands/mesh.md) to this file.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// Echoed inputs (defaults filled in).
#[derive(Serialize)]
struct Inputs {
    source: String,
    shape: Option<serde_json::Value>,
    object: Option<String>,
    input: Option<String>,
    edge: Option<f64>,
    target_nodes: Option<usize>,
    /// Factor from the file's coordinates to metres (--units × --scale; files only).
    scale_to_metres: Option<f64>,
}

#[derive(Serialize)]
struct BBox {
    min: Vec<f64>,
    max: Vec<f64>,
}

#[derive(Serialize)]
struct Results3d {
    dimension: u32,
    nodes: usize,
    elements: usize,
    boundary_nodes: usize,
    boundary_faces: usize,
    volume: f64,
    analytic_volume: Option<f64>,
    volume_error: Option<f64>,
    bounding_box: BBox,
    min_dihedral_deg: f64,
    max_dihedral_deg: f64,
    quality: TetQuality,
}

#[derive(Serialize)]
struct Results2d {
    dimension: u32,
    nodes: usize,
    elements: usize,
    boundary_nodes: usize,
    area: f64,
    analytic_area: Option<f64>,
    area_error: Option<f64>,
    bounding_box: BBox,
    min_angle_deg: f64,
    max_angle_deg: f64,
    quality: TriQuality,
}

fn need(v: Option<f64>, flag: &str, shape: &str) -> anyhow::Result<f64> {
    v.ok_or_else(|| anyhow::anyhow!("--shape {shape} needs {flag} (m)"))
}

fn triple(v: &Option<Vec<f64>>, flag: &str, shape: &str, n: usize) -> anyhow::Result<Vec<f64>> {
    match v {
        Some(x) if x.len() == n => Ok(x.clone()),
        Some(x) => bail!(
            "{flag} needs {n} comma-separated values in m for --shape {shape}, got {}",
            x.len()
        ),
        None => bail!("--shape {shape} needs {flag} (m, {n} comma-separated values)"),
    }
}

fn parse_vertices(s: &str) -> anyhow::Result<Vec<[f64; 2]>> {
    s.split(';')
        .filter(|p| !p.trim().is_empty())
        .enumerate()
        .map(|(i, p)| {
            let xy: Vec<&str> = p.split(',').map(str::trim).collect();
            if xy.len() != 2 {
                bail!("--vertices: vertex {i} '{p}' must be 'x,y' (m)");
            }
            let x: f64 = xy[0]
                .parse()
                .with_context(|| format!("--vertices: vertex {i} x '{}'", xy[0]))?;
            let y: f64 = xy[1]
                .parse()
                .with_context(|| format!("--vertices: vertex {i} y '{}'", xy[1]))?;
            Ok([x, y])
        })
        .collect()
}

enum Job {
    Solid(Primitive),
    Plane(Planar),
}

fn job(args: &Args, kind: ShapeKind) -> anyhow::Result<Job> {
    let name = format!("{kind:?}").to_lowercase();
    let n = name.as_str();
    Ok(match kind {
        ShapeKind::Sphere => Job::Solid(Primitive::Sphere {
            radius: need(args.radius, "--radius", n)?,
        }),
        ShapeKind::Ellipsoid => {
            let s = triple(&args.semi_axes, "--semi-axes", n, 3)?;
            Job::Solid(Primitive::Ellipsoid {
                semi_axes: [s[0], s[1], s[2]],
            })
        }
        ShapeKind::Frustum => Job::Solid(Primitive::Frustum {
            bottom_radius: need(args.bottom_radius, "--bottom-radius", n)?,
            top_radius: need(args.top_radius, "--top-radius", n)?,
            height: need(args.height, "--height", n)?,
        }),
        ShapeKind::Box => {
            let s = triple(&args.size, "--size", n, 3)?;
            Job::Solid(Primitive::Box {
                size: [s[0], s[1], s[2]],
            })
        }
        ShapeKind::Cylinder => Job::Solid(Primitive::Cylinder {
            radius: need(args.radius, "--radius", n)?,
            height: need(args.height, "--height", n)?,
        }),
        ShapeKind::Dome => Job::Solid(Primitive::Dome {
            radius: need(args.radius, "--radius", n)?,
            height: need(args.height, "--height", n)?,
        }),
        ShapeKind::Disc => Job::Plane(Planar::Disc {
            radius: need(args.radius, "--radius", n)?,
        }),
        ShapeKind::Ellipse => {
            let s = triple(&args.semi_axes, "--semi-axes", n, 2)?;
            Job::Plane(Planar::Ellipse {
                semi_axes: [s[0], s[1]],
            })
        }
        ShapeKind::Ring => Job::Plane(Planar::Ring {
            inner_radius: need(args.inner_radius, "--inner-radius", n)?,
            outer_radius: need(args.outer_radius, "--outer-radius", n)?,
        }),
        ShapeKind::Polygon => {
            let v = args.vertices.as_deref().ok_or_else(|| {
                anyhow::anyhow!("--shape polygon needs --vertices \"x,y;x,y;…\" (m)")
            })?;
            Job::Plane(Planar::Polygon {
                vertices: parse_vertices(v)?,
            })
        }
    })
}

fn bbox<const D: usize>(nodes: &[[f64; D]]) -> BBox {
    let mut lo = vec![f64::INFINITY; D];
    let mut hi = vec![f64::NEG_INFINITY; D];
    for p in nodes {
        for k in 0..D {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    BBox { min: lo, max: hi }
}

/// Runs `softgrasp mesh`.
pub fn run(args: Args, ctx: &Ctx) -> anyhow::Result<ExitCode> {
    if let Some(e) = args.edge {
        if !(e.is_finite() && e > 0.0) {
            bail!("--edge {e}: the edge length must be finite and > 0 (m)");
        }
    }
    let size = args.edge.map(Size::Edge).or(args.nodes.map(Size::Nodes));
    if args.input.is_none() && (args.units.units.is_some() || args.units.scale.is_some()) {
        bail!("--units/--scale apply to a --mesh file, not to a generated shape or object");
    }
    let t0 = std::time::Instant::now();
    let spinner = ctx.spinner("meshing");
    let mut inputs = Inputs {
        source: String::new(),
        shape: None,
        object: args.object.clone(),
        input: args.input.as_ref().map(|p| p.display().to_string()),
        edge: args.edge,
        target_nodes: args.nodes,
        scale_to_metres: None,
    };
    let (mesh3, analytic): (Option<TetMesh>, Option<f64>);
    let mut mesh2: Option<(TriMesh, f64)> = None;
    if let Some(kind) = args.shape {
        inputs.source = "shape".into();
        match job(&args, kind)? {
            Job::Solid(p) => {
                p.validate()?;
                let size = size.unwrap_or(Size::Edge(p.default_edge()));
                if let Size::Edge(h) = size {
                    inputs.edge = Some(h);
                }
                inputs.shape = Some(serde_json::to_value(p)?);
                mesh3 = Some(p.mesh(size)?);
                analytic = Some(p.volume());
            }
            Job::Plane(p) => {
                p.validate()?;
                let size = size.unwrap_or(Size::Edge(p.default_edge()));
                if let Size::Edge(h) = size {
                    inputs.edge = Some(h);
                }
                inputs.shape = Some(serde_json::to_value(&p)?);
                mesh2 = Some((p.mesh(size)?, p.area()));
                mesh3 = None;
                analytic = None;
            }
        }
    } else if let Some(obj) = &args.object {
        inputs.source = "object".into();
        let p = softgrasp::grasp::objects::preset(obj)?;
        let size = size.unwrap_or(Size::Edge(p.default_edge));
        if let Size::Edge(h) = size {
            inputs.edge = Some(h);
        }
        inputs.shape = Some(serde_json::to_value(p.shape)?);
        mesh3 = Some(
            p.mesh_sized(size)
                .with_context(|| format!("meshing the {obj} preset"))?,
        );
        analytic = Some(p.shape.volume());
    } else if let Some(path) = &args.input {
        let factor = args.units.factor()?;
        inputs.scale_to_metres = Some(factor);
        if surface_io::is_surface_path(path) {
            inputs.source = "surface".into();
            let m = body::tetrahedralize_surface(path, size, factor)?;
            let s = body::read_surface_scaled(path, factor)?;
            analytic = Some(generate::surface_signed_distance(&s)?.enclosed_volume());
            mesh3 = Some(m);
        } else {
            inputs.source = "file".into();
            if size.is_some() {
                bail!(
                    "--edge/--nodes apply to generated meshes, not to the volume mesh {}",
                    path.display()
                );
            }
            let mut m = softgrasp::mesh::io::read_mesh(path)
                .with_context(|| format!("reading {}", path.display()))?;
            for p in &mut m.nodes {
                for c in p {
                    *c *= factor;
                }
            }
            mesh3 = Some(m);
            analytic = None;
        }
    } else {
        bail!(
            "nothing to mesh: give --shape, --object ({}) or --mesh FILE",
            softgrasp::grasp::objects::NAMES.join(", ")
        );
    }
    spinner.finish_and_clear();
    let elapsed = t0.elapsed().as_secs_f64();

    if let Some(mesh) = mesh3 {
        let b = softgrasp::mesh::boundary::boundary(&mesh);
        let q = tet_quality(&mesh);
        let vol = mesh.volume();
        let res = Results3d {
            dimension: 3,
            nodes: mesh.nodes.len(),
            elements: mesh.tets.len(),
            boundary_nodes: b.nodes.len(),
            boundary_faces: b.faces.len(),
            volume: vol,
            analytic_volume: analytic,
            volume_error: analytic.map(|a| vol / a - 1.0),
            bounding_box: bbox(&mesh.nodes),
            min_dihedral_deg: q.min_dihedral_deg,
            max_dihedral_deg: q.max_dihedral_deg,
            quality: q,
        };
        ensure_finite("mesh", &res)?;
        ctx.say(format!(
            "{} nodes, {} tetrahedra, {} boundary nodes ({} faces)",
            res.nodes, res.elements, res.boundary_nodes, res.boundary_faces
        ));
        match analytic {
            Some(a) => ctx.say(format!(
                "volume {vol:.6e} m³ (analytic {a:.6e}, {:+.3}%)",
                100.0 * (vol / a - 1.0)
            )),
            None => ctx.say(format!("volume {vol:.6e} m³")),
        }
        ctx.say(format!(
            "bounding box [{:.4}, {:.4}, {:.4}] – [{:.4}, {:.4}, {:.4}] m",
            res.bounding_box.min[0],
            res.bounding_box.min[1],
            res.bounding_box.min[2],
            res.bounding_box.max[0],
            res.bounding_box.max[1],
            res.bounding_box.max[2]
        ));
        ctx.say(format!(
            "quality: dihedral {:.1}°–{:.1}°, radius ratio min {:.3} mean {:.3}",
            q.min_dihedral_deg, q.max_dihedral_deg, q.min_radius_ratio, q.mean_radius_ratio
        ));
        if let Some(out) = &args.output {
            write_tet(out, &mesh)?;
            ctx.say(format!("wrote {}", out.display()));
        }
        write_json(
            args.json.as_deref(),
            softgrasp::report::Envelope::new("mesh", &inputs, &res).with_timing("mesh", elapsed),
        )?;
    } else if let Some((mesh, area_exact)) = mesh2 {
        let q = tri_quality(&mesh);
        let area = mesh.area();
        let res = Results2d {
            dimension: 2,
            nodes: mesh.nodes.len(),
            elements: mesh.tris.len(),
            boundary_nodes: boundary_nodes_2d(&mesh),
            area,
            analytic_area: Some(area_exact),
            area_error: Some(area / area_exact - 1.0),
            bounding_box: bbox(&mesh.nodes),
            min_angle_deg: q.min_angle_deg,
            max_angle_deg: q.max_angle_deg,
            quality: q,
        };
        ensure_finite("mesh", &res)?;
        ctx.say(format!(
            "{} nodes, {} triangles, {} boundary nodes",
            res.nodes, res.elements, res.boundary_nodes
        ));
        ctx.say(format!(
            "area {area:.6e} m² (analytic {area_exact:.6e}, {:+.3}%)",
            100.0 * (area / area_exact - 1.0)
        ));
        ctx.say(format!(
            "bounding box [{:.4}, {:.4}] – [{:.4}, {:.4}] m",
            res.bounding_box.min[0],
            res.bounding_box.min[1],
            res.bounding_box.max[0],
            res.bounding_box.max[1]
        ));
        ctx.say(format!(
            "quality: angles {:.1}°–{:.1}°, radius ratio min {:.3} mean {:.3}",
            q.min_angle_deg, q.max_angle_deg, q.min_radius_ratio, q.mean_radius_ratio
        ));
        if let Some(out) = &args.output {
            let ext = out
                .extension()
                .map(|e| e.to_string_lossy().to_ascii_lowercase());
            if ext.as_deref() != Some("vtu") {
                bail!("{}: a 2D mesh is written as .vtu", out.display());
            }
            softgrasp::mesh::io::vtu::write_vtu_tri(out, &mesh, &[], &[])?;
            ctx.say(format!("wrote {}", out.display()));
        }
        write_json(
            args.json.as_deref(),
            softgrasp::report::Envelope::new("mesh", &inputs, &res).with_timing("mesh", elapsed),
        )?;
    }
    Ok(ExitCode::SUCCESS)
}

fn boundary_nodes_2d(mesh: &TriMesh) -> usize {
    let mut edges: std::collections::HashMap<(usize, usize), usize> = Default::default();
    for t in &mesh.tris {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *edges.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    let mut nodes: Vec<usize> = edges
        .iter()
        .filter(|(_, &c)| c == 1)
        .flat_map(|(&(a, b), _)| [a, b])
        .collect();
    nodes.sort_unstable();
    nodes.dedup();
    nodes.len()
}

fn write_tet(out: &Path, mesh: &TetMesh) -> anyhow::Result<()> {
    let ext = out
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    match ext.as_deref() {
        Some("msh") => softgrasp::mesh::io::msh::write_msh(out, mesh)?,
        Some("vtu") => softgrasp::mesh::io::vtu::write_vtu(out, mesh, &[], &[])?,
        _ => bail!(
            "{}: unsupported output format (use .msh or .vtu)",
            out.display()
        ),
    }
    Ok(())
}
