//! The time step: dt = f · R / c_p with c_p = √((K + 4G/3)/ρ) and R = d/2 (mca-model.md §6).
//!
//! Owns: the default factor, the stable limit measured in undamped free vibration with the
//! two-pass predictor (docs/performance.md, "Stability"), and the refusal of a dt above it.
//! Knows nothing about the step itself.

use crate::error::CoreError;
use crate::material::Material;

/// Default dt factor f in dt = f·R/c_p. Free vibration (no damping, 20 000+ steps) keeps the
/// total energy flat up to the limit below; 0.5 leaves a factor of two of margin for the
/// stiffening of contacts and the mean-stress coupling after fracture.
pub const DEFAULT_DT_FACTOR: f64 = 0.5;

/// Largest accepted dt factor. The two-pass predictor was measured energy-stable in free
/// vibration up to f = 1.0 (solid and porous bricks) and unstable above 1.1; requests above
/// 1.0 are refused, not run.
pub const MAX_DT_FACTOR: f64 = 1.0;

/// R / c_p for automata of diameter `d` (m): the time unit of the factor.
pub fn time_unit(material: &Material, diameter_m: f64) -> f64 {
    0.5 * diameter_m / material.p_wave_speed()
}

/// Resolves the time step: an explicit `dt_s` wins over `factor`. Refuses a dt above the
/// stable limit with a typed error.
pub fn resolve(
    material: &Material,
    diameter_m: f64,
    factor: f64,
    dt_s: Option<f64>,
) -> Result<f64, CoreError> {
    let unit = time_unit(material, diameter_m);
    let limit = MAX_DT_FACTOR * unit;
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
    // a small tolerance so that dt_factor = MAX_DT_FACTOR itself is accepted
    if dt > limit * (1.0 + 1e-12) {
        return Err(CoreError::TimeStepTooLarge {
            dt_s: dt,
            limit_s: limit,
            max_factor: MAX_DT_FACTOR,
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
        let u = time_unit(&m, 1e-6);
        assert!((u - 1.18e-10).abs() < 0.01e-10);
        assert!((resolve(&m, 1e-6, 0.5, None).unwrap() - 0.5 * u).abs() < 1e-25);
        let e = resolve(&m, 1e-6, 1.5, None).unwrap_err();
        assert!(matches!(e, CoreError::TimeStepTooLarge { .. }));
        assert!(resolve(&m, 1e-6, 0.5, Some(2.0 * u)).is_err());
        assert!(
            resolve(&m, 1e-6, 0.5, Some(-1.0))
                .unwrap_err()
                .to_string()
                .starts_with("engine.dt_s = -1")
        );
    }
}
