//! `mca run [SCENE.toml] [--set KEY=VALUE ...] [--out DIR] [--json] [--threads N] [--vtk EVERY]
//! [--dump EVERY] [--checkpoint-every STEPS|TIME]` and `mca run --restart DIR`: a uniaxial
//! compression run of a scene, and its continuation from a checkpoint.
//!
//! Everything is validated (sample, material, engine, loading) before the output directory
//! is touched, so bad input writes nothing. During the run the loading diagram is streamed
//! to `DIR/diagram.csv` (flushed at every progress report), so an interrupted run keeps
//! every finished row; `DIR/summary.json` is written atomically at the end with
//! `"complete": false` and the reason when the run was cancelled (Ctrl-C) or went
//! non-finite. Progress goes to stderr as a bar with ETA when stderr is a terminal, and is
//! silent otherwise.

use std::fs::File;
use std::io::{BufWriter, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use mca_core::{
    Control, DiagramRow, Observer, Progress, RunCheckpoint, RunReport, State, StopReason,
};
use mca_lattice::Sample;

use crate::error::input_error;
use crate::job::{Job, QUASI_STATIC_KINETIC_RATIO};
use crate::output::atomic::write_atomic;
use crate::output::checkpoint::{self, CHECKPOINT_FILE, Checkpoint, CheckpointEvery, OutputMarks};
use crate::output::diagram;
use crate::output::dump::LammpsDump;
use crate::output::run_dir::{RunDir, VTK_DIR};
use crate::output::snapshot::write_state_vtu;
use crate::output::vtk::write_pvd;

use crate::scene::{ResolvedRun, Scene, Solver};

/// The flags `mca run` and `mca modulus` share.
#[derive(Args)]
pub struct SceneArgs {
    /// Scene file (TOML). Without it, the embedded default scene.
    pub scene: Option<PathBuf>,
    /// Override a scene key, e.g. `--set sample.porosity=0.3` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Output directory: summary.json and scene.toml; `mca run` adds diagram.csv, log.txt and
    /// the VTK and LAMMPS frames it is asked for.
    #[arg(long, default_value = "mca-out")]
    pub out: PathBuf,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// Worker threads (overrides engine.threads; results are identical for any value).
    #[arg(long)]
    pub threads: Option<usize>,
}

#[derive(Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub common: SceneArgs,
    /// Write a VTK frame at step 0, every EVERY steps and at the end (overrides
    /// output.vtk_every_steps); binary, compressed, indexed by run.pvd for ParaView.
    #[arg(long, value_name = "EVERY")]
    pub vtk: Option<u64>,
    /// Write a LAMMPS text dump (dump.lammpstrj, for OVITO) at step 0, every EVERY steps and at
    /// the end (overrides output.dump_every_steps).
    #[arg(long, value_name = "EVERY")]
    pub dump: Option<u64>,
    /// Write a checkpoint (DIR/checkpoint.mca) every STEPS steps (`20000`) or every TIME of
    /// wall clock (`10min`, `1h`), and on SIGTERM or Ctrl-C, so that `--restart DIR` continues a
    /// killed run to the result it would have had. The previous checkpoint stays whole until
    /// the new one is written.
    #[arg(long, value_name = "STEPS|TIME")]
    pub checkpoint_every: Option<String>,
    /// Continue the run in DIR from its checkpoint, bit-identical to a run never stopped (the
    /// scene is the checkpoint's; --threads may change, results do not). Without a checkpoint
    /// yet, DIR's scene.toml runs from the start; a complete run is left as it is.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["scene", "sets", "out", "vtk", "dump"])]
    pub restart: Option<PathBuf>,
}

/// The flags of `mca modulus`: those of `mca run` without the frames (a static solve has no
/// time steps to snapshot).
#[derive(Args)]
pub struct ModulusArgs {
    #[command(flatten)]
    pub common: SceneArgs,
}

pub fn execute(args: RunArgs) -> Result<()> {
    execute_with(args, false)
}

/// `mca modulus`: `mca run` with `run.solver = "static"`.
pub fn execute_modulus(args: ModulusArgs) -> Result<()> {
    let args = RunArgs {
        common: args.common,
        vtk: None,
        dump: None,
        checkpoint_every: None,
        restart: None,
    };
    execute_with(args, true)
}

/// `mca run`, or `mca modulus` when `force_static` (the scene's solver becomes "static").
pub fn execute_with(args: RunArgs, force_static: bool) -> Result<()> {
    let every = args
        .checkpoint_every
        .as_deref()
        .map(CheckpointEvery::parse)
        .transpose()?;
    if let Some(dir) = &args.restart {
        return restart(&args, dir, every);
    }
    let mut scene = Scene::load(args.common.scene.as_deref())?;
    scene.apply_sets(&args.common.sets)?;
    if let Some(t) = args.common.threads {
        scene.apply_sets(&[format!("engine.threads={t}")])?;
    }
    if let Some(v) = args.vtk {
        scene.apply_sets(&[format!("output.vtk_every_steps={v}")])?;
    }
    if let Some(v) = args.dump {
        scene.apply_sets(&[format!("output.dump_every_steps={v}")])?;
    }
    if force_static {
        scene.apply_sets(&["run.solver=static".to_string()])?;
    }
    let job = Job::prepare(scene)?;
    execute_job(&args, &args.common.out, &job, every, None)
}

/// `mca run --restart DIR`: continue from DIR's checkpoint, or run DIR's scene from the start
/// when it has none yet; a complete run is left alone.
fn restart(args: &RunArgs, dir: &Path, every: Option<CheckpointEvery>) -> Result<()> {
    let summary_path = dir.join("summary.json");
    if let Some(summary) = crate::sweep::read_result(&summary_path)
        && summary.complete
    {
        crate::outln!(
            "{}: the run is complete (summary.json); nothing to continue",
            dir.display()
        );
        return Ok(());
    }
    let with_threads = |mut scene: Scene| -> Result<Scene> {
        if let Some(t) = args.common.threads {
            scene.apply_sets(&[format!("engine.threads={t}")])?;
        }
        Ok(scene)
    };
    let checkpoint_path = dir.join(CHECKPOINT_FILE);
    if checkpoint_path.exists() {
        let checkpoint = checkpoint::read(&checkpoint_path)?;
        let scene = Scene::parse(&checkpoint.scene_toml, checkpoint.scene_source.clone())?;
        let job = Job::prepare(with_threads(scene)?)?;
        let every = every.or(Some(checkpoint.every));
        return execute_job(args, dir, &job, every, Some(checkpoint));
    }
    let scene_path = dir.join("scene.toml");
    if !scene_path.is_file() {
        return Err(input_error(format!(
            "--restart {}: no {CHECKPOINT_FILE} and no scene.toml there: not the directory of an \
             mca run",
            dir.display()
        )));
    }
    eprintln!(
        "--restart {}: no checkpoint written yet; running its scene.toml from the start",
        dir.display()
    );
    let mut scene = Scene::load(Some(&scene_path))?;
    // the run goes on under the source its scene.toml records (Job::scene_toml_text writes it),
    // so that its summary says what an uninterrupted run's says
    if let Some(source) = std::fs::read_to_string(&scene_path).ok().and_then(|t| {
        t.lines()
            .find_map(|l| l.strip_prefix("# source: ").map(str::to_string))
    }) {
        scene.source = source;
    }
    let job = Job::prepare(with_threads(scene)?)?;
    execute_job(args, dir, &job, every, None)
}

/// Runs `job` into `out`: the static solve, or the explicit run (continued from `resume` when
/// given), with checkpoints at `every`.
fn execute_job(
    args: &RunArgs,
    out: &Path,
    job: &Job,
    every: Option<CheckpointEvery>,
    resume: Option<Checkpoint>,
) -> Result<()> {
    if job.resolved.solver == Solver::Static {
        if job.resolved.vtk_every_steps > 0 || job.resolved.dump_every_steps > 0 {
            return Err(input_error(
                "output.vtk_every_steps / --vtk and output.dump_every_steps / --dump: the static solver has no time steps to snapshot; use run.solver = \"explicit\"",
            ));
        }
        if every.is_some() {
            return Err(input_error(
                "--checkpoint-every: the static solver has no time steps to checkpoint (a solve \
                 takes seconds); use run.solver = \"explicit\" or leave the flag out",
            ));
        }
        return execute_static(args, out, job);
    }
    let run = job.compression()?;

    // validated: from here on, files are written
    let dir = match &resume {
        None => prepare_out(out, job)?,
        Some(_) => RunDir::reopen(out)?,
    };
    let out = dir.path().to_path_buf();

    let cancel = Arc::new(AtomicBool::new(false));
    {
        let cancel = cancel.clone();
        // SIGINT, SIGTERM (what Slurm, PBS and `docker stop` send) and SIGHUP alike: stop after
        // the current step and write an honest, incomplete summary. A second handler cannot be
        // installed in the same process (tests call execute once).
        let _ = ctrlc::set_handler(move || cancel.store(true, Ordering::SeqCst));
    }
    let mut observer = RunObserver::new(
        &out,
        &job.sample,
        &job.resolved,
        run.steps_to_max_strain(),
        cancel,
        resume.as_ref(),
    )?;
    if let Some(every) = every {
        observer.checkpoints = Some(Checkpoints {
            every,
            path: out.join(CHECKPOINT_FILE),
            scene_source: job.scene.source.clone(),
            scene_toml: toml::to_string(&job.resolved_scene()).unwrap_or_default(),
            last: Instant::now(),
            written: 0,
        });
    }
    observer.log.line(&format!(
        "mca {} run of {}: {} automata, {} pairs, {} thread(s), dt {:.3e} s, about {:.3e} steps to \
         loading.max_strain = {}",
        env!("CARGO_PKG_VERSION"),
        job.scene.source,
        job.sample.len(),
        job.sample.pairs.len(),
        job.resolved.engine.numerics.threads,
        run.simulation().dt_s(),
        run.steps_to_max_strain(),
        job.resolved.loading.max_strain
    ));
    let report = match resume {
        Some(checkpoint) => {
            observer.log.line(&format!(
                "restarted from {} at step {} ({} diagram rows, {:.1} s of wall time before)",
                out.join(CHECKPOINT_FILE).display(),
                checkpoint.run.steps(),
                checkpoint.run.rows().len(),
                checkpoint.run.wall_s()
            ));
            run.resume(checkpoint.run, &mut observer)
                .map_err(crate::error::core_error)?
        }
        None => {
            observer.initial_frame(run.simulation().state());
            run.run(&mut observer)
        }
    };
    // a write error stops the run and is reported after the summary (which records the rows
    // that made it to disk) has been written
    let output_error = observer.finish(&report).err();

    let mut summary = job.explicit_summary(&report, observer.rows);
    if let Some(e) = summary.explicit.as_mut() {
        e.vtk_frames = observer.vtk_frames.len();
    }
    if let Some(e) = &output_error {
        summary.complete = false;
        summary.stop_reason = "output_error".into();
        summary.error = Some(format!(
            "{e:#}; diagram.csv holds the first {} rows completely",
            observer.rows
        ));
    }
    let text = summary.to_json_text()?;
    write_atomic(&out.join("summary.json"), text.as_bytes())
        .with_context(|| format!("writing {}", out.join("summary.json").display()))?;
    let checkpoint_path = out.join(CHECKPOINT_FILE);
    let checkpointed =
        observer.checkpoints.as_ref().is_some_and(|c| c.written > 0) || checkpoint_path.exists();
    if summary.complete {
        // the complete summary supersedes it (and a checkpoint is the largest file of a run)
        match std::fs::remove_file(&checkpoint_path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(anyhow::Error::new(e)
                    .context(format!("removing {}", checkpoint_path.display())));
            }
            _ => {}
        }
    }
    if let Some(e) = output_error {
        return Err(e.context(format!(
            "the run stopped on a write error at step {}; summary marked incomplete in {}",
            report.summary.steps,
            out.join("summary.json").display()
        )));
    }
    if args.common.json {
        crate::outln!("{text}");
    } else {
        print_summary(&report, summary.complete, &out);
    }
    if let (false, None, Some(why)) = (summary.complete, &report.error, &summary.error)
        && report.stop != StopReason::Cancelled
    {
        return Err(anyhow::anyhow!(
            "{why} (summary marked incomplete in {})",
            out.join("summary.json").display()
        ));
    }
    match (&report.error, report.stop) {
        (Some(e), _) => Err(anyhow::anyhow!(
            "{e}; the diagram up to that step is in {} (summary marked incomplete)",
            out.join("diagram.csv").display()
        )),
        (None, StopReason::Cancelled) if checkpointed => Err(anyhow::anyhow!(
            "interrupted at step {}; what was computed is in {} (summary marked incomplete); \
             `mca run --restart {}` continues it from its checkpoint",
            report.summary.steps,
            out.display(),
            out.display()
        )),
        (None, StopReason::Cancelled) => Err(anyhow::anyhow!(
            "interrupted at step {}; what was computed is in {} (summary marked incomplete)",
            report.summary.steps,
            out.display()
        )),
        _ => Ok(()),
    }
}

/// The static path: validate, solve, write `scene.toml` and `summary.json` (no diagram: there
/// is no loading history), print.
fn execute_static(args: &RunArgs, out: &Path, job: &Job) -> Result<()> {
    job.validate()?;
    let dir = prepare_out(out, job)?;
    let out = dir.path();
    let report = job.solve_static();
    let summary = job.static_summary(&report);
    let text = summary.to_json_text()?;
    write_atomic(&out.join("summary.json"), text.as_bytes())
        .with_context(|| format!("writing {}", out.join("summary.json").display()))?;
    let report = report.map_err(|e| {
        anyhow::anyhow!(
            "{e}; summary marked incomplete in {}",
            out.join("summary.json").display()
        )
    })?;
    if let (false, Some(why)) = (summary.complete, &summary.error) {
        if !args.common.json {
            crate::outln!("static solve INCOMPLETE");
        }
        return Err(anyhow::anyhow!(
            "{why} (summary marked incomplete in {})",
            out.join("summary.json").display()
        ));
    }
    if args.common.json {
        crate::outln!("{text}");
    } else {
        crate::outln!(
            "static solve complete: {} iterations of {} ({:.2} s), relative residual {:.1e}",
            report.iterations,
            report.method,
            report.wall_s,
            report.relative_residual
        );
        crate::outln!(
            "  automata             {} ({} pairs, porosity {:.4})",
            report.n_automata,
            report.n_pairs,
            report.porosity
        );
        crate::outln!(
            "  E_eff                {:.3} GPa ({:.4} E0)",
            report.e_eff_pa / 1e9,
            report.e_eff_pa / job.resolved.material.young_modulus_pa
        );
        crate::outln!("  nu_eff               {:.4}", report.nu_eff);
        crate::outln!("  output               {}", out.display());
    }
    Ok(())
}

/// Claims the output directory (its lock; an earlier run's files removed; a "running"
/// summary) and writes the resolved `scene.toml` into it. Called after validation: bad input
/// writes nothing.
fn prepare_out(out: &Path, job: &Job) -> Result<RunDir> {
    let dir = RunDir::claim(out)?;
    let path = dir.join("scene.toml");
    write_atomic(&path, job.scene_toml_text().as_bytes())
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(dir)
}

/// Streams rows to CSV, keeps `log.txt` (and the batch log on stderr), drives the progress
/// bar, writes VTK frames at exact step counts, honours Ctrl-C and SIGTERM within a step.
struct RunObserver<'s> {
    csv: BufWriter<File>,
    csv_path: PathBuf,
    bar: ProgressBar,
    log: RunLog,
    cancel: Arc<AtomicBool>,
    vtk_every: u64,
    vtk_dir: PathBuf,
    dump_every: u64,
    dump: Option<LammpsDump>,
    last_dump_step: Option<u64>,
    vtk_frames: Vec<(f64, String)>,
    /// The sample's positions, the reference of the displacements in the frames (borrowed: the
    /// sample outlives the run).
    reference_positions: &'s [[f64; 3]],
    /// Rows written completely to diagram.csv.
    rows: usize,
    last_row: Option<DiagramRow>,
    last_time_s: f64,
    /// The first write error, with the file it concerns; the run stops on it.
    io_error: Option<anyhow::Error>,
    out: PathBuf,
    n_automata: usize,
    /// The last step seen (the final frame's step).
    steps: u64,
    started: Instant,
    last_log: Instant,
    last_tick: Instant,
    /// Where and how often checkpoints are written; None: never.
    checkpoints: Option<Checkpoints>,
}

/// The checkpoint cadence of a run and its bookkeeping.
struct Checkpoints {
    every: CheckpointEvery,
    path: PathBuf,
    /// Where the scene came from, kept through restarts.
    scene_source: String,
    /// The resolved scene (TOML) a restart runs again.
    scene_toml: String,
    /// When the last checkpoint was written (or the run started).
    last: Instant,
    written: usize,
}

/// How often a batch log line is written (stderr not a terminal, and log.txt always).
const LOG_EVERY: Duration = Duration::from_secs(10);
/// How often the terminal bar's position is refreshed from the step count.
const BAR_EVERY: Duration = Duration::from_millis(200);

impl<'s> RunObserver<'s> {
    fn new(
        out: &Path,
        sample: &'s Sample,
        resolved: &ResolvedRun,
        steps_to_max_strain: f64,
        cancel: Arc<AtomicBool>,
        resume: Option<&Checkpoint>,
    ) -> Result<Self> {
        let csv_path = out.join("diagram.csv");
        let file =
            File::create(&csv_path).with_context(|| format!("creating {}", csv_path.display()))?;
        let mut csv = BufWriter::new(file);
        writeln!(csv, "{}", diagram::HEADER)
            .with_context(|| format!("writing {}", csv_path.display()))?;
        // a restart writes the diagram again from the checkpoint's rows: the killed run may
        // have written rows past the checkpoint, which the continued run writes once more
        let resumed_rows = resume.map_or(&[][..], |c| c.run.rows());
        for r in resumed_rows {
            writeln!(csv, "{}", diagram::row(r))
                .with_context(|| format!("writing {}", csv_path.display()))?;
        }
        let marks = resume.map(|c| c.marks.clone()).unwrap_or_default();
        let terminal = std::io::stderr().is_terminal();
        let bar = if terminal {
            let bar = ProgressBar::new(steps_to_max_strain.clamp(1.0, u64::MAX as f64) as u64);
            bar.set_style(
                ProgressStyle::with_template(
                    "{spinner} [{elapsed_precise}] {bar:30} step {pos}/{len}, ETA {eta} to max \
                     strain (a strength run stops earlier, past its peak)  {msg}",
                )
                .expect("static template"),
            );
            bar.enable_steady_tick(Duration::from_millis(250));
            bar.set_message("starting");
            bar
        } else {
            ProgressBar::hidden()
        };
        let log = RunLog::open(&out.join("log.txt"), !terminal, resume.is_some())?;
        let dump = if resolved.dump_every_steps > 0 {
            let path = out.join("dump.lammpstrj");
            let opened = match marks.dump_bytes {
                Some(len) if resume.is_some() => LammpsDump::reopen(&path, len),
                _ => LammpsDump::create(&path),
            };
            Some(opened.with_context(|| format!("opening {}", path.display()))?)
        } else {
            None
        };
        if let Some(c) = resume {
            remove_frames_after(&out.join(VTK_DIR), c.run.steps())?;
        }
        let now = Instant::now();
        Ok(RunObserver {
            csv,
            csv_path,
            bar,
            log,
            cancel,
            vtk_every: resolved.vtk_every_steps,
            vtk_dir: out.join(VTK_DIR),
            dump_every: resolved.dump_every_steps,
            dump,
            last_dump_step: marks.last_dump_step,
            vtk_frames: marks.vtk_frames,
            reference_positions: &sample.positions,
            rows: resumed_rows.len(),
            last_row: resumed_rows.last().copied(),
            last_time_s: marks.last_time_s,
            io_error: None,
            out: out.to_path_buf(),
            n_automata: sample.len(),
            steps: resume.map_or(0, |c| c.run.steps()),
            started: now,
            last_log: now,
            last_tick: now,
            checkpoints: None,
        })
    }

    /// Writes a checkpoint of `run` with the writers' marks, after flushing them so the marks
    /// describe what is on disk.
    fn write_checkpoint(&mut self, run: &RunCheckpoint) -> Result<()> {
        self.csv
            .flush()
            .with_context(|| format!("writing {}", self.csv_path.display()))?;
        let dump_bytes = match self.dump.as_mut() {
            Some(d) => {
                let path = d.path().display().to_string();
                Some(d.flushed_len().with_context(|| format!("writing {path}"))?)
            }
            None => None,
        };
        let marks = OutputMarks {
            vtk_frames: self.vtk_frames.clone(),
            dump_bytes,
            last_dump_step: self.last_dump_step,
            last_time_s: self.last_time_s,
        };
        let Some(c) = self.checkpoints.as_mut() else {
            return Ok(());
        };
        debug_assert_eq!(self.rows, run.rows().len(), "the CSV holds the run's rows");
        checkpoint::write(
            &c.path,
            &c.scene_source,
            &c.scene_toml,
            c.every,
            &marks,
            run,
        )?;
        c.written += 1;
        c.last = Instant::now();
        Ok(())
    }

    fn snapshot(&mut self, name: String, time_s: f64, state: &State) {
        let path = self.vtk_dir.join(&name);
        if let Err(e) = write_state_vtu(&path, state, self.reference_positions) {
            self.io_error.get_or_insert(
                anyhow::Error::new(e).context(format!("writing {}", path.display())),
            );
            return;
        }
        self.vtk_frames.push((time_s, format!("{VTK_DIR}/{name}")));
        let pvd = self.out.join("run.pvd");
        if let Err(e) = write_pvd(&pvd, &self.vtk_frames) {
            self.io_error
                .get_or_insert(anyhow::Error::new(e).context(format!("writing {}", pvd.display())));
        }
    }

    /// The frame of the initial state (t = 0), before the first step.
    fn initial_frame(&mut self, state: &State) {
        if self.vtk_every > 0 {
            self.snapshot(format!("frame_{:09}.vtu", 0), 0.0, state);
        }
        self.dump_frame(0, state);
    }

    fn dump_frame(&mut self, step: u64, state: &State) {
        let Some(dump) = self.dump.as_mut() else {
            return;
        };
        if self.last_dump_step == Some(step) {
            return;
        }
        if let Err(e) = dump.frame(step, state) {
            let path = dump.path().display().to_string();
            self.io_error
                .get_or_insert(anyhow::Error::new(e).context(format!("writing {path}")));
        }
        self.last_dump_step = Some(step);
    }

    fn log_line(&mut self, step: u64) {
        let wall = self.started.elapsed().as_secs_f64();
        let rate = step as f64 * self.n_automata as f64 / wall.max(1e-9);
        let line = match &self.last_row {
            Some(r) => format!(
                "step {step:>10}  t {:.4e} s  strain {:.5}  stress {:.2} MPa  broken {}  \
                 {rate:.3e} automaton-steps/s  elapsed {wall:.0} s",
                r.time_s,
                r.strain,
                r.stress_pa / 1e6,
                r.broken_pairs
            ),
            None => format!("step {step:>10}  {rate:.3e} automaton-steps/s  elapsed {wall:.0} s"),
        };
        self.log.line(&line);
    }

    fn finish(&mut self, report: &RunReport) -> Result<()> {
        self.bar.finish_and_clear();
        if let Err(e) = self.csv.flush() {
            self.io_error.get_or_insert(
                anyhow::Error::new(e).context(format!("writing {}", self.csv_path.display())),
            );
        }
        self.log_line(report.summary.steps);
        self.log.line(&format!(
            "stopped by {} after {} steps, {:.1} s; {} diagram rows in {}",
            crate::job::stop_name(report.stop),
            report.summary.steps,
            report.summary.wall_s,
            self.rows,
            self.csv_path.display()
        ));
        let total = report.timers.total().as_secs_f64().max(1e-12);
        self.log.line("stage                     wall s   share");
        for (name, secs) in report.timers.breakdown() {
            self.log.line(&format!(
                "{name:<24} {secs:>8.2}  {:>5.1} %",
                100.0 * secs / total
            ));
        }
        if let Some(e) = self.log.error.take() {
            self.io_error.get_or_insert(e);
        }
        match self.io_error.take() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

impl Observer for RunObserver<'_> {
    fn row(&mut self, r: &DiagramRow) {
        if self.io_error.is_some() {
            return;
        }
        match writeln!(self.csv, "{}", diagram::row(r)) {
            Ok(()) => self.rows += 1,
            Err(e) => {
                self.io_error.get_or_insert(
                    anyhow::Error::new(e).context(format!("writing {}", self.csv_path.display())),
                );
            }
        }
        self.last_row = Some(*r);
    }

    fn progress(&mut self, p: &Progress, _state: &State) -> Control {
        // flush so that a kill loses at most one progress interval of rows
        if let Err(e) = self.csv.flush() {
            self.io_error.get_or_insert(
                anyhow::Error::new(e).context(format!("writing {}", self.csv_path.display())),
            );
        }
        self.bar.set_message(format!(
            "ε {:.3} %  σ {:.0} MPa (peak {:.0})  broken {}",
            100.0 * p.strain,
            p.stress_pa / 1e6,
            p.peak_stress_pa / 1e6,
            p.broken_pairs
        ));
        self.last_time_s = p.time_s;
        Control::Continue
    }

    fn after_step(&mut self, step: u64, state: &State) -> Control {
        if self.vtk_every > 0 && step.is_multiple_of(self.vtk_every) {
            let time = self.last_row.map_or(self.last_time_s, |r| r.time_s);
            self.snapshot(format!("frame_{step:09}.vtu"), time, state);
        }
        if self.dump_every > 0 && step.is_multiple_of(self.dump_every) {
            self.dump_frame(step, state);
        }
        self.steps = step;
        let now = Instant::now();
        if now.duration_since(self.last_tick) >= BAR_EVERY {
            self.last_tick = now;
            self.bar.set_position(step);
        }
        if now.duration_since(self.last_log) >= LOG_EVERY {
            self.last_log = now;
            self.log_line(step);
        }
        if self.io_error.is_some() {
            return Control::Stop;
        }
        // with checkpoints, a stop request is answered by a last checkpoint, then the stop
        // ([`Observer::checkpoint_due`] sees the request after this step's stop checks)
        if self.cancel.load(Ordering::SeqCst) && self.checkpoints.is_none() {
            Control::Stop
        } else {
            Control::Continue
        }
    }

    fn checkpoint_due(&mut self, step: u64) -> bool {
        let Some(c) = &self.checkpoints else {
            return false;
        };
        self.cancel.load(Ordering::SeqCst) || c.every.due(step, c.last.elapsed())
    }

    fn checkpoint(&mut self, run: &RunCheckpoint) -> Control {
        if let Err(e) = self.write_checkpoint(run) {
            self.io_error.get_or_insert(e);
            return Control::Stop;
        }
        if self.cancel.load(Ordering::SeqCst) {
            self.log.line(&format!(
                "stop requested: checkpoint written at step {}",
                run.steps()
            ));
            Control::Stop
        } else {
            Control::Continue
        }
    }

    fn finished(&mut self, state: &State) {
        // the final state, unless the last step was a dump step already
        self.dump_frame(self.steps, state);
        if self.vtk_every > 0 {
            // the final state always gets a frame, after the periodic ones
            let time = self.last_row.map_or(self.last_time_s, |r| r.time_s);
            self.snapshot("frame_final.vtu".into(), time, state);
        }
    }
}

/// `DIR/log.txt`, always, and the same lines on stderr when stderr is not a terminal (a batch
/// job's log: a Slurm output file fills as the run goes, like a LAMMPS thermo log).
struct RunLog {
    file: BufWriter<File>,
    path: PathBuf,
    to_stderr: bool,
    error: Option<anyhow::Error>,
}

impl RunLog {
    /// Opens the log: a new one, or the existing one continued (`append`, for a restart).
    fn open(path: &Path, to_stderr: bool, append: bool) -> Result<RunLog> {
        let file = std::fs::OpenOptions::new()
            .create(true)
            .write(true)
            .append(append)
            .truncate(!append)
            .open(path)
            .with_context(|| format!("opening {}", path.display()))?;
        Ok(RunLog {
            file: BufWriter::new(file),
            path: path.to_path_buf(),
            to_stderr,
            error: None,
        })
    }

    fn line(&mut self, text: &str) {
        if self.to_stderr {
            eprintln!("{text}");
        }
        if self.error.is_none()
            && let Err(e) = writeln!(self.file, "{text}").and_then(|()| self.file.flush())
        {
            self.error =
                Some(anyhow::Error::new(e).context(format!("writing {}", self.path.display())));
        }
    }
}

/// Removes the VTK frames a killed run wrote after `step` (and its final frame): the continued
/// run writes them again, and run.pvd lists only the frames up to the checkpoint until then.
fn remove_frames_after(vtk_dir: &Path, step: u64) -> Result<()> {
    let Ok(entries) = std::fs::read_dir(vtk_dir) else {
        return Ok(());
    };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let stale = match name
            .strip_prefix("frame_")
            .and_then(|n| n.strip_suffix(".vtu"))
        {
            Some("final") => true,
            Some(n) => n.parse::<u64>().is_ok_and(|s| s > step),
            None => false,
        };
        if stale {
            std::fs::remove_file(entry.path())
                .with_context(|| format!("removing {}", entry.path().display()))?;
        }
    }
    Ok(())
}

fn print_summary(report: &RunReport, complete: bool, out: &Path) {
    let s = &report.summary;
    let status = if complete { "complete" } else { "INCOMPLETE" };
    crate::outln!(
        "run {status}: stopped by {} after {} steps ({:.1} s)",
        crate::job::stop_name(report.stop),
        s.steps,
        s.wall_s
    );
    crate::outln!(
        "  automata             {} ({} pairs, porosity {:.4})",
        s.n_automata,
        s.n_pairs,
        s.porosity
    );
    crate::outln!("  E_eff                {:.3} GPa", s.e_eff_pa / 1e9);
    if s.max_kinetic_ratio >= QUASI_STATIC_KINETIC_RATIO {
        crate::outln!(
            "  WARNING              the loading was not quasi-static in the fit window (kinetic/internal energy up to {:.2} > {QUASI_STATIC_KINETIC_RATIO}): E_eff and nu_eff may be off by more than 1 %; lower loading.velocity_m_s or use `mca modulus`",
            s.max_kinetic_ratio
        );
    }
    crate::outln!("  nu_eff               {:.4}", s.nu_eff);
    if s.peak_passed {
        crate::outln!(
            "  strength             {:.1} MPa at strain {:.4} %",
            s.strength_pa / 1e6,
            100.0 * s.strain_at_peak
        );
    } else if s.strength_pa.is_finite() {
        crate::outln!(
            "  strength             not reached: the run ended at {:.3} % strain without passing its peak; the largest stress so far, {:.1} MPa, is a lower bound only (raise loading.max_strain)",
            100.0 * s.final_strain,
            s.strength_pa / 1e6
        );
    }
    crate::outln!("  broken pairs         {}", s.broken_pairs);
    crate::outln!(
        "  dt                   {:.3e} s ({} R/c_p); {:.3e} automaton-steps/s on {} thread(s)",
        s.dt_s,
        s.dt_factor,
        s.automaton_steps_per_s,
        s.threads
    );
    crate::outln!("  output               {}", out.display());
}
