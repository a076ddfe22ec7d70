//! `softgrasp grasp2d` / `grasp3d` end to end: the built-in examples against the thesis and
//! hand calculations, exit codes, error messages, determinism and output files.
mod support;
use support::*;

use std::process::Output;

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("runs")
}

#[test]
fn disc_example_json_reproduces_thesis_values() {
    let dir = tempfile::tempdir().unwrap();
    let j = dir.path().join("disc.json");
    let svg = dir.path().join("disc.svg");
    let out = run(&[
        "grasp2d",
        "--example",
        "disc",
        "--json",
        j.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert_ok(&out);
    let v = json(&j);
    assert_eq!(v["command"], "grasp2d");
    let r = &v["results"];
    assert_eq!(r["status"], "optimal");
    assert!((f(&r["forces"][0][0]) - 1.30468).abs() < 5e-6);
    assert!((f(&r["objective"]) - 2.72956).abs() < 5e-6);
    assert_eq!(r["active_cones"], serde_json::json!([1]));
    assert_eq!(r["contacts"][1]["state"], "edge");
    assert_eq!(r["force_closure"]["force_closure"], true);
    assert!((f(&r["reduced"]["f1x"]) - 1.30468).abs() < 5e-6);
    assert!((f(&r["reduced"]["objective"]) - 2.72956).abs() < 5e-6);
    assert_eq!(r["cross_check"]["agree"], true);
    assert!(f(&r["kkt"]["stationarity"]) < 1e-8);
    // Inputs echoed with defaults filled in.
    assert_eq!(v["inputs"]["settings"]["objective"], "sum_normal_squared");
    assert_eq!(v["inputs"]["contact"][1]["mu"], 0.8);
    let s = std::fs::read_to_string(&svg).unwrap();
    assert!(s.contains("<svg") && s.contains("on cone edge"));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("active cones: [1]"), "{text}");
}

#[test]
fn printed_example_is_the_builtin_scenario_and_results_are_deterministic() {
    let dir = tempfile::tempdir().unwrap();
    let out = run(&["grasp2d", "--print-example"]);
    assert!(out.status.success());
    let toml = dir.path().join("disc.toml");
    std::fs::write(&toml, &out.stdout).unwrap();
    let (a, b) = (dir.path().join("a.json"), dir.path().join("b.json"));
    let o1 = run(&[
        "-q",
        "grasp2d",
        toml.to_str().unwrap(),
        "--json",
        a.to_str().unwrap(),
    ]);
    let o2 = run(&[
        "-q",
        "grasp2d",
        "--example",
        "disc",
        "--json",
        b.to_str().unwrap(),
    ]);
    assert!(o1.status.success() && o2.status.success());
    assert!(o1.stdout.is_empty(), "--quiet prints nothing");
    assert_eq!(json(&a)["results"], json(&b)["results"]);
    assert_eq!(json(&a)["inputs"], json(&b)["inputs"]);
}

#[test]
fn bad_toml_exits_2_naming_field_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.toml");
    // Missing mu in the second contact.
    std::fs::write(
        &p,
        "[[contact]]\nposition = [0.0, 1.0]\nnormal = [0.0, -1.0]\nmu = 0.5\n\n[[contact]]\nposition = [0.0, -1.0]\nnormal = [0.0, 1.0]\n",
    )
    .unwrap();
    let out = run(&["grasp2d", p.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("mu") && err.contains("line"), "{err}");
    assert!(err.contains("bad.toml"), "{err}");
    // Unknown key, named with its line.
    std::fs::write(
        &p,
        "[[contact]]\nposition = [0.0, 1.0]\nnormal = [0.0, -1.0]\nmu = 0.5\nfriction = 2\n",
    )
    .unwrap();
    let out = run(&["grasp2d", p.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("friction") && err.contains("line 5"), "{err}");
    // Degenerate data: zero normal, named by contact.
    std::fs::write(
        &p,
        "[[contact]]\nposition = [0.0, 1.0]\nnormal = [0.0, -1.0]\nmu = 0.5\n[[contact]]\nposition = [0.0, -1.0]\nnormal = [0.0, 0.0]\nmu = 0.5\n",
    )
    .unwrap();
    let out = run(&["grasp2d", p.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("contact 1: normal is zero"), "{err}");
    // Negative friction.
    std::fs::write(
        &p,
        "[[contact]]\nposition = [0.0, 1.0]\nnormal = [0.0, -1.0]\nmu = -0.5\n",
    )
    .unwrap();
    let out = run(&["grasp2d", p.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("contact 0: friction"));
}

#[test]
fn infeasible_grasp_exits_1_with_status() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("inf.toml");
    // Frictionless antipodal fingers cannot resist a force across the finger line.
    std::fs::write(
        &p,
        r#"
[[contact]]
position = [-1.0, 0.0]
normal = [1.0, 0.0]
mu = 0.0
[[contact]]
position = [1.0, 0.0]
normal = [-1.0, 0.0]
mu = 0.0
[[load]]
kind = "force"
point = [0.0, 0.0]
force = [0.0, -1.0]
"#,
    )
    .unwrap();
    let j = dir.path().join("inf.json");
    let out = run(&[
        "grasp2d",
        p.to_str().unwrap(),
        "--json",
        j.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let v = json(&j);
    assert_eq!(v["results"]["status"], "infeasible");
    assert_eq!(v["results"]["reduced"]["status"], "infeasible");
    assert_eq!(v["results"]["force_closure"]["force_closure"], false);
}

#[test]
fn tripod_example_matches_hand_calculation() {
    // Three fingers at 120° on the equator, each carrying W/3 by friction at the cone edge:
    // f_n = W / (3 μ) = 0.2 · 9.8 / 1.5.
    let dir = tempfile::tempdir().unwrap();
    let j = dir.path().join("t.json");
    let out = run(&[
        "-q",
        "grasp3d",
        "--example",
        "tripod",
        "--json",
        j.to_str().unwrap(),
    ]);
    assert_ok(&out);
    let r = &json(&j)["results"];
    assert_eq!(r["status"], "optimal");
    assert!((f(&r["objective"]) - 0.2 * 9.8 / 1.5).abs() < 1e-7);
    assert_eq!(r["active_cones"], serde_json::json!([0, 1, 2]));
    assert_eq!(r["force_closure"]["force_closure"], true);
    assert!(f(&r["epsilon"]["epsilon"]) <= f(&r["epsilon"]["upper_bound"]));
    let out = run(&["grasp3d", "--print-example"]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("[[contact]]"));
}

/// Regression (issue #14): a 3-component position (or normal) in a grasp2d scenario was
/// silently truncated to its first two components; a 4-component one in grasp3d likewise.
/// Now exit 2 naming the file, the line and the length.
#[test]
fn wrong_length_positions_are_errors_not_truncated() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("p3.toml");
    let two = "[[contact]]\nposition = [0.0, 1.0]\nnormal = [0.0, -1.0]\nmu = 0.5\n";
    for (cmd, text, line) in [
        (
            "grasp2d",
            format!(
                "{two}[[contact]]\nposition = [0.0, -1.0, 5.0]\nnormal = [0.0, 1.0]\nmu = 0.5\n"
            ),
            "line 6",
        ),
        (
            "grasp2d",
            format!(
                "{two}[[contact]]\nposition = [0.0, -1.0]\nnormal = [0.0, 1.0, 0.0]\nmu = 0.5\n"
            ),
            "line 7",
        ),
        (
            "grasp3d",
            "[[contact]]\nposition = [0.0, 0.0, 1.0, 2.0]\nnormal = [0.0, 0.0, -1.0]\nmu = 0.5\n"
                .to_string(),
            "line 2",
        ),
    ] {
        std::fs::write(&p, &text).unwrap();
        let out = run(&[cmd, p.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{cmd} {text}: {err}");
        assert!(
            err.contains("p3.toml") && err.contains(line) && err.contains("invalid length"),
            "{cmd} {text}: {err}"
        );
    }
}

/// Regression (issue #14): μ = 1e308 overflowed inside the SVD of the ε-quality rank test,
/// which panicked on the NaN (exit 101). Now the run ends with an outcome (not a panic) and
/// never claims success with such cones.
#[test]
fn huge_friction_is_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("mu.toml");
    let ex = run(&["grasp2d", "--print-example"]);
    let text = String::from_utf8(ex.stdout)
        .unwrap()
        .replace("mu = 0.8", "mu = 1e308");
    assert!(text.contains("mu = 1e308"));
    std::fs::write(&p, text).unwrap();
    let out = run(&["grasp2d", p.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert!(matches!(out.status.code(), Some(1 | 2)), "{err}");
}
