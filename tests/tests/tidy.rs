//! Repository tidy checks, run by `cargo test` (in the style of rust-analyzer's `tidy.rs`).
//!
//! The layer rule: mca crates depend on each other in one direction only,
//! `mca-percolation` < `mca-lattice` < `mca-core` < `mca-cli` < `xtask`, with `mca-fit`
//! standing alone beside them (used by `mca-cli` and `xtask`). A crate may depend only on
//! crates of a strictly lower layer.

use std::path::{Path, PathBuf};

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

/// The layer of each mca crate, lowest first. `None` marks a crate that may be used by
/// higher layers but must itself depend on no mca crate.
fn allowed_mca_dependencies(krate: &str) -> Option<&'static [&'static str]> {
    Some(match krate {
        "mca-percolation" => &[],
        "mca-fit" => &[],
        "mca-lattice" => &["mca-percolation"],
        "mca-core" => &["mca-lattice", "mca-percolation"],
        "mca-cli" => &["mca-core", "mca-lattice", "mca-percolation", "mca-fit"],
        "xtask" => &[
            "mca-cli",
            "mca-core",
            "mca-lattice",
            "mca-percolation",
            "mca-fit",
        ],
        "mca-tests" => &[
            "mca-cli",
            "mca-core",
            "mca-lattice",
            "mca-percolation",
            "mca-fit",
        ],
        _ => return None,
    })
}

fn manifests() -> Vec<PathBuf> {
    let root = workspace_root();
    let mut out: Vec<PathBuf> = std::fs::read_dir(root.join("crates"))
        .unwrap()
        .map(|e| e.unwrap().path().join("Cargo.toml"))
        .filter(|p| p.exists())
        .collect();
    out.push(root.join("xtask/Cargo.toml"));
    out.push(root.join("tests/Cargo.toml"));
    out.sort();
    out
}

/// Every dependency name in every dependency table of a manifest (normal, dev, build).
fn dependency_names(manifest: &toml::Table) -> Vec<String> {
    let mut names = Vec::new();
    for table in ["dependencies", "dev-dependencies", "build-dependencies"] {
        if let Some(toml::Value::Table(t)) = manifest.get(table) {
            names.extend(t.keys().cloned());
        }
    }
    names
}

#[test]
fn mca_crates_depend_in_one_direction_only() {
    let mut violations = Vec::new();
    for path in manifests() {
        let text = std::fs::read_to_string(&path).unwrap();
        let manifest: toml::Table = toml::from_str(&text).unwrap();
        let name = manifest["package"]["name"].as_str().unwrap().to_string();
        let allowed = allowed_mca_dependencies(&name).unwrap_or_else(|| {
            panic!(
                "{}: crate `{name}` has no layer in tests/tests/tidy.rs",
                path.display()
            )
        });
        for dep in dependency_names(&manifest) {
            let is_ours = dep.starts_with("mca-") || dep == "xtask";
            if is_ours && !allowed.contains(&dep.as_str()) {
                violations.push(format!("{name} -> {dep} ({})", path.display()));
            }
        }
    }
    assert!(
        violations.is_empty(),
        "layer rule broken:\n{}",
        violations.join("\n")
    );
}

#[test]
fn every_crate_has_a_module_doc() {
    let root = workspace_root();
    for path in manifests() {
        let dir = path.parent().unwrap();
        for entry in ["src/lib.rs", "src/main.rs"] {
            let file = dir.join(entry);
            if let Ok(text) = std::fs::read_to_string(&file) {
                assert!(
                    text.trim_start().starts_with("//!"),
                    "{} must start with a module doc (//!) saying what it owns",
                    file.strip_prefix(&root).unwrap().display()
                );
            }
        }
    }
}

#[test]
fn ci_runs_the_readme_test_command() {
    let root = workspace_root();
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let ci = std::fs::read_to_string(root.join(".ci/run")).unwrap();
    let command = "cargo test --workspace";
    assert!(readme.contains(command), "README.md must name `{command}`");
    assert!(ci.contains(command), ".ci/run must run `{command}`");
}
