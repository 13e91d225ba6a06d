//! `cargo xtask reproduce-fig11`: E/E0 and σ/σ0 against porosity on linear axes, our fitted
//! curves beside the paper's (its Fig. 11 compares these with experimental ZrO2 data). It
//! reuses the sweeps of Figs. 9 and 10 (their result files are not recomputed).

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;
use mca_fit::{Law, LawKind, Model};
use serde::{Deserialize, Serialize};

use crate::common;
use crate::plot::{Figure, Marker, PALETTE, Series};
use crate::porosity_figure::{self, FIG9, FIG10};
use crate::replot;

/// The paper's Eq. 15 (Cmax, m) for the modulus (Fig. 9a) and the strength (Fig. 10a).
const PAPER_MODULUS: [f64; 2] = [0.7213, 1.9026];
const PAPER_STRENGTH: [f64; 2] = [0.7277, 1.9156];

/// `fig9_solver`: the solver of the Fig. 9 sweep (None: its default, static).
pub fn run(
    preset_name: &str,
    out: &Path,
    parallel: usize,
    fig9_solver: Option<&str>,
) -> Result<()> {
    std::fs::create_dir_all(out)?;
    let root = common::workspace_root().join("target/repro");
    let e = porosity_figure::run(
        &FIG9,
        preset_name,
        &root.join("fig9"),
        parallel,
        fig9_solver,
    )?;
    let s = porosity_figure::run(&FIG10, preset_name, &root.join("fig10"), parallel, None)?;
    let mut md = String::from(
        "# Fig. 11 reproduction: modulus and strength against porosity (linear axes)\n\n",
    );
    for (name, outcome, paper) in [("E/E0", &e, PAPER_MODULUS), ("σ/σ0", &s, PAPER_STRENGTH)] {
        if let Some(Some(f)) = outcome.fits.first() {
            writeln!(
                md,
                "- {name}: our Eq. 15 Cmax = {:.4} ± {:.4}, m = {:.4} ± {:.4}; paper Cmax = {}, m = {}",
                f.params[0], f.stderr[0], f.params[1], f.stderr[1], paper[0], paper[1]
            )?;
        }
    }
    let quantity = |o: &porosity_figure::Outcome| Quantity {
        points: o.points.clone(),
        eq15: o.fits.first().cloned().flatten().map(|f| f.params),
    };
    let data = PlotData {
        preset: preset_name.into(),
        modulus: quantity(&e),
        strength: quantity(&s),
    };
    replot::write(
        out,
        "fig11",
        replot::source(&format!("reproduce-fig11 --preset {preset_name}")),
        replot::PlotData::Fig11(data),
    )?;
    writeln!(
        md,
        "\nData and fits: `target/repro/fig9`, `target/repro/fig10`; {}.\n\n![Fig. 11](fig11.png)",
        common::provenance()
    )?;
    common::write_report(out, &md)?;
    Ok(())
}

/// What Fig. 11 plots: the points and Eq. 15 fits of Figs. 9 and 10.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlotData {
    pub preset: String,
    pub modulus: Quantity,
    pub strength: Quantity,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Quantity {
    /// (C, mean, sd, n) relative to the solid brick of the same size.
    pub points: Vec<(f64, f64, f64, usize)>,
    /// Our Eq. 15 fit (Cmax, m); None where it failed.
    pub eq15: Option<Vec<f64>>,
}

/// The two quantities in two colours, each as points, our fit (solid) and the paper's curve.
/// The paper's two curves lie within a line width of each other (Cmax 0.7213 and 0.7277, m
/// 1.9026 and 1.9156), so they differ in pattern and width as well: the modulus' wide and
/// dashed, drawn first, the strength's narrow and dotted on top of it; both stay visible where
/// they coincide.
pub fn figure(data: &PlotData) -> Figure {
    let eq15 = |p: Vec<f64>| move |c| Law::normalised(LawKind::Power).value(c, &p);
    let mut series = Vec::new();
    for (name, q, paper, color, marker) in [
        (
            "E/E0",
            &data.modulus,
            PAPER_MODULUS,
            PALETTE[0],
            Marker::Circle,
        ),
        (
            "σ/σ0",
            &data.strength,
            PAPER_STRENGTH,
            PALETTE[1],
            Marker::Square,
        ),
    ] {
        series.push(
            Series::markers(
                format!("{name} MCA (mean ± sd)"),
                q.points.iter().map(|p| (p.0, p.1, p.2)).collect(),
                color,
            )
            .shape(marker),
        );
        if let Some(p) = &q.eq15 {
            series.push(Series::curve(
                format!("{name} our Eq. 15 fit"),
                eq15(p.clone()),
                0.0,
                0.65,
                color,
            ));
        }
        let paper_curve = Series::curve(
            format!("{name} paper Eq. 15"),
            eq15(paper.to_vec()),
            0.0,
            0.65,
            color,
        );
        series.push(if name == "E/E0" {
            paper_curve.dashed().width(2.5).layer(-2)
        } else {
            paper_curve.dotted().width(1.5).layer(-1)
        });
    }
    Figure {
        title: format!("Fig. 11: E/E0 and σ/σ0 ({} preset)", data.preset),
        x_label: "porosity C".into(),
        y_label: "relative value".into(),
        series,
    }
}
