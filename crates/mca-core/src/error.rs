//! Typed errors of the engine. Each names the scene key it concerns (scene-style names such as
//! `material.young_modulus_pa`), so that the CLI can show them as they are.
//!
//! Owns: every way building or running a simulation can fail. Knows nothing about files.

use thiserror::Error;

/// Why a simulation could not be built, or why a run stopped early.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CoreError {
    /// A parameter is outside its physical or numerical range.
    #[error("{key} = {} is out of range: {requirement}", shown(*value))]
    OutOfRange {
        key: &'static str,
        value: f64,
        requirement: &'static str,
    },
    /// The requested time step exceeds the measured stability limit.
    #[error(
        "{key} = {value:e} gives dt = {dt_s:e} s, above the stable limit {limit_s:e} s \
         ({max_factor:.3} R/c_p, the limit of free vibration; docs/model.md \"Time step\"): lower \
         {key}"
    )]
    TimeStepTooLarge {
        /// The key the time step came from: `engine.dt_s` when set, else `engine.dt_factor`.
        key: &'static str,
        value: f64,
        dt_s: f64,
        limit_s: f64,
        max_factor: f64,
    },
    /// The sample cannot be simulated (no automata, inconsistent pair list, ...).
    #[error("sample: {reason}")]
    BadSample { reason: String },
    /// A checkpoint does not belong to the run it was asked to continue (another sample,
    /// material, time step or scene).
    #[error("checkpoint: {reason}")]
    CheckpointMismatch { reason: String },
    /// The rayon pool could not be built.
    #[error("engine.threads = {threads}: could not build the thread pool: {reason}")]
    ThreadPool { threads: usize, reason: String },
    /// The state became non-finite (NaN or infinite) during a step.
    #[error(
        "the state became non-finite at step {step} (automaton {automaton}): the run is \
         numerically unstable (lower engine.dt_factor or the loading velocity)"
    )]
    NonFinite { step: u64, automaton: u32 },
    /// ν lies outside the range where the explicit engine's mean-stress coupling is stable
    /// and accurate with this predictor (docs/stability-extremes.md).
    #[error(
        "material.poisson_ratio = {nu} is outside the range of the explicit engine with \
         engine.predictor = \"{predictor}\": must be in [{min_nu}, {max_nu}] (mean-stress \
         coupling D = 3ν/(1+ν) = {coupling:.3}; outside the range compression runs go unstable \
         or wrong, docs/stability-extremes.md); {hint}"
    )]
    PoissonRatioUnstable {
        nu: f64,
        predictor: &'static str,
        min_nu: f64,
        max_nu: f64,
        coupling: f64,
        hint: &'static str,
    },
    /// The loading is too fast to be quasi-static (docs/stability-extremes.md).
    #[error(
        "loading.velocity_m_s = {velocity_m_s} is too fast for a quasi-static compression: must \
         be <= {limit_m_s:.3} m/s ({fraction} of the P-wave speed c_p = {c_p_m_s:.0} m/s; faster \
         loading biases E_eff and the strength, docs/stability-extremes.md)"
    )]
    LoadingTooFast {
        velocity_m_s: f64,
        limit_m_s: f64,
        fraction: f64,
        c_p_m_s: f64,
    },
    /// The loading ends before the smooth velocity ramp does: every row would carry inertia.
    #[error(
        "loading.max_strain = {max_strain} is reached inside the velocity ramp (the ramp alone \
         strains the sample by {ramp_strain:.3e} = v t_r / (2h)): E_eff would be fitted on the \
         accelerating part; raise loading.max_strain or lower loading.velocity_m_s or \
         loading.ramp_time_s"
    )]
    RampTooLong { max_strain: f64, ramp_strain: f64 },
    /// The kinetic energy exceeded the work the loading has done on the sample: the step is
    /// creating energy (a finite blow-up that has not overflowed yet).
    #[error(
        "the run became numerically unstable at step {step}: the kinetic energy {kinetic_j:.3e} J \
         exceeds twice the work done on the sample ({work_j:.3e} J), which energy conservation \
         forbids (lower engine.dt_factor, use engine.predictor = \"two-pass\", or see \
         docs/stability-extremes.md)"
    )]
    EnergyRunaway {
        step: u64,
        kinetic_j: f64,
        work_j: f64,
    },
    /// A static solve ([`crate::quasistatic`]) did not reach its tolerance.
    #[error(
        "static solve ({method}) did not converge: relative residual {relative_residual:e} after \
         {iterations} iterations (static.tolerance = {tolerance:e}); raise static.max_iterations \
         or static.tolerance"
    )]
    NotConverged {
        method: &'static str,
        iterations: usize,
        relative_residual: f64,
        tolerance: f64,
    },
    /// A static solve stopped making progress: its residual did not halve over `window`
    /// iterations, the signature of a singular operator (more iterations would not help).
    #[error(
        "static solve ({method}) stalled: the relative residual {relative_residual:e} did not \
         halve in the last {window} of {iterations} iterations (static.tolerance = \
         {tolerance:e}), so the stiffness is singular, e.g. automata held by a single bond \
         rotate freely with engine.rotation_stiffness_factor = 0; raising \
         static.max_iterations will not help: use the explicit solver (run.solver = \
         \"explicit\") or a rotation stiffness above 0"
    )]
    Stalled {
        method: &'static str,
        iterations: usize,
        window: usize,
        relative_residual: f64,
        tolerance: f64,
    },
}

/// Which side of the start of a run an error comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// Found while building or validating, before the first step or iteration: the input
    /// (scene, sample, parameters) must change. Nothing has been computed.
    Input,
    /// A run that started failed (instability, a solve that did not converge, the machine):
    /// what it computed so far may still be reported, marked incomplete.
    Run,
}

impl CoreError {
    /// Input or run failure, by variant (callers map exit codes from this, never from the text).
    pub fn kind(&self) -> ErrorKind {
        match self {
            CoreError::OutOfRange { .. }
            | CoreError::TimeStepTooLarge { .. }
            | CoreError::BadSample { .. }
            | CoreError::PoissonRatioUnstable { .. }
            | CoreError::LoadingTooFast { .. }
            | CoreError::RampTooLong { .. }
            | CoreError::CheckpointMismatch { .. } => ErrorKind::Input,
            CoreError::ThreadPool { .. }
            | CoreError::NonFinite { .. }
            | CoreError::EnergyRunaway { .. }
            | CoreError::NotConverged { .. }
            | CoreError::Stalled { .. } => ErrorKind::Run,
        }
    }
}

/// A number as a message shows it: plain in the everyday range, in exponent form outside it
/// (1e308 is not three hundred digits).
pub fn shown(value: f64) -> String {
    let a = value.abs();
    if value == 0.0 || (1e-4..1e9).contains(&a) || !value.is_finite() {
        format!("{value}")
    } else {
        format!("{value:e}")
    }
}

/// Checks `value` is finite and satisfies `ok`, or names the key.
pub(crate) fn check(
    key: &'static str,
    value: f64,
    ok: bool,
    requirement: &'static str,
) -> Result<(), CoreError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(CoreError::OutOfRange {
            key,
            value,
            requirement,
        })
    }
}
