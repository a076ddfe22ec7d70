//! The object a computing subcommand works on: a mesh file or a built-in preset, with its
//! material. Shared by every subcommand that needs a body (`static`, `rest-shape`, …).
#![allow(dead_code)]

use std::path::PathBuf;

/// Where the body comes from and what it is made of.
#[derive(clap::Args, Debug, Clone, serde::Serialize)]
pub struct BodyArgs {
    /// Mesh file: .msh (Gmsh 2.2/4.1), .vtk, .vtu, .mesh (MEDIT), .node (TetGen, with .ele beside it),
    /// or a closed surface .stl/.obj/.ply, tetrahedralized at --edge.
    #[arg(long, short = 'm', conflicts_with = "object")]
    pub mesh: Option<PathBuf>,
    /// Built-in object: tomato, orange, steamed-bun, football (thesis Table 2.1).
    #[arg(long)]
    pub object: Option<String>,
    /// Target edge length of a generated mesh, in m (default: the preset's, close to the thesis's mesh).
    #[arg(long, allow_negative_numbers = true)]
    pub edge: Option<f64>,
    /// Young's modulus E in Pa (overrides the preset; default for a file: 2.5e5).
    #[arg(long, allow_negative_numbers = true)]
    pub young: Option<f64>,
    /// Poisson's ratio ν, −1 < ν < 0.5 (overrides the preset; default for a file: 0.3).
    #[arg(long, allow_negative_numbers = true)]
    pub poisson: Option<f64>,
    /// Density ρ in kg/m³ (overrides the preset; default for a file: 1000).
    #[arg(long, allow_negative_numbers = true)]
    pub density: Option<f64>,
    #[command(flatten)]
    #[serde(flatten)]
    pub units: FileUnits,
}

/// The unit and scale of a mesh or surface file's coordinates (scans usually come in mm).
#[derive(clap::Args, Debug, Clone, Default, serde::Serialize)]
pub struct FileUnits {
    /// Unit of the coordinates in the --mesh file: mm, cm or m (default: m).
    #[arg(long, value_name = "mm|cm|m")]
    pub units: Option<softgrasp::grasp::body::Units>,
    /// Factor applied to the --mesh file's coordinates after --units (dimensionless; default: 1).
    #[arg(long, value_name = "FACTOR", allow_negative_numbers = true)]
    pub scale: Option<f64>,
}

impl FileUnits {
    /// The factor from the file's coordinates to metres (exit 2 when not finite and > 0).
    pub fn factor(&self) -> anyhow::Result<f64> {
        softgrasp::grasp::body::file_scale(self.units, self.scale)
            .map_err(|e| anyhow::anyhow!("--scale/--units: {e}"))
    }
}

/// A loaded body (see `softgrasp::grasp::body`).
pub use softgrasp::grasp::body::Body;

/// Loads and validates the body described by `args` through the one body builder of the
/// library (`softgrasp::grasp::body::load`): a Table 2.1 preset meshed at `--edge` and resting
/// on z = 0, or a volume mesh / closed surface file, with material overrides. Every failure
/// names the object, file, line or element; the CLI exits 2 on it.
pub fn load_body(args: &BodyArgs) -> anyhow::Result<Body> {
    let spec = softgrasp::grasp::BodySpec {
        object: args.object.clone(),
        mesh: args.mesh.clone(),
        edge: args.edge,
        young: args.young,
        poisson: args.poisson,
        density: args.density,
        weight: None,
        units: args.units.units,
        scale: args.units.scale,
    };
    if let Some(e) = args.edge {
        if !(e.is_finite() && e > 0.0) {
            anyhow::bail!("--edge {e}: the edge length must be finite and > 0 (m)");
        }
    }
    if args.mesh.is_some() && args.object.is_some() {
        anyhow::bail!("give either --mesh FILE or --object NAME, not both");
    }
    if args.mesh.is_none() && args.object.is_none() {
        anyhow::bail!(
            "no body: give --mesh FILE or --object NAME ({})",
            softgrasp::grasp::objects::NAMES.join(", ")
        );
    }
    Ok(softgrasp::grasp::body::load(&spec, None)?)
}
