//! Helpers shared by the end-to-end tests of the `mca` binary.

// each test binary compiles this module on its own and uses only some of it
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

/// Runs the `mca` binary built for these tests.
pub fn mca(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mca"))
        .args(args)
        .output()
        .expect("run mca")
}

/// A fresh, not yet existing directory under the system temp dir, unique per test binary
/// (`suite`) and test (`name`).
pub fn temp_dir(suite: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("mca-{suite}-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}
