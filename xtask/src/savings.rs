//! `cargo xtask savings`: what "model only what a scene requires" saves, measured. Each row runs
//! one sample twice, with and without the saving, one thread, in one process:
//! - an elastic-only scene skips the fracture stage (strength `inf`) against a strength so high
//!   that nothing breaks but every pair is still checked (1e30 Pa): same answer, less work;
//! - a strength run stops 1 % strain past its peak or once the stress has dropped below half the
//!   peak (`loading.stop_strain_past_peak = 0.01`, `loading.stop_drop_fraction = 0.5`, the
//!   defaults) against running on to the maximum strain;
//! - solid fragments not connected to both loading layers are removed before the run
//!   (`sample.remove_fragments`, the default) against simulating them;
//! - the modulus from the static solver against the explicit elastic loading.
//!
//! Writes `target/repro/savings/report.md` and `docs/reports/savings.md`.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use mca_cli::job::{Job, RunSummary};
use mca_cli::scene::Scene;

use crate::common;

const BASE: &str = r#"
[sample]
packing = "fcc"
diameter_m = 1e-6
base = 10
height = 15
seed = 1
[material]
young_modulus_pa = 80e9
poisson_ratio = 0.3
density_kg_m3 = 6000
strength_pa = 2e9
[engine]
threads = 1
friction = 0.3
"#;

struct Saving {
    name: &'static str,
    with: &'static [&'static str],
    without: &'static [&'static str],
    /// The summary field that must agree between the two runs.
    same: Same,
}

const SAVINGS: &[Saving] = &[
    Saving {
        name: "elastic-only scene skips the fracture stage (C = 0.3, to 0.4 % strain)",
        with: &[
            "sample.porosity=0.3",
            "material.strength_pa=inf",
            "loading.max_strain=0.004",
        ],
        without: &[
            "sample.porosity=0.3",
            "material.strength_pa=1e30",
            "loading.max_strain=0.004",
        ],
        same: Same::Modulus,
    },
    Saving {
        name: "strength run stops 1 % strain past the peak (C = 0.1) instead of at 6 % strain",
        with: &["sample.porosity=0.1", "loading.max_strain=0.06"],
        without: &[
            "sample.porosity=0.1",
            "loading.max_strain=0.06",
            "loading.stop_drop_fraction=0",
            "loading.stop_strain_past_peak=inf",
        ],
        same: Same::Strength,
    },
    Saving {
        name: "fragments not connected to both loading layers removed (C = 0.5, to 0.4 %)",
        with: &[
            "sample.porosity=0.5",
            "material.strength_pa=inf",
            "loading.max_strain=0.004",
        ],
        without: &[
            "sample.porosity=0.5",
            "material.strength_pa=inf",
            "loading.max_strain=0.004",
            "sample.remove_fragments=false",
        ],
        same: Same::Modulus,
    },
    Saving {
        name: "modulus by the static solver instead of the explicit elastic loading (C = 0.3)",
        with: &[
            "sample.porosity=0.3",
            "material.strength_pa=inf",
            "run.solver=static",
        ],
        without: &[
            "sample.porosity=0.3",
            "material.strength_pa=inf",
            "loading.max_strain=0.004",
        ],
        same: Same::Modulus,
    },
];

/// The answer a saving must leave unchanged.
#[derive(Clone, Copy)]
enum Same {
    Modulus,
    Strength,
}

impl Same {
    fn name(self) -> &'static str {
        match self {
            Same::Modulus => "e_eff_pa",
            Same::Strength => "strength_pa",
        }
    }

    fn of(self, r: &RunSummary) -> f64 {
        match self {
            Same::Modulus => r.e_eff_pa,
            Same::Strength => r.strength_pa,
        }
    }
}

fn run_one(sets: &[&str]) -> Result<RunSummary> {
    let mut scene = Scene::parse(BASE, "savings".into())?;
    scene.apply_sets(&sets.iter().map(|s| s.to_string()).collect::<Vec<_>>())?;
    let summary = Job::prepare(scene)?.run(&mut mca_core::NoObserver)?;
    anyhow::ensure!(summary.error.is_none(), "run failed: {:?}", summary.error);
    Ok(summary)
}

pub fn run(out: &Path) -> Result<()> {
    std::fs::create_dir_all(out)?;
    let mut md = String::from("# Model only what a scene requires: the savings, measured\n\n");
    writeln!(
        md,
        "`cargo xtask savings`; {}. Base 10 d × 15 d fcc bricks (seed 1), one thread, each pair of runs back to back in one process.\n\n| saving | automata with / without | steps with / without | fracture stage s with / without | wall s with / without | saved | same answer? |\n| --- | --- | --- | --- | --- | --- | --- |",
        common::provenance()
    )?;
    for s in SAVINGS {
        eprintln!("{}", s.name);
        let with = run_one(s.with).with_context(|| s.name)?;
        let without = run_one(s.without).with_context(|| s.name)?;
        let (tw, two) = (with.wall_s, without.wall_s);
        let (a, b) = (s.same.of(&with), s.same.of(&without));
        let fracture_s = |r: &RunSummary| {
            r.explicit()
                .and_then(|e| e.stage_seconds.get("fracture").copied())
                .unwrap_or(0.0)
        };
        writeln!(
            md,
            "| {} | {} / {} | {} / {} | {:.3} / {:.3} | {tw:.2} / {two:.2} | {:.0} % ({:.1}×) | {} {:.4e} / {:.4e} ({:+.2} %) |",
            s.name,
            with.n_automata,
            without.n_automata,
            with.steps,
            without.steps,
            fracture_s(&with),
            fracture_s(&without),
            100.0 * (1.0 - tw / two),
            two / tw,
            s.same.name(),
            a,
            b,
            100.0 * (a / b - 1.0)
        )?;
    }
    md.push_str("\nOutputs are computed only when asked for: VTK snapshots only with `--vtk` / `output.vtk_every_steps`, the static path writes no diagram, and sweeps keep the diagram of each run but no snapshots.\n");
    std::fs::write(out.join("report.md"), &md)?;
    std::fs::write(
        common::workspace_root().join("docs/reports/savings.md"),
        &md,
    )?;
    print!("{md}");
    Ok(())
}
