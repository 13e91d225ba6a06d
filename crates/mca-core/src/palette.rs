//! [`Palette`]: an array of f64 that takes few distinct values, stored as one byte per entry
//! indexing a table of those values (as an indexed-colour image stores its pixels).
//!
//! The state uses it for the pairs' contact areas, which the surface rule sets from a handful
//! of cases (the bulk's area times the face and end-layer factors a pair qualifies for): a byte
//! instead of an f64 saves 7 bytes per pair, about 40 per automaton. `palette[i]` reads entry
//! i, bit for bit the value it was given. Knows nothing about what the values mean.
//!
//! It does not suit the homogenisation volumes: those of surface automata are sums of
//! a (n·e)² over their pairs, whose last bits differ from site to site, so a porous sample has
//! thousands of distinct volumes.

use crate::error::CoreError;

/// The number of distinct values a palette can hold: the range of its index byte.
pub const PALETTE_SIZE: usize = 256;

/// An array of f64 with at most [`PALETTE_SIZE`] distinct values (compared bit for bit).
#[derive(Debug, Clone)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(try_from = "PaletteRepr", into = "PaletteRepr")
)]
pub struct Palette {
    index: Vec<u8>,
    /// The distinct values, in order of first appearance; entries past `n_values` are zero. Its
    /// length is the index byte's range, so that reading an entry needs no bounds check.
    table: [f64; PALETTE_SIZE],
    n_values: usize,
}

/// The serialised form of [`Palette`]: the table without its unused entries.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone)]
struct PaletteRepr {
    index: Vec<u8>,
    table: Vec<f64>,
}

impl Palette {
    /// The palette of `values`, in order; refused beyond [`PALETTE_SIZE`] distinct values.
    pub fn from_values(values: impl IntoIterator<Item = f64>) -> Result<Palette, CoreError> {
        let values = values.into_iter();
        let mut palette = Palette::default();
        // sized exactly, as a deserialised copy is (summaries report capacities)
        palette.index.reserve_exact(values.size_hint().0);
        for v in values {
            palette.extend(v, 1)?;
        }
        Ok(palette)
    }

    /// Appends `count` entries equal to `value`; refused (and nothing appended) when `value` is
    /// new and the table is full.
    pub fn extend(&mut self, value: f64, count: usize) -> Result<(), CoreError> {
        let known = self
            .distinct()
            .iter()
            .position(|t| t.to_bits() == value.to_bits());
        let slot = match known {
            Some(slot) => slot,
            None if self.n_values < PALETTE_SIZE => {
                self.table[self.n_values] = value;
                self.n_values += 1;
                self.n_values - 1
            }
            None => {
                return Err(CoreError::BadSample {
                    reason: format!(
                        "more than {PALETTE_SIZE} distinct pair contact areas ({value} m² is new)"
                    ),
                });
            }
        };
        self.index.resize(self.index.len() + count, slot as u8);
        Ok(())
    }

    pub fn len(&self) -> usize {
        self.index.len()
    }

    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }

    /// The entries in order.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = f64> + '_ {
        self.index.iter().map(|&c| self.table[c as usize])
    }

    /// The distinct values, in order of first appearance.
    pub fn distinct(&self) -> &[f64] {
        &self.table[..self.n_values]
    }

    /// Whether the entries of `self` are the first entries of `longer`, bit for bit.
    pub fn is_prefix_of(&self, longer: &Palette) -> bool {
        self.len() <= longer.len()
            && self
                .iter()
                .zip(longer.iter())
                .all(|(a, b)| a.to_bits() == b.to_bits())
    }

    /// Bytes held: the index's capacity and the table.
    pub fn memory_bytes(&self) -> usize {
        self.index.capacity() + std::mem::size_of_val(&self.table)
    }
}

impl Default for Palette {
    fn default() -> Palette {
        Palette {
            index: Vec::new(),
            table: [0.0; PALETTE_SIZE],
            n_values: 0,
        }
    }
}

impl PartialEq for Palette {
    /// Equal when every entry is, bit for bit, whatever the order of the tables.
    fn eq(&self, other: &Palette) -> bool {
        self.len() == other.len() && self.is_prefix_of(other)
    }
}

impl Palette {
    /// The index bytes and the table they index: a kernel that cuts the bytes to its range
    /// reads entry k as `table[index[k] as usize]` without a bounds check on either.
    #[inline(always)]
    pub(crate) fn parts(&self) -> (&[u8], &[f64; PALETTE_SIZE]) {
        (&self.index, &self.table)
    }
}

impl std::ops::Index<usize> for Palette {
    type Output = f64;

    #[inline(always)]
    fn index(&self, i: usize) -> &f64 {
        &self.table[self.index[i] as usize]
    }
}

impl From<Palette> for PaletteRepr {
    fn from(p: Palette) -> PaletteRepr {
        PaletteRepr {
            table: p.distinct().to_vec(),
            index: p.index,
        }
    }
}

impl TryFrom<PaletteRepr> for Palette {
    type Error = String;

    fn try_from(r: PaletteRepr) -> Result<Palette, String> {
        let n = r.table.len();
        if n > PALETTE_SIZE || r.index.iter().any(|&c| c as usize >= n) {
            return Err(format!("a palette index outside its table of {n} values"));
        }
        let mut table = [0.0; PALETTE_SIZE];
        table[..n].copy_from_slice(&r.table);
        Ok(Palette {
            index: r.index,
            table,
            n_values: n,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Whatever the values (drawn from a few, as the surface rule's are), the palette reads
        /// back each one bit for bit and holds one table entry per distinct value.
        #[test]
        fn reads_back_every_value(picks in prop::collection::vec(0usize..6, 0..200)) {
            let choices = [1.0, 0.5, -0.0, 0.0, 1e-300, f64::INFINITY];
            let values: Vec<f64> = picks.iter().map(|&k| choices[k]).collect();
            let p = Palette::from_values(values.iter().copied()).unwrap();
            prop_assert_eq!(p.len(), values.len());
            for (i, v) in values.iter().enumerate() {
                prop_assert_eq!(p[i].to_bits(), v.to_bits());
            }
            let mut distinct: Vec<u64> = values.iter().map(|v| v.to_bits()).collect();
            distinct.sort_unstable();
            distinct.dedup();
            prop_assert_eq!(p.distinct().len(), distinct.len());
        }
    }

    #[test]
    fn a_full_table_refuses_a_new_value_and_keeps_its_entries() {
        let mut p = Palette::from_values((0..PALETTE_SIZE).map(|k| k as f64)).unwrap();
        assert!(p.extend(3.0, 2).is_ok(), "a known value is always accepted");
        let err = p.extend(-1.0, 5).unwrap_err();
        assert!(err.to_string().contains("256"), "{err}");
        assert_eq!(p.len(), PALETTE_SIZE + 2);
    }

    #[test]
    fn the_stored_form_round_trips_and_an_index_outside_its_table_is_refused() {
        let p = Palette::from_values([2.0, 3.0, 2.0]).unwrap();
        let back = Palette::try_from(PaletteRepr::from(p.clone())).unwrap();
        assert_eq!(back, p);
        let bad = PaletteRepr {
            index: vec![0, 2],
            table: vec![1.0, 2.0],
        };
        assert!(Palette::try_from(bad).is_err());
    }
}
