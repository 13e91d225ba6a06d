//! What the reproductions share: presets (`configs/repro/*.toml`), running a porosity sweep
//! through `mca_cli::sweep`, per-porosity statistics, fits with mca-fit, and the report's
//! provenance (git revision, machine, threads, wall time).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use mca_cli::job::RunSummary;
use mca_cli::output::checkpoint::CheckpointEvery;
use mca_cli::scene::Scene;
use mca_cli::sweep::{RunSpec, SweepOptions, SweepResult, run_sweep};
use mca_fit::{FitOptions, FitReport, Law, LawKind};
use serde::Deserialize;
use serde_json::Value;

pub fn workspace_root() -> PathBuf {
    // found at run time from the current directory, never from a path fixed at compile time:
    // an xtask binary built in one clone (a shared CARGO_TARGET_DIR) must read the presets of,
    // and write its results into, the clone it is run in
    static ROOT: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    ROOT.get_or_init(|| {
        let cwd = std::env::current_dir().unwrap_or_else(|_| PathBuf::from("."));
        find_workspace_root(&cwd).unwrap_or_else(|| {
            eprintln!(
                "error: {} is not inside an mca checkout (no Cargo.toml with [workspace] and an \
                 xtask/ directory above it): run cargo xtask from the repository",
                cwd.display()
            );
            std::process::exit(2)
        })
    })
    .clone()
}

/// The nearest directory at or above `start` holding the mca workspace: a `Cargo.toml` with
/// a `[workspace]` table and the `xtask/` crate.
pub fn find_workspace_root(start: &Path) -> Option<PathBuf> {
    start
        .ancestors()
        .find(|dir| {
            dir.join("xtask/Cargo.toml").is_file()
                && std::fs::read_to_string(dir.join("Cargo.toml"))
                    .is_ok_and(|t| t.lines().any(|l| l.trim() == "[workspace]"))
        })
        .map(Path::to_path_buf)
}

/// Where generated reports go: docs/reports/ (docs/ itself holds the documentation written by
/// hand), each report headed by the command that regenerates it.
pub fn reports_dir() -> PathBuf {
    workspace_root().join("docs/reports")
}

/// A representative sample size for porosities up to `max_porosity`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SizeRule {
    pub max_porosity: f64,
    pub base: f64,
    pub height: f64,
}

/// A porosity-sweep preset.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Preset {
    pub description: String,
    pub porosities: Vec<f64>,
    pub seeds: Vec<u64>,
    pub sizes: Vec<SizeRule>,
    /// The base scene (same sections as a scene file).
    pub scene: toml::Table,
}

impl Preset {
    pub fn load(figure: &str, preset: &str) -> Result<(Preset, PathBuf)> {
        let path = workspace_root()
            .join("configs/repro")
            .join(format!("{figure}-{preset}.toml"));
        let text = std::fs::read_to_string(&path).with_context(|| {
            format!(
                "preset `{preset}` of {figure}: cannot read {}",
                path.display()
            )
        })?;
        let p: Preset =
            toml::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
        if p.sizes.is_empty() || p.seeds.is_empty() || p.porosities.is_empty() {
            bail!(
                "{}: porosities, seeds and sizes must be non-empty",
                path.display()
            );
        }
        Ok((p, path))
    }

    pub fn size_for(&self, porosity: f64) -> &SizeRule {
        self.sizes
            .iter()
            .find(|s| porosity <= s.max_porosity + 1e-12)
            .unwrap_or(self.sizes.last().expect("non-empty"))
    }

    pub fn base_scene(&self) -> Result<Scene> {
        Scene::parse(&toml::to_string(&self.scene)?, "preset".into())
    }

    /// The runs: for each porosity and seed one run at its representative size, plus one solid
    /// run per distinct size (the E0 / σ0 of that size; all seeds of a solid brick coincide).
    pub fn runs(&self) -> Vec<RunSpec> {
        let mut runs = Vec::new();
        let mut sizes: Vec<(f64, f64)> = Vec::new();
        for &c in &self.porosities {
            let s = self.size_for(c);
            if !sizes.contains(&(s.base, s.height)) {
                sizes.push((s.base, s.height));
            }
        }
        for &(base, height) in &sizes {
            runs.push(RunSpec {
                id: format!("solid_b{base}"),
                sets: vec![
                    format!("sample.base={base}"),
                    format!("sample.height={height}"),
                    "sample.porosity=0".into(),
                ],
            });
        }
        for &c in &self.porosities {
            if c == 0.0 {
                continue;
            }
            let s = self.size_for(c);
            for &seed in &self.seeds {
                runs.push(RunSpec {
                    id: format!("c{:03}_b{}_s{seed}", (c * 1000.0).round() as u32, s.base),
                    sets: vec![
                        format!("sample.base={}", s.base),
                        format!("sample.height={}", s.height),
                        format!("sample.porosity={c}"),
                        format!("sample.seed={seed}"),
                    ],
                });
            }
        }
        runs
    }
}

/// Runs a preset's sweep into `out`, returns its results and the wall time of this call.
/// `extra_sets` are appended to every run's overrides (e.g. `run.solver=static`), so results of
/// other settings on disk are redone, not reused.
pub fn sweep(
    preset: &Preset,
    out: &Path,
    parallel: usize,
    extra_sets: &[String],
) -> Result<(Vec<SweepResult>, f64)> {
    let mut runs = preset.runs();
    for run in &mut runs {
        run.sets.extend(extra_sets.iter().cloned());
    }
    sweep_runs(&preset.base_scene()?, &runs, out, parallel)
}

/// Runs `runs` of `base` into `out`, `parallel` runs at a time on one thread each (the
/// figures' sweeps), with the overall progress bar; returns the results and this call's
/// wall time.
pub fn sweep_runs(
    base: &Scene,
    runs: &[RunSpec],
    out: &Path,
    parallel: usize,
) -> Result<(Vec<SweepResult>, f64)> {
    let start = std::time::Instant::now();
    let options = SweepOptions {
        parallel_runs: parallel,
        threads_per_run: 1,
        progress: true,
        // long paper-size runs survive a killed session: the rerun continues them
        checkpoint_every: Some(CheckpointEvery::Wall(std::time::Duration::from_secs(600))),
    };
    eprintln!(
        "{} runs ({} cached) into {}",
        runs.len(),
        cached(out, runs),
        out.display()
    );
    let results = run_sweep(base, runs, out, &options)?;
    Ok((results, start.elapsed().as_secs_f64()))
}

/// Refuses to go on to a report when any run of the sweep is not complete, naming them: a
/// report is never written from part of its runs.
pub fn ensure_complete(results: &[SweepResult]) -> Result<()> {
    let missing: Vec<&str> = results
        .iter()
        .filter(|r| r.complete().is_none())
        .map(|r| r.run_id.as_str())
        .collect();
    anyhow::ensure!(
        missing.is_empty(),
        "{} runs did not complete ({}); no report written (rerun to retry them)",
        missing.len(),
        missing.join(", ")
    );
    Ok(())
}

fn cached(out: &Path, runs: &[RunSpec]) -> usize {
    runs.iter()
        .filter(|r| mca_cli::sweep::result_path(out, &r.id).exists())
        .count()
}

/// Per porosity: (C, mean, sd, n) of `value(result) / reference(size of result)`, where the
/// reference is the solid sample (porosity 0) of the same size. Results whose value was not
/// computed (NaN: a static solve's strength, a failed fit) are left out.
pub fn relative_by_porosity(
    results: &[SweepResult],
    value: impl Fn(&RunSummary) -> f64,
) -> Vec<(f64, f64, f64, usize)> {
    let complete = || results.iter().filter_map(SweepResult::complete);
    let mut reference: BTreeMap<String, f64> = BTreeMap::new();
    for r in complete().filter(|r| r.porosity == 0.0) {
        let v = value(r);
        if !v.is_nan() {
            reference.insert(size_key(r), v);
        }
    }
    let mut groups: BTreeMap<u64, Vec<f64>> = BTreeMap::new();
    for r in complete() {
        let (c, v) = (r.sample.porosity_target, value(r));
        if v.is_nan() {
            continue;
        }
        let Some(v0) = reference.get(&size_key(r)) else {
            continue;
        };
        groups
            .entry((c * 1e6).round() as u64)
            .or_default()
            .push(v / v0);
    }
    groups
        .into_iter()
        .map(|(c, v)| {
            let n = v.len();
            let mean = v.iter().sum::<f64>() / n as f64;
            let sd = if n > 1 {
                (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
            } else {
                0.0
            };
            (c as f64 / 1e6, mean, sd, n)
        })
        .collect()
}

fn size_key(r: &RunSummary) -> String {
    format!("{}x{}", r.sample.base, r.sample.height)
}

/// Fits a normalised law (y0 = 1) to the means whose porosity lies in [lo, hi].
pub fn fit_law(
    kind: LawKind,
    points: &[(f64, f64, f64, usize)],
    lo: f64,
    hi: f64,
    log: bool,
) -> Result<FitReport> {
    let sel: Vec<_> = points
        .iter()
        .filter(|p| p.0 >= lo - 1e-12 && p.0 <= hi + 1e-12 && p.1 > 0.0)
        .collect();
    let x: Vec<f64> = sel.iter().map(|p| p.0).collect();
    let y: Vec<f64> = sel.iter().map(|p| p.1).collect();
    let options = FitOptions {
        log_space: log,
        ..FitOptions::default()
    };
    Law::normalised(kind)
        .fit(&x, &y, None, &options)
        .with_context(|| format!("fitting {} over C in [{lo}, {hi}]", kind.name()))
}

/// The paper's Eq. 15 for the modulus, E/E0 = (1 − C/0.7213)^1.9026 (Fig. 9a), the reference
/// curve of the modulus studies.
pub fn paper_modulus_eq15(c: f64) -> f64 {
    use mca_fit::Model;
    Law::normalised(LawKind::Power).value(c, &[0.7213, 1.9026])
}

/// The paper's Eq. 15 for the strength, σ/σ0 = (1 − C/0.7277)^1.9156 (Fig. 10a).
pub fn paper_strength_eq15(c: f64) -> f64 {
    use mca_fit::Model;
    Law::normalised(LawKind::Power).value(c, &[0.7277, 1.9156])
}

/// A row of the report table: parameter · paper · ours ± stderr · ratio.
pub fn table_rows(fit: &FitReport, paper: &[(&str, f64)]) -> String {
    let mut s = String::new();
    for (name, paper_value) in paper {
        if let Some(k) = fit.names.iter().position(|n| n == name) {
            s.push_str(&format!(
                "| {name} | {paper_value} | {:.4} ± {:.4} | {:.3} |\n",
                fit.params[k],
                fit.stderr[k],
                fit.params[k] / paper_value
            ));
        }
    }
    s
}

pub fn fit_json(fit: &FitReport) -> Value {
    let params: serde_json::Map<String, Value> = fit
        .names
        .iter()
        .zip(&fit.params)
        .map(|(n, v)| (n.clone(), Value::from(*v)))
        .collect();
    let stderr: serde_json::Map<String, Value> = fit
        .names
        .iter()
        .zip(&fit.stderr)
        .map(|(n, v)| (n.clone(), Value::from(*v)))
        .collect();
    serde_json::json!({
        "params": params, "stderr": stderr, "rss": fit.rss, "n_points": fit.n_points,
        "converged": fit.converged, "reason": format!("{:?}", fit.reason), "log_space": fit.log_space,
    })
}

/// Provenance for reports: git revision, machine, cores.
pub fn provenance() -> String {
    let git = std::process::Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .current_dir(workspace_root())
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into());
    let dirty = std::process::Command::new("git")
        .args(["status", "--porcelain", "--untracked-files=no"])
        .current_dir(workspace_root())
        .output()
        .map(|o| !o.stdout.is_empty())
        .unwrap_or(false);
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    format!(
        "git {git}{}, {cpu}, {cores} cores",
        if dirty {
            " (with uncommitted changes)"
        } else {
            ""
        }
    )
}

/// Writes `data.csv` of per-run results with the fields the figures use.
pub fn write_runs_csv(path: &Path, results: &[SweepResult]) -> Result<()> {
    mca_cli::sweep::write_aggregate(
        path,
        results,
        &[
            "sample.porosity_target",
            "porosity",
            "sample.base",
            "sample.height",
            "seed",
            "n_automata",
            "e_eff_pa",
            "nu_eff",
            "strength_pa",
            "strain_at_peak",
            "peak_passed",
            "broken_pairs",
            "steps",
            "wall_s",
            "sample.pore_clusters.spanning_x",
            "sample.pore_clusters.spanning_y",
            "sample.pore_clusters.spanning_fraction",
            "sample.pore_clusters.closed_fraction",
            "complete",
        ],
    )
}

/// The sum of the runs' own wall times (what the results cost when computed, also when a
/// rerun took them from disk).
pub fn run_seconds(results: &[SweepResult]) -> f64 {
    results
        .iter()
        .filter_map(|r| r.summary.as_ref())
        .map(|s| s.wall_s)
        .filter(|t| t.is_finite())
        .sum()
}

/// The cost sentence of every report: runs, this call's sweep wall time, the runs' own wall
/// times (what the results cost when computed, also when taken from disk) and the provenance.
pub fn cost_line(results: &[SweepResult], sweep_wall_s: f64) -> String {
    format!(
        "{} runs; sweep wall time {sweep_wall_s:.0} s (runs already on disk are not redone), sum of the runs' own wall times {:.0} s; {}",
        results.len(),
        run_seconds(results),
        provenance()
    )
}

/// Writes a figure's `report.md` and says where.
pub fn write_report(out: &Path, md: &str) -> Result<()> {
    let path = out.join("report.md");
    std::fs::write(&path, md).with_context(|| format!("writing {}", path.display()))?;
    eprintln!("wrote {}", path.display());
    Ok(())
}

/// One row of a sweep run's loading diagram (the columns a report reads).
pub struct DiagramRow {
    pub step: u64,
    pub strain: f64,
    pub stress_pa: f64,
    pub broken_pairs: u64,
}

/// The rows of a sweep run's loading diagram, from `<out>/runs/<id>.csv` (mca's diagram.csv:
/// step, time_s, strain, stress_pa, lateral_strain, kinetic_energy_j, elastic_energy_j,
/// broken_pairs).
pub fn read_diagram_rows(out: &Path, id: &str) -> Result<Vec<DiagramRow>> {
    let csv_path = out.join("runs").join(format!("{id}.csv"));
    let text = std::fs::read_to_string(&csv_path)
        .with_context(|| format!("reading {}", csv_path.display()))?;
    Ok(text
        .lines()
        .skip(1)
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            Some(DiagramRow {
                step: f.first()?.parse().ok()?,
                strain: f.get(2)?.parse().ok()?,
                stress_pa: f.get(3)?.parse().ok()?,
                broken_pairs: f.get(7)?.parse().ok()?,
            })
        })
        .collect())
}

/// The loading diagram of a sweep run, (strain, stress in Pa) ([`read_diagram_rows`]).
pub fn read_diagram(out: &Path, id: &str) -> Result<Vec<(f64, f64)>> {
    Ok(read_diagram_rows(out, id)?
        .into_iter()
        .map(|r| (r.strain, r.stress_pa))
        .collect())
}

/// The strain the diagram needs after its peak to fall below half the peak stress (the
/// paper's "sharp drop" is a small value), or None when it never does within the run.
pub fn strain_to_half_peak(rows: &[(f64, f64)]) -> Option<f64> {
    let (k, &(eps_peak, peak)) = rows
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.1.total_cmp(&b.1.1))?;
    rows[k..]
        .iter()
        .find(|r| r.1 < 0.5 * peak)
        .map(|r| r.0 - eps_peak)
}

/// The median of `values` (sorted in place; the mean of the middle two for an even count).
/// The benchmark commands report medians: on a shared machine they are what a rerun
/// reproduces, where means follow its slow moments.
pub fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The root is found from any directory inside a checkout, and is the checkout the
    /// command runs in, not the one xtask was compiled in.
    #[test]
    fn the_workspace_is_found_from_the_current_directory() {
        let clone = std::env::temp_dir().join(format!("mca-xtask-root-{}", std::process::id()));
        let deep = clone.join("docs/reports");
        std::fs::create_dir_all(&deep).unwrap();
        std::fs::create_dir_all(clone.join("xtask")).unwrap();
        std::fs::write(clone.join("xtask/Cargo.toml"), "[package]\n").unwrap();
        std::fs::write(clone.join("Cargo.toml"), "[workspace]\nmembers = []\n").unwrap();
        assert_eq!(find_workspace_root(&deep).as_deref(), Some(clone.as_path()));
        assert_eq!(
            find_workspace_root(&clone).as_deref(),
            Some(clone.as_path())
        );
        assert_eq!(find_workspace_root(Path::new("/")), None);
        std::fs::remove_dir_all(&clone).unwrap();
    }
}
