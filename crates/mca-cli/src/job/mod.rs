//! The application layer: one typed pipeline from a scene to a summary,
//! scene → [`Job::prepare`] (resolve, validate, build the sample) → the scene's solver
//! (explicit dynamics or the static solve) → [`RunSummary`].
//!
//! Every entry point that runs a scene goes through here: `mca run`, `mca modulus`, the sweep,
//! and every xtask command. What differs between them is only what they do with the
//! observer (a CSV stream and a progress bar, a recorder, nothing) and where the summary goes.
//!
//! Owns: the order of the pipeline and the summary's content. Knows nothing about output
//! directories, terminals or exit codes (the commands' business).

mod summary;

use anyhow::Result;
use mca_core::compression::CompressionRun;
use mca_core::{CoreError, Observer, RunReport, StaticReport, StopReason};
use mca_lattice::Sample;

pub use summary::{
    ClusterCount, ElasticStartFigures, ExplicitFigures, NewContactFigures, PoreClusterSummary,
    RunSummary, SampleSummary, StaticFigures,
};

use crate::error::{core_error, input_error};
use crate::scene::{ResolvedRun, SampleSection, Scene, Solver};

/// Above this ratio of kinetic to internal energy in the fit window the loading was not
/// quasi-static, and E_eff is off the static equilibrium by more than 1 %: the ratio of
/// healthy runs stays an order of magnitude below it, that of runs loaded too fast above it
/// (measured: docs/stability-extremes.md).
pub const QUASI_STATIC_KINETIC_RATIO: f64 = 0.05;

/// A scene resolved, validated as far as its solver allows before running, with its sample.
#[derive(Debug, Clone)]
pub struct Job {
    pub scene: Scene,
    pub resolved: ResolvedRun,
    pub sample: Sample,
}

impl Job {
    /// Resolves the scene and builds its sample; bad input is an input error naming the key.
    pub fn prepare(scene: Scene) -> Result<Job> {
        let resolved = ResolvedRun::from_scene(&scene)?;
        let sample = build_sample(&resolved.sample)?;
        Ok(Job {
            scene,
            resolved,
            sample,
        })
    }

    /// Checks everything the solver checks before its first step or iteration, so that a
    /// command can refuse bad input before it writes any file.
    pub fn validate(&self) -> Result<()> {
        match self.resolved.solver {
            Solver::Explicit => self.compression().map(drop),
            Solver::Static => self
                .resolved
                .material
                .validate()
                .and_then(|()| self.resolved.engine.validate())
                // read but unused by the static solver: still checked, so a typo is an error
                .and_then(|()| self.resolved.loading.validate())
                .map_err(core_error),
        }
    }

    /// The explicit compression of this job, validated (bad input is an input error, a failure
    /// to start, e.g. the thread pool, is not).
    pub fn compression(&self) -> Result<CompressionRun<'_>> {
        let run = CompressionRun::new(
            &self.sample,
            &self.resolved.material,
            &self.resolved.engine,
            &self.resolved.loading,
        )
        .map_err(core_error)?;
        // a run that cannot reach its maximum strain within the step cap would end with
        // nothing after hours: refused up front, unless the scene sets the cap itself (a
        // deliberate cut of a long run)
        let needed = run.steps_to_max_strain();
        let cap = run.scene().max_steps;
        let cap_set = self
            .scene
            .table
            .get("loading")
            .and_then(|l| l.get("max_steps"))
            .is_some();
        if (needed.is_nan() || needed > cap as f64) && !cap_set {
            return Err(input_error(format!(
                "the loading needs about {needed:.3e} steps to reach loading.max_strain = {} \
                 (velocity {} m/s, dt {:.3e} s), above loading.max_steps = {cap}: check \
                 loading.velocity_m_s, engine.dt_s and engine.dt_factor, or set \
                 loading.max_steps to allow (or deliberately cut) a run this long",
                run.scene().max_strain,
                mca_core::error::shown(run.scene().velocity_m_s),
                run.simulation().dt_s()
            )));
        }
        Ok(run)
    }

    /// The static solve of this job.
    pub fn solve_static(&self) -> Result<StaticReport, CoreError> {
        mca_core::solve_modulus(
            &self.sample,
            &self.resolved.material,
            &self.resolved.engine,
            &self.resolved.static_params,
        )
    }

    /// Runs the scene's solver and returns its summary. The observer sees the explicit run's
    /// rows and progress (a static solve has none). A run that fails after it started is a
    /// summary with `complete: false` and its `error`, not an `Err`: what was computed is
    /// kept. `Err` is bad input only.
    pub fn run(&self, observer: &mut dyn Observer) -> Result<RunSummary> {
        match self.resolved.solver {
            Solver::Explicit => {
                let run = self.compression()?;
                let mut counted = CountRows {
                    inner: observer,
                    rows: 0,
                };
                let report = run.run(&mut counted);
                Ok(self.explicit_summary(&report, counted.rows))
            }
            Solver::Static => {
                self.validate()?;
                Ok(self.static_summary(&self.solve_static()))
            }
        }
    }

    /// The summary of an explicit run that wrote `diagram_rows` rows (and no VTK frames:
    /// a writer of frames sets `vtk_frames` itself).
    pub fn explicit_summary(&self, report: &RunReport, diagram_rows: usize) -> RunSummary {
        let s = &report.summary;
        let e0 = self.resolved.material.young_modulus_pa;
        let model = &self.resolved.engine.model;
        let strength_run = self.resolved.material.strength_pa.is_finite()
            && !matches!(model.fracture, mca_core::Fracture::None);
        RunSummary {
            complete: report.complete,
            solver: Solver::Explicit.name().to_string(),
            stop_reason: stop_name(report.stop).to_string(),
            error: report.error.as_ref().map(|e| e.to_string()),
            e_eff_pa: s.e_eff_pa,
            nu_eff: s.nu_eff,
            e_eff_rel: s.e_eff_pa / e0,
            strength_pa: if s.peak_passed {
                s.strength_pa
            } else {
                f64::NAN
            },
            max_stress_pa: s.strength_pa,
            strain_at_peak: s.strain_at_peak,
            peak_passed: Some(s.peak_passed),
            porosity: s.porosity,
            n_automata: s.n_automata,
            n_pairs: s.n_pairs,
            steps: s.steps,
            stress_area_m2: s.stress_area_m2,
            loaded_length_m: s.loaded_length_m,
            wall_s: s.wall_s,
            threads: s.threads,
            seed: s.seed,
            surface_rule: s.surface_rule.to_string(),
            rotation_law: s.rotation_law.to_string(),
            explicit: Some(ExplicitFigures {
                fit_strain_window: s.fit_strain_window,
                fit_rows: s.fit_rows,
                max_kinetic_ratio: s.max_kinetic_ratio,
                quasi_static: s.max_kinetic_ratio.is_nan()
                    || s.max_kinetic_ratio < QUASI_STATIC_KINETIC_RATIO,
                strain_at_first_break: s.strain_at_first_break,
                final_strain: s.final_strain,
                broken_pairs: s.broken_pairs,
                dt_s: s.dt_s,
                dt_factor: s.dt_factor,
                velocity_m_s: s.velocity_m_s,
                ramp_time_s: s.ramp_time_s,
                automaton_steps_per_s: s.automaton_steps_per_s,
                friction: model.friction,
                predictor: s.predictor.to_string(),
                memory_bytes_per_automaton: s.memory_bytes_per_automaton,
                diagram_rows,
                vtk_frames: 0,
                stage_seconds: report
                    .timers
                    .breakdown()
                    .iter()
                    .map(|(n, t)| (n.to_string(), *t))
                    .collect(),
                elastic_start: s.elastic_start.map(|e| ElasticStartFigures {
                    start_strain: e.start_strain,
                    predicted_first_break_strain: e.predicted_first_break_strain,
                    skipped_steps: e.skipped_steps,
                    static_iterations: e.static_iterations,
                    static_wall_s: e.static_wall_s,
                    residual_linear: e.residual_linear,
                    residual: e.residual,
                }),
                new_contacts: s
                    .new_contacts
                    .map(|(searches, pairs_added)| NewContactFigures {
                        searches,
                        pairs_added,
                    }),
            }),
            ..self.provenance()
        }
        .checked(strength_run)
    }

    /// The summary of a static solve: the modulus fields (strength and step fields are not
    /// computed), the solver's own figures, the sample and the scene. A solve that failed
    /// is a summary with `complete: false` and its error.
    pub fn static_summary(&self, report: &Result<StaticReport, CoreError>) -> RunSummary {
        let p = &self.resolved.static_params;
        let e0 = self.resolved.material.young_modulus_pa;
        let model = &self.resolved.engine.model;
        let (r, error) = match report {
            Ok(r) => (Some(r), None),
            Err(e) => (None, Some(e.to_string())),
        };
        let nan = f64::NAN;
        RunSummary {
            complete: r.is_some_and(|r| r.converged),
            solver: Solver::Static.name().to_string(),
            stop_reason: if r.is_some() { "converged" } else { "failed" }.to_string(),
            error,
            e_eff_pa: r.map_or(nan, |r| r.e_eff_pa),
            nu_eff: r.map_or(nan, |r| r.nu_eff),
            e_eff_rel: r.map_or(nan, |r| r.e_eff_pa / e0),
            porosity: r.map_or(self.sample.report.porosity, |r| r.porosity),
            n_automata: r.map_or(self.sample.report.n_automata, |r| r.n_automata),
            n_pairs: r.map_or(self.sample.report.n_pairs, |r| r.n_pairs),
            stress_area_m2: r.map_or(nan, |r| r.stress_area_m2),
            loaded_length_m: r.map_or(self.sample.loaded_length_m, |r| r.loaded_length_m),
            wall_s: r.map_or(nan, |r| r.wall_s),
            threads: r.map_or(0, |r| r.threads),
            seed: r.map_or(self.sample.pores.seed, |r| r.seed),
            surface_rule: r
                .map_or(model.surface_rule.name(), |r| r.surface_rule)
                .to_string(),
            rotation_law: r
                .map_or(model.rotation_law.name(), |r| r.rotation_law)
                .to_string(),
            static_solve: r.map(|r| StaticFigures {
                applied_strain: p.strain,
                static_method: r.method.to_string(),
                iterations: r.iterations,
                relative_residual: r.relative_residual,
                tolerance: p.tolerance,
                n_dof: r.n_dof,
            }),
            ..self.provenance()
        }
        .checked(false)
    }

    /// What every summary of this job carries whatever its solver computed: the sample, the
    /// resolved scene and the version; every figure "not computed" (NaN, zero, absent), for
    /// the solver's own summary to fill in.
    fn provenance(&self) -> RunSummary {
        RunSummary {
            complete: false,
            solver: self.resolved.solver.name().to_string(),
            stop_reason: String::new(),
            error: None,
            e_eff_pa: f64::NAN,
            nu_eff: f64::NAN,
            e_eff_rel: f64::NAN,
            strength_pa: f64::NAN,
            max_stress_pa: f64::NAN,
            strain_at_peak: f64::NAN,
            peak_passed: None,
            porosity: self.sample.report.porosity,
            n_automata: self.sample.report.n_automata,
            n_pairs: self.sample.report.n_pairs,
            steps: 0,
            stress_area_m2: f64::NAN,
            loaded_length_m: self.sample.loaded_length_m,
            wall_s: f64::NAN,
            threads: 0,
            seed: self.sample.pores.seed,
            surface_rule: self.resolved.engine.model.surface_rule.name().to_string(),
            rotation_law: self.resolved.engine.model.rotation_law.name().to_string(),
            explicit: None,
            static_solve: None,
            sample: SampleSummary::of(&self.sample),
            scene_source: self.scene.source.clone(),
            scene: self.scene_value(),
            mca_version: env!("CARGO_PKG_VERSION").to_string(),
            git_revision: GIT_REVISION.to_string(),
            source_fingerprint: SOURCE_FINGERPRINT.to_string(),
            host: host_name(),
            written_utc: now_utc(),
            run_id: None,
            overrides: None,
        }
    }

    /// The resolved scene as JSON (what the summary embeds and the sweep's cache compares).
    pub fn scene_value(&self) -> serde_json::Value {
        serde_json::to_value(self.resolved_scene()).unwrap_or(serde_json::Value::Null)
    }

    /// `scene.toml` of this job: a provenance header and [`Job::resolved_scene`].
    pub fn scene_toml_text(&self) -> String {
        format!(
            "# The fully resolved scene of a run: every value in force, defaults included.\n\
             # `mca run` on this file reproduces the run bit for bit.\n\
             # source: {}\n\
             # mca {} ({}, sources {}), written {} on {}\n\n{}",
            self.scene.source,
            env!("CARGO_PKG_VERSION"),
            GIT_REVISION,
            SOURCE_FINGERPRINT,
            now_utc(),
            host_name(),
            toml::to_string(&self.resolved_scene()).unwrap_or_default()
        )
    }

    /// The scene with every value in force written out ([`ResolvedRun::to_scene`]).
    pub fn resolved_scene(&self) -> toml::Table {
        self.resolved.to_scene()
    }
}

/// The git revision this program was built from (see build.rs).
pub const GIT_REVISION: &str = env!("MCA_GIT_REVISION");

/// The fingerprint of the sources that decide a run's numbers (see build.rs): equal
/// fingerprints compute equal bits, so cached results and checkpoints are keyed on it.
pub const SOURCE_FINGERPRINT: &str = env!("MCA_SOURCE_FINGERPRINT");

/// Now, RFC 3339 UTC to the second.
pub fn now_utc() -> String {
    humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string()
}

/// The machine's host name, for provenance (`"unknown"` where the OS does not say).
pub fn host_name() -> String {
    std::env::var("HOSTNAME")
        .ok()
        .or_else(|| std::fs::read_to_string("/proc/sys/kernel/hostname").ok())
        .map(|h| h.trim().to_string())
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "unknown".into())
}

/// Memory a run needs per site of the full brick, bytes: the state and pair arrays of the
/// engine plus the sample's construction, rounded up (docs/performance.md measures the peak
/// resident size per automaton). An estimate for refusing a brick that cannot fit, not a limit
/// the engine keeps.
pub const MEMORY_PER_SITE_BYTES: u64 = 2048;

/// The memory the OS says is available to a new process (Linux `MemAvailable`), bytes; None
/// where it does not say.
fn available_memory_bytes() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}

/// Refuses, before anything is allocated, a brick whose estimated memory exceeds what the
/// machine has available, with the estimate in the message.
fn check_memory(section: &SampleSection) -> Result<()> {
    let brick = section.brick();
    let sites = brick
        .site_estimate()
        .map_err(|e| input_error(e.to_string()))? as u64;
    let needed = sites.saturating_mul(MEMORY_PER_SITE_BYTES);
    if let Some(available) = available_memory_bytes()
        && needed > available
    {
        let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
        return Err(input_error(format!(
            "sample.base = {}, sample.height = {}: the brick has about {sites} sites and a run \
                 needs about {:.1} GiB, more than the {:.1} GiB this machine has available: lower \
                 sample.base or sample.height (or run on a larger machine)",
            brick.base,
            brick.height,
            gib(needed),
            gib(available)
        )));
    }
    Ok(())
}

/// Builds the sample of a `[sample]` section; range errors are input errors naming the key,
/// and a brick that cannot fit in memory is refused before it is allocated.
pub fn build_sample(section: &SampleSection) -> Result<Sample> {
    check_memory(section)?;
    Sample::build(section.brick(), section.pores()).map_err(|e| input_error(e.to_string()))
}

/// The summary's name of a stop reason.
pub fn stop_name(stop: StopReason) -> &'static str {
    match stop {
        StopReason::MaxStrain => "max_strain",
        StopReason::StressDrop => "stress_drop",
        StopReason::PastPeak => "past_peak",
        StopReason::MaxSteps => "max_steps",
        StopReason::Cancelled => "cancelled",
        StopReason::NonFinite => "non_finite",
    }
}

/// Forwards to an observer and counts the diagram rows it saw.
struct CountRows<'a> {
    inner: &'a mut dyn Observer,
    rows: usize,
}

impl Observer for CountRows<'_> {
    fn row(&mut self, r: &mca_core::DiagramRow) {
        self.rows += 1;
        self.inner.row(r);
    }

    fn progress(&mut self, p: &mca_core::Progress, state: &mca_core::State) -> mca_core::Control {
        self.inner.progress(p, state)
    }

    fn finished(&mut self, state: &mca_core::State) {
        self.inner.finished(state);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sweep tests' tiny brick, porous, on one thread.
    fn job(sets: &[&str]) -> Job {
        let mut scene = Scene::parse(crate::sweep::tests::TINY, "tiny".into()).unwrap();
        let base = ["sample.porosity=0.1", "engine.threads=1"];
        scene
            .apply_sets(
                &base
                    .iter()
                    .chain(sets)
                    .map(|s| s.to_string())
                    .collect::<Vec<_>>(),
            )
            .unwrap();
        Job::prepare(scene).unwrap()
    }

    /// What a summary writes it reads back unchanged, for both solvers: the figures of one
    /// solver are present, the other's absent, and non-finite numbers survive as null.
    #[test]
    fn summaries_round_trip_through_their_json() {
        for (sets, is_static) in [(&[][..], false), (&["run.solver=static"][..], true)] {
            let written = job(sets).run(&mut mca_core::NoObserver).unwrap();
            assert!(written.complete, "{:?}", written.error);
            let text = written.to_json_text().unwrap();
            let read: RunSummary = serde_json::from_str(&text).unwrap();
            assert_eq!(read.to_json_text().unwrap(), text);
            assert_eq!(read.static_solve.is_some(), is_static);
            assert_eq!(read.explicit.is_some(), !is_static);
            let v: serde_json::Value = serde_json::from_str(&text).unwrap();
            if is_static {
                assert!(v["strength_pa"].is_null() && read.strength_pa.is_nan());
                assert!(v.get("dt_s").is_none());
            } else {
                // nothing breaks at σc = inf: no first break, written as null
                assert!(v["strain_at_first_break"].is_null());
                assert!(read.explicit().unwrap().strain_at_first_break.is_nan());
                assert!(v.get("iterations").is_none());
            }
        }
    }

    /// A run with an elastic start says so in its summary (where the dynamics began, what was
    /// skipped), reads back unchanged, and its moduli are the static solve's.
    #[test]
    fn an_elastic_start_is_in_the_summary_and_round_trips() {
        let sets = [
            "material.strength_pa=2e9",
            "engine.friction=0",
            "loading.static_start_fraction=0.9",
        ];
        let written = job(&sets).run(&mut mca_core::NoObserver).unwrap();
        assert!(written.complete, "{:?}", written.error);
        let e = written.explicit().unwrap();
        let start = e
            .elastic_start
            .as_ref()
            .expect("the run starts elastically");
        // the first break lies beyond this scene's max strain, so the start is 0.9 × max_strain
        assert!(
            (start.start_strain / 0.002 - 0.9).abs() < 1e-12,
            "{start:?}"
        );
        assert!(start.skipped_steps > 0 && start.residual < start.residual_linear);
        let statics = job(&["run.solver=static"])
            .run(&mut mca_core::NoObserver)
            .unwrap();
        assert_eq!(written.e_eff_pa, statics.e_eff_pa);
        let text = written.to_json_text().unwrap();
        let read: RunSummary = serde_json::from_str(&text).unwrap();
        assert_eq!(read.to_json_text().unwrap(), text);
        // the resolved scene keeps the key, so a rerun of it starts the same way
        let scene = job(&sets).resolved.to_scene();
        assert_eq!(
            scene["loading"]["static_start_fraction"].as_float(),
            Some(0.9)
        );
    }

    #[test]
    fn an_uncapped_friction_is_written_as_the_scene_writes_it() {
        let written = job(&[
            "material.strength_pa=2e9",
            "engine.friction=inf",
            "loading.max_strain=0.001",
        ])
        .run(&mut mca_core::NoObserver)
        .unwrap();
        let text = written.to_json_text().unwrap();
        assert!(text.contains("\"friction\": \"inf\""), "{text}");
        let read: RunSummary = serde_json::from_str(&text).unwrap();
        assert_eq!(read.explicit().unwrap().friction, f64::INFINITY);
    }

    #[test]
    fn a_failed_static_solve_is_an_incomplete_summary_with_its_error() {
        let job = job(&["run.solver=static", "static.max_iterations=1"]);
        let summary = job.run(&mut mca_core::NoObserver).unwrap();
        assert!(!summary.complete);
        assert!(summary.error.as_deref().unwrap_or("").contains("static"));
        assert_eq!(summary.stop_reason, "failed");
        let read: RunSummary = serde_json::from_str(&summary.to_json_text().unwrap()).unwrap();
        assert!(read.static_solve.is_none() && read.e_eff_pa.is_nan());
    }
}
