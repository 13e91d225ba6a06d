//! Packings of equal automata: face-centred cubic (the paper's) and simple cubic.
//!
//! Owns: the integer lattice of each packing, its nearest-neighbour offsets, and the
//! automaton's contact area and cell volume as functions of the nearest-neighbour
//! distance `d`. Knows nothing about samples, pores or forces.
//!
//! Integer coordinates: for fcc, site (i, j, k) with i + j + k even sits at
//! (i, j, k) · d/√2 (so a cubic cell of edge a0 = d√2 spans two units); for sc, site
//! (i, j, k) sits at (i, j, k) · d.

/// A packing of equal automata with nearest-neighbour distance `d`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "lowercase")
)]
pub enum Packing {
    /// Face-centred cubic: rhombic-dodecahedron automata, 12 neighbours.
    Fcc,
    /// Simple cubic: cube automata, 6 neighbours.
    #[cfg_attr(feature = "serde", serde(rename = "sc"))]
    SimpleCubic,
}

const FCC_OFFSETS: [[i32; 3]; 12] = [
    [1, 1, 0],
    [1, -1, 0],
    [-1, 1, 0],
    [-1, -1, 0],
    [1, 0, 1],
    [1, 0, -1],
    [-1, 0, 1],
    [-1, 0, -1],
    [0, 1, 1],
    [0, 1, -1],
    [0, -1, 1],
    [0, -1, -1],
];

const SC_OFFSETS: [[i32; 3]; 6] = [
    [1, 0, 0],
    [-1, 0, 0],
    [0, 1, 0],
    [0, -1, 0],
    [0, 0, 1],
    [0, 0, -1],
];

impl Packing {
    pub const ALL: [Packing; 2] = [Packing::Fcc, Packing::SimpleCubic];

    /// The name used in scene files (`sample.packing`; the scene reads it through serde) and
    /// reports.
    pub fn name(self) -> &'static str {
        match self {
            Packing::Fcc => "fcc",
            Packing::SimpleCubic => "sc",
        }
    }

    /// Number of nearest neighbours of an interior site.
    pub fn coordination(self) -> usize {
        self.neighbour_offsets().len()
    }

    /// Integer offsets to the nearest neighbours.
    pub fn neighbour_offsets(self) -> &'static [[i32; 3]] {
        match self {
            Packing::Fcc => &FCC_OFFSETS,
            Packing::SimpleCubic => &SC_OFFSETS,
        }
    }

    /// Length of one integer-coordinate unit, in units of `d`.
    pub fn unit(self) -> f64 {
        match self {
            Packing::Fcc => std::f64::consts::FRAC_1_SQRT_2,
            Packing::SimpleCubic => 1.0,
        }
    }

    /// Whether integer coordinates (i, j, k) are a site of this packing.
    pub fn is_site(self, ijk: [i32; 3]) -> bool {
        match self {
            Packing::Fcc => (ijk[0] + ijk[1] + ijk[2]).rem_euclid(2) == 0,
            Packing::SimpleCubic => true,
        }
    }

    /// Contact area of one pair: fcc S = d²/(2√2) (a rhombic-dodecahedron face), sc S = d².
    pub fn contact_area(self, d: f64) -> f64 {
        match self {
            Packing::Fcc => d * d / (2.0 * std::f64::consts::SQRT_2),
            Packing::SimpleCubic => d * d,
        }
    }

    /// Volume of one automaton: fcc V = d³/√2, sc V = d³. Equals N_c · S · (d/2) / 3
    /// (the pyramids on the contact faces fill the cell exactly).
    pub fn cell_volume(self, d: f64) -> f64 {
        match self {
            Packing::Fcc => d * d * d / std::f64::consts::SQRT_2,
            Packing::SimpleCubic => d * d * d,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pyramids_fill_the_cell() {
        // V = (1/3) · N_c · S · R with R = d/2: the contact faces are the faces of the cell.
        for p in [Packing::Fcc, Packing::SimpleCubic] {
            let d = 1.7;
            let pyramids = p.coordination() as f64 * p.contact_area(d) * (d / 2.0) / 3.0;
            assert!((pyramids - p.cell_volume(d)).abs() < 1e-12 * p.cell_volume(d));
        }
    }

    #[test]
    fn offsets_are_at_distance_d_and_symmetric() {
        for p in [Packing::Fcc, Packing::SimpleCubic] {
            for o in p.neighbour_offsets() {
                let len2: i32 = o.iter().map(|c| c * c).sum();
                let len = (len2 as f64).sqrt() * p.unit();
                assert!((len - 1.0).abs() < 1e-12, "{p:?} {o:?}");
                assert!(p.is_site(*o));
                let neg = [-o[0], -o[1], -o[2]];
                assert!(p.neighbour_offsets().contains(&neg));
            }
        }
    }
}
