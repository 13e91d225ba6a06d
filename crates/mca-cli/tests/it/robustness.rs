//! The "never a wrong result passed off as right" contract, end to end: output directories
//! (lock, no mix of two runs), reruns of `scene.toml`, signals, undefined results, resource and
//! validation refusals, a closed stdout. Each test reproduces a failure a user or a fault
//! tester met and checks the fixed behaviour.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::common::mca;

fn temp_dir(name: &str) -> PathBuf {
    crate::common::temp_dir("robustness", name)
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn run_tiny(out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["run", "--threads", "1", "--out", out.to_str().unwrap()];
    args.extend_from_slice(crate::common::TINY);
    args.extend_from_slice(extra);
    mca(&args)
}

/// The `scene.toml` a run writes holds every value in force: running it again (without any
/// `--set`) reproduces the diagram byte for byte and the same figures.
#[test]
fn rerunning_the_written_scene_reproduces_the_run_bit_for_bit() {
    let first = temp_dir("rerun-first");
    let second = temp_dir("rerun-second");
    let o = run_tiny(
        &first,
        &["--set", "sample.porosity=0.2", "--set", "sample.seed=4"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let scene = first.join("scene.toml");
    let o = mca(&[
        "run",
        scene.to_str().unwrap(),
        "--out",
        second.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read(first.join("diagram.csv")).unwrap(),
        std::fs::read(second.join("diagram.csv")).unwrap()
    );
    let (a, b) = (summary(&first), summary(&second));
    for key in [
        "e_eff_pa",
        "nu_eff",
        "max_stress_pa",
        "strain_at_peak",
        "steps",
        "n_automata",
    ] {
        assert_eq!(a[key], b[key], "{key}");
    }
    assert_eq!(
        a["scene"], b["scene"],
        "the resolved scene is a fixed point"
    );
    // provenance
    for key in [
        "mca_version",
        "git_revision",
        "source_fingerprint",
        "host",
        "written_utc",
    ] {
        assert!(a[key].as_str().is_some_and(|s| !s.is_empty()), "{key}");
    }
    let text = std::fs::read_to_string(&scene).unwrap();
    assert!(
        text.contains("ramp_time_s") && text.contains("rotation_law"),
        "{text}"
    );
    std::fs::remove_dir_all(&first).unwrap();
    std::fs::remove_dir_all(&second).unwrap();
}

/// A rerun into a directory of an earlier run leaves none of the earlier run's frames, and a
/// run that is refused before it starts leaves the earlier run's files untouched.
#[test]
fn a_rerun_replaces_the_earlier_runs_files_and_a_refused_one_touches_nothing() {
    let out = temp_dir("rerun-dir");
    let o = run_tiny(&out, &["--vtk", "20"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let frames =
        |dir: &Path| -> usize { std::fs::read_dir(dir.join("vtk")).map_or(0, |d| d.count()) };
    assert!(frames(&out) > 2);
    let before = std::fs::read(out.join("summary.json")).unwrap();
    // refused up front (exit 2): nothing changes
    let o = run_tiny(&out, &["--set", "loading.max_strain=0.7"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(std::fs::read(out.join("summary.json")).unwrap(), before);
    // a rerun without VTK: the old series is gone
    let o = run_tiny(&out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(frames(&out), 0);
    assert!(!out.join("run.pvd").exists());
    assert!(out.join("log.txt").exists());
    std::fs::remove_dir_all(&out).unwrap();
}

/// The first VTK frame is the initial state and frames fall on exact multiples of the interval.
#[test]
fn vtk_frames_start_at_step_zero_and_fall_on_exact_steps() {
    let out = temp_dir("vtk-steps");
    let o = run_tiny(&out, &["--vtk", "25"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut names: Vec<String> = std::fs::read_dir(out.join("vtk"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names[0], "frame_000000000.vtu");
    for name in names.iter().filter(|n| *n != "frame_final.vtu") {
        let step: u64 = name["frame_".len()..name.len() - 4].parse().unwrap();
        assert_eq!(step % 25, 0, "{name}");
    }
    assert!(names.contains(&"frame_final.vtu".to_string()));
    std::fs::remove_dir_all(&out).unwrap();
}

/// A larger run, stopped with SIGTERM (what Slurm, PBS and `docker stop` send), ends with an
/// honest incomplete summary, exit 1, and no strength claimed.
#[test]
fn sigterm_stops_a_run_with_an_incomplete_summary() {
    let out = temp_dir("sigterm");
    let mut child = crate::common::spawn_long_run(&out);
    // wait until the run has started stepping (its log has the header line)
    crate::common::wait_for_log(&out, "the run never started", |t| !t.is_empty());
    std::thread::sleep(Duration::from_millis(300));
    let running = summary(&out);
    assert_eq!(running["complete"], false);
    assert_eq!(running["stop_reason"], "running");
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let t = Instant::now();
    let status = child.wait().unwrap();
    assert!(
        t.elapsed() < Duration::from_secs(10),
        "SIGTERM took {:?}",
        t.elapsed()
    );
    assert_eq!(status.code(), Some(1));
    let s = summary(&out);
    assert_eq!(s["complete"], false);
    assert_eq!(s["stop_reason"], "cancelled");
    assert!(
        s["strength_pa"].is_null(),
        "an interrupted run claims no strength"
    );
    std::fs::remove_dir_all(&out).unwrap();
}

/// Two runs into one directory at once: the second is refused while the first holds it.
#[test]
fn a_second_run_into_a_busy_directory_is_refused() {
    let out = temp_dir("busy");
    let mut first = crate::common::spawn_long_run(&out);
    crate::common::wait_for_log(&out, "the run never started", |_| true);
    let o = run_tiny(&out, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("another mca run"), "{}", stderr(&o));
    Command::new("kill")
        .args(["-TERM", &first.id().to_string()])
        .status()
        .unwrap();
    first.wait().unwrap();
    std::fs::remove_dir_all(&out).unwrap();
}

/// A fit window that holds no diagram rows leaves E_eff undefined: the run is incomplete
/// (exit 1) with a message that says why, not a NaN passed off as a modulus.
#[test]
fn an_undefined_modulus_makes_the_run_incomplete() {
    let out = temp_dir("nan-modulus");
    let o = run_tiny(
        &out,
        &[
            "--set",
            "analysis.fit_window=[0.0, 0.001]",
            "--set",
            "output.row_every_steps=100000",
        ],
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("E_eff"), "{}", stderr(&o));
    let s = summary(&out);
    assert_eq!(s["complete"], false);
    assert!(s["error"].as_str().unwrap().contains("fit window"));
    std::fs::remove_dir_all(&out).unwrap();
}

/// The reproducers of absurd values: each is refused up front (exit 2) naming the key the
/// user set, and nothing is written.
#[test]
fn absurd_values_are_refused_up_front_naming_the_key() {
    for (sets, key) in [
        (
            &["material.young_modulus_pa=1e308"][..],
            "material.young_modulus_pa",
        ),
        (&["material.strength_pa=1e-300"][..], "material.strength_pa"),
        (&["sample.diameter_m=1e308"][..], "sample.diameter_m"),
        (&["sample.diameter_m=1e-300"][..], "sample.diameter_m"),
        (
            &["material.density_kg_m3=1e-300"][..],
            "material.density_kg_m3",
        ),
        (&["loading.velocity_m_s=1e-300"][..], "loading.max_steps"),
        (&["engine.dt_s=1e-300"][..], "loading.max_steps"),
        (&["engine.dt_factor=5"][..], "engine.dt_factor"),
        (
            &[
                "sample.packing=sc",
                "sample.base=4194304",
                "sample.height=1048576",
            ][..],
            "too large",
        ),
        (&["sample.base=300", "sample.height=450"][..], "GiB"),
    ] {
        let out = temp_dir("absurd");
        let mut args = vec!["run", "--out", out.to_str().unwrap()];
        for s in sets {
            args.push("--set");
            args.push(s);
        }
        let o = mca(&args);
        assert_eq!(o.status.code(), Some(2), "{sets:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(key), "{sets:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"), "{sets:?}: {}", stderr(&o));
        assert!(!out.exists(), "{sets:?} wrote {}", out.display());
    }
    // the static path too
    let o = mca(&["modulus", "--set", "material.young_modulus_pa=1e308"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

/// `mca sample` checks every section of the scene, not only `[sample]`; `mca modulus` checks
/// `[loading]` though it does not use it; a `--set` value must be one line.
#[test]
fn every_section_is_checked_by_every_command() {
    for args in [
        &["sample", "--set", "engine.predicter=\"two-pass\""][..],
        &["sample", "--set", "loading.max_strain=7"][..],
        &["sample", "--set", "fracture.criterion=\"mohr\""][..],
        &["modulus", "--set", "loading.max_strain=7"][..],
        &["sample", "--set", "sample.porosity=0.1\nsample.seed=3"][..],
    ] {
        let o = mca(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    }
}

/// Scene files that are not regular files are refused at once, not read forever.
#[test]
fn special_files_are_not_read_as_scenes() {
    let t = Instant::now();
    let o = mca(&["sample", "/dev/zero"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("not a regular file"), "{}", stderr(&o));
    assert!(t.elapsed() < Duration::from_secs(10));
}

/// A closed stdout (`mca sample | head -1`) ends a command quietly with exit 0, no panic.
#[test]
fn a_closed_stdout_is_not_a_panic() {
    for args in [
        &["sample"][..],
        &["sample", "--json"][..],
        &[
            "percolation",
            "threshold",
            "--lattice",
            "square",
            "--size",
            "8",
            "--trials",
            "50",
        ][..],
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_mca"))
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // close the reading end before the command writes anything
        drop(child.stdout.take());
        let o = child.wait_with_output().unwrap();
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"), "{args:?}: {}", stderr(&o));
    }
}

/// Shell completions and the man page come from the same clap definitions as the commands.
#[test]
fn completions_and_man_page_are_generated() {
    let o = mca(&["completions", "bash"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("_mca") && text.contains("modulus"), "{text}");
    let o = mca(&["man"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains(".TH mca"), "{text}");
}

/// The LAMMPS dump reads back as the `dump custom` format OVITO opens: frames at step 0, every
/// N steps and the final step, each with all automata, 1-based ids and the named columns.
#[test]
fn the_lammps_dump_reads_back_frame_by_frame() {
    let out = temp_dir("dump");
    let o = run_tiny(&out, &["--dump", "30"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = summary(&out);
    let n = s["n_automata"].as_u64().unwrap() as usize;
    let steps = s["steps"].as_u64().unwrap();
    let text = std::fs::read_to_string(out.join("dump.lammpstrj")).unwrap();
    let mut lines = text.lines();
    let mut frames = Vec::new();
    while let Some(item) = lines.next() {
        assert_eq!(item, "ITEM: TIMESTEP");
        let step: u64 = lines.next().unwrap().parse().unwrap();
        assert_eq!(lines.next().unwrap(), "ITEM: NUMBER OF ATOMS");
        let count: usize = lines.next().unwrap().parse().unwrap();
        assert_eq!(count, n);
        assert_eq!(lines.next().unwrap(), "ITEM: BOX BOUNDS ss ss ss");
        for _ in 0..3 {
            let b: Vec<f64> = lines
                .next()
                .unwrap()
                .split(' ')
                .map(|v| v.parse().unwrap())
                .collect();
            assert!(b[0] < b[1]);
        }
        assert_eq!(
            lines.next().unwrap(),
            "ITEM: ATOMS id type x y z radius vx vy vz mean_stress_pa mises_stress_pa broken_pairs"
        );
        for id in 1..=count {
            let row: Vec<&str> = lines.next().unwrap().split(' ').collect();
            assert_eq!(row.len(), 12);
            assert_eq!(row[0].parse::<usize>().unwrap(), id);
            assert!(
                row[2..11]
                    .iter()
                    .all(|v| v.parse::<f64>().unwrap().is_finite())
            );
        }
        frames.push(step);
    }
    assert_eq!(frames[0], 0);
    assert_eq!(*frames.last().unwrap(), steps);
    for w in frames.windows(2) {
        assert!(w[0] < w[1]);
    }
    assert!(
        frames[1..frames.len() - 1].iter().all(|s| s % 30 == 0),
        "{frames:?}"
    );
    std::fs::remove_dir_all(&out).unwrap();
}
