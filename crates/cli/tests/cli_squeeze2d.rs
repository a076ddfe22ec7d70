//! `softgrasp squeeze2d`: the default run, its JSON and output files, the pure and stable
//! modes, scenario files, bad input exits 2 naming the key or flag.
mod support;
use support::*;

#[test]
fn default_squeeze_writes_events_segments_and_pictures() {
    let dir = tempfile::tempdir().unwrap();
    let (j, out) = (dir.path().join("r.json"), dir.path().join("out"));
    let o = bin()
        .args(["squeeze2d", "--json"])
        .arg(&j)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_ok(&o);
    let v = json(&j);
    let r = &v["results"];
    assert_eq!(r["mode"], "given");
    let run = &r["run"];
    assert_eq!(run["status"]["status"], "completed");
    let events = run["events"].as_array().unwrap();
    assert!(events.len() >= 4);
    for e in events {
        assert!(["A", "B", "C", "D"].contains(&e["kind"].as_str().unwrap()));
        assert!(f(&e["squeeze"]) >= 0.0);
    }
    let last = run["history"].as_array().unwrap().last().unwrap();
    for k in 0..2 {
        let seg = &last["contact_segments"][k];
        assert!(!seg["nodes"].as_array().unwrap().is_empty());
        assert!(f(&seg["length"]) > 0.0);
        assert!(!seg["parts"].as_array().unwrap().is_empty());
    }
    let ff = &last["finger_forces"];
    assert!((f(&ff[0][0]) + f(&ff[1][0])).abs() < 1e-9 * f(&ff[0][0]).abs());
    assert!(f(&last["work"]) > 0.0);
    assert!(f(&run["rigid_motion_component"]["relative"]) >= 0.0);
    for name in [
        "squeeze2d.pvd",
        "squeeze2d_0000.vtu",
        "squeeze.png",
        "squeeze.svg",
        "finger_force.png",
        "contact_segments.svg",
    ] {
        let p = out.join(name);
        assert!(
            std::fs::metadata(&p)
                .map(|m| m.len() > 100)
                .unwrap_or(false),
            "{name}"
        );
    }
}

#[test]
fn pure_and_stable_modes_from_a_scenario_file() {
    let dir = tempfile::tempdir().unwrap();
    let sc = dir.path().join("s.toml");
    std::fs::write(&sc, "example = \"ellipse\"\naxis = 30.0\nmode = \"pure\"\n").unwrap();
    let j = dir.path().join("p.json");
    let o = bin()
        .arg("squeeze2d")
        .arg("--scenario")
        .arg(&sc)
        .arg("--json")
        .arg(&j)
        .output()
        .unwrap();
    assert_ok(&o);
    let r = &json(&j)["results"];
    assert_eq!(r["mode"], "pure");
    assert!(f(&r["run"]["rigid_motion_component"]["relative"]) < 1e-10);
    assert!(f(&r["pure"]["iterations"]) >= 1.0);
    let j2 = dir.path().join("s.json");
    let o = bin()
        .arg("squeeze2d")
        .arg("--scenario")
        .arg(&sc)
        .args(["--mode", "stable", "--json"])
        .arg(&j2)
        .output()
        .unwrap();
    assert_ok(&o);
    let r = &json(&j2)["results"];
    assert_eq!(r["mode"], "stable");
    assert!(r["stable"]["sweep"].as_array().unwrap().len() >= 10);
    // Comma-separated flags with negative leading values.
    let o = bin()
        .args([
            "squeeze2d",
            "-q",
            "--contacts",
            "-0.05,0,0.05,0",
            "--direction",
            "1,0,-1,0",
        ])
        .output()
        .unwrap();
    assert_ok(&o);
    // The example scenario parses.
    let o = bin()
        .args(["squeeze2d", "--print-example"])
        .output()
        .unwrap();
    assert_ok(&o);
    let ex = dir.path().join("ex.toml");
    std::fs::write(&ex, &o.stdout).unwrap();
    let o = bin()
        .arg("squeeze2d")
        .arg("--scenario")
        .arg(&ex)
        .arg("-q")
        .output()
        .unwrap();
    assert_ok(&o);
}

#[test]
fn a_third_force_is_resisted_with_the_least_work_and_compared_with_the_rigid_optimum() {
    let dir = tempfile::tempdir().unwrap();
    let j = dir.path().join("t.json");
    let o = bin()
        .args([
            "squeeze2d",
            "--young",
            "1e5",
            "--mu",
            "0.8",
            "--contacts",
            "-0.05,0,0.05,0",
            "--push",
            "0,0.05,0,-0.5",
            "--json",
        ])
        .arg(&j)
        .output()
        .unwrap();
    assert_ok(&o);
    let r = &json(&j)["results"];
    let t = &r["third_force"];
    assert!(f(&t["work"]) > 0.0);
    assert!(f(&t["sigma"]) >= f(&t["sigma_min"]));
    assert!(f(&t["rigid"]["relative_difference"]) < 0.5);
    assert!(f(&r["run"]["rigid_motion_component"]["relative"]) < 1e-10);
    // The finger forces balance the push.
    let ff = &t["finger_forces"];
    assert!((f(&ff[0][1]) + f(&ff[1][1]) - 0.5).abs() < 1e-9);
}

#[test]
fn bad_input_exits_2_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    for (toml, needle) in [
        ("mu = -1.0\n", "mu"),
        ("young = 0.0\n", "young"),
        ("poisson = 0.6\n", "poisson"),
        ("squeeze = -0.01\n", "squeeze"),
        ("example = \"cube\"\n", "cube"),
        ("fnord = 1\n", "fnord"),
        ("mode = \"sideways\"\n", "sideways"),
        ("direction = [[0.0, 0.0], [0.0, 0.0]]\n", "direction"),
        (
            "mode = \"pure\"\ndirection = [[1.0, 0.0], [-1.0, 0.0]]\n",
            "direction",
        ),
        ("edge = \"big\"\n", "edge"),
        ("[engine]\ngap_tol = -1.0\n", "gap_tol"),
        (
            "third_force = { point = [0.0, 0.05], force = [0.0, 0.0] }\n",
            "third_force",
        ),
        (
            "mode = \"pure\"\nthird_force = { point = [0.0, 0.05], force = [0.0, -1.0] }\n",
            "third_force",
        ),
        ("third_force = { point = [0.0, 0.05] }\n", "force"),
    ] {
        let sc = dir.path().join("bad.toml");
        std::fs::write(&sc, toml).unwrap();
        let o = bin()
            .arg("squeeze2d")
            .arg("--scenario")
            .arg(&sc)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{toml}: {err}");
        assert!(err.contains(needle), "{toml}: stderr lacks {needle}: {err}");
    }
    for (flags, needle) in [
        (vec!["--finger", "pointy"], "pointy"),
        (vec!["--object", "cube"], "cube"),
        (vec!["--mesh", "/nonexistent/m.msh"], "nonexistent"),
        (vec!["--thickness", "nan"], "thickness"),
        (vec!["--contacts", "-0.05,0"], "--contacts"),
    ] {
        let o = bin().arg("squeeze2d").args(&flags).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{flags:?}: {err}");
        assert!(
            err.contains(needle),
            "{flags:?}: stderr lacks {needle}: {err}"
        );
    }
}
