//! Drucker–Prager: σ_eq = √(3 J2) + α I1 (tension-positive I1, so α > 0 makes the material
//! stronger in compression than in tension). α is a material property: no default.

use super::FractureCriterion;

#[derive(Debug, Clone, Copy, PartialEq)]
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
}
