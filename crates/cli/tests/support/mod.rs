//! Helpers shared by the CLI integration tests.
#![allow(dead_code)]
use std::path::Path;
use std::process::{Command, Output};

/// The `softgrasp` binary under test.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_softgrasp"))
}

/// Reads a JSON file written by a command.
pub fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// A JSON number (panics naming the value otherwise).
pub fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// Asserts that a command succeeded, showing its stderr otherwise.
pub fn assert_ok(out: &Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The write end of a pipe whose reader has already exited: every write to it fails with
/// a broken pipe (EPIPE), deterministically (no race with a reader such as `head -1`).
#[cfg(unix)]
pub fn closed_pipe() -> std::process::Stdio {
    let mut reader = Command::new("true")
        .stdin(std::process::Stdio::piped())
        .spawn()
        .expect("spawn true");
    let write_end = reader.stdin.take().expect("piped stdin");
    reader.wait().expect("true exits");
    write_end.into()
}

/// Standard output to `/dev/full`: every write fails with "no space left on device".
#[cfg(target_os = "linux")]
pub fn dev_full() -> std::process::Stdio {
    std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .expect("open /dev/full")
        .into()
}

/// Asserts exit 2 with `needle` in stderr and that `dir` holds exactly the files `keep`
/// (a failed run leaves no output behind).
pub fn assert_exit2_nothing_written(out: &Output, needle: &str, dir: &Path, keep: &[&str]) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains(needle), "stderr lacks {needle:?}: {err}");
    let mut left: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    let mut keep: Vec<String> = keep.iter().map(|s| s.to_string()).collect();
    keep.sort();
    assert_eq!(left, keep, "files left behind after exit 2 ({err})");
}

/// An ASCII STL of the cube `[0, side]³`: 12 triangles, outward (right-hand rule).
pub fn cube_stl(side: f64) -> String {
    let p = |i: usize| {
        [
            side * (i & 1) as f64,
            side * ((i >> 1) & 1) as f64,
            side * ((i >> 2) & 1) as f64,
        ]
    };
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let mut s = String::from("solid c\n");
    for q in quads {
        for t in [[q[0], q[1], q[2]], [q[0], q[2], q[3]]] {
            s += "facet normal 0 0 0\nouter loop\n";
            for i in t {
                let v = p(i);
                s += &format!("vertex {} {} {}\n", v[0], v[1], v[2]);
            }
            s += "endloop\nendfacet\n";
        }
    }
    s += "endsolid c\n";
    s
}
