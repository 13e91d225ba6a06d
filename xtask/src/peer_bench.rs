//! `cargo xtask peer-bench`: mca's explicit step beside LAMMPS on the same fcc brick, the codes
//! alternated in one window, and the ratios that matter (absolute speeds change from day to day
//! on a shared machine; ratios measured in one window do not).
//!
//! mca: `configs/solid-10um.toml` at base 20 d, height 30 d (16 464 automata), 2000 steps, on 1
//! and 2 threads, run in process through `mca_cli::job`. LAMMPS (Debian's `lammps` package, with
//! its `mpirun`): the decks in `xtask/lammps/` on the same brick (18 082 particles at a = 20 µm),
//! 1000 timed steps, on 1 and 2 MPI processes: bonds + a granular Hertz–Mindlin contact with
//! rolling and twisting resistance (the closest physics LAMMPS has), and PERI/PMB (a cheaper
//! bond model). Writes docs/reports/peer-bench.md, with mca's per-stage seconds on 1 and 2
//! threads and what each stage loses against a perfect split of its 1-thread time (where the
//! second thread's time goes).

use std::collections::BTreeMap;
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
pub(crate) const BASE: u32 = 20;

/// The scene of the brick (`step-ab` times builds on the same one).
pub(crate) const SCENE: &str = "configs/solid-10um.toml";

/// The settings that make [`SCENE`] the brick, `steps` steps long.
pub(crate) fn brick_sets(steps: u64) -> [String; 3] {
    [
        format!("sample.base={BASE}"),
        format!("sample.height={}", BASE * 3 / 2),
        format!("loading.max_steps={steps}"),
    ]
}

/// One mca run: automaton-steps per second and the seconds of each stage (`StageTimers`).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct McaRun {
    pub rate: f64,
    pub stage_seconds: BTreeMap<String, f64>,
}

fn mca_run(threads: usize) -> Result<McaRun> {
    let root = common::workspace_root();
    let mut scene = Scene::load(Some(&root.join(SCENE)))?;
    let [base, height, steps] = brick_sets(MCA_STEPS);
    scene.apply_sets(&[base, height, steps, format!("engine.threads={threads}")])?;
    let summary = Job::prepare(scene)?.run(&mut mca_core::NoObserver)?;
    let explicit = summary
        .explicit
        .context("the benchmark scene ran no explicit steps")?;
    Ok(McaRun {
        rate: explicit.automaton_steps_per_s,
        stage_seconds: explicit.stage_seconds,
    })
}

/// One stage on 1 and 2 threads: its seconds, the gain t1/t2, and the seconds it loses against
/// a perfect split of its 1-thread time, t2 − t1/2.
#[derive(Debug, Clone, PartialEq)]
struct StageScaling {
    stage: &'static str,
    one: f64,
    two: f64,
    gain: f64,
    loss: f64,
}

/// The stages in step order (`StageTimers::breakdown`), from the medians of each stage's
/// seconds on 1 and on 2 threads (a stage missing from a run counts 0 s).
fn stage_scaling(one: &BTreeMap<String, f64>, two: &BTreeMap<String, f64>) -> Vec<StageScaling> {
    mca_core::StageTimers::default()
        .breakdown()
        .iter()
        .map(|&(stage, _)| {
            let t1 = one.get(stage).copied().unwrap_or(0.0);
            let t2 = two.get(stage).copied().unwrap_or(0.0);
            StageScaling {
                stage,
                one: t1,
                two: t2,
                gain: t1 / t2,
                loss: t2 - 0.5 * t1,
            }
        })
        .collect()
}

/// The medians, stage by stage, of several runs' stage seconds.
fn median_stages(runs: &[BTreeMap<String, f64>]) -> BTreeMap<String, f64> {
    let mut names: Vec<&String> = runs.iter().flat_map(|r| r.keys()).collect();
    names.sort();
    names.dedup();
    names
        .into_iter()
        .map(|name| {
            let mut v: Vec<f64> = runs.iter().filter_map(|r| r.get(name).copied()).collect();
            (name.clone(), common::median(&mut v))
        })
        .collect()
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
    let mut stages: [Vec<BTreeMap<String, f64>>; 2] = [Vec::new(), Vec::new()];
    let mut rows = String::new();
    for rep in 1..=repeats.max(1) {
        // alternated within one window, so that the machine's drift hits every code alike
        let (one, two) = (mca_run(1)?, mca_run(2)?);
        let rep_rates = [
            one.rate,
            two.rate,
            lammps("in.fcc_granular", 1, &work)?,
            lammps("in.fcc_granular", 2, &work)?,
            lammps("in.fcc_peri", 1, &work)?,
            lammps("in.fcc_peri", 2, &work)?,
        ];
        stages[0].push(one.stage_seconds);
        stages[1].push(two.stage_seconds);
        let line: Vec<String> = rep_rates.iter().map(|r| format!("{r:.3e}")).collect();
        eprintln!("repetition {rep}: {}", line.join("  "));
        rows.push_str(&format!("| {rep} | {} |\n", line.join(" | ")));
        for (k, r) in rep_rates.into_iter().enumerate() {
            rates[k].push(r);
        }
    }
    let m: Vec<f64> = rates.iter_mut().map(|r| common::median(r)).collect();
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
    report.push_str(&stage_table(&stage_scaling(
        &median_stages(&stages[0]),
        &median_stages(&stages[1]),
    )));
    let path = common::reports_dir().join("peer-bench.md");
    std::fs::write(&path, report).with_context(|| format!("writing {}", path.display()))?;
    eprintln!("report: {}", path.display());
    Ok(())
}

/// The report's table of where the second thread's time goes.
fn stage_table(rows: &[StageScaling]) -> String {
    let two_total: f64 = rows.iter().map(|r| r.two).sum();
    let mut t = format!(
        "\n## Where the second thread's time goes\n\n\
         mca's stage timers (`StageTimers`, the `stage_seconds` of summary.json), medians over \
         the repetitions above, {MCA_STEPS} steps. \"pairs\" is the fused pass of the pair laws \
         and the finish of every automaton outside the block heads, \"gather\" the rest of the \
         finish (the block heads from their pair lists, the rotation half, the energy sums). \
         The loss is the 2-thread time beyond half the 1-thread time, t2 − t1/2, and its share \
         is of the 2-thread stepping ({two_total:.2} s).\n\n\
         | stage | 1 thread (s) | 2 threads (s) | gain | loss on 2 threads (s) | share |\n\
         | --- | --- | --- | --- | --- | --- |\n"
    );
    let (mut one_sum, mut loss_sum) = (0.0, 0.0);
    for r in rows {
        t.push_str(&format!(
            "| {} | {:.3} | {:.3} | {:.2} | {:.3} | {:.1} % |\n",
            r.stage,
            r.one,
            r.two,
            r.gain,
            r.loss,
            100.0 * r.loss / two_total
        ));
        one_sum += r.one;
        loss_sum += r.loss;
    }
    t.push_str(&format!(
        "| all | {one_sum:.3} | {two_total:.3} | {:.2} | {loss_sum:.3} | {:.1} % |\n",
        one_sum / two_total,
        100.0 * loss_sum / two_total
    ));
    t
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

    #[test]
    fn a_stage_loses_what_it_takes_beyond_half_its_one_thread_time() {
        let one: BTreeMap<String, f64> = [("pairs", 10.0), ("gather", 0.4)]
            .map(|(k, v)| (k.to_string(), v))
            .into();
        let two: BTreeMap<String, f64> = [("pairs", 5.5), ("gather", 0.4)]
            .map(|(k, v)| (k.to_string(), v))
            .into();
        let rows = stage_scaling(&one, &two);
        // every stage of the step, in step order
        let names: Vec<&str> = rows.iter().map(|r| r.stage).collect();
        assert_eq!(
            names,
            [
                "kick_drift",
                "distances",
                "predictor",
                "pairs",
                "gather",
                "fracture"
            ]
        );
        let pairs = rows.iter().find(|r| r.stage == "pairs").unwrap();
        assert_eq!((pairs.gain, pairs.loss), (10.0 / 5.5, 0.5));
        let gather = rows.iter().find(|r| r.stage == "gather").unwrap();
        assert_eq!((gather.gain, gather.loss), (1.0, 0.2));
        let table = stage_table(&rows);
        assert!(
            table.contains("| pairs | 10.000 | 5.500 | 1.82 | 0.500 |"),
            "{table}"
        );
    }

    #[test]
    fn stage_medians_are_taken_stage_by_stage() {
        let run = |a: f64, b: f64| -> BTreeMap<String, f64> {
            [("pairs".to_string(), a), ("gather".to_string(), b)].into()
        };
        let m = median_stages(&[run(3.0, 0.1), run(1.0, 0.3), run(2.0, 0.2)]);
        assert_eq!(m["pairs"], 2.0);
        assert_eq!(m["gather"], 0.2);
    }
}
