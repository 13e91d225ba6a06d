//! `mcasim._native`: the compiled half of the Python package `mcasim` (its Python half,
//! `python/mcasim/__init__.py`, is the documented interface and wraps these functions).
//!
//! Owns: the conversion between Python and the Rust crates. Scenes arrive as TOML text (the
//! Python side turns a dict into it) and go through the CLI's own scene schema and job
//! (`mca_cli::scene`, `mca_cli::job`), so that a scene means in Python exactly what it means to
//! `mca run`, with the same error messages; arrays leave as numpy arrays. Errors become
//! `InputError` (bad input: what exits 2 at the command line) or `RunError` (a failure after
//! the work started). Long work runs with the GIL released; a run's observer takes the GIL
//! back only to report progress and to look for Ctrl-C.
//!
//! Must not know: the physics (mca-core), how fits or cluster searches work.

use std::time::{Duration, Instant};

use mca_cli::error::exit_code;
use mca_cli::job::{Job, RunSummary};
use mca_cli::scene::{Scene, Solver};
use mca_core::{Control, DiagramRow, Observer, Progress, State};
use numpy::{IntoPyArray, PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

create_exception!(
    _native,
    InputError,
    PyValueError,
    "Bad input: a scene key out of its range, an unknown name, malformed TOML. The message names the key and the allowed values, as `mca` prints it."
);
create_exception!(
    _native,
    RunError,
    PyRuntimeError,
    "A failure after the work started (a non-finite state, a solve that did not converge)."
);

/// An error of the CLI layer as the Python exception of its kind, with the CLI's message.
fn py_error(err: anyhow::Error) -> PyErr {
    let message = format!("{err:#}");
    if exit_code(&err) == 2 {
        InputError::new_err(message)
    } else {
        RunError::new_err(message)
    }
}

/// The scene of `text` (TOML) with `sets` (`KEY=VALUE`, as `--set`) applied.
fn scene_of(text: Option<&str>, source: &str, sets: &[String]) -> anyhow::Result<Scene> {
    let mut scene = match text {
        Some(t) => Scene::parse(t, source.to_string())?,
        None => Scene::load(None)?,
    };
    scene.apply_sets(sets)?;
    Ok(scene)
}

fn job_of(
    text: Option<&str>,
    source: &str,
    sets: &[String],
    threads: Option<usize>,
) -> anyhow::Result<Job> {
    let mut scene = scene_of(text, source, sets)?;
    if let Some(t) = threads {
        scene.apply_sets(&[format!("engine.threads={t}")])?;
    }
    scene.check_present_sections()?;
    Job::prepare(scene)
}

fn f64_rows<'py>(py: Python<'py>, rows: &[[f64; 3]]) -> PyResult<Bound<'py, PyAny>> {
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    Ok(flat.into_pyarray(py).reshape([rows.len(), 3])?.into_any())
}

/// The sample of a scene: positions (n × 3, m), the pair list (m × 2, automaton ids, first <
/// second), the loading layers, the resolved scene and the sample report of summary.json
/// (porosity, pore clusters, spanning), as JSON text.
#[pyfunction]
#[pyo3(signature = (scene_toml, source, sets))]
fn build_sample<'py>(
    py: Python<'py>,
    scene_toml: Option<&str>,
    source: &str,
    sets: Vec<String>,
) -> PyResult<Bound<'py, PyDict>> {
    let job = py
        .detach(|| job_of(scene_toml, source, &sets, None))
        .map_err(py_error)?;
    let s = &job.sample;
    let out = PyDict::new(py);
    out.set_item("positions", f64_rows(py, &s.positions)?)?;
    let pairs: Vec<u32> = s
        .pairs
        .first
        .iter()
        .zip(s.pairs.second.iter())
        .flat_map(|(&a, &b)| [a, b])
        .collect();
    out.set_item("pairs", pairs.into_pyarray(py).reshape([s.pairs.len(), 2])?)?;
    out.set_item("bottom", s.bottom.clone().into_pyarray(py))?;
    out.set_item("top", s.top.clone().into_pyarray(py))?;
    let report = serde_json::to_string(&mca_cli::job::SampleSummary::of(s))
        .map_err(|e| RunError::new_err(e.to_string()))?;
    out.set_item("report_json", report)?;
    out.set_item("scene_toml", job.scene_toml_text())?;
    Ok(out)
}

/// Reports to a Python callback and watches for Ctrl-C, taking the GIL only for that.
struct PyObserver {
    rows: Vec<DiagramRow>,
    callback: Option<Py<PyAny>>,
    /// The error the callback raised; the run stops and it is raised again in Python.
    callback_error: Option<PyErr>,
    /// Set by a callback that returned False, or by Ctrl-C.
    stopped_by: Option<&'static str>,
    last_signal_check: Instant,
}

/// How often a running simulation looks for Ctrl-C (taking the GIL for a moment).
const SIGNAL_CHECK_EVERY: Duration = Duration::from_millis(100);

impl Observer for PyObserver {
    fn row(&mut self, row: &DiagramRow) {
        self.rows.push(*row);
    }

    fn progress(&mut self, p: &Progress, _state: &State) -> Control {
        let Some(callback) = &self.callback else {
            return Control::Continue;
        };
        Python::attach(|py| {
            let info = PyDict::new(py);
            let set = || -> PyResult<()> {
                info.set_item("step", p.step)?;
                info.set_item("time_s", p.time_s)?;
                info.set_item("strain", p.strain)?;
                info.set_item("max_strain", p.max_strain)?;
                info.set_item("stress_pa", p.stress_pa)?;
                info.set_item("peak_stress_pa", p.peak_stress_pa)?;
                info.set_item("broken_pairs", p.broken_pairs)?;
                info.set_item("wall_s", p.wall_s)?;
                Ok(())
            };
            let answer = set().and_then(|()| callback.call1(py, (info,)));
            match answer {
                Err(e) => {
                    self.callback_error = Some(e);
                    Control::Stop
                }
                // an explicit False stops the run; None (no return) or anything else goes on
                Ok(v)
                    if v.bind(py).is_instance_of::<pyo3::types::PyBool>()
                        && !v.is_truthy(py).unwrap_or(true) =>
                {
                    self.stopped_by = Some("callback");
                    Control::Stop
                }
                Ok(_) => Control::Continue,
            }
        })
    }

    fn after_step(&mut self, _step: u64, _state: &State) -> Control {
        if self.last_signal_check.elapsed() < SIGNAL_CHECK_EVERY {
            return Control::Continue;
        }
        self.last_signal_check = Instant::now();
        let interrupted = Python::attach(|py| py.check_signals().is_err());
        if interrupted {
            self.stopped_by = Some("interrupt");
            Control::Stop
        } else {
            Control::Continue
        }
    }
}

/// What [`run`] hands to Python: the summary JSON text, the diagram columns (None for a static
/// solve), and what stopped the run early (None, "callback" or "interrupt").
type RunOutcome<'py> = (String, Option<Bound<'py, PyDict>>, Option<&'static str>);

/// Cluster labels per site and sizes per cluster.
type LabelsAndSizes<'py> = (Bound<'py, PyArray1<i64>>, Bound<'py, PyArray1<i64>>);

/// Runs a scene's solver (explicit compression or static solve) with the GIL released.
/// Returns (summary JSON text, diagram columns or None for a static solve, what stopped it
/// early: None, "callback" or "interrupt").
#[pyfunction]
#[pyo3(signature = (scene_toml, source, sets, threads=None, progress=None))]
fn run<'py>(
    py: Python<'py>,
    scene_toml: Option<&str>,
    source: &str,
    sets: Vec<String>,
    threads: Option<usize>,
    progress: Option<Py<PyAny>>,
) -> PyResult<RunOutcome<'py>> {
    let job = py
        .detach(|| job_of(scene_toml, source, &sets, threads))
        .map_err(py_error)?;
    let mut observer = PyObserver {
        rows: Vec::new(),
        callback: progress,
        callback_error: None,
        stopped_by: None,
        last_signal_check: Instant::now(),
    };
    let summary: RunSummary = match job.resolved.solver {
        Solver::Explicit => {
            let compression = job.compression().map_err(py_error)?;
            let report = py.detach(|| compression.run(&mut observer));
            job.explicit_summary(&report, observer.rows.len())
        }
        Solver::Static => {
            job.validate().map_err(py_error)?;
            let report = py.detach(|| job.solve_static());
            job.static_summary(&report)
        }
    };
    if let Some(e) = observer.callback_error {
        return Err(e);
    }
    let text = summary
        .to_json_text()
        .map_err(|e| RunError::new_err(e.to_string()))?;
    let diagram = match job.resolved.solver {
        Solver::Explicit => Some(diagram_columns(py, &observer.rows)?),
        Solver::Static => None,
    };
    Ok((text, diagram, observer.stopped_by))
}

/// The loading diagram as one numpy array per column (the columns of diagram.csv).
fn diagram_columns<'py>(py: Python<'py>, rows: &[DiagramRow]) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    let col = |f: fn(&DiagramRow) -> f64| -> Bound<'py, PyArray1<f64>> {
        rows.iter().map(f).collect::<Vec<f64>>().into_pyarray(py)
    };
    out.set_item(
        "step",
        rows.iter()
            .map(|r| r.step)
            .collect::<Vec<u64>>()
            .into_pyarray(py),
    )?;
    out.set_item("time_s", col(|r| r.time_s))?;
    out.set_item("strain", col(|r| r.strain))?;
    out.set_item("stress_pa", col(|r| r.stress_pa))?;
    out.set_item("lateral_strain", col(|r| r.lateral_strain))?;
    out.set_item("kinetic_energy_j", col(|r| r.kinetic_energy_j))?;
    out.set_item("elastic_energy_j", col(|r| r.elastic_energy_j))?;
    out.set_item(
        "broken_pairs",
        rows.iter()
            .map(|r| r.broken_pairs as u64)
            .collect::<Vec<u64>>()
            .into_pyarray(py),
    )?;
    Ok(out)
}

/// Cluster labels of the occupied sites of a user's graph: `edges` (m × 2 site ids), `occupied`
/// (one flag per site). Returns (labels per site, -1 for unoccupied; sizes per cluster id).
#[pyfunction]
fn clusters<'py>(
    py: Python<'py>,
    edges: PyReadonlyArray2<'py, i64>,
    occupied: PyReadonlyArray1<'py, bool>,
) -> PyResult<LabelsAndSizes<'py>> {
    let occupied = occupied.as_slice()?.to_vec();
    let n = occupied.len();
    let edges = edges.as_array();
    if edges.ncols() != 2 {
        return Err(InputError::new_err(format!(
            "edges: must have shape (m, 2), got (m, {})",
            edges.ncols()
        )));
    }
    let mut pairs = Vec::with_capacity(edges.nrows());
    for (k, e) in edges.rows().into_iter().enumerate() {
        let (a, b) = (e[0], e[1]);
        if a < 0 || b < 0 || a as usize >= n || b as usize >= n {
            return Err(InputError::new_err(format!(
                "edges[{k}] = ({a}, {b}): site ids must be in 0..{n} (the length of occupied)"
            )));
        }
        pairs.push((a as u32, b as u32));
    }
    let found = py
        .detach(|| mca_percolation::Clusters::try_from_edges(&occupied, pairs))
        .map_err(|e| InputError::new_err(e.to_string()))?;
    let labels: Vec<i64> = found
        .labels()
        .iter()
        .map(|&l| {
            if l == mca_percolation::NO_CLUSTER {
                -1
            } else {
                l as i64
            }
        })
        .collect();
    let sizes: Vec<i64> = found.sizes().iter().map(|&s| s as i64).collect();
    Ok((labels.into_pyarray(py), sizes.into_pyarray(py)))
}

/// The site-percolation threshold of a built-in lattice (Newman–Ziff, the crossing of the
/// wrapping curves of sizes L and L/2), as `mca percolation threshold` estimates it.
#[pyfunction]
#[pyo3(signature = (lattice, size, trials, seed))]
fn percolation_threshold<'py>(
    py: Python<'py>,
    lattice: &str,
    size: u32,
    trials: u32,
    seed: u64,
) -> PyResult<Bound<'py, PyDict>> {
    let kind: mca_percolation::LatticeKind = lattice
        .parse()
        .map_err(|e: mca_percolation::LatticeError| InputError::new_err(format!("lattice: {e}")))?;
    let config = mca_percolation::ThresholdConfig::new(kind, size, trials, seed);
    let estimate = py
        .detach(|| mca_percolation::estimate_threshold(&config))
        .map_err(|e| InputError::new_err(e.to_string()))?;
    let out = PyDict::new(py);
    out.set_item("lattice", kind.name())?;
    out.set_item("pc", estimate.pc)?;
    out.set_item("pc_stderr", estimate.pc_stderr)?;
    out.set_item("published_pc", kind.published_pc())?;
    out.set_item("size", size)?;
    out.set_item("trials", trials)?;
    out.set_item("seed", seed)?;
    out.set_item("n_sites", estimate.n_sites)?;
    out.set_item("wrap_at_pc", estimate.wrap_at_pc)?;
    Ok(out)
}

fn fit_report<'py>(py: Python<'py>, r: &mca_fit::FitReport) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    let p = r.params.len();
    fn square<'py, M: std::ops::Index<(usize, usize), Output = f64>>(
        py: Python<'py>,
        m: &M,
        p: usize,
    ) -> PyResult<Bound<'py, PyAny>> {
        let flat: Vec<f64> = (0..p)
            .flat_map(|i| (0..p).map(move |j| (i, j)))
            .map(|(i, j)| m[(i, j)])
            .collect();
        Ok(flat.into_pyarray(py).reshape([p, p])?.into_any())
    }
    let matrix = |m| square(py, m, p);
    out.set_item("names", r.names.clone())?;
    out.set_item("params", r.params.clone().into_pyarray(py))?;
    out.set_item("stderr", r.stderr.clone().into_pyarray(py))?;
    out.set_item("covariance", matrix(&r.covariance)?)?;
    out.set_item("correlation", matrix(&r.correlation)?)?;
    out.set_item("rss", r.rss)?;
    out.set_item("reduced_chi2", r.reduced_chi2)?;
    out.set_item("dof", r.dof)?;
    out.set_item("n_points", r.n_points)?;
    out.set_item("iterations", r.iterations)?;
    out.set_item("converged", r.converged)?;
    out.set_item("stop_reason", r.reason.code())?;
    out.set_item("at_bound", r.at_bound.clone())?;
    out.set_item("log_space", r.log_space)?;
    out.set_item("weighted", r.weighted)?;
    out.set_item("condition", r.condition)?;
    out.set_item("warnings", r.warnings.clone())?;
    Ok(out)
}

fn fit_error(e: mca_fit::FitError) -> PyErr {
    InputError::new_err(e.to_string())
}

/// Fits a built-in porosity law (`power`, `shifted-power`, `exp`, `eq17`) as `mca fit --model`
/// does: automatic starts (overridden by `params`), y0 fixed unless `fit_y0`.
#[pyfunction]
#[pyo3(signature = (law, x, y, sigma=None, log=false, fit_y0=false, y0=1.0, params=Vec::new()))]
#[allow(clippy::too_many_arguments)]
fn fit_law<'py>(
    py: Python<'py>,
    law: &str,
    x: Vec<f64>,
    y: Vec<f64>,
    sigma: Option<Vec<f64>>,
    log: bool,
    fit_y0: bool,
    y0: f64,
    params: Vec<(String, f64)>,
) -> PyResult<Bound<'py, PyDict>> {
    use mca_fit::{FitOptions, Law, LawKind, Model};
    let kind = LawKind::from_name(law).ok_or_else(|| {
        InputError::new_err(format!(
            "law: unknown `{law}` (choose from {})",
            LawKind::ALL.map(|k| k.name()).join(", ")
        ))
    })?;
    let law = if fit_y0 {
        Law::with_fitted_y0(kind).map_err(fit_error)?
    } else {
        Law {
            y0,
            ..Law::normalised(kind)
        }
    };
    let options = FitOptions {
        log_space: log,
        ..FitOptions::default()
    };
    let report = if params.is_empty() {
        py.detach(|| law.fit(&x, &y, sigma.as_deref(), &options))
    } else {
        let mut start = law.start(&x, &y);
        let names = law.param_names();
        for (n, v) in &params {
            let Some(j) = names.iter().position(|k| k == n) else {
                return Err(InputError::new_err(format!(
                    "params: law `{}` has no parameter `{n}` (its parameters: {})",
                    kind.name(),
                    names.join(", ")
                )));
            };
            start[j] = *v;
        }
        py.detach(|| law.fit_from(&x, &y, sigma.as_deref(), &start, &options))
    }
    .map_err(fit_error)?;
    fit_report(py, &report)
}

/// Fits a user formula in `x` and named parameters (`b1*(1-exp(-b2*x))`), from the starting
/// values `params`, as `mca fit --expr` does.
#[pyfunction]
#[pyo3(signature = (expr, x, y, params, sigma=None, log=false))]
fn fit_expr<'py>(
    py: Python<'py>,
    expr: &str,
    x: Vec<f64>,
    y: Vec<f64>,
    params: Vec<(String, f64)>,
    sigma: Option<Vec<f64>>,
    log: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let model = mca_fit::ExprModel::parse(expr, "x").map_err(fit_error)?;
    let start = model.start_from(&params).map_err(|e| match e {
        mca_fit::FitError::MissingStart { name } => InputError::new_err(format!(
            "params: parameter `{name}` of the expression has no starting value"
        )),
        other => fit_error(other),
    })?;
    let options = mca_fit::FitOptions {
        log_space: log,
        ..mca_fit::FitOptions::default()
    };
    let report = py
        .detach(|| mca_fit::fit_curve(&model, &x, &y, sigma.as_deref(), &start, &options))
        .map_err(fit_error)?;
    fit_report(py, &report)
}

/// The embedded default scene (TOML), the one `mca run` runs without a file.
#[pyfunction]
fn default_scene() -> &'static str {
    mca_cli::scene::DEFAULT_SCENE
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("RunError", py.get_type::<RunError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("git_revision", mca_cli::job::GIT_REVISION)?;
    m.add("source_fingerprint", mca_cli::job::SOURCE_FINGERPRINT)?;
    m.add_function(wrap_pyfunction!(build_sample, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(clusters, m)?)?;
    m.add_function(wrap_pyfunction!(percolation_threshold, m)?)?;
    m.add_function(wrap_pyfunction!(fit_law, m)?)?;
    m.add_function(wrap_pyfunction!(fit_expr, m)?)?;
    m.add_function(wrap_pyfunction!(default_scene, m)?)?;
    Ok(())
}
