//! A simulation: the state, the resolved constants, the thread pool and the boundary condition,
//! stepped through [`Simulation::step`].
//!
//! Owns: validation of the engine knobs (once, at construction: the step itself never fails
//! except through the non-finite chokepoint), the explicit parallelism (a rayon pool of
//! `threads` workers, faer-style: no global pool), the energy account and the step counter.
//! Knows nothing about scenes, observers or files.

use mca_lattice::Sample;

use crate::boundary::{BoundaryCondition, Prescribed};
use crate::error::{CoreError, check};
use crate::fracture::Fracture;
use crate::material::Material;
use crate::state::State;
use crate::step::{AUTOMATON_CHUNK, Partial, Predictor, StageTimers, StepConstants, step};
use crate::surface::SurfaceRule;
use crate::timestep;

/// Numerical knobs of the engine. Every field has a documented default ([`EngineParams::default`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EngineParams {
    /// dt = dt_factor · R / c_p. Default [`timestep::DEFAULT_DT_FACTOR`] (0.5); dt may not exceed
    /// [`timestep::stable_limit`] (0.6 R/c_s = 1.12 R/c_p at ν = 0.3).
    pub dt_factor: f64,
    /// An explicit time step in s; overrides `dt_factor` and is checked against the same limit.
    pub dt_s: Option<f64>,
    /// Mean-stress predictor. Default [`Predictor::TwoPass`].
    pub predictor: Predictor,
    /// Free-surface rule. Default [`SurfaceRule::FaceArea`].
    pub surface_rule: SurfaceRule,
    /// Coulomb friction coefficient μ_f of broken pairs in contact. Default 0.3 (the reference
    /// code's examples; not in the paper).
    pub friction: f64,
    /// Factor on the relative-rotation stiffness of mca-model.md §4 (S0 Eq. 14's own coefficient
    /// is unreadable). Default 1; 0 switches the moment off (a study knob for Open point 2).
    pub rotation_stiffness_factor: f64,
    /// Fracture criterion. Default Mises (S0).
    pub fracture: Fracture,
    /// Worker threads of the simulation's own rayon pool (≥ 1). Default 1. Results are
    /// bit-identical for every value.
    pub threads: usize,
}

impl Default for EngineParams {
    fn default() -> Self {
        EngineParams {
            dt_factor: timestep::DEFAULT_DT_FACTOR,
            dt_s: None,
            predictor: Predictor::TwoPass,
            surface_rule: SurfaceRule::FaceArea,
            friction: 0.3,
            rotation_stiffness_factor: 1.0,
            fracture: Fracture::default(),
            threads: 1,
        }
    }
}

impl EngineParams {
    pub fn validate(&self) -> Result<(), CoreError> {
        check(
            "engine.friction",
            self.friction,
            self.friction >= 0.0,
            "must be >= 0",
        )?;
        check(
            "engine.rotation_stiffness_factor",
            self.rotation_stiffness_factor,
            self.rotation_stiffness_factor >= 0.0,
            "must be >= 0",
        )?;
        check(
            "engine.threads",
            self.threads as f64,
            self.threads >= 1 && self.threads <= 1024,
            "must be in 1..=1024",
        )?;
        if let Fracture::DruckerPrager(dp) = self.fracture {
            check(
                "fracture.alpha",
                dp.alpha,
                dp.alpha.abs() < 1.0,
                "must be in (-1, 1)",
            )?;
        }
        Ok(())
    }
}

/// Energies after the last step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Energy {
    /// Kinetic energy (translation + rotation), J.
    pub kinetic_j: f64,
    /// Work done against the internal forces since the start, J: the stored elastic energy of a
    /// conservative elastic sample (plus what broken pairs took with them after fracture).
    pub internal_work_j: f64,
}

/// A running simulation.
pub struct Simulation {
    state: State,
    material: Material,
    params: EngineParams,
    constants: StepConstants,
    boundary: Option<Box<dyn BoundaryCondition>>,
    pool: rayon::ThreadPool,
    partials: Vec<Partial>,
    timers: StageTimers,
    energy: Energy,
    time_s: f64,
    steps: u64,
    broken: usize,
}

impl std::fmt::Debug for Simulation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Simulation")
            .field("n_automata", &self.state.n_automata())
            .field("n_pairs", &self.state.n_pairs())
            .field("dt_s", &self.constants.dt)
            .field("steps", &self.steps)
            .finish()
    }
}

impl Simulation {
    /// Builds the state of `sample` at rest, resolves dt and builds the thread pool.
    pub fn new(
        sample: &Sample,
        material: &Material,
        params: &EngineParams,
    ) -> Result<Simulation, CoreError> {
        material.validate()?;
        params.validate()?;
        let dt = timestep::resolve(
            material,
            sample.brick.diameter_m,
            params.dt_factor,
            params.dt_s,
        )?;
        let state = State::new(sample, material, params.surface_rule)?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(params.threads)
            .build()
            .map_err(|e| CoreError::ThreadPool {
                threads: params.threads,
                reason: e.to_string(),
            })?;
        let constants = StepConstants::new(
            material,
            state.radius,
            dt,
            params.friction,
            params.predictor,
            params.fracture,
        );
        let constants = StepConstants {
            rotation: crate::law::RotationLaw::scaled(material, params.rotation_stiffness_factor),
            ..constants
        };
        let chunks = state.n_automata().div_ceil(AUTOMATON_CHUNK);
        Ok(Simulation {
            state,
            material: *material,
            params: *params,
            constants,
            boundary: None,
            pool,
            partials: vec![Partial::default(); chunks],
            timers: StageTimers::default(),
            energy: Energy::default(),
            time_s: 0.0,
            steps: 0,
            broken: 0,
        })
    }

    /// Installs a boundary condition; `groups[g]` lists the automata of group g + 1.
    pub fn set_boundary(
        &mut self,
        boundary: Box<dyn BoundaryCondition>,
        groups: &[&[u32]],
    ) -> Result<(), CoreError> {
        if groups.len() + 1 > crate::boundary::MAX_GROUPS {
            return Err(CoreError::BadSample {
                reason: "too many boundary groups".into(),
            });
        }
        let n = self.state.n_automata() as u32;
        for (g, members) in groups.iter().enumerate() {
            for &a in members.iter() {
                if a >= n {
                    return Err(CoreError::BadSample {
                        reason: format!("boundary group {} names automaton {a} >= {n}", g + 1),
                    });
                }
                self.state.automata.group[a as usize] = (g + 1) as u8;
            }
        }
        self.boundary = Some(boundary);
        Ok(())
    }

    /// Advances one step. Fails only when the state became non-finite; the state is then left
    /// as it was computed, for inspection.
    pub fn step(&mut self) -> Result<(), CoreError> {
        let (half, end) = match &self.boundary {
            Some(b) => (
                b.prescribed(self.time_s + 0.5 * self.constants.dt),
                b.prescribed(self.time_s + self.constants.dt),
            ),
            None => (Prescribed::default(), Prescribed::default()),
        };
        let Simulation {
            state,
            constants,
            pool,
            partials,
            timers,
            ..
        } = self;
        let out = pool.install(|| step(state, constants, &half, &end, partials, timers));
        self.steps += 1;
        self.time_s += self.constants.dt;
        self.broken += out.newly_broken;
        self.energy.kinetic_j = out.kinetic;
        self.energy.internal_work_j -= out.work;
        if let Some(a) = out.non_finite {
            return Err(CoreError::NonFinite {
                step: self.steps,
                automaton: a,
            });
        }
        Ok(())
    }

    pub fn state(&self) -> &State {
        &self.state
    }

    /// Mutable access for set-up (initial velocities, imposed displacements in tests). Changing
    /// positions between steps is seen by the next step as a displacement increment.
    pub fn state_mut(&mut self) -> &mut State {
        &mut self.state
    }

    pub fn material(&self) -> &Material {
        &self.material
    }

    pub fn params(&self) -> &EngineParams {
        &self.params
    }

    pub fn dt_s(&self) -> f64 {
        self.constants.dt
    }

    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Pairs broken so far.
    pub fn broken_pairs(&self) -> usize {
        self.broken
    }

    pub fn energy(&self) -> Energy {
        self.energy
    }

    pub fn timers(&self) -> &StageTimers {
        &self.timers
    }

    pub fn threads(&self) -> usize {
        self.params.threads
    }

    /// Σ F_z of the internal forces on the automata of `members` (a reaction force), N.
    pub fn force_z_on(&self, members: &[u32]) -> f64 {
        members
            .iter()
            .map(|&a| self.state.automata.force[a as usize][2])
            .sum()
    }
}
