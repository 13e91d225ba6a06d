//! The relative-rotation moment of a bonded pair (docs/model.md "Relative rotation").
//!
//! The specific moment (Pa·m) acting on automaton i grows with the relative rotation of the two
//! automata, in increments: Δμ = k_ij q̄ (Δθ_j − Δθ_i), with the symmetric lever arm q̄ =
//! (q_ij + q_ji)/2 = r/2 (objective: a rigid rotation of a pre-stressed pair adds no moment) and
//! a specific stiffness k_ij (Pa) set by the [`RotationLawKind`]. The torque on i is +S μ, on j
//! −S μ. Bending and torsion share the stiffness. An affine deformation has no relative
//! rotation, so no kind changes the dense E and ν (checked by the dense-elasticity test).
//!
//! This file is the one definition of k_ij: the explicit step and the quasi-static operator
//! both take it from [`RotationLaw::stiffness`].

use crate::material::Material;

/// Which specific stiffness k_ij multiplies the relative rotation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum RotationLawKind {
    /// k_ij = G_i + G_j (2G for one material): the seed paper's Eq. 14, read as a sum of the two
    /// shear moduli (the extracted text has lost the operator; a product would be in Pa², and
    /// the extraction drops every '+'). The default.
    #[default]
    PaperEq14,
    /// k_ij = G_i G_j / (G_i + G_j) (G/2 for one material): the law of the MCA authors' public
    /// code, four times softer for one material. Kept for comparison with that code.
    HarmonicMean,
}

impl RotationLawKind {
    pub const ALL: [RotationLawKind; 2] =
        [RotationLawKind::PaperEq14, RotationLawKind::HarmonicMean];

    /// The name used in scene files (`engine.rotation_law`; the scene reads it through serde).
    pub fn name(self) -> &'static str {
        match self {
            RotationLawKind::PaperEq14 => "paper-eq14",
            RotationLawKind::HarmonicMean => "harmonic-mean",
        }
    }

    /// The specific stiffness k_ij (Pa) of a pair of automata with shear moduli `g_i`, `g_j`.
    pub fn pair_stiffness(self, g_i: f64, g_j: f64) -> f64 {
        match self {
            RotationLawKind::PaperEq14 => g_i + g_j,
            RotationLawKind::HarmonicMean => g_i * g_j / (g_i + g_j),
        }
    }
}

#[derive(Debug, Clone, Copy)]
pub struct RotationLaw {
    /// k_ij times the sensitivity factor, Pa.
    stiffness: f64,
}

impl RotationLaw {
    /// The default law ([`RotationLawKind::PaperEq14`]) of one material.
    pub fn new(material: &Material) -> RotationLaw {
        RotationLaw::of(material, RotationLawKind::default(), 1.0)
    }

    /// The law `kind` between two automata of `material`, its stiffness multiplied by `factor`
    /// (a sensitivity knob; 0 switches the moment off).
    pub fn of(material: &Material, kind: RotationLawKind, factor: f64) -> RotationLaw {
        let g = material.shear_modulus();
        RotationLaw {
            stiffness: kind.pair_stiffness(g, g) * factor,
        }
    }

    /// k_ij (Pa): Δμ = k_ij q̄ (Δθ_j − Δθ_i).
    pub fn stiffness(&self) -> f64 {
        self.stiffness
    }

    /// Δμ = k_ij q̄ (Δθ_j − Δθ_i) with q̄ = (q_ij + q_ji)/2. The symmetric arm keeps Δμ = 0 under
    /// a rigid rotation also when the pair's strains differ (q_ji Δθ − q_ij Δθ ≠ 0 would
    /// accumulate a moment in a rotating pre-stressed body, a frame-dependence).
    #[inline(always)]
    pub fn increment(&self, q_ij: f64, q_ji: f64, dth_i: [f64; 3], dth_j: [f64; 3]) -> [f64; 3] {
        let h = self.stiffness * 0.5 * (q_ij + q_ji);
        [
            h * (dth_j[0] - dth_i[0]),
            h * (dth_j[1] - dth_i[1]),
            h * (dth_j[2] - dth_i[2]),
        ]
    }
}
