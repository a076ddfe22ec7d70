//! Timing of the contact engine against the number of candidate nodes (issue 6 targets).
//!
//! * `block M MU`: sphere indentation (R = 50 mm) of a ~52k-tet graded quarter block whose
//!   top has a uniform square patch of 21×21 cells (h0 = 0.476 mm); the candidates are the top
//!   nodes of the `M`-node corner sub-patch (M ∈ {49, 144, 484}: 7², 12², 22² nodes); the
//!   indentation brings the contact radius to 0.8 × the sub-patch side. `MU` is the sphere's
//!   friction (0 or e.g. 0.3). Baseline in the same run: plain FEM assembly + Cholesky of
//!   K_ff + one solve (gravity) of the same mesh.
//! * `object`: a 2304-tet block (30 × 20 × 20 mm, the thesis's object size), floating,
//!   settled on the table under gravity and squeezed by two spherical fingertips (R = 10 mm),
//!   μ = 0.3 everywhere (env `OBJECT_MU` to change; `FINGER_R` and `SQUEEZE_STEP`, in m,
//!   change the fingertip radius (0.01) and the squeeze step (0.00025) for probing).
//!
//! Each run is cut into sub-stages; after each one a progress line is printed, and the run
//! stops once `BUDGET` seconds (env `BUDGET_S`, default 100) of run time are spent, reporting
//! what was done.
//!
//! `cargo run --release -p softgrasp-contact --example contact_bench_candidates -- block 484 0`
use nalgebra::Vector3;
use softgrasp_contact::block::{box_tets, graded};
use softgrasp_contact::{ElasticBody, Engine, Obstacle, Settings, Shape, Stage, StageResult};
use softgrasp_fem::solve::{FixedDofs, ReducedSystem};
use softgrasp_fem::Material;
use std::io::Write;
use std::time::Instant;

/// Totals over the sub-stages of a run.
#[derive(Default)]
struct Tally {
    events: usize,
    segments: usize,
    solves: usize,
    run_s: f64,
    stages: usize,
    ok: bool,
    energy: f64,
    cone: f64,
    eq: f64,
    hom_ok: usize,
    hom_fail: usize,
}

impl Tally {
    fn add(&mut self, r: &StageResult<3>, t: f64) {
        self.events += r.events.len();
        self.segments += r.segments;
        self.solves += r.solves;
        self.run_s += t;
        self.stages += 1;
        self.ok = r.status.completed();
        self.energy = self.energy.max(r.worst.energy);
        self.cone = self.cone.max(r.worst.cone);
        self.eq = self.eq.max(r.worst.equilibrium);
        self.hom_ok += r.homotopy_fallbacks;
        self.hom_fail += r.homotopy_failures;
    }
}

/// Engine settings; env `MAX_SLIP_TURN` (rad) overrides the default turn limit.
fn settings() -> Settings {
    let mut s = Settings::default();
    if let Some(v) = std::env::var("MAX_SLIP_TURN")
        .ok()
        .and_then(|s| s.parse().ok())
    {
        s.max_slip_turn = v;
    }
    s
}

fn budget() -> f64 {
    std::env::var("BUDGET_S")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(100.0)
}

fn progress(label: &str, t: &Tally, active: usize, status: &str) {
    println!(
        "  [{label}] stage {} events {} segments {} solves {} active {active} run {:.2} s ({status}); worst energy {:.2e} cone {:.2e} eq {:.2e}; homotopy fallbacks {} (failed {})",
        t.stages, t.events, t.segments, t.solves, t.run_s, t.energy, t.cone, t.eq, t.hom_ok, t.hom_fail
    );
    std::io::stdout().flush().ok();
}

fn block(m_side: usize, mu: f64) {
    // Top patch: 21×21 uniform cells of h0; candidates: the m_side × m_side corner nodes.
    let (r, rho, n_patch) = (0.05, 0.01, 21usize);
    let h0 = rho / n_patch as f64;
    let l = 4.0 * rho;
    let xs = graded(h0, n_patch, 1.6, l);
    let zs: Vec<f64> = graded(h0, 4, 1.6, l).iter().rev().map(|z| -z).collect();
    let mesh = box_tets(&xs, &xs, &zs);
    let mat = Material::new(1e5, 0.3, 1000.0).unwrap();
    let n = mesh.nodes.len();
    let side = (m_side - 1) as f64 * h0;
    let t0 = Instant::now();
    let k = softgrasp_fem::assembly::assemble_stiffness(&mesh, &mat).unwrap();
    let t_asm = t0.elapsed().as_secs_f64();
    let load = softgrasp_fem::gravity::lumped_gravity(&mesh, mat.density, [0.0, 0.0, -9.8]);
    let mut fixed = Vec::new();
    let mut cand = Vec::new();
    let mut fd = FixedDofs::new(n, 3).unwrap();
    for (i, p) in mesh.nodes.iter().enumerate() {
        let mut fix = |d: usize| {
            fixed.push(3 * i + d);
            fd.fix_dof(i, d).unwrap();
        };
        if p[2] <= -l + 1e-12 {
            (0..3).for_each(&mut fix);
            continue;
        }
        if p[0] == 0.0 {
            fix(0);
        }
        if p[1] == 0.0 {
            fix(1);
        }
        if p[2] == 0.0 && p[0] <= side + 1e-9 * h0 && p[1] <= side + 1e-9 * h0 {
            cand.push(i);
        }
    }
    // Baseline: the plain FEM solve of the same mesh (factor K_ff, one solve).
    let t1 = Instant::now();
    let red = ReducedSystem::new(&k, &fd).unwrap();
    let t_fac = t1.elapsed().as_secs_f64();
    let t2 = Instant::now();
    let u = red.solve(&load).unwrap();
    let t_sol = t2.elapsed().as_secs_f64();
    assert!(u.iter().all(|x| x.is_finite()));
    drop(red);
    let body = ElasticBody {
        stiffness: k,
        positions: mesh
            .nodes
            .iter()
            .map(|p| Vector3::new(p[0], p[1], p[2]))
            .collect(),
        fixed_dofs: fixed,
        load,
        candidates: cand.clone(),
    };
    let sphere = Obstacle {
        name: "indenter".into(),
        shape: Shape::Sphere {
            center: Vector3::new(0.0, 0.0, r),
            radius: r,
        },
        friction: mu,
        group: Some(0),
    };
    let t3 = Instant::now();
    let cond = body.condense().unwrap();
    let t_cond = t3.elapsed().as_secs_f64();
    let eng = Engine::new(cond, vec![sphere], settings()).unwrap();
    let mut st = eng.initial_state();
    eng.reset_energy(&mut st);
    let a = 0.8 * side;
    let depth = a * a / r;
    let label = format!("block m={} mu={mu}", cand.len());
    println!(
        "{label}: tets {} dofs {} candidates {} (dofs {}), depth {:.3} mm; \
         assembly {t_asm:.2} s, K_ff factor {t_fac:.2} s, solve {t_sol:.3} s, \
         condense (K_ii factor + Schur + inverse) {t_cond:.2} s",
        mesh.tets.len(),
        3 * n,
        cand.len(),
        eng.body.m,
        depth * 1e3
    );
    let mut t = Tally::default();
    let parts = 10;
    let mut status = "completed".to_string();
    for _ in 0..parts {
        let ts = Instant::now();
        let res = eng.run_stage(
            &mut st,
            &Stage::translate(vec![Vector3::new(0.0, 0.0, -1.0)], depth / parts as f64),
        );
        t.add(&res, ts.elapsed().as_secs_f64());
        let active = st
            .contacts
            .iter()
            .filter(|c| c.mode.obstacle().is_some())
            .count();
        if !res.status.completed() {
            status = format!("{:?}", res.status);
        }
        progress(&label, &t, active, &status);
        if !res.status.completed() {
            break;
        }
        if t.run_s > budget() && t.stages < parts {
            status = format!("stopped at the {:.0} s budget", budget());
            break;
        }
    }
    let active = st
        .contacts
        .iter()
        .filter(|c| c.mode.obstacle().is_some())
        .count();
    let base = t_asm + t_fac + t_sol;
    println!(
        "| {} | {mu} | {} | {} | {active} | {} | {} | {} | {t_asm:.2} | {t_fac:.2} | {t_cond:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.1} | {status} |",
        mesh.tets.len(),
        cand.len(),
        eng.body.m,
        t.events,
        t.segments,
        t.solves,
        t.run_s,
        t_asm + t_cond + t.run_s,
        1e3 * t.run_s / t.events.max(1) as f64,
        1e3 * t.run_s / t.segments.max(1) as f64,
        (t_asm + t_cond + t.run_s) / base,
    );
}

fn object() {
    let (lx, ly, lz) = (0.03, 0.02, 0.02);
    let (nx, ny, nz) = (6usize, 8usize, 8usize);
    let xs: Vec<f64> = (0..=nx).map(|i| lx * i as f64 / nx as f64).collect();
    let ys: Vec<f64> = (0..=ny).map(|i| ly * i as f64 / ny as f64).collect();
    let zs: Vec<f64> = (0..=nz).map(|i| lz * i as f64 / nz as f64).collect();
    let mesh = box_tets(&xs, &ys, &zs);
    let mat = Material::new(1e5, 0.4, 1000.0).unwrap();
    let mu: f64 = std::env::var("OBJECT_MU")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.3);
    let t0 = Instant::now();
    let k = softgrasp_fem::assembly::assemble_stiffness(&mesh, &mat).unwrap();
    let t_asm = t0.elapsed().as_secs_f64();
    let load = softgrasp_fem::gravity::lumped_gravity(&mesh, mat.density, [0.0, 0.0, -9.8]);
    let (yc, zc) = (0.5 * ly, 0.5 * lz);
    let cand: Vec<usize> = mesh
        .nodes
        .iter()
        .enumerate()
        .filter(|(_, p)| {
            let side = (p[0] == 0.0 || p[0] == lx)
                && ((p[1] - yc).powi(2) + (p[2] - zc).powi(2)).sqrt() <= 0.006;
            p[2] == 0.0 || side
        })
        .map(|(i, _)| i)
        .collect();
    let body = ElasticBody {
        stiffness: k,
        positions: mesh
            .nodes
            .iter()
            .map(|p| Vector3::new(p[0], p[1], p[2]))
            .collect(),
        fixed_dofs: vec![],
        load,
        candidates: cand.clone(),
    };
    // Probing knobs (defaults: the documented benchmark): fingertip radius and squeeze step.
    let env_f = |k: &str, d: f64| -> f64 {
        std::env::var(k)
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(d)
    };
    let rf = env_f("FINGER_R", 0.01);
    let step = env_f("SQUEEZE_STEP", 0.00025);
    let finger = |name: &str, cx: f64, f: usize| Obstacle {
        name: name.into(),
        shape: Shape::Sphere {
            center: Vector3::new(cx, yc, zc),
            radius: rf,
        },
        friction: mu,
        group: Some(f),
    };
    let table = Obstacle {
        name: "table".into(),
        shape: Shape::Plane {
            point: Vector3::zeros(),
            normal: Vector3::new(0.0, 0.0, 1.0),
        },
        friction: mu,
        group: None,
    };
    let t1 = Instant::now();
    let cond = body.condense().unwrap();
    let t_cond = t1.elapsed().as_secs_f64();
    let obstacles = vec![
        finger("left", -rf - 2e-4, 0),
        finger("right", lx + rf + 2e-4, 1),
        table,
    ];
    let eng = Engine::new(cond, obstacles, settings()).unwrap();
    let mut st = eng.initial_state();
    eng.reset_energy(&mut st);
    let label = "object";
    println!(
        "{label}: tets {} dofs {} candidates {} (dofs {}); assembly {t_asm:.3} s, condense {t_cond:.3} s",
        mesh.tets.len(),
        3 * mesh.nodes.len(),
        cand.len(),
        eng.body.m
    );
    let mut t = Tally::default();
    let ts = Instant::now();
    let r = eng.run_stage(&mut st, &Stage::load(1.0));
    t.add(&r, ts.elapsed().as_secs_f64());
    let mut status = if r.status.completed() {
        "completed".to_string()
    } else {
        format!("settle: {:?}", r.status)
    };
    progress(
        "object settle",
        &t,
        eng.active_sets(&st).by_obstacle[2].len(),
        &status,
    );
    let (ev_settle, run_settle) = (t.events, t.run_s);
    if r.status.completed() {
        for _ in 0..8 {
            if t.run_s > budget() {
                status = format!("stopped at the {:.0} s budget", budget());
                break;
            }
            let ts = Instant::now();
            let r = eng.run_stage(
                &mut st,
                &Stage::translate(
                    vec![
                        Vector3::new(1.0, 0.0, 0.0),
                        Vector3::new(-1.0, 0.0, 0.0),
                        Vector3::zeros(),
                    ],
                    step,
                ),
            );
            t.add(&r, ts.elapsed().as_secs_f64());
            let sets = eng.active_sets(&st);
            if !r.status.completed() {
                status = format!("squeeze: {:?}", r.status);
            }
            progress(
                "object squeeze",
                &t,
                sets.by_obstacle.iter().map(Vec::len).sum::<usize>(),
                &status,
            );
            if !r.status.completed() {
                break;
            }
        }
    }
    let f0 = eng.obstacle_force(&st, 0);
    let f2 = eng.obstacle_force(&st, 2);
    println!(
        "final left finger force ({:.6e}, {:.6e}, {:.6e}) N, table ({:.6e}, {:.6e}, {:.6e}) N, dissipation {:.6e} J",
        f0[0], f0[1], f0[2], f2[0], f2[1], f2[2], st.energy.dissipation
    );
    println!(
        "| {} | {mu} | {} | {} | settle {ev_settle} ev {run_settle:.3} s | {} | {} | {} | {t_asm:.3} | {t_cond:.3} | {:.2} | {:.1} | {:.2} | {status} |",
        mesh.tets.len(),
        cand.len(),
        eng.body.m,
        t.events,
        t.segments,
        t.solves,
        t.run_s,
        100.0 * t.run_s / t.events.max(1) as f64,
        1e3 * t.run_s / t.segments.max(1) as f64,
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("block") => {
            let m: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(484);
            let mu: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(0.0);
            let side = (m as f64).sqrt().round().max(2.0) as usize;
            block(side, mu);
        }
        Some("object") => object(),
        _ => eprintln!("usage: contact_bench_candidates block M MU | object"),
    }
}
