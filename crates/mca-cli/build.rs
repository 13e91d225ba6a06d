//! Records two build identities for the provenance of every summary and checkpoint:
//!
//! - `MCA_GIT_REVISION`: the git revision the binary is built from, `<commit>` or
//!   `<commit>-dirty`, or `unknown` outside a git checkout or without git;
//! - `MCA_SOURCE_FINGERPRINT`: a 64-bit FNV-1a hash of every source that decides a run's numbers
//!   (the crates a run goes through, the lock file, the compiler and the target). Two builds with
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

/// Loose files of the workspace that also decide them (dependency versions, the embedded scene).
const RESULT_FILES: [&str; 3] = ["Cargo.toml", "Cargo.lock", "configs/default.toml"];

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
