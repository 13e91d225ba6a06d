//! Porosity figures: `cargo xtask reproduce-fig9` (log E/E0 against porosity C, with the Eq. 15
//! fit over C ≤ 50 %, the exponential over C ≤ 20 %, the Eq. 16 fit over 20–65 %) and
//! `reproduce-fig10` (the same for strength, with Eq. 15 over all C, Eq. 16 over 20–65 % and
//! Eq. 17 over 0–25 %), each with the change-point estimate C* and the paper's parameters.
//!
//! The reference (E0, σ0) is the value of the solid brick of the same size from the same
//! preset, so that the remaining size effect of small samples cancels in the ratio.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use mca_cli::job::RunSummary;
use mca_cli::sweep::SweepResult;
use mca_fit::{FitOptions, FitReport, Law, LawKind, Model, fit_change_point};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use crate::common::{self, Preset};
use crate::plot::{Figure, PALETTE, Series};
use crate::replot;

/// One fitted law of a figure: the law, its porosity range and the paper's parameters.
pub struct LawFit {
    pub key: &'static str,
    /// The law's name; its labels add the range (`label`, `range_text`).
    pub name: &'static str,
    pub kind: LawKind,
    pub range: (f64, f64),
    pub paper: &'static [(&'static str, f64)],
}

impl LawFit {
    /// The law with the porosity range it is fitted over: "Eq. 15, C ≤ 0.5".
    pub fn label(&self) -> String {
        format!("{}, {}", self.name, range_text(self.range))
    }
}

/// A porosity range as the labels print it: "C ≤ 0.5", "0.2–0.65", "all C" (a range that
/// reaches C = 1).
pub fn range_text((lo, hi): (f64, f64)) -> String {
    if lo <= 0.0 && hi >= 1.0 {
        "all C".into()
    } else if lo <= 0.0 {
        format!("C ≤ {hi}")
    } else {
        format!("{lo}–{hi}")
    }
}

/// What a porosity figure plots.
pub struct FigureSpec {
    pub figure: &'static str,
    pub title: &'static str,
    /// The quantity of a run that the figure plots (E_eff or the strength).
    pub field: fn(&RunSummary) -> f64,
    pub symbol: &'static str,
    pub laws: &'static [LawFit],
    /// The figure needs moduli only, so the static solver can answer it (the default then).
    pub moduli_only: bool,
}

pub const FIG9: FigureSpec = FigureSpec {
    figure: "fig9",
    title: "Fig. 9: modulus against porosity",
    field: |r| r.e_eff_pa,
    symbol: "E/E0",
    moduli_only: true,
    laws: &[
        LawFit {
            key: "power_c_le_0.5",
            name: "Eq. 15",
            kind: LawKind::Power,
            range: (0.0, 0.5),
            paper: &[("Cmax", 0.7213), ("m", 1.9026)],
        },
        LawFit {
            key: "exp_c_le_0.2",
            name: "exponential",
            kind: LawKind::Exp,
            range: (0.0, 0.2),
            paper: &[("m", 3.0872)],
        },
        LawFit {
            key: "shifted_power_0.2_0.65",
            name: "Eq. 16",
            kind: LawKind::ShiftedPower,
            range: (0.2, 0.65),
            paper: &[("EP", 0.9472), ("Cmax", 0.6761), ("m", 1.6292)],
        },
    ],
};

pub const FIG10: FigureSpec = FigureSpec {
    figure: "fig10",
    title: "Fig. 10: strength against porosity",
    field: |r| r.strength_pa,
    symbol: "σ/σ0",
    moduli_only: false,
    laws: &[
        LawFit {
            key: "power_all",
            name: "Eq. 15",
            kind: LawKind::Power,
            range: (0.0, 1.0),
            paper: &[("Cmax", 0.7277), ("m", 1.9156)],
        },
        LawFit {
            key: "shifted_power_0.2_0.65",
            name: "Eq. 16",
            kind: LawKind::ShiftedPower,
            range: (0.2, 0.65),
            paper: &[("EP", 0.9522), ("Cmax", 0.6528), ("m", 1.5161)],
        },
        LawFit {
            key: "eq17_c_le_0.25",
            name: "Eq. 17",
            kind: LawKind::Eq17,
            range: (0.0, 0.25),
            paper: &[
                ("Cmax", 0.3481),
                ("m", 4.8947),
                ("C1", 0.4018),
                ("n", 0.6903),
            ],
        },
    ],
};

/// The fitted laws of a figure, in the order of `spec.laws` (None where a fit failed).
pub struct Outcome {
    pub points: Vec<(f64, f64, f64, usize)>,
    pub fits: Vec<Option<FitReport>>,
}

/// `solver`: "static" or "explicit"; `None` picks static for moduli-only figures.
pub fn run(
    spec: &FigureSpec,
    preset_name: &str,
    out: &Path,
    parallel: usize,
    solver: Option<&str>,
) -> Result<Outcome> {
    let solver = solver.unwrap_or(if spec.moduli_only {
        "static"
    } else {
        "explicit"
    });
    match solver {
        "explicit" => {}
        "static" if spec.moduli_only => {}
        "static" => anyhow::bail!(
            "--solver static: {} needs strengths, which only the explicit solver computes",
            spec.figure
        ),
        other => anyhow::bail!("--solver {other}: allowed values are \"static\", \"explicit\""),
    }
    let (preset, preset_path) = Preset::load(spec.figure, preset_name)?;
    std::fs::create_dir_all(out)?;
    let (results, wall) = common::sweep(&preset, out, parallel, &[format!("run.solver={solver}")])?;
    common::write_runs_csv(&out.join("data.csv"), &results)?;
    let points = common::relative_by_porosity(&results, spec.field);

    let mut fits = Vec::new();
    let mut fit_failures = Vec::new();
    for law in spec.laws {
        match common::fit_law(law.kind, &points, law.range.0, law.range.1, true) {
            Ok(f) => fits.push(Some(f)),
            Err(e) => {
                fit_failures.push(format!("{}: {e:#}", law.label()));
                fits.push(None);
            }
        }
    }
    let x: Vec<f64> = points.iter().map(|p| p.0).collect();
    let y: Vec<f64> = points.iter().map(|p| p.1).collect();
    let change = fit_change_point(
        &Law::normalised(LawKind::Power),
        &Law::normalised(LawKind::ShiftedPower),
        &x,
        &y,
        None,
        &FitOptions {
            log_space: true,
            ..FitOptions::default()
        },
    )
    .ok();

    let mut fits_json = serde_json::Map::new();
    for (law, fit) in spec.laws.iter().zip(&fits) {
        let paper: serde_json::Map<String, Value> = law
            .paper
            .iter()
            .map(|(n, v)| (n.to_string(), json!(v)))
            .collect();
        fits_json.insert(
            law.key.into(),
            json!({"law": law.kind.name(), "range": [law.range.0, law.range.1], "ours": fit.as_ref().map(common::fit_json), "paper": paper}),
        );
    }
    let json = json!({
        "figure": spec.figure,
        "quantity": spec.symbol,
        "preset": preset_name,
        "solver": solver,
        "normalisation": "reference = the solid brick of the same size (same preset)",
        "log_space": true,
        "fits": fits_json,
        "fit_failures": fit_failures,
        "change_point": change.as_ref().map(|c| json!({"below": "power", "above": "shifted-power",
            "c_star": c.c_star, "c_star_stderr": c.c_star_stderr, "interval": [c.interval.0, c.interval.1]})),
        "points": points.iter().map(|p| json!({"porosity": p.0, "mean": p.1, "sd": p.2, "n": p.3})).collect::<Vec<_>>(),
        "sweep_wall_s": wall,
    });
    std::fs::write(out.join("fits.json"), serde_json::to_string_pretty(&json)?)?;

    let data = PlotData {
        figure: spec.figure.into(),
        preset: preset_name.into(),
        points: points.clone(),
        fits: fits
            .iter()
            .map(|f| f.as_ref().map(|f| f.params.clone()))
            .collect(),
    };
    replot::write(
        out,
        spec.figure,
        replot::source(&format!("reproduce-{} --preset {preset_name}", spec.figure)),
        replot::PlotData::Porosity(data),
    )?;

    let mut md = String::new();
    writeln!(md, "# {} reproduction\n", spec.title)?;
    writeln!(
        md,
        "Preset `{preset_name}` (`configs/repro/{}`): {}\n",
        preset_path
            .file_name()
            .unwrap_or_default()
            .to_string_lossy(),
        preset.description
    )?;
    writeln!(
        md,
        "Seeds {:?}; {}.\n",
        preset.seeds,
        common::cost_line(&results, wall)
    )?;
    let solver_text = if solver == "static" {
        "quasi-static elastic solve (`run.solver = \"static\"`, mca-core `solve_modulus`; `--solver explicit` for the dynamic path)"
    } else {
        "explicit dynamics (mca-core `run_compression`)"
    };
    writeln!(
        md,
        "Solver: {solver_text}. Reference = the solid brick of the same size. Fits of the means in log space (the paper plots log {}).\n",
        spec.symbol
    )?;
    writeln!(
        md,
        "| parameter | paper | ours ± stderr | ratio |\n| --- | --- | --- | --- |"
    )?;
    for (law, fit) in spec.laws.iter().zip(&fits) {
        writeln!(md, "| **{}** | | | |", law.label())?;
        match fit {
            Some(f) => md.push_str(&common::table_rows(f, law.paper)),
            None => md.push_str("| (fit failed, see fits.json) | | | |\n"),
        }
    }
    if let Some(c) = &change {
        writeln!(
            md,
            "| **change point C*** (Eq. 15 below, Eq. 16 above) | ≈ 0.20 (fcc site percolation 0.1992) | {:.3} ± {:.3} | {:.3} |",
            c.c_star,
            c.c_star_stderr,
            c.c_star / 0.19923517
        )?;
    }
    let paper_curve: Vec<f64> = spec.laws[0].paper.iter().map(|p| p.1).collect();
    writeln!(
        md,
        "\n## Points\n\nBeside the paper's {} curve (Cmax {}, m {}); the deviation is ours over the paper's.\n\n| C | {} mean | sd | n | paper {} | deviation |\n| --- | --- | --- | --- | --- | --- |",
        spec.laws[0].label(),
        paper_curve[0],
        paper_curve[1],
        spec.symbol,
        spec.laws[0].label()
    )?;
    for p in &points {
        let paper = Law::normalised(spec.laws[0].kind).value(p.0, &paper_curve);
        writeln!(
            md,
            "| {:.3} | {:.4} | {:.4} | {} | {paper:.4} | {:+.1} % |",
            p.0,
            p.1,
            p.2,
            p.3,
            100.0 * (p.1 / paper - 1.0)
        )?;
    }
    if !spec.moduli_only {
        md.push_str(&peak_table(&results));
    }
    let slopes = local_slopes(&points);
    if !slopes.is_empty() {
        writeln!(
            md,
            "\n## Local slope\n\nd ln({})/dC between neighbouring porosities (the difference of the mean logarithms over ΔC; the error is the standard error of the two means, propagated), beside the paper's {}, whose slope is −m/(Cmax − C). A change of law at a percolation threshold would show as a step in this slope.\n\n| C (midpoint) | slope | ± | paper |\n| --- | --- | --- | --- |",
            spec.symbol,
            spec.laws[0].label()
        )?;
        let (cmax, m) = (paper_curve[0], paper_curve[1]);
        for &(c, slope, err) in &slopes {
            writeln!(
                md,
                "| {c:.3} | {slope:.2} | {err:.2} | {:.2} |",
                -m / (cmax - c)
            )?;
        }
        writeln!(md, "\n![local slope]({}_slope.png)", spec.figure)?;
    }
    md.push_str(&crate::percolation_table(&results));
    writeln!(md, "\n![{}]({}.png)", spec.title, spec.figure)?;
    common::write_report(out, &md)?;
    if preset_name != "quick" && preset_name != "smoke" {
        publish(out, spec.figure, preset_name, &md)?;
    }
    Ok(Outcome { points, fits })
}

/// (C midpoint, d ln y/dC, standard error) between neighbouring points with a positive mean.
fn local_slopes(points: &[(f64, f64, f64, usize)]) -> Vec<(f64, f64, f64)> {
    points
        .windows(2)
        .filter(|w| w[0].1 > 0.0 && w[1].1 > 0.0 && w[1].0 > w[0].0)
        .map(|w| {
            let (a, b) = (w[0], w[1]);
            let dc = b.0 - a.0;
            // standard error of ln(mean): sd / (mean √n)
            let se = |p: (f64, f64, f64, usize)| p.2 / (p.1 * (p.3.max(1) as f64).sqrt());
            (
                0.5 * (a.0 + b.0),
                (b.1.ln() - a.1.ln()) / dc,
                (se(a).powi(2) + se(b).powi(2)).sqrt() / dc,
            )
        })
        .collect()
}

/// How many strength runs per porosity ended without passing their peak (cut by
/// `max_strain` or `max_steps` on a rising or flat branch): their strength is a lower bound.
fn peak_table(results: &[SweepResult]) -> String {
    let mut groups: std::collections::BTreeMap<u64, (usize, usize)> = Default::default();
    for r in results.iter().filter_map(SweepResult::complete) {
        let c = r.sample.porosity_target;
        let g = groups.entry((c * 1e6).round() as u64).or_default();
        g.0 += 1;
        if r.peak_passed != Some(true) {
            g.1 += 1;
        }
    }
    let cut: usize = groups.values().map(|g| g.1).sum();
    let mut s = format!(
        "\n## Peaks\n\n{cut} of {} runs ended without passing their peak (the strength of such a run is the stress where it stopped, a lower bound).\n\n| C | runs | peak not passed |\n| --- | --- | --- |\n",
        groups.values().map(|g| g.0).sum::<usize>()
    );
    for (c, (n, k)) in groups {
        s.push_str(&format!("| {:.3} | {n} | {k} |\n", c as f64 / 1e6));
    }
    s
}

/// Copies a paper-preset report, its pictures and their data into docs/reports/ (as
/// `<figure>-<preset>.md`, pictures `<preset>_<name>` in docs/reports/img/, data in
/// docs/reports/data/), so that the paper-protocol results are part of the documentation.
fn publish(out: &Path, figure: &str, preset: &str, md: &str) -> Result<()> {
    let docs = common::reports_dir();
    let mut text = md.to_string();
    replot::publish(out, |name| format!("{preset}_{name}"), &mut text)?;
    let command = format!("cargo xtask reproduce-{figure} --preset {preset}");
    let text = format!("<!-- generated by `{command}`; do not edit -->\n{text}");
    let path = docs.join(format!("{figure}-{preset}.md"));
    std::fs::write(&path, text)?;
    eprintln!("wrote {}", path.display());
    Ok(())
}

/// What a porosity figure plots: the relative values per porosity and the fitted laws.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlotData {
    /// "fig9" or "fig10": which `FigureSpec` (quantity, laws, the paper's parameters).
    pub figure: String,
    pub preset: String,
    /// (C, mean, sd, n) of the value relative to the solid brick of the same size.
    pub points: Vec<(f64, f64, f64, usize)>,
    /// The fitted parameters of each of the figure's laws, in the order of `FigureSpec::laws`
    /// and of mca-fit's parameter names; None where the fit failed.
    pub fits: Vec<Option<Vec<f64>>>,
}

pub fn spec_of(figure: &str) -> Result<&'static FigureSpec> {
    [&FIG9, &FIG10]
        .into_iter()
        .find(|s| s.figure == figure)
        .with_context(|| format!("no porosity figure `{figure}` (fig9, fig10)"))
}

/// The figure (ln of the relative value against C, with the fits and the paper's first law)
/// and its local-slope figure (suffix `_slope`, when there are two porosities or more).
pub fn figures(data: &PlotData) -> Result<Vec<(String, Figure)>> {
    let spec = spec_of(&data.figure)?;
    let preset = &data.preset;
    let points = &data.points;
    let max_c = points.iter().map(|p| p.0).fold(0.0, f64::max);
    let ln = |v: f64| v.ln();
    let mut series = vec![Series::markers(
        "MCA (mean ± sd over seeds)",
        points
            .iter()
            .map(|p| {
                (
                    p.0,
                    ln(p.1),
                    if p.1 > p.2 {
                        ln(p.1) - ln(p.1 - p.2)
                    } else {
                        0.0
                    },
                )
            })
            .collect(),
        PALETTE[0],
    )];
    for (k, (law, fit)) in spec.laws.iter().zip(&data.fits).enumerate() {
        if let Some(p) = fit {
            let (kind, p) = (law.kind, p.clone());
            // the label names the range the curve is drawn over: the fit range within the data
            let drawn = (law.range.0, law.range.1.min(max_c));
            let curve = Series::curve(
                format!("{} fit, {}", law.name, range_text(drawn)),
                move |c| ln(Law::normalised(kind).value(c, &p)),
                drawn.0,
                drawn.1,
                PALETTE[1 + k % 3],
            );
            // the fits follow the same points, so they overlap where their ranges do: the
            // first wide and underneath, the third dashed, and each keeps showing
            series.push(match k {
                0 => curve.width(2.5).layer(-1),
                2 => curve.dashed(),
                _ => curve,
            });
        }
    }
    let first = &spec.laws[0];
    let paper: Vec<f64> = first.paper.iter().map(|p| p.1).collect();
    let (cmax, m) = (paper[0], paper[1]);
    let kind = first.kind;
    // the paper's curve over all the data, beyond its own fit range (`first.range`)
    let drawn = (0.0, max_c);
    series.push(
        Series::curve(
            format!("paper {}, {}", first.name, range_text(drawn)),
            move |c| ln(Law::normalised(kind).value(c, &paper)),
            drawn.0,
            drawn.1,
            PALETTE[4],
        )
        .dotted()
        .width(1.75),
    );
    let mut figures = vec![(
        String::new(),
        Figure {
            title: format!("{} ({preset} preset)", spec.title),
            x_label: "porosity C".into(),
            y_label: format!("ln({})", spec.symbol),
            series,
        },
    )];
    let slopes = local_slopes(points);
    if !slopes.is_empty() {
        let max_mid = slopes.iter().map(|s| s.0).fold(0.0, f64::max);
        let drawn = (0.0, max_mid);
        figures.push((
            "_slope".into(),
            Figure {
                title: format!("{}: local slope ({preset} preset)", spec.title),
                x_label: "porosity C".into(),
                y_label: format!("d ln({})/dC", spec.symbol),
                series: vec![
                    Series::markers("MCA (± standard error)", slopes, PALETTE[0]),
                    Series::curve(
                        format!("paper {}, {}", first.name, range_text(drawn)),
                        move |c| -m / (cmax - c),
                        drawn.0,
                        drawn.1,
                        PALETTE[4],
                    )
                    .dotted()
                    .width(1.75),
                ],
            },
        ));
    }
    Ok(figures)
}
