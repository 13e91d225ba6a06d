//! Huber–Mises–Hencky (S0 Eq. 5): σ_int = √(½[(σxx−σyy)² + (σyy−σzz)² + (σzz−σxx)²]
//! + 3(σxy² + σyz² + σxz²)).

use super::FractureCriterion;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Mises;

/// Mises has no parameters: read from an empty table, and a key in it is refused by name
/// (not as a type mismatch).
#[cfg(feature = "serde")]
impl<'de> serde::Deserialize<'de> for Mises {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct NoParameters;
        impl<'de> serde::de::Visitor<'de> for NoParameters {
            type Value = Mises;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("no parameters")
            }
            fn visit_unit<E>(self) -> Result<Mises, E> {
                Ok(Mises)
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut map: A,
            ) -> Result<Mises, A::Error> {
                match map.next_key::<String>()? {
                    None => Ok(Mises),
                    Some(key) => Err(serde::de::Error::custom(format!(
                        "unknown field `{key}`: criterion \"mises\" has no parameters"
                    ))),
                }
            }
        }
        d.deserialize_any(NoParameters)
    }
}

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
