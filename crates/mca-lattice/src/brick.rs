//! Bricks: the full lattice of a packing in an a × a × h box, its loading layers,
//! and the flat nearest-neighbour pair list of the automata that remain after pores.
//!
//! Owns: site enumeration (z-y-x order, which is already cache-local for the physics),
//! renumbering after removal, the pair arrays (`u32` ids, `first < second`, sorted) and
//! the per-automaton CSR list of pair ids in ascending order (the fixed gather order that
//! makes force sums independent of the thread count).
//!
//! Size convention: the integer extent across is `round(base / unit)` and along z
//! `round(height / unit)`, where `unit` is d/√2 for fcc and d for sc. The nominal width is
//! `extent · unit · d`. For fcc this reproduces the bricks of the MCA authors' own code
//! (base 10 → 2058 automata, base 15 → 7056, base 20 → 16 464 at height 1.5 × base), and the
//! nominal cross-section `width²` equals `N_layer · d²` (N_layer sites per (001) layer).

use std::sync::Arc;

use crate::error::LatticeError;
use crate::packing::Packing;

/// The sane range of the automaton size d: from a nanometre (below, a continuum automaton is
/// not meaningful) to a metre (above, the value is almost surely a unit slip).
pub const MIN_DIAMETER_M: f64 = 1e-9;
pub const MAX_DIAMETER_M: f64 = 1.0;

/// Geometry of a brick before pores: packing, automaton size, base and height in units of d.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrickSpec {
    pub packing: Packing,
    /// Nearest-neighbour distance d = automaton size, in metres.
    pub diameter_m: f64,
    /// Side of the square base, in units of d (>= 2).
    pub base: f64,
    /// Height, in units of d (>= 2).
    pub height: f64,
}

/// The full lattice of a brick: every site, before any removal.
#[derive(Debug, Clone)]
pub struct Brick {
    pub spec: BrickSpec,
    /// Integer extent (nx, ny, nz): coordinates run over 0..n on each axis.
    pub extent: [i32; 3],
    /// Integer coordinates of every site, z-y-x order.
    pub sites: Vec<[i32; 3]>,
    index: Vec<u32>,
}

impl BrickSpec {
    pub fn validate(&self) -> Result<(), LatticeError> {
        // a sane range, not only a finite one: outside it the value is a unit slip (a diameter of
        // 1e-300 m or 1e308 m underflows or overflows every derived area and volume)
        if !(self.diameter_m.is_finite()
            && (MIN_DIAMETER_M..=MAX_DIAMETER_M).contains(&self.diameter_m))
        {
            return Err(LatticeError::DiameterOutOfRange {
                diameter: self.diameter_m,
            });
        }
        if !(self.base.is_finite() && self.base >= 2.0) {
            return Err(LatticeError::BaseOutOfRange { base: self.base });
        }
        if !(self.height.is_finite() && self.height >= 2.0) {
            return Err(LatticeError::HeightOutOfRange {
                height: self.height,
            });
        }
        self.cell_count().map(drop)
    }

    /// Cells of the integer box, nx·ny·nz, in checked arithmetic: a box whose sites could not
    /// be numbered by `u32` ids is refused before anything is allocated.
    pub fn cell_count(&self) -> Result<usize, LatticeError> {
        let unit = self.packing.unit();
        let across = (self.base / unit).round();
        let along = (self.height / unit).round();
        let too_large = || LatticeError::TooLarge {
            base: self.base,
            height: self.height,
        };
        if across > u32::MAX as f64 || along > u32::MAX as f64 {
            return Err(too_large());
        }
        let [nx, ny, nz] = self.extent();
        let cells = (nx as u64)
            .checked_mul(ny as u64)
            .and_then(|c| c.checked_mul(nz as u64))
            .filter(|&c| c < u32::MAX as u64)
            .ok_or_else(too_large)?;
        Ok(cells as usize)
    }

    /// Sites of the full brick (before pores), from the box alone: half the cells for fcc, all of
    /// them for sc (to within one layer). For estimates before the brick is built.
    pub fn site_estimate(&self) -> Result<usize, LatticeError> {
        let cells = self.cell_count()?;
        Ok(match self.packing {
            Packing::Fcc => cells.div_ceil(2),
            Packing::SimpleCubic => cells,
        })
    }

    /// Distance between the centres of the bottom and top loading layers, in metres (the
    /// loaded length h of the strain; pores do not change it).
    pub fn loaded_length_m(&self) -> f64 {
        let unit_m = self.packing.unit() * self.diameter_m;
        (self.extent()[2] - 1) as f64 * unit_m
    }

    /// Integer extent (nx, ny, nz) of the brick.
    pub fn extent(&self) -> [i32; 3] {
        let unit = self.packing.unit();
        let across = (self.base / unit).round().max(2.0) as i32;
        let along = (self.height / unit).round().max(2.0) as i32;
        [across, across, along]
    }
}

impl Brick {
    /// Enumerates every site of the brick in z-y-x order.
    pub fn new(spec: BrickSpec) -> Result<Brick, LatticeError> {
        spec.validate()?;
        let extent = spec.extent();
        let cells = spec.cell_count()?;
        let mut sites = Vec::new();
        let mut index = vec![u32::MAX; cells];
        for k in 0..extent[2] {
            for j in 0..extent[1] {
                for i in 0..extent[0] {
                    if spec.packing.is_site([i, j, k]) {
                        index[Self::cell(extent, [i, j, k])] = sites.len() as u32;
                        sites.push([i, j, k]);
                    }
                }
            }
        }
        Ok(Brick {
            spec,
            extent,
            sites,
            index,
        })
    }

    fn cell(extent: [i32; 3], ijk: [i32; 3]) -> usize {
        (ijk[2] as usize * extent[1] as usize + ijk[1] as usize) * extent[0] as usize
            + ijk[0] as usize
    }

    pub fn len(&self) -> usize {
        self.sites.len()
    }

    pub fn is_empty(&self) -> bool {
        self.sites.is_empty()
    }

    /// Site id at integer coordinates, if inside the brick and a site of the packing.
    pub fn site_at(&self, ijk: [i32; 3]) -> Option<u32> {
        if (0..3).any(|a| ijk[a] < 0 || ijk[a] >= self.extent[a]) {
            return None;
        }
        let id = self.index[Self::cell(self.extent, ijk)];
        (id != u32::MAX).then_some(id)
    }

    /// Pushes the in-brick nearest neighbours of `site` (in the packing's offset order).
    pub fn neighbours(&self, site: u32, out: &mut Vec<u32>) {
        let s = self.sites[site as usize];
        for o in self.spec.packing.neighbour_offsets() {
            if let Some(n) = self.site_at([s[0] + o[0], s[1] + o[1], s[2] + o[2]]) {
                out.push(n);
            }
        }
    }

    /// Every nearest-neighbour edge (a, b) with a < b, in ascending order.
    pub fn edges(&self) -> Vec<(u32, u32)> {
        let mut edges = Vec::with_capacity(self.len() * self.spec.packing.coordination() / 2);
        let mut buf = Vec::new();
        for a in 0..self.len() as u32 {
            buf.clear();
            self.neighbours(a, &mut buf);
            buf.sort_unstable();
            edges.extend(buf.iter().filter(|&&b| b > a).map(|&b| (a, b)));
        }
        edges
    }

    /// Sites on the face `axis = 0` (`upper = false`) or `axis = extent - 1` (`upper = true`).
    /// For both packings these are exactly the sites with a neighbour slot outside the brick
    /// on that side.
    pub fn face(&self, axis: usize, upper: bool) -> Vec<u32> {
        let plane = if upper { self.extent[axis] - 1 } else { 0 };
        (0..self.len() as u32)
            .filter(|&s| self.sites[s as usize][axis] == plane)
            .collect()
    }

    /// Position of integer coordinates, in metres.
    pub fn position(&self, ijk: [i32; 3]) -> [f64; 3] {
        let u = self.spec.packing.unit() * self.spec.diameter_m;
        [ijk[0] as f64 * u, ijk[1] as f64 * u, ijk[2] as f64 * u]
    }

    /// Nominal widths (x, y) and height (z) of the brick in metres: extent · unit · d.
    pub fn nominal_size_m(&self) -> [f64; 3] {
        let u = self.spec.packing.unit() * self.spec.diameter_m;
        [
            self.extent[0] as f64 * u,
            self.extent[1] as f64 * u,
            self.extent[2] as f64 * u,
        ]
    }
}

/// Nearest-neighbour pairs of the automata of a sample, in flat arrays.
///
/// `first[p] < second[p]`, pairs sorted by (first, second); `adjacency` lists each automaton's
/// pairs ([`HalfAdjacency`]).
///
/// The arrays never change once built, and they are shared (`Arc`) rather than copied: the
/// simulation state that a sample is turned into holds the same arrays, so a run keeps one pair
/// topology in memory, not two.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PairList {
    pub first: Arc<[u32]>,
    pub second: Arc<[u32]>,
    pub adjacency: HalfAdjacency,
}

/// The pairs of each automaton, for pairs sorted by `first`: those where automaton `a` is
/// `second`, listed in `second_pairs[second_start[a]..second_start[a + 1]]`, then those where it
/// is `first`, which the sort makes the contiguous ids `first_start[a]..first_start[a + 1]`
/// (each pair (h, a) with h < a lies in h's range, before a's). Together they are a's pairs in
/// ascending id ([`HalfAdjacency::pairs_of`]). Listing only the `second` side halves a CSR: 4
/// bytes per pair instead of 8.
#[derive(Debug, Clone, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct HalfAdjacency {
    pub first_start: Arc<[u32]>,
    pub second_start: Arc<[u32]>,
    pub second_pairs: Arc<[u32]>,
}

impl HalfAdjacency {
    /// The adjacency of the pairs (`first`, `second`) over `n` automata; None when they are not
    /// sorted by `first` or name an automaton ≥ n.
    pub fn new(n: usize, first: &[u32], second: &[u32]) -> Option<HalfAdjacency> {
        if first.len() != second.len()
            || first.windows(2).any(|w| w[0] > w[1])
            || first.iter().chain(second).any(|&a| a as usize >= n)
        {
            return None;
        }
        let mut first_start = vec![0u32; n + 1];
        let mut second_start = vec![0u32; n + 1];
        for (&a, &b) in first.iter().zip(second) {
            first_start[a as usize + 1] += 1;
            second_start[b as usize + 1] += 1;
        }
        for a in 0..n {
            first_start[a + 1] += first_start[a];
            second_start[a + 1] += second_start[a];
        }
        let mut fill = second_start.clone();
        let mut second_pairs = vec![0u32; second.len()];
        for (p, &b) in second.iter().enumerate() {
            second_pairs[fill[b as usize] as usize] = p as u32;
            fill[b as usize] += 1;
        }
        Some(HalfAdjacency {
            first_start: first_start.into(),
            second_start: second_start.into(),
            second_pairs: second_pairs.into(),
        })
    }

    /// The pair ids of automaton `a`, ascending.
    #[inline(always)]
    pub fn pairs_of(&self, a: usize) -> impl Iterator<Item = usize> + '_ {
        self.second_pairs[self.second_range(a)]
            .iter()
            .map(|&q| q as usize)
            .chain(self.first_start[a] as usize..self.first_start[a + 1] as usize)
    }

    /// Calls `f(q, is_first)` for the pair ids q of automaton `a`, ascending, as two plain
    /// loops (faster than [`HalfAdjacency::pairs_of`]'s chained iterator in hot gathers);
    /// `is_first` says whether `a` is the pair's `first`.
    #[inline(always)]
    pub fn for_pairs_of(&self, a: usize, mut f: impl FnMut(usize, bool)) {
        for &q in &self.second_pairs[self.second_range(a)] {
            f(q as usize, false);
        }
        for q in self.first_start[a] as usize..self.first_start[a + 1] as usize {
            f(q, true);
        }
    }

    /// The number of pairs of automaton `a`.
    pub fn count_of(&self, a: usize) -> usize {
        self.slots(a).len()
    }

    /// Automaton `a`'s entries in an array that lists every pair under both of its automata,
    /// automaton by automaton in the order of [`HalfAdjacency::pairs_of`]: the automata before
    /// it hold twice their pairs, `second_start[a] + first_start[a]` entries.
    #[inline(always)]
    pub fn slots(&self, a: usize) -> std::ops::Range<usize> {
        let at = |a: usize| (self.second_start[a] + self.first_start[a]) as usize;
        at(a)..at(a + 1)
    }

    /// Bytes held by its arrays.
    pub fn memory_bytes(&self) -> usize {
        4 * (self.first_start.len() + self.second_start.len() + self.second_pairs.len())
    }

    #[inline(always)]
    fn second_range(&self, a: usize) -> std::ops::Range<usize> {
        self.second_start[a] as usize..self.second_start[a + 1] as usize
    }
}

/// The CSR of pairs `(first[p], second[p])` over `n` automata, in any pair order: the pairs of
/// automaton `a` are `site_pairs[offsets[a]..offsets[a + 1]]`, in ascending pair id (the fill
/// visits the pairs in id order).
pub fn csr(n: usize, pairs: impl Iterator<Item = (u32, u32)> + Clone) -> (Vec<u32>, Vec<u32>) {
    let mut offsets = vec![0u32; n + 1];
    let mut count = 0usize;
    for (a, b) in pairs.clone() {
        offsets[a as usize + 1] += 1;
        offsets[b as usize + 1] += 1;
        count += 1;
    }
    for a in 0..n {
        offsets[a + 1] += offsets[a];
    }
    let mut fill = offsets.clone();
    let mut site_pairs = vec![0u32; 2 * count];
    for (p, (a, b)) in pairs.enumerate() {
        for s in [a, b] {
            site_pairs[fill[s as usize] as usize] = p as u32;
            fill[s as usize] += 1;
        }
    }
    (offsets, site_pairs)
}

impl PairList {
    /// Builds the pair arrays and their adjacency from sorted, deduplicated edges over `n`
    /// automata; None when they are not sorted by `first` or name an automaton ≥ n.
    pub fn from_sorted_edges(n: usize, edges: &[(u32, u32)]) -> Option<PairList> {
        let first: Vec<u32> = edges.iter().map(|e| e.0).collect();
        let second: Vec<u32> = edges.iter().map(|e| e.1).collect();
        let adjacency = HalfAdjacency::new(n, &first, &second)?;
        Some(PairList {
            first: first.into(),
            second: second.into(),
            adjacency,
        })
    }

    pub fn len(&self) -> usize {
        self.first.len()
    }

    pub fn is_empty(&self) -> bool {
        self.first.is_empty()
    }

    /// The pair ids of automaton `a`, ascending.
    pub fn pairs_of(&self, a: u32) -> impl Iterator<Item = u32> + '_ {
        self.adjacency.pairs_of(a as usize).map(|q| q as u32)
    }

    /// The number of pairs of automaton `a`.
    pub fn count_of(&self, a: u32) -> usize {
        self.adjacency.count_of(a as usize)
    }

    /// The other automaton of pair `p` seen from `a`.
    pub fn other(&self, p: u32, a: u32) -> u32 {
        let (i, j) = (self.first[p as usize], self.second[p as usize]);
        if i == a { j } else { i }
    }
}
