//! The uniaxial compression scene (the paper's section 3; docs/model.md "Loading"): build the simulation, load the top
//! layer with [`UniaxialCompression`], record the loading diagram, stop at the maximum strain or
//! after the stress fell below a fraction of its peak, and summarise.
//!
//! Measurement conventions (docs/model.md "Measurement"):
//! - stress = reaction force on the top layer / the nominal area a² (`Sample::nominal_area_m2`,
//!   = N_layer·d² for fcc);
//! - strain = top displacement / loaded length h (`Sample::loaded_length_m`, between the centres
//!   of the loading layers);
//! - E_eff: least-squares slope of stress against strain over the window
//!   [`fit_window[0]`, `fit_window[1]`] × ε_ref, with ε_ref the strain at the first broken pair
//!   (the last strain if nothing broke); the window starts no earlier than the end of the velocity
//!   ramp (strain ½ v t_r / h) when that leaves at least 10 % of it;
//! - ν_eff: slope of the mean lateral strain of the middle third of the sample (automata whose
//!   initial height lies in [h/3, 2h/3]; per axis the least-squares homogeneous strain of their
//!   displacements) over the same window.
//!
//! Owns: the scene knobs and their defaults, the stop criteria and the summary. Knows nothing
//! about files or the command line.

use std::time::Instant;

use mca_lattice::Sample;

use crate::boundary::uniaxial::{TOP, UniaxialCompression};
use crate::error::{CoreError, check};
use crate::material::Material;
use crate::observe::{Control, DiagramRow, Observer, Progress};
use crate::quasistatic::{ElasticField, StaticParams, solve_field};
use crate::simulation::{EngineParams, Simulation, SimulationSnapshot};
use crate::state::{add, scale};
use crate::step::StageTimers;

/// Knobs of a compression run. Defaults: [`CompressionScene::default`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompressionScene {
    /// Final speed of the top layer, m/s. Default 0.5 (the paper's 0.01 m/s costs 50× more
    /// steps; E_eff and strength change by less than the measured tolerance, docs/model.md).
    pub velocity_m_s: f64,
    /// Ramp time of the smooth velocity ramp, s. `None` (the default): 10 h/c_p.
    pub ramp_time_s: Option<f64>,
    /// Stop at this nominal strain. Default 0.05.
    pub max_strain: f64,
    /// Stop when, after the peak and after the first broken pair, the stress fell below this
    /// fraction of the peak. Default 0.5.
    pub stop_drop_fraction: f64,
    /// Stop when, after the first broken pair, the strain has run this far past the strain of
    /// the peak without a new peak (a strength run needs no more). Default 0.01;
    /// `f64::INFINITY` never stops on it (full post-peak diagrams, Fig. 8).
    pub stop_strain_past_peak: f64,
    /// Hard cap on steps. Default 10 000 000.
    pub max_steps: u64,
    /// Loading-diagram row interval in steps. `0` (the default): one row per 1/1000 of
    /// `max_strain`, at least every step.
    pub row_every_steps: u64,
    /// Progress interval in steps. Default 1000.
    pub progress_every_steps: u64,
    /// E_eff/ν_eff window as fractions of the reference strain. Default [0.4, 0.9].
    pub fit_window: [f64; 2],
    /// Start a fracture run on its elastic path instead of from rest ([`StaticStart`]).
    /// Default `None`: from rest.
    pub static_start: Option<StaticStart>,
}

/// The elastic start of a fracture run (docs/model.md "Elastic start"): the static solver finds
/// the equilibrium of the sample, the strain ε₁ at which the linear solution first meets the
/// fracture criterion follows from its stresses (every criterion is homogeneous of degree one),
/// and the explicit dynamics begin at `fraction` × min(ε₁, `max_strain`) from the state of the
/// static equilibrium there, moving with the velocities of steady loading. Skipped when fracture
/// is off or when that strain lies within the velocity ramp.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticStart {
    /// Fraction of the predicted first-break strain at which the dynamics begin, in (0, 1).
    pub fraction: f64,
    /// The static solve.
    pub params: StaticParams,
}

/// What an elastic start did: where the dynamics began and what the static solve gave.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ElasticStart {
    /// The nominal strain at which the explicit dynamics began.
    pub start_strain: f64,
    /// The strain at which the linear elastic solution first meets the fracture criterion
    /// (infinite when it never does).
    pub predicted_first_break_strain: f64,
    /// E_eff and ν_eff of the static solve (the run's own, since its linear branch is static).
    pub e_eff_pa: f64,
    pub nu_eff: f64,
    /// The steps a run from rest takes to reach `start_strain` (not computed).
    pub skipped_steps: u64,
    /// CG iterations (or relaxation steps) of the static solve, and the wall time of the
    /// whole start (solve, prediction, Newton steps).
    pub static_iterations: usize,
    pub static_wall_s: f64,
    /// The out-of-balance force of the start state (forces on the free degrees of freedom and
    /// torques / R, relative to the top reaction) as the linear field gives it and after the
    /// Newton steps that start from it.
    pub residual_linear: f64,
    pub residual: f64,
}

impl Default for CompressionScene {
    fn default() -> Self {
        CompressionScene {
            velocity_m_s: 0.5,
            ramp_time_s: None,
            max_strain: 0.05,
            stop_drop_fraction: 0.5,
            stop_strain_past_peak: 0.01,
            max_steps: 10_000_000,
            row_every_steps: 0,
            progress_every_steps: 1000,
            fit_window: [0.4, 0.9],
            static_start: None,
        }
    }
}

impl CompressionScene {
    pub fn validate(&self) -> Result<(), CoreError> {
        check(
            "loading.velocity_m_s",
            self.velocity_m_s,
            self.velocity_m_s > 0.0,
            "must be > 0",
        )?;
        if let Some(t) = self.ramp_time_s {
            check("loading.ramp_time_s", t, t >= 0.0, "must be >= 0")?;
        }
        check(
            "loading.max_strain",
            self.max_strain,
            self.max_strain > 0.0 && self.max_strain < 0.5,
            "must be in (0, 0.5)",
        )?;
        // infinity is allowed: it means "never"
        if self.stop_strain_past_peak.is_nan() || self.stop_strain_past_peak <= 0.0 {
            return Err(CoreError::OutOfRange {
                key: "loading.stop_strain_past_peak",
                value: self.stop_strain_past_peak,
                requirement: "must be > 0 (inf: never)",
            });
        }
        check(
            "loading.stop_drop_fraction",
            self.stop_drop_fraction,
            (0.0..1.0).contains(&self.stop_drop_fraction),
            "must be in [0, 1)",
        )?;
        check(
            "loading.max_steps",
            self.max_steps as f64,
            self.max_steps >= 1,
            "must be >= 1",
        )?;
        check(
            "output.progress_every_steps",
            self.progress_every_steps as f64,
            self.progress_every_steps >= 1,
            "must be >= 1",
        )?;
        let [a, b] = self.fit_window;
        check(
            "analysis.fit_window",
            a,
            a >= 0.0 && a < b && b <= 1.0 && b.is_finite(),
            "must satisfy 0 <= start < end <= 1",
        )?;
        if let Some(st) = &self.static_start {
            check(
                "loading.static_start_fraction",
                st.fraction,
                st.fraction > 0.0 && st.fraction < 1.0,
                "must be in (0, 1) (0 in a scene: start from rest)",
            )?;
            st.params.validate()?;
        }
        Ok(())
    }
}

/// The velocity ramp time when a scene gives none: 10 h / c_p, ten passes of a P wave over
/// the loaded length, which keeps the start free of a loading shock.
pub fn default_ramp_time_s(material: &Material, loaded_length_m: f64) -> f64 {
    10.0 * loaded_length_m / material.p_wave_speed()
}

/// Why a run stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    MaxStrain,
    StressDrop,
    /// The strain ran `stop_strain_past_peak` past the peak after fracture began.
    PastPeak,
    MaxSteps,
    /// The observer asked to stop.
    Cancelled,
    /// The state became non-finite, or the energy balance showed a finite blow-up
    /// ([`CoreError::EnergyRunaway`]); see [`RunReport::error`].
    NonFinite,
}

/// The summary of a run.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Summary {
    /// Effective Young's modulus (slope of the first linear part), Pa. NaN if the window held
    /// < 3 rows or the run failed ([`RunReport::error`]; so are ν_eff, strength and its strain).
    pub e_eff_pa: f64,
    /// Effective Poisson's ratio over the same window.
    pub nu_eff: f64,
    /// Strain window of the fit.
    pub fit_strain_window: [f64; 2],
    pub fit_rows: usize,
    /// The largest kinetic energy over the fit window, as a fraction of the work done against
    /// the internal forces at the same row (KE / W_int): the quasi-static check of E_eff (a
    /// small ratio means inertia is negligible in the fit; the measured ratios of healthy and
    /// too-fast runs are in docs/stability-extremes.md). NaN when the window is empty.
    pub max_kinetic_ratio: f64,
    /// Peak stress, Pa, and the strain where it occurred.
    pub strength_pa: f64,
    pub strain_at_peak: f64,
    /// Whether the diagram went past its peak, so that `strength_pa` is a maximum and not just
    /// the stress where the run ended: the run stopped on a stress drop or past the peak, or
    /// its last stress lies [`PEAK_PASSED_FALL`] or more below the peak. False for a run cut
    /// by `max_strain` (or `max_steps`) on a rising or flat branch: its strength is a lower
    /// bound only, and reports must say so.
    pub peak_passed: bool,
    /// Strain at the first broken pair (NaN if none broke).
    pub strain_at_first_break: f64,
    pub final_strain: f64,
    pub broken_pairs: usize,
    pub porosity: f64,
    pub n_automata: usize,
    pub n_pairs: usize,
    pub steps: u64,
    pub dt_s: f64,
    pub dt_factor: f64,
    pub velocity_m_s: f64,
    pub ramp_time_s: f64,
    pub stress_area_m2: f64,
    pub loaded_length_m: f64,
    pub wall_s: f64,
    pub automaton_steps_per_s: f64,
    pub threads: usize,
    pub seed: u64,
    pub surface_rule: &'static str,
    pub rotation_law: &'static str,
    pub predictor: &'static str,
    pub memory_bytes_per_automaton: f64,
    /// The elastic start, when the run had one ([`StaticStart`]).
    pub elastic_start: Option<ElasticStart>,
    /// With new contacts on: the searches run and the unlinked pairs they added (`n_pairs` is
    /// the sample's own pairs).
    pub new_contacts: Option<(u64, usize)>,
}

/// The relative fall below the peak stress that shows a diagram has passed its peak when a run
/// ends on `max_strain`: a clear fall, larger than the stress ripple of a quasi-static elastic
/// branch (under 1 % at the default loading), so a flat or rising branch never counts.
pub const PEAK_PASSED_FALL: f64 = 0.05;

/// The outcome of a run: the summary of what was computed, whether it is complete, and why it stopped.
#[derive(Debug, Clone)]
pub struct RunReport {
    pub summary: Summary,
    pub stop: StopReason,
    /// False when cancelled or failed: the diagram so far is valid, but the run did not reach a stop criterion.
    pub complete: bool,
    /// The error that stopped a failed run (non-finite state, with step and automaton).
    pub error: Option<CoreError>,
    pub timers: StageTimers,
}

/// Runs a uniaxial compression of `sample`. Input errors are returned before any step; a run
/// that goes non-finite returns `Ok` with `complete = false` and the error in `error`.
pub fn run_compression(
    sample: &Sample,
    material: &Material,
    engine: &EngineParams,
    scene: &CompressionScene,
    observer: &mut dyn Observer,
) -> Result<RunReport, CoreError> {
    Ok(CompressionRun::new(sample, material, engine, scene)?.run(observer))
}

/// A prepared compression run: built (and validated) first, run later. Between the two, the
/// simulation can be inspected or modified through [`CompressionRun::simulation_mut`].
pub struct CompressionRun<'s> {
    sample: &'s Sample,
    material: Material,
    engine: EngineParams,
    scene: CompressionScene,
    sim: Simulation,
    ramp: f64,
}

impl<'s> CompressionRun<'s> {
    pub fn new(
        sample: &'s Sample,
        material: &Material,
        engine: &EngineParams,
        scene: &CompressionScene,
    ) -> Result<CompressionRun<'s>, CoreError> {
        scene.validate()?;
        let mut sim = Simulation::new(sample, material, engine)?;
        if sample.top.is_empty() || sample.bottom.is_empty() {
            return Err(CoreError::BadSample {
                reason: "the sample has no loading layers".into(),
            });
        }
        let ramp = scene
            .ramp_time_s
            .unwrap_or_else(|| default_ramp_time_s(material, sample.loaded_length_m));
        // extremes (docs/stability-extremes.md): quasi-static loading only
        crate::timestep::check_loading_velocity(material, scene.velocity_m_s)?;
        let ramp_strain = 0.5 * scene.velocity_m_s * ramp / sample.loaded_length_m;
        if ramp_strain >= scene.max_strain {
            return Err(CoreError::RampTooLong {
                max_strain: scene.max_strain,
                ramp_strain,
            });
        }
        let bc = UniaxialCompression {
            velocity_m_s: scene.velocity_m_s,
            ramp_time_s: ramp,
        };
        sim.set_boundary(Box::new(bc), &[&sample.bottom, &sample.top])?;
        debug_assert_eq!(TOP, 2);
        Ok(CompressionRun {
            sample,
            material: *material,
            engine: *engine,
            scene: *scene,
            sim,
            ramp,
        })
    }

    pub fn simulation(&self) -> &Simulation {
        &self.sim
    }

    /// The steps the loading needs to reach `max_strain`: the ramp (which strains the sample by
    /// ½ v t_r / h) plus the steady part, over dt. The bound of the max-strain stop; a strength
    /// run usually stops earlier, past its peak. Known before the first step, so a scene that
    /// could never finish within `max_steps` can be refused up front.
    pub fn steps_to_max_strain(&self) -> f64 {
        let h = self.sample.loaded_length_m;
        let t_end = self.scene.max_strain * h / self.scene.velocity_m_s + 0.5 * self.ramp;
        (t_end / self.sim.dt_s()).ceil()
    }

    /// The compression knobs the run uses.
    pub fn scene(&self) -> &CompressionScene {
        &self.scene
    }

    pub fn simulation_mut(&mut self) -> &mut Simulation {
        &mut self.sim
    }

    /// Runs to a stop criterion, a cancel from the observer, or a non-finite state.
    pub fn run(self, observer: &mut dyn Observer) -> RunReport {
        self.run_from(LoopProgress::default(), observer)
    }

    /// Continues the run from a checkpoint an observer was given ([`Observer::checkpoint`]) by
    /// an earlier run of the same scene, to the same result as if that run had not stopped: the
    /// same diagram rows and summary (apart from the wall-clock fields, which add up the time of
    /// both parts). The observer sees only the rows after the checkpoint; the earlier ones are
    /// [`RunCheckpoint::rows`]. Refused ([`CoreError::CheckpointMismatch`]) when the checkpoint
    /// belongs to another sample or time step.
    pub fn resume(
        mut self,
        checkpoint: RunCheckpoint,
        observer: &mut dyn Observer,
    ) -> Result<RunReport, CoreError> {
        let RunCheckpoint {
            simulation,
            progress,
        } = checkpoint;
        self.sim.restore(simulation)?;
        Ok(self.run_from(progress, observer))
    }

    fn run_from(self, progress: LoopProgress, observer: &mut dyn Observer) -> RunReport {
        let CompressionRun {
            sample,
            material,
            engine,
            scene,
            mut sim,
            ramp,
        } = self;
        let material = &material;
        let engine = &engine;
        let scene = &scene;
        let h = sample.loaded_length_m;
        let area = sample.nominal_area_m2();
        let lateral = LateralGauge::middle_third(sample);
        let top_z0: f64 = sample
            .top
            .iter()
            .map(|&a| sample.positions[a as usize][2])
            .sum::<f64>()
            / sample.top.len().max(1) as f64;

        let steps_to_max = ((scene.max_strain * h / scene.velocity_m_s + 0.5 * ramp) / sim.dt_s())
            .ceil()
            .max(1.0);
        let row_every = if scene.row_every_steps > 0 {
            scene.row_every_steps
        } else {
            ((steps_to_max / 1000.0) as u64).max(1)
        };
        let fresh = progress.rows.is_empty() && sim.steps() == 0;
        let LoopProgress {
            mut rows,
            mut peak,
            mut first_break,
            mut last_strain,
            mut last_stress,
            wall_s: wall_before,
            mut elastic_start,
        } = progress;
        let expected_rows = (steps_to_max as u64 / row_every + 16).min(1 << 20) as usize;
        rows.reserve(expected_rows.saturating_sub(rows.len()));

        let start = Instant::now();
        let mut stop = StopReason::MaxSteps;
        let mut error = None;
        if let (true, Some(st)) = (fresh, &scene.static_start) {
            match start_on_elastic_path(&mut sim, sample, material, engine, scene, st, ramp) {
                Ok(Some(es)) => {
                    // the linear branch, static: its two ends (the diagram is straight between)
                    let stress = sim.force_z_on(&sample.top) / area;
                    let e = sim.energy();
                    for (strain, stress, lateral, kinetic, work) in [
                        (0.0, 0.0, 0.0, 0.0, 0.0),
                        (
                            es.start_strain,
                            stress,
                            lateral.strain(sim.state()),
                            e.kinetic_j,
                            e.internal_work_j,
                        ),
                    ] {
                        let row = DiagramRow {
                            step: 0,
                            time_s: if strain > 0.0 { sim.time_s() } else { 0.0 },
                            strain,
                            stress_pa: stress,
                            lateral_strain: lateral,
                            kinetic_energy_j: kinetic,
                            elastic_energy_j: work,
                            broken_pairs: 0,
                        };
                        observer.row(&row);
                        rows.push(row);
                    }
                    peak = (stress, es.start_strain);
                    last_strain = es.start_strain;
                    last_stress = stress;
                    elastic_start = Some(es);
                }
                Ok(None) => {}
                Err(e) => {
                    error = Some(e);
                    stop = StopReason::NonFinite;
                }
            }
        }
        while error.is_none() && sim.steps() < scene.max_steps {
            if let Err(e) = sim.step().and_then(|()| sim.check_energy_balance()) {
                error = Some(e);
                stop = StopReason::NonFinite;
                break;
            }
            let n = sim.steps();
            // before the stop checks, so that the observer sees the last step too
            if observer.after_step(n, sim.state()) == Control::Stop {
                stop = StopReason::Cancelled;
                break;
            }
            let strain = strain_of(&sim, &sample.top, top_z0, h);
            if first_break.is_nan() && sim.broken_pairs() > 0 {
                first_break = strain;
            }
            let at_row = n % row_every == 0;
            let at_progress = n % scene.progress_every_steps == 0;
            if at_row || at_progress || strain >= scene.max_strain {
                // the reaction on the top layer: the internal force pushing it up, Σ F_z
                let stress = sim.force_z_on(&sample.top) / area;
                last_strain = strain;
                last_stress = stress;
                if stress > peak.0 {
                    peak = (stress, strain);
                }
                if at_row || strain >= scene.max_strain {
                    let e = sim.energy();
                    let row = DiagramRow {
                        step: n,
                        time_s: sim.time_s(),
                        strain,
                        stress_pa: stress,
                        lateral_strain: lateral.strain(sim.state()),
                        kinetic_energy_j: e.kinetic_j,
                        elastic_energy_j: e.internal_work_j,
                        broken_pairs: sim.broken_pairs(),
                    };
                    observer.row(&row);
                    rows.push(row);
                }
                if strain >= scene.max_strain {
                    stop = StopReason::MaxStrain;
                    break;
                }
                // 0 means never (a negative reaction after fracture would otherwise trigger it)
                if scene.stop_drop_fraction > 0.0
                    && sim.broken_pairs() > 0
                    && strain > peak.1
                    && stress < scene.stop_drop_fraction * peak.0
                {
                    stop = StopReason::StressDrop;
                    break;
                }
                if sim.broken_pairs() > 0 && strain >= peak.1 + scene.stop_strain_past_peak {
                    stop = StopReason::PastPeak;
                    break;
                }
                if at_progress {
                    let p = Progress {
                        step: n,
                        time_s: sim.time_s(),
                        strain,
                        max_strain: scene.max_strain,
                        stress_pa: stress,
                        peak_stress_pa: peak.0,
                        broken_pairs: sim.broken_pairs(),
                        wall_s: wall_before + start.elapsed().as_secs_f64(),
                    };
                    if observer.progress(&p, sim.state()) == Control::Stop {
                        stop = StopReason::Cancelled;
                        break;
                    }
                }
            }
            // after every stop check: a checkpoint is always of a run that goes on
            if observer.checkpoint_due(n) {
                let checkpoint = RunCheckpoint {
                    simulation: sim.snapshot(),
                    progress: LoopProgress {
                        rows: rows.clone(),
                        peak,
                        first_break,
                        last_strain,
                        last_stress,
                        wall_s: wall_before + start.elapsed().as_secs_f64(),
                        elastic_start,
                    },
                };
                if observer.checkpoint(&checkpoint) == Control::Stop {
                    stop = StopReason::Cancelled;
                    break;
                }
            }
        }
        let peak_passed = matches!(stop, StopReason::StressDrop | StopReason::PastPeak)
            || (peak.0 > 0.0 && last_stress <= (1.0 - PEAK_PASSED_FALL) * peak.0);
        let wall = wall_before + start.elapsed().as_secs_f64();
        observer.finished(sim.state());

        let eps_ref = if first_break.is_nan() {
            last_strain
        } else {
            first_break
        };
        // the window starts after the velocity ramp (strain ½ v t_r / h): during the ramp the
        // inertia of the sample adds to the reaction (measured: E_eff 0.6 % low at v = 1 m/s
        // when the window overlapped the ramp)
        let ramp_strain = 0.5 * scene.velocity_m_s * ramp / h;
        let mut window = [scene.fit_window[0] * eps_ref, scene.fit_window[1] * eps_ref];
        if ramp_strain > window[0] && ramp_strain < 0.9 * window[1] {
            window[0] = ramp_strain;
        }
        let in_window: Vec<&DiagramRow> = rows
            .iter()
            .filter(|r| r.strain >= window[0] && r.strain <= window[1])
            .collect();
        // a failed run reports no moduli: its diagram may end in the blow-up
        let (e_eff, nu_eff) = if in_window.len() >= 3 && error.is_none() {
            let xs: Vec<f64> = in_window.iter().map(|r| r.strain).collect();
            let e = slope(
                &xs,
                &in_window.iter().map(|r| r.stress_pa).collect::<Vec<_>>(),
            );
            let nu = slope(
                &xs,
                &in_window
                    .iter()
                    .map(|r| r.lateral_strain)
                    .collect::<Vec<_>>(),
            );
            (e, nu)
        } else {
            (f64::NAN, f64::NAN)
        };
        // a run that began on its elastic path has a static linear branch: its moduli are the
        // static solve's, over the strain window [0, start]
        let (e_eff, nu_eff, window, fit_rows, max_kinetic_ratio) = match &elastic_start {
            Some(es) if error.is_none() => {
                (es.e_eff_pa, es.nu_eff, [0.0, es.start_strain], 0, f64::NAN)
            }
            _ => (
                e_eff,
                nu_eff,
                window,
                in_window.len(),
                in_window
                    .iter()
                    .map(|r| r.kinetic_energy_j / r.elastic_energy_j)
                    .fold(f64::NAN, f64::max),
            ),
        };
        let n = sim.state().n_automata();
        let summary = Summary {
            e_eff_pa: e_eff,
            nu_eff,
            fit_strain_window: window,
            fit_rows,
            max_kinetic_ratio,
            strength_pa: if error.is_none() { peak.0 } else { f64::NAN },
            strain_at_peak: if error.is_none() { peak.1 } else { f64::NAN },
            peak_passed: error.is_none() && peak_passed,
            strain_at_first_break: first_break,
            final_strain: last_strain,
            broken_pairs: sim.broken_pairs(),
            porosity: sample.report.porosity,
            n_automata: n,
            n_pairs: sample.pairs.len(),
            steps: sim.steps(),
            dt_s: sim.dt_s(),
            dt_factor: sim.dt_s() / crate::timestep::time_unit(material, sample.brick.diameter_m),
            velocity_m_s: scene.velocity_m_s,
            ramp_time_s: ramp,
            stress_area_m2: area,
            loaded_length_m: h,
            wall_s: wall,
            automaton_steps_per_s: n as f64 * sim.steps() as f64 / wall.max(1e-9),
            threads: sim.threads(),
            seed: sample.pores.seed,
            surface_rule: engine.model.surface_rule.name(),
            rotation_law: engine.model.rotation_law.name(),
            predictor: engine.numerics.predictor.name(),
            memory_bytes_per_automaton: sim.memory_bytes() as f64 / n as f64,
            elastic_start,
            new_contacts: sim.contact_searches(),
        };
        let complete = matches!(
            stop,
            StopReason::MaxStrain
                | StopReason::StressDrop
                | StopReason::PastPeak
                | StopReason::MaxSteps
        );
        RunReport {
            summary,
            stop,
            complete,
            error,
            timers: *sim.timers(),
        }
    }
}

/// Everything a compression run needs to continue exactly where it was: the simulation's
/// evolving part and the loop's record (the diagram so far, the peak, the first break). Given to
/// [`Observer::checkpoint`] after a completed step, continued by [`CompressionRun::resume`].
/// With the `serde` feature it serialises (every float as its exact bits in a binary format), so
/// a caller can store it and continue in another process.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RunCheckpoint {
    simulation: SimulationSnapshot,
    progress: LoopProgress,
}

impl RunCheckpoint {
    /// The steps completed.
    pub fn steps(&self) -> u64 {
        self.simulation.steps()
    }

    /// The loading-diagram rows recorded so far.
    pub fn rows(&self) -> &[DiagramRow] {
        &self.progress.rows
    }

    /// The wall time spent so far, s (every part of a resumed run added up).
    pub fn wall_s(&self) -> f64 {
        self.progress.wall_s
    }

    /// The state after the last completed step.
    pub fn state(&self) -> &crate::state::State {
        self.simulation.state()
    }
}

/// The loop's record of a run between two steps: what the stop criteria and the summary read.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
struct LoopProgress {
    rows: Vec<DiagramRow>,
    /// (stress, strain) of the peak so far.
    peak: (f64, f64),
    /// Strain at the first broken pair (NaN before).
    first_break: f64,
    last_strain: f64,
    last_stress: f64,
    wall_s: f64,
    /// The elastic start (None: from rest, or not yet begun).
    elastic_start: Option<ElasticStart>,
}

impl Default for LoopProgress {
    fn default() -> Self {
        LoopProgress {
            rows: Vec::new(),
            peak: (0.0, 0.0),
            first_break: f64::NAN,
            last_strain: 0.0,
            last_stress: 0.0,
            wall_s: 0.0,
            elastic_start: None,
        }
    }
}

/// Newton corrections of the elastic start's state (docs/model.md "Elastic start").
const ELASTIC_START_NEWTON_STEPS: usize = 2;

/// The elastic start ([`StaticStart`]) of a fresh run: solves the static field, predicts the
/// first-break strain from it, and sets the simulation to the elastic path at the start strain.
/// Ok(None), with the simulation left at rest, when fracture is off or the start strain lies
/// within the velocity ramp.
fn start_on_elastic_path(
    sim: &mut Simulation,
    sample: &Sample,
    material: &Material,
    engine: &EngineParams,
    scene: &CompressionScene,
    st: &StaticStart,
    ramp: f64,
) -> Result<Option<ElasticStart>, CoreError> {
    let clock = Instant::now();
    let h = sample.loaded_length_m;
    let v = scene.velocity_m_s;
    let ramp_strain = 0.5 * v * ramp / h;
    // on the engine's thread count (the static solve is bit-identical for any)
    let (report, field) = solve_field(sample, material, engine, &st.params)?;
    // the state at rest, for the cases that leave it so: taken after the solve (which does not
    // touch the simulation) and dropped once the start is decided, so that the copy is not
    // held beside the solver's arrays, the peak of the run's memory
    let rest = sim.snapshot();
    // the criterion at the field's own strain; the stresses are linear in the strain
    crate::elastic_start::impose(
        sim.state_mut(),
        &sample.positions,
        &field,
        0.0,
        material,
        engine,
    );
    sim.refresh_forces();
    let Some(ratio) = sim.max_criterion_ratio() else {
        sim.restore(rest)?;
        return Ok(None);
    };
    let first_break = if ratio > 0.0 {
        field.strain / ratio
    } else {
        f64::INFINITY
    };
    let start_strain = st.fraction * first_break.min(scene.max_strain);
    if start_strain.is_nan() || start_strain <= ramp_strain {
        sim.restore(rest)?;
        return Ok(None);
    }
    drop(rest);
    // the field grows with the strain, whose rate is v / h
    let strain_rate = v / h;
    let s = start_strain / field.strain;
    let mut at_start = ElasticField {
        strain: start_strain,
        displacement: field.displacement.iter().map(|u| scale(*u, s)).collect(),
        rotation: field.rotation.iter().map(|t| scale(*t, s)).collect(),
        mean_stress: field.mean_stress.iter().map(|m| m * s).collect(),
    };
    let mut kinetic = 0.0;
    let mut residuals = [f64::NAN; ELASTIC_START_NEWTON_STEPS + 1];
    // the linear field is the equilibrium of the engine's laws to first order in the strain;
    // Newton steps with the linear stiffness remove the residual of the geometric terms
    for newton in 0..=ELASTIC_START_NEWTON_STEPS {
        crate::elastic_start::impose(
            sim.state_mut(),
            &sample.positions,
            &at_start,
            strain_rate / start_strain,
            material,
            engine,
        );
        kinetic = sim.refresh_forces();
        residuals[newton] = residual_force(sim, sample);
        if newton == ELASTIC_START_NEWTON_STEPS {
            break;
        }
        let a = &sim.state().automata;
        let delta = crate::quasistatic::solve_correction(
            sample, material, engine, &st.params, &a.force, &a.torque,
        )?;
        for i in 0..at_start.displacement.len() {
            at_start.displacement[i] = add(at_start.displacement[i], delta.displacement[i]);
            at_start.rotation[i] = add(at_start.rotation[i], delta.rotation[i]);
            at_start.mean_stress[i] += delta.mean_stress[i];
        }
    }
    // the work of the top platen along the linear path: ½ × reaction × displacement
    let work = 0.5 * sim.force_z_on(&sample.top) * start_strain * h;
    // the loading reaches the start strain at t with v (t − t_r/2) = ε h (past the ramp)
    let time = start_strain * h / v + 0.5 * ramp;
    sim.set_clock(time, work, kinetic);
    Ok(Some(ElasticStart {
        start_strain,
        predicted_first_break_strain: first_break,
        e_eff_pa: report.e_eff_pa,
        nu_eff: report.nu_eff,
        skipped_steps: (time / sim.dt_s()).floor() as u64,
        static_iterations: report.iterations,
        static_wall_s: clock.elapsed().as_secs_f64(),
        residual_linear: residuals[0],
        residual: residuals[ELASTIC_START_NEWTON_STEPS],
    }))
}

/// |F| over the free automata (forces and torques / R) relative to the reaction on the top
/// layer: how far a state is from static equilibrium.
fn residual_force(sim: &Simulation, sample: &Sample) -> f64 {
    let a = &sim.state().automata;
    let inv_r = 1.0 / sim.state().radius;
    let mut r2 = 0.0;
    for i in 0..a.force.len() {
        let (f, t) = (a.force[i], a.torque[i]);
        // the loading layers' z components are the reactions of the prescribed motion
        let fz = if a.group[i] == 0 { f[2] } else { 0.0 };
        r2 += f[0] * f[0] + f[1] * f[1] + fz * fz;
        r2 += (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]) * inv_r * inv_r;
    }
    r2.sqrt() / sim.force_z_on(&sample.top).abs()
}

fn strain_of(sim: &Simulation, top: &[u32], top_z0: f64, h: f64) -> f64 {
    let x = &sim.state().automata.position;
    let z: f64 = top.iter().map(|&a| x[a as usize][2]).sum::<f64>() / top.len().max(1) as f64;
    (top_z0 - z) / h
}

/// Least-squares slope of y on x (with intercept).
pub(crate) fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

/// Mean lateral strain of a set of automata: per axis x, y the least-squares homogeneous strain
/// Σ (X − X̄)(u − ū) / Σ (X − X̄)², averaged over x and y. Shared by the explicit summary and the
/// quasi-static solver ([`crate::quasistatic`]), so that both measure ν_eff the same way.
pub(crate) struct LateralGauge {
    members: Vec<u32>,
    x0: Vec<[f64; 2]>,
    mean0: [f64; 2],
    sxx: [f64; 2],
}

impl LateralGauge {
    /// The gauge of the middle third of the sample: automata whose initial height above the
    /// lowest automaton lies in [h/3, 2h/3], h the loaded length.
    pub(crate) fn middle_third(sample: &Sample) -> LateralGauge {
        let h = sample.loaded_length_m;
        let z_lo = sample
            .positions
            .iter()
            .map(|p| p[2])
            .fold(f64::INFINITY, f64::min);
        let middle: Vec<u32> = (0..sample.len() as u32)
            .filter(|&a| {
                let z = sample.positions[a as usize][2] - z_lo;
                z >= h / 3.0 && z <= 2.0 * h / 3.0
            })
            .collect();
        LateralGauge::new(sample, &middle)
    }

    pub(crate) fn new(sample: &Sample, members: &[u32]) -> LateralGauge {
        let x0: Vec<[f64; 2]> = members
            .iter()
            .map(|&a| {
                [
                    sample.positions[a as usize][0],
                    sample.positions[a as usize][1],
                ]
            })
            .collect();
        let n = x0.len().max(1) as f64;
        let mean0 = [
            x0.iter().map(|p| p[0]).sum::<f64>() / n,
            x0.iter().map(|p| p[1]).sum::<f64>() / n,
        ];
        let sxx = [0, 1].map(|k| x0.iter().map(|p| (p[k] - mean0[k]).powi(2)).sum::<f64>());
        LateralGauge {
            members: members.to_vec(),
            x0,
            mean0,
            sxx,
        }
    }

    fn strain(&self, state: &crate::state::State) -> f64 {
        let x = &state.automata.position;
        self.strain_with(|m, a| {
            let p = self.x0[m];
            let xa = x[a as usize];
            [xa[0] - p[0], xa[1] - p[1]]
        })
    }

    /// The lateral strain of the displacement field `displacement(a)` = (u_x, u_y) of automaton a.
    pub(crate) fn strain_of_displacement(&self, displacement: impl Fn(u32) -> [f64; 2]) -> f64 {
        self.strain_with(|_, a| displacement(a))
    }

    /// `displacement(m, a)`: the (u_x, u_y) of member m, automaton a.
    fn strain_with(&self, displacement: impl Fn(usize, u32) -> [f64; 2]) -> f64 {
        let n = self.members.len().max(1) as f64;
        let mut eps = [0.0; 2];
        for k in 0..2 {
            let mean_u = self
                .members
                .iter()
                .enumerate()
                .map(|(m, &a)| displacement(m, a)[k])
                .sum::<f64>()
                / n;
            let s: f64 = self
                .members
                .iter()
                .zip(&self.x0)
                .enumerate()
                .map(|(m, (&a, p))| (p[k] - self.mean0[k]) * (displacement(m, a)[k] - mean_u))
                .sum();
            eps[k] = s / self.sxx[k];
        }
        0.5 * (eps[0] + eps[1])
    }
}
