//! Typed errors of the engine. Each names the scene key it concerns (scene-style names such as
//! `material.young_modulus_pa`), so that the CLI can show them as they are.
//!
//! Owns: every way building or running a simulation can fail. Knows nothing about files.

use thiserror::Error;

/// Why a simulation could not be built, or why a run stopped early.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CoreError {
    /// A parameter is outside its physical or numerical range.
    #[error("{key} = {value} is out of range: {requirement}")]
    OutOfRange {
        key: &'static str,
        value: f64,
        requirement: &'static str,
    },
    /// The requested time step exceeds the measured stability limit.
    #[error(
        "engine.dt_s = {dt_s:e} is above the stable limit {limit_s:e} s ({max_factor:.3} R/c_p = 0.6 R/c_s, \
         measured in free vibration; see docs/performance.md): lower engine.dt_factor or engine.dt_s"
    )]
    TimeStepTooLarge {
        dt_s: f64,
        limit_s: f64,
        max_factor: f64,
    },
    /// The sample cannot be simulated (no automata, inconsistent pair list, ...).
    #[error("sample: {reason}")]
    BadSample { reason: String },
    /// The rayon pool could not be built.
    #[error("engine.threads = {threads}: could not build the thread pool: {reason}")]
    ThreadPool { threads: usize, reason: String },
    /// The state became non-finite (NaN or infinite) during a step.
    #[error(
        "the state became non-finite at step {step} (automaton {automaton}): the run is \
         numerically unstable (lower engine.dt_factor or the loading velocity)"
    )]
    NonFinite { step: u64, automaton: u32 },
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
