//! Drucker–Prager: σ_eq = √(3 J2) + α I1 (tension-positive I1, so α > 0 makes the material
//! stronger in compression than in tension). α is a material property: no default.

use super::FractureCriterion;
use crate::error::{CoreError, check};

#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(deny_unknown_fields)
)]
pub struct DruckerPrager {
    /// Pressure sensitivity α (dimensionless).
    pub alpha: f64,
}

impl FractureCriterion for DruckerPrager {
    fn name(&self) -> &'static str {
        "drucker-prager"
    }

    #[inline(always)]
    fn equivalent_stress(&self, s: &[f64; 6]) -> f64 {
        super::Mises.equivalent_stress(s) + self.alpha * (s[0] + s[1] + s[2])
    }

    /// |α| < 1: at α = ±1 the criterion no longer bounds hydrostatic stress of one sign.
    fn validate(&self) -> Result<(), CoreError> {
        check(
            "fracture.alpha",
            self.alpha,
            self.alpha.abs() < 1.0,
            "must be in (-1, 1)",
        )
    }
}
