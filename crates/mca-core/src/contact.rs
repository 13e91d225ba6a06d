//! New contacts: automata that were never neighbours but come close during a run (the faces of
//! a crack closing with an offset, fragments pushed into each other after the peak) get a pair
//! of their own, unlinked from the start (docs/model.md, "New contacts").
//!
//! The pair list of a sample holds the nearest neighbours of the packing only, so without this
//! search two automata that were not neighbours at the start pass through each other. With it,
//! every automaton pair closer than the search cutoff d (1 + skin) is in the pair list: a pair
//! found by the search enters as [`PairState::Open`](crate::state::PairState::Open) with contact
//! distance d, so the step's own broken-pair law takes it over: no force while r ≥ d, then
//! compression only, with the friction of broken pairs, from the step at which r falls below d
//! (the increment counts only the part below d, so the onset is exact however far the pair was
//! when it was found).
//!
//! When to search again (the Verlet-list criterion): a pair not listed at the last search was at
//! least the cutoff apart, so it cannot reach d before two automata have moved by half the skin
//! in total; the search runs again as soon as the largest displacement since the last search
//! exceeds half the skin.
//!
//! Owns: the cell-list search for unlisted pairs within the cutoff, the displacement criterion
//! and the positions of the last search. Knows nothing about the laws or the stages.

use rayon::prelude::*;

use crate::error::CoreError;
use crate::state::{Pairs, State, sub};

/// The skin of the search as a fraction of the automaton diameter d. A thin skin makes each
/// search cheaper and more frequent; the results do not depend on it beyond the order in which
/// the pairs are summed (the skin only decides how early an open pair is listed, and an open pair
/// exerts nothing).
pub const SKIN_FRACTION: f64 = 0.1;

/// Automata per parallel work item of the search.
const SEARCH_CHUNK: usize = 1024;

/// The search state of a simulation with new contacts on.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ContactSearch {
    /// Positions at the last search (the reference of the displacement criterion).
    pub reference: Vec<[f64; 3]>,
    /// Searches run so far (the first one when the simulation was built).
    pub searches: u64,
    /// Pairs the searches added.
    pub pairs_added: usize,
}

impl ContactSearch {
    /// Runs the first search on `state` and keeps its positions.
    pub(crate) fn start(state: &mut State) -> Result<ContactSearch, CoreError> {
        let mut search = ContactSearch {
            reference: Vec::new(),
            searches: 0,
            pairs_added: 0,
        };
        search.run(state)?;
        Ok(search)
    }

    /// Whether an automaton has moved by more than half the skin since the last search.
    pub(crate) fn due(&self, state: &State) -> bool {
        let half_skin = 0.5 * SKIN_FRACTION * 2.0 * state.radius;
        let limit = half_skin * half_skin;
        // one streaming pass, run every step: sequential, since a parallel reduction's fork and
        // join cost more than the pass itself at these sizes
        let mut max_d2 = 0.0f64;
        for (x, x0) in state.automata.position.iter().zip(&self.reference) {
            let d = sub(*x, *x0);
            max_d2 = max_d2.max(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        }
        // a non-finite position is caught by the step's own check; never search on it
        max_d2 > limit && max_d2.is_finite()
    }

    /// Lists the unlisted pairs within the cutoff as open pairs; returns how many were added.
    pub(crate) fn run(&mut self, state: &mut State) -> Result<usize, CoreError> {
        let d = 2.0 * state.radius;
        let cutoff = d * (1.0 + SKIN_FRACTION);
        let found = unlisted_pairs_within(&state.automata.position, &state.pairs, cutoff);
        let area = state.contact_area0;
        state
            .pairs
            .append_unlinked(&found, &state.automata.position, d, area)?;
        self.reference.clone_from(&state.automata.position);
        self.searches += 1;
        self.pairs_added += found.len();
        Ok(found.len())
    }
}

/// Every automaton pair (i < j) closer than `cutoff` that `pairs` does not list, ascending by
/// (i, j). A cell list of edge ≥ cutoff: each automaton looks at its own cell and the 26 around
/// it. The result does not depend on the thread count (it is sorted).
pub fn unlisted_pairs_within(
    positions: &[[f64; 3]],
    pairs: &Pairs,
    cutoff: f64,
) -> Vec<(u32, u32)> {
    let n = positions.len();
    if n < 2 || !(cutoff.is_finite() && cutoff > 0.0) {
        return Vec::new();
    }
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for x in positions {
        for k in 0..3 {
            lo[k] = lo[k].min(x[k]);
            hi[k] = hi[k].max(x[k]);
        }
    }
    if !(lo.iter().chain(hi.iter()).all(|v| v.is_finite())) {
        return Vec::new();
    }
    let dims: [usize; 3] = std::array::from_fn(|k| ((hi[k] - lo[k]) / cutoff) as usize + 1);
    let cell_of = |x: &[f64; 3]| -> [usize; 3] {
        std::array::from_fn(|k| (((x[k] - lo[k]) / cutoff) as usize).min(dims[k] - 1))
    };
    let flat = |c: [usize; 3]| (c[2] * dims[1] + c[1]) * dims[0] + c[0];
    // counting sort of the automata by cell: members of cell c, ascending, are
    // `members[start[c]..start[c + 1]]`
    let n_cells = dims[0] * dims[1] * dims[2];
    let mut start = vec![0u32; n_cells + 1];
    let cells: Vec<usize> = positions.iter().map(|x| flat(cell_of(x))).collect();
    for &c in &cells {
        start[c + 1] += 1;
    }
    for c in 0..n_cells {
        start[c + 1] += start[c];
    }
    let mut fill = start.clone();
    let mut members = vec![0u32; n];
    for (a, &c) in cells.iter().enumerate() {
        members[fill[c] as usize] = a as u32;
        fill[c] += 1;
    }
    let cutoff2 = cutoff * cutoff;
    let listed = |i: usize, j: u32| {
        pairs
            .pairs_of(i)
            .any(|q| pairs.first[q] + pairs.second[q] - i as u32 == j)
    };
    let per_chunk: Vec<Vec<(u32, u32)>> = (0..n)
        .into_par_iter()
        .with_min_len(SEARCH_CHUNK)
        .fold(Vec::new, |mut out, i| {
            let c = cell_of(&positions[i]);
            let mut mine: Vec<u32> = Vec::new();
            for dz in -1i64..=1 {
                for dy in -1i64..=1 {
                    for dx in -1i64..=1 {
                        let nb = [c[0] as i64 + dx, c[1] as i64 + dy, c[2] as i64 + dz];
                        if (0..3).any(|k| nb[k] < 0 || nb[k] >= dims[k] as i64) {
                            continue;
                        }
                        let cell = flat([nb[0] as usize, nb[1] as usize, nb[2] as usize]);
                        for &j in &members[start[cell] as usize..start[cell + 1] as usize] {
                            if j as usize <= i {
                                continue;
                            }
                            let r = sub(positions[j as usize], positions[i]);
                            if r[0] * r[0] + r[1] * r[1] + r[2] * r[2] < cutoff2 && !listed(i, j) {
                                mine.push(j);
                            }
                        }
                    }
                }
            }
            mine.sort_unstable();
            out.extend(mine.into_iter().map(|j| (i as u32, j)));
            out
        })
        .collect();
    // the pieces come in whatever order the threads finished; sorting makes the result the same
    // for every thread count
    let mut found: Vec<(u32, u32)> = per_chunk.into_iter().flatten().collect();
    found.sort_unstable();
    found
}
