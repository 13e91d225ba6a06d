//! Typed errors of sample construction. Each names the field and its allowed range.

use thiserror::Error;

/// Why a sample could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LatticeError {
    #[error("sample.base = {base} is out of range: must be a finite number >= 2 (units of d)")]
    BaseOutOfRange { base: f64 },
    #[error("sample.height = {height} is out of range: must be a finite number >= 2 (units of d)")]
    HeightOutOfRange { height: f64 },
    #[error(
        "sample.diameter_m = {diameter} is out of range: must be in [{min:e}, {max}] m",
        min = crate::brick::MIN_DIAMETER_M,
        max = crate::brick::MAX_DIAMETER_M
    )]
    DiameterOutOfRange { diameter: f64 },
    #[error("sample.porosity = {porosity} is out of range: must be in [0, 1)")]
    PorosityOutOfRange { porosity: f64 },
    #[error(
        "sample.pore_size = {pore_size} is out of range: must be in 1..=8 (1 = single automata)"
    )]
    PoreSizeOutOfRange { pore_size: u32 },
    #[error(
        "sample.porosity = {porosity} asks for {requested} pores but only {eligible} sites may be \
         removed (loading layers are kept intact: set sample.keep_loading_layers = false or lower the porosity)"
    )]
    TooManyPores {
        porosity: f64,
        requested: usize,
        eligible: usize,
    },
    #[error(
        "the sample has no solid path between its loading layers (porosity {porosity}): nothing would carry load"
    )]
    NoLoadPath { porosity: f64 },
    #[error(
        "sample.base = {base}, sample.height = {height}: the brick is too large (its sites would \
         exceed the u32 id range of about 4.29e9)"
    )]
    TooLarge { base: f64, height: f64 },
}
