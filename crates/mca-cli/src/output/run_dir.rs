//! The output directory of one run (`--out DIR`): one writer at a time, and never a mix of two
//! runs' files.
//!
//! Rules (documented for users in the README):
//! - A run holds an exclusive OS lock on `DIR/.mca.lock` while it writes. A second run into the
//!   same directory is refused before it writes anything. The lock is the kernel's (`flock`),
//!   so a run killed with SIGKILL releases it too and leaves no stale lock to clean up.
//! - Claiming the directory removes the files an earlier run of mca wrote there (summary,
//!   diagram, scene, log, ParaView series and its frames, leftover temporaries), and only those:
//!   anything else in the directory is left alone.
//! - Then a `summary.json` with `"complete": false` and `"stop_reason": "running"` is written, so
//!   that whatever happens next (kill -9, power loss, full disk) the directory never holds a
//!   summary that claims to be complete for data it does not describe. The run replaces it
//!   atomically at the end.
//! - A restart (`mca run --restart DIR`) takes the lock the same way but keeps the run's files:
//!   it brings them back to its checkpoint (the diagram rewritten from the checkpoint's rows,
//!   the LAMMPS dump cut to its recorded length, later VTK frames removed) and goes on.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use crate::error::input_error;
use crate::output::atomic::write_atomic;

/// The files a run writes at the top of its directory.
pub const RUN_FILES: &[&str] = &[
    "summary.json",
    "diagram.csv",
    "scene.toml",
    "log.txt",
    "run.pvd",
    "dump.lammpstrj",
    crate::output::checkpoint::CHECKPOINT_FILE,
];

/// The subdirectory of VTK frames.
pub const VTK_DIR: &str = "vtk";

const LOCK_FILE: &str = ".mca.lock";

/// A claimed output directory: locked for this process until dropped.
#[derive(Debug)]
pub struct RunDir {
    path: PathBuf,
    // held for its lock: the OS releases it when the file is closed or the process dies
    _lock: File,
}

impl RunDir {
    /// Creates `path` if needed, takes its lock, removes an earlier run's outputs and writes
    /// the "running" placeholder summary. Refuses (exit 2) when another run holds the lock.
    pub fn claim(path: &Path) -> Result<RunDir> {
        let dir = RunDir::lock(path)?;
        dir.remove_earlier_outputs()?;
        dir.write_placeholder()?;
        Ok(dir)
    }

    /// Takes the directory of a run to be continued from its checkpoint: its lock, and the
    /// "running" placeholder summary; the files of the run are kept for the restart to bring
    /// back to the checkpoint (only leftover temporaries go).
    pub fn reopen(path: &Path) -> Result<RunDir> {
        let dir = RunDir::lock(path)?;
        remove_temporaries(&dir.path)?;
        remove_temporaries(&dir.path.join(VTK_DIR))?;
        dir.write_placeholder()?;
        Ok(dir)
    }

    fn write_placeholder(&self) -> Result<()> {
        write_atomic(
            &self.path.join("summary.json"),
            running_placeholder().as_bytes(),
        )
        .with_context(|| format!("writing {}", self.path.join("summary.json").display()))
    }

    fn lock(path: &Path) -> Result<RunDir> {
        std::fs::create_dir_all(path).map_err(|e| {
            input_error(format!(
                "--out {}: cannot create directory: {e}",
                path.display()
            ))
        })?;
        let lock_path = path.join(LOCK_FILE);
        let mut lock = OpenOptions::new()
            .create(true)
            .truncate(false)
            .read(true)
            .write(true)
            .open(&lock_path)
            .with_context(|| format!("opening {}", lock_path.display()))?;
        match lock.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let holder = std::fs::read_to_string(&lock_path).unwrap_or_default();
                return Err(input_error(format!(
                    "--out {}: another mca run is writing into this directory ({}); wait for it \
                     to finish or choose another --out",
                    path.display(),
                    holder.trim()
                )));
            }
            Err(std::fs::TryLockError::Error(e)) => {
                return Err(
                    anyhow::Error::new(e).context(format!("locking {}", lock_path.display()))
                );
            }
        }
        lock.set_len(0)
            .and_then(|()| {
                write!(
                    lock,
                    "pid {} on {}",
                    std::process::id(),
                    crate::job::host_name()
                )
            })
            .with_context(|| format!("writing {}", lock_path.display()))?;
        Ok(RunDir {
            path: path.to_path_buf(),
            _lock: lock,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn join(&self, name: &str) -> PathBuf {
        self.path.join(name)
    }

    fn remove_earlier_outputs(&self) -> Result<()> {
        for name in RUN_FILES {
            remove_if_present(&self.path.join(name))?;
        }
        remove_temporaries(&self.path)?;
        let vtk = self.path.join(VTK_DIR);
        if vtk.is_dir() {
            for entry in
                std::fs::read_dir(&vtk).with_context(|| format!("reading {}", vtk.display()))?
            {
                let entry = entry?;
                let name = entry.file_name().to_string_lossy().into_owned();
                if name.starts_with("frame_") && name.ends_with(".vtu") {
                    remove_if_present(&entry.path())?;
                }
            }
            remove_temporaries(&vtk)?;
            // only when nothing of the user's is left in it
            let _ = std::fs::remove_dir(&vtk);
        }
        Ok(())
    }
}

/// What `summary.json` says while a run is in progress (or after it was killed).
fn running_placeholder() -> String {
    let text = serde_json::json!({
        "complete": false,
        "stop_reason": "running",
        "note": "written when the run started; a finished run replaces it. If no mca process \
                 holds this directory's .mca.lock, the run was killed and the other files here \
                 are partial.",
        "pid": std::process::id(),
        "host": crate::job::host_name(),
        "started_unix_s": std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs()),
    });
    format!("{text:#}\n")
}

fn remove_if_present(path: &Path) -> Result<()> {
    match std::fs::remove_file(path) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(anyhow::Error::new(e).context(format!("removing {}", path.display()))),
    }
}

/// Removes the `.NAME.tmp-PID` files of [`write_atomic`] left by a killed run.
pub fn remove_temporaries(dir: &Path) -> Result<()> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(());
    };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') && name.contains(".tmp-") {
            remove_if_present(&entry.path())?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch_dir(tag: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("mca-rundir-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn a_second_claim_is_refused_while_the_first_holds_the_lock() {
        let dir = scratch_dir("lock");
        let first = RunDir::claim(&dir).unwrap();
        let err = RunDir::claim(&dir).unwrap_err();
        assert_eq!(crate::error::exit_code(&err), 2);
        assert!(err.to_string().contains("another mca run"), "{err}");
        drop(first);
        RunDir::claim(&dir).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn claiming_removes_an_earlier_runs_files_and_only_those() {
        let dir = scratch_dir("clean");
        std::fs::create_dir_all(dir.join(VTK_DIR)).unwrap();
        for name in RUN_FILES {
            std::fs::write(dir.join(name), "old").unwrap();
        }
        std::fs::write(dir.join(".summary.json.tmp-1"), "old").unwrap();
        std::fs::write(dir.join(VTK_DIR).join("frame_000001000.vtu"), "old").unwrap();
        std::fs::write(dir.join("notes.txt"), "the user's").unwrap();
        let claimed = RunDir::claim(&dir).unwrap();
        for name in RUN_FILES.iter().filter(|n| **n != "summary.json") {
            assert!(!dir.join(name).exists(), "{name} survived");
        }
        assert!(!dir.join(".summary.json.tmp-1").exists());
        assert!(!dir.join(VTK_DIR).exists());
        assert_eq!(
            std::fs::read_to_string(dir.join("notes.txt")).unwrap(),
            "the user's"
        );
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(summary["complete"], false);
        assert_eq!(summary["stop_reason"], "running");
        drop(claimed);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
