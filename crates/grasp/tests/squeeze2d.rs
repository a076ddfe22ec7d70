//! Planar squeeze (SPEC §8): invariants, purity, stability, symmetry, the frictionless disc
//! between plates against the plane-stress contact solution.
use softgrasp_grasp::squeeze2d::{self, Squeeze2dSettings, Squeeze2dSetup, SqueezeMode};

fn setup(f: impl FnOnce(&mut Squeeze2dSettings)) -> Squeeze2dSetup {
    let mut s = Squeeze2dSettings::default();
    f(&mut s);
    Squeeze2dSetup::new(&s).expect("setup")
}

/// Independent check of a displacement's rigid part: projections onto t_x, t_y and r about the
/// area centroid with areas computed here from the triangles (not the module's weights).
fn rigid_relative(su: &Squeeze2dSetup, u: &[f64]) -> f64 {
    let m = &su.mesh;
    let n = m.nodes.len();
    let mut w = vec![0.0; n];
    for t in &m.tris {
        let [a, b, c] = t.map(|i| m.nodes[i]);
        let area = 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]));
        assert!(area > 0.0);
        for &i in t {
            w[i] += area / 3.0;
        }
    }
    let wt: f64 = w.iter().sum();
    let cx = (0..n).map(|i| w[i] * m.nodes[i][0]).sum::<f64>() / wt;
    let cy = (0..n).map(|i| w[i] * m.nodes[i][1]).sum::<f64>() / wt;
    // Least-squares fit of a rigid motion a + θ × (x − c) in the weighted norm (3 × 3 normal
    // equations), compared with the field.
    let mut ata = [[0.0f64; 3]; 3];
    let mut atb = [0.0f64; 3];
    let mut uu = 0.0;
    for i in 0..n {
        let (dx, dy) = (m.nodes[i][0] - cx, m.nodes[i][1] - cy);
        let rows = [[1.0, 0.0, -dy], [0.0, 1.0, dx]];
        for (k, row) in rows.iter().enumerate() {
            for p in 0..3 {
                for q in 0..3 {
                    ata[p][q] += w[i] * row[p] * row[q];
                }
                atb[p] += w[i] * row[p] * u[2 * i + k];
            }
        }
        uu += w[i] * (u[2 * i].powi(2) + u[2 * i + 1].powi(2));
    }
    let a = nalgebra::Matrix3::from_fn(|i, j| ata[i][j]);
    let x = a.lu().solve(&nalgebra::Vector3::from(atb)).unwrap();
    let rig2: f64 = (0..3).map(|p| x[p] * atb[p]).sum();
    (rig2 / uu).sqrt()
}

fn assert_invariants(run: &squeeze2d::SqueezeRun, what: &str) {
    run.invariants
        .within_spec()
        .unwrap_or_else(|e| panic!("{what}: {e}"));
    for h in &run.history {
        let f = h.finger_forces;
        let scale = f[0][0].hypot(f[0][1]).max(1e-300);
        let res = (f[0][0] + f[1][0]).hypot(f[0][1] + f[1][1]) / scale;
        assert!(
            res < 1e-9,
            "{what}: finger forces unbalanced by {res:e} at s = {}",
            h.squeeze
        );
    }
}

#[test]
fn frictionless_plates_on_a_disc_give_only_new_contacts_and_growing_segments() {
    let su = setup(|s| {
        s.mu = 0.0;
        s.edge = Some(0.05 / 16.0);
    });
    let r = squeeze2d::run(&su).unwrap();
    assert!(r.run.status.completed(), "{:?}", r.run.status);
    assert_invariants(&r.run, "frictionless disc");
    assert!(r.run.events.len() >= 8);
    assert!(
        r.run.events.iter().all(|e| e.kind == "A"),
        "{:?}",
        r.run.events
    );
    for k in 0..2 {
        // The contact set only grows (the deformed length may shrink slightly between events:
        // frictionless contact pulls the surface toward the contact's centre).
        let sets: Vec<Vec<usize>> = r
            .run
            .history
            .iter()
            .map(|h| {
                let mut v = h.contact_segments[k].nodes.clone();
                v.sort_unstable();
                v
            })
            .collect();
        for w in sets.windows(2) {
            assert!(
                w[0].iter().all(|a| w[1].binary_search(a).is_ok()) && w[1].len() >= w[0].len(),
                "finger {k}: {:?} → {:?}",
                w[0],
                w[1]
            );
        }
        assert!(sets[sets.len() - 1].len() > sets[0].len());
        assert!(r.run.last().contact_segments[k].length > 0.0);
        // Every contact node slips (frictionless): no stick part.
        let last = &r.run.last().contact_segments[k];
        assert!(last.parts.iter().all(|p| p.mode == "slip"));
    }
    // The slide along the plates is resisted by nothing: one indeterminate mode, removed.
    assert_eq!(r.run.rigid_motion_component.indeterminate_modes, 1);
}

/// A disc mesh that is exactly mirror-symmetric about x = 0: the right half meshed as a
/// polygon and reflected.
fn mirrored_disc(r: f64, edge: f64) -> softgrasp_mesh::TriMesh {
    use softgrasp_mesh::generate::{planar::Planar, Size};
    let k = 48;
    let mut v: Vec<[f64; 2]> = (0..=k)
        .map(|i| {
            let t = -std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * i as f64 / k as f64;
            [r * t.cos(), r * t.sin()]
        })
        .collect();
    v[0][0] = 0.0;
    v[k][0] = 0.0;
    let half = Planar::Polygon { vertices: v }
        .mesh(Size::Edge(edge))
        .unwrap();
    let mut nodes = half.nodes.clone();
    let mut map = vec![0usize; half.nodes.len()];
    for (i, p) in half.nodes.iter().enumerate() {
        if p[0].abs() <= 1e-12 {
            nodes[i][0] = 0.0;
            map[i] = i;
        } else {
            map[i] = nodes.len();
            nodes.push([-p[0], p[1]]);
        }
    }
    let mut tris = half.tris.clone();
    for t in &half.tris {
        tris.push([map[t[0]], map[t[2]], map[t[1]]]);
    }
    softgrasp_mesh::TriMesh { nodes, tris }
}

#[test]
fn a_symmetric_squeeze_of_a_symmetric_disc_has_a_mirrored_contact_history() {
    let mesh = mirrored_disc(0.05, 0.05 / 10.0);
    let dir = std::env::temp_dir().join(format!("sg_sym_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("disc.vtu");
    softgrasp_mesh::io::vtu::write_vtu_tri(&path, &mesh, &[], &[]).unwrap();
    let su = setup(|s| {
        s.mesh = Some(path.clone());
        s.mu = 0.3;
    });
    let r = squeeze2d::run(&su).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    assert!(r.run.status.completed());
    assert_invariants(&r.run, "symmetric disc");
    let mirror = |n: usize| {
        let p = su.mesh.nodes[n];
        (0..su.mesh.nodes.len())
            .find(|&q| {
                let x = su.mesh.nodes[q];
                (x[0] + p[0]).abs() < 1e-12 && (x[1] - p[1]).abs() < 1e-12
            })
            .unwrap()
    };
    let ev = |k: usize| -> Vec<(String, usize, f64)> {
        r.run
            .events
            .iter()
            .filter(|e| e.finger == k)
            .map(|e| (e.kind.clone(), e.node, e.squeeze))
            .collect()
    };
    let (e0, e1) = (ev(0), ev(1));
    assert_eq!(e0.len(), e1.len(), "{e0:?}\n{e1:?}");
    assert!(e0.len() >= 4);
    let mut e1m: Vec<_> = e1
        .iter()
        .map(|(k, n, s)| (k.clone(), mirror(*n), *s))
        .collect();
    let mut e0s = e0.clone();
    let key = |a: &(String, usize, f64)| (a.0.clone(), a.1);
    e0s.sort_by_key(key);
    e1m.sort_by_key(key);
    for (a, b) in e0s.iter().zip(&e1m) {
        assert_eq!((&a.0, a.1), (&b.0, b.1));
        assert!((a.2 - b.2).abs() <= 1e-9 * su.squeeze, "{a:?} vs {b:?}");
    }
    // Mirrored forces and no rotation.
    let f = r.run.last().finger_forces;
    assert!((f[0][0] + f[1][0]).abs() < 1e-9 * f[0][0].abs());
    assert!(f[0][1].abs() < 1e-9 * f[0][0].abs(), "{f:?}");
    assert!(
        r.run.rigid_motion_component.r.abs() < 1e-9,
        "{:?}",
        r.run.rigid_motion_component
    );
}

#[test]
fn a_pure_squeeze_has_no_rigid_motion_component() {
    for (example, axis) in [("ellipse", 30.0), ("ring", 0.0)] {
        let su = setup(|s| {
            s.example = Some(example.into());
            s.axis = axis;
            s.mode = SqueezeMode::Pure;
        });
        let given = su.run(su.symmetric_direction(), su.squeeze).unwrap();
        let r = squeeze2d::run(&su).unwrap();
        assert!(r.run.status.completed());
        assert_invariants(&r.run, example);
        let pure = rigid_relative(&su, &r.run.last().displacement);
        let sym = rigid_relative(&su, &given.last().displacement);
        eprintln!(
            "{example}: symmetric squeeze {sym:.3e}, pure {pure:.3e}, {:?}",
            r.pure
        );
        assert!(
            pure <= 1e-10,
            "{example}: pure squeeze rigid component {pure:e}"
        );
        // The symmetric squeeze of an off-axis ellipse is not pure: the test can tell.
        if example == "ellipse" {
            assert!(sym > 1e-3, "{sym}");
        }
        assert!((r.run.direction.iter().flatten().map(|x| x * x).sum::<f64>() - 1.0).abs() < 1e-12);
    }
}

#[test]
fn the_stable_squeeze_stores_the_most_energy_among_squeezes_of_its_magnitude() {
    use rand::{Rng, SeedableRng};
    let su = setup(|s| {
        s.example = Some("ellipse".into());
        s.axis = 30.0;
        s.mode = SqueezeMode::Stable;
    });
    let r = squeeze2d::run(&su).unwrap();
    assert_invariants(&r.run, "stable");
    let u_star = r.run.last().strain_energy;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let (mut compared, mut broke) = (0, 0);
    for _ in 0..160 {
        let d: [[f64; 2]; 2] =
            std::array::from_fn(|_| std::array::from_fn(|_| rng.gen_range(-1.0..1.0)));
        // Squeezes only: each finger advances into the object.
        let n = su.finger_normal;
        if (0..2).any(|k| d[k][0] * n[k][0] + d[k][1] * n[k][1] <= 0.0) {
            continue;
        }
        // A direction that turns the ellipse out of the grip can end in an engine breakdown
        // (reported as such, docs/commands/squeeze2d.md); it is no squeeze to compare with.
        let run = match su.run(d, su.squeeze) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("direction {d:?}: {e}");
                broke += 1;
                continue;
            }
        };
        if !run.status.completed() || !run.held {
            continue;
        }
        compared += 1;
        let u = run.last().strain_energy;
        assert!(
            u <= u_star * (1.0 + 1e-9),
            "direction {:?}: U = {u} > {u_star}",
            run.direction
        );
    }
    // Relative squeezes near the optimum too.
    let phi = r.stable.as_ref().unwrap().angle_deg.to_radians();
    for dphi in [-0.05, -0.01, 0.01, 0.05] {
        let run = su
            .run(squeeze2d::relative_direction(&su, phi + dphi), su.squeeze)
            .unwrap();
        assert!(run.last().strain_energy <= u_star * (1.0 + 1e-12));
    }
    assert!(compared >= 10, "only {compared} random squeezes completed");
    assert_eq!(broke, 0, "{broke} random squeezes broke down");
    eprintln!("compared {compared}, breakdowns {broke}");
    // Stable and pure squeezes differ on this object.
    let pure = squeeze2d::pure_squeeze(&su, su.squeeze).unwrap().0;
    let diff: f64 = (0..2)
        .flat_map(|k| (0..2).map(move |i| (k, i)))
        .map(|(k, i)| (pure.direction[k][i] - r.run.direction[k][i]).abs())
        .fold(0.0, f64::max);
    assert!(diff > 1e-3, "{:?} vs {:?}", pure.direction, r.run.direction);
    assert!(pure.last().strain_energy < u_star);
}

/// Contact half-width from the nodal forces' second moment about their centre along the
/// finger: for the Hertz pressure p ∝ (1 − x²/b²)^{1/2}, ∫x²p / ∫p = b²/4.
fn half_width(su: &Squeeze2dSetup, r: &squeeze2d::SqueezeRun, k: usize) -> (f64, f64) {
    let seg = &r.run_last_segment(k);
    let n = su.finger_normal[k];
    let t = [-n[1], n[0]];
    // Reference positions: linear (Hertz) theory measures the contact on the undeformed
    // surface; the deformed one is stretched along the plate by O(p₀/E) = O(b/R).
    let xs: Vec<f64> = seg
        .nodes
        .iter()
        .map(|&a| {
            let p = su.mesh.nodes[a];
            t[0] * p[0] + t[1] * p[1]
        })
        .collect();
    let ps: Vec<f64> = seg
        .forces
        .iter()
        .map(|f| f[0] * n[0] + f[1] * n[1])
        .collect();
    let p: f64 = ps.iter().sum();
    let xbar = xs.iter().zip(&ps).map(|(x, q)| x * q).sum::<f64>() / p;
    let m2 = xs
        .iter()
        .zip(&ps)
        .map(|(x, q)| (x - xbar).powi(2) * q)
        .sum::<f64>()
        / p;
    (2.0 * m2.sqrt(), p)
}

trait LastSegment {
    fn run_last_segment(&self, k: usize) -> squeeze2d::ContactSegment;
}
impl LastSegment for squeeze2d::SqueezeRun {
    fn run_last_segment(&self, k: usize) -> squeeze2d::ContactSegment {
        self.last().contact_segments[k].clone()
    }
}

/// A disc (R = 50 mm, E = 1e5 Pa, ν = 0.3, 10 mm thick) squeezed between two flat
/// frictionless plates to an approach of 1 % of its diameter: each contact is a cylinder on a
/// plane, whose plane-stress half-width is b = (4 P' R / (π E))^{1/2} with P' the force per
/// thickness (Johnson, Contact Mechanics, §5.1; plane strain would have E/(1 − ν²), a b 5 %
/// smaller). Hertz holds for b ≪ R (here b ≈ 0.076 R). The FEM half-width must be within 2 %
/// on the finest mesh (measured: −6.3 %, −4.7 %, −0.6 % at R/16, R/32, R/64; −0.2 % at
/// R/128) and improve with every refinement.
#[test]
fn frictionless_disc_between_plates_matches_the_plane_stress_contact_half_width() {
    let mut errs = Vec::new();
    for div in [16.0, 32.0, 64.0] {
        let su = setup(|s| {
            s.mu = 0.0;
            s.edge = Some(0.05 / div);
            s.squeeze = Some(0.01 * 0.1 / std::f64::consts::SQRT_2);
        });
        let r = squeeze2d::run(&su).unwrap();
        assert!(r.run.status.completed());
        assert_invariants(&r.run, "plates");
        let mut e = 0.0f64;
        for k in 0..2 {
            let (b, p) = half_width(&su, &r.run, k);
            let bh = (4.0 * (p / 0.01) * 0.05 / (std::f64::consts::PI * 1e5)).sqrt();
            eprintln!("R/{div}: finger {k}: b_fem {b:.5e}, b_hertz {bh:.5e}, P {p:.4e} N");
            e = e.max((b / bh - 1.0).abs());
        }
        errs.push(e);
    }
    eprintln!("errors {errs:?}");
    assert!(errs[2] < 0.02, "{errs:?}");
    assert!(errs.windows(2).all(|w| w[1] < w[0]), "{errs:?}");
}

/// The thesis's §2.2.1 disc (radius 2 m, μ = 0.8, fingers at (−1, −√3) and (0, 2), push
/// (−2, 0) N at (2, 0)) made soft: the least finger work falls as 1/E, and the finger forces
/// tend to the rigid optimum at the same contact points as E grows (measured relative
/// differences 0.68, 0.18, 7e-9 at E = 1e3, 1e4, 1e5 Pa: at 1e5 each contact is one node,
/// whose forces are exactly balanced and so lie in the rigid family, at its cone boundary).
#[test]
fn the_soft_third_force_resistance_tends_to_the_rigid_optimum_as_e_grows() {
    use squeeze2d::ThirdForce;
    let mut rows = Vec::new();
    for e in [1e3, 1e4, 1e5] {
        let su = setup(|s| {
            s.shape = Some(softgrasp_mesh::generate::planar::Planar::Disc { radius: 2.0 });
            s.edge = Some(2.0 / 16.0);
            s.young = e;
            s.mu = 0.8;
            s.contacts = Some([[-1.0, -3f64.sqrt()], [0.0, 2.0]]);
        });
        let (r, run) = squeeze2d::resist_third_force(
            &su,
            ThirdForce {
                point: [2.0, 0.0],
                force: [-2.0, 0.0],
            },
        )
        .unwrap();
        run.invariants.within_spec().unwrap();
        // Held in place, in equilibrium with the push.
        assert!(run.rigid_motion_component.relative <= 1e-10);
        let f = r.finger_forces;
        let res = (f[0][0] + f[1][0] - 2.0).hypot(f[0][1] + f[1][1]);
        assert!(res < 1e-9, "forces {f:?} do not balance the push");
        // A smaller squeeze does not resist it.
        let lower_t = {
            let g = su.grip;
            let k = 0.9;
            let t = r.translations;
            let c = [0.5 * (t[0][0] + t[1][0]), 0.5 * (t[0][1] + t[1][1])];
            let h = [0.5 * (t[0][0] - t[1][0]), 0.5 * (t[0][1] - t[1][1])];
            let hg = h[0] * g[0] + h[1] * g[1];
            let h2 = [h[0] - (1.0 - k) * hg * g[0], h[1] - (1.0 - k) * hg * g[1]];
            [[c[0] + h2[0], c[1] + h2[1]], [c[0] - h2[0], c[1] - h2[1]]]
        };
        let norm = lower_t.iter().flatten().map(|x| x * x).sum::<f64>().sqrt();
        let lower = su.run_pushed(lower_t, norm, Some((r.node, [-2.0, 0.0])));
        let resisted = matches!(&lower, Ok(run) if run.status.completed() && run.held);
        assert!(!resisted, "E = {e}: 90 % of the squeeze still resists");
        let d = r.rigid.relative_difference.unwrap();
        eprintln!(
            "E {e:e}: work {:.4e} J, W·E {:.4e}, force difference {d:.3e}",
            r.work,
            r.work * e
        );
        rows.push((e, r.work, d));
    }
    for w in rows.windows(2) {
        assert!(w[1].1 < w[0].1, "work must fall with E: {rows:?}");
        assert!(
            w[1].2 < w[0].2,
            "forces must approach the rigid optimum: {rows:?}"
        );
        let ratio = (w[1].1 * w[1].0) / (w[0].1 * w[0].0);
        assert!((ratio - 1.0).abs() < 0.1, "work not ∝ 1/E: {rows:?}");
    }
    assert!(rows[2].2 < 1e-6, "{rows:?}");
}
