//! `softgrasp contact`: indentation summary/JSON, dump → replay gives the same events, bad input exits 2.
mod support;
use support::*;

#[test]
fn indent_dump_and_replay_agree() {
    let dir = tempfile::tempdir().unwrap();
    let (r1, p, r2) = (
        dir.path().join("r1.json"),
        dir.path().join("p.json"),
        dir.path().join("r2.json"),
    );
    let out = bin()
        .args([
            "--quiet", "contact", "indent", "--cells", "3", "--size", "8",
        ])
        .arg("--json")
        .arg(&r1)
        .arg("--dump")
        .arg(&p)
        .output()
        .unwrap();
    assert_ok(&out);
    let out = bin()
        .args(["--quiet", "contact", "replay"])
        .arg(&p)
        .arg("--json")
        .arg(&r2)
        .output()
        .unwrap();
    assert_ok(&out);
    let a: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&r1).unwrap()).unwrap();
    let b: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&r2).unwrap()).unwrap();
    assert_eq!(a["results"]["events"], b["results"]["events"]);
    assert_eq!(
        a["results"]["obstacle_forces"],
        b["results"]["obstacle_forces"]
    );
    let ev = a["results"]["event_counts"].as_array().unwrap();
    assert!(
        ev[0].as_u64().unwrap() > 0 && ev[1].as_u64().unwrap() == 0,
        "{ev:?}"
    );
    let h = &a["results"]["hertz"];
    let ratio =
        h["contact_radius_fem"].as_f64().unwrap() / h["contact_radius_hertz"].as_f64().unwrap();
    assert!((ratio - 1.0).abs() < 0.1, "contact radius ratio {ratio}");
}

#[test]
fn bad_input_exits_2() {
    let out = bin()
        .args(["--quiet", "contact", "indent", "--radius", "-1"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    for turn in ["0", "-0.1", "nan"] {
        let out = bin()
            .args(["--quiet", "contact", "indent"])
            .arg(format!("--max-slip-turn={turn}"))
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "--max-slip-turn {turn}");
        assert!(
            String::from_utf8_lossy(&out.stderr).contains("--max-slip-turn"),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.json");
    std::fs::write(&p, "{\"dimension\": \"3d\", \"body\": 1}").unwrap();
    let out = bin()
        .args(["--quiet", "contact", "replay"])
        .arg(&p)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("bad.json"));
}
