//! # xtask: project automation (`cargo xtask <command>`)
//!
//! Paper reproductions and chores, as a plain binary crate behind the cargo alias in
//! `.cargo/config.toml`. It holds no physics: it drives `mca_cli`'s sweeps and `mca-fit`'s
//! fits, and writes figures and reports.

mod common;
mod fig11;
mod fig6;
mod fig7;
mod fig8;
mod plot;
mod porosity_figure;
mod savings;
mod solver_check;
mod surface_study;
mod tradeoff;

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Result;
use clap::{Parser, Subcommand};
use serde_json::Value;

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
    /// Figs. 6–11 in turn, then docs/results.md from their reports.
    ReproduceAll(ReproArgs),
    /// Speed against accuracy: each knob's error against a reference run and its cost
    /// (presets configs/repro/tradeoff-*.toml: "quick" also writes docs/speed-accuracy.md).
    Tradeoff(ReproArgs),
    /// What modelling only what a scene requires saves, measured run against run
    /// (writes docs/savings.md).
    Savings,
    /// The static path against the explicit path on the solid 10 µm brick and a C = 0.3,
    /// 30 µm sample: moduli and median wall times side by side (writes docs/solver-check.md).
    SolverCheck {
        /// Repeats of each path (the report gives medians).
        #[arg(long, default_value_t = 3)]
        repeats: usize,
        /// Threads of each run.
        #[arg(long, default_value_t = 2)]
        threads: usize,
    },
    /// The free-surface rules on solid bricks against size, explicit and static, the bulk
    /// extrapolated from bases 10–20 and the end-layer study (writes docs/surface-rules.md).
    SurfaceStudy {
        /// Bases (d) of the size table; docs/surface-rules.md is written for the default only.
        #[arg(long, value_delimiter = ',')]
        bases: Option<Vec<f64>>,
        /// Threads of each run.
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

/// Runs every figure into target/repro/<figure> and collects the reports and pictures into
/// docs/results.md and docs/img/.
fn reproduce_all(a: &ReproArgs) -> Result<()> {
    let root = common::workspace_root();
    let repro = root.join("target/repro");
    let n = parallel(a.parallel);
    fig6::run(&a.preset, &repro.join("fig6"))?;
    fig7::run(&a.preset, &repro.join("fig7"), n)?;
    fig8::run(&a.preset, &repro.join("fig8"), n)?;
    fig11::run(&a.preset, &repro.join("fig11"), n, a.solver.as_deref())?; // runs fig9 and fig10 too
    let img = root.join("docs/img");
    std::fs::create_dir_all(&img)?;
    let mut md = format!(
        "# Results\n\nGenerated by `cargo xtask reproduce-all --preset {}`; every number below comes from that command.\n",
        a.preset
    );
    md.push_str(RESULTS_PREFACE);
    for fig in ["fig6", "fig7", "fig8", "fig9", "fig10", "fig11"] {
        let dir = repro.join(fig);
        let mut report = std::fs::read_to_string(dir.join("report.md"))?;
        for entry in std::fs::read_dir(&dir)? {
            let name = entry?.file_name().to_string_lossy().into_owned();
            if name.ends_with(".png") {
                let target = if name.starts_with(fig) {
                    name.clone()
                } else {
                    format!("{fig}_{name}")
                };
                std::fs::copy(dir.join(&name), img.join(&target))?;
                report = report.replace(&format!("]({name})"), &format!("](img/{target})"));
            }
        }
        md.push('\n');
        md.push_str(&report.replace("\n# ", "\n## ").replacen("# ", "## ", 1));
    }
    std::fs::write(root.join("docs/results.md"), md)?;
    eprintln!("wrote docs/results.md");
    Ok(())
}

/// What the quick presets are for, and what is known about their distance to the paper; the
/// figures measured by hand are given with the commands that reproduce them.
const RESULTS_PREFACE: &str = "
The quick presets use small bricks (6–14 µm) and few seeds so that each figure takes minutes on
two cores; the paper used 20–40 µm and five seeds (`--preset paper`, hours). Two measured effects
make the quick modulus fall faster with porosity than the paper's Eq. 15 (E/E0 at C = 0.2, seed 1,
from `mca modulus configs/solid-10um.toml --set sample.porosity=0.2 --set sample.base=B --set
sample.height=1.5B`, each divided by the solid brick of its size):

| brick | E/E0 at C = 0.2 |
| --- | --- |
| base 10, loading layers pore-free (the default) | 0.473 |
| base 10, `--set sample.keep_loading_layers=false` | 0.504 |
| base 20, loading layers pore-free | 0.502 |
| paper, Eq. 15 | 0.539 |

Pore-free loading layers raise the porosity of the interior (by 21/19 at height 15), and small
bricks are softer; both shrink as the brick grows. The relative-rotation stiffness, whose
coefficient the paper's Eq. 14 does not give, also matters: `engine.rotation_stiffness_factor`
0 / 1 / 3 gave Eq. 15 Cmax = 0.613 / 0.752 / 0.769 and m = 2.14 / 2.35 / 2.26 on the Fig. 9
quick preset (measured with the earlier plain end layers, `face-area-plain-ends`). With the
current rule, static solves of base-20 bricks (seeds 1–2, each divided by the solid brick with the
same factor; `mca modulus configs/solid-10um.toml --set sample.base=20 --set sample.height=30
--set sample.porosity=C --set sample.seed=S --set engine.rotation_stiffness_factor=F`) give
E/E0 at C = 0.1 / 0.2 / 0.3 / 0.5 of 0.718 / 0.488 / 0.304 / 0.075 (F = 0.5), 0.727 / 0.502 /
0.321 / 0.086 (F = 1, the default), 0.736 / 0.516 / 0.337 / 0.097 (F = 2) and 0.743 / 0.528 /
0.350 / 0.108 (F = 4), against the paper's Eq. 15 0.753 / 0.539 / 0.359 / 0.106: a rotation
stiffness about four times the reference code's comes within 2.5 % of the paper's curve. The
surface rule at pore walls does not: plain, divisor, face-area-plain-ends and face-area give
E/E0 = 0.502–0.506 at C = 0.2 on the same bricks. With F = 0 the static solve of a porous
base-20 brick stalls (relative residual 3e-3: automata held by a single bond have a free
rotation) and is reported as stalled after 2000 iterations without progress; the explicit path
runs it.

Paper preset, Fig. 9 (moduli, static solver), run to the end: `cargo xtask reproduce-fig9
--preset paper` (68 runs at bases 20/30/40, up to 138 083 automata, 5 seeds) took 216 s on two
cores and gives Eq. 15 Cmax = 0.813 ± 0.007 (paper 0.7213, ratio 1.127) and m = 2.402 ± 0.032
(1.9026, ratio 1.263), the exponential m = 3.33 ± 0.04 (3.0872, 1.079) and Eq. 16 EP / Cmax / m
= 0.939 / 0.747 / 2.03 (0.9472 / 0.6761 / 1.6292); E/E0 = 0.506 at C = 0.2 against the paper's
Eq. 15 value 0.539, and 0.100 at C = 0.5 against 0.106. The end layers as loaded faces and the
mean-stress gain floor at pore walls (the surface rule since the end-layer study of
docs/model.md) moved these by less than 1 % (before: Cmax 0.811, m 2.388): the porous moduli are
divided by the solid brick of the same size, whose end effect cancels. The same sweep with the explicit
elastic loading was estimated at 4–5 h (an elastic base-20 brick, 0.4 % strain: 90 s on one
loaded core; work grows as base⁴); the static and explicit moduli agree within 0.3 %
(docs/solver-check.md). At this size the pore-free loading layers are not the reason for the
gap: `--preset paper-open` (pores in the loading layers too, 228 s, with the earlier plain end
layers) gave Cmax = 0.825 ± 0.006, m = 2.387 ± 0.024 and E/E0 = 0.514 at C = 0.2. The remaining candidate is the
relative-rotation stiffness, whose coefficient the paper does not give (above; the surface rule
at pore walls was measured not to matter). Paper preset, Fig. 10 (strength,
explicit dynamics to fracture): estimated 35–45 h on two cores, not run to the end; it resumes
after an interruption without redoing finished runs.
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
pub fn percolation_table(results: &[Value]) -> String {
    let mut groups: std::collections::BTreeMap<u64, (usize, usize, f64)> = Default::default();
    for r in results.iter().filter(|r| r["complete"] == true) {
        let Some(c) = r["sample"]["porosity_target"].as_f64() else {
            continue;
        };
        let pc = &r["sample"]["pore_clusters"];
        let spans = pc["spanning_x"] == true || pc["spanning_y"] == true;
        let e = groups.entry((c * 1e6).round() as u64).or_default();
        e.0 += 1;
        e.1 += spans as usize;
        e.2 += pc["closed_fraction"].as_f64().unwrap_or(0.0);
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
            "c30_cracks.png",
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
