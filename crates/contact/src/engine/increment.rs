//! Incremental steps: the frictional contact problem over one finite step, solved for all
//! contacts at once (simultaneous mode determination).
//!
//! The event-driven stepper decides modes one node at a time on the *rates*. Frictional rate
//! problems are not P-matrix problems, so a greedy pivoting rule can cycle where no mode of a
//! node is consistent given the others (the C ↔ D cycle of a node at the cone's edge, a slip
//! that reverses for every positive step). Where it does, the engine takes one *increment*
//! instead: the quasi-static problem from the accepted state `s0` to the target
//! `(λ + h λ̇, β + h β̇, offsets + h v)` with the modes as unknowns — the backward-Euler step of
//! every implicit FE contact code. Per contact node `a` with force `r` (normal `n`, tangent
//! projector `T` at the end position, gap `g`, relative tangential slip `w` over the step) the
//! Alart–Curnier equations
//!
//! ```text
//! Φ_n = r·n − max(0, r·n − c g)                      (gap ≥ 0 ⟂ r·n ≥ 0)
//! Φ_t = T r − P_{B(μ max(0, r·n − c g))}(T r − c w)   (stick inside the cone, slip on it
//!                                                      opposite to w: maximum dissipation)
//! ```
//!
//! with the body's equilibrium through the condensed compliance, `x = x₀ + M (F_ext + R) +
//! N α`, `Nᵀ (F_ext + R) = 0` (floating body), are solved by a semismooth Newton (generalized
//! Jacobian; geometry of the spheres re-evaluated at each iterate, its curvature left out of
//! the Jacobian) with an Armijo line search on `½ |Φ|²`, warm-started from `s0`. `c` is the
//! node's own stiffness `D / tr M_aa`, so both halves of each equation are forces. The modes
//! are read off the solution (free: `r = 0`; stick: strictly inside the cone; slip: on it), the
//! changes against `s0` are logged as events at the end of the increment, and the end state
//! meets the same invariants as an event-driven one (equilibrium, cones, non-penetration); the
//! work and dissipation are integrated by the trapezoidal rule over the increment, the only
//! approximation (its energy-balance error is reported in the invariants like any other).
//!
//! Why by hand: this is a small dense semismooth Newton on the engine's own condensed data
//! (the compliance blocks of the contact nodes); no crate offers Alart–Curnier on it.
use super::*;
use nalgebra::SMatrix;

mod tresca;

/// One contact node of an increment: candidate, obstacle, and the start of its relative path.
struct Node<const D: usize> {
    a: usize,
    k: usize,
    /// Node position relative to the obstacle at the start (`x_a − offset_k`).
    rel0: SVector<f64, D>,
    /// Augmentation stiffness `c` (N/m).
    c: f64,
    /// Branch of the first Newton iterations: the start state's mode (a touching free node
    /// as sticking), so that the Newton starts from the fixed-mode solution.
    guess: Branch,
}

/// Branch of a node's Alart–Curnier function at an iterate.
#[derive(Clone, Copy, PartialEq, Debug)]
enum Branch {
    Free,
    Stick,
    Slip,
}

/// Residual of the increment equations at one iterate, with what the Jacobian needs.
#[derive(Clone)]
struct Eval<const D: usize> {
    phi: Vec<f64>,
    /// Per node: (A, B) of `dΦ_a = A dr_a + B dx_a`, and the branch.
    blocks: Vec<(SMatrix<f64, D, D>, SMatrix<f64, D, D>, Branch)>,
    /// Per node: unit slip direction (slip branch).
    slip: Vec<SVector<f64, D>>,
}

/// Why an increment has no solution.
#[derive(Debug, Clone, Copy)]
pub(super) enum Stall {
    /// The Newton stalled at this residual. `unbalanced`: the equilibrium rows carry the
    /// larger part of it, or the Jacobian is singular (a mechanism: a rigid motion no contact
    /// resists, e.g. a body turning in its grip), i.e. the contacts cannot balance the load.
    /// Where such a residual shrinks in proportion to the increment, the start state is a
    /// limit point of the path.
    Stalled { residual: f64, unbalanced: bool },
    /// Any other failure to converge.
    Diverged,
}

/// A successful increment: the end state and the mode changes logged against the start.
pub(super) struct Increment<const D: usize> {
    pub state: State<D>,
    pub events: Vec<Event>,
}

/// The data of one increment (see [`Engine::increment_setup`]).
struct Setup<const D: usize> {
    target: State<D>,
    u_ext: Vec<f64>,
    f_ext: Vec<f64>,
    fs: f64,
    nodes: Vec<Node<D>>,
    in_set: Vec<bool>,
    z: Vec<f64>,
}

impl<const D: usize> Engine<D> {
    /// Runs `stage` from `st` as `n` equal finite increments, each with every contact's mode
    /// an unknown (no event location: events are logged at the end of the increment in which
    /// they happen). An independent, first-order path for cross-checks of the event-driven
    /// [`Engine::run_stage`], which falls back on the same increments only where it finds no
    /// consistent mode set. Ends `Stopped` on gross slip of a stop group, `CorrectorFailed`
    /// where an increment does not converge.
    pub fn run_stage_incremental(
        &self,
        st: &mut State<D>,
        stage: &Stage<D>,
        n: usize,
    ) -> StageResult<D> {
        let mut events = Vec::new();
        let mut ws = Workspace::default();
        let mut states = Vec::new();
        let mut worst = self.invariants(st);
        let h = stage.length.max(0.0) / n.max(1) as f64;
        let mut status = Status::Completed;
        let mut done = 0;
        for _ in 0..n.max(1) {
            if h == 0.0 {
                break;
            }
            match self.increment(st, stage, h, &mut ws) {
                Ok(inc) => {
                    let had = !inc.events.is_empty();
                    events.extend(inc.events);
                    *st = inc.state;
                    done += 1;
                    worst = worst_of(worst, self.invariants(st));
                    if self.settings.record_states && had {
                        states.push(st.clone());
                    }
                    if let Some(s) = self.gross_slip(st, stage) {
                        status = s;
                        break;
                    }
                }
                Err(_) => {
                    status = Status::CorrectorFailed { param: st.param };
                    break;
                }
            }
        }
        StageResult {
            status,
            events,
            segments: done,
            solves: ws.solves,
            worst,
            homotopy_fallbacks: 0,
            homotopy_failures: 0,
            increments: done,
            states,
            trace: std::mem::take(&mut ws.trace),
        }
    }

    /// Solves the increment of length `h` from `s0` along `stage` with every contact's mode
    /// free to change; `None` when the Newton does not converge.
    pub(super) fn increment(
        &self,
        s0: &State<D>,
        stage: &Stage<D>,
        h: f64,
        ws: &mut Workspace,
    ) -> Result<Increment<D>, Stall> {
        let Setup {
            mut target,
            u_ext,
            f_ext,
            fs,
            mut nodes,
            mut in_set,
            mut z,
        } = self.increment_setup(s0, stage, h);
        let node_c = |a: usize| self.node_stiffness(a);
        let mut first_stall: Option<Stall> = None;
        for _round in 0..6 {
            // The solution set of the Alart–Curnier equations does not depend on the
            // augmentation c, but their kinks do: a Newton stalled at one is retried with c
            // ten times larger and smaller.
            let z_start = z.clone();
            let mut outcome = Err(Stall::Diverged);
            // Where the Newton stalls from the start state, it starts again from the Tresca
            // fixed point (a convex start, module `tresca`), then at other augmentations.
            for (cf, convex) in [(1.0, false), (1.0, true), (10.0, false), (0.1, false)] {
                for nd in nodes.iter_mut() {
                    nd.c = cf * node_c(nd.a);
                }
                z.clone_from(&z_start);
                outcome =
                    self.increment_newton(&nodes, &mut z, &u_ext, &f_ext, &target, fs, convex, ws);
                if outcome.is_ok() {
                    break;
                }
                if cf == 1.0 && !convex {
                    first_stall = outcome.as_ref().err().copied();
                }
            }
            let sol = match outcome {
                Ok(sol) => sol,
                // The stall reported is the one at the natural augmentation.
                Err(e) => return Err(first_stall.unwrap_or(e)),
            };
            // Full displacement; free candidates outside the set must not penetrate.
            let u = self.increment_u(&nodes, &z, &u_ext);
            target.u = u;
            let mut added = false;
            for a in 0..s0.contacts.len() {
                if in_set[a] {
                    continue;
                }
                let x = self.position(&target, a);
                if let Some(k) = self.nearest_obstacle(&target, &x, 0.0) {
                    in_set[a] = true;
                    nodes.push(Node {
                        a,
                        k,
                        rel0: self.position(s0, a) - s0.offsets[k],
                        c: node_c(a),
                        guess: Branch::Free,
                    });
                    let at = D * (nodes.len() - 1);
                    for _ in 0..D {
                        z.insert(at, 0.0);
                    }
                    added = true;
                }
            }
            if added {
                continue;
            }
            // Read the modes off the solution and log their changes.
            let mut events = Vec::new();
            for (i, nd) in nodes.iter().enumerate() {
                let a = nd.a;
                let r = SVector::<f64, D>::from_fn(|d, _| z[D * i + d]);
                let old = s0.contacts[a].mode;
                let c = &mut target.contacts[a];
                match sol.blocks[i].2 {
                    Branch::Free => {
                        c.mode = Mode::Free;
                        c.force = SVector::zeros();
                        c.slip_dir = SVector::zeros();
                    }
                    Branch::Stick => {
                        c.mode = Mode::Stick { obstacle: nd.k };
                        c.force = r;
                        c.slip_dir = SVector::zeros();
                    }
                    Branch::Slip => {
                        c.mode = Mode::Slip { obstacle: nd.k };
                        c.force = r;
                        c.slip_dir = sol.slip[i];
                    }
                }
                let new = target.contacts[a].mode;
                let kind = match (old, new) {
                    (Mode::Free, Mode::Free) => None,
                    (Mode::Free, _) => Some(EventKind::A),
                    (_, Mode::Free) => Some(EventKind::B),
                    (Mode::Stick { .. }, Mode::Slip { .. }) => Some(EventKind::C),
                    (Mode::Slip { .. }, Mode::Stick { .. }) => Some(EventKind::D),
                    _ => None,
                };
                if let Some(kind) = kind {
                    events.push(self.event(&target, kind, a, nd.k));
                }
            }
            // A stick node keeps its anchor; re-anchor it where the step moved it (round-off).
            for nd in &nodes {
                if let Mode::Stick { obstacle: k } = target.contacts[nd.a].mode {
                    target.contacts[nd.a].anchor =
                        self.body.node_vec(&target.u, nd.a) - target.offsets[k];
                }
            }
            self.accumulate(s0, None, &mut target);
            // Energy the increment released beyond its trapezoidal path work (a snap where no
            // quasi-static continuation exists; round-off on a smooth path).
            let work =
                |e: &Energy| e.obstacle_work.iter().sum::<f64>() + e.load_work + e.extra_work;
            let defect = (work(&target.energy) - work(&s0.energy))
                - (self.strain_energy(&target) - self.strain_energy(s0))
                - (target.energy.dissipation - s0.energy.dissipation);
            target.energy.snap_dissipation += defect;
            let inv = self.invariants(&target);
            if !(inv.equilibrium <= 1e-9
                && inv.resultant <= 1e-9
                && inv.cone <= 1e-9
                && inv.penetration <= 1e-9)
            {
                if self.settings.trace {
                    ws.trace.push(format!(
                        "   increment h = {h:e}: end state off the invariants {inv:?}"
                    ));
                }
                return Err(Stall::Diverged);
            }
            // A negative defect is energy the trapezoidal rule created, never physics (a
            // snap only releases energy): its error is O(h³), so an increment that adds more
            // than 1e-7 of the run's energy scale to the balance error (a tenth of the SPEC
            // bound, 1e-6, for the whole run) is retried shorter. Seen: an increment with two
            // mode changes inside it on a slipping fingertip, −1.3e-7 J, took a squeeze's
            // balance from 1e-9 to 4.6e-6.
            if let Some(e0) = self.energy_error_grows(s0, inv.energy) {
                if self.settings.trace {
                    ws.trace.push(format!(
                        "   increment h = {h:e}: energy defect {defect:e} J takes the balance from {e0:.2e} to {:.2e}",
                        inv.energy
                    ));
                }
                return Err(Stall::Diverged);
            }
            return Ok(Increment {
                state: target,
                events,
            });
        }
        Err(Stall::Diverged)
    }

    /// The data of an increment of length `h` from `s0`: the target state (drives advanced),
    /// the external load and its displacement, the force scale, the contact nodes (the active
    /// ones and the free ones within reach of an obstacle) and the start of the unknowns (the
    /// start state's forces and rigid amplitudes).
    fn increment_setup(&self, s0: &State<D>, stage: &Stage<D>, h: f64) -> Setup<D> {
        let m = self.body.m;
        let nr = self.body.n_modes();
        let target = self.advanced(s0, stage, h);
        // External load and its displacement M F_ext.
        let me = self.minv_vec(&s0.extra_load);
        let f_ext: Vec<f64> = (0..m)
            .map(|p| target.lambda * self.body.fhat[p] + target.extra_factor * s0.extra_load[p])
            .collect();
        let u_ext: Vec<f64> = (0..m)
            .map(|p| target.lambda * self.body.minv_fhat[p] + target.extra_factor * me[p])
            .collect();
        let mut fs = self.force_scale(s0);
        for v in &f_ext {
            fs = fs.max(v.abs());
        }
        let mut reach: f64 = 1e-4 * self.length_scale;
        for k in 0..self.obstacles.len() {
            reach = reach.max(4.0 * (self.vel(stage, k) * h).norm());
        }
        let mut nodes: Vec<Node<D>> = Vec::new();
        let mut in_set = vec![false; s0.contacts.len()];
        for (a, c) in s0.contacts.iter().enumerate() {
            let k = match c.mode.obstacle() {
                Some(k) => Some(k),
                None => self.nearest_obstacle(&target, &self.position(s0, a), reach),
            };
            if let Some(k) = k {
                in_set[a] = true;
                let x = self.position(s0, a);
                let touching = self.obstacles[k]
                    .gap(&x, &target.offsets[k])
                    .is_some_and(|g| g <= 10.0 * self.gap_tol);
                let guess = match c.mode {
                    Mode::Stick { .. } => Branch::Stick,
                    Mode::Slip { .. } => Branch::Slip,
                    Mode::Free if touching && self.obstacles[k].friction > 0.0 => Branch::Stick,
                    Mode::Free if touching => Branch::Slip,
                    Mode::Free => Branch::Free,
                };
                nodes.push(Node {
                    a,
                    k,
                    rel0: x - s0.offsets[k],
                    c: self.node_stiffness(a),
                    guess,
                });
            }
        }
        // Unknowns: the forces of the contact nodes, then the rigid amplitudes.
        let mut z: Vec<f64> = Vec::new();
        for nd in &nodes {
            z.extend(s0.contacts[nd.a].force.iter());
        }
        // α of the start: u = M F + N α with Nᵀ M F = 0 for an equilibrated F (N orthonormal).
        for q in 0..nr {
            z.push((0..m).map(|p| self.body.modes[(p, q)] * s0.u[p]).sum());
        }
        Setup {
            target,
            u_ext,
            f_ext,
            fs,
            nodes,
            in_set,
            z,
        }
    }

    /// Augmentation stiffness of candidate `a`: its dofs over the trace of its compliance
    /// block (N/m).
    fn node_stiffness(&self, a: usize) -> f64 {
        let mut tr = 0.0;
        let mut nd = 0;
        for p in self.body.dof[a].iter().flatten() {
            tr += self.body.minv[(*p, *p)];
            nd += 1;
        }
        nd.max(1) as f64 / tr.max(1e-300)
    }

    /// Compliance blocks `M_ab` of the contact nodes (row-major, `np × np` blocks).
    fn contact_blocks(&self, nodes: &[Node<D>]) -> Vec<SMatrix<f64, D, D>> {
        let np = nodes.len();
        let mut mblk = vec![SMatrix::<f64, D, D>::zeros(); np * np];
        for (i, ni) in nodes.iter().enumerate() {
            for (j, nj) in nodes.iter().enumerate() {
                mblk[i * np + j] = SMatrix::<f64, D, D>::from_fn(|d, e| {
                    match (self.body.dof[ni.a][d], self.body.dof[nj.a][e]) {
                        (Some(p), Some(q)) => self.body.minv[(p, q)],
                        _ => 0.0,
                    }
                });
            }
        }
        mblk
    }

    /// The enabled obstacle with the smallest gap ≤ `reach` at position `x` (target offsets).
    fn nearest_obstacle(&self, st: &State<D>, x: &SVector<f64, D>, reach: f64) -> Option<usize> {
        let mut best: Option<(f64, usize)> = None;
        for (k, o) in self.obstacles.iter().enumerate() {
            if !st.enabled[k] {
                continue;
            }
            if let Some(g) = o.gap(x, &st.offsets[k]) {
                let lim = if reach > 0.0 { reach } else { -self.gap_tol };
                if g <= lim && best.map_or(true, |(b, _)| g < b) {
                    best = Some((g, k));
                }
            }
        }
        best.map(|(_, k)| k)
    }

    /// `u = M (F_ext + R) + N α` on all condensed dofs.
    fn increment_u(&self, nodes: &[Node<D>], z: &[f64], u_ext: &[f64]) -> Vec<f64> {
        let m = self.body.m;
        let mut rv = vec![0.0; m];
        for (i, nd) in nodes.iter().enumerate() {
            for d in 0..D {
                if let Some(p) = self.body.dof[nd.a][d] {
                    rv[p] += z[D * i + d];
                }
            }
        }
        let mr = self.minv_vec(&rv);
        let na = D * nodes.len();
        let mut u: Vec<f64> = (0..m).map(|p| u_ext[p] + mr[p]).collect();
        for q in 0..self.body.n_modes() {
            for (p, up) in u.iter_mut().enumerate() {
                *up += self.body.modes[(p, q)] * z[na + q];
            }
        }
        u
    }

    /// The increment equations at `z` (positions of the contact nodes from the compliance).
    fn increment_eval(
        &self,
        nodes: &[Node<D>],
        z: &[f64],
        u_ext: &[f64],
        f_ext: &[f64],
        target: &State<D>,
        mblk: &[SMatrix<f64, D, D>],
        forced: bool,
    ) -> Eval<D> {
        let np = nodes.len();
        let nr = self.body.n_modes();
        let na = D * np;
        let mut phi = vec![0.0; na + nr];
        let mut blocks = Vec::with_capacity(np);
        let mut slip = vec![SVector::<f64, D>::zeros(); np];
        let eye = SMatrix::<f64, D, D>::identity();
        // Force of each node, and the equilibrium rows Nᵀ (F_ext + R).
        let force = |i: usize| SVector::<f64, D>::from_fn(|d, _| z[D * i + d]);
        for q in 0..nr {
            let mut acc: f64 = (0..self.body.m)
                .map(|p| self.body.modes[(p, q)] * f_ext[p])
                .sum();
            for (i, nd) in nodes.iter().enumerate() {
                for d in 0..D {
                    if let Some(p) = self.body.dof[nd.a][d] {
                        acc += self.body.modes[(p, q)] * z[D * i + d];
                    }
                }
            }
            phi[na + q] = acc;
        }
        for (i, nd) in nodes.iter().enumerate() {
            let a = nd.a;
            // Position: x0 + (M F_ext)_a + Σ_b M_ab r_b + N_a α.
            let mut x = self.body.x0[a] + self.body.node_vec(u_ext, a);
            for j in 0..np {
                x += mblk[i * np + j] * force(j);
            }
            for q in 0..nr {
                for d in 0..D {
                    if let Some(p) = self.body.dof[a][d] {
                        x[d] += self.body.modes[(p, q)] * z[na + q];
                    }
                }
            }
            let o = &self.obstacles[nd.k];
            let off = target.offsets[nd.k];
            let n = o.normal(&x, &off);
            let g = o.gap(&x, &off).unwrap_or(f64::INFINITY);
            let tp = eye - n * n.transpose();
            let w = tp * ((x - off) - nd.rel0);
            let r = force(i);
            let c = nd.c;
            let mu = o.friction;
            let zn = r.dot(&n) - c * g;
            // Curvature of the obstacle surface, dn/dx (zero for planes).
            let kmat = match &o.shape {
                crate::obstacle::Shape::Sphere { center, .. } => {
                    let y = (x - center - off).norm();
                    if y > 0.0 {
                        tp / y
                    } else {
                        SMatrix::zeros()
                    }
                }
                _ => SMatrix::zeros(),
            };
            let contact = if forced {
                nd.guess != Branch::Free
            } else {
                zn > 0.0
            };
            let (phia, am, bm, branch) = if !contact {
                // Free: Φ = n (r·n) + T r = r.
                (r, eye, SMatrix::<f64, D, D>::zeros(), Branch::Free)
            } else {
                // Contact: Φ_n = c g, d(n Φ_n) = c n nᵀ dx + Φ_n K dx.
                let phin = c * g;
                let mut am = SMatrix::<f64, D, D>::zeros();
                let mut bm = n * n.transpose() * c + kmat * phin;
                let v = (x - off) - nd.rel0;
                let rt = tp * r;
                // d(T r)/dx and d(T v)/dx with dT·y = −(n·y) K dx − n (yᵀ K dx).
                let d_rt = -(kmat * r.dot(&n)) - n * (r.transpose() * kmat);
                let d_w = tp - kmat * n.dot(&v) - n * (v.transpose() * kmat);
                let zt = rt - w * c;
                let s = mu * zn.max(0.0);
                let znorm = zt.norm();
                let stick = if forced {
                    nd.guess == Branch::Stick
                } else {
                    s > 0.0 && znorm <= s
                };
                let (phit, branch) = if stick {
                    bm += d_w * c;
                    (w * c, Branch::Stick)
                } else {
                    let zh = if znorm > 0.0 {
                        zt / znorm
                    } else {
                        SVector::zeros()
                    };
                    let kappa = if znorm > 0.0 { s / znorm } else { 0.0 };
                    let q = eye - zh * zh.transpose();
                    am += tp - q * tp * kappa;
                    bm += d_rt - q * (d_rt - d_w * c) * kappa;
                    if zn > 0.0 {
                        am -= zh * n.transpose() * mu;
                        bm -= zh * (r.transpose() * kmat - n.transpose() * c) * mu;
                    }
                    slip[i] = if znorm > 0.0 {
                        -zh
                    } else if w.norm() > 0.0 {
                        w.normalize()
                    } else {
                        SVector::zeros()
                    };
                    (rt - zh * s, Branch::Slip)
                };
                (n * phin + phit, am, bm, branch)
            };
            let (mut phia, mut am, mut bm) = (phia, am, bm);
            // A force component on a fixed dof is carried by the support (zero in the
            // contact force, as in the event-driven engine): its row says so.
            for d in 0..D {
                if self.body.dof[a][d].is_none() {
                    phia[d] = r[d];
                    for e in 0..D {
                        am[(d, e)] = if d == e { 1.0 } else { 0.0 };
                        bm[(d, e)] = 0.0;
                    }
                }
            }
            for d in 0..D {
                phi[D * i + d] = phia[d];
            }
            blocks.push((am, bm, branch));
        }
        Eval { phi, blocks, slip }
    }

    /// Central finite differences of the increment equations against the Jacobian `jac` at
    /// `z` with the branches held (each column's step is 1e-6 of its unknown's scale): the
    /// largest absolute difference and the largest Jacobian entry.
    #[cfg(test)]
    #[allow(clippy::too_many_arguments)]
    fn fd_check(
        &self,
        nodes: &[Node<D>],
        z: &[f64],
        u_ext: &[f64],
        f_ext: &[f64],
        target: &State<D>,
        mblk: &[SMatrix<f64, D, D>],
        jac: &Mat<f64>,
    ) -> (f64, f64) {
        let n = z.len();
        let na = D * nodes.len();
        let fmax = z[..na].iter().fold(1e-300f64, |m, v| m.max(v.abs()));
        let amax = z[na..].iter().fold(1e-300f64, |m, v| m.max(v.abs()));
        let mut err: f64 = 0.0;
        let mut scale: f64 = 0.0;
        let e0 = self.increment_eval(nodes, z, u_ext, f_ext, target, mblk, false);
        for j in 0..n {
            let eps = 1e-6 * if j < na { fmax } else { amax.max(1e-9) };
            let mut zp = z.to_vec();
            let mut zm = z.to_vec();
            zp[j] += eps;
            zm[j] -= eps;
            let ep = self.increment_eval(nodes, &zp, u_ext, f_ext, target, mblk, false);
            let em = self.increment_eval(nodes, &zm, u_ext, f_ext, target, mblk, false);
            let same = |e: &Eval<D>| e.blocks.iter().zip(&e0.blocks).all(|(a, b)| a.2 == b.2);
            if !(same(&ep) && same(&em)) {
                continue;
            }
            for i in 0..n {
                let fd = (ep.phi[i] - em.phi[i]) / (2.0 * eps);
                err = err.max((fd - jac[(i, j)]).abs());
                scale = scale.max(jac[(i, j)].abs());
            }
        }
        (err, scale)
    }

    /// Semismooth Newton with an Armijo line search on `½ |Φ|²`; `z` is updated in place.
    /// With `convex`, it starts from the Tresca fixed point of `z` instead of `z` itself
    /// (`Diverged` when that has none).
    #[allow(clippy::too_many_arguments)]
    fn increment_newton(
        &self,
        nodes: &[Node<D>],
        z: &mut Vec<f64>,
        u_ext: &[f64],
        f_ext: &[f64],
        target: &State<D>,
        fs: f64,
        convex: bool,
        ws: &mut Workspace,
    ) -> Result<Eval<D>, Stall> {
        let np = nodes.len();
        let nr = self.body.n_modes();
        let na = D * np;
        let n = na + nr;
        // Compliance blocks M_ab and rigid-mode rows N_a of the contact nodes.
        let mblk = self.contact_blocks(nodes);
        let nmode = |a: usize, d: usize, q: usize| {
            self.body.dof[a][d].map_or(0.0, |p| self.body.modes[(p, q)])
        };
        // Tolerance relative to the force scale: the loads, the start forces, and the forces of
        // the iterate (an obstacle pressing an unloaded body).
        let tol_of = |z: &[f64]| 1e-11 * z[..na].iter().fold(fs, |m, v| m.max(v.abs()));
        let norm2 = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>();
        // Jacobian: rows of node i: A_i δ_ij + B_i M_ij (forces), B_i N_i (modes);
        // equilibrium rows: N_jᵀ (forces), 0 (modes).
        let jacobian = |ev: &Eval<D>| {
            let mut jac = Mat::<f64>::zeros(n, n);
            for i in 0..np {
                let (am, bm, _) = &ev.blocks[i];
                for j in 0..np {
                    let mut blk = bm * mblk[i * np + j];
                    if i == j {
                        blk += am;
                    }
                    for d in 0..D {
                        for e in 0..D {
                            jac[(D * i + d, D * j + e)] = blk[(d, e)];
                        }
                    }
                }
                for q in 0..nr {
                    for d in 0..D {
                        let mut acc = 0.0;
                        for e in 0..D {
                            acc += bm[(d, e)] * nmode(nodes[i].a, e, q);
                        }
                        jac[(D * i + d, na + q)] = acc;
                    }
                }
            }
            for q in 0..nr {
                for (j, nj) in nodes.iter().enumerate() {
                    for e in 0..D {
                        jac[(na + q, D * j + e)] = nmode(nj.a, e, q);
                    }
                }
            }
            jac
        };
        if convex
            && !matches!(
                self.tresca_start(
                    nodes,
                    z,
                    u_ext,
                    f_ext,
                    target,
                    &mblk,
                    fs,
                    tresca::MAX_ITERATIONS,
                    ws
                ),
                tresca::ConeStart::Settled | tresca::ConeStart::Unsettled
            )
        {
            return Err(Stall::Diverged);
        }
        let z0 = z.clone();
        let ev0 = self.increment_eval(nodes, z, u_ext, f_ext, target, &mblk, false);
        let mut ev = ev0.clone();
        let mut predicted = false;
        // Predictor: Newton on the fixed-mode equations of the guessed branches (the start
        // state's modes), kept when it lowers the true residual.
        {
            let mut zf = z.clone();
            let mut evf = self.increment_eval(nodes, &zf, u_ext, f_ext, target, &mblk, true);
            for _ in 0..4 {
                let psi = norm2(&evf.phi);
                if !(psi.sqrt() > tol_of(&zf)) {
                    break;
                }
                ws.solves += 1;
                let rhs: Vec<f64> = evf.phi.iter().map(|v| -v).collect();
                let Ok((dz, _)) = self.dense_solve_info(ws, &jacobian(&evf), &rhs, true) else {
                    break;
                };
                let trial: Vec<f64> = zf.iter().zip(&dz).map(|(a, b)| a + b).collect();
                let e1 = self.increment_eval(nodes, &trial, u_ext, f_ext, target, &mblk, true);
                if !(norm2(&e1.phi) < psi) {
                    break;
                }
                zf = trial;
                evf = e1;
            }
            let ev1 = self.increment_eval(nodes, &zf, u_ext, f_ext, target, &mblk, false);
            if norm2(&ev1.phi) < norm2(&ev.phi) {
                *z = zf;
                ev = ev1;
                predicted = true;
            }
        }
        // Semismooth Newton from a start; from the predictor first, then (when that stalls)
        // from the start state itself.
        let newton = |z: &mut Vec<f64>,
                      mut ev: Eval<D>,
                      ws: &mut Workspace|
         -> Result<Eval<D>, Stall> {
            let mut free_steps = 5;
            let mut last_singular = false;
            for it in 0..60 {
                let res = ev.phi.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let tol = tol_of(z);
                if self.settings.trace {
                    let res_c = ev.phi[..na].iter().fold(0.0f64, |m, v| m.max(v.abs()));
                    let res_e = ev.phi[na..].iter().fold(0.0f64, |m, v| m.max(v.abs()));
                    let br: Vec<u8> = ev.blocks.iter().map(|b| b.2 as u8).collect();
                    ws.trace.push(format!(
                        "      it {it}: contact {res_c:e} equilibrium {res_e:e} branches {br:?}"
                    ));
                }
                if !res.is_finite() {
                    return Err(Stall::Diverged);
                }
                if res <= tol {
                    #[cfg(test)]
                    {
                        // Test hook: the Jacobian against central differences at the solution.
                        let (err, scale) =
                            self.fd_check(nodes, z, u_ext, f_ext, target, &mblk, &jacobian(&ev));
                        let count = |b: Branch| ev.blocks.iter().filter(|x| x.2 == b).count();
                        tests::FD_LOG.with(|l| {
                            l.borrow_mut().push((
                                err,
                                scale,
                                count(Branch::Stick),
                                count(Branch::Slip),
                            ))
                        });
                    }
                    return Ok(ev);
                }
                let jac = jacobian(&ev);
                ws.solves += 1;
                let rhs: Vec<f64> = ev.phi.iter().map(|v| -v).collect();
                let Ok((dz, singular)) = self.dense_solve_info(ws, &jac, &rhs, true) else {
                    return Err(Stall::Diverged);
                };
                last_singular = singular;
                let psi0 = 0.5 * norm2(&ev.phi);
                let mut t = 1.0;
                let mut accepted = None;
                for _ls in 0..30 {
                    let trial: Vec<f64> = z.iter().zip(&dz).map(|(a, b)| a + t * b).collect();
                    let e1 = self.increment_eval(nodes, &trial, u_ext, f_ext, target, &mblk, false);
                    let psi1 = 0.5 * norm2(&e1.phi);
                    if psi1.is_finite() && psi1 <= (1.0 - 1e-4 * t) * psi0 {
                        accepted = Some((trial, e1));
                        break;
                    }
                    t *= 0.5;
                }
                // A semismooth Newton direction need not descend across a kink of Φ: take the
                // full step a few times before giving up (a non-monotone safeguard; not along a
                // singular Jacobian's least-squares step, which can be arbitrarily long).
                let (trial, e1) = match accepted {
                    Some(v) => v,
                    None => {
                        let full: Vec<f64> = z.iter().zip(&dz).map(|(a, b)| a + b).collect();
                        let e1 =
                            self.increment_eval(nodes, &full, u_ext, f_ext, target, &mblk, false);
                        let psi1 = 0.5 * norm2(&e1.phi);
                        if free_steps > 0 && !singular && psi1 <= 100.0 * psi0 {
                            free_steps -= 1;
                            (full, e1)
                        } else {
                            // A stall: on a mechanism when the Jacobian is (nearly) singular.
                            // (columns scaled to unit max norm: forces and amplitudes differ
                            // in units)
                            let scaled = Mat::<f64>::from_fn(n, n, |i, j| {
                                let c = (0..n).fold(0.0f64, |m, k| m.max(jac[(k, j)].abs()));
                                if c > 0.0 {
                                    jac[(i, j)] / c
                                } else {
                                    0.0
                                }
                            });
                            let cond = scaled
                                .singular_values()
                                .map(|sv| {
                                    let lo = sv.iter().fold(f64::INFINITY, |m, v| m.min(v.abs()));
                                    let hi = sv.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                                    lo / hi.max(1e-300)
                                })
                                .unwrap_or(0.0);
                            if self.settings.trace {
                                ws.trace.push(format!(
                                    "   increment Newton: line search failed (residual {res:e}, tol {tol:e}, {np} nodes, σ_min/σ_max {cond:e})"
                                ));
                            }
                            let res_c = ev.phi[..na].iter().fold(0.0f64, |m, v| m.max(v.abs()));
                            let res_e = ev.phi[na..].iter().fold(0.0f64, |m, v| m.max(v.abs()));
                            return Err(Stall::Stalled {
                                residual: res,
                                unbalanced: singular || cond < 1e-8 || res_e >= res_c,
                            });
                        }
                    }
                };
                *z = trial;
                ev = e1;
            }
            if self.settings.trace {
                let res_c = ev.phi[..na].iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let res_e = ev.phi[na..].iter().fold(0.0f64, |m, v| m.max(v.abs()));
                ws.trace.push(format!(
                    "   increment Newton: no convergence (contact residual {res_c:e}, equilibrium {res_e:e}, {np} nodes, to t = {:e})",
                    target.param
                ));
            }
            let res = ev.phi.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let res_c = ev.phi[..na].iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let res_e = ev.phi[na..].iter().fold(0.0f64, |m, v| m.max(v.abs()));
            Err(Stall::Stalled {
                residual: res,
                unbalanced: last_singular || res_e >= res_c,
            })
        };
        match newton(z, ev, ws) {
            Ok(e) => Ok(e),
            Err(stall) if predicted => {
                *z = z0;
                newton(z, ev0, ws).map_err(|_| stall)
            }
            Err(stall) => Err(stall),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::block::{box_tets, graded, graded_sym};
    use crate::obstacle::Shape;
    use crate::ElasticBody;
    use nalgebra::Vector3;
    use std::cell::RefCell;

    thread_local! {
        /// (max |J − J_fd|, max |J|, stick nodes, slip nodes) of each converged increment.
        pub(super) static FD_LOG: RefCell<Vec<(f64, f64, usize, usize)>> =
            const { RefCell::new(Vec::new()) };
    }

    /// A clamped graded block with a sphere (R = 5 cm, friction `mu`, stop group 0) pressed
    /// in to a Hertz radius of 5 mm: the engine and the pressed state.
    fn pressed_block(mu: f64) -> (Engine<3>, State<3>) {
        let (r, a_t) = (0.05, 0.005);
        let h0 = a_t / 3.0;
        let l = 8.0 * a_t;
        let xs = graded_sym(h0, 5, 1.6, l);
        let zs: Vec<f64> = graded(h0, 5, 1.6, l).iter().rev().map(|z| -z).collect();
        let mesh = box_tets(&xs, &xs, &zs);
        let mat = softgrasp_fem::Material::new(1e5, 0.3, 1000.0).unwrap();
        let body = crate::block::body_from_mesh(
            &mesh,
            &mat,
            [0.0; 3],
            |x| [x[2] <= -l + 1e-12; 3],
            |x| x[2] == 0.0 && (x[0] * x[0] + x[1] * x[1]).sqrt() <= 1.5 * a_t,
        )
        .unwrap();
        let sphere = Obstacle {
            name: "indenter".into(),
            shape: Shape::Sphere {
                center: Vector3::new(0.0, 0.0, r),
                radius: r,
            },
            friction: mu,
            group: Some(0),
        };
        let eng = Engine::new(body.condense().unwrap(), vec![sphere], Settings::default()).unwrap();
        let mut st = eng.initial_state();
        eng.reset_energy(&mut st);
        let press = Stage::translate(vec![Vector3::new(0.0, 0.0, -1.0)], a_t * a_t / r);
        assert!(eng.run_stage(&mut st, &press).status.completed());
        (eng, st)
    }

    /// Runs the Tresca fixed point on the increment of length `h` from `st` along `stage`
    /// (from the start's forces) and returns the largest Alart–Curnier residual at its limit,
    /// its forces and the force scale; then the Newton's increment from the same state for
    /// comparison: max |ΔR| between the two, and the stick / slip counts of the Newton's.
    fn tresca_vs_newton(
        eng: &Engine<3>,
        st: &State<3>,
        stage: &Stage<3>,
        h: f64,
    ) -> (f64, f64, f64, usize, usize) {
        let mut ws = Workspace::default();
        let Setup {
            target,
            u_ext,
            f_ext,
            fs,
            nodes,
            z,
            ..
        } = eng.increment_setup(st, stage, h);
        let mblk = eng.contact_blocks(&nodes);
        let mut zt = z.clone();
        let r = eng.tresca_start(
            &nodes,
            &mut zt,
            &u_ext,
            &f_ext,
            &target,
            &mblk,
            fs,
            tresca::MAX_ITERATIONS,
            &mut ws,
        );
        assert_eq!(r, tresca::ConeStart::Settled);
        let ev = eng.increment_eval(&nodes, &zt, &u_ext, &f_ext, &target, &mblk, false);
        let res = ev.phi.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let inc = eng
            .increment(st, stage, h, &mut ws)
            .expect("Newton increment");
        let mut df: f64 = 0.0;
        for (i, nd) in nodes.iter().enumerate() {
            let f = inc.state.contacts[nd.a].force;
            for d in 0..3 {
                df = df.max((f[d] - zt[3 * i + d]).abs());
            }
        }
        let count = |stick: bool| {
            inc.state
                .contacts
                .iter()
                .filter(|c| match c.mode {
                    Mode::Stick { .. } => stick,
                    Mode::Slip { .. } => !stick,
                    Mode::Free => false,
                })
                .count()
        };
        (res, df, fs, count(true), count(false))
    }

    /// The limit of the Tresca fixed point (module `tresca`) solves the increment's
    /// Alart–Curnier equations without the Newton, and lands on the Newton's solution: a
    /// clamped block dragged by a rough sphere into partial slip (stick and slip nodes, sphere
    /// geometry), and a floating block on four feet under tilted gravity from zero forces
    /// (the rigid amplitudes come out of the cone program's equilibrium multipliers).
    #[test]
    fn tresca_fixed_point_solves_the_increment() {
        // Clamped block, rough sphere pressed in and dragged.
        let (eng, st) = pressed_block(0.3);
        let drag = Stage::translate(vec![Vector3::new(1.0, 0.0, 0.0)], 4e-5);
        let (res, df, fs, stick, slip) = tresca_vs_newton(&eng, &st, &drag, 2e-5);
        assert!(
            stick > 0 && slip > 0,
            "partial slip expected: {stick} stick, {slip} slip"
        );
        assert!(res <= 1e-6 * fs, "residual {res:e} of {fs:e}");
        assert!(df <= 1e-6 * fs, "|ΔR| {df:e} of {fs:e}");

        // Floating block on four corner feet, gravity tilted by 0.2 rad (μ = 0.5: it holds).
        let mesh = crate::block::feet_block();
        let mat = softgrasp_fem::Material::new(1e6, 0.3, 1000.0).unwrap();
        let g = [9.8 * 0.2f64.sin(), 0.0, -9.8 * 0.2f64.cos()];
        let body = ElasticBody {
            stiffness: softgrasp_fem::assembly::assemble_stiffness(&mesh, &mat).unwrap(),
            positions: mesh
                .nodes
                .iter()
                .map(|p| Vector3::new(p[0], p[1], p[2]))
                .collect(),
            fixed_dofs: vec![],
            load: softgrasp_fem::gravity::lumped_gravity(&mesh, mat.density, g),
            candidates: (0..mesh.nodes.len())
                .filter(|&i| mesh.nodes[i][2] <= 0.001)
                .collect(),
        };
        let table = Obstacle {
            name: "table".into(),
            shape: Shape::Plane {
                point: Vector3::zeros(),
                normal: Vector3::new(0.0, 0.0, 1.0),
            },
            friction: 0.5,
            group: None,
        };
        let eng = Engine::new(body.condense().unwrap(), vec![table], Settings::default()).unwrap();
        let mut st = eng.initial_state();
        eng.reset_energy(&mut st);
        let (res, df, fs, stick, slip) = tresca_vs_newton(&eng, &st, &Stage::load(1.0), 1.0);
        assert_eq!(stick + slip, 4, "the four feet carry the block");
        assert!(stick > 0, "{stick} stick, {slip} slip");
        assert!(res <= 1e-6 * fs, "residual {res:e} of {fs:e}");
        assert!(df <= 1e-6 * fs, "|ΔR| {df:e} of {fs:e}");
    }

    /// The generalized Jacobian of the increment equations (normal and tangential
    /// Alart–Curnier functions, sphere curvature, slip and stick branches, rigid modes absent:
    /// a clamped block) agrees with central differences at every converged increment of a
    /// frictional sphere drag into partial slip.
    #[test]
    fn increment_jacobian_matches_finite_differences() {
        let (mut eng, mut st) = pressed_block(0.0);
        eng.set_friction(0, 0.3, &mut st).unwrap();
        FD_LOG.with(|l| l.borrow_mut().clear());
        let drag = Stage::translate(vec![Vector3::new(1.0, 0.0, 0.0)], 4e-5);
        let res = eng.run_stage_incremental(&mut st, &drag, 4);
        assert!(res.status.completed(), "{:?}", res.status);
        let log = FD_LOG.with(|l| l.borrow().clone());
        assert!(!log.is_empty());
        assert!(
            log.iter().any(|&(_, _, stick, slip)| stick > 0 && slip > 0),
            "partial slip expected: {log:?}"
        );
        for (err, scale, _, _) in &log {
            assert!(
                *err <= 1e-6 * scale,
                "|J − J_fd| {err:e} of {scale:e}: {log:?}"
            );
        }
        eprintln!("FD checks (err, max |J|, stick, slip): {log:?}");
    }
}
