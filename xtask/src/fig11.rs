//! `cargo xtask reproduce-fig11`: E/E0 and σ/σ0 against porosity on linear axes, our fitted
//! curves beside the paper's (its Fig. 11 compares these with experimental ZrO2 data). It
//! reuses the sweeps of Figs. 9 and 10 (their result files are not recomputed).

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;
use mca_fit::{Law, LawKind, Model};

use crate::common;
use crate::plot::{Figure, PALETTE, Series, save};
use crate::porosity_figure::{self, FIG9, FIG10};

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
    let mut series = Vec::new();
    let mut md = String::from(
        "# Fig. 11 reproduction: modulus and strength against porosity (linear axes)\n\n",
    );
    for (k, (name, outcome, paper)) in [
        ("E/E0", &e, [0.7213, 1.9026]),
        ("σ/σ0", &s, [0.7277, 1.9156]),
    ]
    .into_iter()
    .enumerate()
    {
        series.push(Series::markers(
            format!("{name} MCA"),
            outcome.points.iter().map(|p| (p.0, p.1, p.2)).collect(),
            PALETTE[2 * k],
        ));
        if let Some(Some(f)) = outcome.fits.first() {
            let p = f.params.clone();
            series.push(Series::curve(
                format!("{name} our Eq. 15"),
                move |c| Law::normalised(LawKind::Power).value(c, &p),
                0.0,
                0.65,
                PALETTE[2 * k],
            ));
            writeln!(
                md,
                "- {name}: our Eq. 15 Cmax = {:.4} ± {:.4}, m = {:.4} ± {:.4}; paper Cmax = {}, m = {}",
                f.params[0], f.stderr[0], f.params[1], f.stderr[1], paper[0], paper[1]
            )?;
        }
        series.push(
            Series::curve(
                format!("{name} paper Eq. 15"),
                move |c| Law::normalised(LawKind::Power).value(c, &paper),
                0.0,
                0.65,
                PALETTE[2 * k + 1],
            )
            .dashed(),
        );
    }
    save(
        &Figure {
            title: format!("Fig. 11: E/E0 and σ/σ0 ({preset_name} preset)"),
            x_label: "porosity C".into(),
            y_label: "relative value".into(),
            series,
        },
        &out.join("fig11"),
    )?;
    writeln!(
        md,
        "\nData and fits: `target/repro/fig9`, `target/repro/fig10`; {}.\n\n![Fig. 11](fig11.png)",
        common::provenance()
    )?;
    common::write_report(out, &md)?;
    Ok(())
}
