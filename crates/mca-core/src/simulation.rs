//! A simulation: the state, the resolved constants, the thread pool and the boundary condition,
//! stepped through [`Simulation::step`].
//!
//! Owns: validation of the engine parameters (once, at construction: the step itself never fails
//! except through the non-finite chokepoint), the explicit parallelism (a rayon pool of
//! `threads` workers, faer-style: no global pool), the step workspace (allocated here once, so
//! the step allocates nothing), the energy account and the step counter.
//! Knows nothing about scenes, observers or files.

use mca_lattice::Sample;

use crate::boundary::{BoundaryCondition, Prescribed};
use crate::contact::ContactSearch;
use crate::error::{CoreError, check};
use crate::fracture::Fracture;
use crate::law::{RotationLaw, RotationLawKind};
use crate::material::Material;
use crate::state::State;
use crate::step::{
    AUTOMATON_CHUNK, Partial, Predictor, StageTimers, StepConstants, max_criterion_ratio,
    refresh_forces, step,
};
use crate::surface::SurfaceRule;
use crate::timestep;
use crate::workspace::StepWorkspace;

/// The numerical settings of the explicit integrator: how the equations are stepped, not what
/// they say. Within their accepted ranges the time step and the predictor change a result only
/// by the integration error, and `threads` not at all. Every field has a documented default
/// ([`Numerics::default`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Numerics {
    /// dt = dt_factor · R / c_p. Default [`timestep::DEFAULT_DT_FACTOR`] (0.5); dt may not exceed
    /// [`timestep::stable_limit`] (0.6 R/c_s with the harmonic-mean rotation law, lowered by
    /// a stiffer law: 0.74 R/c_p at ν = 0.3 with the default Eq. 14 law).
    pub dt_factor: f64,
    /// An explicit time step in s; overrides `dt_factor` and is checked against the same limit.
    pub dt_s: Option<f64>,
    /// Mean-stress predictor. Default [`Predictor::TwoPass`].
    pub predictor: Predictor,
    /// Worker threads of the simulation's own rayon pool (≥ 1). Default 1. Results are
    /// bit-identical for every value.
    pub threads: usize,
}

impl Default for Numerics {
    fn default() -> Self {
        Numerics {
            dt_factor: timestep::DEFAULT_DT_FACTOR,
            dt_s: None,
            predictor: Predictor::TwoPass,
            threads: 1,
        }
    }
}

impl Numerics {
    /// Checks what can be checked without the material. The time step is checked when it is
    /// resolved ([`timestep::resolve`], in [`Simulation::new`]): its limit depends on the
    /// material's wave speeds and on the rotation law.
    pub fn validate(&self) -> Result<(), CoreError> {
        check(
            "engine.threads",
            self.threads as f64,
            self.threads >= 1 && self.threads <= 1024,
            "must be in 1..=1024",
        )
    }
}

/// The physical model of the pair interaction beyond the material constants: the free-surface
/// rule, what a broken pair still transmits, the relative-rotation law and the fracture
/// criterion, several of them choices the paper leaves open. Changing any of them changes the
/// physics, so a scene records every one. Every field has a documented default
/// ([`InteractionModel::default`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InteractionModel {
    /// Free-surface rule. Default [`SurfaceRule::FaceArea`].
    pub surface_rule: SurfaceRule,
    /// Coulomb friction coefficient μ_f of broken pairs in contact (≥ 0; +inf: no cap, broken
    /// pairs keep their full shear and moment in compression). Default 0, a model choice rather
    /// than a measured value: the paper describes an unlinked pair only by what it no longer
    /// resists and gives no friction, so the default adds nothing to that description and the
    /// pair resists overlap only (docs/model.md "Broken pairs" gives the reasoning and the
    /// study behind it; the reference code's examples use 0.3). Because the value is a choice,
    /// the CLI does not fall back on it silently: a scene in which pairs can break must state
    /// `engine.friction`.
    pub friction: f64,
    /// The relative-rotation law (its specific stiffness k_ij). Default
    /// [`RotationLawKind::PaperEq14`], k = G_i + G_j.
    pub rotation_law: RotationLawKind,
    /// A sensitivity factor on the relative-rotation stiffness k_ij of `rotation_law`. Default
    /// 1; 0 switches the moment off.
    pub rotation_stiffness_factor: f64,
    /// Fracture criterion. Default Mises (S0).
    pub fracture: Fracture,
    /// New contacts ([`crate::contact`]): automata that were not neighbours at the start get an
    /// unlinked pair when they come within d of each other, so that they resist overlap. Default
    /// off: the pair list is the packing's nearest neighbours for the whole run, as in the
    /// paper's description (pairs are formed in the initial structure) and the reference code.
    pub new_contacts: bool,
}

impl Default for InteractionModel {
    fn default() -> Self {
        InteractionModel {
            surface_rule: SurfaceRule::FaceArea,
            friction: 0.0,
            rotation_law: RotationLawKind::PaperEq14,
            rotation_stiffness_factor: 1.0,
            fracture: Fracture::default(),
            new_contacts: false,
        }
    }
}

impl InteractionModel {
    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<(), CoreError> {
        // +inf is allowed: broken pairs keep their full shear and moment in compression
        if self.friction != f64::INFINITY {
            check(
                "engine.friction",
                self.friction,
                self.friction >= 0.0,
                "must be >= 0 (or inf)",
            )?;
        }
        check(
            "engine.rotation_stiffness_factor",
            self.rotation_stiffness_factor,
            self.rotation_stiffness_factor >= 0.0,
            "must be >= 0",
        )?;
        self.fracture.validate()
    }
}

/// Everything the engine needs besides the sample and the material: how it integrates
/// ([`Numerics`]) and what it integrates ([`InteractionModel`]). Kept as one value so that the
/// constructors take one argument; the default is both parts' defaults.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EngineParams {
    /// How the equations are stepped.
    pub numerics: Numerics,
    /// What the equations say about a pair, beyond the material.
    pub model: InteractionModel,
}

impl EngineParams {
    /// Validates both parts (the model, then the numerics).
    pub fn validate(&self) -> Result<(), CoreError> {
        self.model.validate()?;
        self.numerics.validate()
    }
}

/// The smallest Poisson's ratio the explicit engine accepts with `predictor`. The mean-stress
/// coupling D = 1 − 2G/(3K) = 3ν/(1+ν) is the contraction factor of the fixed point σm = f(σm)
/// the predictors solve; it falls below −1 for ν < −0.25, where each repeated pass multiplies
/// the error by |D| > 1. Each limit lies inside the range in which loading runs with that
/// predictor were measured right, with a margin to where they went non-finite or, for lagged,
/// silently wrong: two-pass −0.5, four-pass −0.25 (|D| = 1), lagged −0.2 (|D| = 0.75). The
/// measurements are in docs/stability-extremes.md ("Mean-stress coupling: ν per predictor").
/// Lagged runaways at D > 0 are stopped by [`Simulation::check_energy_balance`].
pub fn min_explicit_poisson_ratio(predictor: Predictor) -> f64 {
    match predictor {
        Predictor::TwoPass => -0.5,
        Predictor::FourPass => -0.25,
        Predictor::Lagged => -0.2,
    }
}

/// The largest Poisson's ratio the explicit engine accepts (every predictor). A limit of
/// accuracy, not of stability: the engine is stable up to ν → 0.5, but E_eff comes out
/// increasingly high against the static equilibrium of the same brick as ν → 0.5. The limit
/// keeps that bias within 3 %, the paper's criterion for the solid brick, with the plain end
/// layers of the earlier surface rule, which set it; the default rule's loaded-face end layers
/// leave less bias, so the limit could rise, but not before runs to fracture above 0.49 are
/// checked. The measurements, per rule and predictor, are in docs/stability-extremes.md (the
/// ν rows of the table and "Mean-stress coupling: ν per predictor").
pub const MAX_EXPLICIT_POISSON_RATIO: f64 = 0.49;

/// Refuses a material the explicit engine is not stable or accurate for with `predictor` (the
/// static solver, which has no predictor, takes every ν of [`Material::validate`]).
pub fn check_explicit_material(material: &Material, predictor: Predictor) -> Result<(), CoreError> {
    let min_nu = min_explicit_poisson_ratio(predictor);
    let nu = material.poisson_ratio;
    if (min_nu..=MAX_EXPLICIT_POISSON_RATIO).contains(&nu) {
        return Ok(());
    }
    Err(CoreError::PoissonRatioUnstable {
        nu,
        predictor: predictor.name(),
        min_nu,
        max_nu: MAX_EXPLICIT_POISSON_RATIO,
        coupling: material.many_body_coefficient(),
        hint: match predictor {
            Predictor::TwoPass => {
                "the static solver (`mca modulus`, [run] solver = \"static\") computes E_eff and \
                 ν_eff for any ν in (-1, 0.5)"
            }
            _ => {
                "engine.predictor = \"two-pass\" takes [-0.5, 0.49], and the static solver \
                 (`mca modulus`) computes E_eff and ν_eff for any ν in (-1, 0.5)"
            }
        },
    })
}

/// A run stops as unstable when the kinetic energy exceeds this factor times the work done on
/// the sample, W = KE + W_int (energy conservation: KE ≤ W, since the stored elastic energy and
/// the dissipation are ≥ 0). The factor 2 sits between the two measured populations: healthy
/// runs stay just below KE/W = 1 at every measured extreme of the inputs, runaways reach
/// tens (docs/stability-extremes.md, "The energy detector").
pub const ENERGY_RUNAWAY_FACTOR: f64 = 2.0;

/// Energies after the last step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Energy {
    /// Kinetic energy (translation + rotation), J.
    pub kinetic_j: f64,
    /// Work done against the internal forces since the start, J: the stored elastic energy of a
    /// conservative elastic sample (plus what broken pairs took with them after fracture).
    pub internal_work_j: f64,
}

/// The evolving part of a [`Simulation`] between two steps: the state, the energy account, the
/// clock and the counters. Restored into a simulation built from the same sample, material and
/// engine parameters ([`Simulation::restore`]), it continues bit-identically to the simulation
/// it was taken from: the step reads nothing else that changes (the boundary condition is a
/// function of time, the workspace holds nothing between steps), and every value is kept as its
/// exact bits. The stage timers are not part of it: they measure the machine, not the run.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SimulationSnapshot {
    state: State,
    energy: Energy,
    time_s: f64,
    steps: u64,
    broken: usize,
    dt_s: f64,
    /// The new-contact search's positions and counters (with new contacts on).
    contact_search: Option<ContactSearch>,
}

impl SimulationSnapshot {
    /// The steps completed when the snapshot was taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    pub fn state(&self) -> &State {
        &self.state
    }
}

/// A rayon pool of `threads` workers, the engine's own (faer-style: no global pool).
pub(crate) fn thread_pool(threads: usize) -> Result<rayon::ThreadPool, CoreError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| CoreError::ThreadPool {
            threads,
            reason: e.to_string(),
        })
}

/// A running simulation.
pub struct Simulation {
    state: State,
    /// The stage scratch, kept out of `state` because its contents mean different things at
    /// different stages of a step and nothing outside the step should read them.
    workspace: StepWorkspace,
    /// Blocks of the pair stage's pair-ordered sums: one per worker; 0 gathers every
    /// automaton's sums over its pair list (the reference path the tests compare with).
    pair_blocks: usize,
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
    contact_search: Option<ContactSearch>,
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
        check_explicit_material(material, params.numerics.predictor)?;
        let rotation = RotationLaw::of(
            material,
            params.model.rotation_law,
            params.model.rotation_stiffness_factor,
        );
        let dt = timestep::resolve(
            material,
            sample.brick.diameter_m,
            rotation.stiffness(),
            params.numerics.dt_factor,
            params.numerics.dt_s,
        )?;
        let mut state = State::new(sample, material, params.model.surface_rule)?;
        if params.numerics.predictor == Predictor::Lagged {
            // σm^(n−1), which only this predictor reads
            state.automata.mean_stress_prev = state.automata.mean_stress.clone();
        }
        let pool = thread_pool(params.numerics.threads)?;
        let contact_search = params
            .model
            .new_contacts
            .then(|| pool.install(|| ContactSearch::start(&mut state)))
            .transpose()?;
        let constants = StepConstants::new(
            material,
            state.radius,
            dt,
            params.model.friction,
            params.numerics.predictor,
            params.model.fracture,
        );
        let constants = StepConstants {
            rotation,
            ..constants
        };
        let chunks = state.n_automata().div_ceil(AUTOMATON_CHUNK);
        let pair_blocks = pool.current_num_threads();
        let workspace = StepWorkspace::new(&state, pair_blocks);
        Ok(Simulation {
            state,
            workspace,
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
            contact_search,
            pair_blocks,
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
            workspace,
            constants,
            pool,
            partials,
            timers,
            ..
        } = self;
        let out = pool.install(|| step(state, workspace, constants, &half, &end, partials, timers));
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
        self.search_contacts_if_due()?;
        Ok(())
    }

    /// Lists the new contacts when an automaton has moved by half the skin since the last
    /// search (with new contacts on), and resizes the step workspace to the longer pair list.
    fn search_contacts_if_due(&mut self) -> Result<(), CoreError> {
        let Simulation {
            state,
            pool,
            contact_search,
            workspace,
            pair_blocks,
            ..
        } = self;
        let Some(search) = contact_search.as_mut() else {
            return Ok(());
        };
        if search.due(state) && pool.install(|| search.run(state))? > 0 {
            *workspace = StepWorkspace::new(state, *pair_blocks);
        }
        Ok(())
    }

    /// The new-contact searches run so far and the pairs they added (`None` with new contacts
    /// off).
    pub fn contact_searches(&self) -> Option<(u64, usize)> {
        self.contact_search
            .as_ref()
            .map(|s| (s.searches, s.pairs_added))
    }

    /// The evolving part of the simulation now, to continue from later ([`Simulation::restore`]).
    pub fn snapshot(&self) -> SimulationSnapshot {
        SimulationSnapshot {
            state: self.state.clone(),
            energy: self.energy,
            time_s: self.time_s,
            steps: self.steps,
            broken: self.broken,
            dt_s: self.constants.dt,
            contact_search: self.contact_search.clone(),
        }
    }

    /// Continues from `snapshot`: afterwards the simulation steps exactly as the one the snapshot
    /// was taken from. Refused ([`CoreError::CheckpointMismatch`]) unless the snapshot comes from
    /// a simulation of the same sample (the same automata, pairs, masses, volumes, areas,
    /// strengths and boundary groups) with the same time step, so that a snapshot of another
    /// run cannot be continued as if it were this one.
    pub fn restore(&mut self, snapshot: SimulationSnapshot) -> Result<(), CoreError> {
        let mismatch = |what: &str| CoreError::CheckpointMismatch {
            reason: format!("its {what} differ from this run's; it belongs to another run"),
        };
        if snapshot.dt_s.to_bits() != self.constants.dt.to_bits() {
            return Err(CoreError::CheckpointMismatch {
                reason: format!(
                    "its time step {:e} s differs from this run's {:e} s; it belongs to another run",
                    snapshot.dt_s, self.constants.dt
                ),
            });
        }
        let (new, old) = (&snapshot.state, &self.state);
        if snapshot.contact_search.is_some() != self.contact_search.is_some() {
            return Err(mismatch("new-contact settings"));
        }
        // with new contacts the snapshot lists the sample's pairs, then those its searches added
        let grown = self.contact_search.is_some();
        let pairs_fit = if grown {
            new.n_pairs() >= old.n_pairs()
        } else {
            new.n_pairs() == old.n_pairs()
        };
        if new.n_automata() != old.n_automata() || !pairs_fit {
            return Err(CoreError::CheckpointMismatch {
                reason: format!(
                    "it has {} automata and {} pairs, this run {} and {}; it belongs to another run",
                    new.n_automata(),
                    new.n_pairs(),
                    old.n_automata(),
                    old.n_pairs()
                ),
            });
        }
        let (na, oa) = (&new.automata, &old.automata);
        let (np, op) = (&new.pairs, &old.pairs);
        let m = op.first.len();
        // the sample's adjacency never changes; the appended pairs bring their own
        let same_sample_adjacency = np.adjacency == op.adjacency;
        let same_topology = np.first == op.first
            && np.second == op.second
            && np.appended_start == op.appended_start
            && np.appended_pairs == op.appended_pairs;
        if !same_sample_adjacency
            || !(same_topology
                || grown && np.first[..m] == op.first[..] && np.second[..m] == op.second[..])
        {
            return Err(mismatch("pairs"));
        }
        if na.mass.to_bits() != oa.mass.to_bits()
            || na.inertia.to_bits() != oa.inertia.to_bits()
            || na.volume != oa.volume
            || na.strength.to_bits() != oa.strength.to_bits()
            || na.group != oa.group
            || !op.area.is_prefix_of(&np.area)
            || np.sample_pairs != op.sample_pairs
            || new.automata.mean_stress_prev.len() != old.automata.mean_stress_prev.len()
            || new.radius.to_bits() != old.radius.to_bits()
            || new.surface_rule != old.surface_rule
        {
            return Err(mismatch("automaton or pair constants"));
        }
        let mut state = snapshot.state;
        // keep the arrays shared with the sample instead of holding the snapshot's copy
        state.pairs.adjacency = op.adjacency.clone();
        if same_topology {
            state.pairs.first = op.first.clone();
            state.pairs.second = op.second.clone();
        }
        self.workspace = StepWorkspace::new(&state, self.pair_blocks);
        self.state = state;
        self.contact_search = snapshot.contact_search;
        self.energy = snapshot.energy;
        self.time_s = snapshot.time_s;
        self.steps = snapshot.steps;
        self.broken = snapshot.broken;
        Ok(())
    }

    /// The cheap instability detector of a loaded run: fails when the kinetic energy exceeds
    /// [`ENERGY_RUNAWAY_FACTOR`] times the work done on the sample (KE + W_int), i.e. when the
    /// step has been creating energy, long before the state overflows to non-finite. Only for
    /// runs that start at rest (a free vibration started with random velocities has W = KE_0).
    pub fn check_energy_balance(&self) -> Result<(), CoreError> {
        let Energy {
            kinetic_j,
            internal_work_j,
        } = self.energy;
        let work = kinetic_j + internal_work_j;
        if kinetic_j > 0.0 && kinetic_j > ENERGY_RUNAWAY_FACTOR * work {
            return Err(CoreError::EnergyRunaway {
                step: self.steps,
                kinetic_j,
                work_j: work,
            });
        }
        Ok(())
    }

    pub fn state(&self) -> &State {
        &self.state
    }

    /// Recomputes the forces, torques and stresses of the automata from the pair histories as
    /// they stand, moving nothing (for a state set up through [`Simulation::state_mut`] between
    /// steps, such as the elastic start of a loading run), and returns the kinetic energy.
    pub(crate) fn refresh_forces(&mut self) -> f64 {
        let Simulation {
            state,
            constants,
            pool,
            partials,
            ..
        } = self;
        pool.install(|| refresh_forces(state, constants, partials));
        self.partials.iter().map(|p| p.kinetic).sum()
    }

    /// After [`Simulation::refresh_forces`]: the largest ratio of a bonded pair's equivalent
    /// stress to its strength under the simulation's criterion (None when fracture is off).
    pub(crate) fn max_criterion_ratio(&self) -> Option<f64> {
        let (a, p) = (&self.state.automata, &self.state.pairs);
        self.pool.install(|| match &self.constants.fracture {
            Fracture::None => None,
            Fracture::Mises(c) => Some(max_criterion_ratio(a, p, c)),
            Fracture::DruckerPrager(c) => Some(max_criterion_ratio(a, p, c)),
        })
    }

    /// Sets the clock and the energy account of a state set up between steps: the time
    /// `time_s` of the loading it stands at, the work `internal_work_j` done against the
    /// internal forces to reach it and the kinetic energy `kinetic_j` it has. The step counter
    /// is left alone: it counts the steps computed.
    pub(crate) fn set_clock(&mut self, time_s: f64, internal_work_j: f64, kinetic_j: f64) {
        self.time_s = time_s;
        self.energy = Energy {
            kinetic_j,
            internal_work_j,
        };
    }

    /// Memory held by the state, the step workspace and, with new contacts on, the search's
    /// reference positions, in bytes (capacities of every array).
    pub fn memory_bytes(&self) -> usize {
        let search = self.contact_search.as_ref().map_or(0, |s| {
            s.reference.capacity() * std::mem::size_of::<[f64; 3]>()
        });
        self.state.memory_bytes() + self.workspace.memory_bytes() + search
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
        self.params.numerics.threads
    }

    /// Σ F_z of the internal forces on the automata of `members` (a reaction force), N.
    pub fn force_z_on(&self, members: &[u32]) -> f64 {
        members
            .iter()
            .map(|&a| self.state.automata.force[a as usize][2])
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use mca_lattice::{BrickSpec, Packing, PoreSpec};

    use super::*;

    /// The number of components whose bits differ (a count, not a dump of every value).
    fn differing<const N: usize>(x: &[[f64; N]], y: &[[f64; N]]) -> usize {
        x.iter()
            .flatten()
            .zip(y.iter().flatten())
            .filter(|(u, v)| u.to_bits() != v.to_bits())
            .count()
    }

    /// `refresh_forces` recomputes, from the histories a step leaves, the forces, torques and
    /// stresses that step's gather wrote, bit for bit: the elastic start relies on it to seed a
    /// run with the state a step would have produced (the contact arms must be formed as the
    /// pair stage forms them).
    #[test]
    fn refresh_forces_reproduces_the_gather_of_a_step() {
        let sample = Sample::build(
            BrickSpec {
                packing: Packing::Fcc,
                diameter_m: 1e-6,
                base: 5.0,
                height: 6.0,
            },
            PoreSpec {
                porosity: 0.2,
                seed: 3,
                ..PoreSpec::default()
            },
        )
        .unwrap();
        let mut sim = Simulation::new(
            &sample,
            &Material::zro2(f64::INFINITY),
            &EngineParams::default(),
        )
        .unwrap();
        // an irregular motion, so that every pair carries normal, shear and moment histories
        // and unequal strains ε_ij ≠ ε_ji
        for (i, (v, w)) in {
            let a = &mut sim.state_mut().automata;
            a.velocity.iter_mut().zip(a.angular_velocity.iter_mut())
        }
        .enumerate()
        {
            let x = i as f64;
            *v = [(1.3 * x).sin(), (0.7 * x).cos(), (2.1 * x).sin()];
            *w = [
                1e5 * (0.9 * x).cos(),
                1e5 * (1.7 * x).sin(),
                1e5 * (0.4 * x).cos(),
            ];
        }
        for _ in 0..40 {
            sim.step().unwrap();
        }
        let a = &sim.state().automata;
        let (force, torque, stress) = (a.force.clone(), a.torque.clone(), a.stress.clone());
        sim.refresh_forces();
        let a = &sim.state().automata;
        assert_eq!(differing(&a.force, &force), 0, "force components differ");
        assert_eq!(differing(&a.torque, &torque), 0, "torque components differ");
        assert_eq!(differing(&a.stress, &stress), 0, "stress components differ");
    }

    /// The pair stage's pair-ordered sums give the CSR gather's forces, torques, stresses,
    /// trajectories and energies bit for bit, through fracture and with new contacts appended
    /// to the pair list: the same run with the blocks planned and without them (the gather of
    /// every automaton over its pair list). With the blocks, the run without new contacts takes
    /// the fused pair stage and gather throughout (its rings wrap around many times in this
    /// brick); the run with them takes it until the first contacts are appended, then the
    /// separate stages with per-automaton sums.
    #[test]
    fn pair_ordered_sums_equal_the_csr_gather() {
        let sample = Sample::build(
            BrickSpec {
                packing: Packing::Fcc,
                diameter_m: 1e-6,
                base: 6.0,
                height: 9.0,
            },
            PoreSpec {
                porosity: 0.3,
                seed: 5,
                ..PoreSpec::default()
            },
        )
        .unwrap();
        let run = |threads: usize, blocks: bool, new_contacts: bool| {
            let mut params = EngineParams {
                numerics: Numerics {
                    threads,
                    ..Numerics::default()
                },
                ..EngineParams::default()
            };
            params.model.new_contacts = new_contacts;
            let mut sim = Simulation::new(&sample, &Material::zro2(2e8), &params).unwrap();
            if !blocks {
                sim.pair_blocks = 0;
                sim.workspace = StepWorkspace::new(&sim.state, 0);
            } else {
                // short runs of the fused pass, so that its rings wrap around in this brick
                sim.workspace = StepWorkspace::with_runs(&sim.state, threads, 8);
            }
            let bc = crate::boundary::UniaxialCompression {
                velocity_m_s: 20.0,
                ramp_time_s: 1e-9,
            };
            sim.set_boundary(Box::new(bc), &[&sample.bottom, &sample.top])
                .unwrap();
            for _ in 0..600 {
                sim.step().unwrap();
            }
            sim
        };
        for new_contacts in [false, true] {
            let reference = run(1, false, new_contacts);
            assert!(reference.workspace.blocks.is_empty());
            assert!(reference.broken_pairs() > 0, "the run must break pairs");
            if new_contacts {
                let added = reference.contact_searches().unwrap().1;
                assert!(added > 0, "the run must add contacts");
            }
            for threads in [1, 2, 3] {
                let sim = run(threads, true, new_contacts);
                assert!(!sim.workspace.blocks.is_empty());
                assert_eq!(sim.workspace.fused(), !new_contacts);
                if !new_contacts {
                    let ring = sim.workspace.ring_len;
                    let n = sim.state().n_automata();
                    assert!(ring < n / threads, "ring {ring}, {n} automata");
                }
                let (a, b) = (&sim.state().automata, &reference.state().automata);
                let at = format!("{threads} threads, new contacts {new_contacts}");
                assert_eq!(differing(&a.position, &b.position), 0, "positions, {at}");
                assert_eq!(differing(&a.force, &b.force), 0, "forces, {at}");
                assert_eq!(differing(&a.torque, &b.torque), 0, "torques, {at}");
                assert_eq!(differing(&a.stress, &b.stress), 0, "stresses, {at}");
                assert_eq!(sim.broken_pairs(), reference.broken_pairs());
                let (e, f) = (sim.energy(), reference.energy());
                assert_eq!(
                    e.kinetic_j.to_bits(),
                    f.kinetic_j.to_bits(),
                    "kinetic, {at}"
                );
                assert_eq!(
                    e.internal_work_j.to_bits(),
                    f.internal_work_j.to_bits(),
                    "work, {at}"
                );
            }
        }
    }
}
