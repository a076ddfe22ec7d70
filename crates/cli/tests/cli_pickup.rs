//! `softgrasp pickup`: the default run, its JSON and output files, dump → replay, scenario
//! files, bad input exits 2 naming the key or flag.
mod support;
use support::*;

#[test]
fn default_pickup_lifts_the_tomato_and_writes_everything() {
    let dir = tempfile::tempdir().unwrap();
    let (j, out, dump) = (
        dir.path().join("r.json"),
        dir.path().join("out"),
        dir.path().join("p.json"),
    );
    let o = bin()
        .arg("pickup")
        .arg("--json")
        .arg(&j)
        .arg("--out")
        .arg(&out)
        .arg("--dump")
        .arg(&dump)
        .output()
        .unwrap();
    assert_ok(&o);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("SUCCESS") && text.contains("tomato"),
        "{text}"
    );
    let v = json(&j);
    let r = &v["results"];
    assert_eq!(r["success"], true);
    assert!(r["reason"].is_null());
    for key in [
        "squeeze_depth",
        "rest_facet",
        "finger_forces",
        "work",
        "liftable_weight",
        "lift_tests",
        "peak_von_mises",
        "strain_energy",
        "events",
        "invariants",
        "rigid",
    ] {
        assert!(!r[key].is_null(), "results.{key} missing");
    }
    for key in ["finger1", "finger2", "table"] {
        assert!(r["contact_nodes"][key].is_array(), "contact_nodes.{key}");
    }
    assert!(f(&v["timing"]["time_s"]) > 0.0);
    // the liftable weight reaches the weight at the pass
    let lw = r["liftable_weight"].as_array().unwrap();
    let last = lw.last().unwrap();
    assert!((f(&last[0]) - f(&r["squeeze_depth"])).abs() < 1e-15);
    assert!(f(&last[1]) >= f(&r["weight"]) * (1.0 - 1e-9));
    for name in [
        "pickup.pvd",
        "pickup_0000.vtu",
        "liftable_weight.png",
        "liftable_weight.svg",
        "finger_force.png",
        "contacts.svg",
        "grasp.png",
        "grasp.svg",
        "margins.png",
        "margins.svg",
    ] {
        assert!(out.join(name).is_file(), "{name} not written");
    }
    // margins are on by default: one bar per test, the cap drawn
    assert!(r["margins"]["force"].is_array());
    let bars = std::fs::read_to_string(out.join("margins.svg")).unwrap();
    for word in ["+x", "-z", "+twist", "-twist", "cap"] {
        assert!(bars.contains(word), "margins.svg lacks {word}");
    }
    // the dump replays to a completed run whose fingers carry the weight
    let rj = dir.path().join("replay.json");
    let o = bin()
        .args(["--quiet", "contact", "replay"])
        .arg(&dump)
        .arg("--json")
        .arg(&rj)
        .output()
        .unwrap();
    assert_ok(&o);
    let rv = json(&rj);
    assert_eq!(rv["results"]["success"], true);
    assert_eq!(
        rv["results"]["events"].as_array().unwrap().len(),
        r["events"].as_array().unwrap().len()
    );
}

#[test]
fn printed_example_is_a_valid_scenario_and_flags_override_it() {
    let dir = tempfile::tempdir().unwrap();
    let o = bin().args(["pickup", "--print-example"]).output().unwrap();
    assert_ok(&o);
    let sc = dir.path().join("s.toml");
    std::fs::write(&sc, &o.stdout).unwrap();
    let j = dir.path().join("r.json");
    let o = bin()
        .args(["--quiet", "pickup", "--scenario"])
        .arg(&sc)
        .args(["--mu", "0.6", "--json"])
        .arg(&j)
        .output()
        .unwrap();
    assert!(o.status.code() == Some(0) || o.status.code() == Some(1));
    let v = json(&j);
    assert_eq!(v["inputs"]["body"]["object"], "orange");
    assert_eq!(f(&v["inputs"]["mu"]), 0.6);
    assert_eq!(f(&v["results"]["mu"][0]), 0.6);
}

#[test]
fn bad_input_exits_2_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&str, &str); 4] = [
        ("unknown = 1\n", "unknown"),
        ("radius = \"big\"\n", "radius"),
        ("radius = -0.01\n", "radius"),
        ("[body]\nobject = \"banana\"\n", "banana"),
    ];
    for (toml, key) in cases {
        let sc = dir.path().join("bad.toml");
        std::fs::write(&sc, toml).unwrap();
        let o = bin()
            .arg("pickup")
            .arg("--scenario")
            .arg(&sc)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{toml}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(key), "{toml}: {err}");
    }
    for (flags, word) in [
        (vec!["--step", "0"], "step"),
        (vec!["--mu", "-1"], "mu"),
        (vec!["--height", "0.5"], "height"),
        (vec!["--tilt", "95"], "tilt"),
        (vec!["--object", "orange", "--weight", "-2"], "weight"),
    ] {
        let o = bin().arg("pickup").args(&flags).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{flags:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(word), "{flags:?}: {err}");
    }
}

#[test]
fn young_vs_work_study_prints_rows_and_writes_json_and_plots() {
    let dir = tempfile::tempdir().unwrap();
    let j = dir.path().join("s.json");
    let out = dir.path().join("plots");
    let o = bin()
        .args(["study", "young-vs-work", "--young", "2e4,6e4", "--json"])
        .arg(&j)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_ok(&o);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("| 2.000e4 |") && text.contains("| 6.000e4 |"),
        "{text}"
    );
    let v = json(&j);
    let rows = v["results"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    // a stiffer object needs more finger work to be lifted (docs/commands/study.md)
    assert!(f(&rows[1]["work"]) > f(&rows[0]["work"]), "{rows:?}");
    assert!(out.join("young_vs_work.png").is_file());
    let o = bin()
        .args(["study", "young-vs-work", "--young", "-1"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}
