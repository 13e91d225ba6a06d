//! `cargo xtask solver-check [--repeats N] [--threads T]`: the quasi-static path against the
//! explicit path, side by side in one process, on the solid 10 µm brick and a C = 0.3, 30 µm
//! sample: E_eff, ν_eff, and the median wall time of N repeats of each.
//! Writes `target/repro/solver-check/report.md` and `docs/reports/solver-check.md`.
//!
//! The explicit run is the cheapest explicit modulus run a user would do (elastic only, loaded to
//! 0.4 % strain, as the Fig. 9 presets do); a run to fracture costs several times more.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use mca_cli::job::Job;
use mca_cli::scene::Scene;

use crate::common;

struct Case {
    name: &'static str,
    scene: &'static str,
    sets: &'static [&'static str],
}

const CASES: &[Case] = &[
    Case {
        name: "solid, 10 µm (base 10 d, height 15 d)",
        scene: "configs/solid-10um.toml",
        sets: &[],
    },
    Case {
        name: "C = 0.3, 30 µm (base 30 d, height 45 d, seed 1)",
        scene: "configs/porous-30um.toml",
        sets: &["sample.porosity=0.3"],
    },
];

/// Elastic only: what the explicit modulus needs.
const ELASTIC: &[&str] = &[
    "material.strength_pa=inf",
    "fracture.criterion=none",
    "loading.max_strain=0.004",
];

pub fn run(out: &Path, repeats: usize, threads: usize) -> Result<()> {
    std::fs::create_dir_all(out)?;
    let root = common::workspace_root();
    let mut md = String::from("# Static against explicit: the modulus side by side\n\n");
    writeln!(
        md,
        "`cargo xtask solver-check --repeats {repeats} --threads {threads}`; {}. Each path runs {repeats} times in turn in one process, {threads} thread(s) each; wall times are medians. The explicit run is elastic only, loaded at 0.5 m/s to 0.4 % strain (the cheapest explicit modulus run, as the Fig. 9 presets do); the static run is the default CG solve (`mca modulus`).\n",
        common::provenance()
    )?;
    writeln!(
        md,
        "| sample | automata | E explicit / E0 | E static / E0 | ΔE % | ν explicit | ν static | explicit s (steps) | static s (CG iterations) | speed-up |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    )?;
    for case in CASES {
        let mut scene = Scene::load(Some(&root.join(case.scene)))?;
        let mut sets: Vec<String> = case.sets.iter().map(|s| s.to_string()).collect();
        sets.extend(ELASTIC.iter().map(|s| s.to_string()));
        sets.push(format!("engine.threads={threads}"));
        scene.apply_sets(&sets)?;
        let job = Job::prepare(scene)?;
        let e0 = job.resolved.material.young_modulus_pa;
        let (mut t_explicit, mut t_static) = (Vec::new(), Vec::new());
        let (mut explicit, mut stat) = (None, None);
        for k in 0..repeats {
            eprintln!("{}: repeat {}/{repeats}", case.name, k + 1);
            let report = job
                .compression()
                .with_context(|| format!("explicit run of {}", case.name))?
                .run(&mut mca_core::NoObserver);
            anyhow::ensure!(report.complete, "explicit run of {} incomplete", case.name);
            t_explicit.push(report.summary.wall_s);
            explicit = Some(report.summary);
            let s = job
                .solve_static()
                .with_context(|| format!("static solve of {}", case.name))?;
            t_static.push(s.wall_s);
            stat = Some(s);
        }
        let (Some(e), Some(s)) = (explicit, stat) else {
            anyhow::bail!("--repeats must be at least 1");
        };
        let (te, ts) = (
            common::median(&mut t_explicit),
            common::median(&mut t_static),
        );
        writeln!(
            md,
            "| {} | {} | {:.4} | {:.4} | {:+.2} | {:.4} | {:.4} | {te:.2} ({}) | {ts:.3} ({}) | {:.0}× |",
            case.name,
            s.n_automata,
            e.e_eff_pa / e0,
            s.e_eff_pa / e0,
            100.0 * (s.e_eff_pa / e.e_eff_pa - 1.0),
            e.nu_eff,
            s.nu_eff,
            e.steps,
            s.iterations,
            te / ts
        )?;
    }
    md.push_str(
        "\nThe target is |ΔE| ≤ 1 % on both samples and a speed-up of at least 20× on the 30 µm one.\n",
    );
    std::fs::write(out.join("report.md"), &md)?;
    std::fs::write(root.join("docs/reports/solver-check.md"), &md)?;
    print!("{md}");
    eprintln!(
        "wrote {} and docs/reports/solver-check.md",
        out.join("report.md").display()
    );
    Ok(())
}
