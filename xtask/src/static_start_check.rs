//! `cargo xtask static-start-check [--preset quick|smoke] [--fraction F]`: the elastic start of
//! fracture runs (`loading.static_start_fraction`, docs/model.md "Elastic start") against the
//! full explicit run from rest, sample by sample: strength, strain at the peak, broken pairs at
//! the peak, and the steps it saves.
//!
//! Each sample runs three ways: from rest (the reference), from rest with the velocity ramp
//! 1.5 times longer (a change that leaves the physics alone, so its difference from the
//! reference is the explicit run's own sensitivity to how the loading starts), and with the
//! elastic start. The scene is the Fig. 10 quick preset's (ZrO2, σc = 2 GPa, friction 0).
//! The quick preset writes `docs/reports/static-start.md`; the smoke preset (seconds, run by
//! `cargo test -p xtask`) only `target/repro/static-start/report.md`.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use mca_cli::job::{Job, RunSummary};
use mca_cli::sweep::{RunSpec, SweepResult, read_result, result_path};

use crate::common::{self, Preset};

struct Plan {
    /// (base, height) in d.
    sizes: Vec<(f64, f64)>,
    porosities: Vec<f64>,
    seeds: Vec<u64>,
}

fn plan(name: &str) -> Result<Plan> {
    match name {
        "quick" => Ok(Plan {
            sizes: vec![(10.0, 15.0), (20.0, 30.0)],
            porosities: vec![0.0, 0.1, 0.3, 0.5],
            seeds: vec![1, 2, 3],
        }),
        "smoke" => Ok(Plan {
            sizes: vec![(6.0, 9.0)],
            porosities: vec![0.0, 0.3],
            seeds: vec![1],
        }),
        other => anyhow::bail!("--preset {other}: allowed values are \"quick\", \"smoke\""),
    }
}

/// The three ways each sample runs.
const VARIANTS: [&str; 3] = ["rest", "ramp", "start"];

/// What the comparison reads from one run.
#[derive(Debug, Clone, Copy)]
struct Outcome {
    strength: f64,
    strain_at_peak: f64,
    broken_at_peak: usize,
    first_break: f64,
    predicted_first_break: f64,
    start_strain: f64,
    steps: u64,
    skipped_steps: u64,
    wall_s: f64,
    peak_passed: bool,
}

fn outcome(out: &Path, id: &str, s: &RunSummary) -> Result<Outcome> {
    let e = s
        .explicit
        .as_ref()
        .with_context(|| format!("run {id} has no explicit figures"))?;
    let csv = out.join("runs").join(format!("{id}.csv"));
    let text =
        std::fs::read_to_string(&csv).with_context(|| format!("reading {}", csv.display()))?;
    // the broken pairs at the row of the peak stress
    let mut best = (f64::NEG_INFINITY, 0usize);
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        if let (Some(stress), Some(broken)) = (
            f.get(3).and_then(|v| v.parse::<f64>().ok()),
            f.get(7).and_then(|v| v.parse::<usize>().ok()),
        ) && stress > best.0
        {
            best = (stress, broken);
        }
    }
    let es = e.elastic_start.as_ref();
    Ok(Outcome {
        strength: s.max_stress_pa,
        strain_at_peak: s.strain_at_peak,
        broken_at_peak: best.1,
        first_break: e.strain_at_first_break,
        predicted_first_break: es.map_or(f64::NAN, |x| x.predicted_first_break_strain),
        start_strain: es.map_or(f64::NAN, |x| x.start_strain),
        steps: s.steps,
        skipped_steps: es.map_or(0, |x| x.skipped_steps),
        wall_s: s.wall_s,
        peak_passed: s.peak_passed.unwrap_or(false),
    })
}

fn pct(a: f64, b: f64) -> f64 {
    100.0 * (a / b - 1.0)
}

/// `report_only`: run nothing, report the runs on disk (from any build; the report lists the
/// builds and the samples left out), e.g. after a sweep was stopped before its end.
pub fn run(
    preset_name: &str,
    fraction: f64,
    out: &Path,
    parallel: usize,
    report_only: bool,
) -> Result<()> {
    let plan = plan(preset_name)?;
    anyhow::ensure!(
        fraction > 0.0 && fraction < 1.0,
        "--fraction {fraction}: must be in (0, 1)"
    );
    let (preset, _) = Preset::load("fig10", "quick")?;
    let base_scene = preset.base_scene()?;
    let mut runs = Vec::new();
    let mut keys = Vec::new();
    for &(base, height) in &plan.sizes {
        for &c in &plan.porosities {
            // a solid brick is the same for every seed
            let seeds = if c == 0.0 {
                &plan.seeds[..1]
            } else {
                &plan.seeds[..]
            };
            for &seed in seeds {
                let sample_sets = vec![
                    format!("sample.base={base}"),
                    format!("sample.height={height}"),
                    format!("sample.porosity={c}"),
                    format!("sample.seed={seed}"),
                ];
                // the default ramp of this sample, to lengthen it
                let mut scene = base_scene.clone();
                scene.apply_sets(&sample_sets)?;
                let job = Job::prepare(scene)?;
                let ramp = job.resolved.loading.ramp_time_s.unwrap_or_else(|| {
                    mca_core::default_ramp_time_s(
                        &job.resolved.material,
                        job.sample.loaded_length_m,
                    )
                });
                let key = format!("b{base}_c{:03}_s{seed}", (c * 1000.0).round() as u32);
                for variant in VARIANTS {
                    let mut sets = sample_sets.clone();
                    match variant {
                        "ramp" => sets.push(format!("loading.ramp_time_s={:e}", 1.5 * ramp)),
                        "start" => sets.push(format!("loading.static_start_fraction={fraction}")),
                        _ => sets.push("loading.static_start_fraction=0".into()),
                    }
                    runs.push(RunSpec {
                        id: format!("{key}_{variant}"),
                        sets,
                    });
                }
                keys.push((base, c, seed, key));
            }
        }
    }
    let (results, sweep_wall) = if report_only {
        let results: Vec<SweepResult> = runs
            .iter()
            .map(|r| SweepResult {
                run_id: r.id.clone(),
                summary: read_result(&result_path(out, &r.id)),
            })
            .collect();
        (results, 0.0)
    } else {
        common::sweep_runs(&base_scene, &runs, out, parallel)?
    };
    let builds: std::collections::BTreeSet<String> = results
        .iter()
        .filter_map(|r| r.summary.as_ref())
        .map(|s| format!("{} {}", s.mca_version, s.git_revision))
        .collect();
    let by_id: BTreeMap<&str, &RunSummary> = results
        .iter()
        .filter_map(|r| r.complete().map(|s| (r.run_id.as_str(), s)))
        .collect();

    let mut md = String::new();
    let command = format!(
        "cargo xtask static-start-check --preset {preset_name} --fraction {fraction}{}",
        if report_only { " --report-only" } else { "" }
    );
    writeln!(
        md,
        "<!-- generated by `{command}`; do not edit -->\n\
         # The elastic start against the full explicit run\n\n\
         Generated by `{command}` ({}). The Fig. 10 quick preset's scene (ZrO2 fcc, σc = 2 GPa, friction 0, 0.5 m/s, \
         stop at a 30 % drop or 4 % strain), height 1.5 × base. Each sample runs **from rest** \
         (the reference), **from rest with the velocity ramp 1.5 × longer** (the same physics: \
         its difference from the reference is the explicit run's own sensitivity to how the \
         loading starts), and with the **elastic start** at {fraction} × the predicted strain \
         of the first break (`loading.static_start_fraction = {fraction}`, docs/model.md \
         \"Elastic start\"). Strength is the peak stress; Δ are relative to the run from rest. \
         Runs computed by mca {}.\n",
        common::cost_line(&results, sweep_wall),
        builds.into_iter().collect::<Vec<_>>().join(", "),
    )?;
    writeln!(
        md,
        "| base | C | seed | strength from rest (GPa) | Δ ramp × 1.5 | Δ elastic start | strain at peak, rest | Δ ramp | Δ start | broken at peak: rest / ramp / start | first break: rest / start / predicted | start strain | steps: rest / start | steps saved |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    )?;
    // per (base, C): |Δ strength| of ramp and start, step shares saved, wall ratio
    type Class = (
        Vec<f64>,
        Vec<f64>,
        Vec<f64>,
        Vec<f64>,
        Vec<f64>,
        Vec<f64>,
        Vec<f64>,
        Vec<f64>,
    );
    let mut classes: BTreeMap<(u64, u64), Class> = BTreeMap::new();
    let mut missing = Vec::new();
    let mut unpassed = 0usize;
    for (base, c, seed, key) in &keys {
        let get = |v: &str| {
            let id = format!("{key}_{v}");
            by_id
                .get(id.as_str())
                .map(|s| outcome(out, &id, s))
                .transpose()
        };
        let (Some(rest), Some(ramp), Some(start)) = (get("rest")?, get("ramp")?, get("start")?)
        else {
            missing.push(key.clone());
            continue;
        };
        unpassed += [rest, ramp, start]
            .iter()
            .filter(|o| !o.peak_passed)
            .count();
        let saved = 1.0 - start.steps as f64 / rest.steps as f64;
        writeln!(
            md,
            "| {base} | {c:.2} | {seed} | {:.4} | {:+.2} % | {:+.2} % | {:.5} | {:+.1} % | {:+.1} % | {} / {} / {} | {:.5} / {:.5} / {:.5} | {:.5} | {} / {} | {:.0} % |",
            rest.strength / 1e9,
            pct(ramp.strength, rest.strength),
            pct(start.strength, rest.strength),
            rest.strain_at_peak,
            pct(ramp.strain_at_peak, rest.strain_at_peak),
            pct(start.strain_at_peak, rest.strain_at_peak),
            rest.broken_at_peak,
            ramp.broken_at_peak,
            start.broken_at_peak,
            rest.first_break,
            start.first_break,
            start.predicted_first_break,
            start.start_strain,
            rest.steps,
            start.steps,
            100.0 * saved,
        )?;
        let e = classes.entry((base.to_bits(), c.to_bits())).or_default();
        e.0.push(pct(ramp.strength, rest.strength).abs());
        e.1.push(pct(start.strength, rest.strength).abs());
        e.2.push(pct(ramp.strain_at_peak, rest.strain_at_peak).abs());
        e.3.push(pct(start.strain_at_peak, rest.strain_at_peak).abs());
        e.4.push(saved);
        e.5.push(start.wall_s / rest.wall_s);
        e.6.push(pct(ramp.strength, rest.strength));
        e.7.push(pct(start.strength, rest.strength));
        let _ = start.skipped_steps;
    }
    if unpassed > 0 {
        writeln!(
            md,
            "\n{unpassed} run(s) ended before their diagram passed its peak (max strain): their \
             \"strength\" is the stress at the end, a lower bound."
        )?;
    }
    if !missing.is_empty() {
        writeln!(
            md,
            "\nSamples without all three complete runs (left out; rerunning the command without \
             `--report-only` computes them, keeping the finished runs of the same build): {}.",
            missing.join(", ")
        )?;
    }
    writeln!(
        md,
        "\n## Per size and porosity\n\n\
         Mean |Δ| over the seeds. The fraction of steps saved is 1 − (steps with the elastic start) \
         / (steps from rest); the wall-time ratio includes the static solve.\n\n\
         | base | C | samples | mean \\|Δ strength\\|, ramp × 1.5 | mean \\|Δ strength\\|, elastic start | mean Δ strength, ramp / start | mean \\|Δ strain at peak\\|, ramp | mean \\|Δ strain at peak\\|, start | steps saved | wall time start / rest |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    )?;
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    for ((b, c), v) in &classes {
        writeln!(
            md,
            "| {} | {:.2} | {} | {:.2} % | {:.2} % | {:+.2} % / {:+.2} % | {:.1} % | {:.1} % | {:.0} % | {:.2} |",
            f64::from_bits(*b),
            f64::from_bits(*c),
            v.0.len(),
            mean(&v.0),
            mean(&v.1),
            mean(&v.6),
            mean(&v.7),
            mean(&v.2),
            mean(&v.3),
            100.0 * mean(&v.4),
            mean(&v.5),
        )?;
    }
    let all = |f: fn(&Class) -> &Vec<f64>| -> Vec<f64> {
        classes
            .values()
            .flat_map(|v| f(v).iter().copied())
            .collect()
    };
    let (ramp_s, start_s) = (all(|v| &v.0), all(|v| &v.1));
    let porous = |f: fn(&Class) -> &Vec<f64>| -> Vec<f64> {
        classes
            .iter()
            .filter(|((_, c), _)| f64::from_bits(*c) > 0.0)
            .flat_map(|(_, v)| f(v).iter().copied())
            .collect()
    };
    let within = |v: &[f64], tol: f64| v.iter().filter(|&&x| x <= tol).count();
    writeln!(
        md,
        "\nOver all {} samples: strength within 0.5 % of the run from rest for {} with the elastic \
         start and {} with the longer ramp; mean |Δ| {:.2} % (elastic start) against {:.2} % \
         (longer ramp), largest {:.2} % against {:.2} %; mean signed Δ over the porous samples \
         {:+.2} % (elastic start) against {:+.2} % (longer ramp).",
        start_s.len(),
        within(&start_s, 0.5),
        within(&ramp_s, 0.5),
        mean(&start_s),
        mean(&ramp_s),
        start_s.iter().copied().fold(0.0, f64::max),
        ramp_s.iter().copied().fold(0.0, f64::max),
        mean(&porous(|v| &v.7)),
        mean(&porous(|v| &v.6)),
    )?;
    common::write_report(out, &md)?;
    if preset_name == "quick" {
        let path = common::reports_dir().join("static-start.md");
        std::fs::write(&path, &md)?;
        eprintln!("wrote {}", path.display());
    }
    print!("{md}");
    Ok(())
}
