//! Stability at the extremes through the command line (docs/stability-extremes.md): inputs the
//! explicit engine cannot handle exit with code 2 and a one-line error that names the key, the
//! allowed range and why, before anything is written; a run that blows up exits with code 1,
//! says why, and its summary carries no moduli.

use std::path::PathBuf;

use crate::common::mca;

fn temp_dir(name: &str) -> PathBuf {
    crate::common::temp_dir("extremes", name)
}

/// A solid base-5 brick (270 automata), elastic, to 0.2 % strain.
const SOLID5: &[&str] = &[
    "--set",
    "sample.base=5",
    "--set",
    "sample.height=7.5",
    "--set",
    "sample.porosity=0",
    "--set",
    "material.strength_pa=inf",
    "--set",
    "loading.max_strain=0.002",
];

/// `mca run` with `sets` on top of [`SOLID5`]; asserts exit 2, nothing written, and returns stderr.
fn refused(name: &str, sets: &[&str]) -> String {
    let out = temp_dir(name);
    let mut args = vec!["run", "--threads", "1", "--out", out.to_str().unwrap()];
    args.extend_from_slice(SOLID5);
    for s in sets {
        args.extend_from_slice(&["--set", s]);
    }
    let o = mca(&args);
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(2), "{name}: {err}");
    assert!(!out.exists(), "{name}: bad input wrote {}", out.display());
    assert_eq!(err.trim().lines().count(), 1, "{name}: {err}");
    err
}

#[test]
fn poisson_ratio_below_the_explicit_limit_exits_2() {
    let e = refused("nu", &["material.poisson_ratio=-0.9"]);
    assert!(
        e.contains("material.poisson_ratio = -0.9")
            && e.contains("must be in [-0.5, 0.49]")
            && e.contains("mca modulus"),
        "{e}"
    );
    let e = refused(
        "nu4",
        &["material.poisson_ratio=-0.3", "engine.predictor=four-pass"],
    );
    assert!(e.contains("must be in [-0.25, 0.49]"), "{e}");
    let e = refused("nu499", &["material.poisson_ratio=0.499"]);
    assert!(e.contains("must be in [-0.5, 0.49]"), "{e}");
}

#[test]
fn fast_loading_exits_2() {
    let e = refused(
        "fast",
        &["loading.velocity_m_s=500", "loading.max_strain=0.05"],
    );
    assert!(
        e.contains("loading.velocity_m_s = 500 is too fast") && e.contains("c_p"),
        "{e}"
    );
    let e = refused("ramp", &["loading.velocity_m_s=5"]);
    assert!(
        e.contains("loading.max_strain = 0.002 is reached inside the velocity ramp"),
        "{e}"
    );
}

#[test]
fn time_step_above_the_stable_limit_exits_2() {
    let e = refused("dt", &["engine.dt_factor=1.13"]);
    assert!(e.contains("above the stable limit"), "{e}");
}

#[test]
fn porosity_without_a_load_path_exits_2_from_sample_and_run() {
    let sets = [
        "--set",
        "sample.base=8",
        "--set",
        "sample.height=12",
        "--set",
        "sample.porosity=0.7",
    ];
    let mut args = vec!["sample"];
    args.extend_from_slice(&sets);
    let o = mca(&args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("no solid path between its loading layers"),
        "{err}"
    );
    let e = refused(
        "porosity",
        &["sample.base=8", "sample.height=12", "sample.porosity=0.7"],
    );
    assert!(
        e.contains("no solid path between its loading layers"),
        "{e}"
    );
}

/// The lagged predictor at ν = 0.3 loaded to fracture runs away; the run exits 1 with the
/// energy-balance error and a summary marked incomplete, with no moduli and no strength.
#[test]
fn a_runaway_exits_1_with_no_moduli() {
    let out = temp_dir("runaway");
    let mut args = vec![
        "run",
        "--json",
        "--threads",
        "1",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(SOLID5);
    args.extend_from_slice(&[
        "--set",
        "engine.predictor=lagged",
        "--set",
        "material.strength_pa=2e9",
        "--set",
        "loading.max_strain=0.05",
    ]);
    let o = mca(&args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("numerically unstable at step"), "{err}");
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(s["complete"], false);
    assert!(s["e_eff_pa"].is_null() && s["nu_eff"].is_null() && s["strength_pa"].is_null());
    assert!(out.join("diagram.csv").exists());
    let _ = std::fs::remove_dir_all(&out);
}
