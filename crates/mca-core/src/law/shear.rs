//! The tangential interaction (docs/model.md "Laws"): the stored shear stress τ is first rotated
//! objectively with the pair by Δψ = Δφ + (½(ω_i + ω_j)·n Δt) n (Rodrigues) and re-projected
//! onto the plane ⊥ n, then incremented by Δτ = 2G_iG_j/(q_ij G_j + q_ji G_i) Δu^t with
//! Δu^t = [r Δφ − q_ij Δθ_i − q_ji Δθ_j] × n (one material: 2G/(q_ij + q_ji) Δu^t = 2G Δu^t / r),
//! evaluated with the midpoint direction in the rotation term (see [`ShearLaw::increment`]).
//!
//! This file is the one definition of the shear stiffness 2G ([`linear_stiffness`]): the
//! explicit step and the quasi-static operator both take it from here.

use crate::material::Material;
use crate::state::{add, cross, dot, scale, sub};

/// The shear stiffness 2G (Pa) of `material`: for one material Δτ = (2G/r) Δu^t.
pub fn linear_stiffness(material: &Material) -> f64 {
    2.0 * material.shear_modulus()
}

/// Constants of the shear law.
#[derive(Debug, Clone, Copy)]
pub struct ShearLaw {
    two_g: f64,
}

impl ShearLaw {
    pub fn new(material: &Material) -> ShearLaw {
        ShearLaw {
            two_g: linear_stiffness(material),
        }
    }

    /// Δτ from the relative displacement of the contact points over the step:
    /// Δu^t = [r (n^(n+1) − n^n) − (q_ij Δθ_i + q_ji Δθ_j) × n_mid]⊥, projected onto the plane
    /// ⊥ n^(n+1), with n_mid = ½(n^n + n^(n+1)). The first term is S0's r Δφ × n; evaluating the
    /// rotation term at the midpoint direction makes a rigid rotation produce Δu = O(α³) per step
    /// instead of O(α²) (with n^(n+1) the error accumulates as G α²; the objectivity test of
    /// the integration tests measures it). q_ij + q_ji = r.
    #[inline(always)]
    pub fn increment(
        &self,
        r: f64,
        inv_r: f64,
        n_old: [f64; 3],
        n: [f64; 3],
        q_ij: f64,
        q_ji: f64,
        dth_i: [f64; 3],
        dth_j: [f64; 3],
    ) -> [f64; 3] {
        let n_mid = scale(add(n_old, n), 0.5);
        let qth = [
            q_ij * dth_i[0] + q_ji * dth_j[0],
            q_ij * dth_i[1] + q_ji * dth_j[1],
            q_ij * dth_i[2] + q_ji * dth_j[2],
        ];
        let du = sub(scale(sub(n, n_old), r), cross(qth, n_mid));
        let du = sub(du, scale(n, dot(du, n)));
        // 2G/(q_ij + q_ji) with q_ij + q_ji = r (the arms are rescaled to sum to r)
        scale(du, self.two_g * inv_r)
    }
}

/// Rotates `v` by the rotation vector `psi` (Rodrigues). Per-step angles are ~1e-6 rad, so the
/// coefficients sin θ/θ, (1 − cos θ)/θ² and cos θ come from their Taylor series (error below
/// 1e-17 for θ² < 1e-4) instead of libm calls; larger angles take the exact formula.
#[inline(always)]
pub fn rotate(v: [f64; 3], psi: [f64; 3]) -> [f64; 3] {
    Rotation::new(psi).apply(v)
}

/// A rotation by the rotation vector ψ with its Rodrigues coefficients computed once, so that
/// the pair stage rotates τ and μ with one set of coefficients.
#[derive(Debug, Clone, Copy)]
pub struct Rotation {
    psi: [f64; 3],
    c: f64,
    s: f64,
    k: f64,
}

impl Rotation {
    #[inline(always)]
    pub fn new(psi: [f64; 3]) -> Rotation {
        let t2 = dot(psi, psi);
        let (c, s, k) = if t2 < 1e-4 {
            let c = 1.0 - t2 * (0.5 - t2 * (1.0 / 24.0 - t2 * (1.0 / 720.0)));
            let s = 1.0 - t2 * (1.0 / 6.0 - t2 * (1.0 / 120.0 - t2 * (1.0 / 5040.0)));
            let k = 0.5 - t2 * (1.0 / 24.0 - t2 * (1.0 / 720.0 - t2 * (1.0 / 40320.0)));
            (c, s, k)
        } else {
            let t = t2.sqrt();
            (t.cos(), t.sin() / t, (1.0 - t.cos()) / t2)
        };
        Rotation { psi, c, s, k }
    }

    #[inline(always)]
    pub fn apply(&self, v: [f64; 3]) -> [f64; 3] {
        let (psi, c, s) = (self.psi, self.c, self.s);
        let pxv = cross(psi, v);
        let pv = dot(psi, v) * self.k;
        [
            c * v[0] + s * pxv[0] + pv * psi[0],
            c * v[1] + s * pxv[1] + pv * psi[1],
            c * v[2] + s * pxv[2] + pv * psi[2],
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn series_and_exact_rotation_agree_and_preserve_length() {
        let v = [0.3, -1.2, 0.7];
        for &ang in &[1e-7, 1e-3, 9e-3, 0.011, 0.5, 2.0] {
            let axis = [0.6, 0.0, 0.8];
            let psi = scale(axis, ang);
            let w = rotate(v, psi);
            assert!((dot(w, w) - dot(v, v)).abs() < 1e-14, "angle {ang}");
            // exact reference
            let (c, s) = (ang.cos(), ang.sin());
            let kv = cross(axis, v);
            let kd = dot(axis, v) * (1.0 - c);
            let e = [
                c * v[0] + s * kv[0] + kd * axis[0],
                c * v[1] + s * kv[1] + kd * axis[1],
                c * v[2] + s * kv[2] + kd * axis[2],
            ];
            for a in 0..3 {
                assert!((e[a] - w[a]).abs() < 1e-15, "angle {ang}");
            }
        }
    }
}
