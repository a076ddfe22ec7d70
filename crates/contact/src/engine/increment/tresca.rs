//! A convex start for the increment's semismooth Newton: Coulomb friction as the fixed point
//! of Tresca problems (Panagiotopoulos' iteration), each a second-order cone program.
//!
//! The Alart–Curnier Newton with its line search on `½ |Φ|²` stalls at local minima of the
//! merit function where a node sits at a cone's edge and its neighbours' modes decide its
//! own (seen: the C ↔ D cycle of an orange squeeze, merit stalled at 1e-2 of the force scale
//! for every increment length and augmentation). Coulomb's law is not the optimality
//! condition of any convex problem, but with the slip bound of each node *given*,
//! `|r_t| ≤ s_a` (Tresca's law), the increment is: with the gap linearized at the iterate,
//!
//! ```text
//! min ½ Rᵀ M R + qᵀ R   s.t.  R_a·n_a ≥ 0,  |T_a R_a| ≤ s_a,  Nᵀ (F_ext + R) = 0
//! ```
//!
//! whose KKT conditions are exactly non-penetration ⟂ normal force, stick inside the ball and
//! slip on it opposite to the slip (maximum dissipation), and equilibrium (its multiplier is
//! the rigid amplitude α). `M` is the compliance of the contact nodes (positive definite), so
//! each problem has one solution, whatever the modes: no local minimum, no pivoting.
//! Iterating `s_a ← μ r_n,a` (and re-linearizing the geometry at the new positions), from the
//! normal forces of the same program on Coulomb's cones themselves (the associated law, which
//! needs no start forces and is feasible wherever the cones can balance the load), converges
//! for small enough μ and in practice well beyond; its limit solves the Alart–Curnier
//! equations, whose Newton then polishes it on the exact geometry. Cone programs by Clarabel
//! (interior point, the conic solver of the rigid-grasp crate).
//!
//! References: P. D. Panagiotopoulos, *A nonlinear programming approach to the unilateral
//! contact- and friction-boundary value problem* (1975); V. Acary, F. Cadoux, C. Lemaréchal,
//! J. Malick, *A formulation of the linear discrete Coulomb friction problem via convex
//! optimization*, ZAMM 91 (2011).

use super::*;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

/// Fixed-point iterations at most of the increment's start (each one cone program).
pub(super) const MAX_ITERATIONS: usize = 60;

/// How the Tresca fixed point ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum ConeStart {
    /// The bounds settled: `z` holds the limit.
    Settled,
    /// The iterations ran out: `z` holds the last iterate.
    Unsettled,
    /// A cone program has no solution; `first`: the first, on Coulomb's cones themselves —
    /// a certificate that no forces inside the friction cones of the contact nodes balance
    /// the increment's load (with the gaps linearized at the start).
    Infeasible { first: bool },
    /// The solver stopped for any other reason (or there are no contact nodes).
    Failed,
}

impl<const D: usize> Engine<D> {
    /// Whether Coulomb's cones of the contact nodes of the increment of length `h` from `s0`
    /// cannot balance its load (the first cone program of the Tresca fixed point is
    /// infeasible): no equilibrium at the target, whatever the modes.
    pub(in crate::engine) fn cones_cannot_balance(
        &self,
        s0: &State<D>,
        stage: &Stage<D>,
        h: f64,
        ws: &mut Workspace,
    ) -> bool {
        let Setup {
            target,
            u_ext,
            f_ext,
            fs,
            nodes,
            mut z,
            ..
        } = self.increment_setup(s0, stage, h);
        let mblk = self.contact_blocks(&nodes);
        let r = self.tresca_start(&nodes, &mut z, &u_ext, &f_ext, &target, &mblk, fs, 1, ws);
        r == ConeStart::Infeasible { first: true }
    }

    /// Replaces the increment unknowns `z` (forces of `nodes`, then rigid amplitudes) by the
    /// limit of the Tresca fixed point started from them (its last iterate after
    /// `max_iterations` cone programs); `z` unchanged when a program fails.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn tresca_start(
        &self,
        nodes: &[Node<D>],
        z: &mut [f64],
        u_ext: &[f64],
        f_ext: &[f64],
        target: &State<D>,
        mblk: &[SMatrix<f64, D, D>],
        fs: f64,
        max_iterations: usize,
        ws: &mut Workspace,
    ) -> ConeStart {
        let np = nodes.len();
        let nr = self.body.n_modes();
        let na = D * np;
        if np == 0 {
            return ConeStart::Failed;
        }
        // Scales: forces by fs, compliances by the largest diagonal entry.
        let ms = (0..np)
            .flat_map(|i| (0..D).map(move |d| (i, d)))
            .fold(0.0f64, |m, (i, d)| m.max(mblk[i * np + i][(d, d)]));
        if !(ms > 0.0 && fs > 0.0) {
            return ConeStart::Failed;
        }
        let nmode = |a: usize, d: usize, q: usize| {
            self.body.dof[a][d].map_or(0.0, |p| self.body.modes[(p, q)])
        };
        // Constant part of the node positions: x0 + (M F_ext)_a.
        let base: Vec<SVector<f64, D>> = nodes
            .iter()
            .map(|nd| self.body.x0[nd.a] + self.body.node_vec(u_ext, nd.a))
            .collect();
        let position = |z: &[f64], i: usize| {
            let mut x = base[i];
            for j in 0..np {
                x += mblk[i * np + j] * SVector::<f64, D>::from_fn(|d, _| z[D * j + d]);
            }
            for q in 0..nr {
                for d in 0..D {
                    x[d] += nmode(nodes[i].a, d, q) * z[na + q];
                }
            }
            x
        };
        // P = M / ms (upper triangle), constant over the iterations.
        let (mut pi, mut pj, mut pv) = (vec![], vec![], vec![]);
        for i in 0..np {
            for j in i..np {
                let blk = mblk[i * np + j];
                for d in 0..D {
                    for e in 0..D {
                        let (r, c) = (D * i + d, D * j + e);
                        if r <= c && blk[(d, e)] != 0.0 {
                            pi.push(r);
                            pj.push(c);
                            pv.push(blk[(d, e)] / ms);
                        }
                    }
                }
            }
        }
        let p = CscMatrix::new_from_triplets(na, na, pi, pj, pv);
        let settings = DefaultSettings {
            verbose: false,
            tol_feas: 1e-11,
            tol_gap_abs: 1e-11,
            tol_gap_rel: 1e-11,
            max_iter: 100,
            max_threads: 1,
            ..DefaultSettings::default()
        };
        // Right-hand side of the equilibrium rows, −Nᵀ F_ext / fs (the same in every program).
        let eq_rhs: Vec<f64> = (0..nr)
            .map(|qm| {
                let load: f64 = (0..self.body.m)
                    .map(|p| self.body.modes[(p, qm)] * f_ext[p])
                    .sum();
                -load / fs
            })
            .collect();
        let mut zc = z.to_vec();
        let mut bounds: Option<Vec<f64>> = None;
        for it in 0..max_iterations {
            // Geometry at the iterate: normal, gap and tangent basis per node.
            let mut q = vec![0.0; na];
            let (mut ai, mut aj, mut av) = (vec![], vec![], vec![]);
            let mut b: Vec<f64> = Vec::new();
            let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
            let mut row = 0usize;
            // Equilibrium rows Nᵀ R = −Nᵀ F_ext (scaled by fs).
            for qm in 0..nr {
                for (j, nj) in nodes.iter().enumerate() {
                    for e in 0..D {
                        let v = nmode(nj.a, e, qm);
                        if v != 0.0 {
                            ai.push(row);
                            aj.push(D * j + e);
                            av.push(v);
                        }
                    }
                }
                b.push(eq_rhs[qm]);
                row += 1;
            }
            let mut zero_rows = nr;
            // A force component on a fixed dof is zero (the support carries it), and a node
            // off a bounded plane's extent carries none.
            let mut normals = Vec::with_capacity(np);
            let mut slip_bound = vec![0.0; np];
            for (i, nd) in nodes.iter().enumerate() {
                let o = &self.obstacles[nd.k];
                let off = target.offsets[nd.k];
                let x = position(&zc, i);
                let gap = o.gap(&x, &off);
                let n = o.normal(&x, &off);
                normals.push(n);
                // (the first program's "bound" is μ itself: it enters the cone's rows)
                slip_bound[i] = match &bounds {
                    Some(s) => s[i],
                    None => o.friction,
                };
                for d in 0..D {
                    if self.body.dof[nd.a][d].is_none() || gap.is_none() {
                        ai.push(row);
                        aj.push(D * i + d);
                        av.push(1.0);
                        b.push(0.0);
                        row += 1;
                        zero_rows += 1;
                    }
                }
                // q_a = x_a(R = 0, α = 0) − n nᵀ x* + n g* − T (offset + rel0).
                let g = gap.unwrap_or(0.0);
                let tp = SMatrix::<f64, D, D>::identity() - n * n.transpose();
                let qa = base[i] - n * n.dot(&x) + n * g - tp * (off + nd.rel0);
                for d in 0..D {
                    q[D * i + d] = qa[d] / (fs * ms);
                }
            }
            cones.push(SupportedConeT::ZeroConeT(zero_rows));
            // The first program has Coulomb's cones themselves, `|T R_a| ≤ μ R_a·n` (the
            // associated law: always feasible where the cones can balance the load, whatever
            // the start forces); the next ones the Tresca balls of the last normal forces.
            let first = bounds.is_none();
            let frictional: Vec<bool> = (0..np)
                .map(|i| {
                    if first {
                        slip_bound[i] > 0.0
                    } else {
                        slip_bound[i] > 1e-14 * fs
                    }
                })
                .collect();
            // Frictionless (or zero-bound) tangential components: equalities as well.
            let tangents: Vec<Vec<SVector<f64, D>>> = normals.iter().map(tangent_basis).collect();
            // One row `scale · vᵀ R_i = rhs` of node i's block.
            let mut node_row = |i: usize, v: &SVector<f64, D>, scale: f64, rhs: f64| {
                for d in 0..D {
                    if v[d] != 0.0 {
                        ai.push(row);
                        aj.push(D * i + d);
                        av.push(scale * v[d]);
                    }
                }
                b.push(rhs);
                row += 1;
            };
            let mut extra_zero = 0;
            for i in 0..np {
                if !frictional[i] {
                    for t in &tangents[i] {
                        node_row(i, t, 1.0, 0.0);
                        extra_zero += 1;
                    }
                }
            }
            if extra_zero > 0 {
                cones.push(SupportedConeT::ZeroConeT(extra_zero));
            }
            // Normal forces: s = R·n ≥ 0.
            for (i, n) in normals.iter().enumerate() {
                node_row(i, n, -1.0, 0.0);
            }
            cones.push(SupportedConeT::NonnegativeConeT(np));
            // Tresca balls (s_a, T R_a), or the cones (μ R_a·n, T R_a), second-order cones.
            for i in 0..np {
                if !frictional[i] {
                    continue;
                }
                if first {
                    node_row(i, &normals[i], -slip_bound[i], 0.0);
                } else {
                    node_row(i, &SVector::zeros(), 0.0, slip_bound[i] / fs);
                }
                for t in &tangents[i] {
                    node_row(i, t, -1.0, 0.0);
                }
                cones.push(SupportedConeT::SecondOrderConeT(D));
            }
            let a = CscMatrix::new_from_triplets(row, na, ai, aj, av);
            let Ok(mut solver) = DefaultSolver::new(&p, &q, &a, &b, &cones, settings.clone())
            else {
                return ConeStart::Failed;
            };
            solver.solve();
            let sol = &solver.solution;
            ws.solves += 1;
            if !matches!(
                sol.status,
                SolverStatus::Solved | SolverStatus::AlmostSolved
            ) {
                if self.settings.trace {
                    ws.trace.push(format!(
                        "   Tresca start: iteration {it}: cone program {:?}",
                        sol.status
                    ));
                }
                return match sol.status {
                    SolverStatus::PrimalInfeasible => ConeStart::Infeasible { first: it == 0 },
                    _ => ConeStart::Failed,
                };
            }
            for k in 0..na {
                zc[k] = fs * sol.x[k];
            }
            for qm in 0..nr {
                zc[na + qm] = fs * ms * sol.z[qm];
            }
            // New bounds μ r_n at the new positions; the fixed point when they stay.
            let new: Vec<f64> = nodes
                .iter()
                .enumerate()
                .map(|(i, nd)| {
                    let o = &self.obstacles[nd.k];
                    let x = position(&zc, i);
                    let n = o.normal(&x, &target.offsets[nd.k]);
                    let r = SVector::<f64, D>::from_fn(|d, _| zc[D * i + d]);
                    o.friction * r.dot(&n).max(0.0)
                })
                .collect();
            let change = if first {
                f64::INFINITY
            } else {
                new.iter()
                    .zip(&slip_bound)
                    .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
            };
            if self.settings.trace {
                ws.trace.push(format!(
                    "   Tresca start: iteration {it}: {} IP iterations, bound change {:.2e} of {fs:.2e}",
                    sol.iterations, change
                ));
            }
            bounds = Some(new);
            // The Newton polishes the rest (it converges quadratically this close).
            if change <= 1e-8 * fs {
                z.copy_from_slice(&zc);
                return ConeStart::Settled;
            }
        }
        // Unsettled (slow contraction at a large μ): the last iterate is still the better
        // start; the Newton decides.
        z.copy_from_slice(&zc);
        ConeStart::Unsettled
    }
}

/// An orthonormal basis of the plane normal to the unit vector `n` (D − 1 vectors).
fn tangent_basis<const D: usize>(n: &SVector<f64, D>) -> Vec<SVector<f64, D>> {
    if D == 2 {
        let mut t = SVector::<f64, D>::zeros();
        t[0] = -n[1];
        t[1] = n[0];
        return vec![t];
    }
    // The coordinate axis least aligned with n, orthogonalized.
    let mut k = 0;
    for d in 1..D {
        if n[d].abs() < n[k].abs() {
            k = d;
        }
    }
    let mut e = SVector::<f64, D>::zeros();
    e[k] = 1.0;
    let t1 = (e - n * n.dot(&e)).normalize();
    let mut t2 = SVector::<f64, D>::zeros();
    // t2 = n × t1 (D = 3).
    t2[0] = n[1] * t1[2] - n[2] * t1[1];
    t2[1] = n[2] * t1[0] - n[0] * t1[2];
    t2[2] = n[0] * t1[1] - n[1] * t1[0];
    vec![t1, t2]
}
