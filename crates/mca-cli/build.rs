//! Records two build identities for the provenance of every summary and checkpoint:
//!
//! - `MCA_GIT_REVISION`: the git revision the binary is built from, `<commit>` or
//!   `<commit>-dirty`, or `unknown` outside a git checkout or without git;
//! - `MCA_SOURCE_FINGERPRINT`: a 64-bit FNV-1a hash of every source that decides a run's numbers
//!   (the crates a run goes through, the locked versions of their dependencies, the compiler and
//!   the target). Two builds with
//!   the same fingerprint compute the same bits, whatever else changed in the repository (docs,
//!   reports, xtask, tests), so the sweep cache and checkpoints key on it rather than on the
//!   commit: a reproduction that takes hours survives a commit that does not touch the physics.

use std::path::{Path, PathBuf};
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// The crates whose sources decide a run's numbers, relative to the workspace root. mca-fit,
/// mca-py and xtask are not among them: a run never calls them.
const RESULT_CRATES: [&str; 4] = [
    "crates/mca-percolation",
    "crates/mca-lattice",
    "crates/mca-core",
    "crates/mca-cli",
];

/// Loose files of the workspace that also decide them (the profiles, the embedded scene). Of
/// Cargo.lock only the packages this crate depends on count ([`lock_closure`]): a dependency
/// added to xtask or the Python package changes no run.
const RESULT_FILES: [&str; 2] = ["Cargo.toml", "configs/default.toml"];

/// The `[[package]]` entries of Cargo.lock that `root_package` depends on, itself included,
/// as text in a fixed order (the lock file's own, sorted by name and version).
fn lock_field<'a>(block: &'a str, key: &str) -> Option<&'a str> {
    block.lines().find_map(|l| {
        l.strip_prefix(key)
            .and_then(|r| r.trim().strip_prefix('='))
            .map(|v| v.trim().trim_matches('"'))
    })
}

fn lock_closure(lock: &str, root_package: &str) -> String {
    struct Entry<'a> {
        name: &'a str,
        version: &'a str,
        deps: Vec<(&'a str, Option<&'a str>)>,
        text: &'a str,
    }
    let entries: Vec<Entry> = lock
        .split("[[package]]")
        .skip(1)
        .filter_map(|block| {
            let deps = block
                .split_once("dependencies = [")
                .map(|(_, rest)| rest.split(']').next().unwrap_or(""))
                .unwrap_or("")
                .lines()
                .filter_map(|l| {
                    let l = l.trim().trim_end_matches(',').trim_matches('"');
                    let mut words = l.split_whitespace();
                    Some((words.next()?, words.next()))
                })
                .collect();
            Some(Entry {
                name: lock_field(block, "name")?,
                version: lock_field(block, "version")?,
                deps,
                text: block,
            })
        })
        .collect();
    let mut keep = vec![false; entries.len()];
    let mut todo: Vec<usize> = entries
        .iter()
        .position(|e| e.name == root_package)
        .into_iter()
        .collect();
    while let Some(k) = todo.pop() {
        if std::mem::replace(&mut keep[k], true) {
            continue;
        }
        for &(name, version) in &entries[k].deps {
            for (j, e) in entries.iter().enumerate() {
                if e.name == name && version.is_none_or(|v| v == e.version) && !keep[j] {
                    todo.push(j);
                }
            }
        }
    }
    entries
        .iter()
        .zip(&keep)
        .filter(|(_, k)| **k)
        .map(|(e, _)| e.text)
        .collect()
}

fn collect(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            collect(&path, out);
        } else {
            out.push(path);
        }
    }
}

/// FNV-1a, 64 bit: enough to tell builds apart, and no build dependency for it.
fn fnv1a(hash: &mut u64, bytes: &[u8]) {
    for &b in bytes {
        *hash ^= u64::from(b);
        *hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
    }
}

fn source_fingerprint(root: &Path) -> String {
    let mut files = Vec::new();
    for krate in RESULT_CRATES {
        let dir = root.join(krate);
        files.push(dir.join("Cargo.toml"));
        files.push(dir.join("build.rs"));
        collect(&dir.join("src"), &mut files);
    }
    files.extend(RESULT_FILES.iter().map(|f| root.join(f)));
    files.sort();
    let mut hash = 0xcbf2_9ce4_8422_2325_u64;
    let lock_path = root.join("Cargo.lock");
    if let Ok(lock) = std::fs::read_to_string(&lock_path) {
        fnv1a(
            &mut hash,
            lock_closure(&lock, env!("CARGO_PKG_NAME")).as_bytes(),
        );
        println!("cargo:rerun-if-changed={}", lock_path.display());
    }
    for file in &files {
        let Ok(bytes) = std::fs::read(file) else {
            continue;
        };
        let name = file.strip_prefix(root).unwrap_or(file);
        fnv1a(&mut hash, name.to_string_lossy().as_bytes());
        fnv1a(&mut hash, &(bytes.len() as u64).to_le_bytes());
        fnv1a(&mut hash, &bytes);
        println!("cargo:rerun-if-changed={}", file.display());
    }
    for krate in RESULT_CRATES {
        // a file added to or removed from a src tree changes the directory
        println!(
            "cargo:rerun-if-changed={}",
            root.join(krate).join("src").display()
        );
    }
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".to_string());
    let compiler = Command::new(rustc)
        .arg("-V")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    fnv1a(&mut hash, compiler.as_bytes());
    fnv1a(
        &mut hash,
        std::env::var("TARGET").unwrap_or_default().as_bytes(),
    );
    format!("{hash:016x}")
}

fn main() {
    let revision = match git(&["rev-parse", "--short=12", "HEAD"]) {
        Some(commit) if !commit.is_empty() => {
            let dirty = git(&["status", "--porcelain", "--untracked-files=no"])
                .is_some_and(|s| !s.is_empty());
            if dirty {
                format!("{commit}-dirty")
            } else {
                commit
            }
        }
        _ => "unknown".to_string(),
    };
    println!("cargo:rustc-env=MCA_GIT_REVISION={revision}");
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap_or_default());
    let root = manifest
        .parent()
        .and_then(Path::parent)
        .unwrap_or(&manifest)
        .to_path_buf();
    println!(
        "cargo:rustc-env=MCA_SOURCE_FINGERPRINT={}",
        source_fingerprint(&root)
    );
    // a new commit or a change of the index (staging, checkout) rebuilds the revision
    if let Some(dir) = git(&["rev-parse", "--git-dir"]) {
        println!("cargo:rerun-if-changed={dir}/HEAD");
        println!("cargo:rerun-if-changed={dir}/index");
        if let Some(head_ref) = git(&["symbolic-ref", "-q", "HEAD"]) {
            println!("cargo:rerun-if-changed={dir}/{head_ref}");
        }
    }
}
