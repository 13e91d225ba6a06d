//! Fracture criteria, one file each, behind [`FractureCriterion`]: a scalar equivalent stress of
//! the pair-averaged tensor σ_(ij) = (σ_i q_ij + σ_j q_ji)/r_ij, compared with min(σc_i, σc_j)
//! (S0). A bonded pair whose equivalent stress exceeds it breaks irreversibly; the break takes
//! effect in the next step. Adding Mohr–Coulomb is one more file implementing the trait and one
//! variant of [`Fracture`].
//!
//! Knows nothing about arrays or stages.

use crate::error::CoreError;

pub mod drucker_prager;
pub mod mises;

pub use drucker_prager::DruckerPrager;
pub use mises::Mises;

/// A criterion: the equivalent stress of a symmetric tensor `[xx, yy, zz, yz, xz, xy]`.
pub trait FractureCriterion: Send + Sync {
    fn name(&self) -> &'static str;
    fn equivalent_stress(&self, s: &[f64; 6]) -> f64;
    /// Checks the criterion's own parameters (errors name the scene key, e.g. `fracture.alpha`).
    fn validate(&self) -> Result<(), CoreError> {
        Ok(())
    }
}

/// The criterion a simulation uses (an enum, so that the pair stage is monomorphised instead of
/// making one virtual call per pair).
///
/// With the `serde` feature this is also the scene's `[fracture]` table: `criterion` names the
/// variant (kebab-case) and the other keys are the criterion's own parameters, so a key that
/// the chosen criterion does not use is refused, and the error for an unknown criterion lists
/// the variants. Adding a criterion is one file implementing [`FractureCriterion`], one
/// variant here with its arm in [`Fracture::criterion`], and its arm in the step's dispatch.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(tag = "criterion", rename_all = "kebab-case", deny_unknown_fields)
)]
pub enum Fracture {
    /// No fracture (elastic runs).
    None,
    /// The seed paper's Huber–Mises–Hencky criterion (the default).
    Mises(Mises),
    /// Drucker–Prager, σ_eq = √(3 J2) + α I1.
    DruckerPrager(DruckerPrager),
}

impl Default for Fracture {
    fn default() -> Self {
        Fracture::Mises(Mises)
    }
}

impl Fracture {
    /// The criterion behind the variant; None when fracture is off.
    pub fn criterion(&self) -> Option<&dyn FractureCriterion> {
        match self {
            Fracture::None => None,
            Fracture::Mises(c) => Some(c),
            Fracture::DruckerPrager(c) => Some(c),
        }
    }

    /// The scene name of the criterion (`"none"` when fracture is off).
    pub fn name(&self) -> &'static str {
        self.criterion().map_or("none", |c| c.name())
    }

    /// Checks the criterion's parameters.
    pub fn validate(&self) -> Result<(), CoreError> {
        self.criterion().map_or(Ok(()), |c| c.validate())
    }
}
