//! The relative-rotation moment (mca-model.md §4; S0 Eq. 14's coefficient is unreadable, so the
//! reference code's stiffness is used): Δμ = G_iG_j/(G_i + G_j) (q_ji Δθ_j − q_ij Δθ_i), for one
//! material (G/2)(q_ji Δθ_j − q_ij Δθ_i), here with the symmetric arm q̄ = r/2 (objective). The torque on i is +S μ, on j −S μ. Bending and torsion
//! share the stiffness. An affine deformation has no relative rotation, so this law leaves the
//! dense E and ν untouched (checked by the dense-elasticity test).

use crate::material::Material;

#[derive(Debug, Clone, Copy)]
pub struct RotationLaw {
    half_g: f64,
}

impl RotationLaw {
    pub fn new(material: &Material) -> RotationLaw {
        RotationLaw::scaled(material, 1.0)
    }

    /// The law with its stiffness multiplied by `factor` (0 switches it off).
    pub fn scaled(material: &Material, factor: f64) -> RotationLaw {
        RotationLaw {
            half_g: 0.5 * material.shear_modulus() * factor,
        }
    }

    /// Δμ = (G/2) q̄ (Δθ_j − Δθ_i) with q̄ = (q_ij + q_ji)/2 = r/2. For q_ij = q_ji this is the
    /// reference law; the symmetric arm keeps Δμ = 0 under a rigid rotation also when the pair's
    /// strains differ (q_ji Δθ − q_ij Δθ ≠ 0 would accumulate a moment in a rotating pre-stressed
    /// body, a frame-dependence).
    #[inline(always)]
    pub fn increment(&self, q_ij: f64, q_ji: f64, dth_i: [f64; 3], dth_j: [f64; 3]) -> [f64; 3] {
        let h = self.half_g * 0.5 * (q_ij + q_ji);
        [
            h * (dth_j[0] - dth_i[0]),
            h * (dth_j[1] - dth_i[1]),
            h * (dth_j[2] - dth_i[2]),
        ]
    }
}
