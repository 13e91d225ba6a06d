//! `cargo xtask peer-bench`: mca's explicit step beside LAMMPS on the same fcc brick, the codes
//! alternated in one window, and the ratios that matter (absolute speeds change from day to day
//! on a shared machine; ratios measured in one window do not).
//!
//! mca: `configs/solid-10um.toml` at base 20 d, height 30 d (16 464 automata), 2000 steps, on 1
//! and 2 threads, run in process through `mca_cli::job`. LAMMPS (Debian's `lammps` package, with
//! its `mpirun`): the decks in `xtask/lammps/` on the same brick (18 082 particles at a = 20 µm),
//! 1000 timed steps, on 1 and 2 MPI processes: bonds + a granular Hertz–Mindlin contact with
//! rolling and twisting resistance (the closest physics LAMMPS has), and PERI/PMB (a cheaper
//! bond model). Writes docs/reports/peer-bench.md.

use std::path::Path;
use std::process::Command;

use anyhow::{Context, Result, bail};
use mca_cli::job::Job;
use mca_cli::scene::Scene;

use crate::common;

/// Steps of each mca run (the rate is automaton-steps per wall second of the stepping).
const MCA_STEPS: u64 = 2000;
/// Timed steps of each LAMMPS run.
const LAMMPS_STEPS: u64 = 1000;
/// The brick base in d (and, for LAMMPS, in µm with d = 1 µm).
const BASE: u32 = 20;

fn mca_rate(threads: usize) -> Result<f64> {
    let root = common::workspace_root();
    let mut scene = Scene::load(Some(&root.join("configs/solid-10um.toml")))?;
    scene.apply_sets(&[
        format!("sample.base={BASE}"),
        format!("sample.height={}", BASE * 3 / 2),
        format!("loading.max_steps={MCA_STEPS}"),
        format!("engine.threads={threads}"),
    ])?;
    let summary = Job::prepare(scene)?.run(&mut mca_core::NoObserver)?;
    let rate = summary
        .explicit
        .as_ref()
        .map_or(f64::NAN, |e| e.automaton_steps_per_s);
    Ok(rate)
}

/// Particle-steps per second from a LAMMPS log's "Loop time of T on P procs for N steps with
/// A atoms" line.
pub fn lammps_rate(log: &str) -> Option<f64> {
    let line = log.lines().find(|l| l.starts_with("Loop time of"))?;
    let words: Vec<&str> = line.split_whitespace().collect();
    let time: f64 = words.get(3)?.parse().ok()?;
    let steps: f64 = words
        .get(words.iter().position(|w| *w == "steps")? - 1)?
        .parse()
        .ok()?;
    let atoms: f64 = words
        .get(words.iter().position(|w| *w == "atoms")? - 1)?
        .parse()
        .ok()?;
    (time > 0.0).then_some(steps * atoms / time)
}

fn lammps(deck: &str, processes: usize, work: &Path) -> Result<f64> {
    let decks = common::workspace_root().join("xtask/lammps");
    let log = work.join(format!("{deck}-{processes}.log"));
    let mut cmd = if processes > 1 {
        let mut c = Command::new("mpirun");
        c.args(["--allow-run-as-root", "-np", &processes.to_string(), "lmp"]);
        c
    } else {
        Command::new("lmp")
    };
    let status = cmd
        .arg("-in")
        .arg(decks.join(deck))
        .args(["-var", "a", &BASE.to_string()])
        .args(["-var", "nsteps", &LAMMPS_STEPS.to_string()])
        .arg("-log")
        .arg(&log)
        .args(["-screen", "none"])
        .current_dir(work)
        .env("OMP_NUM_THREADS", "1")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .with_context(|| format!("running LAMMPS on {deck}"))?;
    let text = std::fs::read_to_string(&log).unwrap_or_default();
    match lammps_rate(&text) {
        Some(rate) if status.success() => Ok(rate),
        _ => bail!(
            "LAMMPS on {deck} with {processes} process(es) failed ({status}); see {}",
            log.display()
        ),
    }
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

pub fn run(repeats: usize) -> Result<()> {
    if Command::new("lmp").arg("-h").output().is_err() {
        bail!(
            "LAMMPS (`lmp`) was not found on PATH: install Debian's package with \
             `apt-get install -y lammps` (it brings mpirun), then rerun cargo xtask peer-bench"
        );
    }
    let work = common::workspace_root().join("target/repro/peer-bench");
    std::fs::create_dir_all(&work)?;
    let columns = [
        "mca 1 thread",
        "mca 2 threads",
        "LAMMPS bonds+granular 1 process",
        "LAMMPS bonds+granular 2 processes",
        "LAMMPS PERI/PMB 1 process",
        "LAMMPS PERI/PMB 2 processes",
    ];
    let mut rates: Vec<Vec<f64>> = vec![Vec::new(); columns.len()];
    let mut rows = String::new();
    for rep in 1..=repeats.max(1) {
        // alternated within one window, so that the machine's drift hits every code alike
        let rep_rates = [
            mca_rate(1)?,
            mca_rate(2)?,
            lammps("in.fcc_granular", 1, &work)?,
            lammps("in.fcc_granular", 2, &work)?,
            lammps("in.fcc_peri", 1, &work)?,
            lammps("in.fcc_peri", 2, &work)?,
        ];
        let line: Vec<String> = rep_rates.iter().map(|r| format!("{r:.3e}")).collect();
        eprintln!("repetition {rep}: {}", line.join("  "));
        rows.push_str(&format!("| {rep} | {} |\n", line.join(" | ")));
        for (k, r) in rep_rates.into_iter().enumerate() {
            rates[k].push(r);
        }
    }
    let m: Vec<f64> = rates.iter_mut().map(|r| median(r)).collect();
    let ratios = [
        (
            "mca 2 threads / LAMMPS bonds+granular 2 processes",
            m[1] / m[3],
            "≥ 1.5 (goal 2.5)",
        ),
        (
            "mca 1 thread / LAMMPS bonds+granular 1 process",
            m[0] / m[2],
            "≥ 1.2",
        ),
        ("mca 2 threads / mca 1 thread", m[1] / m[0], "≥ 1.8"),
        (
            "mca 2 threads / LAMMPS PERI/PMB 2 processes",
            m[1] / m[5],
            "(2.5 passes it)",
        ),
        ("LAMMPS bonds+granular 2 / 1 processes", m[3] / m[2], "–"),
    ];
    let mut report = format!(
        "# mca beside LAMMPS: the explicit step on the same fcc brick\n\n\
         Generated by `cargo xtask peer-bench --repeats {repeats}` ({}; {}). Automaton-steps per \
         second for mca (base {BASE} d, height {} d: 16 464 automata, {MCA_STEPS} steps, \
         configs/solid-10um.toml with fracture), particle-steps per second for LAMMPS (the \
         decks in xtask/lammps/, a = {BASE} µm: 18 082 particles, {LAMMPS_STEPS} steps), the \
         codes alternated in one window. Only the ratios of one run mean anything: the \
         machine is shared and its speed drifts.\n\n\
         | repetition | {} |\n| --- |{}\n{rows}| median | {} |\n\n\
         | ratio (of the medians) | measured | target |\n| --- | --- | --- |\n",
        common::provenance(),
        mca_cli::job::now_utc(),
        BASE * 3 / 2,
        columns.join(" | "),
        " --- |".repeat(columns.len()),
        m.iter()
            .map(|r| format!("{r:.3e}"))
            .collect::<Vec<_>>()
            .join(" | "),
    );
    for (name, value, target) in ratios {
        report.push_str(&format!("| {name} | {value:.2} | {target} |\n"));
        eprintln!("{name}: {value:.2} (target {target})");
    }
    let path = common::reports_dir().join("peer-bench.md");
    std::fs::write(&path, report).with_context(|| format!("writing {}", path.display()))?;
    eprintln!("report: {}", path.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lammps_loop_line_gives_particle_steps_per_second() {
        let log = "Step KinEng\n\
                   Loop time of 2.5 on 2 procs for 1000 steps with 18082 atoms\n\n\
                   Performance: ...\n";
        let rate = lammps_rate(log).unwrap();
        assert!((rate - 1000.0 * 18082.0 / 2.5).abs() < 1e-6 * rate);
        assert_eq!(lammps_rate("no loop here"), None);
    }
}
