//! End-to-end tests of `mca sample`: output, overrides and the bad-input contract
//! (one-line error naming the key, exit code 2, nothing on stdout).

use std::process::Output;

use crate::common::mca;

fn json(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON object")
}

#[test]
fn default_scene_builds() {
    let v = json(&mca(&["sample", "--json"]));
    assert_eq!(v["packing"], "fcc");
    let n_sites = v["n_sites"].as_u64().unwrap() as f64;
    let target = v["porosity_target"].as_f64().unwrap();
    let pores = v["n_pores"].as_u64().unwrap() as f64;
    assert_eq!(pores, (target * n_sites).round());
}

#[test]
fn set_overrides_a_key_and_same_seed_is_identical() {
    let a = mca(&[
        "sample",
        "--set",
        "sample.porosity=0.3",
        "--set",
        "sample.seed=9",
        "--json",
    ]);
    let b = mca(&[
        "sample",
        "--set",
        "sample.porosity=0.3",
        "--set",
        "sample.seed=9",
        "--json",
    ]);
    assert_eq!(a.stdout, b.stdout);
    let v = json(&a);
    assert!((v["porosity"].as_f64().unwrap() - 0.3).abs() < 1.0 / v["n_sites"].as_f64().unwrap());
}

#[test]
fn quickstart_config_builds() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/quickstart.toml");
    let v = json(&mca(&["sample", path, "--json"]));
    assert!(v["n_automata"].as_u64().unwrap() > 0);
}

fn assert_input_error(args: &[&str], names: &str) {
    let out = mca(args);
    assert_eq!(out.status.code(), Some(2), "{args:?}");
    assert!(out.stdout.is_empty(), "nothing written on bad input");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "one-line error: {err}");
    assert!(err.contains(names), "error should name `{names}`: {err}");
}

#[test]
fn bad_input_is_one_line_naming_the_key_with_exit_2() {
    assert_input_error(
        &["sample", "--set", "sample.porosity=1.5"],
        "sample.porosity",
    );
    assert_input_error(&["sample", "--set", "sample.porosity=-0.1"], "[0, 1)");
    assert_input_error(&["sample", "--set", "sample.base=1"], "sample.base");
    assert_input_error(&["sample", "--set", "sample.base=ten"], "sample.base");
    assert_input_error(&["sample", "--set", "sample.porosty=0.1"], "porosty");
    assert_input_error(&["sample", "--set", "sample.packing=hcp"], "sample.packing");
    assert_input_error(&["sample", "--set", "samples.base=3"], "samples");
    assert_input_error(&["sample", "--set", "nokey"], "nokey");
    assert_input_error(
        &["sample", "/nonexistent/scene.toml"],
        "/nonexistent/scene.toml",
    );
    let dir = std::env::temp_dir().join(format!("mca-sample-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[sample\nbase = 3\n").unwrap();
    assert_input_error(&["sample", bad.to_str().unwrap()], "malformed TOML");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn every_shipped_scene_builds() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs");
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let v = json(&mca(&["sample", path.to_str().unwrap(), "--json"]));
            assert!(v["n_automata"].as_u64().unwrap() > 0, "{}", path.display());
        }
    }
}
