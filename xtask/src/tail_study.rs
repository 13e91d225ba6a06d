//! `cargo xtask tail-study [--preset quick|smoke]`: what sets the modulus at high porosity
//! (C ≥ 0.4), where the Fig. 9 paper preset lies above the paper's Eq. 15. Each candidate is
//! measured on its own: the size convergence of E/E_solid, the removal of load-free fragments,
//! the pore-free loading layers, and the strain window of E in runs to fracture. The quick
//! preset writes `docs/reports/high-porosity.md`; the smoke preset (seconds, `cargo test -p xtask`) only
//! `target/repro/tail-study/report.md`.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;
use mca_cli::job::Job;
use mca_cli::scene::Scene;

use crate::common;

/// The study's sizes and porosities.
struct Plan {
    porosities: Vec<f64>,
    bases: Vec<f64>,
    seeds: Vec<u64>,
    /// Base of the loading-layer comparison (static).
    layer_base: f64,
    /// Base of the explicit runs (fragments, strain window).
    explicit_base: f64,
}

fn plan(name: &str) -> Result<Plan> {
    match name {
        "quick" => Ok(Plan {
            porosities: vec![0.4, 0.5, 0.6],
            bases: vec![20.0, 30.0, 40.0, 50.0],
            seeds: vec![1, 2],
            layer_base: 40.0,
            explicit_base: 20.0,
        }),
        "smoke" => Ok(Plan {
            porosities: vec![0.4],
            bases: vec![6.0, 8.0],
            seeds: vec![1],
            layer_base: 6.0,
            explicit_base: 6.0,
        }),
        other => anyhow::bail!("--preset {other}: allowed values are \"quick\", \"smoke\""),
    }
}

fn prepare(base: f64, c: f64, seed: u64, extra: &[String]) -> Result<Job> {
    let root = common::workspace_root();
    let mut scene = Scene::load(Some(&root.join("configs/solid-10um.toml")))?;
    let mut sets = vec![
        format!("sample.base={base}"),
        format!("sample.height={}", 1.5 * base),
        format!("sample.porosity={c}"),
        format!("sample.seed={seed}"),
        "engine.threads=2".to_string(),
    ];
    sets.extend(extra.iter().cloned());
    scene.apply_sets(&sets)?;
    Job::prepare(scene)
}

/// E/E0 of the static solve, with the sample's fragment fraction.
fn static_e(base: f64, c: f64, seed: u64, extra: &[String]) -> Result<(f64, f64)> {
    let job = prepare(base, c, seed, extra)?;
    let s = job.solve_static()?;
    let report = &job.sample.report;
    let fragments = report.n_fragment_automata as f64 / report.n_sites as f64;
    Ok((
        s.e_eff_pa / job.resolved.material.young_modulus_pa,
        fragments,
    ))
}

/// An explicit run to fracture: (E/E0 of the summary's window, strain at first break, strain
/// at the peak, secant E/E0 at the peak, E/E0 fitted over 0–0.5 % strain).
fn explicit_e(base: f64, c: f64, seed: u64, extra: &[String]) -> Result<[f64; 5]> {
    let mut sets = vec![
        "loading.velocity_m_s=2".to_string(),
        "loading.max_strain=0.06".to_string(),
    ];
    sets.extend(extra.iter().cloned());
    let job = prepare(base, c, seed, &sets)?;
    let mut rec = mca_core::Recorder::default();
    let r = job.compression()?.run(&mut rec);
    anyhow::ensure!(r.complete, "explicit run incomplete: {:?}", r.error);
    let e0 = job.resolved.material.young_modulus_pa;
    let s = &r.summary;
    let window: Vec<&mca_core::DiagramRow> = rec
        .rows
        .iter()
        .filter(|row| row.strain > 0.0 && row.strain <= 0.005)
        .collect();
    let (sx, sy, sxx, sxy) = window.iter().fold((0.0, 0.0, 0.0, 0.0), |a, row| {
        (
            a.0 + row.strain,
            a.1 + row.stress_pa,
            a.2 + row.strain * row.strain,
            a.3 + row.strain * row.stress_pa,
        )
    });
    let n = window.len() as f64;
    let fixed = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    Ok([
        s.e_eff_pa / e0,
        s.strain_at_first_break,
        s.strain_at_peak,
        s.strength_pa / s.strain_at_peak / e0,
        fixed / e0,
    ])
}

pub fn run(preset_name: &str, out: &Path) -> Result<()> {
    let plan = plan(preset_name)?;
    std::fs::create_dir_all(out)?;
    let start = std::time::Instant::now();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let mut md = String::new();

    // 1. size convergence (static), each base divided by its solid brick
    let mut size_rows = Vec::new();
    for &b in &plan.bases {
        let (solid, _) = static_e(b, 0.0, 1, &[])?;
        for &c in &plan.porosities {
            let mut es = Vec::new();
            let mut frags = Vec::new();
            for &seed in &plan.seeds {
                let (e, f) = static_e(b, c, seed, &[])?;
                eprintln!("size: base {b} C {c} seed {seed}: E/E0 {e:.4}, fragments {f:.4}");
                es.push(e / solid);
                frags.push(f);
            }
            size_rows.push((c, b, mean(&es), mean(&frags)));
        }
    }
    // 2. pore-free loading layers on and off (static)
    let mut layer_rows = Vec::new();
    let (solid, _) = static_e(plan.layer_base, 0.0, 1, &[])?;
    for &c in &plan.porosities {
        let mut kept = Vec::new();
        let mut open = Vec::new();
        for &seed in &plan.seeds {
            kept.push(static_e(plan.layer_base, c, seed, &[])?.0 / solid);
            open.push(
                static_e(
                    plan.layer_base,
                    c,
                    seed,
                    &["sample.keep_loading_layers=false".into()],
                )?
                .0 / solid,
            );
        }
        layer_rows.push((c, mean(&kept), mean(&open)));
    }
    // 3. fragments kept or removed, and 4. the strain window of E (explicit, seed 1)
    let solid_explicit = explicit_e(plan.explicit_base, 0.0, 1, &[])?;
    let mut explicit_rows = Vec::new();
    for &c in &plan.porosities {
        let removed = explicit_e(plan.explicit_base, c, 1, &[])?;
        let kept = explicit_e(
            plan.explicit_base,
            c,
            1,
            &["sample.remove_fragments=false".into()],
        )?;
        eprintln!("explicit: C {c}: removed {removed:?}, kept {kept:?}");
        explicit_rows.push((c, removed, kept));
    }
    let wall = start.elapsed().as_secs_f64();

    writeln!(
        md,
        "# What sets the modulus at high porosity\n\n\
         Generated by `cargo xtask tail-study --preset {preset_name}` ({}; {wall:.0} s). ZrO2 fcc \
         bricks, height 1.5 × base, the default model (Eq. 14 rotation law, face-area surface \
         rule); moduli divided by the solid brick of the same size; seeds {:?}. The paper's \
         Eq. 15 (Cmax 0.7213, m 1.9026) is the reference.\n",
        common::provenance(),
        plan.seeds
    )?;
    writeln!(
        md,
        "What the paper says about its Cmax: \"C max means the maximal value of porosity of a \
         sample that have any strength for the given pore morphology. For example, the procedure \
         used for generating porosity in this work has a limit beyond which the remaining \
         automata would not interact with each other. They would hang in the air and not resist \
         to any load.\" It does not say whether such automata (fragments not connected to both \
         loading layers) were removed or counted as porosity; ours are removed and not counted \
         (the porosity is the fraction of sites removed as pores), which cannot change E: a \
         fragment carries no load (table 3).\n"
    )?;
    writeln!(
        md,
        "## 1. Size convergence (static solver)\n\n| C | base (d) | E/E_solid | paper Eq. 15 | vs paper | load-free fragments (fraction of sites) |\n| --- | --- | --- | --- | --- | --- |"
    )?;
    for &(c, b, e, f) in &size_rows {
        let p = common::paper_modulus_eq15(c);
        writeln!(
            md,
            "| {c:.2} | {b} | {e:.4} | {p:.4} | {:+.1} % | {f:.4} |",
            100.0 * (e / p - 1.0)
        )?;
    }
    writeln!(
        md,
        "\n## 2. Pore-free loading layers (static, base {})\n\nThe default keeps the two loading layers free of pores (the same number of pores then sits in the interior); `sample.keep_loading_layers = false` draws pores there too.\n\n| C | layers pore-free | pores in the layers | paper Eq. 15 |\n| --- | --- | --- | --- |",
        plan.layer_base
    )?;
    for &(c, kept, open) in &layer_rows {
        writeln!(
            md,
            "| {c:.2} | {kept:.4} | {open:.4} | {:.4} |",
            common::paper_modulus_eq15(c)
        )?;
    }
    writeln!(
        md,
        "\n## 3. and 4. Fragments and the strain window of E (explicit dynamics to fracture, base {}, seed 1, σc = 2 GPa, μ_f = 0 as in the shipped scenes, 2 m/s)\n\nE/E_solid from: the summary's window (before the first broken pair, the \"first linear part\"), a fixed window 0–0.5 % strain, and the secant at the peak; with load-free fragments removed (the default) or kept (`sample.remove_fragments = false`). The solid brick's E is taken the same way.\n\n| C | first break (%) | peak (%) | E, first linear part | E, 0–0.5 % | secant at peak | first linear part, fragments kept | paper Eq. 15 |\n| --- | --- | --- | --- | --- | --- | --- | --- |",
        plan.explicit_base
    )?;
    for (c, removed, kept) in &explicit_rows {
        writeln!(
            md,
            "| {c:.2} | {:.2} | {:.2} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} |",
            100.0 * removed[1],
            100.0 * removed[2],
            removed[0] / solid_explicit[0],
            removed[4] / solid_explicit[4],
            removed[3] / solid_explicit[3],
            kept[0] / solid_explicit[0],
            common::paper_modulus_eq15(*c)
        )?;
    }
    common::write_report(out, &md)?;
    if preset_name == "quick" {
        let path = common::workspace_root().join("docs/reports/high-porosity.md");
        std::fs::write(&path, &md)?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn smoke_preset_writes_its_report() {
        let out = std::env::temp_dir().join(format!("mca-xtask-tail-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        super::run("smoke", &out).unwrap();
        let md = std::fs::read_to_string(out.join("report.md")).unwrap();
        for needle in [
            "Size convergence",
            "Pore-free loading layers",
            "secant at peak",
        ] {
            assert!(md.contains(needle), "{needle} missing");
        }
        std::fs::remove_dir_all(&out).unwrap();
    }
}
