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
use mca_core::compression::CompressionRun;
use mca_core::{Control, DiagramRow, Observer, Progress, RunReport, State, StopReason};
use mca_lattice::Sample;
use serde_json::{Value, json};

use crate::commands::sample::{build_sample, sample_json};
use crate::error::input_error;
use crate::output::atomic::write_atomic;
use crate::output::diagram;
use crate::output::vtk::{VtkSnapshot, write_pvd, write_vtu};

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
    let resolved = ResolvedRun::from_scene(&scene)?;
    let sample = build_sample(&resolved.sample)?;
    if resolved.solver == Solver::Static {
        if resolved.vtk_every_steps > 0 {
            return Err(input_error(
                "output.vtk_every_steps / --vtk: the static solver has no time steps to snapshot; use run.solver = \"explicit\"",
            ));
        }
        return execute_static(&args, &scene, &resolved, &sample);
    }
    let run = CompressionRun::new(
        &sample,
        &resolved.material,
        &resolved.engine,
        &resolved.loading,
    )
    .map_err(|e| input_error(e.to_string()))?;

    // validated: from here on, files are written
    let out = prepare_out(&args.out, &scene)?;

    let cancel = Arc::new(AtomicBool::new(false));
    {
        let cancel = cancel.clone();
        // a second handler cannot be installed in the same process (tests call execute once)
        let _ = ctrlc::set_handler(move || cancel.store(true, Ordering::SeqCst));
    }
    let mut observer = RunObserver::new(&out, &sample, &resolved, cancel)?;
    let report = run.run(&mut observer);
    observer.finish()?;

    let summary = summary_json(
        &report,
        &sample,
        &scene,
        &resolved,
        observer.rows,
        observer.vtk_frames.len(),
    );
    let text = serde_json::to_string_pretty(&summary)?;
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
fn execute_static(
    args: &RunArgs,
    scene: &Scene,
    resolved: &ResolvedRun,
    sample: &Sample,
) -> Result<()> {
    resolved
        .material
        .validate()
        .and_then(|()| resolved.engine.validate())
        .map_err(|e| input_error(e.to_string()))?;
    let out = prepare_out(&args.out, scene)?;
    let report = mca_core::solve_modulus(
        sample,
        &resolved.material,
        &resolved.engine,
        &resolved.static_params,
    );
    let summary = match &report {
        Ok(r) => static_summary_json(r, sample, scene, resolved),
        Err(e) => json!({
            "complete": false,
            "solver": "static",
            "error": e.to_string(),
            "sample": sample_json(sample),
            "scene_source": scene.source,
            "scene": serde_json::to_value(&scene.table).unwrap_or(Value::Null),
        }),
    };
    let text = serde_json::to_string_pretty(&summary)?;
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
            report.e_eff_pa / resolved.material.young_modulus_pa
        );
        println!("  nu_eff               {:.4}", report.nu_eff);
        println!("  output               {}", out.display());
    }
    Ok(())
}

/// The summary of a static solve: the modulus fields of the explicit summary (strength and
/// step fields are null: not computed), the solver's own figures, the sample and the scene.
pub fn static_summary_json(
    r: &mca_core::StaticReport,
    sample: &Sample,
    scene: &Scene,
    resolved: &ResolvedRun,
) -> Value {
    json!({
        "complete": r.converged,
        "solver": "static",
        "stop_reason": "converged",
        "error": Value::Null,
        "e_eff_pa": finite_or_null(r.e_eff_pa),
        "nu_eff": finite_or_null(r.nu_eff),
        "e_eff_rel": finite_or_null(r.e_eff_pa / resolved.material.young_modulus_pa),
        "strength_pa": Value::Null,
        "strain_at_peak": Value::Null,
        "peak_passed": Value::Null,
        "applied_strain": resolved.static_params.strain,
        "static_method": r.method,
        "iterations": r.iterations,
        "relative_residual": r.relative_residual,
        "tolerance": resolved.static_params.tolerance,
        "porosity": r.porosity,
        "n_automata": r.n_automata,
        "n_pairs": r.n_pairs,
        "n_dof": r.n_dof,
        "steps": 0,
        "stress_area_m2": r.stress_area_m2,
        "loaded_length_m": r.loaded_length_m,
        "wall_s": r.wall_s,
        "threads": r.threads,
        "seed": r.seed,
        "surface_rule": r.surface_rule,
        "rotation_law": r.rotation_law,
        "sample": sample_json(sample),
        "scene_source": scene.source,
        "scene": serde_json::to_value(&scene.table).unwrap_or(Value::Null),
        "mca_version": env!("CARGO_PKG_VERSION"),
    })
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

/// Writes the state as one `.vtu`: automata as points with displacement (from `reference`),
/// velocity, mean and Mises stress and their broken-pair count; pairs as lines with their state.
pub fn write_state_vtu(
    path: &Path,
    state: &State,
    reference: &[[f64; 3]],
    lines: &[[u32; 2]],
) -> std::io::Result<()> {
    let n = state.n_automata();
    let pos = &state.automata.position;
    let displacement: Vec<[f64; 3]> = (0..n)
        .map(|a| [0, 1, 2].map(|k| pos[a][k] - reference[a][k]))
        .collect();
    let mises: Vec<f64> = state.automata.stress.iter().map(mises_stress).collect();
    let mut broken = vec![0.0; n];
    let line_state: Vec<i32> = state
        .pairs
        .state
        .iter()
        .enumerate()
        .map(|(p, s)| {
            if *s == mca_core::PairState::Bonded {
                1
            } else {
                broken[state.pairs.first[p] as usize] += 1.0;
                broken[state.pairs.second[p] as usize] += 1.0;
                0
            }
        })
        .collect();
    let snap = VtkSnapshot {
        points: pos,
        point_scalars: vec![
            ("mean_stress_pa", &state.automata.mean_stress),
            ("mises_stress_pa", &mises),
            ("broken_pairs", &broken),
        ],
        point_vectors: vec![
            ("displacement_m", &displacement),
            ("velocity_m_s", &state.automata.velocity),
        ],
        lines,
        line_state: &line_state,
    };
    write_vtu(path, &snap)
}

/// Huber–Mises–Hencky equivalent stress of `[xx, yy, zz, yz, xz, xy]`.
pub fn mises_stress(s: &[f64; 6]) -> f64 {
    let [xx, yy, zz, yz, xz, xy] = *s;
    (0.5 * ((xx - yy).powi(2) + (yy - zz).powi(2) + (zz - xx).powi(2))
        + 3.0 * (yz * yz + xz * xz + xy * xy))
        .sqrt()
}

pub fn stop_name(stop: StopReason) -> &'static str {
    match stop {
        StopReason::MaxStrain => "max_strain",
        StopReason::StressDrop => "stress_drop",
        StopReason::PastPeak => "past_peak",
        StopReason::MaxSteps => "max_steps",
        StopReason::Cancelled => "cancelled",
        StopReason::NonFinite => "non_finite",
    }
}

/// Above this ratio of kinetic to internal energy in the fit window, the loading was not
/// quasi-static and E_eff is off the static equilibrium by more than 1 % (measured:
/// docs/stability-extremes.md, C = 0.6 at 0.5 m/s reached 1.5–1.9 and 24 %; healthy runs ≤ 0.04).
pub const QUASI_STATIC_KINETIC_RATIO: f64 = 0.05;

fn finite_or_null(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}

/// The summary of a finished (or stopped) run as one JSON object: the fields of
/// `mca_core::Summary`, completeness, the sample report and the full resolved scene.
pub fn summary_json(
    report: &RunReport,
    sample: &Sample,
    scene: &Scene,
    resolved: &ResolvedRun,
    diagram_rows: usize,
    vtk_frames: usize,
) -> Value {
    let s = &report.summary;
    let scene_json = serde_json::to_value(&scene.table).unwrap_or(Value::Null);
    json!({
        "complete": report.complete,
        "solver": "explicit",
        "stop_reason": stop_name(report.stop),
        "error": report.error.as_ref().map(|e| e.to_string()),
        "e_eff_pa": finite_or_null(s.e_eff_pa),
        "nu_eff": finite_or_null(s.nu_eff),
        "e_eff_rel": finite_or_null(s.e_eff_pa / resolved.material.young_modulus_pa),
        "fit_strain_window": s.fit_strain_window,
        "fit_rows": s.fit_rows,
        "max_kinetic_ratio": finite_or_null(s.max_kinetic_ratio),
        "quasi_static": s.max_kinetic_ratio.is_nan() || s.max_kinetic_ratio < QUASI_STATIC_KINETIC_RATIO,
        "strength_pa": finite_or_null(s.strength_pa),
        "strain_at_peak": finite_or_null(s.strain_at_peak),
        "peak_passed": s.peak_passed,
        "strain_at_first_break": finite_or_null(s.strain_at_first_break),
        "final_strain": finite_or_null(s.final_strain),
        "broken_pairs": s.broken_pairs,
        "porosity": s.porosity,
        "n_automata": s.n_automata,
        "n_pairs": s.n_pairs,
        "steps": s.steps,
        "dt_s": s.dt_s,
        "dt_factor": s.dt_factor,
        "velocity_m_s": s.velocity_m_s,
        "ramp_time_s": s.ramp_time_s,
        "stress_area_m2": s.stress_area_m2,
        "loaded_length_m": s.loaded_length_m,
        "wall_s": s.wall_s,
        "automaton_steps_per_s": s.automaton_steps_per_s,
        "threads": s.threads,
        "seed": s.seed,
        "surface_rule": s.surface_rule,
        "rotation_law": s.rotation_law,
        // JSON has no infinity: an uncapped friction is written as the scene writes it
        "friction": if resolved.engine.friction.is_finite() {
            json!(resolved.engine.friction)
        } else {
            json!("inf")
        },
        "predictor": s.predictor,
        "memory_bytes_per_automaton": s.memory_bytes_per_automaton,
        "diagram_rows": diagram_rows,
        "vtk_frames": vtk_frames,
        "stage_seconds": stage_json(report),
        "sample": sample_json(sample),
        "scene_source": scene.source,
        "scene": scene_json,
        "mca_version": env!("CARGO_PKG_VERSION"),
    })
}

fn stage_json(report: &RunReport) -> Value {
    serde_json::to_value(
        report
            .timers
            .breakdown()
            .iter()
            .map(|(n, t)| (n.to_string(), *t))
            .collect::<std::collections::BTreeMap<_, _>>(),
    )
    .unwrap_or(Value::Null)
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
        stop_name(report.stop),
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
