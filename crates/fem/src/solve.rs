//! Dirichlet constraints and the reduced system of thesis §3.2.1.
//!
//! [`FixedDofs`] says which degrees of freedom are prescribed (zero for a fixed node, or a
//! given displacement). [`ReducedSystem`] removes them from `K`, giving `K_ff`, and factorizes
//! `K_ff = L Lᵀ` with faer's sparse Cholesky. The symbolic analysis (fill-reducing ordering —
//! the better of AMD and geometric nested dissection —, elimination tree, supernodes) is done once in [`ReducedSystem::new`] and reused by
//! [`ReducedSystem::refactor`] when the values of `K` change but not its pattern.
//!
//! The solve of `K u = f` with `u_c` prescribed is `K_ff u_f = f_f − K_fc u_c`.
//!
//! Before factorizing, `K_ff` is scaled symmetrically to unit diagonal (Jacobi scaling,
//! `S K_ff S`, `S = diag(1/√k_ii)`). Every pivot of the scaled matrix lies in `(0, 1]`, so a
//! pivot below [`PIVOT_TOLERANCE`] means "tiny relative to its diagonal": the matrix is
//! singular to working precision (a rigid motion left free, a floating part) and
//! [`FemError::Singular`] is returned with a diagnosis of what is probably missing.
//!
//! The numeric factorization uses faer's supernodal kernels on the rayon pool
//! (`SOFTGRASP_SEQ_FACTOR=1` forces sequential). Each supernode gathers its updates in the
//! elimination-tree order whatever thread runs it; the solution was checked bit-identical with 1
//! and 2 threads at 12k and 96k tets (`cargo bench -p softgrasp-fem`, u-hash column), and the
//! CLI test `point_load_and_determinism` checks it on every run (SPEC §10). Triangular solves
//! are sequential.

use crate::FemError;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::solvers::LltError;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, supernodal, LltRef, SymbolicCholesky, SymbolicCholeskyRaw,
    SymmetricOrdering,
};
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par, Side};
use softgrasp_mesh::{TetMesh, TriMesh};

/// Smallest accepted pivot of the unit-diagonal-scaled reduced matrix; below it the system
/// counts as singular. The smallest pivot is at least the smallest eigenvalue of the scaled
/// matrix, so a well-posed problem fails this test only if its condition number exceeds ~1e10.
pub const PIVOT_TOLERANCE: f64 = 1e-10;

/// The prescribed degrees of freedom of a mesh: dof `d·node + axis`, each either free or
/// prescribed to a displacement value (m; 0 for a fixed node).
#[derive(Debug, Clone, PartialEq)]
pub struct FixedDofs {
    dim: usize,
    values: Vec<Option<f64>>,
    /// Node positions (2D padded with z = 0), for predicates and the diagnosis of free rigid
    /// motions.
    positions: Option<Vec<[f64; 3]>>,
}

impl FixedDofs {
    /// Nothing fixed, for `n_nodes` nodes with `dim` (2 or 3) dofs each; no positions known
    /// (predicates are then unavailable).
    pub fn new(n_nodes: usize, dim: usize) -> Result<Self, FemError> {
        if dim != 2 && dim != 3 {
            return Err(FemError::InvalidInput {
                reason: format!("dofs per node must be 2 or 3, got {dim}"),
            });
        }
        Ok(FixedDofs {
            dim,
            values: vec![None; dim * n_nodes],
            positions: None,
        })
    }

    /// Nothing fixed yet, for a tetrahedral mesh (3 dofs per node).
    pub fn for_mesh(mesh: &TetMesh) -> Self {
        FixedDofs {
            dim: 3,
            values: vec![None; 3 * mesh.nodes.len()],
            positions: Some(mesh.nodes.clone()),
        }
    }

    /// Nothing fixed yet, for a triangle mesh (2 dofs per node).
    pub fn for_tri_mesh(mesh: &TriMesh) -> Self {
        FixedDofs {
            dim: 2,
            values: vec![None; 2 * mesh.nodes.len()],
            positions: Some(mesh.nodes.iter().map(|p| [p[0], p[1], 0.0]).collect()),
        }
    }

    /// Node positions (2D padded with z = 0), when known.
    pub(crate) fn positions(&self) -> Option<&[[f64; 3]]> {
        self.positions.as_deref()
    }

    /// Dofs per node (2 or 3).
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of nodes.
    pub fn num_nodes(&self) -> usize {
        self.values.len() / self.dim
    }

    /// Number of dofs, `dim · num_nodes`.
    pub fn num_dofs(&self) -> usize {
        self.values.len()
    }

    fn check(&self, node: usize, axis: usize) -> Result<usize, FemError> {
        if node >= self.num_nodes() {
            return Err(FemError::InvalidInput {
                reason: format!(
                    "fixed node {node} out of range (mesh has {} nodes)",
                    self.num_nodes()
                ),
            });
        }
        if axis >= self.dim {
            return Err(FemError::InvalidInput {
                reason: format!("axis {axis} out of range (dim {})", self.dim),
            });
        }
        Ok(self.dim * node + axis)
    }

    /// Prescribes displacement `value` (m) for dof `axis` of `node`.
    pub fn prescribe(&mut self, node: usize, axis: usize, value: f64) -> Result<(), FemError> {
        let dof = self.check(node, axis)?;
        if !value.is_finite() {
            return Err(FemError::InvalidInput {
                reason: format!("prescribed displacement of node {node} axis {axis} is {value}"),
            });
        }
        self.values[dof] = Some(value);
        Ok(())
    }

    /// Fixes (zero displacement) dof `axis` of `node`.
    pub fn fix_dof(&mut self, node: usize, axis: usize) -> Result<(), FemError> {
        self.prescribe(node, axis, 0.0)
    }

    /// Fixes all dofs of `node`.
    pub fn fix_node(&mut self, node: usize) -> Result<(), FemError> {
        for axis in 0..self.dim {
            self.fix_dof(node, axis)?;
        }
        Ok(())
    }

    /// Fixes all dofs of each node in `nodes`.
    pub fn fix_nodes(&mut self, nodes: &[usize]) -> Result<(), FemError> {
        nodes.iter().try_for_each(|&n| self.fix_node(n))
    }

    /// Fixes dof `axis` of each node in `nodes` (a roller: the other axes stay free).
    pub fn fix_axis(&mut self, nodes: &[usize], axis: usize) -> Result<(), FemError> {
        nodes.iter().try_for_each(|&n| self.fix_dof(n, axis))
    }

    /// Fixes the dofs `axes` of every node whose position satisfies `pred`; returns the number
    /// of nodes selected. 2D positions are passed as `[x, y, 0]`. Needs positions
    /// ([`FixedDofs::for_mesh`] / [`FixedDofs::for_tri_mesh`]).
    pub fn fix_where(
        &mut self,
        pred: impl Fn(&[f64; 3]) -> bool,
        axes: &[usize],
    ) -> Result<usize, FemError> {
        let Some(pos) = self.positions.take() else {
            return Err(FemError::InvalidInput {
                reason: "fixing by predicate needs node positions (use FixedDofs::for_mesh)".into(),
            });
        };
        let mut count = 0;
        let mut res = Ok(());
        for (n, p) in pos.iter().enumerate() {
            if pred(p) {
                count += 1;
                for &a in axes {
                    if let Err(e) = self.fix_dof(n, a) {
                        res = Err(e);
                    }
                }
            }
        }
        self.positions = Some(pos);
        res.map(|_| count)
    }

    /// Fixes all dofs of the nodes on the plane `x[axis] = value` (within `tol`, m); returns the
    /// number of nodes selected.
    pub fn fix_plane(&mut self, axis: usize, value: f64, tol: f64) -> Result<usize, FemError> {
        let all: Vec<usize> = (0..self.dim).collect();
        if axis >= 3 {
            return Err(FemError::InvalidInput {
                reason: format!("plane axis {axis} out of range"),
            });
        }
        self.fix_where(|p| (p[axis] - value).abs() <= tol, &all)
    }

    /// Whether dof `dof` is prescribed.
    pub fn is_fixed(&self, dof: usize) -> bool {
        self.values.get(dof).is_some_and(|v| v.is_some())
    }

    /// The prescribed value of dof `dof`, `None` when free.
    pub fn value(&self, dof: usize) -> Option<f64> {
        self.values.get(dof).copied().flatten()
    }

    /// The prescribed dofs, ascending.
    pub fn fixed_dofs(&self) -> Vec<usize> {
        (0..self.values.len())
            .filter(|&d| self.values[d].is_some())
            .collect()
    }

    /// Number of prescribed dofs.
    pub fn num_fixed(&self) -> usize {
        self.values.iter().filter(|v| v.is_some()).count()
    }

    /// The nodes with at least one prescribed dof, ascending.
    pub fn fixed_nodes(&self) -> Vec<usize> {
        (0..self.num_nodes())
            .filter(|&n| (0..self.dim).any(|a| self.values[self.dim * n + a].is_some()))
            .collect()
    }

    /// Full-length vector of the prescribed values (0 at free dofs).
    pub fn prescribed_vector(&self) -> Vec<f64> {
        self.values.iter().map(|v| v.unwrap_or(0.0)).collect()
    }

    /// Describes the rigid motions the constraints leave free (empty when none, or when no
    /// positions are known). Each entry reads like "translation along (1, 0, 0)".
    pub fn free_rigid_motions(&self) -> Vec<String> {
        let Some(pos) = &self.positions else {
            return Vec::new();
        };
        free_rigid_motions(self.dim, pos, &self.fixed_dofs())
    }
}

/// Checks a full load vector: `n` entries, all finite (shared by the direct and the iterative
/// reduced systems).
pub(crate) fn check_load(f: &[f64], n: usize) -> Result<(), FemError> {
    if f.len() != n {
        return Err(FemError::InvalidInput {
            reason: format!("load vector has {} entries, expected {n}", f.len()),
        });
    }
    if let Some(i) = f.iter().position(|v| !v.is_finite()) {
        return Err(FemError::InvalidInput {
            reason: format!("load vector entry {i} is {}", f[i]),
        });
    }
    Ok(())
}

/// Checks that `K` is square and sized for `fixed`, and that something is fixed (shared by the
/// direct and the iterative reduced systems).
pub(crate) fn check_system(
    k: &SparseColMat<usize, f64>,
    fixed: &FixedDofs,
) -> Result<(), FemError> {
    let n = k.nrows();
    if k.ncols() != n || fixed.num_dofs() != n {
        return Err(FemError::InvalidInput {
            reason: format!(
                "stiffness matrix is {}×{} but the constraints are for {} dofs",
                k.nrows(),
                k.ncols(),
                fixed.num_dofs()
            ),
        });
    }
    if fixed.num_fixed() == 0 {
        let (what, nodes) = if fixed.dim == 3 {
            ("6", "three")
        } else {
            ("3", "two")
        };
        return Err(FemError::Singular {
            reason: format!(
                "nothing is fixed, so all {what} rigid motions are free: fix at least {nodes} \
                 non-collinear nodes (e.g. the nodes on the base)"
            ),
        });
    }
    Ok(())
}

/// The constrained stiffness system `K_ff u_f = f_f − K_fc u_c` with a reusable sparse Cholesky
/// factorization.
///
/// ```
/// use softgrasp_mesh::TetMesh;
/// use softgrasp_fem::{assembly::assemble_stiffness, solve::{FixedDofs, ReducedSystem}, Material};
/// let mesh = TetMesh {
///     nodes: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
///     tets: vec![[0, 1, 2, 3]],
/// };
/// let k = assemble_stiffness(&mesh, &Material::default()).unwrap();
/// let mut fixed = FixedDofs::for_mesh(&mesh);
/// fixed.fix_nodes(&[0, 1, 2]).unwrap();
/// let sys = ReducedSystem::new(&k, &fixed).unwrap();
/// let mut f = vec![0.0; 12];
/// f[11] = -1.0; // 1 N down on node 3
/// let u = sys.solve(&f).unwrap();
/// assert!(u[11] < 0.0 && u[0] == 0.0);
/// ```
#[derive(Debug)]
pub struct ReducedSystem {
    n: usize,
    fixed: FixedDofs,
    free: Vec<usize>,
    to_free: Vec<usize>,
    constrained: Vec<usize>,
    /// Lower triangle of the scaled K_ff and, per entry, its index in K's values.
    kff: SparseColMat<usize, f64>,
    kff_src: Vec<usize>,
    kff_diag: Vec<usize>,
    scale: Vec<f64>,
    /// Columns of K at the constrained dofs (n × n_c) and their indices in K's values.
    kc: SparseColMat<usize, f64>,
    kc_src: Vec<usize>,
    pattern_col_ptr: Vec<usize>,
    pattern_hash: u64,
    symbolic: SymbolicCholesky<usize>,
    l_values: Vec<f64>,
    min_pivot: f64,
}

fn pattern_hash(row_idx: &[usize]) -> u64 {
    // FNV-1a over the row indices: a cheap guard that refactor() gets the same pattern.
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &r in row_idx {
        h ^= r as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

impl ReducedSystem {
    /// Removes the prescribed dofs from the full symmetric `k` (as assembled by
    /// [`crate::assembly`]), analyses and factorizes `K_ff`.
    ///
    /// Errors: size mismatch ([`FemError::InvalidInput`]); [`FemError::Singular`] when nothing is
    /// fixed, the constraints leave a rigid motion free, a dof has no stiffness, or `K_ff` is
    /// otherwise numerically singular — the reason says what is probably missing.
    pub fn new(k: &SparseColMat<usize, f64>, fixed: &FixedDofs) -> Result<Self, FemError> {
        check_system(k, fixed)?;
        let n = k.nrows();
        let free: Vec<usize> = (0..n).filter(|&d| !fixed.is_fixed(d)).collect();
        let constrained = fixed.fixed_dofs();
        let mut to_free = vec![usize::MAX; n];
        for (r, &d) in free.iter().enumerate() {
            to_free[d] = r;
        }
        let col_ptr = k.symbolic().col_ptr();
        let row_idx = k.symbolic().row_idx();

        // K_ff, lower triangle, rows ascending (to_free is monotone).
        let nf = free.len();
        let mut f_col_ptr = Vec::with_capacity(nf + 1);
        f_col_ptr.push(0);
        let mut f_row = Vec::new();
        let mut f_src = Vec::new();
        let mut f_diag = vec![usize::MAX; nf];
        for (jr, &j) in free.iter().enumerate() {
            for p in col_ptr[j]..col_ptr[j + 1] {
                let ir = to_free[row_idx[p]];
                if ir != usize::MAX && ir >= jr {
                    if ir == jr {
                        f_diag[jr] = f_row.len();
                    }
                    f_row.push(ir);
                    f_src.push(p);
                }
            }
            if f_diag[jr] == usize::MAX {
                // No structural diagonal: the node belongs to no element.
                return Err(zero_stiffness(fixed.dim, j));
            }
            f_col_ptr.push(f_row.len());
        }
        let f_nnz = f_row.len();
        let kff = SparseColMat::new(
            SymbolicSparseColMat::new_checked(nf, nf, f_col_ptr, None, f_row),
            vec![0.0; f_nnz],
        );

        // Columns of K at the constrained dofs.
        let mut c_col_ptr = Vec::with_capacity(constrained.len() + 1);
        c_col_ptr.push(0);
        let mut c_row = Vec::new();
        let mut c_src = Vec::new();
        for &c in &constrained {
            for p in col_ptr[c]..col_ptr[c + 1] {
                c_row.push(row_idx[p]);
                c_src.push(p);
            }
            c_col_ptr.push(c_row.len());
        }
        let c_nnz = c_row.len();
        let kc = SparseColMat::new(
            SymbolicSparseColMat::new_checked(n, constrained.len(), c_col_ptr, None, c_row),
            vec![0.0; c_nnz],
        );

        let symbolic = analyse(&kff, &free, fixed)?;

        let mut sys = ReducedSystem {
            n,
            fixed: fixed.clone(),
            free,
            to_free,
            constrained,
            kff,
            kff_src: f_src,
            kff_diag: f_diag,
            scale: vec![1.0; nf],
            kc,
            kc_src: c_src,
            pattern_col_ptr: col_ptr.to_vec(),
            pattern_hash: pattern_hash(row_idx),
            symbolic,
            l_values: Vec::new(),
            min_pivot: f64::NAN,
        };
        sys.load_values(k.val())?;
        sys.factorize()?;
        Ok(sys)
    }

    /// Refactorizes with new values of `K` (same sparsity pattern, e.g. the same mesh
    /// re-assembled on moved coordinates), reusing the symbolic analysis.
    ///
    /// Errors: a different pattern ([`FemError::InvalidInput`]: build a new system), or
    /// [`FemError::Singular`] as in [`ReducedSystem::new`].
    pub fn refactor(&mut self, k: &SparseColMat<usize, f64>) -> Result<(), FemError> {
        if k.nrows() != self.n
            || k.ncols() != self.n
            || k.symbolic().col_ptr() != self.pattern_col_ptr.as_slice()
            || pattern_hash(k.symbolic().row_idx()) != self.pattern_hash
        {
            return Err(FemError::InvalidInput {
                reason: "refactor: the stiffness matrix has a different sparsity pattern than \
                         the one analysed; build a new ReducedSystem"
                    .into(),
            });
        }
        self.load_values(k.val())?;
        self.factorize()
    }

    fn load_values(&mut self, kval: &[f64]) -> Result<(), FemError> {
        // An infinite or NaN entry is an overflow of the assembly (E × element size beyond
        // f64), not a missing stiffness: name it as such.
        if let Some(p) = kval.iter().position(|v| !v.is_finite()) {
            let col_ptr = &self.pattern_col_ptr;
            let col = col_ptr.partition_point(|&c| c <= p) - 1;
            return Err(FemError::InvalidInput {
                reason: format!(
                    "the stiffness overflows: entry {} at node {} axis {} is not finite; \
                     the Young's modulus (× the element size) is beyond double precision \
                     (about 1.8e308), use a smaller modulus or other units",
                    kval[p],
                    col / self.fixed.dim,
                    col % self.fixed.dim
                ),
            });
        }
        for (jr, &p) in self.kff_diag.iter().enumerate() {
            let d = kval[self.kff_src[p]];
            if !(d > 0.0 && d.is_finite()) {
                return Err(zero_stiffness(self.fixed.dim, self.free[jr]));
            }
            self.scale[jr] = 1.0 / d.sqrt();
        }
        let col_ptr = self.kff.symbolic().col_ptr().to_vec();
        let row_idx = self.kff.symbolic().row_idx().to_vec();
        let vals = self.kff.val_mut();
        for jr in 0..col_ptr.len() - 1 {
            for p in col_ptr[jr]..col_ptr[jr + 1] {
                vals[p] = kval[self.kff_src[p]] * self.scale[row_idx[p]] * self.scale[jr];
            }
        }
        for (v, &p) in self.kc.val_mut().iter_mut().zip(&self.kc_src) {
            *v = kval[p];
        }
        Ok(())
    }

    fn factorize(&mut self) -> Result<(), FemError> {
        let nf = self.free.len();
        if nf == 0 {
            self.min_pivot = 1.0;
            return Ok(());
        }
        self.l_values.clear();
        self.l_values.resize(self.symbolic.len_val(), 0.0);
        let mut mem = MemBuffer::try_new(
            self.symbolic
                .factorize_numeric_llt_scratch::<f64>(factor_par(), Default::default()),
        )
        .map_err(|_| FemError::InvalidInput {
            reason: "out of memory for the Cholesky factorization".into(),
        })?;
        let res = self.symbolic.factorize_numeric_llt::<f64>(
            &mut self.l_values,
            self.kff.as_ref(),
            Side::Lower,
            Default::default(),
            factor_par(),
            MemStack::new(&mut mem),
            Default::default(),
        );
        if let Err(LltError::NonPositivePivot { index }) = res {
            self.min_pivot = 0.0;
            return Err(self.singular(format!(
                "Cholesky factorization met a non-positive pivot (reduced index {index})"
            )));
        }
        // Pivots of the scaled matrix: L_jj².
        let mut min_pivot = f64::INFINITY;
        match self.symbolic.raw() {
            SymbolicCholeskyRaw::Simplicial(s) => {
                let cp = s.col_ptr();
                let ri = s.row_idx();
                for j in 0..nf {
                    for p in cp[j]..cp[j + 1] {
                        if ri[p] == j {
                            min_pivot = min_pivot.min(self.l_values[p] * self.l_values[p]);
                        }
                    }
                }
            }
            SymbolicCholeskyRaw::Supernodal(s) => {
                let l = supernodal::SupernodalLltRef::<'_, usize, f64>::new(s, &self.l_values);
                for sn in 0..s.n_supernodes() {
                    let v = l.supernode(sn).val();
                    for c in 0..v.ncols() {
                        min_pivot = min_pivot.min(v[(c, c)] * v[(c, c)]);
                    }
                }
            }
        }
        self.min_pivot = min_pivot;
        if min_pivot.is_nan() || min_pivot < PIVOT_TOLERANCE {
            return Err(self.singular(format!(
                "smallest pivot is {min_pivot:.1e} of its diagonal (tolerance {PIVOT_TOLERANCE:.0e})"
            )));
        }
        Ok(())
    }

    fn singular(&self, detail: String) -> FemError {
        let free = self.fixed.free_rigid_motions();
        let reason = if !free.is_empty() {
            format!(
                "the fixed dofs leave {} rigid motion{} free ({}): fix more nodes, at least {} \
                 non-collinear ones, or more axes; {detail}",
                free.len(),
                if free.len() == 1 { "" } else { "s" },
                free.join("; "),
                if self.fixed.dim == 3 { "three" } else { "two" },
            )
        } else if self.fixed.positions.is_none() {
            format!(
                "{detail}; the constraints probably leave a rigid motion free (fix at least \
                 three non-collinear nodes in 3D, two in 2D) or a part of the mesh is not \
                 connected to the fixed nodes"
            )
        } else {
            format!(
                "{detail}; the constraints hold every rigid motion, so a part of the mesh is \
                 probably not connected to the fixed nodes (a floating component), or elements \
                 are nearly degenerate"
            )
        };
        FemError::Singular { reason }
    }

    /// Number of dofs of the full system.
    pub fn num_dofs(&self) -> usize {
        self.n
    }

    /// The free dofs (ascending); reduced index `r` is full dof `free_dofs()[r]`.
    pub fn free_dofs(&self) -> &[usize] {
        &self.free
    }

    /// Reduced index of full dof `dof`, `None` when it is prescribed.
    pub fn free_index(&self, dof: usize) -> Option<usize> {
        self.to_free.get(dof).copied().filter(|&r| r != usize::MAX)
    }

    /// The prescribed dofs (ascending).
    pub fn fixed_dofs(&self) -> &[usize] {
        &self.constrained
    }

    /// The constraints this system was built with.
    pub fn constraints(&self) -> &FixedDofs {
        &self.fixed
    }

    /// Smallest pivot of the unit-diagonal-scaled `K_ff` (in (0, 1]; a rough inverse
    /// condition indicator).
    pub fn min_pivot_ratio(&self) -> f64 {
        self.min_pivot
    }

    /// Number of stored entries of the Cholesky factor `L` (fill-in indicator).
    pub fn factor_nnz(&self) -> usize {
        self.symbolic.len_val()
    }

    /// Solves `K_ff x = b` in place in reduced numbering (`b.len() == free_dofs().len()`).
    pub fn solve_free_in_place(&self, b: &mut [f64]) -> Result<(), FemError> {
        let nf = self.free.len();
        if b.len() != nf {
            return Err(FemError::InvalidInput {
                reason: format!(
                    "reduced right-hand side has {} entries, expected {nf}",
                    b.len()
                ),
            });
        }
        if nf == 0 {
            return Ok(());
        }
        for (x, s) in b.iter_mut().zip(&self.scale) {
            *x *= s;
        }
        let mut mem = MemBuffer::try_new(self.symbolic.solve_in_place_scratch::<f64>(1, Par::Seq))
            .map_err(|_| FemError::InvalidInput {
                reason: "out of memory for the triangular solves".into(),
            })?;
        LltRef::<'_, usize, f64>::new(&self.symbolic, &self.l_values).solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(b, nf, 1),
            Par::Seq,
            MemStack::new(&mut mem),
        );
        for (x, s) in b.iter_mut().zip(&self.scale) {
            *x *= s;
        }
        Ok(())
    }

    /// Solves `K u = f` for the full displacement `u` (m) given the full load `f` (N), with
    /// the prescribed dofs set to their values. The entries of `f` at prescribed dofs are
    /// ignored (they only enter [`ReducedSystem::reactions`]).
    pub fn solve(&self, f: &[f64]) -> Result<Vec<f64>, FemError> {
        check_load(f, self.n)?;
        let mut u = vec![0.0; self.n];
        // K_fc u_c, accumulated over the prescribed columns in order.
        let mut kfc_uc = vec![0.0; self.n];
        let cp = self.kc.symbolic().col_ptr();
        let ri = self.kc.symbolic().row_idx();
        let kv = self.kc.val();
        for (jc, &c) in self.constrained.iter().enumerate() {
            let uc = self.fixed.value(c).unwrap_or(0.0);
            u[c] = uc;
            if uc != 0.0 {
                for p in cp[jc]..cp[jc + 1] {
                    kfc_uc[ri[p]] += kv[p] * uc;
                }
            }
        }
        let mut b: Vec<f64> = self.free.iter().map(|&d| f[d] - kfc_uc[d]).collect();
        self.solve_free_in_place(&mut b)?;
        for (r, &d) in self.free.iter().enumerate() {
            u[d] = b[r];
        }
        Ok(u)
    }

    /// Reaction forces `r = K u − f` (N), full length, non-zero only at prescribed dofs: the
    /// force the supports exert on the body.
    pub fn reactions(&self, u: &[f64], f: &[f64]) -> Result<Vec<f64>, FemError> {
        if u.len() != self.n || f.len() != self.n {
            return Err(FemError::InvalidInput {
                reason: format!(
                    "reactions: u has {} and f has {} entries, expected {}",
                    u.len(),
                    f.len(),
                    self.n
                ),
            });
        }
        let mut r = vec![0.0; self.n];
        let cp = self.kc.symbolic().col_ptr();
        let ri = self.kc.symbolic().row_idx();
        let kv = self.kc.val();
        for (jc, &c) in self.constrained.iter().enumerate() {
            // K symmetric: row c of K = column c.
            let mut s = 0.0;
            for p in cp[jc]..cp[jc + 1] {
                s += kv[p] * u[ri[p]];
            }
            r[c] = s - f[c];
        }
        Ok(r)
    }
}

/// Symbolic analysis with the better of two fill-reducing orderings: faer's AMD and, when node
/// positions are known, geometric nested dissection ([`crate::ordering`]); the one with fewer
/// factor entries is kept.
fn analyse(
    kff: &SparseColMat<usize, f64>,
    free: &[usize],
    fixed: &FixedDofs,
) -> Result<SymbolicCholesky<usize>, FemError> {
    let fail = |e: faer::sparse::FaerError| FemError::InvalidInput {
        reason: format!("symbolic Cholesky analysis failed: {e:?}"),
    };
    let amd = factorize_symbolic_cholesky(
        kff.symbolic(),
        Side::Lower,
        SymmetricOrdering::Amd,
        Default::default(),
    )
    .map_err(fail)?;
    let Some(pos) = &fixed.positions else {
        return Ok(amd);
    };
    let nf = free.len();
    if nf < 3000 {
        return Ok(amd);
    }
    // Node graph of the free dofs: free node g owns reduced dofs first[g]..first[g+1].
    let dim = fixed.dim;
    let mut first = vec![0usize];
    let mut node_of = Vec::with_capacity(nf);
    let mut coords = Vec::new();
    for (r, &d) in free.iter().enumerate() {
        if r == 0 || free[r - 1] / dim != d / dim {
            if r > 0 {
                first.push(r);
            }
            coords.push(pos[d / dim]);
        }
        node_of.push(coords.len() - 1);
    }
    first.push(nf);
    let ng = coords.len();
    let cp = kff.symbolic().col_ptr();
    let ri = kff.symbolic().row_idx();
    let mut nbrs: Vec<Vec<usize>> = vec![Vec::new(); ng];
    for j in 0..nf {
        for &i in &ri[cp[j]..cp[j + 1]] {
            let (a, b) = (node_of[j], node_of[i]);
            if a != b {
                nbrs[a].push(b);
                nbrs[b].push(a);
            }
        }
    }
    let mut ptr = vec![0usize];
    let mut adj = Vec::new();
    for v in nbrs.iter_mut() {
        v.sort_unstable();
        v.dedup();
        adj.extend_from_slice(v);
        ptr.push(adj.len());
    }
    drop(nbrs);
    let node_order = crate::ordering::nested_dissection(&coords, &ptr, &adj);
    let mut fwd = Vec::with_capacity(nf);
    for &g in &node_order {
        fwd.extend(first[g]..first[g + 1]);
    }
    let mut inv = vec![0usize; nf];
    for (k, &r) in fwd.iter().enumerate() {
        inv[r] = k;
    }
    let nd = factorize_symbolic_cholesky(
        kff.symbolic(),
        Side::Lower,
        SymmetricOrdering::Custom(faer::perm::PermRef::new_checked(&fwd, &inv, nf)),
        Default::default(),
    )
    .map_err(fail)?;
    Ok(if nd.len_val() < amd.len_val() {
        nd
    } else {
        amd
    })
}

pub(crate) fn zero_stiffness(dim: usize, dof: usize) -> FemError {
    FemError::Singular {
        reason: format!(
            "node {} axis {} has no stiffness: the node belongs to no element (remove unused \
             nodes or fix it)",
            dof / dim,
            dof % dim
        ),
    }
}

/// Rigid motions left free by constraining `fixed` dofs of nodes at `pos` (2D: z = 0).
fn free_rigid_motions(dim: usize, pos: &[[f64; 3]], fixed: &[usize]) -> Vec<String> {
    use nalgebra::DMatrix;
    if pos.is_empty() {
        return Vec::new();
    }
    let n = pos.len() as f64;
    let mut c = [0.0; 3];
    for p in pos {
        for k in 0..3 {
            c[k] += p[k] / n;
        }
    }
    let size = pos
        .iter()
        .map(|p| ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2)).sqrt())
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    // Rigid modes u(p) = t + ω × p' with p' = (p − c)/size; unknowns (t, ω) (2D: t_x, t_y, ω_z).
    let nm = if dim == 3 { 6 } else { 3 };
    let mut gram = DMatrix::<f64>::zeros(nm, nm);
    for &dof in fixed {
        let node = dof / dim;
        let axis = dof % dim;
        let q: Vec<f64> = (0..3).map(|k| (pos[node][k] - c[k]) / size).collect();
        let mut row = vec![0.0; nm];
        row[axis] = 1.0;
        if dim == 3 {
            // (ω × q)_axis as coefficients of (ω_x, ω_y, ω_z).
            let w = match axis {
                0 => [0.0, q[2], -q[1]],
                1 => [-q[2], 0.0, q[0]],
                _ => [q[1], -q[0], 0.0],
            };
            row[3..6].copy_from_slice(&w);
        } else {
            row[2] = if axis == 0 { -q[1] } else { q[0] };
        }
        for i in 0..nm {
            for j in 0..nm {
                gram[(i, j)] += row[i] * row[j];
            }
        }
    }
    let eig = nalgebra::SymmetricEigen::new(gram);
    let scale = eig.eigenvalues.iter().fold(1.0f64, |a, &b| a.max(b));
    let fmt = |v: [f64; 3]| {
        let r = |x: f64| {
            let y = (x * 1e4).round() / 1e4;
            if y == 0.0 {
                0.0
            } else {
                y
            }
        };
        format!("({}, {}, {})", r(v[0]), r(v[1]), r(v[2]))
    };
    let mut out = Vec::new();
    for i in 0..nm {
        if eig.eigenvalues[i] > 1e-10 * scale {
            continue;
        }
        let v = eig.eigenvectors.column(i);
        let (t, w) = if dim == 3 {
            ([v[0], v[1], v[2]], [v[3], v[4], v[5]])
        } else {
            ([v[0], v[1], 0.0], [0.0, 0.0, v[2]])
        };
        let wn = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
        let tn = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
        if wn < 1e-6 * tn.max(1e-300) || wn < 1e-9 {
            out.push(format!(
                "translation along {}",
                fmt([t[0] / tn, t[1] / tn, t[2] / tn])
            ));
        } else {
            // Orient the axis so that its largest component is positive.
            let big = (0..3).fold(0, |b, k| if w[k].abs() > w[b].abs() { k } else { b });
            let sgn = w[big].signum();
            let a = [sgn * w[0] / wn, sgn * w[1] / wn, sgn * w[2] / wn];
            // Axis point q' = (ω × t)/|ω|² (scaled coordinates), back to metres.
            let wxt = [
                w[1] * t[2] - w[2] * t[1],
                w[2] * t[0] - w[0] * t[2],
                w[0] * t[1] - w[1] * t[0],
            ];
            let p = [
                c[0] + size * wxt[0] / (wn * wn),
                c[1] + size * wxt[1] / (wn * wn),
                c[2] + size * wxt[2] / (wn * wn),
            ];
            out.push(format!("rotation about axis {} through {}", fmt(a), fmt(p)));
        }
    }
    out
}

/// Parallelism of the numeric factorization: the rayon pool unless `SOFTGRASP_SEQ_FACTOR=1`
/// (see the module doc on determinism).
fn factor_par() -> Par {
    if std::env::var("SOFTGRASP_SEQ_FACTOR").is_ok_and(|v| v == "1") {
        Par::Seq
    } else {
        Par::rayon(0)
    }
}
