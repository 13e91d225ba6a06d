//! `cargo xtask tradeoff [--preset quick|full]`: speed against accuracy. For a fixed set of
//! samples (solid, C = 0.1, 0.3, 0.5), one knob at a time moves away from the default settings
//! (loading velocity, ramp time, time-step factor, mean-stress predictor, sample size, solver,
//! number of seeds); each run's E_eff and strength are compared with the reference run of the
//! same sample, and the cost is its wall time. Writes `data.csv`, `table.md`, two Pareto plots
//! (error against seconds) and `speed-accuracy.md`; the quick preset also refreshes
//! `docs/reports/speed-accuracy.md` and its pictures.
//!
//! The reference is the slowest, most careful setting of the preset; its own convergence is
//! shown by a second run with half of that care (`reference_check`).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use mca_cli::job::RunSummary;
use mca_cli::output::checkpoint::CheckpointEvery;
use mca_cli::scene::Scene;
use mca_cli::sweep::{RunSpec, SweepOptions, SweepResult, run_sweep};
use plotters::style::BLACK;
use serde::{Deserialize, Serialize};

use crate::common;
use crate::plot::{Figure, Series, style_of};
use crate::replot;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KnobOption {
    pub label: String,
    pub sets: Vec<String>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Knob {
    pub name: String,
    /// Compare with this knob's own last option instead of the reference (sample size: a
    /// different size is a different sample).
    #[serde(default)]
    pub compare_to_last: bool,
    pub options: Vec<KnobOption>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeedStudy {
    pub porosity: f64,
    pub seeds: Vec<u64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TradeoffPreset {
    pub description: String,
    pub porosities: Vec<f64>,
    pub seed: u64,
    pub base: f64,
    pub height: f64,
    pub reference: Vec<String>,
    pub reference_check: Vec<String>,
    pub seed_study: SeedStudy,
    pub knobs: Vec<Knob>,
    pub scene: toml::Table,
}

impl TradeoffPreset {
    pub fn load(name: &str) -> Result<(TradeoffPreset, PathBuf)> {
        let path = common::workspace_root()
            .join("configs/repro")
            .join(format!("tradeoff-{name}.toml"));
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("preset `{name}`: cannot read {}", path.display()))?;
        let p: TradeoffPreset =
            toml::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
        if p.porosities.is_empty() || p.knobs.iter().any(|k| k.options.is_empty()) {
            bail!(
                "{}: porosities and every knob's options must be non-empty",
                path.display()
            );
        }
        Ok((p, path))
    }

    fn sample_sets(&self, porosity: f64, seed: u64) -> Vec<String> {
        vec![
            format!("sample.base={}", self.base),
            format!("sample.height={}", self.height),
            format!("sample.porosity={porosity}"),
            format!("sample.seed={seed}"),
        ]
    }
}

/// One configuration of the study (a knob option, the reference, or its check) and the run id
/// of each of its samples.
struct Config {
    knob: String,
    label: String,
    compare_to: Compare,
    /// Overrides of the configuration (what a user would set).
    sets: Vec<String>,
    /// Run id per porosity, in the order of `preset.porosities`.
    ids: Vec<String>,
}

#[derive(Clone, Copy, PartialEq)]
enum Compare {
    Reference,
    /// Index of the configuration compared with.
    Config(usize),
    Nothing,
}

/// The study's runs, deduplicated: identical overrides share one run.
struct Plan {
    runs: Vec<RunSpec>,
    by_sets: BTreeMap<String, String>,
}

impl Plan {
    fn id_for(&mut self, prefix: &str, porosity: f64, sets: Vec<String>) -> String {
        let key = sets.join(" ");
        if let Some(id) = self.by_sets.get(&key) {
            return id.clone();
        }
        let id = format!("{prefix}_c{:03}", (porosity * 1000.0).round() as u32);
        self.by_sets.insert(key, id.clone());
        self.runs.push(RunSpec {
            id: id.clone(),
            sets,
        });
        id
    }
}

fn plan(preset: &TradeoffPreset) -> (Plan, Vec<Config>, Vec<String>) {
    let mut plan = Plan {
        runs: Vec::new(),
        by_sets: BTreeMap::new(),
    };
    let mut configs = Vec::new();
    let add = |plan: &mut Plan, prefix: &str, knob: &str, label: &str, sets: &[String]| {
        let ids = preset
            .porosities
            .iter()
            .map(|&c| {
                let mut all = preset.sample_sets(c, preset.seed);
                all.extend(sets.iter().cloned());
                plan.id_for(prefix, c, all)
            })
            .collect();
        Config {
            knob: knob.into(),
            label: label.into(),
            compare_to: Compare::Reference,
            sets: sets.to_vec(),
            ids,
        }
    };
    let mut reference = add(
        &mut plan,
        "ref",
        "reference",
        "reference",
        &preset.reference,
    );
    reference.compare_to = Compare::Nothing;
    configs.push(reference);
    configs.push(add(
        &mut plan,
        "refcheck",
        "reference check",
        "half the care",
        &preset.reference_check,
    ));
    for (k, knob) in preset.knobs.iter().enumerate() {
        let first = configs.len();
        for (o, option) in knob.options.iter().enumerate() {
            let mut c = add(
                &mut plan,
                &format!("k{k}o{o}"),
                &knob.name,
                &option.label,
                &option.sets,
            );
            if knob.compare_to_last {
                c.compare_to = if o + 1 == knob.options.len() {
                    Compare::Nothing
                } else {
                    Compare::Config(first + knob.options.len() - 1)
                };
            }
            configs.push(c);
        }
    }
    let seed_ids = preset
        .seed_study
        .seeds
        .iter()
        .map(|&s| {
            plan.id_for(
                &format!("seed{s}"),
                preset.seed_study.porosity,
                preset.sample_sets(preset.seed_study.porosity, s),
            )
        })
        .collect();
    (plan, configs, seed_ids)
}

/// Relative error in percent, or None where either value is missing.
fn rel_err(value: Option<f64>, reference: Option<f64>) -> Option<f64> {
    match (value, reference) {
        (Some(v), Some(r)) if r != 0.0 => Some(100.0 * ((v - r) / r).abs()),
        _ => None,
    }
}

/// One row of the table: a configuration's errors and cost over the samples.
struct Row {
    knob: String,
    label: String,
    sets: Vec<String>,
    compared: bool,
    e_err_max: Option<f64>,
    e_err_mean: Option<f64>,
    s_err_max: Option<f64>,
    s_err_mean: Option<f64>,
    wall_s: f64,
    automaton_steps: f64,
}

fn stats(errs: &[Option<f64>]) -> (Option<f64>, Option<f64>) {
    if errs.is_empty() || errs.iter().any(|e| e.is_none()) {
        return (None, None);
    }
    let v: Vec<f64> = errs.iter().map(|e| e.unwrap_or(0.0)).collect();
    (
        Some(v.iter().cloned().fold(0.0, f64::max)),
        Some(v.iter().sum::<f64>() / v.len() as f64),
    )
}

pub fn run(preset_name: &str, out: &Path, parallel: usize) -> Result<()> {
    let (preset, preset_path) = TradeoffPreset::load(preset_name)?;
    std::fs::create_dir_all(out)?;
    let (plan, configs, seed_ids) = plan(&preset);
    let base = Scene::parse(&toml::to_string(&preset.scene)?, "preset".into())?;
    eprintln!(
        "{} runs into {} (finished runs on disk are not redone)",
        plan.runs.len(),
        out.display()
    );
    let start = std::time::Instant::now();
    let options = SweepOptions {
        parallel_runs: parallel,
        threads_per_run: 1,
        progress: true,
        // long paper-size runs survive a killed session: the rerun continues them
        checkpoint_every: Some(CheckpointEvery::Wall(std::time::Duration::from_secs(600))),
    };
    let results = run_sweep(&base, &plan.runs, out, &options)?;
    let sweep_wall = start.elapsed().as_secs_f64();
    let by_id: BTreeMap<String, SweepResult> = plan
        .runs
        .iter()
        .zip(results)
        .map(|(r, v)| (r.id.clone(), v))
        .collect();
    // a quantity of a complete run; None when the run is not complete or did not compute it
    let finite = |x: f64| (!x.is_nan()).then_some(x);
    let field = |id: &str, value: fn(&RunSummary) -> f64| {
        by_id
            .get(id)
            .and_then(SweepResult::complete)
            .and_then(|v| finite(value(v)))
    };
    // failed runs with their errors (an unstable setting fails the same way on every rerun)
    let incomplete: Vec<String> = by_id
        .iter()
        .filter(|(_, v)| v.complete().is_none())
        .map(|(k, v)| {
            let error = v
                .summary
                .as_ref()
                .and_then(|s| s.error.as_deref())
                .unwrap_or("no result");
            let short: String = error.chars().take(110).collect();
            format!("`{k}`: {short}…")
        })
        .collect();

    let mut csv = String::from(
        "knob,option,porosity,run_id,solver,e_eff_pa,strength_pa,wall_s,steps,n_automata,e_err_pct,strength_err_pct\n",
    );
    let mut rows = Vec::new();
    for config in &configs {
        let reference_ids: Option<&Vec<String>> = match config.compare_to {
            Compare::Reference => Some(&configs[0].ids),
            Compare::Config(k) => Some(&configs[k].ids),
            Compare::Nothing => None,
        };
        let mut e_errs = Vec::new();
        let mut s_errs = Vec::new();
        let (mut wall, mut work) = (0.0, 0.0);
        for (k, id) in config.ids.iter().enumerate() {
            let (e_err, s_err) = match reference_ids {
                Some(r) => (
                    rel_err(field(id, |v| v.e_eff_pa), field(&r[k], |v| v.e_eff_pa)),
                    rel_err(
                        field(id, |v| v.strength_pa),
                        field(&r[k], |v| v.strength_pa),
                    ),
                ),
                None => (Some(0.0), Some(0.0)),
            };
            e_errs.push(e_err);
            s_errs.push(s_err);
            wall += field(id, |v| v.wall_s).unwrap_or(f64::NAN);
            let steps = field(id, |v| v.steps as f64).unwrap_or(0.0);
            let n = field(id, |v| v.n_automata as f64).unwrap_or(0.0);
            work += steps * n;
            // any run's own figures, complete or not (the CSV lists failed runs too)
            let v = by_id.get(id).and_then(|v| v.summary.as_ref());
            let text = |value: fn(&RunSummary) -> f64| {
                v.and_then(|v| finite(value(v)))
                    .map_or(String::new(), |x| format!("{x}"))
            };
            let _ = writeln!(
                csv,
                "\"{}\",\"{}\",{},{id},{},{},{},{},{},{},{},{}",
                config.knob,
                config.label,
                preset.porosities[k],
                v.map_or("explicit", |v| v.solver.as_str()),
                text(|v| v.e_eff_pa),
                text(|v| v.strength_pa),
                text(|v| v.wall_s),
                text(|v| v.steps as f64),
                text(|v| v.n_automata as f64),
                e_err.map_or(String::new(), |e| format!("{e:.4}")),
                s_err.map_or(String::new(), |e| format!("{e:.4}")),
            );
        }
        let (e_err_max, e_err_mean) = stats(&e_errs);
        let (s_err_max, s_err_mean) = stats(&s_errs);
        rows.push(Row {
            knob: config.knob.clone(),
            label: config.label.clone(),
            sets: config.sets.clone(),
            compared: config.compare_to != Compare::Nothing,
            e_err_max,
            e_err_mean,
            s_err_max,
            s_err_mean,
            wall_s: wall,
            automaton_steps: work,
        });
    }
    std::fs::write(out.join("data.csv"), &csv)?;

    // seeds: the scatter of E/E0 and σ/σ0 at one porosity, against the reference sample's solid
    let solid_id = &configs[0].ids[0];
    let default_solid = configs
        .iter()
        .find(|c| c.knob == "default settings")
        .map(|c| c.ids[0].clone())
        .unwrap_or_else(|| solid_id.clone());
    let seed_values = |value: fn(&RunSummary) -> f64| -> Vec<f64> {
        let v0 = field(&default_solid, value).unwrap_or(f64::NAN);
        seed_ids
            .iter()
            .filter_map(|id| field(id, value))
            .map(|v| v / v0)
            .collect()
    };
    let seed_e = seed_values(|v| v.e_eff_pa);
    let seed_s = seed_values(|v| v.strength_pa);
    let seed_wall: Vec<f64> = seed_ids
        .iter()
        .filter_map(|id| field(id, |v| v.wall_s))
        .collect();

    let table = table_md(&rows);
    std::fs::write(out.join("table.md"), &table)?;
    let data = PlotData {
        preset: preset_name.into(),
        rows: rows
            .iter()
            .map(|r| PlotRow {
                knob: r.knob.clone(),
                option: r.label.clone(),
                compared: r.compared,
                e_err_max: r.e_err_max,
                strength_err_max: r.s_err_max,
                wall_s: Some(r.wall_s).filter(|w| w.is_finite()),
            })
            .collect(),
    };
    replot::write(
        out,
        "tradeoff",
        replot::source(&format!("tradeoff --preset {preset_name}")),
        replot::PlotData::Tradeoff(data),
    )?;

    let mut md = String::new();
    writeln!(md, "## Measured trade-off (preset `{preset_name}`)\n")?;
    writeln!(
        md,
        "`cargo xtask tradeoff --preset {preset_name}` (`configs/repro/{}`): {}. {} runs, sweep wall time {sweep_wall:.0} s (runs already on disk are not redone), sum of the runs' own wall times {:.0} s, {} run(s) at a time, 1 thread each; {}.\n",
        preset_path
            .file_name()
            .unwrap_or_default()
            .to_string_lossy(),
        preset.description,
        plan.runs.len(),
        common::run_seconds(&by_id.values().cloned().collect::<Vec<_>>()),
        parallel,
        common::provenance()
    )?;
    if !incomplete.is_empty() {
        writeln!(
            md,
            "**Runs that did not complete** (no error, or one interrupted: rerun the command to retry; a stopped run fails the same way again):\n"
        )?;
        for line in &incomplete {
            writeln!(md, "- {line}")?;
        }
        md.push('\n');
    }
    writeln!(
        md,
        "Reference: `{}`. Errors are |x − x_ref| / x_ref over the {} samples (C = {:?}, seed {}), max and mean; cost is the sum of the runs' wall times (one core each, machine shared, so ±20 %) and, for the explicit solver, automaton-steps (noise-free).\n",
        preset.reference.join(" "),
        preset.porosities.len(),
        preset.porosities,
        preset.seed
    )?;
    md.push_str(&table);
    writeln!(md, "\n![E_eff error against wall time](tradeoff_e.png)\n")?;
    writeln!(
        md,
        "![strength error against wall time](tradeoff_strength.png)\n"
    )?;
    if seed_e.len() > 1 {
        let (m_e, sd_e) = mean_sd(&seed_e);
        let (m_s, sd_s) = mean_sd(&seed_s);
        let t = seed_wall.iter().sum::<f64>() / seed_wall.len().max(1) as f64;
        writeln!(
            md,
            "### Number of seeds (C = {}, default settings)\n\nOver {} seeds: E/E0 = {m_e:.4} ± {sd_e:.4} (sd), σ/σ0 = {m_s:.4} ± {sd_s:.4}. The standard error of an n-seed mean is sd/√n; each seed costs {t:.1} s.\n\n| seeds | stderr of E/E0 (% of mean) | stderr of σ/σ0 (% of mean) | wall s |\n| --- | --- | --- | --- |",
            preset.seed_study.porosity,
            seed_e.len(),
        )?;
        for n in 1..=seed_e.len() {
            let rn = (n as f64).sqrt();
            writeln!(
                md,
                "| {n} | {:.2} | {:.2} | {:.0} |",
                100.0 * sd_e / rn / m_e,
                100.0 * sd_s / rn / m_s,
                t * n as f64
            )?;
        }
        md.push('\n');
    }
    md.push_str(&recommendations(&rows));
    std::fs::write(out.join("speed-accuracy.md"), &md)?;
    eprintln!("wrote {}", out.join("speed-accuracy.md").display());

    if preset_name == "quick" {
        let root = common::workspace_root();
        let mut md = md.clone();
        replot::publish(out, |name| name.to_string(), &mut md)?;
        let extremes = std::fs::read_to_string(root.join("docs/stability-extremes.md"))
            // one heading level down: it becomes a section of this page
            .map(|t| {
                t.lines()
                    .map(|l| {
                        if l.starts_with('#') {
                            format!("#{l}\n")
                        } else {
                            format!("{l}\n")
                        }
                    })
                    .collect::<String>()
            })
            .unwrap_or_else(|_| {
                "## Stability at the extremes\n\n(docs/stability-extremes.md is missing)\n".into()
            });
        let doc = format!("{DOC_PREFACE}\n{}\n{}", md, extremes);
        std::fs::write(root.join("docs/reports/speed-accuracy.md"), doc)?;
        eprintln!("wrote docs/reports/speed-accuracy.md");
    }
    Ok(())
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let sd = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
    (m, sd)
}

fn pct(x: Option<f64>) -> String {
    x.map_or("—".into(), |e| format!("{e:.2}"))
}

fn table_md(rows: &[Row]) -> String {
    let mut s = String::from(
        "| knob | option | E err max % | E err mean % | strength err max % | strength err mean % | wall s | automaton-steps |\n| --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for r in rows {
        let compared = |x: Option<f64>| {
            if r.compared {
                pct(x)
            } else {
                "(compared with)".into()
            }
        };
        let wall = if r.wall_s.is_finite() {
            format!("{:.1}", r.wall_s)
        } else {
            "failed (see data.csv and runs/)".into()
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {wall} | {} |",
            r.knob,
            r.label,
            compared(r.e_err_max),
            compared(r.e_err_mean),
            compared(r.s_err_max),
            compared(r.s_err_mean),
            if r.automaton_steps > 0.0 {
                format!("{:.3e}", r.automaton_steps)
            } else {
                "—".into()
            }
        );
    }
    s
}

/// The cheapest configuration (compared with the reference) whose maximum errors stay within
/// the limits; `None` for strength accepts a path that does not compute it.
fn cheapest(rows: &[Row], e_max: f64, s_max: Option<f64>) -> Option<&Row> {
    rows.iter()
        .filter(|r| r.compared && r.knob != "reference check")
        .filter(|r| r.e_err_max.is_some_and(|e| e <= e_max))
        .filter(|r| match s_max {
            Some(limit) => r.s_err_max.is_some_and(|e| e <= limit),
            None => true,
        })
        .min_by(|a, b| a.wall_s.total_cmp(&b.wall_s))
}

fn recommendations(rows: &[Row]) -> String {
    let mut s = String::from(
        "### Recommended settings (picked by the command from the table above)\n\n| purpose | criterion (max over the samples) | cheapest setting that meets it | wall s |\n| --- | --- | --- | --- |\n",
    );
    let describe = |r: &Row| {
        if r.sets.is_empty() {
            format!("{}: {} (the defaults)", r.knob, r.label)
        } else {
            format!("{}: {} (`{}`)", r.knob, r.label, r.sets.join(" "))
        }
    };
    for (purpose, e, st) in [
        ("modulus only, quick look", 3.0, None),
        ("quick look (modulus and strength)", 3.0, Some(10.0)),
        ("paper quality", 1.0, Some(3.0)),
    ] {
        let crit = match st {
            Some(l) => format!("E ≤ {e} %, strength ≤ {l} %"),
            None => format!("E ≤ {e} %"),
        };
        match cheapest(rows, e, st) {
            Some(r) => {
                let _ = writeln!(
                    s,
                    "| {purpose} | {crit} | {} | {:.1} |",
                    describe(r),
                    r.wall_s
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "| {purpose} | {crit} | none of the settings studied | — |"
                );
            }
        }
    }
    if let Some(r) = rows.first() {
        let _ = writeln!(
            s,
            "| reference | the most careful settings; its own convergence is the \"reference check\" row | `{}` | {:.1} |",
            r.sets.join(" "),
            r.wall_s
        );
    }
    s
}

/// What the Pareto plots show: each configuration's maximum errors and cost.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlotData {
    pub preset: String,
    pub rows: Vec<PlotRow>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlotRow {
    pub knob: String,
    pub option: String,
    /// Compared with a reference (false for the reference and a knob's own last option).
    pub compared: bool,
    /// Max errors over the samples, %; None where not computed.
    pub e_err_max: Option<f64>,
    pub strength_err_max: Option<f64>,
    /// Wall time of the samples, s; None where a run failed.
    pub wall_s: Option<f64>,
}

impl PlotRow {
    /// Sample-size rows are compared with their own largest size, not the reference: they are
    /// left off the Pareto front.
    fn on_front(&self) -> bool {
        !self.knob.starts_with("base size")
    }
}

/// E_eff's plot (suffix `_e`) and the strength's (`_strength`).
pub fn figures(data: &PlotData) -> Vec<(String, Figure)> {
    vec![
        ("_e".into(), pareto(data, false)),
        ("_strength".into(), pareto(data, true)),
    ]
}

/// Error against cost, one colour and marker per knob (no two knobs alike), with the Pareto
/// front under the points.
fn pareto(data: &PlotData, strength: bool) -> Figure {
    // log10 axes by hand: the error floor 1e-3 % keeps exact matches on the plot
    let err = |r: &PlotRow| {
        if strength {
            r.strength_err_max
        } else {
            r.e_err_max
        }
    };
    let rows: Vec<&PlotRow> = data.rows.iter().filter(|r| r.compared).collect();
    let mut knobs: Vec<&str> = Vec::new();
    for r in &rows {
        if !knobs.contains(&r.knob.as_str()) {
            knobs.push(&r.knob);
        }
    }
    let point = |r: &PlotRow| {
        let wall = r.wall_s.filter(|w| *w > 0.0 && w.is_finite())?;
        err(r).map(|e| (wall.log10(), e.max(1e-3).log10(), 0.0))
    };
    let mut series = Vec::new();
    for (k, knob) in knobs.iter().enumerate() {
        let pts: Vec<_> = rows
            .iter()
            .filter(|r| r.knob == *knob)
            .filter_map(|r| point(r))
            .collect();
        if !pts.is_empty() {
            let (color, marker) = style_of(k);
            series.push(Series::markers(*knob, pts, color).shape(marker));
        }
    }
    // the Pareto front: no other configuration is both cheaper and more accurate
    let mut all: Vec<(f64, f64, f64)> = rows
        .iter()
        .filter(|r| r.on_front())
        .filter_map(|r| point(r))
        .collect();
    all.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut front = Vec::new();
    let mut best = f64::INFINITY;
    for p in all {
        if p.1 < best {
            best = p.1;
            front.push((p.0, p.1));
        }
    }
    if front.len() > 1 {
        // black: no knob's colour
        series.push(
            Series::polyline("Pareto front", front, BLACK)
                .dashed()
                .layer(-1),
        );
    }
    let quantity = if strength { "strength" } else { "E_eff" };
    Figure {
        title: format!("{quantity} error against cost ({} preset)", data.preset),
        x_label: "log10(wall time of the 4 samples, s)".into(),
        y_label: format!("log10(max {quantity} error, %)"),
        series,
    }
}

const DOC_PREFACE: &str = "# Speed against accuracy

Our users trade speed for accuracy; this page measures that trade instead of hiding it. The
tables below are written by `cargo xtask tradeoff --preset quick` (about 10 minutes on two
cores); `--preset full` repeats the study on larger bricks. Every number on this page comes from
that command, except the stability table at the end, which comes from the tests and commands it
names.

How to read it: each row moves one knob away from the default settings and runs the same four
samples (solid and C = 0.1, 0.3, 0.5, one seed); the error is against the reference run of the
same sample (the slowest, most careful settings), the cost is wall time on one core. The
\"reference check\" row is the reference with half of its care: its distance to the reference
bounds the reference's own error. Base size is compared with the largest base instead (another
size is another sample), and the number-of-seeds table gives the statistical error of a
porosity point, which usually dominates everything else.

The static solver's row compares a different quantity: it returns the small-strain (tangent)
modulus, while the explicit runs of this study are loaded to fracture and fit E_eff over
0.4–0.9 of the strain at the first break, which for C = 0.5 lies at 1–2.4 % strain, where the
porous network has already softened. On the C = 0.5 sample of the quick preset (`mca run
--set sample.base=8 --set sample.height=12 --set sample.porosity=0.5 --set
material.strength_pa=inf --set loading.max_strain=S`), the explicit E_eff is 3.56 / 3.32 /
3.14 GPa for S = 0.4 / 1 / 2.5 %, against 3.46 GPa from `mca modulus` on the same sample; at
small strain the two paths agree within 0.3 % (`cargo xtask solver-check`,
[docs/reports/solver-check.md](solver-check.md)). So at high porosity E_eff needs its strain
window stated, and the static path is the unambiguous small-strain value.

The engine is undamped by design (docs/model.md, \"Damping\"): there is no damping knob to study. Pores
disconnected from the loading path are removed before the run (`sample.remove_fragments`, on by
default), elastic-only scenes (`material.strength_pa = inf`, `fracture.criterion = \"none\"`)
skip the fracture stage, and strength runs stop 1 % strain past the peak
(`loading.stop_strain_past_peak`) or once the stress has fallen below
`loading.stop_drop_fraction` of it. `cargo xtask savings` measures each of these
([docs/reports/savings.md](savings.md)); `cargo xtask solver-check` compares the static and explicit
moduli side by side ([docs/reports/solver-check.md](solver-check.md)).
";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_tradeoff_preset_parses_and_every_run_resolves() {
        for name in ["smoke", "quick", "full"] {
            let (preset, _) = TradeoffPreset::load(name).unwrap();
            let base =
                Scene::parse(&toml::to_string(&preset.scene).unwrap(), "preset".into()).unwrap();
            let (plan, configs, seeds) = plan(&preset);
            assert_eq!(configs[0].knob, "reference");
            assert_eq!(seeds.len(), preset.seed_study.seeds.len());
            for run in &plan.runs {
                let mut scene = base.clone();
                scene.apply_sets(&run.sets).unwrap();
                mca_cli::scene::ResolvedRun::from_scene(&scene)
                    .unwrap_or_else(|e| panic!("tradeoff-{name} {}: {e:#}", run.id));
            }
            // identical overrides share one run
            let mut ids: Vec<_> = plan.runs.iter().map(|r| r.id.clone()).collect();
            ids.sort();
            ids.dedup();
            assert_eq!(ids.len(), plan.runs.len());
        }
    }
}
