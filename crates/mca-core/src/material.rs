//! The material of the automata: elastic constants, density and strength, and the constants
//! derived from them (docs/model.md, "Units and conventions").
//!
//! Owns: validation of the physical constants and G = E/(2(1+ν)), K = E/(3(1−2ν)),
//! D = 1 − 2G/(3K) (the many-body coefficient, = λ/K), c_p = √((K + 4G/3)/ρ).
//! Physical constants have no defaults: a forgotten one is a compile error, not a silent value.
//! Knows nothing about lattices or time stepping.

use crate::error::{CoreError, check};

/// The sane range of Young's modulus, Pa.
pub const MIN_YOUNG_MODULUS_PA: f64 = 1e3;
pub const MAX_YOUNG_MODULUS_PA: f64 = 1e13;
/// The sane range of the density, kg/m³.
pub const MIN_DENSITY_KG_M3: f64 = 1.0;
pub const MAX_DENSITY_KG_M3: f64 = 1e5;
/// The smallest strength σc / E accepted.
pub const MIN_STRENGTH_TO_MODULUS: f64 = 1e-6;

/// A single isotropic, linear-elastic, brittle material (the paper's ZrO2: E = 80 GPa, ν = 0.3).
///
/// With the `serde` feature this is also the scene's `[material]` table: every key required.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(deny_unknown_fields)
)]
pub struct Material {
    /// Young's modulus E of the automaton material, Pa (> 0).
    pub young_modulus_pa: f64,
    /// Poisson's ratio ν, in (−1, 0.5).
    pub poisson_ratio: f64,
    /// Density ρ, kg/m³ (> 0). Quasi-static results do not depend on it; the time step does.
    pub density_kg_m3: f64,
    /// Strength σc of the automata, Pa (> 0): a bonded pair breaks when the Mises stress of its
    /// pair-averaged tensor exceeds min(σc_i, σc_j). `f64::INFINITY` disables fracture.
    pub strength_pa: f64,
}

impl Material {
    /// ZrO2 of the seed paper with an assumed strength (the paper's σc is not in the text; its
    /// Fig. 8 peaks near 2 GPa) and an assumed density 6000 kg/m³.
    pub fn zro2(strength_pa: f64) -> Material {
        Material {
            young_modulus_pa: 80e9,
            poisson_ratio: 0.3,
            density_kg_m3: 6000.0,
            strength_pa,
        }
    }

    /// Checks every constant, naming the key of the first bad one.
    pub fn validate(&self) -> Result<(), CoreError> {
        // sane ranges, not only positive ones: outside them the value is a unit slip, and at the
        // extremes (1e308, 1e-300) the derived constants overflow or underflow double precision
        check(
            "material.young_modulus_pa",
            self.young_modulus_pa,
            (MIN_YOUNG_MODULUS_PA..=MAX_YOUNG_MODULUS_PA).contains(&self.young_modulus_pa),
            "must be in [1e3, 1e13] Pa (1 kPa to 10 TPa: every solid, diamond is 1.2e12)",
        )?;
        check(
            "material.poisson_ratio",
            self.poisson_ratio,
            self.poisson_ratio > -1.0 && self.poisson_ratio < 0.5,
            "must be in (-1, 0.5)",
        )?;
        check(
            "material.density_kg_m3",
            self.density_kg_m3,
            (MIN_DENSITY_KG_M3..=MAX_DENSITY_KG_M3).contains(&self.density_kg_m3),
            "must be in [1, 1e5] kg/m³ (aerogels to beyond osmium's 22 590)",
        )?;
        // infinity is allowed here: it means "no fracture"
        // the floor is relative: a strength below 1e-6 E breaks every pair at the first step
        if self.strength_pa.is_nan()
            || self.strength_pa < MIN_STRENGTH_TO_MODULUS * self.young_modulus_pa
        {
            return Err(CoreError::OutOfRange {
                key: "material.strength_pa",
                value: self.strength_pa,
                requirement: "must be >= 1e-6 × material.young_modulus_pa (inf disables fracture)",
            });
        }
        Ok(())
    }

    /// Shear modulus G = E/(2(1+ν)).
    pub fn shear_modulus(&self) -> f64 {
        self.young_modulus_pa / (2.0 * (1.0 + self.poisson_ratio))
    }

    /// Bulk modulus K = E/(3(1−2ν)).
    pub fn bulk_modulus(&self) -> f64 {
        self.young_modulus_pa / (3.0 * (1.0 - 2.0 * self.poisson_ratio))
    }

    /// The many-body coefficient D = 1 − 2G/(3K) = λ/K (docs/model.md, "Laws"; the paper's garbled "1 − 2G/K"
    /// would make the bulk modulus K/3).
    pub fn many_body_coefficient(&self) -> f64 {
        1.0 - 2.0 * self.shear_modulus() / (3.0 * self.bulk_modulus())
    }

    /// Lamé's first parameter λ = K − 2G/3.
    pub fn lame_lambda(&self) -> f64 {
        self.bulk_modulus() - 2.0 * self.shear_modulus() / 3.0
    }

    /// P-wave speed c_p = √((K + 4G/3)/ρ), m/s.
    pub fn p_wave_speed(&self) -> f64 {
        ((self.bulk_modulus() + 4.0 * self.shear_modulus() / 3.0) / self.density_kg_m3).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zro2_constants() {
        let m = Material::zro2(2e9);
        assert!((m.shear_modulus() - 30.769_230_769e9).abs() < 1e3);
        assert!((m.bulk_modulus() - 66.666_666_667e9).abs() < 1e3);
        assert!((m.many_body_coefficient() - 0.692_307_692).abs() < 1e-9);
        assert!((m.p_wave_speed() - 4236.9).abs() < 0.5);
    }

    #[test]
    fn bad_values_name_their_key() {
        let mut m = Material::zro2(2e9);
        m.young_modulus_pa = -1.0;
        let e = m.validate().unwrap_err().to_string();
        assert!(
            e.starts_with(
                "material.young_modulus_pa = -1 is out of range: must be in [1e3, 1e13] Pa"
            ),
            "{e}"
        );
        // sane ranges: a unit slip is refused, not only a sign error
        for (e_pa, rho, sigma) in [
            (1e308, 6000.0, 2e9),
            (80e9, 1e-300, 2e9),
            (80e9, 6000.0, 1e-300),
        ] {
            let m = Material {
                young_modulus_pa: e_pa,
                density_kg_m3: rho,
                strength_pa: sigma,
                ..Material::zro2(2e9)
            };
            assert!(m.validate().is_err(), "E {e_pa}, ρ {rho}, σc {sigma}");
        }
        assert!(Material::zro2(f64::INFINITY).validate().is_ok());
        let mut m = Material::zro2(2e9);
        m.poisson_ratio = 0.5;
        assert!(
            m.validate()
                .unwrap_err()
                .to_string()
                .starts_with("material.poisson_ratio = 0.5")
        );
        let mut m = Material::zro2(2e9);
        m.density_kg_m3 = f64::NAN;
        assert!(
            m.validate()
                .unwrap_err()
                .to_string()
                .starts_with("material.density_kg_m3 = NaN")
        );
        let mut m = Material::zro2(f64::INFINITY);
        assert!(m.validate().is_ok());
        m.strength_pa = 0.0;
        assert!(m.validate().is_err());
    }
}
