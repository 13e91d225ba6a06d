//! `cargo xtask reproduce-fig8`: loading diagrams σ(ε) of samples with porosity 0, 10, …, 50 %
//! (the paper's Fig. 8), from one seed per porosity, with E_eff, strength and the post-peak
//! behaviour of each in the report.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;
use mca_cli::job::RunSummary;

use crate::common::{self, Preset};
use crate::replot::{self, Diagram, Diagrams};

pub fn run(preset_name: &str, out: &Path, parallel: usize) -> Result<()> {
    let (preset, preset_path) = Preset::load("fig8", preset_name)?;
    std::fs::create_dir_all(out)?;
    let (results, wall) = common::sweep(&preset, out, parallel, &[])?;
    common::write_runs_csv(&out.join("data.csv"), &results)?;
    let mut curves = Vec::new();
    let mut md = String::new();
    writeln!(md, "# Fig. 8 reproduction: loading diagrams\n")?;
    writeln!(
        md,
        "Preset `{preset_name}` (`configs/repro/{}`): {}\n",
        preset_path
            .file_name()
            .unwrap_or_default()
            .to_string_lossy(),
        preset.description
    )?;
    writeln!(md, "{}.\n", common::cost_line(&results, wall))?;
    let mut sorted: Vec<(&str, &RunSummary)> = results
        .iter()
        .filter_map(|r| Some((r.run_id.as_str(), r.complete()?)))
        .collect();
    sorted.sort_by(|a, b| a.1.porosity.total_cmp(&b.1.porosity));
    // a preset with several brick sizes or with the new-contact search says so per row
    let sized = preset.sizes.len() > 1;
    let new_pairs = |r: &RunSummary| {
        r.explicit
            .as_ref()
            .and_then(|e| e.new_contacts)
            .map(|n| n.pairs_added)
    };
    let contacts = sorted.iter().any(|(_, r)| new_pairs(r).is_some());
    if contacts {
        writeln!(
            md,
            "The runs form new contacts (`engine.new_contacts`, docs/model.md \"New contacts\"): \
             automata that were not neighbours get an unlinked pair when they come within d, so \
             crack faces and fragments resist overlap after the peak (docs/reports/\
             brittle-new-contacts.md and brittle-new-contacts-low.md: without them the 40 µm \
             diagrams drop sharply at every porosity). \"new pairs\" is the number the searches \
             added. The paper describes \"rapid propagation of the main crack and a sharp drop\" \
             for C ≤ 30 % and its absence above 40 %; we read the sharp drop as a fall below half \
             the peak within 1 % strain after it.\n"
        )?;
    }
    if sized {
        writeln!(
            md,
            "Each porosity runs at its representative size (the preset's `[[sizes]]`); the solid \
             bricks of the larger sizes are those sizes' references (E0, σ0), and the paper's \
             solid diagram is the one of the smallest size.\n"
        )?;
    }
    writeln!(
        md,
        "| C |{} E_eff (GPa) | strength (MPa) | strain at peak (%) | strain from peak to half the peak (%) | final stress / peak | broken pairs |{} stop |\n| --- |{} --- | --- | --- | --- | --- | --- |{} --- |",
        if sized { " base (d) |" } else { "" },
        if contacts { " new pairs |" } else { "" },
        if sized { " --- |" } else { "" },
        if contacts { " --- |" } else { "" },
    )?;
    for &(id, r) in &sorted {
        let diagram = common::read_diagram(out, id)?;
        let to_half = common::strain_to_half_peak(&diagram)
            .map_or("never".to_string(), |d| format!("{:.3}", 100.0 * d));
        let rows: Vec<(f64, f64)> = diagram
            .iter()
            .map(|&(strain, stress)| (100.0 * strain, stress / 1e6))
            .collect();
        let c = r.sample.porosity_target;
        let last = rows.last().map_or(f64::NAN, |p| p.1);
        let peak = r.strength_pa / 1e6;
        writeln!(
            md,
            "| {c:.2} |{} {:.2} | {peak:.0} | {:.3} | {to_half} | {:.2} | {} |{} {} |",
            if sized {
                format!(" {} |", r.sample.base)
            } else {
                String::new()
            },
            r.e_eff_pa / 1e9,
            100.0 * r.strain_at_peak,
            last / peak,
            r.broken_pairs(),
            if contacts {
                format!(" {} |", new_pairs(r).map_or("–".into(), |n| n.to_string()))
            } else {
                String::new()
            },
            r.stop_reason
        )?;
        curves.push(Diagram::from_si(c, &diagram));
    }
    replot::write(
        out,
        "fig8",
        replot::source(&format!("reproduce-fig8 --preset {preset_name}")),
        replot::PlotData::Diagrams(Diagrams {
            title: format!("Fig. 8: loading diagrams ({preset_name} preset)"),
            curves,
        }),
    )?;
    writeln!(md, "\n![Fig. 8](fig8.png)")?;
    common::write_report(out, &md)?;
    if preset_name == "paper" {
        let mut md = md.clone();
        replot::publish(out, |name| format!("paper_{name}"), &mut md)?;
        let text = format!(
            "<!-- generated by `cargo xtask reproduce-fig8 --preset paper`; do not edit -->\n{md}"
        );
        std::fs::write(common::reports_dir().join("fig8-paper.md"), text)?;
        eprintln!("wrote docs/reports/fig8-paper.md");
    }
    Ok(())
}
