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
