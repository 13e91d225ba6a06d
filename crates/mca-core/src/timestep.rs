//! The time step: dt = f · R / c_p with c_p = √((K + 4G/3)/ρ) and R = d/2 (docs/model.md, "Time step").
//!
//! Owns: the default factor, the stable limit measured in undamped free vibration with the
//! two-pass predictor (docs/performance.md, "Stability"), and the refusal of a dt above it.
//! The limit is set by the shear wave speed c_s = √(G/ρ), not by c_p.
//! Knows nothing about the step itself.

use crate::error::CoreError;
use crate::material::Material;

/// Default dt factor f in dt = f·R/c_p. At ν = 0.3 this is 0.27 R/c_s, a factor 2.4 below the
/// measured divergence (0.64–0.69 R/c_s): margin for contact stiffening after fracture and for
/// the slow drift the two-pass predictor shows in porous samples at any dt (docs/performance.md).
pub const DEFAULT_DT_FACTOR: f64 = 0.5;

/// The stable limit in units of R/c_s, c_s = √(G/ρ), with the harmonic-mean rotation law
/// (k = G/2). Free vibration of a solid fcc brick (two-pass predictor, 3000–20 000 steps)
/// diverged at dt = 0.85–0.9 R/c_p for ν = −0.5, 0.95–1.0 for ν = 0, 1.05–1.1 for ν = 0.15–0.2
/// and 1.25–1.3 for ν = 0.3: in every case at 0.64–0.69 R/c_s, because the rotation mode of
/// an automaton against its neighbours, not the P wave, is the fastest. The accepted limit is
/// 0.6 R/c_s; a stiffer rotation law lowers it ([`rotation_dt_scale`]).
pub const MAX_SHEAR_DT_FACTOR: f64 = 0.6;

/// How much a relative-rotation stiffness k (Pa) lowers the stable limit, against the
/// harmonic-mean law (k = G/2) that [`MAX_SHEAR_DT_FACTOR`] was measured with.
///
/// Rule: an automaton rotating by θ against fixed neighbours meets, per fcc pair, the
/// shear of its contact point, torque S (r/2)² (2G/r) θ = S G r θ/2 on the two components ⊥ n
/// (2/3 of θ on average), and the moment S k (r/2) θ on all three. Summed over 12 pairs: the
/// rotational stiffness is S r (4G + 6k), so its frequency goes as √(4G + 6k) and the limit as
/// 1/√(4 + 6k/G), normalised to 1 at k = G/2 (7). Measured (free vibration of a solid base-6
/// brick, 6000 steps) with the Eq. 14 law, k = 2G, predicted scale √(7/16) = 0.66: divergence
/// between 0.82 and 0.85 R/c_p at ν = 0.3 and between 0.62 and 0.66 R/c_p at ν = 0, i.e. at
/// 0.44–0.47 R/c_s, 0.67–0.70 of the harmonic law's 0.64–0.69 R/c_s. A softer law than G/2
/// keeps the measured limit (scale capped at 1: other modes were not measured there).
pub fn rotation_dt_scale(material: &Material, rotation_stiffness_pa: f64) -> f64 {
    let k_over_g = rotation_stiffness_pa / material.shear_modulus();
    (7.0 / (4.0 + 6.0 * k_over_g)).sqrt().min(1.0)
}

/// The fastest accepted top-layer velocity as a fraction of c_p. Measured on a base-5 brick
/// (C = 0.1, seed 1, σc = 2 GPa, to 5 % strain, docs/stability-extremes.md): against v = 0.5 m/s,
/// E_eff moves by < 0.01 % up to 5 m/s and −0.1 % at 10 m/s, −2.0 % at 20 m/s (0.0047 c_p) and
/// −2.1 % at 50 m/s, where the strength is 6–7 % high (the dynamic overstress ρ c_p v).
pub const MAX_VELOCITY_FRACTION_OF_CP: f64 = 5e-3;

/// The fastest accepted loading velocity, m/s: [`MAX_VELOCITY_FRACTION_OF_CP`] · c_p.
pub fn max_loading_velocity(material: &Material) -> f64 {
    MAX_VELOCITY_FRACTION_OF_CP * material.p_wave_speed()
}

/// Refuses a loading velocity above [`max_loading_velocity`].
pub fn check_loading_velocity(material: &Material, velocity_m_s: f64) -> Result<(), CoreError> {
    let limit = max_loading_velocity(material);
    if velocity_m_s > limit {
        return Err(CoreError::LoadingTooFast {
            velocity_m_s,
            limit_m_s: limit,
            fraction: MAX_VELOCITY_FRACTION_OF_CP,
            c_p_m_s: material.p_wave_speed(),
        });
    }
    Ok(())
}

/// R / c_p for automata of diameter `d` (m): the time unit of the factor.
pub fn time_unit(material: &Material, diameter_m: f64) -> f64 {
    0.5 * diameter_m / material.p_wave_speed()
}

/// The largest accepted dt, s: [`MAX_SHEAR_DT_FACTOR`] · R / c_s, scaled by
/// [`rotation_dt_scale`] for the relative-rotation stiffness `rotation_stiffness_pa` (k of
/// [`crate::law::RotationLaw::stiffness`]).
pub fn stable_limit(material: &Material, diameter_m: f64, rotation_stiffness_pa: f64) -> f64 {
    let c_s = (material.shear_modulus() / material.density_kg_m3).sqrt();
    MAX_SHEAR_DT_FACTOR * rotation_dt_scale(material, rotation_stiffness_pa) * 0.5 * diameter_m
        / c_s
}

/// Resolves the time step: an explicit `dt_s` wins over `factor`. Refuses a dt above the
/// stable limit with a typed error.
pub fn resolve(
    material: &Material,
    diameter_m: f64,
    rotation_stiffness_pa: f64,
    factor: f64,
    dt_s: Option<f64>,
) -> Result<f64, CoreError> {
    let unit = time_unit(material, diameter_m);
    let limit = stable_limit(material, diameter_m, rotation_stiffness_pa);
    let dt = match dt_s {
        Some(dt) => {
            crate::error::check("engine.dt_s", dt, dt > 0.0, "must be > 0")?;
            dt
        }
        None => {
            crate::error::check("engine.dt_factor", factor, factor > 0.0, "must be > 0")?;
            factor * unit
        }
    };
    if dt > limit {
        let (key, value) = match dt_s {
            Some(dt) => ("engine.dt_s", dt),
            None => ("engine.dt_factor", factor),
        };
        return Err(CoreError::TimeStepTooLarge {
            key,
            value,
            dt_s: dt,
            limit_s: limit,
            max_factor: limit / unit,
        });
    }
    Ok(dt)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zro2_unit_and_refusal() {
        let m = Material::zro2(2e9);
        let harmonic = 0.5 * m.shear_modulus();
        let u = time_unit(&m, 1e-6);
        assert!((u - 1.18e-10).abs() < 0.01e-10);
        assert!((resolve(&m, 1e-6, harmonic, 0.5, None).unwrap() - 0.5 * u).abs() < 1e-25);
        let e = resolve(&m, 1e-6, harmonic, 1.5, None).unwrap_err();
        assert!(matches!(e, CoreError::TimeStepTooLarge { .. }));
        // ν = 0.3, harmonic-mean law: the limit is 0.6 R/c_s = 1.12 R/c_p
        assert!((stable_limit(&m, 1e-6, harmonic) / u - 1.122).abs() < 0.01);
        assert!(resolve(&m, 1e-6, harmonic, 1.1, None).is_ok());
        assert!(resolve(&m, 1e-6, harmonic, 1.15, None).is_err());
        // ν = 0: the limit falls to 0.85 R/c_p (measured divergence 0.95–1.0)
        let m0 = Material {
            poisson_ratio: 0.0,
            ..m
        };
        assert!(resolve(&m0, 1e-6, 0.5 * m0.shear_modulus(), 0.9, None).is_err());
        assert!(resolve(&m, 1e-6, harmonic, 0.5, Some(2.0 * u)).is_err());
        assert!(
            resolve(&m, 1e-6, harmonic, 0.5, Some(-1.0))
                .unwrap_err()
                .to_string()
                .starts_with("engine.dt_s = -1")
        );
    }

    /// The Eq. 14 law (k = 2G) lowers the limit by √(7/16) to 0.397 R/c_s = 0.742 R/c_p at
    /// ν = 0.3, below the measured divergence (0.82–0.85 R/c_p); the default 0.5 stays inside.
    #[test]
    fn a_stiffer_rotation_law_lowers_the_limit() {
        let m = Material::zro2(2e9);
        let u = time_unit(&m, 1e-6);
        let k = 2.0 * m.shear_modulus();
        let limit = stable_limit(&m, 1e-6, k) / u;
        assert!(
            (limit - 1.122 * (7.0f64 / 16.0).sqrt()).abs() < 0.005,
            "{limit}"
        );
        assert!(limit < 0.82);
        assert!(resolve(&m, 1e-6, k, DEFAULT_DT_FACTOR, None).is_ok());
        assert!(resolve(&m, 1e-6, k, 0.8, None).is_err());
        // softer than the harmonic mean: capped at the measured limit
        assert_eq!(
            stable_limit(&m, 1e-6, 0.0),
            stable_limit(&m, 1e-6, 0.5 * m.shear_modulus())
        );
    }
}
