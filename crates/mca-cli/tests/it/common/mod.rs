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

/// `--set` flags of a tiny explicit scene: a solid 3 × 3 × 4 d fcc brick of the default scene
/// to 0.3 % strain at 2 m/s (a fraction of a second).
pub const TINY: &[&str] = &[
    "--set",
    "sample.base=3",
    "--set",
    "sample.height=4",
    "--set",
    "sample.porosity=0",
    "--set",
    "loading.max_strain=0.003",
    "--set",
    "loading.velocity_m_s=2",
];

/// Starts, in the background, a default-scene run into `out` that takes minutes (a base-8
/// brick loaded slowly, with the step cap raised), for tests that stop or race it.
pub fn spawn_long_run(out: &std::path::Path) -> std::process::Child {
    spawn_long_run_with(out, &[])
}

/// [`spawn_long_run`] with more flags.
pub fn spawn_long_run_with(out: &std::path::Path, extra: &[&str]) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_mca"))
        .args([
            "run",
            "--threads",
            "1",
            "--out",
            out.to_str().unwrap(),
            "--set",
            "sample.base=8",
            "--set",
            "sample.height=12",
            "--set",
            "loading.velocity_m_s=0.05",
            "--set",
            "loading.max_steps=100000000",
        ])
        .args(extra)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("spawn mca")
}

/// Waits (up to a minute, else the test fails naming `what`) until `out/log.txt` satisfies
/// `ready`: how the tests that stop or race a background run know it has started.
pub fn wait_for_log(out: &std::path::Path, what: &str, ready: impl Fn(&str) -> bool) {
    let start = std::time::Instant::now();
    while !std::fs::read_to_string(out.join("log.txt")).is_ok_and(|t| ready(&t)) {
        assert!(
            start.elapsed() < std::time::Duration::from_secs(60),
            "{what}"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
}
