//! One-call linear static analysis: assemble, constrain, solve (sparse Cholesky or
//! multigrid-preconditioned CG, [`crate::iterative::LinearSolver`]), post-process.

use crate::assembly::{assemble_stiffness, assemble_stiffness_2d};
use crate::gravity::{lumped_gravity, lumped_gravity_2d};
use crate::iterative::{IterativeSystem, LinearSolveInfo, LinearSolverSettings, SolveMethod};
use crate::post::{
    element_strains, element_strains_2d, strain_energy, stresses_from_strains,
    stresses_from_strains_2d, von_mises, von_mises_plane_stress,
};
use crate::solve::{FixedDofs, ReducedSystem};
use crate::{FemError, Material};
use faer::sparse::SparseColMat;
use softgrasp_mesh::{TetMesh, TriMesh};

/// A 3D linear static problem `K u = G + F` with prescribed dofs.
#[derive(Debug, Clone)]
pub struct StaticProblem<'a> {
    /// The tetrahedral mesh (reference configuration).
    pub mesh: &'a TetMesh,
    /// The material.
    pub material: Material,
    /// Prescribed dofs (fixed nodes, rollers, non-zero displacements).
    pub fixed: FixedDofs,
    /// Nodal forces `F` in N, full length 3n, or empty for none.
    pub loads: Vec<f64>,
    /// Gravitational acceleration in m/s² (lumped with the material density), or `None`.
    pub gravity: Option<[f64; 3]>,
}

/// The solution of a [`StaticProblem`].
#[derive(Debug, Clone)]
pub struct StaticSolution {
    /// Nodal displacement (m).
    pub displacement: Vec<[f64; 3]>,
    /// Reaction force at each node (N): what the supports exert; zero at free nodes.
    pub reactions: Vec<[f64; 3]>,
    /// Total applied force (N): nodal loads plus weight, per node.
    pub applied: Vec<[f64; 3]>,
    /// Strain energy `½ uᵀ K u` (J).
    pub strain_energy: f64,
    /// Stress per element (Pa), Voigt `(xx, yy, zz, xy, yz, zx)`.
    pub stress: Vec<[f64; 6]>,
    /// Von Mises stress per element (Pa).
    pub von_mises: Vec<f64>,
    /// Smallest pivot of the scaled reduced matrix (conditioning indicator, in (0, 1]);
    /// `None` when conjugate gradients solved the system (no factorization).
    pub min_pivot_ratio: Option<f64>,
    /// Which linear solver ran, with its iteration count and residual.
    pub linear_solver: LinearSolveInfo,
}

/// The solution of a [`StaticProblem2d`].
#[derive(Debug, Clone)]
pub struct StaticSolution2d {
    /// Nodal displacement (m).
    pub displacement: Vec<[f64; 2]>,
    /// Reaction force at each node (N); zero at free nodes.
    pub reactions: Vec<[f64; 2]>,
    /// Total applied force (N) per node.
    pub applied: Vec<[f64; 2]>,
    /// Strain energy (J).
    pub strain_energy: f64,
    /// Plane stress per element (Pa), `(xx, yy, xy)`.
    pub stress: Vec<[f64; 3]>,
    /// Von Mises stress per element (Pa).
    pub von_mises: Vec<f64>,
    /// Smallest pivot of the scaled reduced matrix; `None` when conjugate gradients solved
    /// the system.
    pub min_pivot_ratio: Option<f64>,
    /// Which linear solver ran, with its iteration count and residual.
    pub linear_solver: LinearSolveInfo,
}

/// A plane-stress linear static problem.
#[derive(Debug, Clone)]
pub struct StaticProblem2d<'a> {
    /// The triangle mesh.
    pub mesh: &'a TriMesh,
    /// The material.
    pub material: Material,
    /// Thickness h in m.
    pub thickness: f64,
    /// Prescribed dofs.
    pub fixed: FixedDofs,
    /// Nodal forces in N, full length 2n, or empty.
    pub loads: Vec<f64>,
    /// In-plane gravitational acceleration in m/s², or `None`.
    pub gravity: Option<[f64; 2]>,
}

fn total_load(n: usize, loads: &[f64], gravity: Option<Vec<f64>>) -> Result<Vec<f64>, FemError> {
    if !loads.is_empty() && loads.len() != n {
        return Err(FemError::InvalidInput {
            reason: format!("load vector has {} entries, expected {n}", loads.len()),
        });
    }
    let mut f = gravity.unwrap_or_else(|| vec![0.0; n]);
    for (a, b) in f.iter_mut().zip(loads) {
        *a += b;
    }
    Ok(f)
}

fn check_g<const D: usize>(g: &Option<[f64; D]>) -> Result<(), FemError> {
    if let Some(g) = g {
        if g.iter().any(|c| !c.is_finite()) {
            return Err(FemError::InvalidInput {
                reason: format!("gravity {g:?} m/s² is not finite"),
            });
        }
    }
    Ok(())
}

/// Displacement, reactions, smallest pivot (direct only) and what the solver did.
type Solved = (Vec<f64>, Vec<f64>, Option<f64>, LinearSolveInfo);

/// Solves `K u = f` under `fixed` with the solver `solver` picks for the free-dof count.
fn solve_linear(
    k: &SparseColMat<usize, f64>,
    fixed: &FixedDofs,
    f: &[f64],
    solver: &LinearSolverSettings,
) -> Result<Solved, FemError> {
    solver.validate()?;
    let free = fixed.num_dofs() - fixed.num_fixed();
    match solver.resolve(free) {
        SolveMethod::Direct => {
            let sys = ReducedSystem::new(k, fixed)?;
            let u = sys.solve(f)?;
            let r = sys.reactions(&u, f)?;
            let info = LinearSolveInfo {
                method: SolveMethod::Direct,
                iterations: None,
                relative_residual: None,
                residual_floor: None,
            };
            Ok((u, r, Some(sys.min_pivot_ratio()), info))
        }
        SolveMethod::Cg => {
            let sys = IterativeSystem::new(k, fixed, &solver.cg)?;
            let (u, cg) = sys.solve(f)?;
            let r = sys.reactions(&u, f)?;
            let info = LinearSolveInfo {
                method: SolveMethod::Cg,
                iterations: Some(cg.iterations),
                relative_residual: Some(cg.relative_residual),
                residual_floor: Some(cg.rounding_floor),
            };
            Ok((u, r, None, info))
        }
    }
}

/// Solves a 3D [`StaticProblem`] with the default linear solver
/// ([`crate::iterative::LinearSolver::Auto`]: sparse Cholesky below
/// [`crate::iterative::AUTO_CG_MIN_FREE_DOFS`] free dofs, multigrid-preconditioned CG above);
/// see [`static_solve_with`].
///
/// ```
/// use softgrasp_mesh::TetMesh;
/// use softgrasp_fem::{problem::{static_solve, StaticProblem}, solve::FixedDofs, Material};
/// let mesh = TetMesh {
///     nodes: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
///     tets: vec![[0, 1, 2, 3]],
/// };
/// let mut fixed = FixedDofs::for_mesh(&mesh);
/// fixed.fix_plane(2, 0.0, 1e-9).unwrap();
/// let p = StaticProblem { mesh: &mesh, material: Material::default(), fixed, loads: vec![],
///                         gravity: Some([0.0, 0.0, -9.8]) };
/// let s = static_solve(&p).unwrap();
/// let rz: f64 = s.reactions.iter().map(|r| r[2]).sum();
/// assert!((rz - 1000.0 * 9.8 / 6.0).abs() < 1e-9); // the supports carry the weight
/// ```
pub fn static_solve(p: &StaticProblem) -> Result<StaticSolution, FemError> {
    static_solve_with(p, &LinearSolverSettings::default())
}

/// Solves a 3D [`StaticProblem`] with the linear solver `solver`.
///
/// Errors: as [`crate::solve::ReducedSystem::new`] or
/// [`crate::iterative::IterativeSystem::new`], and [`FemError::NotConverged`] when CG does
/// not reach its tolerance.
pub fn static_solve_with(
    p: &StaticProblem,
    solver: &LinearSolverSettings,
) -> Result<StaticSolution, FemError> {
    check_g(&p.gravity)?;
    let n = p.mesh.nodes.len();
    let k = assemble_stiffness(p.mesh, &p.material)?;
    let f = total_load(
        3 * n,
        &p.loads,
        p.gravity
            .map(|g| lumped_gravity(p.mesh, p.material.density, g)),
    )?;
    let (u, r, min_pivot_ratio, linear_solver) = solve_linear(&k, &p.fixed, &f, solver)?;
    let strains = element_strains(p.mesh, &u)?;
    let stress = stresses_from_strains(&p.material, &strains);
    let v3 =
        |x: &[f64]| -> Vec<[f64; 3]> { x.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect() };
    Ok(StaticSolution {
        displacement: v3(&u),
        reactions: v3(&r),
        applied: v3(&f),
        strain_energy: strain_energy(&k, &u)?,
        von_mises: stress.iter().map(von_mises).collect(),
        stress,
        min_pivot_ratio,
        linear_solver,
    })
}

/// Solves a plane-stress [`StaticProblem2d`] with the default linear solver (see
/// [`static_solve`]).
pub fn static_solve_2d(p: &StaticProblem2d) -> Result<StaticSolution2d, FemError> {
    static_solve_2d_with(p, &LinearSolverSettings::default())
}

/// Solves a plane-stress [`StaticProblem2d`] with the linear solver `solver`.
pub fn static_solve_2d_with(
    p: &StaticProblem2d,
    solver: &LinearSolverSettings,
) -> Result<StaticSolution2d, FemError> {
    check_g(&p.gravity)?;
    let n = p.mesh.nodes.len();
    let k = assemble_stiffness_2d(p.mesh, &p.material, p.thickness)?;
    let f = total_load(
        2 * n,
        &p.loads,
        p.gravity
            .map(|g| lumped_gravity_2d(p.mesh, p.material.density, p.thickness, g)),
    )?;
    let (u, r, min_pivot_ratio, linear_solver) = solve_linear(&k, &p.fixed, &f, solver)?;
    let strains = element_strains_2d(p.mesh, &u)?;
    let stress = stresses_from_strains_2d(&p.material, &strains);
    let v2 = |x: &[f64]| -> Vec<[f64; 2]> { x.chunks_exact(2).map(|c| [c[0], c[1]]).collect() };
    Ok(StaticSolution2d {
        displacement: v2(&u),
        reactions: v2(&r),
        applied: v2(&f),
        strain_energy: strain_energy(&k, &u)?,
        von_mises: stress.iter().map(von_mises_plane_stress).collect(),
        stress,
        min_pivot_ratio,
        linear_solver,
    })
}
