//! Sweeps: many runs of one base scene with per-run overrides, executed in parallel across
//! runs, each result written atomically to its own JSON file the moment it finishes, and an
//! aggregated CSV at the end. A rerun skips every run whose result file is already there and
//! valid, so an interrupted sweep loses nothing that finished.
//!
//! Owns: run ids, result files, the skip rule, the overall progress bar, the aggregate.
//! Knows nothing about figures or fits (xtask's business).

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::Value;

use crate::job::{Job, RunSummary};
use crate::output::atomic::write_atomic;
use crate::output::checkpoint::{self, CHECKPOINT_FILE, CheckpointEvery, OutputMarks};
use crate::output::diagram;
use crate::scene::{ResolvedRun, Scene, Solver};

/// One run of a sweep: an id (file-name safe) and the `--set` overrides applied to the base scene.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    pub id: String,
    pub sets: Vec<String>,
}

/// How a sweep runs.
#[derive(Debug, Clone)]
pub struct SweepOptions {
    /// Runs executed at the same time.
    pub parallel_runs: usize,
    /// Threads of each run's own pool.
    pub threads_per_run: usize,
    /// Show an overall progress bar on a terminal (stderr).
    pub progress: bool,
    /// Checkpoint each explicit run at this cadence (`runs/<id>.checkpoint.mca`), so that a
    /// sweep killed in the middle of a long run continues that run where it was when rerun.
    /// None: no checkpoints, an unfinished run starts again.
    pub checkpoint_every: Option<CheckpointEvery>,
}

impl Default for SweepOptions {
    fn default() -> Self {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        SweepOptions {
            parallel_runs: cores,
            threads_per_run: 1,
            progress: true,
            checkpoint_every: None,
        }
    }
}

/// The result file of a run.
pub fn result_path(dir: &Path, id: &str) -> PathBuf {
    dir.join("runs").join(format!("{id}.json"))
}

/// What a sweep knows of one run after it ran or was skipped: its id and its summary, None
/// when no readable result file exists (the run failed before it could write one).
#[derive(Debug, Clone, PartialEq)]
pub struct SweepResult {
    pub run_id: String,
    pub summary: Option<RunSummary>,
}

impl SweepResult {
    /// The summary of a complete run; None for a failed, incomplete or missing one.
    pub fn complete(&self) -> Option<&RunSummary> {
        self.summary.as_ref().filter(|s| s.complete)
    }
}

/// Reads a result file; None if it is missing or does not parse as a summary.
pub fn read_result(path: &Path) -> Option<RunSummary> {
    let text = std::fs::read_to_string(path).ok()?;
    serde_json::from_str(&text).ok()
}

/// A finished result of this run: parses, is complete, has the id it should have and its
/// overrides, was computed from the same fully resolved scene (every default in force, so a
/// changed default or an edited base scene redoes the run) by the same program (version and
/// source fingerprint, so a commit that leaves the physics' sources alone keeps its results).
/// The thread count is not compared: results do not depend on it.
fn valid_result(path: &Path, run: &RunSpec, resolved: &ResolvedRun) -> Option<RunSummary> {
    let v = read_result(path)?;
    let same_scene = without_threads(serde_json::to_value(resolved.to_scene()).ok()?)
        == without_threads(v.scene.clone());
    let same_program = v.mca_version == env!("CARGO_PKG_VERSION")
        && v.source_fingerprint == crate::job::SOURCE_FINGERPRINT;
    (v.complete
        && v.run_id.as_deref() == Some(run.id.as_str())
        && v.overrides.as_ref() == Some(&run.sets)
        && same_scene
        && same_program)
        .then_some(v)
}

fn without_threads(mut scene: Value) -> Value {
    if let Some(engine) = scene.get_mut("engine").and_then(Value::as_object_mut) {
        engine.remove("threads");
    }
    scene
}

/// Runs (or skips) every run of the sweep and returns the results in the order of `runs`.
/// A run that fails is reported in its result (`complete: false`, `error`) and rerun next time.
pub fn run_sweep(
    base: &Scene,
    runs: &[RunSpec],
    dir: &Path,
    options: &SweepOptions,
) -> Result<Vec<SweepResult>> {
    std::fs::create_dir_all(dir.join("runs"))
        .with_context(|| format!("creating {}", dir.display()))?;
    // validate every run up front, so a typo fails the sweep before hours of work (the
    // samples are built run by run: holding every sample of a large sweep at once would not fit)
    let mut prepared = Vec::with_capacity(runs.len());
    for run in runs {
        if run.id.is_empty()
            || !run
                .id
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
        {
            anyhow::bail!(
                "sweep run id `{}` must be non-empty and use only [A-Za-z0-9._-]",
                run.id
            );
        }
        let mut scene = base.clone();
        scene.apply_sets(&run.sets)?;
        scene.apply_sets(&[format!("engine.threads={}", options.threads_per_run)])?;
        let resolved =
            ResolvedRun::from_scene(&scene).with_context(|| format!("sweep run `{}`", run.id))?;
        prepared.push((run, scene, resolved));
    }
    let todo: Vec<usize> = (0..runs.len())
        .filter(|&k| {
            let (run, _, resolved) = &prepared[k];
            valid_result(&result_path(dir, &run.id), run, resolved).is_none()
        })
        .collect();
    eprintln!(
        "sweep {}: {} of {} runs reused (same resolved scene, same program mca {} sources {}), {} to run",
        dir.display(),
        runs.len() - todo.len(),
        runs.len(),
        env!("CARGO_PKG_VERSION"),
        crate::job::SOURCE_FINGERPRINT,
        todo.len()
    );
    let bar = if options.progress && std::io::stderr().is_terminal() {
        let bar = ProgressBar::new(runs.len() as u64);
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} runs  ETA {eta}  {msg}",
            )
            .expect("static template"),
        );
        bar.set_position((runs.len() - todo.len()) as u64);
        bar
    } else {
        ProgressBar::hidden()
    };
    // without a terminal (nohup, Slurm, a CI log) a line per finished run instead of the bar,
    // so a log shows where a long sweep is
    let log_lines = options.progress && !std::io::stderr().is_terminal();
    let started = std::time::Instant::now();
    let finished = std::sync::atomic::AtomicUsize::new(runs.len() - todo.len());
    let failures = Mutex::new(Vec::new());
    // Plain threads pulling run indices, not a rayon pool: each simulation has its own rayon
    // pool, and a rayon worker blocked in another pool's `install` steals further sweep jobs
    // onto its own stack, which nests runs inside each other (inflating their wall times and
    // growing the stack with the number of runs).
    let next = std::sync::atomic::AtomicUsize::new(0);
    std::thread::scope(|scope| {
        for _ in 0..options.parallel_runs.clamp(1, todo.len().max(1)) {
            scope.spawn(|| {
                loop {
                    let slot = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(&k) = todo.get(slot) else { break };
                    let (run, scene, _) = &prepared[k];
                    let outcome = run_one(run, scene, dir, options.checkpoint_every);
                    if log_lines {
                        let done = finished.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                        eprintln!(
                            "sweep: run {} {} ({done}/{} runs, {:.0} s into this sweep)",
                            run.id,
                            if outcome.is_ok() {
                                "finished"
                            } else {
                                "failed"
                            },
                            runs.len(),
                            started.elapsed().as_secs_f64()
                        );
                    }
                    if let Err(e) = outcome {
                        failures
                            .lock()
                            .expect("no panics while locked")
                            .push(format!("{}: {e:#}", run.id));
                    }
                    bar.inc(1);
                    bar.set_message(run.id.clone());
                }
            });
        }
    });
    bar.finish_and_clear();
    let failures = failures.into_inner().expect("no panics while locked");
    let results = runs
        .iter()
        .map(|run| SweepResult {
            run_id: run.id.clone(),
            summary: read_result(&result_path(dir, &run.id)),
        })
        .collect();
    if !failures.is_empty() {
        eprintln!(
            "{} of {} runs failed (rerun the sweep to retry them):",
            failures.len(),
            runs.len()
        );
        for f in &failures {
            eprintln!("  {f}");
        }
    }
    Ok(results)
}

/// The checkpoint file of a sweep run.
pub fn checkpoint_path(dir: &Path, id: &str) -> PathBuf {
    dir.join("runs").join(format!("{id}.{CHECKPOINT_FILE}"))
}

fn run_one(run: &RunSpec, scene: &Scene, dir: &Path, every: Option<CheckpointEvery>) -> Result<()> {
    let job = Job::prepare(scene.clone())?;
    let mut rows = mca_core::Recorder::default();
    let checkpoint_file = checkpoint_path(dir, &run.id);
    let mut summary = match every {
        Some(every) if job.resolved.solver == Solver::Explicit => {
            run_checkpointed(&job, &run.id, &checkpoint_file, every, &mut rows)?
        }
        _ => job.run(&mut rows)?,
    };
    summary.run_id = Some(run.id.clone());
    summary.overrides = Some(run.sets.clone());
    if job.resolved.solver == Solver::Explicit {
        // the diagram first, so a result file never points at a missing diagram
        let mut csv = format!("{}\n", diagram::HEADER);
        for r in &rows.rows {
            csv.push_str(&diagram::row(r));
            csv.push('\n');
        }
        write_atomic(
            &dir.join("runs").join(format!("{}.csv", run.id)),
            csv.as_bytes(),
        )?;
    }
    write_atomic(
        &result_path(dir, &run.id),
        summary.to_json_text()?.as_bytes(),
    )?;
    if summary.complete {
        // the result supersedes it
        let _ = std::fs::remove_file(&checkpoint_file);
    }
    if let Some(e) = &summary.error {
        anyhow::bail!("{e}");
    }
    Ok(())
}

/// Runs `job` (explicit) with checkpoints at `every` into `path`, continuing from the checkpoint
/// there when it is of this run and of this build; one that is not (another build's, a damaged
/// one, another scene's) is reported and set aside, and the run starts from the beginning.
fn run_checkpointed(
    job: &Job,
    id: &str,
    path: &Path,
    every: CheckpointEvery,
    rows: &mut mca_core::Recorder,
) -> Result<RunSummary> {
    let scene_toml = toml::to_string(&job.resolved_scene()).unwrap_or_default();
    let resume = if path.exists() {
        match checkpoint::read(path) {
            Ok(c) if c.scene_toml == scene_toml => Some(c),
            Ok(_) => {
                eprintln!(
                    "sweep run `{id}`: {} is of another scene; starting the run again",
                    path.display()
                );
                None
            }
            Err(e) => {
                eprintln!("sweep run `{id}`: not continued: {e:#}; starting the run again");
                None
            }
        }
    } else {
        None
    };
    let run = job.compression()?;
    let mut observer = SweepCheckpoints {
        rows,
        path,
        every,
        scene_source: &job.scene.source,
        scene_toml: &scene_toml,
        last: std::time::Instant::now(),
        error: None,
    };
    let report = match resume {
        Some(c) => {
            eprintln!(
                "sweep run `{id}`: continuing from its checkpoint at step {}",
                c.run.steps()
            );
            observer.rows.rows.extend_from_slice(c.run.rows());
            run.resume(c.run, &mut observer)
                .map_err(crate::error::core_error)?
        }
        None => run.run(&mut observer),
    };
    if let Some(e) = observer.error {
        return Err(e);
    }
    let n_rows = observer.rows.rows.len();
    Ok(job.explicit_summary(&report, n_rows))
}

/// Keeps a sweep run's rows and writes its checkpoints.
struct SweepCheckpoints<'a> {
    rows: &'a mut mca_core::Recorder,
    path: &'a Path,
    every: CheckpointEvery,
    scene_source: &'a str,
    scene_toml: &'a str,
    last: std::time::Instant,
    error: Option<anyhow::Error>,
}

impl mca_core::Observer for SweepCheckpoints<'_> {
    fn row(&mut self, row: &mca_core::DiagramRow) {
        self.rows.row(row);
    }

    fn checkpoint_due(&mut self, step: u64) -> bool {
        self.every.due(step, self.last.elapsed())
    }

    fn checkpoint(&mut self, run: &mca_core::RunCheckpoint) -> mca_core::Control {
        let written = checkpoint::write(
            self.path,
            self.scene_source,
            self.scene_toml,
            self.every,
            &OutputMarks::default(),
            run,
        );
        self.last = std::time::Instant::now();
        match written {
            Ok(()) => mca_core::Control::Continue,
            Err(e) => {
                self.error = Some(e);
                mca_core::Control::Stop
            }
        }
    }
}

/// A summary field by dotted name (`sample.n_automata` reaches into `sample`); Null when absent.
pub fn summary_field<'a>(summary: &'a Value, field: &str) -> &'a Value {
    field.split('.').fold(summary, |v, key| &v[key])
}

/// A JSON value as a CSV cell: numbers, booleans and strings as they are, anything else
/// (null, a missing field) empty.
pub fn csv_cell(value: &Value) -> String {
    match value {
        Value::Number(n) => n.to_string(),
        Value::Bool(b) => b.to_string(),
        Value::String(s) => s.clone(),
        _ => String::new(),
    }
}

/// Writes the chosen summary fields of every result as one CSV (one row per run; dotted names
/// reach into nested objects, e.g. `sample.n_automata`). A missing run or field is an empty cell.
pub fn write_aggregate(path: &Path, results: &[SweepResult], fields: &[&str]) -> Result<()> {
    let mut csv = csv::Writer::from_writer(Vec::new());
    csv.write_record(std::iter::once("run_id").chain(fields.iter().copied()))?;
    for r in results {
        let value = r
            .summary
            .as_ref()
            .and_then(|s| serde_json::to_value(s).ok())
            .unwrap_or(Value::Null);
        let mut record = vec![r.run_id.clone()];
        for f in fields {
            record.push(csv_cell(summary_field(&value, f)));
        }
        csv.write_record(&record)?;
    }
    let bytes = csv.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?;
    write_atomic(path, &bytes).with_context(|| format!("writing {}", path.display()))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A seconds-long elastic brick (also the job tests' scene).
    pub(crate) const TINY: &str = r#"
[sample]
diameter_m = 1e-6
base = 3
height = 4
[material]
young_modulus_pa = 80e9
poisson_ratio = 0.3
density_kg_m3 = 6000
strength_pa = inf
[loading]
max_strain = 0.002
velocity_m_s = 0.5
"#;

    #[test]
    fn results_are_written_skipped_on_rerun_and_aggregated() {
        let dir = std::env::temp_dir().join(format!("mca-sweep-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let base = Scene::parse(TINY, "tiny".into()).unwrap();
        let runs = vec![
            RunSpec {
                id: "solid".into(),
                sets: vec![],
            },
            RunSpec {
                id: "c10".into(),
                sets: vec!["sample.porosity=0.1".into()],
            },
        ];
        let opts = SweepOptions {
            parallel_runs: 2,
            threads_per_run: 1,
            progress: false,
            checkpoint_every: None,
        };
        let first = run_sweep(&base, &runs, &dir, &opts).unwrap();
        assert!(first.iter().all(|r| r.complete().is_some()));
        let e = |r: &[SweepResult], k: usize| r[k].complete().unwrap().e_eff_pa;
        assert!(e(&first, 1) < e(&first, 0));
        // a rerun skips finished runs: their files are not rewritten
        let stamp = std::fs::metadata(result_path(&dir, "solid"))
            .unwrap()
            .modified()
            .unwrap();
        let second = run_sweep(&base, &runs, &dir, &opts).unwrap();
        // compared as written (NaN fields, e.g. no first break, are unequal as f64)
        let text = |r: &[SweepResult]| -> Vec<String> {
            r.iter()
                .map(|r| r.summary.as_ref().unwrap().to_json_text().unwrap())
                .collect()
        };
        assert_eq!(text(&first), text(&second));
        assert_eq!(
            std::fs::metadata(result_path(&dir, "solid"))
                .unwrap()
                .modified()
                .unwrap(),
            stamp
        );
        // a damaged result file is redone
        std::fs::write(result_path(&dir, "c10"), "{ truncated").unwrap();
        let third = run_sweep(&base, &runs, &dir, &opts).unwrap();
        assert_eq!(e(&third, 1), e(&first, 1), "same seed, same answer");
        write_aggregate(
            &dir.join("data.csv"),
            &third,
            &["porosity", "e_eff_pa", "sample.n_automata"],
        )
        .unwrap();
        let csv = std::fs::read_to_string(dir.join("data.csv")).unwrap();
        assert_eq!(csv.lines().count(), 3);
        assert!(csv.starts_with("run_id,porosity,e_eff_pa,sample.n_automata\nsolid,0"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_run_whose_overrides_changed_is_redone() {
        let dir = std::env::temp_dir().join(format!("mca-sweep-sets-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let base = Scene::parse(TINY, "tiny".into()).unwrap();
        let opts = SweepOptions {
            parallel_runs: 1,
            threads_per_run: 1,
            progress: false,
            checkpoint_every: None,
        };
        let run = |seed: u64| RunSpec {
            id: "c20".into(),
            sets: vec!["sample.porosity=0.2".into(), format!("sample.seed={seed}")],
        };
        let first = run_sweep(&base, &[run(1)], &dir, &opts).unwrap();
        let second = run_sweep(&base, &[run(2)], &dir, &opts).unwrap();
        let s = |r: &[SweepResult]| r[0].complete().unwrap().clone();
        assert_eq!(s(&second).overrides.unwrap()[1], "sample.seed=2");
        assert_ne!(
            s(&first).e_eff_pa,
            s(&second).e_eff_pa,
            "another pore placement, another modulus"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn results_are_keyed_on_the_source_fingerprint_not_the_commit() {
        let dir = std::env::temp_dir().join(format!("mca-sweep-fp-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let base = Scene::parse(TINY, "tiny".into()).unwrap();
        let runs = vec![RunSpec {
            id: "solid".into(),
            sets: vec![],
        }];
        let opts = SweepOptions {
            parallel_runs: 1,
            threads_per_run: 1,
            progress: false,
            checkpoint_every: None,
        };
        run_sweep(&base, &runs, &dir, &opts).unwrap();
        let path = result_path(&dir, "solid");
        let edit = |field: &str, value: &str| {
            let mut v: Value =
                serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
            v[field] = Value::String(value.into());
            std::fs::write(&path, serde_json::to_string(&v).unwrap()).unwrap();
        };
        let stamp = |p: &Path| std::fs::metadata(p).unwrap().modified().unwrap();
        // written by another commit of the same sources: reused, file untouched
        edit("git_revision", "0000000-other");
        let before = stamp(&path);
        let again = run_sweep(&base, &runs, &dir, &opts).unwrap();
        assert_eq!(stamp(&path), before);
        assert_eq!(again[0].complete().unwrap().git_revision, "0000000-other");
        // written by a build of other sources: redone
        edit("source_fingerprint", "0000000000000000");
        let redone = run_sweep(&base, &runs, &dir, &opts).unwrap();
        let s = redone[0].complete().unwrap();
        assert_eq!(s.source_fingerprint, crate::job::SOURCE_FINGERPRINT);
        assert_eq!(s.git_revision, crate::job::GIT_REVISION);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_bad_override_fails_before_any_run() {
        let dir = std::env::temp_dir().join(format!("mca-sweep-bad-{}", std::process::id()));
        let base = Scene::parse(TINY, "tiny".into()).unwrap();
        let runs = vec![RunSpec {
            id: "x".into(),
            sets: vec!["engine.predictor=magic".into()],
        }];
        let err = run_sweep(&base, &runs, &dir, &SweepOptions::default()).unwrap_err();
        assert!(format!("{err:#}").contains("engine.predictor"));
        assert!(!result_path(&dir, "x").exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
