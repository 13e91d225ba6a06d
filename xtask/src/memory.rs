//! `cargo xtask memory [--bases 20,30,40] [--threads N]`: the peak resident memory of `mca run`
//! against the number of automata, as a user's run needs it (sample building, the state, the
//! step's workspace, the outputs), and its slope in bytes per automaton.
//!
//! Each run is `mca run` of a solid fcc brick of base b, height 1.5 b, with fracture enabled
//! (`configs/solid-10um.toml`, the bench's configuration), loaded for a few hundred steps, in a
//! fresh child process (`xtask memory-probe`, the CLI's own run code in process) that reports
//! its peak resident set, the kernel's high-water mark `VmHWM`. The slope is the least-squares
//! line through (automata, peak RSS): what each added automaton costs, with the binary and the
//! fixed buffers in the intercept. The default bases write `docs/reports/memory.md`.
//!
//! A second series runs the same bricks from the elastic start (the paper presets' fracture
//! runs): the static solve that precedes the explicit steps holds its operator, preconditioner
//! and CG vectors beside the state, which sets those runs' peak.

use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;

use anyhow::{Context, Result};

use crate::common;

pub const DEFAULT_BASES: &[f64] = &[20.0, 30.0, 40.0];

/// The strain each run is loaded to, after a short velocity ramp: a few hundred steps on every
/// base (what is measured is the memory, which the number of steps does not change).
const MAX_STRAIN: f64 = 2e-4;
const RAMP_TIME_S: f64 = 1e-9;

/// The elastic-start series: the paper presets' start fraction, loaded far enough past the
/// solid brick's predicted first break (about 2.5 % strain) that the start applies, and stopped
/// after a few explicit steps.
const STATIC_START_FRACTION: f64 = 0.9;
const STATIC_START_MAX_STRAIN: f64 = 0.05;
const STATIC_START_STEPS: u64 = 100;

/// One run's figures.
struct Measured {
    base: f64,
    automata: f64,
    pairs: f64,
    peak_rss_bytes: f64,
    sample_peak_rss_bytes: f64,
    /// The same brick's run from the elastic start.
    static_start_peak_rss_bytes: f64,
    /// The state and step workspace alone (`Simulation::memory_bytes`), per automaton.
    state_bytes_per_automaton: f64,
    steps: f64,
}

/// Runs `xtask <subcommand> <args>` as a fresh process and reads its `peak_rss_kb` line.
fn probe_kb(me: &Path, subcommand: &str, args: &[String]) -> Result<f64> {
    let probe = Command::new(me)
        .arg(subcommand)
        .args(args)
        .output()
        .context("running the memory probe")?;
    anyhow::ensure!(
        probe.status.success(),
        "{subcommand} failed: {}",
        String::from_utf8_lossy(&probe.stderr)
    );
    let text = String::from_utf8_lossy(&probe.stdout);
    text.lines()
        .find_map(|l| l.strip_prefix("peak_rss_kb "))
        .and_then(|v| v.trim().parse().ok())
        .with_context(|| format!("{subcommand} printed no peak_rss_kb line"))
}

/// The least-squares slope and intercept of y against x.
fn line(points: &[(f64, f64)]) -> (f64, f64) {
    let n = points.len() as f64;
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n));
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let slope = sxy / sxx;
    (slope, my - slope * mx)
}

/// Measures `bases` into `out`; `publish` writes docs/reports/memory.md when the bases are the
/// defaults (not when the caller chose its own output directory).
pub fn run(bases: &[f64], threads: usize, out: &Path, publish: bool) -> Result<()> {
    anyhow::ensure!(
        bases.len() >= 2,
        "--bases: at least two sizes are needed for a slope, got {}",
        bases.len()
    );
    let root = common::workspace_root();
    let me = std::env::current_exe().context("locating the xtask binary")?;
    std::fs::create_dir_all(out)?;
    let mut rows = Vec::new();
    for &base in bases {
        let dir = out.join(format!("b{base}"));
        let _ = std::fs::remove_dir_all(&dir);
        // `mca run` of the brick into `dir`, with `sets` after the common ones
        let run_args = |dir: &Path, sets: &[String]| -> Vec<String> {
            let mut a: Vec<String> = vec![
                root.join("configs/solid-10um.toml").display().to_string(),
                "--out".into(),
                dir.display().to_string(),
            ];
            let common = [
                format!("sample.base={base}"),
                format!("sample.height={}", 1.5 * base),
                format!("loading.ramp_time_s={RAMP_TIME_S}"),
                format!("engine.threads={threads}"),
            ];
            for set in common.iter().chain(sets) {
                a.extend(["--set".into(), set.clone()]);
            }
            a
        };
        let args = run_args(&dir, &[format!("loading.max_strain={MAX_STRAIN}")]);
        let kb = probe_kb(&me, "memory-probe", &args)
            .with_context(|| format!("the run of base {base}"))?;
        // the sample alone (`mca sample`): what building it costs before the state exists
        let sample_kb = probe_kb(
            &me,
            "memory-sample-probe",
            &[
                args[0].clone(),
                "--json".into(),
                "--set".into(),
                format!("sample.base={base}"),
                "--set".into(),
                format!("sample.height={}", 1.5 * base),
            ],
        )
        .with_context(|| format!("the sample of base {base}"))?;
        // the same brick from the elastic start: the static solve's arrays beside the state
        let static_dir = out.join(format!("b{base}-elastic-start"));
        let _ = std::fs::remove_dir_all(&static_dir);
        let static_args = run_args(
            &static_dir,
            &[
                format!("loading.max_strain={STATIC_START_MAX_STRAIN}"),
                format!("loading.static_start_fraction={STATIC_START_FRACTION}"),
                format!("loading.max_steps={STATIC_START_STEPS}"),
            ],
        );
        let static_kb = probe_kb(&me, "memory-probe", &static_args)
            .with_context(|| format!("the elastic-start run of base {base}"))?;
        let static_summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(static_dir.join("summary.json"))?)?;
        anyhow::ensure!(
            !static_summary["elastic_start"].is_null(),
            "the elastic-start run of base {base} did not start from the static solution"
        );
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json"))?)?;
        let num = |k: &str| summary[k].as_f64().unwrap_or(f64::NAN);
        let m = Measured {
            base,
            automata: num("n_automata"),
            pairs: num("n_pairs"),
            peak_rss_bytes: 1024.0 * kb,
            sample_peak_rss_bytes: 1024.0 * sample_kb,
            static_start_peak_rss_bytes: 1024.0 * static_kb,
            steps: num("steps"),
            state_bytes_per_automaton: num("memory_bytes_per_automaton"),
        };
        eprintln!(
            "base {base}: {} automata, peak RSS {:.1} MiB ({:.1} MiB from the elastic start)",
            m.automata,
            m.peak_rss_bytes / 1048576.0,
            m.static_start_peak_rss_bytes / 1048576.0
        );
        rows.push(m);
    }
    let (slope, intercept) = line(
        &rows
            .iter()
            .map(|r| (r.automata, r.peak_rss_bytes))
            .collect::<Vec<_>>(),
    );
    let (sample_slope, _) = line(
        &rows
            .iter()
            .map(|r| (r.automata, r.sample_peak_rss_bytes))
            .collect::<Vec<_>>(),
    );
    let (static_slope, static_intercept) = line(
        &rows
            .iter()
            .map(|r| (r.automata, r.static_start_peak_rss_bytes))
            .collect::<Vec<_>>(),
    );
    let mut md = String::new();
    writeln!(
        md,
        "# Peak memory against the number of automata\n\n\
         Generated by `cargo xtask memory{}` ({}, {threads} thread(s) per run).\n\n\
         Each row is one `mca run configs/solid-10um.toml` (solid fcc brick, fracture enabled, \
         σc = 2 GPa) at base b, height 1.5 b, loaded to {MAX_STRAIN} strain after a {RAMP_TIME_S:e} s ramp, in a fresh process \
         (`xtask memory-probe`: the CLI's run code in process); the peak resident set is that \
         process's high-water mark (`VmHWM`). The slope is the \
         least-squares line through the rows: what one more automaton costs, whatever the run \
         allocates (sample building, state, step workspace, outputs). Beside it, the peak of \
         `mca sample` on the same brick (building the sample alone, measured the same way), and the \
         state and step workspace of the run alone (`memory_bytes_per_automaton` of its \
         summary.json: the capacities of their arrays). Last, the peak of the same run from the \
         elastic start (`loading.static_start_fraction = {STATIC_START_FRACTION}`, loaded to \
         {STATIC_START_MAX_STRAIN} strain, stopped after {STATIC_START_STEPS} explicit steps), as \
         the paper presets' fracture runs start: the static solve before the explicit steps \
         holds its operator, preconditioner and CG vectors beside the state.\n\n\
         | base (d) | automata | pairs | steps | peak RSS of the run (MiB) | bytes per automaton | peak RSS of the sample alone (MiB) | state + workspace (bytes per automaton) | peak RSS from the elastic start (MiB) |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        if bases == DEFAULT_BASES {
            String::new()
        } else {
            format!(
                " --bases {}",
                bases
                    .iter()
                    .map(|b| b.to_string())
                    .collect::<Vec<_>>()
                    .join(",")
            )
        },
        common::provenance()
    )?;
    for r in &rows {
        writeln!(
            md,
            "| {} | {:.0} | {:.0} | {:.0} | {:.1} | {:.0} | {:.1} | {:.0} | {:.1} |",
            r.base,
            r.automata,
            r.pairs,
            r.steps,
            r.peak_rss_bytes / 1048576.0,
            r.peak_rss_bytes / r.automata,
            r.sample_peak_rss_bytes / 1048576.0,
            r.state_bytes_per_automaton,
            r.static_start_peak_rss_bytes / 1048576.0
        )?;
    }
    writeln!(
        md,
        "\n**Slope: {:.0} bytes ({:.2} KB) per automaton**, intercept {:.1} MiB (the binary, \
         the thread pools and the fixed buffers). The sample alone: {:.0} bytes per automaton.",
        slope,
        slope / 1000.0,
        intercept / 1048576.0,
        sample_slope
    )?;
    writeln!(
        md,
        "\nFrom the elastic start: **{:.0} bytes ({:.2} KB) per automaton**, intercept {:.1} MiB.",
        static_slope,
        static_slope / 1000.0,
        static_intercept / 1048576.0
    )?;
    common::write_report(out, &md)?;
    if bases == DEFAULT_BASES && publish {
        std::fs::write(common::reports_dir().join("memory.md"), &md)?;
        eprintln!("wrote docs/reports/memory.md");
    }
    Ok(())
}

/// `xtask memory-sample-probe <mca sample arguments>`: builds the sample in this process (the
/// CLI's `mca sample`) and prints the peak resident set, as [`probe`] does for a run.
pub fn sample_probe(args: mca_cli::commands::sample::SampleArgs) -> Result<()> {
    mca_cli::commands::sample::execute(args)?;
    println!("peak_rss_kb {}", peak_rss_kb()?);
    Ok(())
}

/// `xtask memory-probe <mca run arguments>`: runs `mca run` in this process (the same code as
/// the binary's: `mca_cli::commands::run::execute`) and prints the process's peak resident set
/// (`peak_rss_kb N`, the kernel's high-water mark), so each measured run is a fresh process.
pub fn probe(args: mca_cli::commands::run::RunArgs) -> Result<()> {
    mca_cli::commands::run::execute(args)?;
    println!("peak_rss_kb {}", peak_rss_kb()?);
    Ok(())
}

/// The peak resident set of this process, kB: `VmHWM` of /proc/self/status (Linux).
pub fn peak_rss_kb() -> Result<u64> {
    let status = std::fs::read_to_string("/proc/self/status")
        .context("reading /proc/self/status (the memory probe needs Linux)")?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .context("no VmHWM line in /proc/self/status")
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_peak_covers_what_was_touched() {
        let before = super::peak_rss_kb().unwrap();
        // 64 MiB written (not only reserved), so it is resident
        let block = vec![1u8; 64 << 20];
        let after = super::peak_rss_kb().unwrap();
        assert_eq!(block.iter().map(|&b| b as usize).sum::<usize>(), 64 << 20);
        assert!(after >= 64 * 1024, "VmHWM {after} kB after touching 64 MiB");
        assert!(after >= before);
    }
}
