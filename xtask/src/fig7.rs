//! `cargo xtask reproduce-fig7`: the representative volume (the paper's Fig. 7). For porosities
//! 10, 25 and 50 % and a range of base sizes, the deviation (E_i − E)/E of each sample from the
//! mean of its size, in %, and the smallest size from which every sample stays within 5 %; for
//! the solid, |E − E0|/E0 against the 3 % criterion.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use mca_cli::sweep::{RunSpec, SweepResult};
use serde::{Deserialize, Serialize};

use crate::common;
use crate::plot::{Figure, Series, style_of};
use crate::replot;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SizePreset {
    description: String,
    porosities: Vec<f64>,
    seeds: Vec<u64>,
    bases: Vec<f64>,
    /// height = height_ratio × base
    height_ratio: f64,
    /// |deviation| criterion for porous samples, %, and |E − E0|/E0 for the solid, %.
    porous_criterion_percent: f64,
    solid_criterion_percent: f64,
    scene: toml::Table,
}

pub fn run(preset_name: &str, out: &Path, parallel: usize) -> Result<()> {
    let path = common::workspace_root().join(format!("configs/repro/fig7-{preset_name}.toml"));
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let preset: SizePreset =
        toml::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    let base_scene =
        mca_cli::scene::Scene::parse(&toml::to_string(&preset.scene)?, "preset".into())?;
    let mut runs = Vec::new();
    for &b in &preset.bases {
        let h = (preset.height_ratio * b).round();
        runs.push(RunSpec {
            id: format!("solid_b{b}"),
            sets: vec![
                format!("sample.base={b}"),
                format!("sample.height={h}"),
                "sample.porosity=0".into(),
            ],
        });
        for &c in &preset.porosities {
            for &s in &preset.seeds {
                runs.push(RunSpec {
                    id: format!("c{:03}_b{b}_s{s}", (c * 1000.0).round() as u32),
                    sets: vec![
                        format!("sample.base={b}"),
                        format!("sample.height={h}"),
                        format!("sample.porosity={c}"),
                        format!("sample.seed={s}"),
                    ],
                });
            }
        }
    }
    std::fs::create_dir_all(out)?;
    let (results, wall) = common::sweep_runs(&base_scene, &runs, out, parallel)?;
    common::write_runs_csv(&out.join("data.csv"), &results)?;
    let e0 = preset
        .scene
        .get("material")
        .and_then(|m| m.get("young_modulus_pa"))
        .and_then(|v| v.as_float())
        .unwrap_or(f64::NAN);

    // (porosity, base) → moduli of the seeds
    let mut groups: BTreeMap<(u64, u64), Vec<f64>> = BTreeMap::new();
    for r in results.iter().filter_map(SweepResult::complete) {
        let (c, b, e) = (r.sample.porosity_target, r.sample.base, r.e_eff_pa);
        if e.is_nan() {
            continue;
        }
        groups
            .entry(((c * 1e6).round() as u64, (b * 1e3).round() as u64))
            .or_default()
            .push(e);
    }
    let mut md = String::new();
    writeln!(md, "# Fig. 7 reproduction: representative volume\n")?;
    writeln!(
        md,
        "Preset `{preset_name}` (`configs/repro/fig7-{preset_name}.toml`): {}\n",
        preset.description
    )?;
    writeln!(md, "{}.\n", common::cost_line(&results, wall))?;
    writeln!(
        md,
        "The paper (section 4) plots \"the relative deviation from the mean Young's modulus, E, of the calculated values, E_i, observed for all the samples\" and takes a size as representative when that deviation stays within 5 % (porous samples; for the solid, |E_eff − E0| ≤ 3 %). We read \"the mean\" as the mean of the samples of the same size and porosity (reading A: the scatter between pore placements, which is what a representative volume must make small). Reading B, the mean over all samples of that porosity at every size, mixes the size trend into the deviation; it is given beside A.\n"
    )?;
    writeln!(
        md,
        "| C | base (d) | samples | mean E (GPa) | max \\|E_i − E\\|/E (%), reading A | max \\|E_i − E\\|/E (%), reading B | \\|E − E0\\|/E0 (%) |\n| --- | --- | --- | --- | --- | --- | --- |"
    )?;
    let mut plotted: Vec<Group> = Vec::new();
    let mut representative: BTreeMap<u64, Option<f64>> = BTreeMap::new();
    let mut representative_b: BTreeMap<u64, Option<f64>> = BTreeMap::new();
    // reading B: the mean over every sample of the porosity, all sizes
    let grand_mean = |ck: u64| -> f64 {
        let all: Vec<f64> = groups
            .iter()
            .filter(|((c, _), _)| *c == ck)
            .flat_map(|(_, es)| es.iter().copied())
            .collect();
        all.iter().sum::<f64>() / all.len().max(1) as f64
    };
    for c in std::iter::once(0.0).chain(preset.porosities.iter().copied()) {
        let ck = (c * 1e6).round() as u64;
        let mut pts = Vec::new();
        let mut first_ok: Option<f64> = None;
        let mut all_ok_from_here = true;
        let mut first_ok_b: Option<f64> = None;
        let mut all_ok_b = true;
        let grand = grand_mean(ck);
        for &b in preset.bases.iter().rev() {
            let Some(es) = groups.get(&(ck, (b * 1e3).round() as u64)) else {
                continue;
            };
            let mean = es.iter().sum::<f64>() / es.len() as f64;
            let max_dev = es
                .iter()
                .map(|e| 100.0 * (e - mean).abs() / mean)
                .fold(0.0, f64::max);
            let max_dev_b = es
                .iter()
                .map(|e| 100.0 * (e - grand).abs() / grand)
                .fold(0.0, f64::max);
            let vs_e0 = 100.0 * (mean - e0).abs() / e0;
            writeln!(
                md,
                "| {c:.2} | {b} | {} | {:.2} | {max_dev:.2} | {max_dev_b:.2} | {vs_e0:.2} |",
                es.len(),
                mean / 1e9
            )?;
            if c != 0.0 {
                all_ok_b &= max_dev_b <= preset.porous_criterion_percent;
                if all_ok_b {
                    first_ok_b = Some(b);
                }
            }
            for e in es {
                let y = if c == 0.0 {
                    100.0 * (e - e0) / e0
                } else {
                    100.0 * (e - mean) / mean
                };
                pts.push((b, y));
            }
            let ok = if c == 0.0 {
                vs_e0 <= preset.solid_criterion_percent
            } else {
                max_dev <= preset.porous_criterion_percent
            };
            all_ok_from_here &= ok;
            if all_ok_from_here {
                first_ok = Some(b);
            }
        }
        representative.insert(ck, first_ok);
        representative_b.insert(ck, if c == 0.0 { first_ok } else { first_ok_b });
        plotted.push(Group {
            porosity: c,
            points: pts,
        });
    }
    writeln!(
        md,
        "\n## Representative size (smallest base from which every larger base also meets the criterion)\n\n| C | criterion | base (d), reading A | base (d), reading B | paper |\n| --- | --- | --- | --- | --- |"
    )?;
    for (ck, b) in &representative {
        let c = *ck as f64 / 1e6;
        let (crit, paper) = if c == 0.0 {
            (
                format!("\\|E − E0\\|/E0 ≤ {} %", preset.solid_criterion_percent),
                "10 µm",
            )
        } else {
            (
                format!("\\|E_i − E\\|/E ≤ {} %", preset.porous_criterion_percent),
                if c < 0.15 {
                    "20 µm"
                } else if c <= 0.35 {
                    "30 µm"
                } else {
                    "40 µm"
                },
            )
        };
        let shown =
            |b: &Option<f64>| b.map_or("not reached in the range".to_string(), |b| format!("{b}"));
        writeln!(
            md,
            "| {c:.2} | {crit} | {} | {} | {paper} |",
            shown(b),
            shown(&representative_b[ck])
        )?;
    }
    // size convergence of the porous mean, each base divided by the solid brick of that base
    writeln!(
        md,
        "\n## Size convergence of the mean\n\nMean E of the samples of each size divided by the solid brick of the same size (the normalisation of Figs. 9 and 10); the last column is the change from the previous base.\n\n| C | base (d) | E/E_solid | change |\n| --- | --- | --- | --- |"
    )?;
    for &c in &preset.porosities {
        let ck = (c * 1e6).round() as u64;
        let mut previous: Option<f64> = None;
        for &b in &preset.bases {
            let bk = (b * 1e3).round() as u64;
            let (Some(es), Some(solid)) = (groups.get(&(ck, bk)), groups.get(&(0, bk))) else {
                continue;
            };
            let rel = es.iter().sum::<f64>() / es.len() as f64 / solid[0];
            let change = previous.map_or(String::new(), |p| {
                format!("{:+.2} %", 100.0 * (rel / p - 1.0))
            });
            writeln!(md, "| {c:.2} | {b} | {rel:.4} | {change} |")?;
            previous = Some(rel);
        }
    }
    replot::write(
        out,
        "fig7",
        replot::source(&format!("reproduce-fig7 --preset {preset_name}")),
        replot::PlotData::SizeDeviation(PlotData {
            preset: preset_name.into(),
            groups: plotted,
        }),
    )?;
    writeln!(md, "\n![Fig. 7](fig7.png)")?;
    common::write_report(out, &md)?;
    if preset_name == "paper" {
        let docs = common::reports_dir();
        let mut md = md.clone();
        replot::publish(out, |name| format!("paper_{name}"), &mut md)?;
        let text = format!(
            "<!-- generated by `cargo xtask reproduce-fig7 --preset paper`; do not edit -->\n{md}"
        );
        std::fs::write(docs.join("fig7-paper.md"), text)?;
        eprintln!("wrote docs/reports/fig7-paper.md");
    }
    Ok(())
}

/// What Fig. 7 plots: per porosity, each sample's deviation against its base size.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlotData {
    pub preset: String,
    pub groups: Vec<Group>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Group {
    /// 0 for the solid brick, whose points are (E − E0)/E0.
    pub porosity: f64,
    /// (base in d, deviation in %): (E_i − E)/E of each sample from the mean of its size.
    pub points: Vec<(f64, f64)>,
}

/// The groups side by side at each base, 0.12 d apart, so that no group hides another where
/// their deviations coincide (all of them near 0 at the larger bases).
pub fn figure(data: &PlotData) -> Figure {
    let n = data.groups.len() as f64;
    let series = data
        .groups
        .iter()
        .enumerate()
        .map(|(k, g)| {
            let dodge = 0.12 * (k as f64 - 0.5 * (n - 1.0));
            let label = if g.porosity == 0.0 {
                "solid: (E − E0)/E0".to_string()
            } else {
                format!("C = {:.0} %: (E_i − E)/E", 100.0 * g.porosity)
            };
            let (color, marker) = style_of(k);
            Series::markers(
                label,
                g.points.iter().map(|&(b, y)| (b + dodge, y, 0.0)).collect(),
                color,
            )
            .shape(marker)
        })
        .collect();
    Figure {
        title: format!(
            "Fig. 7: deviation against base size ({} preset)",
            data.preset
        ),
        x_label: "base a (d); the porosities side by side at each base".into(),
        y_label: "deviation (%)".into(),
        series,
    }
}
