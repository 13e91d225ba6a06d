//! `cargo xtask step-ab`: two builds of `mca` timed against each other on the brick of
//! `cargo xtask peer-bench`, so that a change to the step can be measured on a shared machine
//! whose speed drifts by more than the change.
//!
//! On one thread the two builds run **at the same time, one per core** (`taskset`, the cores
//! swapped every repetition): a slow moment of the machine then hits both alike, and the
//! median of the per-repetition ratios resolves a few per cent where consecutive runs do not.
//! On two threads they cannot share the machine, so they alternate (the order swapped every
//! repetition). The stage seconds are the runs' own timers (`stage_seconds` of `mca run
//! --json`), so the table says which stage a change moved.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

use anyhow::{Context, Result, bail};

use crate::common;
use crate::peer_bench::{BASE, McaRun, SCENE, brick_sets};

/// Reads a run's rate and stage seconds from the `--json` summary `mca run` prints. Only these
/// two fields, not the whole `RunSummary`: the baseline is an older build, whose summary may
/// lack fields the current type requires.
fn parse_summary(text: &str) -> Result<McaRun> {
    let v: serde_json::Value =
        serde_json::from_str(text).context("the run's --json output is not JSON")?;
    let rate = v["automaton_steps_per_s"]
        .as_f64()
        .context("the run's summary has no automaton_steps_per_s (no explicit steps?)")?;
    let stages = v["stage_seconds"]
        .as_object()
        .context("the run's summary has no stage_seconds")?;
    let stage_seconds = stages
        .iter()
        .map(|(k, s)| {
            s.as_f64()
                .map(|s| (k.clone(), s))
                .with_context(|| format!("stage_seconds.{k} is not a number"))
        })
        .collect::<Result<_>>()?;
    Ok(McaRun {
        rate,
        stage_seconds,
    })
}

/// One row of the comparison: the medians of the two builds and the median (and range) of the
/// per-repetition ratio candidate / baseline. The ratio is taken repetition by repetition, so
/// that the two runs of one repetition, which saw the same machine, are compared with each
/// other: it is not the ratio of the medians.
#[derive(Debug, Clone, PartialEq)]
struct Row {
    name: String,
    baseline: f64,
    candidate: f64,
    ratio: f64,
    ratio_range: (f64, f64),
}

fn compare(name: &str, pairs: &[(f64, f64)]) -> Row {
    let mut ratios: Vec<f64> = pairs.iter().map(|(a, b)| b / a).collect();
    let lo = ratios.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = ratios.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Row {
        name: name.to_string(),
        baseline: common::median(&mut pairs.iter().map(|p| p.0).collect::<Vec<_>>()),
        candidate: common::median(&mut pairs.iter().map(|p| p.1).collect::<Vec<_>>()),
        ratio: common::median(&mut ratios),
        ratio_range: (lo, hi),
    }
}

/// The rows of one phase: the rate (automaton-steps per second, in millions), then every
/// stage both builds timed, in name order.
fn rows(runs: &[(McaRun, McaRun)]) -> Vec<Row> {
    let rate: Vec<(f64, f64)> = runs.iter().map(|(a, b)| (a.rate, b.rate)).collect();
    let mut out = vec![compare("rate (M automaton-steps/s)", &rate)];
    out[0].baseline /= 1e6;
    out[0].candidate /= 1e6;
    if let Some((first, _)) = runs.first() {
        for stage in first.stage_seconds.keys() {
            let pairs: Option<Vec<(f64, f64)>> = runs
                .iter()
                .map(|(a, b)| Some((*a.stage_seconds.get(stage)?, *b.stage_seconds.get(stage)?)))
                .collect();
            if let Some(pairs) = pairs {
                out.push(compare(&format!("{stage} (s)"), &pairs));
            }
        }
    }
    out
}

fn table(title: &str, rows: &[Row]) -> String {
    let mut s = format!(
        "{title}\n\n| | baseline | candidate | candidate / baseline (median of the repetitions) | range |\n| --- | --- | --- | --- | --- |\n"
    );
    for r in rows {
        s += &format!(
            "| {} | {:.3} | {:.3} | {:.3} | {:.3}–{:.3} |\n",
            r.name, r.baseline, r.candidate, r.ratio, r.ratio_range.0, r.ratio_range.1
        );
    }
    s
}

/// The command of one run of `bin` on `threads` threads, pinned to `core` when given.
fn command(bin: &Path, threads: usize, steps: u64, out: &Path, core: Option<usize>) -> Command {
    let root = common::workspace_root();
    let mut c = match core {
        Some(core) => {
            let mut c = Command::new("taskset");
            c.args(["-c", &core.to_string()]).arg(bin);
            c
        }
        None => Command::new(bin),
    };
    c.arg("run").arg(root.join(SCENE));
    for set in brick_sets(steps) {
        c.args(["--set", &set]);
    }
    c
        // about 100 diagram rows whatever the steps, so that the summary's modulus fit has the
        // rows it needs on short runs too (a failed fit fails the run)
        .args([
            "--set",
            &format!("output.row_every_steps={}", (steps / 100).max(1)),
        ])
        .args(["--threads", &threads.to_string(), "--json", "--out"])
        .arg(out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    c
}

fn finish(child: Child, bin: &Path) -> Result<McaRun> {
    let out = child
        .wait_with_output()
        .with_context(|| format!("waiting for {}", bin.display()))?;
    if !out.status.success() {
        bail!(
            "{} failed ({}): {}",
            bin.display(),
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    parse_summary(&String::from_utf8_lossy(&out.stdout))
        .with_context(|| format!("reading the summary of {}", bin.display()))
}

fn check_binary(bin: &Path, which: &str) -> Result<()> {
    if !bin.is_file() {
        bail!(
            "--{which} {}: no such file (give an mca binary, e.g. a copy of target/release/mca \
             built before the change, and `cargo build --release -p mca-cli` for the other)",
            bin.display()
        );
    }
    Ok(())
}

pub fn run(baseline: PathBuf, candidate: PathBuf, repeats: usize, steps: u64) -> Result<()> {
    // a relative path names a file from here, or else from the workspace root (where the
    // default candidate, target/release/mca, lies)
    let resolve = |p: PathBuf| {
        if p.is_relative() && !p.exists() {
            common::workspace_root().join(p)
        } else {
            p
        }
    };
    let (baseline, candidate) = (resolve(baseline), resolve(candidate));
    check_binary(&baseline, "baseline")?;
    check_binary(&candidate, "candidate")?;
    if repeats == 0 {
        bail!("--repeats 0: at least 1 repetition is needed");
    }
    if steps == 0 {
        bail!("--steps 0: at least 1 step is needed");
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let concurrent = cores >= 2 && Command::new("taskset").arg("-V").output().is_ok();
    if !concurrent {
        eprintln!(
            "one-thread runs alternate instead of running side by side: this needs 2 cores and \
             `taskset` (Debian's util-linux)"
        );
    }
    let work = common::workspace_root().join("target/repro/step-ab");
    std::fs::create_dir_all(&work).with_context(|| format!("creating {}", work.display()))?;
    let (out_a, out_b) = (work.join("baseline"), work.join("candidate"));
    let mut one = Vec::with_capacity(repeats);
    for r in 0..repeats {
        let (core_a, core_b) = if r % 2 == 0 { (0, 1) } else { (1, 0) };
        let pair = if concurrent {
            let a = command(&baseline, 1, steps, &out_a, Some(core_a)).spawn()?;
            let b = command(&candidate, 1, steps, &out_b, Some(core_b)).spawn()?;
            (finish(a, &baseline)?, finish(b, &candidate)?)
        } else {
            let a = finish(
                command(&baseline, 1, steps, &out_a, None).spawn()?,
                &baseline,
            )?;
            let b = finish(
                command(&candidate, 1, steps, &out_b, None).spawn()?,
                &candidate,
            )?;
            (a, b)
        };
        eprintln!(
            "1 thread, repetition {}: {:.3e} / {:.3e} automaton-steps/s",
            r + 1,
            pair.0.rate,
            pair.1.rate
        );
        one.push(pair);
    }
    let mut two = Vec::with_capacity(repeats);
    for r in 0..repeats {
        let run_a = || {
            finish(
                command(&baseline, 2, steps, &out_a, None).spawn()?,
                &baseline,
            )
        };
        let run_b = || {
            finish(
                command(&candidate, 2, steps, &out_b, None).spawn()?,
                &candidate,
            )
        };
        let pair = if r % 2 == 0 {
            let a = run_a()?;
            (a, run_b()?)
        } else {
            let b = run_b()?;
            (run_a()?, b)
        };
        eprintln!(
            "2 threads, repetition {}: {:.3e} / {:.3e} automaton-steps/s",
            r + 1,
            pair.0.rate,
            pair.1.rate
        );
        two.push(pair);
    }
    println!(
        "`cargo xtask step-ab --baseline {} --candidate {} --repeats {repeats} --steps {steps}` \
         ({}): the base-{BASE} brick of {SCENE}.\n",
        baseline.display(),
        candidate.display(),
        common::provenance()
    );
    let one_title = if concurrent {
        "1 thread, the builds side by side (one core each, swapped every repetition)"
    } else {
        "1 thread, the builds alternated"
    };
    println!("{}", table(one_title, &rows(&one)));
    println!("{}", table("2 threads, the builds alternated", &rows(&two)));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    fn timed(rate: f64, pairs: f64) -> McaRun {
        McaRun {
            rate,
            stage_seconds: BTreeMap::from([("pairs".to_string(), pairs)]),
        }
    }

    #[test]
    fn the_ratio_is_taken_per_repetition_not_of_the_medians() {
        // per repetition the candidate's rate is 2.5, 1.05 and 1.1 times the baseline's: the
        // median ratio is 1.1, while the ratio of the two medians would be 2.5 / 2.0 = 1.25
        let runs = [
            (timed(1.0e6, 4.0), timed(2.5e6, 1.6)),
            (timed(2.0e6, 2.0), timed(2.1e6, 1.9)),
            (timed(3.0e6, 1.5), timed(3.3e6, 1.2)),
        ];
        let r = rows(&runs);
        assert_eq!(r[0].name, "rate (M automaton-steps/s)");
        assert!((r[0].ratio - 1.1).abs() < 1e-12, "{:?}", r[0]);
        assert!((r[0].ratio_range.0 - 1.05).abs() < 1e-12, "{:?}", r[0]);
        assert!((r[0].ratio_range.1 - 2.5).abs() < 1e-12, "{:?}", r[0]);
        assert!((r[0].baseline - 2.0).abs() < 1e-12 && (r[0].candidate - 2.5).abs() < 1e-12);
        // the stage: ratios 0.4, 0.95, 0.8
        assert_eq!(r[1].name, "pairs (s)");
        assert!((r[1].ratio - 0.8).abs() < 1e-12, "{:?}", r[1]);
        assert!((r[1].candidate - 1.6).abs() < 1e-12, "{:?}", r[1]);
    }

    #[test]
    fn a_pinned_run_goes_through_taskset_on_its_core() {
        let bin = Path::new("/x/mca");
        let out = Path::new("/tmp/o");
        let args = |c: &Command| -> Vec<String> {
            c.get_args()
                .map(|a| a.to_string_lossy().into_owned())
                .collect()
        };
        let pinned = command(bin, 1, 500, out, Some(1));
        assert_eq!(pinned.get_program(), "taskset");
        let a = args(&pinned);
        assert_eq!(a[..3], ["-c", "1", "/x/mca"]);
        assert!(a.windows(2).any(|w| w == ["--threads", "1"]), "{a:?}");
        assert!(a.contains(&"loading.max_steps=500".to_string()), "{a:?}");
        assert!(a.contains(&"output.row_every_steps=5".to_string()), "{a:?}");
        let free = command(bin, 2, 50, out, None);
        assert_eq!(free.get_program(), "/x/mca");
        let a = args(&free);
        assert!(a.windows(2).any(|w| w == ["--threads", "2"]), "{a:?}");
        // fewer than 100 steps still write a row every step
        assert!(a.contains(&"output.row_every_steps=1".to_string()), "{a:?}");
    }

    #[test]
    fn a_summary_without_explicit_steps_is_an_error() {
        let ok = parse_summary(
            r#"{"automaton_steps_per_s": 2.0e6, "stage_seconds": {"pairs": 5.5, "gather": 0.3}}"#,
        )
        .unwrap();
        assert_eq!(ok.rate, 2.0e6);
        assert_eq!(ok.stage_seconds["gather"], 0.3);
        let err = parse_summary(r#"{"stage_seconds": {}}"#).unwrap_err();
        assert!(err.to_string().contains("automaton_steps_per_s"), "{err}");
        assert!(parse_summary("not json").is_err());
    }
}
