//! End-to-end tests of `mca sweep`: a sweep sharded three ways (three processes at once, one of
//! them as a Slurm array task would run it) aggregates to the same data rows as the unsharded
//! sweep; missing runs are listed; another sweep's directory is refused.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::common::mca;

fn temp_dir(name: &str) -> PathBuf {
    crate::common::temp_dir("sweep-cli", name)
}

/// 12 seconds-long elastic runs (configs/sweeps/tiny-elastic.toml).
const SWEEP: &str = include_str!("../../../../configs/sweeps/tiny-elastic.toml");

fn write_sweep(dir: &Path, text: &str) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let path = dir.join("sweep.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn ok(o: &std::process::Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn three_shards_aggregate_to_the_unsharded_rows() {
    let dir = temp_dir("shards");
    let file = write_sweep(&dir, SWEEP);
    let (whole, sharded) = (dir.join("whole"), dir.join("sharded"));
    ok(&mca(&[
        "sweep",
        file.to_str().unwrap(),
        "--out",
        whole.to_str().unwrap(),
    ]));
    // three shard processes at once; the last takes its shard from Slurm's variables
    let spawn = |shard: Option<&str>, slurm: Option<(&str, &str)>| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_mca"));
        c.args([
            "sweep",
            file.to_str().unwrap(),
            "--out",
            sharded.to_str().unwrap(),
        ]);
        if let Some(s) = shard {
            c.args(["--shard", s]);
        }
        if let Some((id, count)) = slurm {
            c.env("SLURM_ARRAY_TASK_ID", id)
                .env("SLURM_ARRAY_TASK_COUNT", count)
                .env("SLURM_ARRAY_TASK_MIN", "0");
        }
        c.output().unwrap()
    };
    let outputs = std::thread::scope(|scope| {
        [
            scope.spawn(|| spawn(Some("0/3"), None)),
            scope.spawn(|| spawn(Some("1/3"), None)),
            scope.spawn(|| spawn(None, Some(("2", "3")))),
        ]
        .map(|h| h.join().unwrap())
    });
    for o in &outputs {
        ok(o);
    }
    assert!(
        !sharded.join("aggregate.csv").exists(),
        "a shard does not aggregate"
    );
    ok(&mca(&[
        "sweep",
        file.to_str().unwrap(),
        "--out",
        sharded.to_str().unwrap(),
        "--aggregate",
    ]));
    let a = std::fs::read_to_string(whole.join("aggregate.csv")).unwrap();
    let b = std::fs::read_to_string(sharded.join("aggregate.csv")).unwrap();
    assert_eq!(a.lines().count(), 13, "{a}");
    assert_eq!(a, b, "the same data rows, byte for byte");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(sharded.join("aggregate.json")).unwrap())
            .unwrap();
    assert_eq!(json["runs"].as_array().unwrap().len(), 12);
    assert_eq!(json["runs"][5]["parameters"]["sample.seed"], 2);
    assert!(json["missing_or_incomplete"].as_array().unwrap().is_empty());

    // a missing run is listed and fails the aggregate
    let gone = std::fs::read_dir(sharded.join("runs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "json"))
        .unwrap();
    std::fs::remove_file(&gone).unwrap();
    let o = mca(&[
        "sweep",
        file.to_str().unwrap(),
        "--out",
        sharded.to_str().unwrap(),
        "--aggregate",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let stem = gone.file_stem().unwrap().to_string_lossy().into_owned();
    assert!(String::from_utf8_lossy(&o.stderr).contains(&stem));

    // another sweep into the same directory is refused before it runs
    let other = write_sweep(
        &dir.join("other"),
        &SWEEP.replace("[0.0, 0.1, 0.2]", "[0.3]"),
    );
    let o = mca(&[
        "sweep",
        other.to_str().unwrap(),
        "--out",
        sharded.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("another sweep"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_bad_value_in_any_combination_fails_before_anything_runs() {
    let dir = temp_dir("bad");
    let file = write_sweep(&dir, &SWEEP.replace("[1, 2, 3, 4]", "[1, -2]"));
    let out = dir.join("out");
    let o = mca(&[
        "sweep",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--shard",
        "0/2",
    ]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("sample.seed"), "{err}");
    assert!(
        !out.join("runs").exists() || std::fs::read_dir(out.join("runs")).unwrap().count() == 0
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn emit_slurm_writes_an_array_and_a_dependent_aggregate() {
    let dir = temp_dir("slurm");
    let file = write_sweep(&dir, SWEEP);
    let out = dir.join("out");
    ok(&mca(&[
        "sweep",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--emit-slurm",
        "3",
        "--checkpoint-every",
        "10min",
    ]));
    let array = std::fs::read_to_string(out.join("slurm/array.sbatch")).unwrap();
    assert!(array.contains("#SBATCH --array=0-2"), "{array}");
    // a resubmitted task continues its run from the checkpoint
    assert!(
        array.contains("--parallel 1 --checkpoint-every 600s\n"),
        "{array}"
    );
    let submit = std::fs::read_to_string(out.join("slurm/submit.sh")).unwrap();
    assert!(submit.contains("--dependency=afterany:"), "{submit}");
    assert!(
        !out.join("runs").read_dir().unwrap().any(|_| true),
        "nothing ran"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A sweep with checkpoints killed with SIGKILL in the middle of a run: started again, it
/// continues that run from its checkpoint (it says so) and aggregates to the rows of a sweep
/// that was never stopped, byte for byte.
#[test]
fn a_killed_sweep_continues_its_run_from_the_checkpoint() {
    let dir = temp_dir("killed");
    // two fracture runs of about a second each, one after the other
    let text = r#"
[scene.sample]
diameter_m = 1e-6
base = 6
height = 9
[scene.material]
young_modulus_pa = 80e9
poisson_ratio = 0.3
density_kg_m3 = 6000
strength_pa = 2e9
[scene.loading]
max_strain = 0.06
velocity_m_s = 1
[scene.engine]
friction = 0
[grid]
"sample.porosity" = [0.2]
"sample.seed" = [1, 2]
"#;
    let file = write_sweep(&dir, text);
    let (whole, killed) = (dir.join("whole"), dir.join("killed"));
    let sweep = |out: &Path| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_mca"));
        c.args(["sweep", file.to_str().unwrap(), "--out"])
            .arg(out)
            .args(["--parallel", "1", "--checkpoint-every", "100"]);
        c
    };
    ok(&sweep(&whole).output().unwrap());
    let mut child = sweep(&killed)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    let has_checkpoint = || {
        std::fs::read_dir(killed.join("runs")).is_ok_and(|d| {
            d.flatten()
                .any(|e| e.file_name().to_string_lossy().ends_with(".checkpoint.mca"))
        })
    };
    while !has_checkpoint() {
        assert!(
            start.elapsed() < std::time::Duration::from_secs(60),
            "no checkpoint was written"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    std::thread::sleep(std::time::Duration::from_millis(50));
    child.kill().unwrap();
    child.wait().unwrap();
    let o = sweep(&killed).output().unwrap();
    ok(&o);
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("continuing from its checkpoint at step"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let a = std::fs::read_to_string(whole.join("aggregate.csv")).unwrap();
    let b = std::fs::read_to_string(killed.join("aggregate.csv")).unwrap();
    assert_eq!(a.lines().count(), 3, "{a}");
    assert_eq!(a, b, "the same data rows, byte for byte");
    let diagrams = |d: &Path| {
        let mut files: Vec<_> = std::fs::read_dir(d.join("runs"))
            .unwrap()
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().ends_with(".csv"))
            .map(|e| (e.file_name(), std::fs::read(e.path()).unwrap()))
            .collect();
        files.sort();
        files
    };
    assert_eq!(diagrams(&whole).len(), 2);
    assert!(diagrams(&whole) == diagrams(&killed), "the diagrams differ");
    assert!(!has_checkpoint(), "complete runs keep no checkpoint");
    std::fs::remove_dir_all(&dir).unwrap();
}
