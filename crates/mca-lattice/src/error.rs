//! Typed errors of sample construction. Each names the field and its allowed range.

use thiserror::Error;

/// A number as a message shows it: plain in the everyday range, in exponent form outside it.
fn shown(value: f64) -> String {
    let a = value.abs();
    if value == 0.0 || (1e-4..1e9).contains(&a) || !value.is_finite() {
        format!("{value}")
    } else {
        format!("{value:e}")
    }
}

/// Why a sample could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LatticeError {
    #[error(
        "sample.base = {} is out of range: must be a finite number >= 2 (units of d)",
        shown(*base)
    )]
    BaseOutOfRange { base: f64 },
    #[error(
        "sample.height = {} is out of range: must be a finite number >= 2 (units of d)",
        shown(*height)
    )]
    HeightOutOfRange { height: f64 },
    #[error(
        "sample.diameter_m = {} is out of range: must be in [{min:e}, {max}] m",
        shown(*diameter),
        min = crate::brick::MIN_DIAMETER_M,
        max = crate::brick::MAX_DIAMETER_M
    )]
    DiameterOutOfRange { diameter: f64 },
    #[error("sample.porosity = {} is out of range: must be in [0, 1)", shown(*porosity))]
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
