//! # xtask: project automation (`cargo xtask <command>`)
//!
//! Paper reproductions and chores, as a plain binary crate behind the cargo alias in
//! `.cargo/config.toml`. It holds no physics: it drives `mca_cli`'s sweeps and `mca-fit`'s
//! fits, and writes figures and reports.

mod brittle_study;
mod common;
mod contact_check;
mod fig11;
mod fig6;
mod fig7;
mod fig8;
mod memory;
mod peer_bench;
mod plot;
mod porosity_figure;
mod replot;
mod rotation_study;
mod savings;
mod slurm_check;
mod solver_check;
mod static_start_check;
mod step_ab;
mod strength_size;
mod surface_study;
mod sweep_cost;
mod tail_study;
mod tradeoff;

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Result;
use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "cargo xtask", about = "mca project automation")]
struct Cli {
    #[command(subcommand)]
    command: Task,
}

#[derive(clap::Args)]
struct ReproArgs {
    /// Preset in configs/repro/<figure>-<preset>.toml: "quick" or "paper".
    #[arg(long, default_value = "quick")]
    preset: String,
    /// Output directory (default target/repro/<figure>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Runs executed at the same time (default: all cores).
    #[arg(long)]
    parallel: Option<usize>,
    /// Solver of the modulus-only sweep (Fig. 9, and Fig. 9's part of fig11 / reproduce-all):
    /// "static" (the default: quasi-static, no time steps) or "explicit" (the dynamic path).
    /// Strength figures always run explicit dynamics.
    #[arg(long)]
    solver: Option<String>,
}

#[derive(Subcommand)]
enum Task {
    /// Figs. 5–6: crack patterns (VTK + pictures) at the first break and after the peak.
    ReproduceFig6(ReproArgs),
    /// Fig. 7: deviation of single samples against base size; the representative size.
    ReproduceFig7(ReproArgs),
    /// Fig. 8: loading diagrams for porosity 0–50 %.
    ReproduceFig8(ReproArgs),
    /// Fig. 9: log(E/E0) against porosity with the paper's fits and the change point.
    ReproduceFig9(ReproArgs),
    /// Fig. 10: log(σ/σ0) against porosity with Eqs. 15, 16, 17 and the change point.
    ReproduceFig10(ReproArgs),
    /// Fig. 11: E/E0 and σ/σ0 on linear axes, our fits beside the paper's.
    ReproduceFig11(ReproArgs),
    /// Redraws the published figures (docs/reports/img/) from the data they plot
    /// (docs/reports/data/*.plot.json): seconds, no simulation.
    Replot {
        /// Directory of the data files.
        #[arg(long)]
        data: Option<PathBuf>,
        /// Directory the PNG and SVG files are written to.
        #[arg(long)]
        img: Option<PathBuf>,
    },
    /// Figs. 6–11 in turn, then docs/reports/results.md from their reports.
    ReproduceAll(ReproArgs),
    /// Speed against accuracy: each knob's error against a reference run and its cost
    /// (presets configs/repro/tradeoff-*.toml: "quick" also writes docs/reports/speed-accuracy.md).
    Tradeoff(ReproArgs),
    /// What modelling only what a scene requires saves, measured run against run
    /// (writes docs/reports/savings.md).
    Savings,
    /// The static path against the explicit path on the solid 10 µm brick and a C = 0.3,
    /// 30 µm sample: moduli and median wall times side by side (writes docs/reports/solver-check.md).
    SolverCheck {
        /// Repeats of each path (the report gives medians).
        #[arg(long, default_value_t = 3)]
        repeats: usize,
        /// Threads of each run.
        #[arg(long, default_value_t = 2)]
        threads: usize,
    },
    /// The free-surface rules on solid bricks against size, explicit and static, the bulk
    /// extrapolated from bases 10–20 and the end-layer study (writes docs/reports/surface-rules.md).
    SurfaceStudy {
        /// Bases (d) of the size table; docs/reports/surface-rules.md is written for the default only.
        #[arg(long, value_delimiter = ',')]
        bases: Option<Vec<f64>>,
        /// Threads of each run.
        #[arg(long, default_value_t = 2)]
        threads: usize,
    },
    /// What shapes the post-peak branch of porous loading diagrams: friction of broken pairs,
    /// their shear and moment, velocity, rotation law, size (writes docs/reports/brittle-diagrams.md).
    BrittleStudy {
        #[command(flatten)]
        repro: ReproArgs,
        /// Only these variants (comma-separated keys, e.g. base20mu0): their pictures are
        /// published, docs/reports/brittle-diagrams.md (which needs every variant) is not.
        #[arg(long, value_delimiter = ',')]
        variants: Option<Vec<String>>,
    },
    /// What sets the modulus at high porosity: size convergence, load-free fragments,
    /// pore-free loading layers, the strain window of E (writes docs/reports/high-porosity.md).
    TailStudy(ReproArgs),
    /// The strength against the brick size at C = 0.2 and 0.3 under the Fig. 10 protocol, each
    /// over the solid of its size (writes docs/reports/strength-size.md).
    StrengthSize(ReproArgs),
    /// Whether new contacts would matter after the peak: the automata pairs closer than one
    /// diameter that the fixed pair list does not hold (writes docs/reports/new-contacts.md).
    ContactCheck(ReproArgs),
    /// `mca sweep` on a real single-node Slurm cluster started here (Debian's slurmctld, slurmd,
    /// munge; root): a 3-task array plus aggregate job against the unsharded sweep.
    SlurmCheck,
    /// Peak resident memory of `mca run` against the number of automata, and its slope in bytes
    /// per automaton (writes docs/reports/memory.md for the default bases).
    Memory {
        /// Bases (d) of the solid bricks, height 1.5 × base.
        #[arg(long, value_delimiter = ',')]
        bases: Option<Vec<f64>>,
        /// Threads of each run.
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// Output directory (default target/repro/memory; another one is not published).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Runs `mca run` with these arguments in process and prints the peak resident set (used by
    /// `memory`, one fresh process per measured run).
    #[command(hide = true)]
    MemoryProbe(mca_cli::commands::run::RunArgs),
    /// Builds the sample of `mca sample` with these arguments in process and prints the peak
    /// resident set (used by `memory`).
    #[command(hide = true)]
    MemorySampleProbe(mca_cli::commands::sample::SampleArgs),
    /// mca's explicit step beside LAMMPS (Debian's `lammps`) on the same fcc brick, alternated in
    /// one window, with the ratios (writes docs/reports/peer-bench.md).
    PeerBench {
        /// Repetitions of the alternation (the report gives medians).
        #[arg(long, default_value_t = 2)]
        repeats: usize,
    },
    /// Two builds of `mca` timed against each other on the brick of `peer-bench`: on one thread
    /// side by side (one core each, swapped every repetition), on two alternated; prints the
    /// medians of the rate and of every stage, and the median per-repetition ratio.
    StepAb {
        /// The mca binary before the change (e.g. a copy of target/release/mca).
        #[arg(long)]
        baseline: std::path::PathBuf,
        /// The mca binary after it.
        #[arg(long, default_value = "target/release/mca")]
        candidate: std::path::PathBuf,
        /// Repetitions of each phase.
        #[arg(long, default_value_t = 10)]
        repeats: usize,
        /// Steps of each run.
        #[arg(long, default_value_t = 1000)]
        steps: u64,
    },
    /// The elastic start of fracture runs against the full explicit run from rest (and from
    /// rest with a longer ramp): strength, strain at peak, broken pairs at the peak, steps saved
    /// (writes docs/reports/static-start.md for the quick preset).
    StaticStartCheck {
        #[command(flatten)]
        repro: ReproArgs,
        /// The start strain as a fraction of the predicted first-break strain.
        #[arg(long, default_value_t = 0.9)]
        fraction: f64,
        /// Run nothing: report the runs already on disk (of any build).
        #[arg(long)]
        report_only: bool,
    },
    /// What a figure preset's sweep has cost so far and what the rest will cost, per size class,
    /// from the runs on disk: measured, and an extrapolation of the rest (writes
    /// its report into docs/reports/ for the default output directory, e.g.
    /// docs/reports/fig10-paper-cost.md).
    SweepCost {
        /// The figure whose preset is read (configs/repro/<figure>-<preset>.toml).
        #[arg(long, default_value = "fig10")]
        figure: String,
        #[arg(long, default_value = "paper")]
        preset: String,
        /// The sweep's directory (default target/repro/<figure>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Runs the sweep executes at a time (default: all cores, as the reproduce commands).
        #[arg(long)]
        parallel: Option<usize>,
    },
    /// The relative-rotation law (Eq. 14 against the harmonic mean) against porosity, static
    /// moduli beside the paper's Eq. 15 (writes docs/reports/rotation-law.md).
    RotationStudy {
        /// Brick base (d); height 1.5 × base. docs/reports/rotation-law.md is written for the defaults.
        #[arg(long, default_value_t = rotation_study::DEFAULT_BASE)]
        base: f64,
        /// Seeds of each porous point.
        #[arg(long, value_delimiter = ',')]
        seeds: Option<Vec<u64>>,
        /// Threads of each solve.
        #[arg(long, default_value_t = 2)]
        threads: usize,
    },
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Task::ReproduceFig9(a) => porosity(&porosity_figure::FIG9, a),
        Task::ReproduceFig10(a) => porosity(&porosity_figure::FIG10, a),
        Task::ReproduceFig6(a) => {
            let out = out_dir(&a, "fig6");
            fig6::run(&a.preset, &out)
        }
        Task::ReproduceFig7(a) => {
            let out = out_dir(&a, "fig7");
            fig7::run(&a.preset, &out, parallel(a.parallel))
        }
        Task::ReproduceFig8(a) => {
            let out = out_dir(&a, "fig8");
            fig8::run(&a.preset, &out, parallel(a.parallel))
        }
        Task::ReproduceFig11(a) => {
            let out = out_dir(&a, "fig11");
            fig11::run(&a.preset, &out, parallel(a.parallel), a.solver.as_deref())
        }
        Task::ReproduceAll(a) => reproduce_all(&a),
        Task::StaticStartCheck {
            repro: a,
            fraction,
            report_only,
        } => {
            let out = out_dir(&a, "static-start");
            static_start_check::run(&a.preset, fraction, &out, parallel(a.parallel), report_only)
        }
        Task::SweepCost {
            figure,
            preset,
            out,
            parallel: p,
        } => {
            let publish = out.is_none();
            let out =
                out.unwrap_or_else(|| common::workspace_root().join("target/repro").join(&figure));
            sweep_cost::run(&figure, &preset, &out, parallel(p), publish).map(drop)
        }
        Task::Replot { data, img } => {
            let docs = common::reports_dir();
            replot::run(
                &data.unwrap_or_else(|| docs.join("data")),
                &img.unwrap_or_else(|| docs.join("img")),
            )
        }
        Task::Savings => savings::run(&common::workspace_root().join("target/repro/savings")),
        Task::SolverCheck { repeats, threads } => solver_check::run(
            &common::workspace_root().join("target/repro/solver-check"),
            repeats,
            threads,
        ),
        Task::SurfaceStudy { bases, threads } => surface_study::run(
            &common::workspace_root().join("target/repro/surface-study"),
            bases.as_deref().unwrap_or(surface_study::DEFAULT_BASES),
            threads,
        ),
        Task::TailStudy(a) => {
            let out = out_dir(&a, "tail-study");
            tail_study::run(&a.preset, &out)
        }
        Task::ContactCheck(a) => {
            let out = out_dir(&a, "contact-check");
            contact_check::run(&a.preset, &out)
        }
        Task::StrengthSize(a) => {
            let out = out_dir(&a, "strength-size");
            strength_size::run(&a.preset, &out, parallel(a.parallel))
        }
        Task::BrittleStudy { repro: a, variants } => {
            let out = out_dir(&a, "brittle-study");
            brittle_study::run(&a.preset, variants.as_deref(), &out, parallel(a.parallel))
        }
        Task::RotationStudy {
            base,
            seeds,
            threads,
        } => rotation_study::run(
            &common::workspace_root().join("target/repro/rotation-study"),
            base,
            seeds.as_deref().unwrap_or(rotation_study::DEFAULT_SEEDS),
            threads,
        ),
        Task::PeerBench { repeats } => peer_bench::run(repeats),
        Task::StepAb {
            baseline,
            candidate,
            repeats,
            steps,
        } => step_ab::run(baseline, candidate, repeats, steps),
        Task::Memory {
            bases,
            threads,
            out,
        } => memory::run(
            bases.as_deref().unwrap_or(memory::DEFAULT_BASES),
            threads,
            &out.clone()
                .unwrap_or_else(|| common::workspace_root().join("target/repro/memory")),
            out.is_none(),
        ),
        Task::MemoryProbe(args) => memory::probe(args),
        Task::MemorySampleProbe(args) => memory::sample_probe(args),
        Task::SlurmCheck => slurm_check::run_check(),
        Task::Tradeoff(a) => {
            let out = out_dir(&a, "tradeoff");
            tradeoff::run(&a.preset, &out, parallel(a.parallel))
        }
    }
}

fn out_dir(a: &ReproArgs, figure: &str) -> PathBuf {
    a.out
        .clone()
        .unwrap_or_else(|| common::workspace_root().join("target/repro").join(figure))
}

/// Runs every figure into target/repro/<figure> and collects the reports, pictures and the
/// pictures' data into docs/reports/results.md, docs/reports/img/ and docs/reports/data/.
fn reproduce_all(a: &ReproArgs) -> Result<()> {
    let root = common::workspace_root();
    let repro = root.join("target/repro");
    let n = parallel(a.parallel);
    fig6::run(&a.preset, &repro.join("fig6"))?;
    fig7::run(&a.preset, &repro.join("fig7"), n)?;
    fig8::run(&a.preset, &repro.join("fig8"), n)?;
    fig11::run(&a.preset, &repro.join("fig11"), n, a.solver.as_deref())?; // runs fig9 and fig10 too
    let mut md = format!(
        "# Results\n\nGenerated by `cargo xtask reproduce-all --preset {}`; every number below comes from that command.\n",
        a.preset
    );
    md.push_str(RESULTS_PREFACE);
    for fig in ["fig6", "fig7", "fig8", "fig9", "fig10", "fig11"] {
        let dir = repro.join(fig);
        let mut report = std::fs::read_to_string(dir.join("report.md"))?;
        let rename = |name: &str| {
            if name.starts_with(fig) {
                name.to_string()
            } else {
                format!("{fig}_{name}")
            }
        };
        replot::publish(&dir, rename, &mut report)?;
        md.push('\n');
        md.push_str(&report.replace("\n# ", "\n## ").replacen("# ", "## ", 1));
    }
    std::fs::write(root.join("docs/reports/results.md"), md)?;
    eprintln!("wrote docs/reports/results.md");
    Ok(())
}

/// What the quick presets are for and where the paper-protocol results are. It holds no
/// measured numbers: those live in the generated reports it links, each with the command that
/// regenerates it.
const RESULTS_PREFACE: &str = "
The quick presets below use small bricks (6–14 µm) and few seeds so that each figure takes
minutes on two cores; small bricks are softer and weaker than the paper's 20–40 µm ones, so
their fits are not the paper's protocol. The paper's protocol and the studies behind the model
choices have their own generated reports:

- [fig9-paper.md](fig9-paper.md): Fig. 9 at the paper's sizes and seeds (static solver,
  minutes; `cargo xtask reproduce-fig9 --preset paper`), with the points beside the paper's
  Eq. 15, the local slope d ln E/dC and the change point.
- [fig7-paper.md](fig7-paper.md): Fig. 7 at the paper's sizes (bases 10–50 µm, 5 seeds,
  static solver; `cargo xtask reproduce-fig7 --preset paper`), the representative sizes under
  two readings of the paper's criterion and the size convergence of the mean at C = 0.1, 0.25,
  0.3, 0.5.
- [fig10-paper.md](fig10-paper.md): Fig. 10 at the paper's protocol (14 porosities × 5 seeds
  at 20–40 µm, explicit dynamics to fracture; `cargo xtask reproduce-fig10 --preset paper`),
  with the points beside the paper's Eq. 15, the local slope and the pore clusters;
  [fig10-subset.md](fig10-subset.md): the same scene for C = 0–30 % only (`--preset
  subset`).
- [fig8-paper.md](fig8-paper.md): Fig. 8 at the paper's sizes, one diagram per porosity
  0–50 %, with new contacts (`cargo xtask reproduce-fig8 --preset paper`).
- [rotation-law.md](rotation-law.md): the relative-rotation law of the paper's Eq. 14 against
  the MCA authors' public code's, static moduli against porosity (`cargo xtask
  rotation-study`).
- [brittle-diagrams.md](brittle-diagrams.md): what shapes the post-peak branch: broken-pair
  friction, their shear and moment, loading velocity, rotation law, size (`cargo xtask
  brittle-study`); [brittle-paper-size.md](brittle-paper-size.md): the same at the paper's
  40 µm for C = 0.4 and 0.5, where the paper reports a quasi-viscous regime (`cargo xtask
  brittle-study --preset paper`).
- [high-porosity.md](high-porosity.md): what sets the modulus at C ≥ 0.4 (`cargo xtask
  tail-study`).
- [strength-size.md](strength-size.md): the strength against the brick size at C = 0.2 and
  0.3 under the Fig. 10 protocol, each over the solid of its size (`cargo xtask
  strength-size`).
- [new-contacts.md](new-contacts.md): the contacts a neighbour search would add after the
  peak, which the fixed pair list leaves out (`cargo xtask contact-check`).
- [brittle-new-contacts.md](brittle-new-contacts.md): the post-peak branch at 20 and 40 µm,
  C = 0.4 and 0.5, without and with the neighbour search that forms those contacts
  (`engine.new_contacts`; `cargo xtask brittle-study --preset contacts`), and
  [brittle-new-contacts-low.md](brittle-new-contacts-low.md): the same below 40 %, at 20 and
  30 µm, C = 0.1 and 0.3 (`--preset contacts-low`), and
  [brittle-new-contacts-high.md](brittle-new-contacts-high.md): above 40 % at 40 µm from rest,
  two more seeds, μ_f = 0 and 0.3, to 8 % strain (`--preset contacts-high`), and
  [brittle-new-contacts-friction.md](brittle-new-contacts-friction.md) and
  [brittle-new-contacts-mid-friction.md](brittle-new-contacts-mid-friction.md): μ_f = 0.3 with
  new contacts below 40 % and μ_f = 0.1 on both sides of it, whether one friction gives both of
  the paper's regimes (`--preset contacts-friction`, `--preset contacts-mid-friction`).
- [static-start.md](static-start.md): the elastic start of fracture runs against runs from
  rest: strength, strain at the peak, steps saved (`cargo xtask static-start-check`).

The whole Fig. 10 protocol (`--preset paper`: 14 porosities × 5 seeds at 20–40 µm, explicit
dynamics at 2 m/s with the elastic start) takes hours on two cores; it resumes after an
interruption without redoing finished runs, and `cargo xtask sweep-cost` reports what it has
cost and what is left: [fig10-paper-cost.md](fig10-paper-cost.md), measured runs and an
extrapolation of the rest, marked as such (all measured once the sweep is complete).
";

fn porosity(spec: &porosity_figure::FigureSpec, a: ReproArgs) -> Result<()> {
    let out = a.out.unwrap_or_else(|| {
        common::workspace_root()
            .join("target/repro")
            .join(spec.figure)
    });
    porosity_figure::run(
        spec,
        &a.preset,
        &out,
        parallel(a.parallel),
        a.solver.as_deref(),
    )
    .map(|_| ())
}

fn parallel(requested: Option<usize>) -> usize {
    requested.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// The percolation side of a porosity sweep: per porosity, how many samples have pores
/// spanning the brick across (x or y) and the mean closed-pore fraction.
pub fn percolation_table(results: &[mca_cli::sweep::SweepResult]) -> String {
    let mut groups: std::collections::BTreeMap<u64, (usize, usize, f64)> = Default::default();
    for r in results
        .iter()
        .filter_map(mca_cli::sweep::SweepResult::complete)
    {
        let c = r.sample.porosity_target;
        let pc = &r.sample.pore_clusters;
        let spans = pc.spanning_x || pc.spanning_y;
        let e = groups.entry((c * 1e6).round() as u64).or_default();
        e.0 += 1;
        e.1 += spans as usize;
        e.2 += pc.closed_fraction;
    }
    let mut s = String::from(
        "\n## Pore clusters (mca-percolation)\n\nLoading layers are kept intact, so pores can only span across (x or y).\n\n| C | samples | with spanning pores | mean closed-pore fraction |\n| --- | --- | --- | --- |\n",
    );
    for (c, (n, spanning, closed)) in groups {
        let _ = writeln!(
            s,
            "| {:.3} | {n} | {spanning} | {:.3} |",
            c as f64 / 1e6,
            closed / n as f64
        );
    }
    s
}

#[cfg(test)]
mod tests {
    #[test]
    fn fig6_smoke_preset_writes_crack_states() {
        let out = std::env::temp_dir().join(format!("mca-xtask-fig6-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        super::fig6::run("smoke", &out).unwrap();
        for file in [
            "c00_first_crack.vtu",
            "c30_after_peak.vtu",
            "fig6_c30_cracks.png",
            "fig6.plot.json",
            "report.md",
        ] {
            assert!(out.join(file).exists(), "{file} missing");
        }
        std::fs::remove_dir_all(&out).unwrap();
    }

    #[test]
    fn every_preset_parses_and_resolves() {
        let dir = super::common::workspace_root().join("configs/repro");
        let mut seen = 0;
        for entry in std::fs::read_dir(dir).unwrap() {
            let name = entry.unwrap().file_name().to_string_lossy().into_owned();
            let Some(stem) = name.strip_suffix(".toml") else {
                continue;
            };
            let (figure, preset) = stem.split_once('-').unwrap();
            if figure == "fig7" || figure == "tradeoff" {
                continue; // their own preset formats, parsed by their tests
            }
            let (p, _) = super::common::Preset::load(figure, preset).unwrap();
            let base = p.base_scene().unwrap();
            for run in p.runs() {
                let mut scene = base.clone();
                scene.apply_sets(&run.sets).unwrap();
                mca_cli::scene::ResolvedRun::from_scene(&scene)
                    .unwrap_or_else(|e| panic!("{name} {}: {e:#}", run.id));
            }
            seen += 1;
        }
        assert!(seen >= 4);
    }

    #[test]
    fn tradeoff_smoke_preset_writes_table_plots_and_errors() {
        let out = std::env::temp_dir().join(format!("mca-xtask-tradeoff-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        super::tradeoff::run("smoke", &out, 2).unwrap();
        for file in [
            "data.csv",
            "table.md",
            "tradeoff_e.png",
            "tradeoff_strength.svg",
            "speed-accuracy.md",
        ] {
            assert!(out.join(file).exists(), "{file} missing");
        }
        let csv = std::fs::read_to_string(out.join("data.csv")).unwrap();
        // the reference compared with itself has no error column; a 4x faster loading rate
        // must differ from the reference at least a little (the run is dynamic)
        let fast: Vec<f64> = csv
            .lines()
            .filter(|l| l.contains("loading velocity"))
            .filter_map(|l| l.rsplit(',').nth(1)?.parse().ok())
            .collect();
        assert!(
            !fast.is_empty() && fast.iter().all(|e| *e > 0.0 && *e < 50.0),
            "{fast:?}"
        );
        std::fs::remove_dir_all(&out).unwrap();
    }

    /// The strength sweep's smoke preset runs to fracture and fits; `sweep-cost` then counts
    /// its finished runs as measured with nothing left, and a removed result as a run still to
    /// do, extrapolated from the finished ones of its size class.
    #[test]
    fn fig10_smoke_preset_and_its_cost() {
        let out = std::env::temp_dir().join(format!("mca-xtask-fig10-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        super::porosity_figure::run(&super::porosity_figure::FIG10, "smoke", &out, 2, None)
            .unwrap();
        for file in ["data.csv", "fits.json", "fig10.png", "report.md"] {
            let len = std::fs::metadata(out.join(file))
                .map(|m| m.len())
                .unwrap_or(0);
            assert!(len > 0, "{file} missing or empty");
        }
        let md = super::sweep_cost::run("fig10", "smoke", &out, 2, false).unwrap();
        assert!(md.contains("| 4 × 6 (C = 0.00–0.10) | 2 | 2 | 0 |"), "{md}");
        assert!(md.contains("| 5 × 7 (C = 0.00–0.30) | 2 | 2 | 0 |"), "{md}");
        assert!(
            md.contains("**0.00 h** (0.0 s) extrapolated"),
            "nothing left to run: {md}"
        );
        std::fs::remove_file(out.join("runs/c100_b4_s1.json")).unwrap();
        let md = super::sweep_cost::run("fig10", "smoke", &out, 2, false).unwrap();
        assert!(md.contains("| 4 × 6 (C = 0.00–0.10) | 2 | 1 | 0 |"), "{md}");
        assert!(
            !md.contains("(0.0 s) extrapolated") && md.contains(" s) extrapolated"),
            "one run left, extrapolated: {md}"
        );
        std::fs::remove_dir_all(&out).unwrap();
    }

    /// The elastic-start check's smoke preset runs its three ways per sample and reports them;
    /// `--report-only` reads the same runs back into the same table.
    #[test]
    fn static_start_check_smoke_preset_reports_every_sample() {
        let out = std::env::temp_dir().join(format!("mca-xtask-ssc-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        super::static_start_check::run("smoke", 0.9, &out, 2, false).unwrap();
        let report = std::fs::read_to_string(out.join("report.md")).unwrap();
        for row in ["| 6 | 0.00 | 1 |", "| 6 | 0.30 | 1 |"] {
            assert!(report.contains(row), "{row} missing: {report}");
        }
        assert!(!report.contains("left out"), "{report}");
        super::static_start_check::run("smoke", 0.9, &out, 2, true).unwrap();
        let again = std::fs::read_to_string(out.join("report.md")).unwrap();
        let table = |r: &str| {
            r.lines()
                .filter(|l| l.starts_with("| 6 |"))
                .map(str::to_string)
                .collect::<Vec<_>>()
        };
        assert_eq!(table(&again), table(&report));
        std::fs::remove_dir_all(&out).unwrap();
    }

    #[test]
    fn fig9_smoke_preset_writes_every_output() {
        let out = std::env::temp_dir().join(format!("mca-xtask-fig9-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        super::porosity_figure::run(&super::porosity_figure::FIG9, "smoke", &out, 2, None).unwrap();
        for file in ["data.csv", "fits.json", "fig9.png", "fig9.svg", "report.md"] {
            let len = std::fs::metadata(out.join(file))
                .map(|m| m.len())
                .unwrap_or(0);
            assert!(len > 0, "{file} missing or empty");
        }
        let fits: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("fits.json")).unwrap()).unwrap();
        let m = fits["fits"]["power_c_le_0.5"]["ours"]["params"]["m"]
            .as_f64()
            .unwrap();
        assert!(
            m > 0.5 && m < 6.0,
            "a porous MCA brick softens with porosity: m = {m}"
        );
        assert_eq!(
            fits["solver"], "static",
            "moduli only: the static path by default"
        );
        // the same samples through the dynamic path: both solve the same linear-elastic MCA
        // model, so the relative moduli agree to the explicit path's own loading-rate error
        // (0.5 m/s: within 1 % on these bricks; at 2 m/s the explicit E is 4 % low, measured)
        let explicit = out.join("explicit");
        let dynamic = super::porosity_figure::run(
            &super::porosity_figure::FIG9,
            "smoke",
            &explicit,
            2,
            Some("explicit"),
        )
        .unwrap();
        let static_points: Vec<serde_json::Value> = fits["points"].as_array().unwrap().clone();
        for (p, q) in dynamic.points.iter().zip(&static_points) {
            let s = q["mean"].as_f64().unwrap();
            assert!(
                (p.1 / s - 1.0).abs() < 0.03,
                "C = {}: explicit {} static {s}",
                p.0,
                p.1
            );
        }
        std::fs::remove_dir_all(&out).unwrap();
    }
}
