//! End-to-end tests of the static path: `mca modulus` and `run.solver = "static"` (the files,
//! the summary's fields, agreement with the explicit path, the bad-input contract).

use std::path::PathBuf;
use std::process::Output;

use crate::common::mca;

fn temp_dir(name: &str) -> PathBuf {
    crate::common::temp_dir("modulus-cli", name)
}

/// A small solid elastic brick: 5 × 5 × 7.5 d fcc, loaded (explicit path) to 0.3 % strain.
const SMALL: &[&str] = &[
    "--set",
    "sample.base=5",
    "--set",
    "sample.height=7.5",
    "--set",
    "sample.porosity=0.2",
    "--set",
    "material.strength_pa=inf",
    "--set",
    "fracture.criterion=none",
    "--set",
    "loading.max_strain=0.003",
];

fn summary(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn modulus_agrees_with_the_explicit_run_and_writes_its_files() {
    let out = temp_dir("files");
    let mut args = vec!["modulus", "--json", "--out", out.to_str().unwrap()];
    args.extend_from_slice(SMALL);
    let s = summary(&mca(&args));
    let on_disk: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s, on_disk);
    assert!(out.join("scene.toml").exists());
    assert!(!out.join("diagram.csv").exists(), "no loading history");
    assert_eq!(s["solver"], "static");
    assert_eq!(s["complete"], true);
    assert!(s["strength_pa"].is_null(), "not computed, so not reported");
    assert!(s["iterations"].as_u64().unwrap() > 0);

    // `mca run` with run.solver = "static" is the same solve
    let mut args = vec!["run", "--json", "--set", "run.solver=static", "--out"];
    let out2 = temp_dir("run-static");
    args.push(out2.to_str().unwrap());
    args.extend_from_slice(SMALL);
    let s2 = summary(&mca(&args));
    assert_eq!(s["e_eff_pa"], s2["e_eff_pa"]);

    // the explicit path on the same porous sample: the static-against-explicit acceptance is 1 %; the
    // explicit E_eff is a secant slope of a dynamic loading, so 1 % is its own error budget
    let out3 = temp_dir("explicit");
    let mut args = vec!["run", "--json", "--out", out3.to_str().unwrap()];
    args.extend_from_slice(SMALL);
    let e = summary(&mca(&args));
    assert_eq!(e["solver"], "explicit");
    let (es, ee) = (
        s["e_eff_pa"].as_f64().unwrap(),
        e["e_eff_pa"].as_f64().unwrap(),
    );
    assert!((es / ee - 1.0).abs() < 0.01, "static {es} explicit {ee}");
    let (ns, ne) = (s["nu_eff"].as_f64().unwrap(), e["nu_eff"].as_f64().unwrap());
    assert!((ns - ne).abs() < 0.01, "nu static {ns} explicit {ne}");
    for d in [out, out2, out3] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn bad_static_values_are_refused_before_anything_is_written() {
    for (command, set, names) in [
        ("modulus", "static.strain=0.5", "static.strain"),
        ("modulus", "static.tolerance=0", "static.tolerance"),
        ("modulus", "static.method=newton", "static.method"),
        ("run", "run.solver=implicit", "run.solver"),
    ] {
        let out = temp_dir("bad");
        let o = mca(&[command, "--set", set, "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{set}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(names), "{set}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(!out.exists(), "{set}: nothing written");
    }
    // the static solver has no time steps to snapshot
    let o = mca(&["modulus", "--vtk", "10", "--out", "/nonexistent/x"]);
    assert_eq!(o.status.code(), Some(2));
}
