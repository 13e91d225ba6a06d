//! The many-body central interaction (docs/model.md "Laws"): the pair strain increment is split by
//! the equal-stress condition σ_ij = σ_ji and the pair stress grows by
//! Δσ = 2G Δε_ij + D Δσm_i, D = 1 − 2G/(3K). For one material and equal radii the closed forms
//! are Δε_ij = Δr/(2R) + D(Δσm_j − Δσm_i)/(4G), Δε_ji = Δr/R − Δε_ij and
//! Δσ = G Δr/R + ½ D (Δσm_i + Δσm_j), which keep σ_ij = σ_ji exactly at every update.
//!
//! This file is the one definition of the law's stiffness constants G/R and ½ D
//! ([`linear_stiffness`]): the explicit step and the quasi-static operator both take them from
//! here.

use crate::material::Material;

/// The stiffness constants of the normal law, linear in the increments: Δσ = (G/R) Δr +
/// ½ D (Δσm_i + Δσm_j).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalStiffness {
    /// G/R, Pa/m.
    pub g_over_r: f64,
    /// ½ D, D = 1 − 2G/(3K) the many-body coefficient.
    pub half_d: f64,
}

/// The stiffness constants of the normal law of `material` for automata of radius `radius`.
pub fn linear_stiffness(material: &Material, radius: f64) -> NormalStiffness {
    NormalStiffness {
        g_over_r: material.shear_modulus() / radius,
        half_d: 0.5 * material.many_body_coefficient(),
    }
}

/// Constants of the normal law for automata of radius R.
#[derive(Debug, Clone, Copy)]
pub struct NormalLaw {
    g_over_r: f64,
    half_d: f64,
    inv_2r: f64,
    inv_r: f64,
    d_over_4g: f64,
}

impl NormalLaw {
    pub fn new(material: &Material, radius: f64) -> NormalLaw {
        let g = material.shear_modulus();
        let d = material.many_body_coefficient();
        let k = linear_stiffness(material, radius);
        NormalLaw {
            g_over_r: k.g_over_r,
            half_d: k.half_d,
            inv_2r: 0.5 / radius,
            inv_r: 1.0 / radius,
            d_over_4g: d / (4.0 * g),
        }
    }

    /// G/R and ½ D (see [`linear_stiffness`]).
    pub fn stiffness(&self) -> NormalStiffness {
        NormalStiffness {
            g_over_r: self.g_over_r,
            half_d: self.half_d,
        }
    }

    /// (Δε_ij, Δε_ji, Δσ) for a distance increment `dr` and mean-stress increments of i and j.
    #[inline(always)]
    pub fn increment(&self, dr: f64, dsm_i: f64, dsm_j: f64) -> (f64, f64, f64) {
        let de_ij = dr * self.inv_2r + self.d_over_4g * (dsm_j - dsm_i);
        let de_ji = dr * self.inv_r - de_ij;
        let dsig = self.g_over_r * dr + self.half_d * (dsm_i + dsm_j);
        (de_ij, de_ji, dsig)
    }

    /// The stress increment alone (the trial pass of the predictor).
    #[inline(always)]
    pub fn stress_increment(&self, dr: f64, dsm_i: f64, dsm_j: f64) -> f64 {
        self.g_over_r * dr + self.half_d * (dsm_i + dsm_j)
    }

    /// The distance-only part G Δr/R (pass 1 of the predictor).
    #[inline(always)]
    pub fn strain_part(&self, dr: f64) -> f64 {
        self.g_over_r * dr
    }
}
