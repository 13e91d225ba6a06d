//! `cargo xtask reproduce-fig6`: crack pictures (the paper's Figs. 5 and 6). For porosity 0, 10,
//! 30 and 50 % one brick is loaded until its first pairs break; that state is written as a VTK
//! file (ParaView: threshold `pair_state` = 0 shows the unlinked pairs) and the run continues
//! to just past the peak, where a second VTK file and a picture of the broken pairs (x–z
//! projection of their midpoints) are written.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use mca_cli::job::Job;
use mca_cli::output::snapshot::write_state_vtu;
use mca_core::{Control, Observer, PairState, Progress, State};
use serde::{Deserialize, Serialize};

use crate::common::{self, Preset};
use crate::plot::{Figure, PALETTE, Series};
use crate::replot;

/// Writes the first-crack state once, then lets the run go on.
struct FirstCrack<'a> {
    path: std::path::PathBuf,
    reference: &'a [[f64; 3]],
    at_strain: Option<f64>,
    error: Option<std::io::Error>,
}

impl Observer for FirstCrack<'_> {
    fn progress(&mut self, p: &Progress, state: &State) -> Control {
        if self.at_strain.is_none() && p.broken_pairs > 0 {
            self.at_strain = Some(p.strain);
            if let Err(e) = write_state_vtu(&self.path, state, self.reference) {
                self.error = Some(e);
                return Control::Stop;
            }
        }
        Control::Continue
    }
}

pub fn run(preset_name: &str, out: &Path) -> Result<()> {
    let (preset, _) = Preset::load("fig6", preset_name)?;
    std::fs::create_dir_all(out)?;
    let base = preset.base_scene()?;
    let mut md = String::from("# Figs. 5–6 reproduction: crack patterns\n\n");
    writeln!(
        md,
        "Preset `{preset_name}`: {}; {}.\n",
        preset.description,
        common::provenance()
    )?;
    writeln!(
        md,
        "| C | first break at strain (%) | broken pairs at the end | stop | files |\n| --- | --- | --- | --- | --- |"
    )?;
    let mut pictures = Vec::new();
    let mut renders: Vec<String> = Vec::new();
    for &c in &preset.porosities {
        let size = preset.size_for(c);
        let mut scene = base.clone();
        scene.apply_sets(&[
            format!("sample.base={}", size.base),
            format!("sample.height={}", size.height),
            format!("sample.porosity={c}"),
            format!("sample.seed={}", preset.seeds[0]),
        ])?;
        let mut job = Job::prepare(scene)?;
        // locate the first break to within 20 steps
        job.resolved.loading.progress_every_steps = 20;
        let sample = &job.sample;
        let tag = format!("c{:02}", (100.0 * c).round() as u32);
        let mut observer = FirstCrack {
            path: out.join(format!("{tag}_first_crack.vtu")),
            reference: &sample.positions,
            at_strain: None,
            error: None,
        };
        let run = job.compression()?;
        let mut state_at_end = None;
        struct Keep<'o, 'a>(&'o mut FirstCrack<'a>, &'o mut Option<State>);
        impl Observer for Keep<'_, '_> {
            fn progress(&mut self, p: &Progress, s: &State) -> Control {
                self.0.progress(p, s)
            }
            fn finished(&mut self, s: &State) {
                *self.1 = Some(s.clone());
            }
        }
        let report = run.run(&mut Keep(&mut observer, &mut state_at_end));
        if let Some(e) = observer.error.take() {
            return Err(e).context("writing the first-crack snapshot");
        }
        let end = state_at_end.context("the run reports its final state")?;
        write_state_vtu(
            &out.join(format!("{tag}_after_peak.vtu")),
            &end,
            &sample.positions,
        )?;
        let rendered = [
            (format!("{tag}_first_crack.vtu"), "first crack"),
            (format!("{tag}_after_peak.vtu"), "after the peak"),
        ]
        .map(|(vtu, when)| {
            let png = format!("fig6_{}_3d.png", vtu.trim_end_matches(".vtu"));
            let title = format!("C = {:.0} %, {when}", 100.0 * c);
            render_3d(&out.join(&vtu), &out.join(&png), &title).map(|done| done.then_some(png))
        });
        let mut pictures_3d = Vec::new();
        for r in rendered {
            if let Some(png) = r? {
                pictures_3d.push(png);
            }
        }
        if !pictures_3d.is_empty() {
            renders.push(format!(
                "| {c:.2} | {} |",
                pictures_3d
                    .iter()
                    .map(|p| format!("![]({p})"))
                    .collect::<Vec<_>>()
                    .join(" | ")
            ));
        }
        let um = 1e6;
        let broken: Vec<(f64, f64)> = (0..end.n_pairs())
            .filter(|&p| end.pairs.state[p] != PairState::Bonded)
            .map(|p| {
                let (a, b) = (end.pairs.first[p] as usize, end.pairs.second[p] as usize);
                let m =
                    [0, 2].map(|k| 0.5 * (sample.positions[a][k] + sample.positions[b][k]) * um);
                (replot::rounded(m[0]), replot::rounded(m[1]))
            })
            .collect();
        let n_broken = broken.len();
        pictures.push(Picture {
            porosity: c,
            broken,
        });
        writeln!(
            md,
            "| {c:.2} | {} | {n_broken} | {:?} | `{tag}_first_crack.vtu`, `{tag}_after_peak.vtu`, ![](fig6_{tag}_cracks.png) |",
            observer
                .at_strain
                .map_or("no break".into(), |s| format!("{:.3}", 100.0 * s)),
            report.stop,
        )?;
    }
    if !renders.is_empty() {
        writeln!(
            md,
            "\n3D views (ParaView, `xtask/paraview/render_cracks.py`): the automata in their initial \
             places, faint grey, and the broken pairs as red tubes, at the first crack and after \
             the peak.\n\n| C | first crack | after the peak |\n| --- | --- | --- |"
        )?;
        for row in &renders {
            writeln!(md, "{row}")?;
        }
    }
    replot::write(
        out,
        "fig6",
        replot::source(&format!("reproduce-fig6 --preset {preset_name}")),
        replot::PlotData::Cracks(PlotData {
            preset: preset_name.into(),
            pictures,
        }),
    )?;
    common::write_report(out, &md)?;
    Ok(())
}

/// Renders `vtu` to `png` in 3D with ParaView's `pvpython` and the repository's script (under
/// `xvfb-run` when there is no display). Ok(false), with a one-time hint, when pvpython is not
/// installed: the VTK files are the primary output and are written either way.
fn render_3d(vtu: &Path, png: &Path, title: &str) -> Result<bool> {
    use std::process::{Command, Stdio};
    static HINTED: std::sync::Once = std::sync::Once::new();
    let found = |program: &str| {
        Command::new(program)
            .arg("--version")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok()
    };
    if !found("pvpython") {
        HINTED.call_once(|| {
            eprintln!(
                "fig6: pvpython (ParaView) not found, so no 3D pictures; the VTK files are \
                 written. Install it with `apt-get install paraview xvfb` (Debian) to render them."
            )
        });
        return Ok(false);
    }
    let script = common::workspace_root().join("xtask/paraview/render_cracks.py");
    let headless = std::env::var_os("DISPLAY").is_none() && found("xvfb-run");
    let mut cmd = if headless {
        let mut c = Command::new("xvfb-run");
        c.args(["-a", "pvpython"]);
        c
    } else {
        Command::new("pvpython")
    };
    let output = cmd
        .arg(&script)
        .arg(vtu)
        .arg(png)
        .arg(title)
        .output()
        .context("running pvpython")?;
    if !output.status.success() || !png.exists() {
        anyhow::bail!(
            "pvpython could not render {}: {}",
            vtu.display(),
            String::from_utf8_lossy(&output.stderr)
                .lines()
                .rev()
                .take(5)
                .collect::<Vec<_>>()
                .join(" / ")
        );
    }
    Ok(true)
}

/// What Figs. 5–6 plot: per porosity, the midpoints of the pairs broken after the peak.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlotData {
    pub preset: String,
    pub pictures: Vec<Picture>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Picture {
    pub porosity: f64,
    /// (x, z) in µm of each broken pair's midpoint in the reference configuration.
    pub broken: Vec<(f64, f64)>,
}

/// One picture per porosity, suffix `_c<percent>_cracks`.
pub fn figures(data: &PlotData) -> Vec<(String, Figure)> {
    data.pictures
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let fig = Figure {
                title: format!(
                    "broken pairs after the peak, C = {:.0} % (x–z projection)",
                    100.0 * p.porosity
                ),
                x_label: "x (µm)".into(),
                y_label: "z (µm)".into(),
                series: vec![Series::markers(
                    format!("{} unlinked pairs", p.broken.len()),
                    p.broken.iter().map(|&(x, z)| (x, z, 0.0)).collect(),
                    PALETTE[k % PALETTE.len()],
                )],
            };
            (
                format!("_c{:02}_cracks", (100.0 * p.porosity).round() as u32),
                fig,
            )
        })
        .collect()
}
