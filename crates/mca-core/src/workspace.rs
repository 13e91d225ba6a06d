//! The scratch of a time step: the intermediate arrays the stages hand each other within one
//! step (the stage table of [`step`](crate::step)), allocated once by the simulation and owned
//! by it, apart from the [`State`](crate::state::State) that observers read.
//!
//! To keep the memory per automaton down, a buffer carries two quantities in turn, and a value
//! that a later stage can recompute from the state as cheaply as it could read it back (the
//! pair force, from σ_p, τ_p, S_p and n; the direction n, from the positions and r,
//! `State::pair_direction`; the distance increment Δr, from r^(n+1) and r^n; the contact arm,
//! from the pair's strains and r) is not kept at all; the stages that write and read
//! each buffer are listed on the field, and the stage kernels take the buffers as slices named
//! by what they hold in that stage. No value is read outside the step
//! that wrote it: each quantity is written for every automaton or pair before any stage reads
//! it, so the contents between steps mean nothing (which is why they are not in the state).
//!
//! Owns: the layout of the stage scratch and which stage uses which slot. Knows nothing about
//! the laws.

use crate::state::State;

/// The stage scratch of one step, sized to one state.
#[derive(Debug, Clone)]
pub(crate) struct StepWorkspace {
    /// Two stresses per automaton (Pa), the mean-stress increments Δσm_i of the predictor in
    /// turn: the pass that is read (by every pair of the automaton, so it cannot be overwritten
    /// while it is read) and the pass that is written (stage E writes one while it reads the
    /// other, then they swap). Stage F reads the last pass written; the fused stages F and G
    /// keep each automaton's work over the step in the other one. Stage H reuses one of them
    /// for the equivalent stress σ_eq(σ_i) under the fracture criterion, the upper bound of the
    /// pair values.
    pub automaton_stress: [Vec<f64>; 2],
    /// The distance r^(n+1) per pair (m), from stage B to stage F (so the pair stage takes no
    /// second square root).
    pub next_distance: Vec<f64>,
    /// Per automaton, stage F to stage G: the force, torque and stress sums of its pairs, added
    /// by the pair stage in ascending pair order as it finishes each pair. Only while the
    /// new-contact search has appended pairs (empty otherwise: the fused pass below needs no
    /// per-automaton sums).
    pub sums: Vec<PairSums>,
    /// The fused pair stage (stages F and G in one pass, `step::fused`, when `blocks` is not
    /// empty and no pair is appended): per block, a ring of `ring_len` sums indexed by the
    /// automaton id modulo `ring_len`, a power of two above `RUN_AUTOMATA` plus the largest
    /// `second − first` of a pair, so that the automata whose sums are open at the same time
    /// (from the first `first` of a run of pairs to the farthest `second` the run reaches)
    /// never share a slot.
    pub ring: Vec<PairSums>,
    pub ring_len: usize,
    /// The `first`s of one run of pairs of the fused pass (see `step::RUN_AUTOMATA`).
    pub run_automata: usize,
    /// The blocks of stage F's pair-ordered sums over the sample's pairs; empty when those are
    /// not sorted by `first` with `first < second` (hand-made pair lists): then stage G gathers
    /// every automaton's sums itself. Pairs the new-contact search appended (after the sample's,
    /// in any order) are added after every block, in ascending order.
    pub blocks: Vec<Block>,
}

/// The sums stage F adds for one automaton: F_i, M_i and the nine products q n ⊗ F of σ_i.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct PairSums {
    pub force: [f64; 3],
    pub torque: [f64; 3],
    pub stress: [f64; 9],
}

/// A block of automata `lo..hi` and the pairs `pairs.0..pairs.1` whose `first` lies in it. The
/// automata `lo..head_end` also belong to pairs of earlier blocks (as `second`): their sums are
/// gathered by stage G, in pair order, and the block's pair stage leaves them alone.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Block {
    pub lo: usize,
    pub hi: usize,
    pub head_end: usize,
    pub pairs: (usize, usize),
}

/// Splits the automata into at most `n_blocks` blocks of about equal pair counts, or none when
/// `n_blocks` is 0 or the pair list is not sorted by `first` with `first < second` (the order the pair-ordered sums
/// need: every automaton then receives its pairs' terms in ascending pair order from one
/// block, or lies in a block's head).
pub(crate) fn plan_blocks(
    first: &[u32],
    second: &[u32],
    n_automata: usize,
    n_blocks: usize,
) -> Vec<Block> {
    let sorted =
        first.windows(2).all(|w| w[0] <= w[1]) && first.iter().zip(second).all(|(a, b)| a < b);
    if !sorted || n_automata == 0 || n_blocks == 0 {
        return Vec::new();
    }
    let n_pairs = first.len();
    let mut starts = vec![0usize];
    for b in 1..n_blocks {
        let lo = first
            .get(b * n_pairs / n_blocks)
            .map_or(n_automata, |&a| a as usize);
        if lo > *starts.last().unwrap() && lo < n_automata {
            starts.push(lo);
        }
    }
    let mut blocks = Vec::with_capacity(starts.len());
    let mut reach = 0usize; // 1 + the largest `second` of the pairs before the block
    let mut q = 0usize;
    for (b, &lo) in starts.iter().enumerate() {
        let hi = starts.get(b + 1).copied().unwrap_or(n_automata);
        let p_lo = q;
        while q < n_pairs && (first[q] as usize) < hi {
            q += 1;
        }
        blocks.push(Block {
            lo,
            hi,
            head_end: reach.clamp(lo, hi),
            pairs: (p_lo, q),
        });
        reach = second[p_lo..q]
            .iter()
            .map(|&j| j as usize + 1)
            .fold(reach, usize::max);
    }
    blocks
}

impl StepWorkspace {
    /// The workspace of `state`'s arrays, its pair-ordered sums planned for `threads` workers.
    pub fn new(state: &State, threads: usize) -> StepWorkspace {
        StepWorkspace::with_runs(state, threads, crate::step::RUN_AUTOMATA)
    }

    /// [`StepWorkspace::new`] with runs of `run_automata` `first`s in the fused pass (the
    /// tests take short runs, so that small samples wrap their rings around).
    pub fn with_runs(state: &State, threads: usize, run_automata: usize) -> StepWorkspace {
        let (n_automata, n_pairs) = (state.n_automata(), state.n_pairs());
        let sample_pairs = state.pairs.sample_pairs;
        let blocks = plan_blocks(
            &state.pairs.first[..sample_pairs],
            &state.pairs.second[..sample_pairs],
            n_automata,
            threads,
        );
        let appended = sample_pairs < n_pairs;
        let fused = !blocks.is_empty() && !appended;
        let ring_len = if fused {
            let reach = state.pairs.first[..sample_pairs]
                .iter()
                .zip(&state.pairs.second[..sample_pairs])
                .map(|(&i, &j)| (j - i) as usize)
                .max()
                .unwrap_or(0);
            (reach + run_automata + 1).next_power_of_two()
        } else {
            0
        };
        StepWorkspace {
            automaton_stress: [vec![0.0; n_automata], vec![0.0; n_automata]],
            next_distance: vec![0.0; n_pairs],
            sums: if !blocks.is_empty() && appended {
                vec![PairSums::default(); n_automata]
            } else {
                Vec::new()
            },
            ring: vec![PairSums::default(); if fused { blocks.len() * ring_len } else { 0 }],
            ring_len,
            run_automata,
            blocks,
        }
    }

    /// Memory held by the workspace, in bytes (capacities of every array but the per-worker
    /// ones: the block plan, a few entries per worker, and the fused pass's rings, about one
    /// layer of the brick per worker; counting them would make the figure, which summaries of
    /// runs at different thread counts compare, depend on the thread count).
    pub fn memory_bytes(&self) -> usize {
        self.automaton_stress
            .iter()
            .map(|v| v.capacity() * 8)
            .sum::<usize>()
            + self.next_distance.capacity() * 8
            + self.sums.capacity() * std::mem::size_of::<PairSums>()
            + std::mem::size_of_val(self)
    }

    /// Whether the step runs stages F and G as one fused pass (`step::fused`).
    pub fn fused(&self) -> bool {
        !self.ring.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::plan_blocks;

    /// Random pair lists sorted by `first` with `first < second`: the shape of a sample's pairs.
    fn sorted_pairs() -> impl Strategy<Value = (usize, Vec<(u32, u32)>)> {
        (2usize..200).prop_flat_map(|n| {
            let pair = (0..n as u32 - 1).prop_flat_map(move |a| (Just(a), a + 1..n as u32));
            (Just(n), prop::collection::vec(pair, 0..600)).prop_map(|(n, mut v)| {
                v.sort_unstable();
                v.dedup();
                (n, v)
            })
        })
    }

    proptest! {
        /// The blocks tile the automata and the pairs in order, each pair lies in the block of
        /// its `first`, and every automaton outside the heads belongs to pairs of its own block
        /// only (so the pair-ordered sums see all of its pairs, in ascending order).
        #[test]
        fn blocks_tile_and_heads_cover_the_shared_automata(
            (n, pairs) in sorted_pairs(),
            n_blocks in 1usize..9,
        ) {
            let first: Vec<u32> = pairs.iter().map(|p| p.0).collect();
            let second: Vec<u32> = pairs.iter().map(|p| p.1).collect();
            let blocks = plan_blocks(&first, &second, n, n_blocks);
            prop_assert!(!blocks.is_empty() && blocks.len() <= n_blocks);
            prop_assert_eq!(blocks[0].lo, 0);
            prop_assert_eq!(blocks[0].head_end, 0);
            prop_assert_eq!(blocks[0].pairs.0, 0);
            prop_assert_eq!(blocks.last().unwrap().hi, n);
            prop_assert_eq!(blocks.last().unwrap().pairs.1, pairs.len());
            for w in blocks.windows(2) {
                prop_assert_eq!(w[0].hi, w[1].lo);
                prop_assert_eq!(w[0].pairs.1, w[1].pairs.0);
            }
            for (b, block) in blocks.iter().enumerate() {
                prop_assert!(block.lo < block.hi);
                prop_assert!((block.lo..=block.hi).contains(&block.head_end));
                for q in block.pairs.0..block.pairs.1 {
                    prop_assert!((block.lo..block.hi).contains(&(first[q] as usize)));
                }
                for q in 0..pairs.len() {
                    for a in [first[q] as usize, second[q] as usize] {
                        let owned = (block.head_end..block.hi).contains(&a);
                        let own_pair = (block.pairs.0..block.pairs.1).contains(&q);
                        prop_assert!(
                            !owned || own_pair,
                            "automaton {} of block {} outside its head has pair {} of another block",
                            a, b, q
                        );
                    }
                }
            }
        }
    }

    /// Pairs not sorted by `first`, or with `first ≥ second`, get no blocks (the CSR gather), nor
    /// does a plan for 0 blocks.
    #[test]
    fn unsorted_pairs_get_no_blocks() {
        assert!(plan_blocks(&[1, 0], &[2, 1], 3, 2).is_empty());
        assert!(plan_blocks(&[1], &[0], 2, 1).is_empty());
        assert!(!plan_blocks(&[0, 1], &[1, 2], 3, 2).is_empty());
        assert!(plan_blocks(&[0, 1], &[1, 2], 3, 0).is_empty());
    }
}
