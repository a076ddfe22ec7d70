//! The forward problem used by the verification: the rest shape under gravity with the same
//! fixed nodes, assembled and solved by the FEM layer (`softgrasp_fem`), independently of the
//! recovery's own assembly.

use crate::{GravityLoad, RestShapeError, RestShapeSettings};
use softgrasp_fem::Material;
use softgrasp_mesh::TetMesh;

/// Displacements u (per node, m) of `rest` under gravity with `fixed_nodes` held: K(P) u = G,
/// G lumped on the observed mesh (load `Observed`) or on `rest` (load `Reference`).
pub fn solve_gravity(
    rest: &TetMesh,
    observed: &TetMesh,
    material: &Material,
    fixed_nodes: &[usize],
    settings: &RestShapeSettings,
) -> Result<Vec<[f64; 3]>, RestShapeError> {
    Ok(solve_gravity_info(rest, observed, material, fixed_nodes, settings)?.0)
}

/// [`solve_gravity`] with the CG iterations of the solve (`None` on the direct path).
pub(crate) fn solve_gravity_info(
    rest: &TetMesh,
    observed: &TetMesh,
    material: &Material,
    fixed_nodes: &[usize],
    settings: &RestShapeSettings,
) -> Result<(Vec<[f64; 3]>, Option<usize>), RestShapeError> {
    let load_mesh = match settings.load {
        GravityLoad::Observed => observed,
        GravityLoad::Reference => rest,
    };
    displacement_info(
        rest,
        load_mesh,
        material,
        fixed_nodes,
        settings.gravity,
        settings.linear_solver,
    )
}

/// Displacements u (per node, m) of `rest` under gravity `g` (m/s²) with `fixed_nodes` held:
/// K(rest) u = G, G lumped with density ρ on the element volumes of `load_mesh` (same
/// connectivity; `rest` itself for a plain forward simulation). Solved by `softgrasp_fem`.
pub fn displacement_under_gravity(
    rest: &TetMesh,
    load_mesh: &TetMesh,
    material: &Material,
    fixed_nodes: &[usize],
    g: [f64; 3],
) -> Result<Vec<[f64; 3]>, RestShapeError> {
    displacement_under_gravity_with(
        rest,
        load_mesh,
        material,
        fixed_nodes,
        g,
        softgrasp_fem::iterative::LinearSolver::Direct,
    )
}

/// [`displacement_under_gravity`] with the FEM layer's linear solver chosen (`Auto` picks by
/// the number of free dofs).
pub fn displacement_under_gravity_with(
    rest: &TetMesh,
    load_mesh: &TetMesh,
    material: &Material,
    fixed_nodes: &[usize],
    g: [f64; 3],
    method: softgrasp_fem::iterative::LinearSolver,
) -> Result<Vec<[f64; 3]>, RestShapeError> {
    Ok(displacement_info(rest, load_mesh, material, fixed_nodes, g, method)?.0)
}

/// [`displacement_under_gravity_with`] with the CG iterations (`None` on the direct path).
fn displacement_info(
    rest: &TetMesh,
    load_mesh: &TetMesh,
    material: &Material,
    fixed_nodes: &[usize],
    g: [f64; 3],
    method: softgrasp_fem::iterative::LinearSolver,
) -> Result<(Vec<[f64; 3]>, Option<usize>), RestShapeError> {
    use softgrasp_fem::iterative::{
        CgSettings, IterativeSystem, LinearSolverSettings, SolveMethod,
    };
    use softgrasp_fem::solve::{FixedDofs, ReducedSystem};
    let k = softgrasp_fem::assembly::assemble_stiffness(rest, material)?;
    let g = softgrasp_fem::gravity::lumped_gravity(load_mesh, material.density, g);
    let mut fixed = FixedDofs::for_mesh(rest);
    fixed.fix_nodes(fixed_nodes)?;
    let free = fixed.num_dofs() - fixed.num_fixed();
    let (u, iterations) = match LinearSolverSettings::with_method(method).resolve(free) {
        SolveMethod::Direct => (ReducedSystem::new(&k, &fixed)?.solve(&g)?, None),
        SolveMethod::Cg => {
            let (u, info) = IterativeSystem::new(&k, &fixed, &CgSettings::default())?.solve(&g)?;
            (u, Some(info.iterations))
        }
    };
    Ok((
        u.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        iterations,
    ))
}
