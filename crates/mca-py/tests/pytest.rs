//! The Python package's test suite, run by `cargo test --workspace` (the one test command):
//! builds the wheel with maturin into a virtual environment under `target/py/`, installs it as
//! a user would, and runs pytest on `tests/python/`, with the `mca` and `xtask` binaries the
//! tests compare against.
//!
//! Needs `python3` with its `venv` module and PyPI (maturin, numpy, pytest, pandas, tqdm are
//! installed into the environment the first time; later runs reuse it). The builds have their
//! own target directory (`target/py/cargo`) and profile (`py-test`).

use std::path::{Path, PathBuf};
use std::process::Command;

/// The cargo profile of the wheel and the binaries (Cargo.toml: quick to compile, optimised
/// enough for the tests' physics). Not the test profile itself: cargo builds a library of that
/// profile as a test executable, which Python cannot load.
const PROFILE: &str = "py-test";

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .expect("workspace root")
}

/// Runs `cmd`, failing the test with its output when it fails.
fn run(cmd: &mut Command, what: &str) {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("{what}: cannot start {cmd:?}: {e}"));
    if !out.status.success() {
        panic!(
            "{what} failed ({}):\n{}\n{}",
            out.status,
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

/// A cargo or maturin command that builds into `target/py/cargo` (the wheel's profile shares
/// nothing with the outer `cargo test`'s), free of the outer cargo's per-package variables.
fn build_command(program: &Path, root: &Path) -> Command {
    let mut cmd = Command::new(program);
    cmd.current_dir(root)
        .env("CARGO_TARGET_DIR", root.join("target/py/cargo"))
        .env_remove("CARGO_MANIFEST_DIR")
        .env_remove("CARGO_PKG_NAME")
        .env_remove("CARGO_CRATE_NAME");
    cmd
}

#[test]
fn python_package_passes_its_pytest_suite() {
    let root = root();
    let py = root.join("target/py");
    let venv = py.join("venv");
    let python = venv.join("bin/python");
    if !python.exists() {
        run(
            Command::new("python3").args(["-m", "venv"]).arg(&venv),
            "creating the virtual environment (python3 -m venv; Debian: apt-get install python3-venv)",
        );
    }
    run(
        Command::new(&python).args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
            "maturin>=1.9,<2",
            "numpy",
            "pytest",
            "pandas",
            "tqdm",
        ]),
        "installing maturin, numpy, pytest, pandas and tqdm from PyPI",
    );

    // the wheel, as `pip install ./crates/mca-py` would build it
    let wheels = py.join("wheels");
    let _ = std::fs::remove_dir_all(&wheels);
    run(
        build_command(&venv.join("bin/maturin"), &root)
            .args([
                "build",
                "--profile",
                PROFILE,
                "-m",
                "crates/mca-py/Cargo.toml",
                "--out",
            ])
            .arg(&wheels)
            .arg("-i")
            .arg(&python),
        "maturin build",
    );
    let wheel = std::fs::read_dir(&wheels)
        .expect("the wheel directory")
        .flatten()
        .map(|e| e.path())
        .find(|p| p.extension().is_some_and(|e| e == "whl"))
        .expect("maturin wrote a wheel");
    run(
        Command::new(&python)
            .args([
                "-m",
                "pip",
                "install",
                "--quiet",
                "--disable-pip-version-check",
                "--force-reinstall",
                "--no-deps",
            ])
            .arg(&wheel),
        "installing the wheel",
    );

    // the binaries the tests compare with, built in the same target directory (shared artifacts)
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    run(
        build_command(Path::new(&cargo), &root).args([
            "build",
            "--profile",
            PROFILE,
            "-p",
            "mca-cli",
            "-p",
            "xtask",
            "--bin",
            "mca",
            "--bin",
            "xtask",
        ]),
        "building mca and xtask",
    );
    let bin = py.join("cargo").join(PROFILE);
    let out = Command::new(&python)
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
        .arg(root.join("crates/mca-py/tests/python"))
        .current_dir(&root)
        .env("MCA_BIN", bin.join("mca"))
        .env("XTASK_BIN", bin.join("xtask"))
        .output()
        .expect("run pytest");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!("{text}");
    assert!(out.status.success(), "pytest failed:\n{text}");
}
