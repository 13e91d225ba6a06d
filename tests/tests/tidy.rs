//! Repository tidy checks, run by `cargo test` (in the style of rust-analyzer's `tidy.rs`).
//!
//! The layer rule: mca crates depend on each other in one direction only,
//! `mca-percolation` < `mca-lattice` < `mca-core` < `mca-cli` < `xtask` and `mca-py` (the
//! Python package), with `mca-fit` standing alone beside them (used by `mca-cli`, `xtask` and
//! `mca-py`). A crate may depend only on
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
        "mca-py" => &[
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

/// The text files a reader of the repository sees: sources, docs, configs, the top-level
/// pages. Build output and the lock file are not read.
fn text_files() -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            let name = entry.file_name().to_string_lossy().into_owned();
            if path.is_dir() {
                if !name.starts_with('.') && name != "target" && name != "mca-out" {
                    walk(&path, out);
                }
            } else if [".rs", ".md", ".toml", ".py", ".sh", ".yml"]
                .iter()
                .any(|ext| name.ends_with(ext))
                && name != "Cargo.lock"
            {
                out.push(path);
            }
        }
    }
    let root = workspace_root();
    let mut files = Vec::new();
    for dir in [
        "crates", "xtask", "tests", "docs", "configs", "examples", ".github",
    ] {
        walk(&root.join(dir), &mut files);
    }
    for top in ["README.md", "ARCHITECTURE.md", "Cargo.toml"] {
        files.push(root.join(top));
    }
    files.sort();
    files
}

/// The repository-relative paths a text names (`docs/model.md`, `configs/repro/fig9-paper.toml`):
/// a known top-level folder followed by path characters, ending in a file extension.
/// Templates (`configs/repro/<figure>-<preset>.toml`) end before their placeholder and have
/// no extension, so they are not taken as paths.
fn cited_paths(text: &str) -> Vec<String> {
    const ROOTS: [&str; 6] = [
        "docs/",
        "configs/",
        "crates/",
        "xtask/",
        "tests/",
        "examples/",
    ];
    const EXTENSIONS: [&str; 9] = [
        ".md", ".toml", ".rs", ".csv", ".json", ".png", ".svg", ".py", ".sh",
    ];
    let bytes = text.as_bytes();
    let mut found = Vec::new();
    for root in ROOTS {
        for (start, _) in text.match_indices(root) {
            let boundary = start == 0 || {
                let c = bytes[start - 1];
                !(c.is_ascii_alphanumeric() || c == b'_' || c == b'-' || c == b'/' || c == b'.')
            };
            if !boundary {
                continue;
            }
            let len = text[start..]
                .find(|c: char| !(c.is_ascii_alphanumeric() || "_./-".contains(c)))
                .unwrap_or(text.len() - start);
            let path = text[start..start + len].trim_end_matches('.');
            if EXTENSIONS.iter().any(|e| path.ends_with(e)) {
                found.push(path.to_string());
            }
        }
    }
    found
}

/// Bare page names a text cites (`surface-rules.md`): a name of word characters and dashes
/// ending in `.md`.
fn cited_pages(text: &str) -> Vec<String> {
    text.match_indices(".md")
        .filter(|(k, _)| {
            !text[k + 3..].starts_with(|c: char| c.is_ascii_alphanumeric() || c == '_')
        })
        .filter_map(|(k, _)| {
            let start = text[..k]
                .rfind(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == '-'))
                .map_or(0, |i| i + 1);
            (start < k).then(|| text[start..k + 3].to_string())
        })
        .collect()
}

/// Relative Markdown link targets of a page: `[text](target)` without a scheme or anchor only.
fn relative_links(text: &str) -> Vec<String> {
    text.match_indices("](")
        .filter_map(|(k, _)| {
            let rest = &text[k + 2..];
            let target = &rest[..rest.find(')')?];
            let target = target.split('#').next().unwrap_or("").trim();
            (!target.is_empty() && !target.contains("://") && !target.starts_with("mailto:"))
                .then(|| target.to_string())
        })
        .collect()
}

/// Every path a source or page cites exists in the repository, so a reader can follow it;
/// no citation points outside the repository (a public reader has nothing there).
#[test]
fn every_cited_path_resolves_inside_the_repository() {
    let root = workspace_root();
    let this_file = root.join("tests/tests/tidy.rs");
    // spelled in pieces so that this file does not cite them itself
    let outside = [
        ["..", "/shared"].concat(),
        ["mca-", "model.md"].concat(),
        ["DEVELOPERS", ".md"].concat(),
    ];
    // every page name a text may cite bare (`model.md`): the Markdown files of the repository
    // (and the names of the reports the xtask commands write under target/)
    let mut pages: std::collections::BTreeSet<String> = text_files()
        .iter()
        .filter_map(|f| f.file_name()?.to_str().map(str::to_string))
        .filter(|n| n.ends_with(".md"))
        .collect();
    pages.extend(["report.md", "table.md"].map(String::from));
    let mut broken = Vec::new();
    for file in text_files() {
        let Ok(text) = std::fs::read_to_string(&file) else {
            continue;
        };
        let name = file.strip_prefix(&root).unwrap().display().to_string();
        if file != this_file {
            for o in &outside {
                if text.contains(o.as_str()) {
                    broken.push(format!(
                        "{name}: cites `{o}`, which is outside the repository"
                    ));
                }
            }
        }
        // a crate's own files may cite paths relative to the crate (its tests and examples)
        let krate = file
            .ancestors()
            .skip(1)
            .take_while(|d| *d != root)
            .find(|d| d.join("Cargo.toml").exists());
        if file != this_file {
            for page in cited_pages(&text) {
                if !pages.contains(&page) {
                    broken.push(format!(
                        "{name}: cites `{page}`, which is no page of the repository"
                    ));
                }
            }
        }
        for path in cited_paths(&text) {
            if !root.join(&path).exists() && !krate.is_some_and(|k| k.join(&path).exists()) {
                broken.push(format!("{name}: cites `{path}`, which does not exist"));
            }
        }
        if name.ends_with(".md") {
            let dir = file.parent().unwrap();
            for link in relative_links(&text) {
                if !dir.join(&link).exists() {
                    broken.push(format!("{name}: links `{link}`, which does not exist"));
                }
            }
        }
    }
    assert!(
        broken.is_empty(),
        "broken citations:\n{}",
        broken.join("\n")
    );
}

/// Code and docs carry no tracker ids: an issue number or an "open point" label means
/// nothing to a reader of the repository, and goes stale when the tracker moves on.
#[test]
fn no_tracker_ids_in_code_or_docs() {
    let root = workspace_root();
    let this_file = root.join("tests/tests/tidy.rs");
    let mut found = Vec::new();
    for file in text_files().into_iter().filter(|f| *f != this_file) {
        let Ok(text) = std::fs::read_to_string(&file) else {
            continue;
        };
        let lower = text.to_lowercase();
        for label in ["issue ", "issues ", "open point ", "open points "] {
            for (k, _) in lower.match_indices(label) {
                let after = &lower[k + label.len()..];
                if after.starts_with(|c: char| c.is_ascii_digit() || c == '#') {
                    let line = lower[..k].matches('\n').count() + 1;
                    found.push(format!(
                        "{}:{line}: `{}…`",
                        file.strip_prefix(&root).unwrap().display(),
                        &text[k..(k + label.len() + 2).min(text.len())]
                    ));
                }
            }
        }
    }
    assert!(found.is_empty(), "tracker ids:\n{}", found.join("\n"));
}
