//! Checkpoints and restarts end to end: a run killed with SIGKILL at random moments, and
//! restarted each time, ends with exactly the files of a run that was never stopped; a stop
//! request writes a last checkpoint; a damaged checkpoint is refused, never continued.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use rand::{Rng, SeedableRng};

use crate::common::mca;

fn temp_dir(name: &str) -> PathBuf {
    crate::common::temp_dir("restart", name)
}

/// A porous brick loaded to fracture in about a second or two: long enough for several
/// checkpoints and kills, short enough for CI.
const SCENE: &[&str] = &[
    "--set",
    "sample.base=6",
    "--set",
    "sample.height=9",
    "--set",
    "sample.porosity=0.2",
    "--set",
    "loading.velocity_m_s=1",
];

fn spawn(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_mca"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn mca")
}

fn fresh_run_args(out: &Path) -> Vec<String> {
    let mut args: Vec<String> = ["run", "--threads", "1", "--out", out.to_str().unwrap()]
        .map(String::from)
        .to_vec();
    args.extend(SCENE.iter().map(|s| s.to_string()));
    args
}

/// summary.json without what measures the machine or the moment (wall times, rates, stage
/// timers, host, timestamps, thread counts: threads change no result).
fn result_fields(dir: &Path) -> serde_json::Value {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let o = v.as_object_mut().unwrap();
    for key in [
        "wall_s",
        "automaton_steps_per_s",
        "stage_seconds",
        "host",
        "written_utc",
        "threads",
    ] {
        o.remove(key);
    }
    o["scene"]["engine"]
        .as_object_mut()
        .unwrap()
        .remove("threads");
    v
}

fn kill9(child: &mut Child) -> bool {
    let alive = child.try_wait().unwrap().is_none();
    let _ = child.kill(); // SIGKILL
    child.wait().unwrap();
    alive
}

/// Kill -9 at five random moments (the seed is printed, so a failure can be replayed), each
/// time continuing with `--restart` (alternating 1 and 2 threads): the final diagram.csv is byte
/// for byte the uninterrupted run's, its summary the same in every field, and the checkpoint is
/// gone once the run is complete. A restart that met a half-written or unreadable checkpoint
/// would be refused (exit 2) and fail the test.
#[test]
fn a_run_killed_at_random_moments_and_restarted_ends_as_if_never_stopped() {
    let reference = temp_dir("reference");
    let out = temp_dir("killed");
    let args = fresh_run_args(&reference);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = mca(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let reference_wall = result_fields_wall(&reference);

    let seed: u64 = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64;
    eprintln!("kill moments from seed {seed}");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let first = fresh_run_args(&out);
    let mut first: Vec<&str> = first.iter().map(String::as_str).collect();
    first.extend(["--checkpoint-every", "150"]);
    let out_s = out.to_str().unwrap().to_string();
    let mut child = spawn(&first);
    let mut hits = 0;
    for k in 0..5 {
        // within the first quarter of what the whole run took uninterrupted, so that the five
        // kills (and the restarts' start-up) usually all land before the end
        let delay = rng.random_range(0.02..(0.25 * reference_wall).max(0.05));
        std::thread::sleep(Duration::from_secs_f64(delay));
        hits += kill9(&mut child) as usize;
        let threads = if k % 2 == 0 { "2" } else { "1" };
        child = spawn(&[
            "run",
            "--restart",
            &out_s,
            "--threads",
            threads,
            "--checkpoint-every",
            "150",
        ]);
    }
    let status = child.wait().unwrap();
    assert!(status.success(), "the last restart failed: {status}");
    eprintln!("{hits} of 5 kills hit a running process");
    assert!(
        hits >= 1,
        "no kill hit a running process: the test proved nothing"
    );
    assert_eq!(
        std::fs::read(out.join("diagram.csv")).unwrap(),
        std::fs::read(reference.join("diagram.csv")).unwrap(),
        "diagram.csv differs from the uninterrupted run's (seed {seed})"
    );
    assert_eq!(
        result_fields(&out),
        result_fields(&reference),
        "seed {seed}"
    );
    assert!(
        !out.join("checkpoint.mca").exists(),
        "a complete run keeps no checkpoint"
    );
    // a complete run is left alone
    let o = mca(&["run", "--restart", &out_s]);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("nothing to continue"));
    std::fs::remove_dir_all(&reference).unwrap();
    std::fs::remove_dir_all(&out).unwrap();
}

fn result_fields_wall(dir: &Path) -> f64 {
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    v["wall_s"].as_f64().unwrap()
}

/// SIGTERM (a scheduler's pre-emption or time limit) with checkpoints on: the run writes a last
/// checkpoint at the step it stops at, says how to continue, and `--restart` continues from
/// exactly there. A checkpoint cut short, with a flipped bit or from another build is refused
/// with exit 2 and the reason, and nothing is run.
#[test]
fn sigterm_leaves_a_checkpoint_and_a_damaged_one_is_refused() {
    let out = temp_dir("sigterm");
    let mut child = crate::common::spawn_long_run_with(&out, &["--checkpoint-every", "1h"]);
    crate::common::wait_for_log(&out, "the run never started", |t| !t.is_empty());
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        !out.join("checkpoint.mca").exists(),
        "no checkpoint is due within the first hour"
    );
    Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert_eq!(child.wait().unwrap().code(), Some(1));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["stop_reason"], "cancelled");
    let bytes = std::fs::read(out.join("checkpoint.mca")).expect("a last checkpoint");
    let head = String::from_utf8_lossy(&bytes[..200.min(bytes.len())]).into_owned();
    assert!(head.starts_with("MCA-CHECKPOINT format"), "{head}");
    let log = std::fs::read_to_string(out.join("log.txt")).unwrap();
    let steps = summary["steps"].as_u64().unwrap();
    assert!(
        log.contains(&format!("checkpoint written at step {steps}")),
        "{log}"
    );

    let out_s = out.to_str().unwrap();
    let damaged = [
        ("truncated", bytes[..bytes.len() - 10].to_vec()),
        ("CRC-32", {
            let mut b = bytes.clone();
            let last = b.len() - 1;
            b[last] ^= 0x01;
            b
        }),
        (
            "build that wrote",
            String::from_utf8_lossy(&bytes[..bytes.len().min(120)])
                .replacen("mca ", "mca 0.0.0-other ", 1)
                .into_bytes()
                .into_iter()
                .chain(bytes[bytes.len().min(120)..].iter().copied())
                .collect(),
        ),
    ];
    for (why, b) in damaged {
        std::fs::write(out.join("checkpoint.mca"), &b).unwrap();
        let o = mca(&["run", "--restart", out_s]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{why}: {err}");
        assert!(err.contains(why), "{why}: {err}");
    }
    // the intact one continues from the step the run stopped at, and stops again on SIGTERM
    std::fs::write(out.join("checkpoint.mca"), &bytes).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_mca"))
        .args(["run", "--restart", out_s])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    crate::common::wait_for_log(&out, "the restart never started", |t| {
        t.contains("restarted from")
    });
    let log = std::fs::read_to_string(out.join("log.txt")).unwrap();
    assert!(log.contains(&format!("at step {steps} (")), "{log}");
    Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    child.wait().unwrap();
    std::fs::remove_dir_all(&out).unwrap();
}

/// A run killed before its first checkpoint leaves only its scene.toml: `--restart` runs that
/// from the start, under the scene's original source, to the uninterrupted run's files.
#[test]
fn a_restart_without_a_checkpoint_runs_the_scene_from_the_start() {
    let reference = temp_dir("no-checkpoint-reference");
    let out = temp_dir("no-checkpoint");
    let args = fresh_run_args(&reference);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    assert!(mca(&args).status.success());
    std::fs::create_dir_all(&out).unwrap();
    std::fs::copy(reference.join("scene.toml"), out.join("scene.toml")).unwrap();
    let o = mca(&["run", "--restart", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("from the start"));
    assert_eq!(
        std::fs::read(out.join("diagram.csv")).unwrap(),
        std::fs::read(reference.join("diagram.csv")).unwrap()
    );
    assert_eq!(result_fields(&out), result_fields(&reference));
    std::fs::remove_dir_all(&reference).unwrap();
    std::fs::remove_dir_all(&out).unwrap();
}
