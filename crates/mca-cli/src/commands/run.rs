//! `mca run [SCENE.toml] [--set KEY=VALUE ...] [--out DIR] [--json] [--threads N] [--vtk EVERY]`:
//! a uniaxial compression run of a scene.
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

use anyhow::{Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use mca_core::{Control, DiagramRow, Observer, Progress, RunReport, State, StopReason};
use mca_lattice::Sample;

use crate::error::input_error;
use crate::job::{Job, QUASI_STATIC_KINETIC_RATIO};
use crate::output::atomic::write_atomic;
use crate::output::diagram;
use crate::output::snapshot::write_state_vtu;
use crate::output::vtk::write_pvd;

use crate::scene::{ResolvedRun, Scene, Solver};

#[derive(Args)]
pub struct RunArgs {
    /// Scene file (TOML). Without it, the embedded default scene.
    pub scene: Option<PathBuf>,
    /// Override a scene key, e.g. `--set sample.porosity=0.3` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Output directory (diagram.csv, summary.json, scene.toml, VTK files).
    #[arg(long, default_value = "mca-out")]
    pub out: PathBuf,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// Worker threads (overrides engine.threads; results are identical for any value).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Write a VTK snapshot every EVERY steps (overrides output.vtk_every_steps).
    #[arg(long, value_name = "EVERY")]
    pub vtk: Option<u64>,
}

pub fn execute(args: RunArgs) -> Result<()> {
    execute_with(args, false)
}

/// `mca run`, or `mca modulus` when `force_static` (the scene's solver becomes "static").
pub fn execute_with(args: RunArgs, force_static: bool) -> Result<()> {
    let mut scene = Scene::load(args.scene.as_deref())?;
    scene.apply_sets(&args.sets)?;
    if let Some(t) = args.threads {
        scene.apply_sets(&[format!("engine.threads={t}")])?;
    }
    if let Some(v) = args.vtk {
        scene.apply_sets(&[format!("output.vtk_every_steps={v}")])?;
    }
    if force_static {
        scene.apply_sets(&["run.solver=static".to_string()])?;
    }
    let job = Job::prepare(scene)?;
    if job.resolved.solver == Solver::Static {
        if job.resolved.vtk_every_steps > 0 {
            return Err(input_error(
                "output.vtk_every_steps / --vtk: the static solver has no time steps to snapshot; use run.solver = \"explicit\"",
            ));
        }
        return execute_static(&args, &job);
    }
    let run = job.compression()?;

    // validated: from here on, files are written
    let out = prepare_out(&args.out, &job.scene)?;

    let cancel = Arc::new(AtomicBool::new(false));
    {
        let cancel = cancel.clone();
        // a second handler cannot be installed in the same process (tests call execute once)
        let _ = ctrlc::set_handler(move || cancel.store(true, Ordering::SeqCst));
    }
    let mut observer = RunObserver::new(&out, &job.sample, &job.resolved, cancel)?;
    let report = run.run(&mut observer);
    observer.finish()?;

    let mut summary = job.explicit_summary(&report, observer.rows);
    if let Some(e) = summary.explicit.as_mut() {
        e.vtk_frames = observer.vtk_frames.len();
    }
    let text = summary.to_json_text()?;
    write_atomic(&out.join("summary.json"), text.as_bytes())
        .with_context(|| format!("writing {}", out.join("summary.json").display()))?;
    if args.json {
        println!("{text}");
    } else {
        print_summary(&report, &out);
    }
    match (&report.error, report.stop) {
        (Some(e), _) => Err(anyhow::anyhow!(
            "{e}; the diagram up to that step is in {} (summary marked incomplete)",
            out.join("diagram.csv").display()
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
fn execute_static(args: &RunArgs, job: &Job) -> Result<()> {
    job.validate()?;
    let out = prepare_out(&args.out, &job.scene)?;
    let report = job.solve_static();
    let text = job.static_summary(&report).to_json_text()?;
    write_atomic(&out.join("summary.json"), text.as_bytes())
        .with_context(|| format!("writing {}", out.join("summary.json").display()))?;
    let report = report.map_err(|e| {
        anyhow::anyhow!(
            "{e}; summary marked incomplete in {}",
            out.join("summary.json").display()
        )
    })?;
    if args.json {
        println!("{text}");
    } else {
        println!(
            "static solve complete: {} iterations of {} ({:.2} s), relative residual {:.1e}",
            report.iterations, report.method, report.wall_s, report.relative_residual
        );
        println!(
            "  automata             {} ({} pairs, porosity {:.4})",
            report.n_automata, report.n_pairs, report.porosity
        );
        println!(
            "  E_eff                {:.3} GPa ({:.4} E0)",
            report.e_eff_pa / 1e9,
            report.e_eff_pa / job.resolved.material.young_modulus_pa
        );
        println!("  nu_eff               {:.4}", report.nu_eff);
        println!("  output               {}", out.display());
    }
    Ok(())
}

/// Creates the output directory and writes the resolved `scene.toml` into it (after validation:
/// bad input writes nothing).
fn prepare_out(out: &Path, scene: &Scene) -> Result<PathBuf> {
    std::fs::create_dir_all(out).map_err(|e| {
        input_error(format!(
            "--out {}: cannot create directory: {e}",
            out.display()
        ))
    })?;
    write_atomic(&out.join("scene.toml"), scene_text(scene).as_bytes())
        .with_context(|| format!("writing {}", out.join("scene.toml").display()))?;
    Ok(out.to_path_buf())
}

fn scene_text(scene: &Scene) -> String {
    format!(
        "# resolved scene of this run (source: {}, after --set overrides)\n{}",
        scene.source,
        toml::to_string(&scene.table).unwrap_or_default()
    )
}

/// Streams rows to CSV, drives the progress bar, writes VTK snapshots, honours Ctrl-C.
struct RunObserver {
    csv: BufWriter<File>,
    bar: ProgressBar,
    cancel: Arc<AtomicBool>,
    vtk_every: u64,
    vtk_dir: PathBuf,
    vtk_frames: Vec<(f64, String)>,
    next_vtk_step: u64,
    reference_positions: Vec<[f64; 3]>,
    lines: Vec<[u32; 2]>,
    rows: usize,
    last_time_s: f64,
    io_error: Option<std::io::Error>,
    out: PathBuf,
}

impl RunObserver {
    fn new(
        out: &Path,
        sample: &Sample,
        resolved: &ResolvedRun,
        cancel: Arc<AtomicBool>,
    ) -> Result<Self> {
        let path = out.join("diagram.csv");
        let file = File::create(&path).with_context(|| format!("creating {}", path.display()))?;
        let mut csv = BufWriter::new(file);
        writeln!(csv, "{}", diagram::HEADER)?;
        let bar = if std::io::stderr().is_terminal() {
            let bar = ProgressBar::new(1000);
            bar.set_style(
                ProgressStyle::with_template(
                    "{spinner} [{elapsed_precise}] {bar:30} {percent:>3}% of max strain  ETA {eta}  {msg}",
                )
                .expect("static template"),
            );
            bar
        } else {
            ProgressBar::hidden()
        };
        let vtk_every = resolved.vtk_every_steps;
        Ok(RunObserver {
            csv,
            bar,
            cancel,
            vtk_every,
            vtk_dir: out.join("vtk"),
            vtk_frames: Vec::new(),
            next_vtk_step: 0,
            reference_positions: sample.positions.clone(),
            lines: (0..sample.pairs.len())
                .map(|p| [sample.pairs.first[p], sample.pairs.second[p]])
                .collect(),
            rows: 0,
            last_time_s: 0.0,
            io_error: None,
            out: out.to_path_buf(),
        })
    }

    fn snapshot(&mut self, name: String, time_s: f64, state: &State) {
        match write_state_vtu(
            &self.vtk_dir.join(&name),
            state,
            &self.reference_positions,
            &self.lines,
        ) {
            Ok(()) => {
                self.vtk_frames.push((time_s, format!("vtk/{name}")));
                if let Err(e) = write_pvd(&self.out.join("run.pvd"), &self.vtk_frames) {
                    self.io_error.get_or_insert(e);
                }
            }
            Err(e) => {
                self.io_error.get_or_insert(e);
            }
        }
    }

    fn finish(&mut self) -> Result<()> {
        self.bar.finish_and_clear();
        self.csv.flush()?;
        if let Some(e) = self.io_error.take() {
            return Err(anyhow::Error::new(e).context("writing run output"));
        }
        Ok(())
    }
}

impl Observer for RunObserver {
    fn row(&mut self, r: &DiagramRow) {
        let line = writeln!(self.csv, "{}", diagram::row(r));
        if let Err(e) = line {
            self.io_error.get_or_insert(e);
        }
        self.rows += 1;
    }

    fn progress(&mut self, p: &Progress, state: &State) -> Control {
        // flush so that a kill loses at most one progress interval of rows
        if let Err(e) = self.csv.flush() {
            self.io_error.get_or_insert(e);
        }
        let fraction = if p.max_strain > 0.0 {
            (p.strain / p.max_strain).clamp(0.0, 1.0)
        } else {
            0.0
        };
        self.bar.set_position((1000.0 * fraction) as u64);
        self.bar.set_message(format!(
            "ε {:.3} %  σ {:.0} MPa (peak {:.0})  broken {}",
            100.0 * p.strain,
            p.stress_pa / 1e6,
            p.peak_stress_pa / 1e6,
            p.broken_pairs
        ));
        self.last_time_s = p.time_s;
        if self.vtk_every > 0 && p.step >= self.next_vtk_step {
            self.snapshot(format!("frame_{:09}.vtu", p.step), p.time_s, state);
            self.next_vtk_step = p.step + self.vtk_every;
        }
        if self.cancel.load(Ordering::SeqCst) || self.io_error.is_some() {
            Control::Stop
        } else {
            Control::Continue
        }
    }

    fn finished(&mut self, state: &State) {
        if self.vtk_every > 0 {
            // the final state always gets a frame, after the periodic ones
            let time = self.last_time_s;
            self.snapshot("frame_final.vtu".into(), time, state);
        }
    }
}

fn print_summary(report: &RunReport, out: &Path) {
    let s = &report.summary;
    let status = if report.complete {
        "complete"
    } else {
        "INCOMPLETE"
    };
    println!(
        "run {status}: stopped by {} after {} steps ({:.1} s)",
        crate::job::stop_name(report.stop),
        s.steps,
        s.wall_s
    );
    println!(
        "  automata             {} ({} pairs, porosity {:.4})",
        s.n_automata, s.n_pairs, s.porosity
    );
    println!("  E_eff                {:.3} GPa", s.e_eff_pa / 1e9);
    if s.max_kinetic_ratio >= QUASI_STATIC_KINETIC_RATIO {
        println!(
            "  WARNING              the loading was not quasi-static in the fit window (kinetic/internal energy up to {:.2} > {QUASI_STATIC_KINETIC_RATIO}): E_eff and nu_eff may be off by more than 1 %; lower loading.velocity_m_s or use `mca modulus`",
            s.max_kinetic_ratio
        );
    }
    println!("  nu_eff               {:.4}", s.nu_eff);
    println!(
        "  strength             {:.1} MPa at strain {:.4} %",
        s.strength_pa / 1e6,
        100.0 * s.strain_at_peak
    );
    if !s.peak_passed && s.strength_pa.is_finite() {
        println!(
            "  WARNING              the run ended at {:.3} % strain without passing its peak: the strength is the stress where it stopped, a lower bound only; raise loading.max_strain",
            100.0 * s.final_strain
        );
    }
    println!("  broken pairs         {}", s.broken_pairs);
    println!(
        "  dt                   {:.3e} s ({} R/c_p); {:.3e} automaton-steps/s on {} thread(s)",
        s.dt_s, s.dt_factor, s.automaton_steps_per_s, s.threads
    );
    println!("  output               {}", out.display());
}
