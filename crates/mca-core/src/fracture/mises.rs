//! Huber–Mises–Hencky (S0 Eq. 5): σ_int = √(½[(σxx−σyy)² + (σyy−σzz)² + (σzz−σxx)²]
//! + 3(σxy² + σyz² + σxz²)).

use super::FractureCriterion;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Mises;

impl FractureCriterion for Mises {
    fn name(&self) -> &'static str {
        "mises"
    }

    #[inline(always)]
    fn equivalent_stress(&self, s: &[f64; 6]) -> f64 {
        let (a, b, c) = (s[0] - s[1], s[1] - s[2], s[2] - s[0]);
        (0.5 * (a * a + b * b + c * c) + 3.0 * (s[3] * s[3] + s[4] * s[4] + s[5] * s[5])).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniaxial_and_pure_shear() {
        assert!((Mises.equivalent_stress(&[0.0, 0.0, -2.0, 0.0, 0.0, 0.0]) - 2.0).abs() < 1e-15);
        assert!(
            (Mises.equivalent_stress(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0]) - 3f64.sqrt()).abs() < 1e-15
        );
        assert!(
            Mises
                .equivalent_stress(&[5.0, 5.0, 5.0, 0.0, 0.0, 0.0])
                .abs()
                < 1e-15
        );
    }
}
