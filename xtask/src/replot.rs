//! `cargo xtask replot`: redraws the published figures (docs/reports/img/) from the data they
//! plot (docs/reports/data/*.plot.json), in seconds and without a simulation. Every command
//! that draws a figure writes the figure's data beside it as `<stem>.plot.json`, and the
//! commands that publish figures copy that file to docs/reports/data/; a change of how the
//! figures look then needs no rerun of the studies behind them.
//!
//! A data file holds what is plotted (points, fitted parameters, diagrams), not how: labels,
//! colours and layout come from the figure code of each command, the same code the command
//! itself draws with.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};

use crate::plot::{Figure, PALETTE, Series, save};
use crate::{common, fig6, fig7, fig11, porosity_figure, tradeoff};

/// A figure's data file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlotFile {
    /// What produced the data: the command, revision and machine, or the report it was read
    /// from.
    pub source: String,
    pub plot: PlotData,
}

/// The data of one figure or of a set of figures drawn together.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum PlotData {
    /// Figs. 9 and 10 with their local-slope figures.
    Porosity(porosity_figure::PlotData),
    /// Fig. 11: modulus and strength on linear axes.
    Fig11(fig11::PlotData),
    /// Fig. 7: deviation of single samples against base size.
    SizeDeviation(fig7::PlotData),
    /// Loading diagrams (Fig. 8, the brittle study).
    Diagrams(Diagrams),
    /// Figs. 5–6: broken pairs after the peak.
    Cracks(fig6::PlotData),
    /// The speed–accuracy Pareto plots.
    Tradeoff(tradeoff::PlotData),
}

impl PlotData {
    /// The figures, each with the suffix of its file stem (`""`, `"_slope"`, …).
    pub fn figures(&self) -> Result<Vec<(String, Figure)>> {
        match self {
            PlotData::Porosity(d) => porosity_figure::figures(d),
            PlotData::Fig11(d) => Ok(vec![(String::new(), fig11::figure(d))]),
            PlotData::SizeDeviation(d) => Ok(vec![(String::new(), fig7::figure(d))]),
            PlotData::Diagrams(d) => Ok(vec![(String::new(), d.figure())]),
            PlotData::Cracks(d) => Ok(fig6::figures(d)),
            PlotData::Tradeoff(d) => Ok(tradeoff::figures(d)),
        }
    }
}

/// Loading diagrams σ(ε), one per porosity.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Diagrams {
    pub title: String,
    pub curves: Vec<Diagram>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Diagram {
    pub porosity: f64,
    /// (strain in %, stress in MPa).
    pub points: Vec<(f64, f64)>,
}

impl Diagram {
    /// A diagram from (strain, stress in Pa), as `common::read_diagram` reads it.
    pub fn from_si(porosity: f64, rows: &[(f64, f64)]) -> Diagram {
        Diagram {
            porosity,
            points: rows
                .iter()
                .map(|&(strain, stress)| (rounded(100.0 * strain), rounded(stress / 1e6)))
                .collect(),
        }
    }
}

impl Diagrams {
    pub fn figure(&self) -> Figure {
        Figure {
            title: self.title.clone(),
            x_label: "strain ε (%)".into(),
            y_label: "stress σ (MPa)".into(),
            series: self
                .curves
                .iter()
                .enumerate()
                .map(|(k, d)| {
                    Series::polyline(
                        format!("C = {:.0} %", 100.0 * d.porosity),
                        d.points.clone(),
                        PALETTE[k % PALETTE.len()],
                    )
                })
                .collect(),
        }
    }
}

/// `v` to 7 significant digits: far below what a figure resolves, and it keeps the data files
/// of long diagrams small.
pub fn rounded(v: f64) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    format!("{v:.6e}").parse().unwrap_or(v)
}

/// The source line of data written by `command` now.
pub fn source(command: &str) -> String {
    format!("`cargo xtask {command}` ({})", common::provenance())
}

/// Writes `<dir>/<stem>.plot.json` and draws its figures as `<dir>/<stem><suffix>.png` and
/// `.svg`.
pub fn write(dir: &Path, stem: &str, source: String, plot: PlotData) -> Result<()> {
    let file = PlotFile { source, plot };
    let path = dir.join(format!("{stem}.plot.json"));
    std::fs::write(
        &path,
        one_line_leaves(&serde_json::to_string_pretty(&file)?),
    )
    .with_context(|| format!("writing {}", path.display()))?;
    for (suffix, fig) in file.plot.figures()? {
        save(&fig, &dir.join(format!("{stem}{suffix}")))?;
    }
    Ok(())
}

/// Pretty JSON with every array of plain values on one line: a point is one line, so long
/// diagrams stay readable and small.
fn one_line_leaves(pretty: &str) -> String {
    let lines: Vec<&str> = pretty.lines().collect();
    let mut out = String::with_capacity(pretty.len());
    let mut i = 0;
    while i < lines.len() {
        let line = lines[i];
        if line.ends_with('[') {
            let mut items = Vec::new();
            let mut j = i + 1;
            while j < lines.len() {
                let t = lines[j].trim();
                if t.starts_with(']') || t.ends_with('[') || t.ends_with('{') {
                    break;
                }
                items.push(t.trim_end_matches(','));
                j += 1;
            }
            if j < lines.len() && lines[j].trim().starts_with(']') && !items.is_empty() {
                out.push_str(line);
                out.push_str(&items.join(", "));
                out.push_str(lines[j].trim());
                out.push('\n');
                i = j + 1;
                continue;
            }
        }
        out.push_str(line);
        out.push('\n');
        i += 1;
    }
    out
}

pub fn read(path: &Path) -> Result<PlotFile> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))
}

/// The data files of `dir`, sorted, with their stems.
pub fn data_files(dir: &Path) -> Result<Vec<(String, PathBuf)>> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).with_context(|| format!("listing {}", dir.display()))? {
        let path = entry?.path();
        let name = path
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned();
        if let Some(stem) = name.strip_suffix(".plot.json") {
            files.push((stem.to_string(), path));
        }
    }
    files.sort();
    Ok(files)
}

/// Copies the figures of `dir` (those its data files draw: stale pictures of older runs stay
/// behind) to docs/reports/img/ and their data to docs/reports/data/, each stem renamed by
/// `rename`, and points the report's image links at the copies.
pub fn publish(dir: &Path, rename: impl Fn(&str) -> String, report: &mut String) -> Result<()> {
    let docs = common::reports_dir();
    let (img, data) = (docs.join("img"), docs.join("data"));
    std::fs::create_dir_all(&img)?;
    std::fs::create_dir_all(&data)?;
    for (stem, path) in data_files(dir)? {
        std::fs::copy(&path, data.join(format!("{}.plot.json", rename(&stem))))?;
        for (suffix, _) in read(&path)?.plot.figures()? {
            let (from, to) = (
                format!("{stem}{suffix}"),
                rename(&format!("{stem}{suffix}")),
            );
            for ext in ["png", "svg"] {
                std::fs::copy(
                    dir.join(format!("{from}.{ext}")),
                    img.join(format!("{to}.{ext}")),
                )
                .with_context(|| format!("copying {from}.{ext} from {}", dir.display()))?;
            }
            *report = report.replace(&format!("]({from}.png)"), &format!("](img/{to}.png)"));
        }
    }
    Ok(())
}

/// Redraws every figure of the data files in `data_dir` into `img_dir`.
pub fn run(data_dir: &Path, img_dir: &Path) -> Result<()> {
    std::fs::create_dir_all(img_dir)?;
    let files = data_files(data_dir)?;
    let mut n = 0;
    for (stem, path) in &files {
        for (suffix, fig) in read(path)?.plot.figures()? {
            let out = img_dir.join(format!("{stem}{suffix}"));
            save(&fig, &out)?;
            eprintln!("drew {}.png and .svg", out.display());
            n += 1;
        }
    }
    eprintln!(
        "redrew {n} figures from {} data files in {}",
        files.len(),
        data_dir.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every data file in docs/reports/data/ parses and draws pictures that are published, and
    /// every published picture is drawn by one.
    #[test]
    fn published_figures_and_their_data_match() {
        let docs = common::reports_dir();
        let mut drawn = std::collections::BTreeSet::new();
        for (stem, path) in data_files(&docs.join("data")).unwrap() {
            for (suffix, fig) in read(&path).unwrap().plot.figures().unwrap() {
                assert!(!fig.series.is_empty(), "{stem}{suffix}: no series");
                for ext in ["png", "svg"] {
                    let name = format!("{stem}{suffix}.{ext}");
                    assert!(
                        docs.join("img").join(&name).exists(),
                        "{name} not published"
                    );
                }
                drawn.insert(format!("{stem}{suffix}.png"));
            }
        }
        for entry in std::fs::read_dir(docs.join("img")).unwrap() {
            let name = entry.unwrap().file_name().to_string_lossy().into_owned();
            // the 3D crack views are ParaView renderings of the VTK states that
            // `cargo xtask reproduce-fig6` writes (xtask/paraview/render_cracks.py), not plots
            // of stored data: that command redraws them
            let rendered_3d = name.starts_with("fig6_") && name.ends_with("_3d.png");
            if name.ends_with(".png") && !rendered_3d {
                assert!(
                    drawn.contains(&name),
                    "{name}: no data file in docs/reports/data draws it"
                );
            }
        }
    }

    #[test]
    fn plain_arrays_go_on_one_line() {
        let v = serde_json::json!({"a": [[1.5, 2], [3, 4]], "b": "x", "c": [], "d": [{"e": [1]}]});
        let text = one_line_leaves(&serde_json::to_string_pretty(&v).unwrap());
        assert!(text.contains("    [1.5, 2],\n    [3, 4]\n"), "{text}");
        assert!(text.contains("\"e\": [1]"), "{text}");
        let back: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(back, v);
    }

    #[test]
    fn rounding_keeps_seven_digits() {
        assert_eq!(rounded(2.5123456789), 2.512346);
        assert_eq!(rounded(-1234.56789e3), -1234568.0);
        assert_eq!(rounded(0.0), 0.0);
    }
}
