//! Fracture criteria, one file each, behind [`FractureCriterion`]: a scalar equivalent stress of
//! the pair-averaged tensor σ_(ij) = (σ_i q_ij + σ_j q_ji)/r_ij, compared with min(σc_i, σc_j)
//! (S0). A bonded pair whose equivalent stress exceeds it breaks irreversibly; the break takes
//! effect in the next step. Adding Mohr–Coulomb is one more file implementing the trait and one
//! variant of [`Fracture`].
//!
//! Knows nothing about arrays or stages.

pub mod drucker_prager;
pub mod mises;

pub use drucker_prager::DruckerPrager;
pub use mises::Mises;

/// A criterion: the equivalent stress of a symmetric tensor `[xx, yy, zz, yz, xz, xy]`.
pub trait FractureCriterion: Send + Sync {
    fn name(&self) -> &'static str;
    fn equivalent_stress(&self, s: &[f64; 6]) -> f64;
}

/// The criterion a simulation uses (an enum, so that the pair stage is monomorphised instead of
/// making one virtual call per pair).
#[derive(Debug, Clone, Copy, PartialEq)]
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
