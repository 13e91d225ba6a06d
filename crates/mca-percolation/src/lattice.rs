//! Built-in periodic lattices for the threshold estimator.
//!
//! Owns: [`LatticeKind`] (square, triangular, simple cubic, bcc, fcc), [`Lattice`]: a
//! periodic `L × L (× L)` arrangement of cubic cells with a small basis, compact `u32`
//! site ids, a precomputed neighbour table, and the displacement of every hop in cell
//! units (what the Newman–Ziff wrapping test needs).
//!
//! Must not know about: occupancy, clusters, random numbers or what the lattice is used
//! for. A lattice is pure geometry and adjacency.
//!
//! # Site numbering
//! A site is a cell `(x, y, z)` with `0 <= x, y, z < L` (`z = 0` in 2D) and a basis index
//! `b < basis_len`: `id = ((z * L + y) * L + x) * basis_len + b`.
//!
//! | kind | basis (in units of the cell edge) | sites | neighbours |
//! |---|---|---|---|
//! | square | (0,0) | L² | 4 |
//! | triangular | (0,0); square grid plus the (1,1) diagonal, i.e. a sheared triangular lattice | L² | 6 |
//! | simple cubic | (0,0,0) | L³ | 6 |
//! | bcc | (0,0,0), (½,½,½) — conventional cubic cell | 2 L³ | 8 |
//! | fcc | (0,0,0), (½,½,0), (½,0,½), (0,½,½) — conventional cubic cell | 4 L³ | 12 |
//!
//! For `L = 2` some neighbours coincide across the periodic wrap (the +x and −x neighbour
//! of a simple-cubic site are then the same site); such pairs appear twice, once per hop,
//! which is what a torus of that size is.

use std::fmt;
use std::str::FromStr;

/// Which built-in lattice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum LatticeKind {
    /// Square lattice, 4 neighbours.
    Square,
    /// Triangular lattice, 6 neighbours.
    Triangular,
    /// Simple cubic lattice, 6 neighbours.
    SimpleCubic,
    /// Body-centred cubic lattice, 8 neighbours.
    Bcc,
    /// Face-centred cubic lattice, 12 neighbours.
    Fcc,
}

impl LatticeKind {
    /// All kinds, in a fixed order.
    pub const ALL: [LatticeKind; 5] = [
        LatticeKind::Square,
        LatticeKind::Triangular,
        LatticeKind::SimpleCubic,
        LatticeKind::Bcc,
        LatticeKind::Fcc,
    ];

    /// Short name: `square`, `triangular`, `sc`, `bcc`, `fcc`.
    pub fn name(self) -> &'static str {
        match self {
            LatticeKind::Square => "square",
            LatticeKind::Triangular => "triangular",
            LatticeKind::SimpleCubic => "sc",
            LatticeKind::Bcc => "bcc",
            LatticeKind::Fcc => "fcc",
        }
    }

    /// Spatial dimension (2 or 3).
    pub fn dim(self) -> usize {
        match self {
            LatticeKind::Square | LatticeKind::Triangular => 2,
            _ => 3,
        }
    }

    /// Sites per cell.
    pub fn basis_len(self) -> usize {
        match self {
            LatticeKind::Bcc => 2,
            LatticeKind::Fcc => 4,
            _ => 1,
        }
    }

    /// Number of nearest neighbours of every site.
    pub fn coordination(self) -> usize {
        match self {
            LatticeKind::Square => 4,
            LatticeKind::Triangular | LatticeKind::SimpleCubic => 6,
            LatticeKind::Bcc => 8,
            LatticeKind::Fcc => 12,
        }
    }

    /// Published site-percolation threshold.
    ///
    /// square 0.59274621 (Newman & Ziff, PRL 85, 4104 (2000)); triangular 1/2 (exact);
    /// simple cubic 0.3116077 (Wang et al., PRE 87, 052107 (2013)); bcc 0.2459615 and
    /// fcc 0.19923517 (Lorenz & Ziff, J. Phys. A 31, 8147 (1998); Xu et al., Front.
    /// Phys. 9, 113 (2014)).
    pub fn published_pc(self) -> f64 {
        match self {
            LatticeKind::Square => 0.592_746_21,
            LatticeKind::Triangular => 0.5,
            LatticeKind::SimpleCubic => 0.311_607_7,
            LatticeKind::Bcc => 0.245_961_5,
            LatticeKind::Fcc => 0.199_235_17,
        }
    }
}

impl fmt::Display for LatticeKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for LatticeKind {
    type Err = LatticeError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        LatticeKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| LatticeError::UnknownKind {
                name: s.to_string(),
            })
    }
}

/// Why a [`Lattice`] could not be built.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LatticeError {
    /// The linear size must be at least 2 (at 1 a site would neighbour itself).
    #[error("lattice size {l} is too small (at least 2)")]
    SizeTooSmall { l: u32 },
    /// The site count must fit in a `u32` below `u32::MAX`.
    #[error("lattice size {l} gives too many sites for u32 ids ({sites} sites)")]
    TooManySites { l: u32, sites: u128 },
    /// Not one of the built-in names.
    #[error("unknown lattice '{name}' (square, triangular, sc, bcc, fcc)")]
    UnknownKind { name: String },
}

/// One hop of the neighbour table: to basis site `basis` in the cell shifted by `cell`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Hop {
    /// Cell shift (unwrapped), in cell units; the z entry is 0 in 2D.
    pub cell: [i32; 3],
    /// Basis index of the neighbour.
    pub basis: u32,
}

/// A periodic lattice of linear size `L` (in cells) with a precomputed neighbour table.
///
/// ```
/// use mca_percolation::{Lattice, LatticeKind};
///
/// let fcc = Lattice::new(LatticeKind::Fcc, 4).unwrap();
/// assert_eq!(fcc.n_sites(), 4 * 4 * 4 * 4);
/// assert_eq!(fcc.neighbours_of(0).len(), 12);
/// ```
#[derive(Debug, Clone)]
pub struct Lattice {
    kind: LatticeKind,
    l: u32,
    n_sites: u32,
    /// `hops[b]`: the hops of a site with basis index `b` (all of length `coordination`).
    hops: Vec<Vec<Hop>>,
    /// `table[site * z + k]`: the site reached by hop `k`.
    table: Vec<u32>,
}

impl Lattice {
    /// Build a lattice of `l` cells per side (`l >= 2`).
    pub fn new(kind: LatticeKind, l: u32) -> Result<Lattice, LatticeError> {
        if l < 2 {
            return Err(LatticeError::SizeTooSmall { l });
        }
        let sites = (l as u128).pow(kind.dim() as u32) * kind.basis_len() as u128;
        // the neighbour table holds sites × z entries; keep both within u32 / memory reason
        if sites >= u32::MAX as u128 || sites * kind.coordination() as u128 >= u32::MAX as u128 {
            return Err(LatticeError::TooManySites { l, sites });
        }
        let hops = hops_of(kind);
        let mut lat = Lattice {
            kind,
            l,
            n_sites: sites as u32,
            hops,
            table: Vec::new(),
        };
        let z = kind.coordination();
        let mut table = Vec::with_capacity(sites as usize * z);
        for site in 0..lat.n_sites {
            let (cell, b) = lat.coords(site);
            for hop in &lat.hops[b as usize] {
                let mut c = [0u32; 3];
                for a in 0..3 {
                    // rem_euclid: the periodic wrap, also for negative shifts
                    c[a] = (cell[a] as i64 + hop.cell[a] as i64).rem_euclid(l as i64) as u32;
                }
                table.push(lat.site(c, hop.basis));
            }
        }
        lat.table = table;
        Ok(lat)
    }

    /// Which lattice.
    pub fn kind(&self) -> LatticeKind {
        self.kind
    }

    /// Linear size in cells.
    pub fn l(&self) -> u32 {
        self.l
    }

    /// Number of sites: `L^dim * basis_len`.
    pub fn n_sites(&self) -> usize {
        self.n_sites as usize
    }

    /// Neighbours per site.
    pub fn coordination(&self) -> usize {
        self.kind.coordination()
    }

    /// Site id of cell `cell` (each entry `< L`; z ignored in 2D) and basis index `basis`.
    pub fn site(&self, cell: [u32; 3], basis: u32) -> u32 {
        let z = if self.kind.dim() == 2 { 0 } else { cell[2] };
        ((z * self.l + cell[1]) * self.l + cell[0]) * self.kind.basis_len() as u32 + basis
    }

    /// Cell and basis index of `site`.
    pub fn coords(&self, site: u32) -> ([u32; 3], u32) {
        let nb = self.kind.basis_len() as u32;
        let b = site % nb;
        let c = site / nb;
        (
            [c % self.l, (c / self.l) % self.l, c / (self.l * self.l)],
            b,
        )
    }

    /// The hops of a site with basis index `basis`: neighbour `k` of such a site is
    /// `neighbours_of(site)[k]`, reached by `hops(basis)[k]`.
    pub fn hops(&self, basis: u32) -> &[Hop] {
        &self.hops[basis as usize]
    }

    /// Neighbours of `site` (a slice of the precomputed table). Panics when
    /// `site >= n_sites`, like slice indexing.
    pub fn neighbours_of(&self, site: u32) -> &[u32] {
        let z = self.coordination();
        &self.table[site as usize * z..(site as usize + 1) * z]
    }

    /// Neighbour function in the shape [`crate::Clusters::from_neighbours`] takes.
    pub fn neighbours(&self, site: u32, buf: &mut Vec<u32>) {
        buf.extend_from_slice(self.neighbours_of(site));
    }

    /// Every nearest-neighbour bond once, as `(a, b)` with the hop listed from `a`
    /// (for `L = 2` a pair can appear twice, once per distinct hop).
    pub fn edges(&self) -> Vec<(u32, u32)> {
        let z = self.coordination();
        let mut out = Vec::with_capacity(self.n_sites() * z / 2);
        for site in 0..self.n_sites {
            let b = self.coords(site).1 as usize;
            for (k, &nb) in self.neighbours_of(site).iter().enumerate() {
                // keep each hop once: the one whose shift is lexicographically positive,
                // or, for a zero cell shift, the one to the larger basis index
                let hop = self.hops[b][k];
                if (hop.cell, hop.basis) > ([0, 0, 0], b as u32) {
                    out.push((site, nb));
                }
            }
        }
        out
    }
}

/// Hop tables. Positions are in half cell edges so that all basis vectors are integers;
/// a pair is a neighbour when its doubled separation has the nearest-neighbour length.
fn hops_of(kind: LatticeKind) -> Vec<Vec<Hop>> {
    if kind == LatticeKind::Triangular {
        // square grid plus one diagonal: the triangular lattice up to a shear
        let shifts = [
            [1, 0, 0],
            [-1, 0, 0],
            [0, 1, 0],
            [0, -1, 0],
            [1, 1, 0],
            [-1, -1, 0],
        ];
        return vec![shifts.iter().map(|&cell| Hop { cell, basis: 0 }).collect()];
    }
    let (basis, nn2): (&[[i32; 3]], i32) = match kind {
        LatticeKind::Square | LatticeKind::SimpleCubic => (&[[0, 0, 0]], 4),
        LatticeKind::Bcc => (&[[0, 0, 0], [1, 1, 1]], 3),
        LatticeKind::Fcc => (&[[0, 0, 0], [1, 1, 0], [1, 0, 1], [0, 1, 1]], 2),
        LatticeKind::Triangular => unreachable!("handled above"),
    };
    let zr = if kind.dim() == 2 { 0..=0 } else { -1..=1 };
    let mut out = Vec::new();
    for ps in basis {
        let mut hops = Vec::new();
        for dz in zr.clone() {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    for (t, pt) in basis.iter().enumerate() {
                        let d = [
                            2 * dx + pt[0] - ps[0],
                            2 * dy + pt[1] - ps[1],
                            2 * dz + pt[2] - ps[2],
                        ];
                        if d.iter().map(|v| v * v).sum::<i32>() == nn2 {
                            hops.push(Hop {
                                cell: [dx, dy, dz],
                                basis: t as u32,
                            });
                        }
                    }
                }
            }
        }
        out.push(hops);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coordination_and_site_counts() {
        for kind in LatticeKind::ALL {
            let lat = Lattice::new(kind, 5).unwrap();
            let expect = 5usize.pow(kind.dim() as u32) * kind.basis_len();
            assert_eq!(lat.n_sites(), expect, "{kind}");
            for b in 0..kind.basis_len() as u32 {
                assert_eq!(lat.hops(b).len(), kind.coordination(), "{kind} basis {b}");
            }
            assert_eq!(
                lat.edges().len(),
                expect * kind.coordination() / 2,
                "{kind}"
            );
        }
    }

    #[test]
    fn neighbour_relation_is_symmetric_and_distinct_for_l_at_least_3() {
        for kind in LatticeKind::ALL {
            let lat = Lattice::new(kind, 3).unwrap();
            for s in 0..lat.n_sites() as u32 {
                let nb = lat.neighbours_of(s);
                let mut sorted = nb.to_vec();
                sorted.sort_unstable();
                sorted.dedup();
                assert_eq!(sorted.len(), nb.len(), "{kind}: duplicate neighbour of {s}");
                assert!(!nb.contains(&s), "{kind}: {s} neighbours itself");
                for &t in nb {
                    assert!(
                        lat.neighbours_of(t).contains(&s),
                        "{kind}: {s}->{t} not symmetric"
                    );
                }
            }
        }
    }

    #[test]
    fn coords_round_trip() {
        let lat = Lattice::new(LatticeKind::Fcc, 3).unwrap();
        for s in 0..lat.n_sites() as u32 {
            let (c, b) = lat.coords(s);
            assert_eq!(lat.site(c, b), s);
        }
    }

    #[test]
    fn too_small_and_unknown_are_errors() {
        assert_eq!(
            Lattice::new(LatticeKind::Square, 1).unwrap_err(),
            LatticeError::SizeTooSmall { l: 1 }
        );
        assert!(matches!(
            Lattice::new(LatticeKind::Fcc, 1 << 12),
            Err(LatticeError::TooManySites { .. })
        ));
        assert!("hcp".parse::<LatticeKind>().is_err());
        assert_eq!("bcc".parse::<LatticeKind>(), Ok(LatticeKind::Bcc));
    }
}
