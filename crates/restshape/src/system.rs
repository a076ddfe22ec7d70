//! The reduced (free-dof) system on a fixed sparsity pattern: assembly of K(P), of the Newton
//! Jacobian dR/dP and of the residual R(P) = K(P)(P̃ − P) − G(P), and sparse factorizations
//! whose symbolic analysis is computed once and reused every iteration (DESIGN §4).
//!
//! The pattern is the 3×3 node-block pattern of K restricted to free nodes; K and the
//! (non-symmetric) Jacobian share it, so one scatter map serves both.

use crate::element::{self, Geom};
use crate::{GravityLoad, RestShapeError};
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Llt, Lu, SymbolicLlt, SymbolicLu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{MatMut, Side};
use rayon::prelude::*;
use softgrasp_fem::Material;
use softgrasp_mesh::TetMesh;

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

const NONE: usize = usize::MAX;
const CHUNK: usize = 4096;

/// An element met with non-positive volume while assembling on a trial shape.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Inverted {
    pub element: usize,
}

/// Jacobian values, K values (empty unless requested) and the residual.
pub(crate) type NewtonParts = (Vec<f64>, Vec<f64>, Vec<f64>);

/// A kept solver and, on the direct path, the K values it was built from.
type KeptSolver = (Option<Vec<f64>>, Arc<Chol>);

pub(crate) struct System<'a> {
    pub mesh: &'a TetMesh,
    pub lambda: f64,
    pub mu: f64,
    pub density: f64,
    pub gravity: [f64; 3],
    pub load: GravityLoad,
    /// Free index of each node, NONE when fixed.
    pub free_of_node: Vec<usize>,
    pub n_free_nodes: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    /// For element e, entry 4a+b: rank of local node a in the adjacency list of local node b
    /// (u32::MAX when either is fixed).
    elem_rank: Vec<[u32; 16]>,
    /// Observed-shape gravity (full, 3n).
    g_observed: Vec<f64>,
    /// Symbolic Cholesky analysis, computed on the first direct factorization (never on the CG
    /// path, where at 1M tets it would cost time and memory for nothing).
    sym_llt: std::sync::OnceLock<SymbolicLlt<usize>>,
    sym_lu: std::sync::OnceLock<SymbolicLu<usize>>,
    /// For column i's entry p (row j): the position of entry (i, j) in column j, so that row
    /// i of a pattern matrix is read in [`Self::matvec`] (the pattern is symmetric); built on
    /// first use.
    transpose_pos: std::sync::OnceLock<Vec<u32>>,
    /// The solver kept by [`Self::cholesky_kept`] with its K values, handed out by the next
    /// [`Self::cholesky`] when it gets the same K.
    /// (K's values: `None` on the CG path, where the hierarchy holds them.)
    last_solver: std::sync::Mutex<Option<KeptSolver>>,
    /// Set: solves with K go through CG + AMG (node blocks, rigid-body near-null space).
    cg: Option<CgContext>,
    /// Counts of the linear solves (shared with the solvers built from this system).
    pub counters: Arc<Counters>,
}

/// Counts of the linear solves, kept while the recovery runs (atomics: the solvers are
/// shared by reference).
#[derive(Default)]
pub(crate) struct Counters {
    factorizations: AtomicUsize,
    cg_solves: AtomicUsize,
    cg_iterations: AtomicUsize,
    cg_max_iterations: AtomicUsize,
    gmres_solves: AtomicUsize,
    gmres_iterations: AtomicUsize,
}

impl Counters {
    fn add_cg(&self, iterations: usize) {
        self.cg_solves.fetch_add(1, Ordering::Relaxed);
        self.cg_iterations.fetch_add(iterations, Ordering::Relaxed);
        self.cg_max_iterations
            .fetch_max(iterations, Ordering::Relaxed);
    }

    /// One GMRES solve of `iterations` Jacobian products.
    pub fn add_gmres(&self, iterations: usize) {
        self.gmres_solves.fetch_add(1, Ordering::Relaxed);
        self.gmres_iterations
            .fetch_add(iterations, Ordering::Relaxed);
    }

    /// The counts so far (the forward check's left unset).
    pub fn stats(&self) -> crate::LinearSolveStats {
        crate::LinearSolveStats {
            factorizations: self.factorizations.load(Ordering::Relaxed),
            cg_solves: self.cg_solves.load(Ordering::Relaxed),
            cg_iterations: self.cg_iterations.load(Ordering::Relaxed),
            cg_max_iterations: self.cg_max_iterations.load(Ordering::Relaxed),
            gmres_solves: self.gmres_solves.load(Ordering::Relaxed),
            gmres_iterations: self.gmres_iterations.load(Ordering::Relaxed),
            forward_check_cg_iterations: None,
        }
    }
}

/// What the multigrid needs besides K: 3×3 node blocks and the rigid-body modes at the free
/// dofs (on the observed shape: a preconditioner's near-null space need not move with P).
struct CgContext {
    blocks: Vec<usize>,
    nullspace: Vec<f64>,
    modes: usize,
}

impl<'a> System<'a> {
    pub fn new(
        mesh: &'a TetMesh,
        material: &Material,
        fixed_nodes: &[usize],
        gravity: [f64; 3],
        load: GravityLoad,
    ) -> Result<Self, RestShapeError> {
        let n = mesh.nodes.len();
        let mut free_of_node = vec![0usize; n];
        for &f in fixed_nodes {
            free_of_node[f] = NONE;
        }
        let mut nf = 0;
        for v in free_of_node.iter_mut() {
            if *v != NONE {
                *v = nf;
                nf += 1;
            }
        }
        // adjacency of free nodes (sorted by node index, which is free-index order)
        let mut adj: Vec<Vec<u32>> = vec![Vec::new(); nf];
        for t in &mesh.tets {
            for &b in t {
                let fb = free_of_node[b];
                if fb == NONE {
                    continue;
                }
                for &a in t {
                    if free_of_node[a] != NONE {
                        adj[fb].push(a as u32);
                    }
                }
            }
        }
        for l in adj.iter_mut() {
            l.sort_unstable();
            l.dedup();
        }
        let mut col_ptr = Vec::with_capacity(3 * nf + 1);
        col_ptr.push(0usize);
        let mut row_idx = Vec::new();
        for l in &adj {
            for _ in 0..3 {
                for &a in l {
                    let fa = free_of_node[a as usize];
                    row_idx.extend_from_slice(&[3 * fa, 3 * fa + 1, 3 * fa + 2]);
                }
                col_ptr.push(row_idx.len());
            }
        }
        let elem_rank = mesh
            .tets
            .iter()
            .map(|t| {
                let mut r = [u32::MAX; 16];
                for (bl, &b) in t.iter().enumerate() {
                    let fb = free_of_node[b];
                    if fb == NONE {
                        continue;
                    }
                    for (al, &a) in t.iter().enumerate() {
                        if free_of_node[a] != NONE {
                            let k = adj[fb].binary_search(&(a as u32)).expect("pattern");
                            r[4 * al + bl] = k as u32;
                        }
                    }
                }
                r
            })
            .collect();
        let mut sys = System {
            mesh,
            lambda: material.lame().0,
            mu: material.lame().1,
            density: material.density,
            gravity,
            load,
            free_of_node,
            n_free_nodes: nf,
            col_ptr,
            row_idx,
            elem_rank,
            g_observed: Vec::new(),
            sym_llt: std::sync::OnceLock::new(),
            transpose_pos: std::sync::OnceLock::new(),
            last_solver: std::sync::Mutex::new(None),
            sym_lu: std::sync::OnceLock::new(),
            cg: None,
            counters: Arc::default(),
        };
        sys.g_observed = sys.lumped_gravity(&mesh.nodes);
        Ok(sys)
    }

    pub fn ndof(&self) -> usize {
        3 * self.n_free_nodes
    }

    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    fn symbolic(&self) -> SymbolicSparseColMatRef<'_, usize> {
        SymbolicSparseColMatRef::new_checked(
            self.ndof(),
            self.ndof(),
            &self.col_ptr,
            None,
            &self.row_idx,
        )
    }

    pub fn mat<'b>(&'b self, values: &'b [f64]) -> SparseColMatRef<'b, usize, f64> {
        SparseColMatRef::new(self.symbolic(), values)
    }

    /// Free part of a full (3n) vector.
    pub fn restrict(&self, full: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.ndof()];
        for (node, &f) in self.free_of_node.iter().enumerate() {
            if f != NONE {
                out[3 * f..3 * f + 3].copy_from_slice(&full[3 * node..3 * node + 3]);
            }
        }
        out
    }

    /// Full (3n) vector from a free one, zeros at fixed nodes.
    pub fn extend(&self, free: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; 3 * self.mesh.nodes.len()];
        for (node, &f) in self.free_of_node.iter().enumerate() {
            if f != NONE {
                out[3 * node..3 * node + 3].copy_from_slice(&free[3 * f..3 * f + 3]);
            }
        }
        out
    }

    /// Reference positions P = P̃ − Δ (Δ free, zero at fixed nodes).
    pub fn positions(&self, delta_free: &[f64]) -> Vec<[f64; 3]> {
        let mut x = self.mesh.nodes.clone();
        for (node, &f) in self.free_of_node.iter().enumerate() {
            if f != NONE {
                for i in 0..3 {
                    x[node][i] -= delta_free[3 * f + i];
                }
            }
        }
        x
    }

    fn coords(&self, x: &[[f64; 3]], e: usize) -> [[f64; 3]; 4] {
        let t = self.mesh.tets[e];
        [x[t[0]], x[t[1]], x[t[2]], x[t[3]]]
    }

    /// Element displacement u = P̃ − X on element e.
    fn elem_u(&self, x: &[[f64; 3]], e: usize) -> [[f64; 3]; 4] {
        let t = self.mesh.tets[e];
        let mut u = [[0.0; 3]; 4];
        for a in 0..4 {
            for i in 0..3 {
                u[a][i] = self.mesh.nodes[t[a]][i] - x[t[a]][i];
            }
        }
        u
    }

    fn geom(&self, x: &[[f64; 3]], e: usize) -> Result<Geom, Inverted> {
        element::geom(&self.coords(x, e)).ok_or(Inverted { element: e })
    }

    /// First element with non-positive volume on shape x.
    pub fn first_inverted(&self, x: &[[f64; 3]]) -> Option<usize> {
        (0..self.mesh.tets.len())
            .into_par_iter()
            .find_first(|&e| element::signed_volume(&self.coords(x, e)) <= 0.0)
    }

    /// Lumped gravity on shape x (full, 3n): ρ g V_e / 4 to each vertex.
    pub fn lumped_gravity(&self, x: &[[f64; 3]]) -> Vec<f64> {
        let mut g = vec![0.0; 3 * x.len()];
        for (e, t) in self.mesh.tets.iter().enumerate() {
            let v = element::signed_volume(&self.coords(x, e));
            for &a in t {
                for i in 0..3 {
                    g[3 * a + i] += self.density * self.gravity[i] * v / 4.0;
                }
            }
        }
        g
    }

    /// G on shape x according to the load mode (full, 3n).
    pub fn load_vector(&self, x: &[[f64; 3]]) -> Vec<f64> {
        match self.load {
            GravityLoad::Observed => self.g_observed.clone(),
            GravityLoad::Reference => self.lumped_gravity(x),
        }
    }

    #[inline]
    fn scatter(&self, e: usize, m: &[f64; 144], values: &mut [f64]) {
        let t = self.mesh.tets[e];
        let r = &self.elem_rank[e];
        for bl in 0..4 {
            let fb = self.free_of_node[t[bl]];
            if fb == NONE {
                continue;
            }
            for al in 0..4 {
                let rank = r[4 * al + bl];
                if rank == u32::MAX {
                    continue;
                }
                for j in 0..3 {
                    let base = self.col_ptr[3 * fb + j] + 3 * rank as usize;
                    for i in 0..3 {
                        values[base + i] += m[(3 * al + i) * 12 + 3 * bl + j];
                    }
                }
            }
        }
    }

    #[inline]
    fn scatter_vec(&self, e: usize, f: &[[f64; 3]; 4], out: &mut [f64]) {
        let t = self.mesh.tets[e];
        for a in 0..4 {
            let fa = self.free_of_node[t[a]];
            if fa != NONE {
                for i in 0..3 {
                    out[3 * fa + i] += f[a][i];
                }
            }
        }
    }

    /// Values of the reduced K(x) on the pattern.
    pub fn assemble_k(&self, x: &[[f64; 3]]) -> Result<Vec<f64>, Inverted> {
        let mut values = vec![0.0; self.nnz()];
        let ne = self.mesh.tets.len();
        for start in (0..ne).step_by(CHUNK) {
            let end = (start + CHUNK).min(ne);
            let local: Vec<Result<[f64; 144], Inverted>> = (start..end)
                .into_par_iter()
                .map(|e| {
                    let g = self.geom(x, e)?;
                    Ok(element::stiffness(&g, self.lambda, self.mu))
                })
                .collect();
            for (k, m) in local.into_iter().enumerate() {
                self.scatter(start + k, &m?, &mut values);
            }
        }
        Ok(values)
    }

    /// Free part of R(x) = K(x)(P̃ − x) − G(x).
    pub fn residual(&self, x: &[[f64; 3]]) -> Result<Vec<f64>, Inverted> {
        let mut r = vec![0.0; self.ndof()];
        let ne = self.mesh.tets.len();
        for start in (0..ne).step_by(CHUNK) {
            let end = (start + CHUNK).min(ne);
            let local: Vec<Result<[[f64; 3]; 4], Inverted>> = (start..end)
                .into_par_iter()
                .map(|e| {
                    let g = self.geom(x, e)?;
                    Ok(element::internal_force(
                        &g,
                        &self.elem_u(x, e),
                        self.lambda,
                        self.mu,
                    ))
                })
                .collect();
            for (k, f) in local.into_iter().enumerate() {
                self.scatter_vec(start + k, &f?, &mut r);
            }
        }
        let g = self.load_vector(x);
        let gf = self.restrict(&g);
        for (ri, gi) in r.iter_mut().zip(&gf) {
            *ri -= gi;
        }
        Ok(r)
    }

    /// Newton Jacobian dR/dx = −K(x) + ∂(K(x)u)/∂x|_u − ∂G/∂x (values) and the residual.
    pub fn assemble_newton(&self, x: &[[f64; 3]]) -> Result<(Vec<f64>, Vec<f64>), Inverted> {
        let (j, _, r) = self.assemble_newton_impl(x, false)?;
        Ok((j, r))
    }

    /// As [`System::assemble_newton`], also returning K(x) (values) from the same pass.
    pub fn assemble_newton_with_k(&self, x: &[[f64; 3]]) -> Result<NewtonParts, Inverted> {
        self.assemble_newton_impl(x, true)
    }

    fn assemble_newton_impl(&self, x: &[[f64; 3]], with_k: bool) -> Result<NewtonParts, Inverted> {
        let mut values = vec![0.0; self.nnz()];
        let mut kvals = if with_k {
            vec![0.0; self.nnz()]
        } else {
            Vec::new()
        };
        let mut r = vec![0.0; self.ndof()];
        let ne = self.mesh.tets.len();
        let reference = self.load == GravityLoad::Reference;
        type Item = ([f64; 144], [f64; 144], [[f64; 3]; 4]);
        for start in (0..ne).step_by(CHUNK) {
            let end = (start + CHUNK).min(ne);
            let local: Vec<Result<Item, Inverted>> = (start..end)
                .into_par_iter()
                .map(|e| {
                    let g = self.geom(x, e)?;
                    let u = self.elem_u(x, e);
                    let k = element::stiffness(&g, self.lambda, self.mu);
                    let mut j = element::dforce_dx_matrix(&g, &u, self.lambda, self.mu);
                    for (jv, kv) in j.iter_mut().zip(k.iter()) {
                        *jv -= kv;
                    }
                    if reference {
                        self.sub_dgravity(&g, &mut j);
                    }
                    Ok((j, k, element::internal_force(&g, &u, self.lambda, self.mu)))
                })
                .collect();
            for (i, item) in local.into_iter().enumerate() {
                let (j, k, f) = item?;
                self.scatter(start + i, &j, &mut values);
                if with_k {
                    self.scatter(start + i, &k, &mut kvals);
                }
                self.scatter_vec(start + i, &f, &mut r);
            }
        }
        let gf = self.restrict(&self.load_vector(x));
        for (ri, gi) in r.iter_mut().zip(&gf) {
            *ri -= gi;
        }
        Ok((values, kvals, r))
    }

    /// m −= ∂G_e/∂X: G_{a,i} = ρ g_i V / 4, ∂V/∂X_{c,k} = V g_{c,k}.
    fn sub_dgravity(&self, g: &Geom, m: &mut [f64; 144]) {
        for c in 0..4 {
            let dv = element::dvol_dx(g, c);
            for k in 0..3 {
                for a in 0..4 {
                    for i in 0..3 {
                        m[(3 * a + i) * 12 + 3 * c + k] -=
                            self.density * self.gravity[i] * dv[k] / 4.0;
                    }
                }
            }
        }
    }

    /// Values of H = ∂(K(x)β)/∂x|_β − ∂G/∂x, so that the Jacobian of β(Δ) = K(P̃−Δ)⁻¹G(P̃−Δ)
    /// is K⁻¹H (the J_β of §3.5 times s).
    pub fn assemble_h(&self, x: &[[f64; 3]], beta_full: &[f64]) -> Result<Vec<f64>, Inverted> {
        let mut values = vec![0.0; self.nnz()];
        let reference = self.load == GravityLoad::Reference;
        let ne = self.mesh.tets.len();
        for start in (0..ne).step_by(CHUNK) {
            let end = (start + CHUNK).min(ne);
            let local: Vec<Result<[f64; 144], Inverted>> = (start..end)
                .into_par_iter()
                .map(|e| {
                    let g = self.geom(x, e)?;
                    let t = self.mesh.tets[e];
                    let mut b = [[0.0; 3]; 4];
                    for a in 0..4 {
                        for i in 0..3 {
                            b[a][i] = beta_full[3 * t[a] + i];
                        }
                    }
                    let mut m = element::dforce_dx_matrix(&g, &b, self.lambda, self.mu);
                    if reference {
                        self.sub_dgravity(&g, &mut m);
                    }
                    Ok(m)
                })
                .collect();
            for (k, m) in local.into_iter().enumerate() {
                self.scatter(start + k, &m?, &mut values);
            }
        }
        Ok(values)
    }

    /// y = A v for a pattern matrix with the given values (A need not be symmetric, its
    /// pattern is). Rows run in parallel, each summed over its columns in ascending order
    /// with the zero entries of `v` skipped: the same operations in the same order as the
    /// column sweep of [`Self::matvec_serial`], so the result is bit-identical to it whatever
    /// the number of threads.
    pub fn matvec(&self, values: &[f64], v: &[f64]) -> Vec<f64> {
        const ROWS_PER_TASK: usize = 512;
        let n = self.ndof();
        if self.row_idx.len() > u32::MAX as usize {
            return self.matvec_serial(values, v);
        }
        let tpos = self.transpose_pos.get_or_init(|| {
            // Column j's rows ascend; walking the columns in order fills each row's list in
            // ascending column order.
            let mut fill: Vec<usize> = self.col_ptr[..n].to_vec();
            let mut pos = vec![0u32; self.row_idx.len()];
            for j in 0..n {
                for p in self.col_ptr[j]..self.col_ptr[j + 1] {
                    let i = self.row_idx[p];
                    pos[fill[i]] = p as u32;
                    fill[i] += 1;
                }
            }
            pos
        });
        let mut y = vec![0.0; n];
        y.par_chunks_mut(ROWS_PER_TASK)
            .enumerate()
            .for_each(|(c, out)| {
                for (k, yi) in out.iter_mut().enumerate() {
                    let i = c * ROWS_PER_TASK + k;
                    let mut s = 0.0;
                    for q in self.col_ptr[i]..self.col_ptr[i + 1] {
                        let vj = v[self.row_idx[q]];
                        if vj != 0.0 {
                            s += values[tpos[q] as usize] * vj;
                        }
                    }
                    *yi = s;
                }
            });
        y
    }

    /// The sequential column sweep `y = A v` that [`Self::matvec`] reproduces (used for
    /// patterns of more than 2³² entries, and by the tests).
    pub fn matvec_serial(&self, values: &[f64], v: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.ndof()];
        for (j, &vj) in v.iter().enumerate().take(self.ndof()) {
            if vj == 0.0 {
                continue;
            }
            for p in self.col_ptr[j]..self.col_ptr[j + 1] {
                y[self.row_idx[p]] += values[p] * vj;
            }
        }
        y
    }

    /// Column j of a pattern matrix, dense.
    pub fn column(&self, values: &[f64], j: usize, out: &mut [f64]) {
        out.iter_mut().for_each(|v| *v = 0.0);
        for p in self.col_ptr[j]..self.col_ptr[j + 1] {
            out[self.row_idx[p]] = values[p];
        }
    }

    /// Whether solves with K go through CG + AMG.
    pub fn uses_cg(&self) -> bool {
        self.cg.is_some()
    }

    /// Routes every later solve with K through CG + AMG (`fixed_nodes` as given to `new`).
    pub fn use_cg(&mut self, fixed_nodes: &[usize]) -> Result<(), RestShapeError> {
        let mut fixed = softgrasp_fem::solve::FixedDofs::for_mesh(self.mesh);
        fixed.fix_nodes(fixed_nodes)?;
        let free: Vec<usize> = (0..3 * self.mesh.nodes.len())
            .filter(|&d| !fixed.is_fixed(d))
            .collect();
        let (modes, nullspace) = softgrasp_fem::iterative::rigid_modes(&fixed, &free);
        let blocks = (0..=self.n_free_nodes).map(|b| 3 * b).collect();
        self.cg = Some(CgContext {
            blocks,
            nullspace,
            modes,
        });
        Ok(())
    }

    /// Numeric Cholesky of K (symbolic analysis reused), or with [`Self::use_cg`] the
    /// multigrid hierarchy of K for CG. `None` when K is not positive definite (for CG: when
    /// the hierarchy finds it singular).
    ///
    /// A solver kept by [`Self::cholesky_kept`] is handed out (once) instead of a new one when
    /// `k_values` equal its K bit for bit.
    pub fn cholesky(&self, k_values: &[f64]) -> Result<Option<Arc<Chol>>, RestShapeError> {
        let kept = self
            .last_solver
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .take();
        if let Some((k, c)) = kept {
            // On the CG path the hierarchy's finest matrix holds K's values (no copy kept).
            let k = match (&k, &*c) {
                (Some(k), _) => k.as_slice(),
                (None, Chol::Cg(cg)) => cg.amg.matrix(0).map_or(&[][..], |a| a.values()),
                (None, Chol::Direct(_)) => &[][..],
            };
            if k.len() == k_values.len()
                && k.iter()
                    .zip(k_values)
                    .all(|(a, b)| a.to_bits() == b.to_bits())
            {
                return Ok(Some(c));
            }
        }
        Ok(self.build_solver(k_values)?.map(Arc::new))
    }

    /// [`Self::cholesky`], the solver also kept for the next call with the same K (the setup
    /// check on the observed shape and the first step of either solver both need K(P̃); at 1M
    /// tets one multigrid setup is several seconds). Only one is kept, and only until that
    /// next call, so no hierarchy outlives its use.
    pub fn cholesky_kept(&self, k_values: &[f64]) -> Result<Option<Arc<Chol>>, RestShapeError> {
        let c = self.cholesky(k_values)?;
        if let Some(c) = &c {
            let k = match &**c {
                Chol::Cg(_) => None,
                Chol::Direct(_) => Some(k_values.to_vec()),
            };
            *self.last_solver.lock().unwrap_or_else(|e| e.into_inner()) = Some((k, Arc::clone(c)));
        }
        Ok(c)
    }

    fn build_solver(&self, k_values: &[f64]) -> Result<Option<Chol>, RestShapeError> {
        self.counters.factorizations.fetch_add(1, Ordering::Relaxed);
        if let Some(cg) = &self.cg {
            use softgrasp_fem::iterative::amg::{AmgHierarchy, AmgSettings};
            use softgrasp_fem::iterative::csr::{CsrMatrix, Idx};
            let n = self.ndof();
            // The pattern is symmetric with both triangles stored: its columns are its rows.
            let a = CsrMatrix::new(
                n,
                n,
                self.col_ptr.clone(),
                self.row_idx.iter().map(|&r| r as Idx).collect(),
                k_values.to_vec(),
            )
            .map_err(|reason| RestShapeError::Factorization { reason })?;
            return match AmgHierarchy::new(
                a,
                cg.blocks.clone(),
                cg.nullspace.clone(),
                cg.modes,
                &AmgSettings::default(),
            ) {
                Ok(amg) => Ok(Some(Chol::Cg(Box::new(CgK {
                    amg,
                    counters: Arc::clone(&self.counters),
                })))),
                Err(softgrasp_fem::FemError::Singular { .. }) => Ok(None),
                Err(e) => Err(e.into()),
            };
        }
        if self.n_free_nodes == 0 {
            return Err(RestShapeError::AllFixed);
        }
        if self.sym_llt.get().is_none() {
            let s = SymbolicLlt::try_new(self.symbolic(), Side::Lower).map_err(|e| {
                RestShapeError::Factorization {
                    reason: format!("{e:?}"),
                }
            })?;
            let _ = self.sym_llt.set(s);
        }
        let sym = self.sym_llt.get().expect("set above").clone();
        match Llt::try_new_with_symbolic(sym, self.mat(k_values), Side::Lower) {
            Ok(l) => Ok(Some(Chol::Direct(l))),
            Err(faer::sparse::linalg::LltError::Numeric(_)) => Ok(None),
            Err(e) => Err(RestShapeError::Factorization {
                reason: format!("{e:?}"),
            }),
        }
    }

    /// Numeric LU of a pattern matrix (symbolic analysis computed on first use, then reused).
    pub fn lu(&self, values: &[f64]) -> Result<Option<LuFactor>, RestShapeError> {
        if self.sym_lu.get().is_none() {
            let s = SymbolicLu::try_new(self.symbolic()).map_err(|e| {
                RestShapeError::Factorization {
                    reason: format!("{e:?}"),
                }
            })?;
            let _ = self.sym_lu.set(s);
        }
        let sym = self.sym_lu.get().expect("set above").clone();
        match Lu::try_new_with_symbolic(sym, self.mat(values)) {
            Ok(l) => Ok(Some(LuFactor(l))),
            Err(faer::sparse::linalg::LuError::SymbolicSingular { .. }) => Ok(None),
            Err(e) => Err(RestShapeError::Factorization {
                reason: format!("{e:?}"),
            }),
        }
    }
}

/// A solver for the reduced K: its sparse Cholesky factor, or CG with a multigrid.
pub(crate) enum Chol {
    /// Sparse Cholesky.
    Direct(Llt<usize, f64>),
    /// CG preconditioned by smoothed-aggregation AMG, to a relative residual 1e-10.
    Cg(Box<CgK>),
}

/// K (the hierarchy's finest level) and its multigrid hierarchy.
pub(crate) struct CgK {
    amg: softgrasp_fem::iterative::amg::AmgHierarchy,
    counters: Arc<Counters>,
}

impl Chol {
    /// `K⁻¹ rhs`. CG that does not converge is an error naming the residual.
    pub fn solve(&self, rhs: &[f64]) -> Result<Vec<f64>, RestShapeError> {
        match self {
            Chol::Direct(l) => {
                let mut x = rhs.to_vec();
                let n = x.len();
                l.solve_in_place(MatMut::from_column_major_slice_mut(&mut x, n, 1));
                Ok(x)
            }
            Chol::Cg(c) => {
                let mut x = vec![0.0; rhs.len()];
                let a = c
                    .amg
                    .matrix(0)
                    .unwrap_or_else(|| unreachable!("level 0 exists"));
                let info = softgrasp_fem::iterative::pcg(
                    a,
                    rhs,
                    &mut x,
                    |r, z| match c.amg.apply(r) {
                        Ok(v) => z.copy_from_slice(&v),
                        // A NaN makes the CG stop with a breakdown, reported as such.
                        Err(_) => z.fill(f64::NAN),
                    },
                    1e-10,
                    2000,
                )?;
                c.counters.add_cg(info.iterations);
                Ok(x)
            }
        }
    }

    /// A preconditioner application for GMRES: `K⁻¹ r` exactly with the Cholesky factor, one
    /// multigrid V-cycle (≈ `K⁻¹ r`) on the CG path.
    pub fn precondition(&self, r: &[f64]) -> Result<Vec<f64>, RestShapeError> {
        match self {
            Chol::Direct(_) => self.solve(r),
            Chol::Cg(c) => Ok(c.amg.apply(r)?),
        }
    }

    /// Solves in place for the columns of a column-major n×m block.
    pub fn solve_block(&self, block: &mut [f64], n: usize, m: usize) -> Result<(), RestShapeError> {
        match self {
            Chol::Direct(l) => {
                l.solve_in_place(MatMut::from_column_major_slice_mut(block, n, m));
                Ok(())
            }
            Chol::Cg(_) => {
                for col in block.chunks_exact_mut(n).take(m) {
                    let x = self.solve(col)?;
                    col.copy_from_slice(&x);
                }
                Ok(())
            }
        }
    }
}

/// A numeric sparse LU factor.
pub(crate) struct LuFactor(Lu<usize, f64>);

impl LuFactor {
    pub fn solve(&self, rhs: &[f64]) -> Vec<f64> {
        let mut x = rhs.to_vec();
        let n = x.len();
        self.0
            .solve_in_place(MatMut::from_column_major_slice_mut(&mut x, n, 1));
        x
    }
}

pub(crate) fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Left-preconditioned restarted GMRES for J d = b with the preconditioner M ≈ K⁻¹
/// ([`Chol::precondition`]: the Cholesky factor, or one multigrid V-cycle on the CG path):
/// solves M J d = M b to a relative preconditioned residual `rtol`. Near the solution
/// K⁻¹J = −(I − s J_β), whose spectrum the §3.5 analysis bounds, so few iterations suffice.
/// Returns `None` when it does not converge in `max_iter` products.
pub(crate) fn gmres(
    apply_j: &dyn Fn(&[f64]) -> Vec<f64>,
    prec: &Chol,
    b: &[f64],
    rtol: f64,
    restart: usize,
    max_iter: usize,
) -> Option<(Vec<f64>, usize)> {
    let n = b.len();
    let pb = prec.precondition(b).ok()?;
    let bnorm = norm(&pb);
    let mut x = vec![0.0; n];
    if bnorm == 0.0 {
        return Some((x, 0));
    }
    let mut total = 0;
    while total < max_iter {
        // r = K⁻¹(b − J x)
        let jx = apply_j(&x);
        let res: Vec<f64> = b.iter().zip(&jx).map(|(a, c)| a - c).collect();
        let r = prec.precondition(&res).ok()?;
        let beta = norm(&r);
        if beta <= rtol * bnorm {
            return Some((x, total));
        }
        let m = restart.min(max_iter - total);
        let mut v: Vec<Vec<f64>> = vec![r.iter().map(|t| t / beta).collect()];
        let mut h = vec![vec![0.0; m]; m + 1];
        let (mut cs, mut sn) = (vec![0.0; m], vec![0.0; m]);
        let mut g = vec![0.0; m + 1];
        g[0] = beta;
        let mut k_used = 0;
        for k in 0..m {
            let w0 = apply_j(&v[k]);
            let mut w = prec.precondition(&w0).ok()?;
            for (i, vi) in v.iter().enumerate() {
                let hik: f64 = w.iter().zip(vi).map(|(a, c)| a * c).sum();
                h[i][k] = hik;
                w.iter_mut().zip(vi).for_each(|(a, c)| *a -= hik * c);
            }
            let wn = norm(&w);
            h[k + 1][k] = wn;
            for i in 0..k {
                let t = cs[i] * h[i][k] + sn[i] * h[i + 1][k];
                h[i + 1][k] = -sn[i] * h[i][k] + cs[i] * h[i + 1][k];
                h[i][k] = t;
            }
            let d = (h[k][k] * h[k][k] + h[k + 1][k] * h[k + 1][k]).sqrt();
            if d == 0.0 {
                return None;
            }
            cs[k] = h[k][k] / d;
            sn[k] = h[k + 1][k] / d;
            h[k][k] = d;
            h[k + 1][k] = 0.0;
            g[k + 1] = -sn[k] * g[k];
            g[k] *= cs[k];
            k_used = k + 1;
            total += 1;
            if g[k + 1].abs() <= rtol * bnorm || wn == 0.0 {
                break;
            }
            v.push(w.iter().map(|t| t / wn).collect());
        }
        // back substitution for y, x += V y
        let mut y = vec![0.0; k_used];
        for i in (0..k_used).rev() {
            let mut t = g[i];
            for j in i + 1..k_used {
                t -= h[i][j] * y[j];
            }
            y[i] = t / h[i][i];
        }
        for (j, yj) in y.iter().enumerate() {
            x.iter_mut().zip(&v[j]).for_each(|(a, c)| *a += yj * c);
        }
        if !x.iter().all(|t| t.is_finite()) {
            return None;
        }
    }
    let jx = apply_j(&x);
    let res: Vec<f64> = b.iter().zip(&jx).map(|(a, c)| a - c).collect();
    (norm(&prec.precondition(&res).ok()?) <= rtol * bnorm).then_some((x, total))
}

#[cfg(test)]
mod tests {
    use super::*;
    use softgrasp_mesh::generate::{Primitive, Size};

    /// The symbolic Cholesky analysis is computed on the first direct factorization only: the
    /// CG path never pays for it (at 1M tets it is a large part of the setup).
    #[test]
    fn symbolic_cholesky_only_on_the_direct_path() {
        let mesh = Primitive::Box {
            size: [0.05, 0.04, 0.03],
        }
        .mesh(Size::Edge(0.01))
        .unwrap();
        let zmin = mesh
            .nodes
            .iter()
            .map(|p| p[2])
            .fold(f64::INFINITY, f64::min);
        let fixed: Vec<usize> = (0..mesh.nodes.len())
            .filter(|&i| mesh.nodes[i][2] <= zmin + 1e-12)
            .collect();
        let mat = Material::new(3e3, 0.4, 960.0).unwrap();
        let observed = GravityLoad::Observed;
        let mut cg = System::new(&mesh, &mat, &fixed, [0.0, 0.0, -9.8], observed).unwrap();
        cg.use_cg(&fixed).unwrap();
        let k = cg.assemble_k(&mesh.nodes).unwrap();
        assert!(matches!(
            cg.cholesky(&k).unwrap().as_deref(),
            Some(Chol::Cg(_))
        ));
        assert!(cg.sym_llt.get().is_none());
        // A kept hierarchy is handed out once for the same K, not rebuilt; then, or for
        // another K, a new one is built.
        let before = cg.counters.stats();
        let a = cg.cholesky_kept(&k).unwrap().unwrap();
        let b = cg.cholesky(&k).unwrap().unwrap();
        assert!(Arc::ptr_eq(&a, &b));
        let c = cg.cholesky(&k).unwrap().unwrap();
        assert!(!Arc::ptr_eq(&a, &c));
        let _kept = cg.cholesky_kept(&k).unwrap().unwrap();
        let mut k2 = k.clone();
        k2[0] *= 1.5;
        let d = cg.cholesky(&k2).unwrap().unwrap();
        assert!(!Arc::ptr_eq(&a, &d));
        let after = cg.counters.stats();
        assert_eq!(after.factorizations, before.factorizations + 4);
        let direct = System::new(&mesh, &mat, &fixed, [0.0, 0.0, -9.8], observed).unwrap();
        assert!(direct.sym_llt.get().is_none());
        assert!(matches!(
            direct.cholesky(&k).unwrap().as_deref(),
            Some(Chol::Direct(_))
        ));
        assert!(direct.sym_llt.get().is_some());
    }

    #[test]
    fn parallel_matvec_equals_the_column_sweep_bit_for_bit() {
        let mesh = softgrasp_mesh::generate::tensor_box(
            &softgrasp_mesh::generate::uniform_ticks(0.0, 0.1, 6),
            &softgrasp_mesh::generate::uniform_ticks(0.0, 0.1, 5),
            &softgrasp_mesh::generate::uniform_ticks(0.0, 0.2, 9),
        );
        let fixed: Vec<usize> = (0..mesh.nodes.len())
            .filter(|&i| mesh.nodes[i][2] <= 1e-12)
            .collect();
        let mat = Material::new(3e3, 0.4, 960.0).unwrap();
        let sys =
            System::new(&mesh, &mat, &fixed, [0.0, 0.0, -9.8], GravityLoad::Observed).unwrap();
        let n = sys.ndof();
        // A non-symmetric matrix on the pattern (the Newton Jacobian's case) and a vector
        // with zeros, deterministic pseudo-random values.
        let mut z = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            z ^= z << 13;
            z ^= z >> 7;
            z ^= z << 17;
            (z >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let values: Vec<f64> = (0..sys.nnz()).map(|_| next()).collect();
        let v: Vec<f64> = (0..n)
            .map(|i| if i % 7 == 3 { 0.0 } else { next() })
            .collect();
        let serial = sys.matvec_serial(&values, &v);
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let y = pool.install(|| sys.matvec(&values, &v));
            assert!(y
                .iter()
                .zip(&serial)
                .all(|(a, b)| a.to_bits() == b.to_bits()));
        }
    }
}
