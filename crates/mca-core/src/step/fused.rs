//! Stages F and G in one pass over the pair-ordered blocks, when the pairs are the sample's
//! (sorted by `first`, `first < second`, none appended by the new-contact search).
//!
//! Within a block, the pairs are processed in ascending order, so once the pair stage reaches
//! the pairs whose `first` is automaton i, every automaton below i that the block owns (outside
//! its head) has received all of its pair terms: those as `first` came earlier in its own run
//! of pairs, those as `second` from pairs whose `first` is smaller still. The first half of
//! such an automaton's stage G ([`finish_translation`]: σ_i, σm_i, the new force and torque,
//! the kick of the velocity and the work) runs at the end of the run of [`RUN_AUTOMATA`]
//! `first`s whose pairs passed it, so its sums only have to live from its first pair term to
//! that point: they sit in a ring of about one layer of the brick per block instead of an
//! array over all automata (120 B per automaton less). The second half
//! ([`finish_rotation`](super::finish_rotation): the kick of the angular velocity, the
//! reference position, the kinetic energy), which writes what the pair stage reads, runs after
//! every block is done, in stage G's own pass (`gather_kick`), which also finishes the head
//! automata from their pair lists and adds up the energies in fixed chunks of automata. The
//! terms arrive in the same ascending pair order and the finish is the same code, so the bits
//! are those of the separate stages.

use std::time::Instant;

use super::{
    BlockInputs, FinishInputs, GatherFrom, PairSlices, Partial, StepConstants, TranslationSlot,
    UpdatedPair, add_terms, finish_translation, force_of, gather_kick, pair_stage_views,
    update_pairs,
};
use crate::boundary::Prescribed;
use crate::state::{Automata, Pairs, cross, scale};
use crate::workspace::{Block, PairSums};

/// The `first`s of one run of pairs between two rounds of finishing automata. An automaton's
/// sums are open from its first term to the end of the run that reaches past it, so the rings
/// hold `RUN_AUTOMATA` plus the largest `second − first` of a pair
/// ([`StepWorkspace::new`](crate::workspace::StepWorkspace::new)). Long enough that the few
/// instructions between runs do not count, short enough that the ring stays in the cache.
pub(crate) const RUN_AUTOMATA: usize = 256;

/// The fused pass's scratch (see [`StepWorkspace`](crate::workspace::StepWorkspace)).
pub(super) struct FusedScratch<'a> {
    pub blocks: &'a [Block],
    pub ring: &'a mut [PairSums],
    pub ring_len: usize,
    pub run_automata: usize,
    /// Per automaton: the work of its internal forces over the step.
    pub work: &'a mut [f64],
}

/// Stages F and G fused: the pair laws of every pair, the finish of every automaton, and the
/// energy partial sums (one per chunk of automata, as stage G leaves them).
/// Returns when the blocks were done (the rest, the heads and the energy sums, is stage G's
/// share of the time).
#[allow(clippy::too_many_arguments)]
pub(super) fn pairs_and_gather(
    a: &mut Automata,
    p: &mut Pairs,
    mean_stress_increment: &[f64],
    next_distance: &[f64],
    scratch: FusedScratch,
    k: &StepConstants,
    bc: &Prescribed,
    partials: &mut [Partial],
) -> Instant {
    let FusedScratch {
        blocks,
        ring,
        ring_len,
        run_automata,
        work,
    } = scratch;
    {
        let Automata {
            position,
            reference_position,
            velocity,
            angular_velocity,
            force,
            torque,
            mass,
            inertia,
            volume,
            stress,
            mean_stress,
            mean_stress_prev,
            group,
            ..
        } = &mut *a;
        let fin = FinishInputs {
            position,
            mass: *mass,
            inertia: *inertia,
            volume,
            group,
            half: 0.5 * k.dt,
            bc,
        };
        // the blocks read the reference positions and angular velocities (the pair stage)
        // and write the arrays of `OwnSlices`, which the pair stage does not read
        let (inputs, pair_slices) = pair_stage_views(
            [position, reference_position, angular_velocity],
            p,
            mean_stress_increment,
            next_distance,
            k,
        );
        let own = OwnSlices {
            v: velocity,
            force,
            torque,
            stress,
            sm: mean_stress,
            smp: mean_stress_prev,
            work,
        };
        run_blocks(
            blocks,
            FusedParts {
                pairs: pair_slices,
                own,
                ring,
            },
            (0, 0),
            (ring_len, run_automata),
            &(inputs, fin),
        );
    }
    let blocks_done = Instant::now();
    // the rest of stage G: the heads from their pair lists, the others' rotation half
    let from = GatherFrom::Translated {
        blocks,
        work: &*work,
    };
    gather_kick(a, p, k, bc, partials, from);
    blocks_done
}

/// The automaton arrays the blocks write, over a run of blocks' automata.
struct OwnSlices<'a> {
    v: &'a mut [[f64; 3]],
    force: &'a mut [[f64; 3]],
    torque: &'a mut [[f64; 3]],
    stress: &'a mut [[f64; 6]],
    sm: &'a mut [f64],
    smp: &'a mut [f64],
    work: &'a mut [f64],
}

impl<'a> OwnSlices<'a> {
    /// Splits before automaton `at` (relative to the slices).
    fn split(self, at: usize) -> (OwnSlices<'a>, OwnSlices<'a>) {
        debug_assert!(self.smp.is_empty() || self.smp.len() == self.sm.len());
        let (v0, v1) = self.v.split_at_mut(at);
        let (f0, f1) = self.force.split_at_mut(at);
        let (t0, t1) = self.torque.split_at_mut(at);
        let (s0, s1) = self.stress.split_at_mut(at);
        let (sm0, sm1) = self.sm.split_at_mut(at);
        // σm^(n−1) is kept only for the lagged predictor: an empty slice splits into two
        let (smp0, smp1) = self.smp.split_at_mut(at.min(self.smp.len()));
        let (wk0, wk1) = self.work.split_at_mut(at);
        (
            OwnSlices {
                v: v0,
                force: f0,
                torque: t0,
                stress: s0,
                sm: sm0,
                smp: smp0,
                work: wk0,
            },
            OwnSlices {
                v: v1,
                force: f1,
                torque: t1,
                stress: s1,
                sm: sm1,
                smp: smp1,
                work: wk1,
            },
        )
    }

    /// [`finish_translation`] of automaton `i` (slices starting at automaton `a_off`) from
    /// `sums`, with the angular velocity `w` of the half step.
    #[inline(always)]
    fn finish(&mut self, i: usize, a_off: usize, sums: &PairSums, w: [f64; 3], fin: &FinishInputs) {
        let m = i - a_off;
        let slot = TranslationSlot {
            force: &mut self.force[m],
            torque: &mut self.torque[m],
            stress: &mut self.stress[m],
            mean_stress: &mut self.sm[m],
            mean_stress_prev: self.smp.get_mut(m),
            velocity: &mut self.v[m],
        };
        self.work[m] = finish_translation(i, sums, slot, w, fin).0;
    }
}

/// A run of blocks' pairs, automata and rings.
struct FusedParts<'a> {
    pairs: PairSlices<'a>,
    own: OwnSlices<'a>,
    ring: &'a mut [PairSums],
}

/// Runs [`fused_block`] on each of `blocks`, whose parts start at (pair, automaton) `off`,
/// halving the run for `rayon::join` (no allocation in the step).
fn run_blocks(
    blocks: &[Block],
    parts: FusedParts,
    off: (usize, usize),
    (ring_len, run_automata): (usize, usize),
    inputs: &(BlockInputs, FinishInputs),
) {
    if let [b] = blocks {
        fused_block(b, parts, off, run_automata, inputs);
        return;
    }
    let mid = blocks.len() / 2;
    let at = blocks[mid];
    let (pl, pr) = parts.pairs.split(at.pairs.0 - off.0);
    let (ol, or) = parts.own.split(at.lo - off.1);
    let (rl, rr) = parts.ring.split_at_mut(mid * ring_len);
    let left = FusedParts {
        pairs: pl,
        own: ol,
        ring: rl,
    };
    let right = FusedParts {
        pairs: pr,
        own: or,
        ring: rr,
    };
    rayon::join(
        || run_blocks(&blocks[..mid], left, off, (ring_len, run_automata), inputs),
        || {
            let off = (at.pairs.0, at.lo);
            run_blocks(&blocks[mid..], right, off, (ring_len, run_automata), inputs)
        },
    );
}

/// One block of the fused pass: its pairs in ascending order ([`update_pairs`]), each pair's
/// terms added to the ring sums of those of its automata the block owns, in runs of the pairs
/// of `run_automata` consecutive `first`s ([`RUN_AUTOMATA`]); after each run, the [`finish_translation`] of the
/// owned automata below the next run's first `first`, which have all their terms by then.
/// (Finishing between two pairs instead, as soon as the pairs pass an automaton, made the
/// pair loop itself slower: the call between the pair laws and the adds of every pair.)
#[inline(never)]
fn fused_block(
    b: &Block,
    parts: FusedParts,
    (p_off, a_off): (usize, usize),
    run_automata: usize,
    (inputs, fin): &(BlockInputs, FinishInputs),
) {
    let FusedParts {
        mut pairs,
        mut own,
        ring,
    } = parts;
    // the parts of a single block start at its first pair and automaton
    debug_assert_eq!((p_off, a_off), (b.pairs.0, b.lo));
    // every slot this block writes belongs to an automaton it owns, and finishing one takes
    // its slot back to zero, so the ring is zero between steps (zeroed when it is allocated)
    debug_assert!(ring.iter().all(|s| *s == PairSums::default()));
    let mask = ring.len() - 1;
    let owned = b.head_end..b.hi;
    let first = inputs.first;
    // the next owned automaton to finish
    let mut next = b.head_end;
    let mut q = b.pairs.0;
    while q < b.pairs.1 {
        let limit = first[q] as usize + run_automata;
        let q_end = q + first[q..b.pairs.1].partition_point(|&i| (i as usize) < limit);
        let (run, rest) = pairs.split(q_end - q);
        pairs = rest;
        update_pairs((q, q_end), run, q, inputs, |u: UpdatedPair| {
            let sa = inputs.area[u.q];
            let fp = force_of(sa, u.sig, u.tau, u.n);
            let sm_ = scale(u.mu, sa);
            let c = cross(u.n, fp);
            if owned.contains(&u.i) {
                add_terms(&mut ring[u.i & mask], true, fp, sm_, c, u.q_ij, u.n);
            }
            if owned.contains(&u.j) {
                add_terms(&mut ring[u.j & mask], false, fp, sm_, c, u.r - u.q_ij, u.n);
            }
        });
        q = q_end;
        // the automata below the next run's first `first` have all their terms
        let done_below = if q < b.pairs.1 {
            first[q] as usize
        } else {
            b.hi
        };
        while next < done_below {
            let sums = std::mem::take(&mut ring[next & mask]);
            own.finish(next, a_off, &sums, inputs.pair.w[next], fin);
            next += 1;
        }
    }
    while next < b.hi {
        let sums = std::mem::take(&mut ring[next & mask]);
        own.finish(next, a_off, &sums, inputs.pair.w[next], fin);
        next += 1;
    }
}
