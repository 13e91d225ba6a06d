//! The time step n → n+1 as a fixed sequence of stages (docs/model.md, "The step"), each a
//! parallel pass over automata or pairs:
//!
//! | stage | over | what |
//! |---|---|---|
//! | A `kick_drift` | automata | half kick v, ω; boundary velocities at t + Δt/2; drift x, θ |
//! | B `distances` | pairs | r^(n+1), contact/open state of broken pairs (Δr is formed from r^(n+1) and r^n where it is read, min(r, r_c) for broken pairs) |
//! | C `first_pass` | pairs, then automata | predictor pass 1: Δσm_i = (G/R) Σ w Δr / (1 − D Σ w) |
//! | E `correct` | pairs, then automata | predictor pass 2: trial σ_p of each pair with pass-1 Δσm; Δσm_i = σm_i(trial) − σm_i^n |
//! | F `pairs` | pairs | normal law, open/contact, objective rotation of τ and μ, shear, moment, friction; F_p and its terms added to the sums of F_i, M_i, σ_i |
//! | G `gather` | automata | F_i, M_i, σ_i from the sums (or the fixed CSR order), σm_i, work, final kick, boundary velocities at t + Δt |
//! | H `fracture` | pairs | pair-averaged tensor, criterion, Bonded → Contact (effective next step) |
//!
//! With the lagged predictor, C–E are replaced by Δσm_i = σm_i^n − σm_i^(n−1). (The letters
//! are those of docs/model.md, "The step"; pass 2 once had a pair stage D of its own, which
//! stored the trial contributions per pair. Stages C and E now add each pair's terms to the
//! sums of both of its automata in the pair-ordered blocks described below, into the two
//! per-automaton buffers of Δσm, and then finish each automaton's value from its sums.)
//!
//! Determinism: every per-automaton sum adds the automaton's pair terms in ascending pair order
//! (no atomics), and the floating-point reductions (energies) are summed over fixed-size chunks
//! in a fixed order, so the results are bit-identical for any thread count. The pair stage adds
//! each pair's terms to the sums of its two automata as it finishes the pair, in blocks of
//! consecutive pairs (one per worker; pairs sorted by `first` with `first < second`, as a
//! sample's are): an automaton whose pairs all lie in one block receives them in ascending
//! order, as a gather over its pair list would add them; the few automata a block shares with
//! earlier blocks (its head, about one layer of the brick) are gathered over their pair lists
//! in stage G. So each pair is visited once instead of three times (stage F and twice in the
//! gather), with the same bits. The predictor passes C and E sum the same way. Pair lists in
//! another order (hand-made ones) take the gather for every automaton.
//! With the sample's pairs (none appended by the new-contact search), stages F and G run as one
//! pass (`fused`): each block finishes the first half of stage G for its automata as soon as
//! its pairs have passed them, so their sums live in a ring of about one layer of the brick
//! per block instead of a per-automaton array, and the rest of G follows in one pass over the
//! automata. The same bits again: the same terms in the same order, through the same code.
//! The step allocates nothing: the stage scratch lives in a `StepWorkspace` the simulation
//! allocates once, apart from the state that observers read.
//!
//! Owns: the order of operations and the per-stage timers. Knows nothing about scenes,
//! observers or outputs.

use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::boundary::Prescribed;
use crate::fracture::{Fracture, FractureCriterion};
use crate::law::{CoulombContact, NormalLaw, Rotation, RotationLaw, ShearLaw};
use crate::material::Material;
use crate::palette::{PALETTE_SIZE, Palette};
use crate::state::{
    Automata, PairState, Pairs, State, add, cross, direction, dot, norm, scale, sub,
};
use crate::workspace::{Block, PairSums, StepWorkspace};

mod fused;

pub(crate) use fused::RUN_AUTOMATA;

/// Pairs per parallel work item.
const PAIR_CHUNK: usize = 1024;
/// Automata per parallel work item and per partial sum of the energies.
pub(crate) const AUTOMATON_CHUNK: usize = 512;

/// How the mean-stress increment Δσm of the current step is predicted (docs/model.md, "Mean-stress predictor").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum Predictor {
    /// Non-lagged two-pass predictor (the default): pass 1 estimates Δσm from this step's
    /// distance increments, pass 2 evaluates trial pair stresses with it and takes their mean.
    /// Energy-stable in undamped free vibration (docs/performance.md, "Stability").
    #[default]
    TwoPass,
    /// Pass 1 followed by three fixed-point corrections (pass 2 repeated): converges towards
    /// the consistent mean stress (contraction ≈ D per pass); for strongly coupled materials
    /// (ν ≳ 0.4, D → 1) where two passes leave a non-conservative residual.
    FourPass,
    /// S0's "previous time step" reading: Δσm^(n+1) = σm^n − σm^(n−1). Kept for comparison:
    /// it pumps energy into undamped vibrations (measured; see docs/performance.md).
    Lagged,
}

impl Predictor {
    pub const ALL: [Predictor; 3] = [Predictor::TwoPass, Predictor::FourPass, Predictor::Lagged];

    /// The name used in scene files (`engine.predictor`; the scene reads it through serde).
    pub fn name(self) -> &'static str {
        match self {
            Predictor::TwoPass => "two-pass",
            Predictor::FourPass => "four-pass",
            Predictor::Lagged => "lagged",
        }
    }
}

/// Accumulated wall time per stage.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimers {
    pub kick_drift: Duration,
    pub distances: Duration,
    pub predictor: Duration,
    pub pairs: Duration,
    pub gather: Duration,
    pub fracture: Duration,
    pub steps: u64,
}

impl StageTimers {
    pub fn total(&self) -> Duration {
        self.kick_drift + self.distances + self.predictor + self.pairs + self.gather + self.fracture
    }

    /// (stage name, seconds) in stage order.
    pub fn breakdown(&self) -> [(&'static str, f64); 6] {
        [
            ("kick_drift", self.kick_drift.as_secs_f64()),
            ("distances", self.distances.as_secs_f64()),
            ("predictor", self.predictor.as_secs_f64()),
            ("pairs", self.pairs.as_secs_f64()),
            ("gather", self.gather.as_secs_f64()),
            ("fracture", self.fracture.as_secs_f64()),
        ]
    }
}

/// Per-chunk partial results of the gather stage.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Partial {
    pub kinetic: f64,
    pub work: f64,
    pub first_non_finite: u32,
}

/// The constants of a step, resolved once.
#[derive(Debug, Clone, Copy)]
pub(crate) struct StepConstants {
    pub dt: f64,
    pub g_over_r: f64,
    pub many_body: f64,
    pub normal: NormalLaw,
    pub shear: ShearLaw,
    pub rotation: RotationLaw,
    pub contact: CoulombContact,
    pub predictor: Predictor,
    pub fracture: Fracture,
}

impl StepConstants {
    pub fn new(
        material: &Material,
        radius: f64,
        dt: f64,
        friction: f64,
        predictor: Predictor,
        fracture: Fracture,
    ) -> Self {
        let normal = NormalLaw::new(material, radius);
        StepConstants {
            dt,
            g_over_r: normal.stiffness().g_over_r,
            many_body: material.many_body_coefficient(),
            normal,
            shear: ShearLaw::new(material),
            rotation: RotationLaw::new(material),
            contact: CoulombContact { friction, radius },
            predictor,
            fracture: if material.strength_pa.is_finite() {
                fracture
            } else {
                Fracture::None
            },
        }
    }
}

/// What a step reports back.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct StepOutcome {
    pub kinetic: f64,
    pub work: f64,
    pub newly_broken: usize,
    pub non_finite: Option<u32>,
}

/// Runs one step on `state`, with `workspace` (sized to it) for the stage scratch (called
/// inside the simulation's thread pool).
pub(crate) fn step(
    state: &mut State,
    workspace: &mut StepWorkspace,
    k: &StepConstants,
    bc_half: &Prescribed,
    bc_end: &Prescribed,
    partials: &mut [Partial],
    timers: &mut StageTimers,
) -> StepOutcome {
    let State {
        automata,
        pairs,
        radius,
        ..
    } = state;
    let radius = *radius;
    // the buffers change meaning between stages (see `StepWorkspace`); each kernel names its
    // slices by what they hold in that stage
    let fused = workspace.fused();
    let StepWorkspace {
        automaton_stress: [stress_a, stress_b],
        next_distance,
        sums,
        ring,
        ring_len,
        run_automata,
        blocks,
    } = workspace;
    // `dsm` holds the latest pass of the mean-stress increments, `spare` the other buffer
    let (mut dsm, mut spare) = (&mut stress_a[..], &mut stress_b[..]);
    let t0 = Instant::now();
    kick_drift(automata, k.dt, bc_half);
    let t1 = Instant::now();
    distances(pairs, &automata.position, next_distance);
    let t2 = Instant::now();
    match k.predictor {
        Predictor::TwoPass | Predictor::FourPass => {
            let pred = Predictor1 {
                a: automata,
                p: pairs,
                next_distance,
                k,
                radius,
                blocks,
            };
            pred.first_pass(dsm, spare);
            let corrections = if k.predictor == Predictor::FourPass {
                3
            } else {
                1
            };
            for _ in 0..corrections {
                pred.correct(dsm, spare);
                std::mem::swap(&mut dsm, &mut spare);
            }
        }
        Predictor::Lagged => {
            let a = &*automata;
            debug_assert_eq!(a.mean_stress_prev.len(), a.mean_stress.len());
            dsm.par_iter_mut()
                .zip(a.mean_stress.par_iter().zip(a.mean_stress_prev.par_iter()))
                .for_each(|(d, (m, mp))| *d = m - mp);
        }
    }
    let t3 = Instant::now();
    let t4 = if fused {
        // stages F and G in one pass (`fused`); the spare Δσm buffer takes the works
        let scratch = fused::FusedScratch {
            blocks,
            ring,
            ring_len: *ring_len,
            run_automata: *run_automata,
            work: spare,
        };
        fused::pairs_and_gather(
            automata,
            pairs,
            dsm,
            next_distance,
            scratch,
            k,
            bc_end,
            partials,
        )
    } else {
        let summed = if blocks.is_empty() {
            pair_update(automata, pairs, dsm, next_distance, k);
            GatherFrom::PairLists
        } else {
            pair_update_summed(automata, pairs, dsm, next_distance, sums, blocks, k);
            GatherFrom::Sums(sums, blocks)
        };
        let t4 = Instant::now();
        gather_kick(automata, pairs, k, bc_end, partials, summed);
        t4
    };
    let t5 = Instant::now();
    // Δσm is spent: its buffer takes the fracture bounds
    let newly_broken = match k.fracture {
        Fracture::None => 0,
        Fracture::Mises(c) => fracture(automata, pairs, dsm, &c),
        Fracture::DruckerPrager(c) => fracture(automata, pairs, dsm, &c),
    };
    let t6 = Instant::now();
    timers.kick_drift += t1 - t0;
    timers.distances += t2 - t1;
    timers.predictor += t3 - t2;
    timers.pairs += t4 - t3;
    timers.gather += t5 - t4;
    timers.fracture += t6 - t5;
    timers.steps += 1;
    let mut out = StepOutcome {
        newly_broken,
        ..StepOutcome::default()
    };
    for p in partials.iter() {
        out.kinetic += p.kinetic;
        out.work += p.work;
        if p.first_non_finite != u32::MAX && out.non_finite.is_none() {
            out.non_finite = Some(p.first_non_finite);
        }
    }
    out
}

/// Stage A: v^(n+½) = v^n + Δt F^n/(2m), ω likewise; boundary velocities; x += Δt v, θ += Δt ω.
fn kick_drift(a: &mut Automata, dt: f64, bc: &Prescribed) {
    let Automata {
        position,
        velocity,
        rotation,
        angular_velocity,
        force,
        torque,
        mass,
        inertia,
        group,
        ..
    } = a;
    let (force, torque, mass, inertia, group) = (&*force, &*torque, &*mass, &*inertia, &*group);
    let half = 0.5 * dt;
    (
        position.par_chunks_mut(AUTOMATON_CHUNK),
        velocity.par_chunks_mut(AUTOMATON_CHUNK),
        rotation.par_chunks_mut(AUTOMATON_CHUNK),
        angular_velocity.par_chunks_mut(AUTOMATON_CHUNK),
    )
        .into_par_iter()
        .enumerate()
        .for_each(|(c, (x, v, th, w))| {
            let i0 = c * AUTOMATON_CHUNK;
            // the read-only columns cut to the chunk, as long as the written ones: no bounds
            // checks in the loop
            let chunk = i0..i0 + x.len();
            let (force, torque) = (&force[chunk.clone()], &torque[chunk.clone()]);
            let group = &group[chunk];
            let (v, th, w) = (&mut v[..x.len()], &mut th[..x.len()], &mut w[..x.len()]);
            for k in 0..x.len() {
                let im = half / *mass;
                let ij = half / *inertia;
                let mut vi = add(v[k], scale(force[k], im));
                bc.apply(group[k], &mut vi);
                let wi = add(w[k], scale(torque[k], ij));
                v[k] = vi;
                w[k] = wi;
                x[k] = add(x[k], scale(vi, dt));
                th[k] = add(th[k], scale(wi, dt));
            }
        });
}

/// Stage B: r^(n+1) and the open/contact state of broken pairs (the distance increments the
/// stages after read are formed from r^(n+1) where they are needed: [`distance_increment`]).
fn distances(p: &mut Pairs, position: &[[f64; 3]], next_distance: &mut [f64]) {
    let Pairs {
        first,
        second,
        state,
        contact_distance,
        ..
    } = p;
    let (first, second, contact_distance) = (&*first, &*second, &*contact_distance);
    (
        state.par_chunks_mut(PAIR_CHUNK),
        next_distance.par_chunks_mut(PAIR_CHUNK),
    )
        .into_par_iter()
        .enumerate()
        .for_each(|(c, (st, keep))| {
            let p0 = c * PAIR_CHUNK;
            // the pair columns cut to the chunk: no bounds checks on them in the loop
            let pairs = p0..p0 + st.len();
            let (first, second) = (&first[pairs.clone()], &second[pairs.clone()]);
            let (contact_distance, keep) = (&contact_distance[pairs], &mut keep[..st.len()]);
            for k in 0..st.len() {
                let r = norm(sub(
                    position[second[k] as usize],
                    position[first[k] as usize],
                ));
                // r^(n+1) waits for the pair stage, which would otherwise take a second root
                keep[k] = r;
                if st[k] != PairState::Bonded {
                    st[k] = if r < contact_distance[k] {
                        PairState::Contact
                    } else {
                        PairState::Open
                    };
                }
            }
        });
}

/// The predictor stages C and E (docs/model.md, "Mean-stress predictor") over one step's
/// distance increments. With blocks planned (see [`pair_update_summed`]), each pass visits
/// every pair once, in its block and in ascending order, and adds the pair's terms to the sums
/// of both of its automata (those outside the block heads), then finishes each automaton's
/// value from its sums, gathering the head automata over their pair lists; without blocks every
/// automaton gathers over its pair list. Both add an automaton's terms in ascending pair order
/// from 0, through the same term functions, so they give the same bits.
struct Predictor1<'a> {
    a: &'a Automata,
    p: &'a Pairs,
    /// r^(n+1) of stage B (the state's `distance` is still r^n).
    next_distance: &'a [f64],
    k: &'a StepConstants,
    radius: f64,
    blocks: &'a [Block],
}

impl Predictor1<'_> {
    /// Stage C: predictor pass 1, Δσm_i = 2G Σ w Δr/(2R) / (1 − D Σ w) with w = R S_p / (3 V_i)
    /// over the pairs that interact (exact for a homogeneous strain of a full neighbourhood),
    /// into `mean_stress_increment`; `scratch` holds the sums of S_p meanwhile.
    fn first_pass(&self, mean_stress_increment: &mut [f64], scratch: &mut [f64]) {
        let (p, next_distance) = (self.p, self.next_distance);
        let summed = !self.blocks.is_empty();
        if summed {
            // Σ S_p Δr into the increments' buffer, Σ S_p (sample pairs) into the scratch
            self.add_pair_terms(
                [&mut *mean_stress_increment, &mut *scratch],
                &FirstPassTerms,
            );
        }
        let (blocks, a, k, radius) = (self.blocks, self.a, self.k, self.radius);
        let all = PairColumns::of(p, next_distance, 0, p.first.len());
        (
            mean_stress_increment.par_chunks_mut(AUTOMATON_CHUNK),
            scratch.par_chunks(AUTOMATON_CHUNK),
        )
            .into_par_iter()
            .enumerate()
            .for_each(|(c, (dsm, omega_sums))| {
                let i0 = c * AUTOMATON_CHUNK;
                let len = dsm.len();
                let (omega_sums, volume) = (&omega_sums[..len], &a.volume[i0..i0 + len]);
                // most chunks hold no block head: they skip the per-automaton search
                let heads_here = holds_a_head(blocks, i0, i0 + len);
                for m in 0..len {
                    let i = i0 + m;
                    let (s, omega) = if summed && !(heads_here && in_head(blocks, i)) {
                        (dsm[m], omega_sums[m])
                    } else {
                        let (mut s, mut omega) = (0.0, 0.0);
                        for q in pairs_of(p, i) {
                            if let Some((sdr, area)) = all.first_pass_term(q) {
                                s += sdr;
                                // a new contact has no many-body term: it adds no coupling
                                if q < p.sample_pairs {
                                    omega += area;
                                }
                            }
                        }
                        (s, omega)
                    };
                    let w = radius / (3.0 * volume[m]);
                    dsm[m] = k.g_over_r * w * s / (1.0 - k.many_body * w * omega);
                }
            });
    }

    /// Stage E, predictor pass 2: Δσm_i = (1/(3V_i)) Σ q S σ_trial − σm_i^n, where σ_trial is
    /// the pair stress with the increments of the previous pass (`pass_in`, both automata of the
    /// pair); writes `pass_out`.
    fn correct(&self, pass_in: &[f64], pass_out: &mut [f64]) {
        let summed = !self.blocks.is_empty();
        if summed {
            self.add_pair_terms(
                [&mut *pass_out],
                &TrialTerms {
                    pred: self,
                    pass_in,
                },
            );
        }
        let (blocks, a, p) = (self.blocks, self.a, self.p);
        let all = PairColumns::of(p, self.next_distance, 0, p.first.len());
        pass_out
            .par_chunks_mut(AUTOMATON_CHUNK)
            .enumerate()
            .for_each(|(c, dsm)| {
                let i0 = c * AUTOMATON_CHUNK;
                let len = dsm.len();
                let (volume, mean_stress) = (&a.volume[i0..i0 + len], &a.mean_stress[i0..i0 + len]);
                // most chunks hold no block head: they skip the per-automaton search
                let heads_here = holds_a_head(blocks, i0, i0 + len);
                for m in 0..len {
                    let i = i0 + m;
                    let s = if summed && !(heads_here && in_head(blocks, i)) {
                        dsm[m]
                    } else {
                        let mut s = 0.0;
                        for q in pairs_of(p, i) {
                            let sample = q < p.sample_pairs;
                            if let Some((t_first, t_second)) =
                                self.trial_terms(&all, q, sample, pass_in)
                            {
                                s += if p.first[q] as usize == i {
                                    t_first
                                } else {
                                    t_second
                                };
                            }
                        }
                        s
                    };
                    dsm[m] = s / (3.0 * volume[m]) - mean_stress[m];
                }
            });
    }

    /// The terms q S σ_trial of the pair in row `k` of `cols` in the mean stresses of its
    /// `first` and its `second` (None for an open pair), σ_trial its stress with the increments
    /// `pass_in` (of both automata for a `sample` pair, none for an appended contact): both from
    /// one evaluation, so both automata see the same trial stress.
    #[inline(always)]
    fn trial_terms(
        &self,
        cols: &PairColumns,
        k: usize,
        sample: bool,
        pass_in: &[f64],
    ) -> Option<(f64, f64)> {
        let state = cols.state[k];
        if state == PairState::Open {
            return None;
        }
        let (fi, fj) = (cols.first[k] as usize, cols.second[k] as usize);
        let (dsm_i, dsm_j) = many_body_increments(sample, pass_in, fi, fj);
        let (de_ij, de_ji, dsig) =
            self.k
                .normal
                .increment(cols.distance_increment(k), dsm_i, dsm_j);
        let mut sig = cols.normal_stress[k] + dsig;
        if state != PairState::Bonded {
            sig = sig.min(0.0);
        }
        let f = cols.area(k) * sig * self.radius;
        Some((
            f * (1.0 + cols.strain_first[k] + de_ij),
            f * (1.0 + cols.strain_second[k] + de_ji),
        ))
    }

    /// Adds, in pair-ordered blocks, each pair's terms (`terms`: the term of `first`, the term of
    /// `second`) to the `K` per-automaton sums `sums` of those of its automata that lie outside
    /// the block heads, the sums starting from 0; then the terms of the pairs the new-contact
    /// search appended, in ascending order (their ids exceed every sample pair's).
    fn add_pair_terms<const K: usize, T: PairTerms<K>>(
        &self,
        mut sums: [&mut [f64]; K],
        terms: &T,
    ) {
        let p = self.p;
        let shorter = sums.each_mut().map(|s| &mut **s);
        for_blocks(
            self.blocks,
            shorter,
            0,
            0,
            &|parts: [&mut [f64]; K], _pair_at: usize, automaton_at: usize| {
                let mut halves = parts.map(|s| {
                    let (l, r) = s.split_at_mut(automaton_at);
                    (Some(l), Some(r))
                });
                let left = std::array::from_fn(|k| halves[k].0.take().unwrap());
                let right = std::array::from_fn(|k| halves[k].1.take().unwrap());
                (left, right)
            },
            &|b: &Block, s: [&mut [f64]; K], _p_off: usize, a_off: usize| {
                let cols = PairColumns::of(p, self.next_distance, b.pairs.0, b.pairs.1);
                add_block_terms(b, s, a_off, &cols, terms)
            },
        );
        let all = PairColumns::of(p, self.next_distance, 0, p.first.len());
        for q in p.sample_pairs..p.first.len() {
            let Some((t_first, t_second)) = terms.terms(&all, q, false) else {
                continue;
            };
            let (i, j) = (p.first[q] as usize, p.second[q] as usize);
            if !in_head(self.blocks, i) {
                terms.add(sums.each_mut().map(|s| &mut s[i]), false, t_first);
            }
            if !in_head(self.blocks, j) {
                terms.add(sums.each_mut().map(|s| &mut s[j]), false, t_second);
            }
        }
    }
}

/// The per-pair terms of one predictor pass and how they add to the `K` per-automaton sums.
/// `sample` says whether the pair is one of the sample's (else the new-contact search appended
/// it): every pair of a block is, so the blocks pass a constant.
trait PairTerms<const K: usize>: Sync {
    type Term: Copy;
    /// The terms of the pair in row `k` of `cols` in the sums of its `first` and its `second`
    /// (None: no terms).
    fn terms(&self, cols: &PairColumns, k: usize, sample: bool)
    -> Option<(Self::Term, Self::Term)>;
    /// Adds term `t` of a pair to the `K` sums `sum` of one of its automata.
    fn add(&self, sum: [&mut f64; K], sample: bool, t: Self::Term);
}

/// Pass 1: S_p Δr and S_p of each pair that interacts, into Σ S_p Δr and Σ S_p.
struct FirstPassTerms;

impl PairTerms<2> for FirstPassTerms {
    type Term = (f64, f64);
    #[inline(always)]
    fn terms(
        &self,
        cols: &PairColumns,
        k: usize,
        _sample: bool,
    ) -> Option<((f64, f64), (f64, f64))> {
        let t = cols.first_pass_term(k)?;
        Some((t, t))
    }
    #[inline(always)]
    fn add(&self, [s, omega]: [&mut f64; 2], sample: bool, (sdr, area): (f64, f64)) {
        *s += sdr;
        // a new contact has no many-body term: it adds no coupling
        if sample {
            *omega += area;
        }
    }
}

/// Pass 2: the trial terms q S σ_trial of each pair that interacts, into their sum.
struct TrialTerms<'a, 'p> {
    pred: &'a Predictor1<'p>,
    pass_in: &'a [f64],
}

impl PairTerms<1> for TrialTerms<'_, '_> {
    type Term = f64;
    #[inline(always)]
    fn terms(&self, cols: &PairColumns, k: usize, sample: bool) -> Option<(f64, f64)> {
        self.pred.trial_terms(cols, k, sample, self.pass_in)
    }
    #[inline(always)]
    fn add(&self, [s]: [&mut f64; 1], _sample: bool, t: f64) {
        *s += t;
    }
}

/// One block of [`Predictor1::add_pair_terms`]: zeroes the sums of the block's automata outside
/// its head, then adds its pairs' terms to them in ascending pair order. The pairs come in runs
/// of one `first` (they are sorted by it), whose sums are kept in locals over the run: the
/// same additions in the same order as adding each term to the array, without a pass's
/// additions waiting on the store of the previous pair's (most pairs of a run add to their
/// `first`). Its sums already hold the terms where it is `second`, whose pairs come earlier.
#[inline(never)]
fn add_block_terms<const K: usize, T: PairTerms<K>>(
    b: &Block,
    s: [&mut [f64]; K],
    a_off: usize,
    cols: &PairColumns,
    terms: &T,
) {
    // the sums of the automata the block owns, head_end..hi: automaton i is slot i − head_end,
    // and one comparison of that slot with their count is both the ownership test and the
    // bounds check
    let owned = b.hi - b.head_end;
    let mut s = s.map(|part| &mut part[b.head_end - a_off..b.hi - a_off]);
    for part in s.iter_mut() {
        part.fill(0.0);
    }
    let cols = &cols.rows();
    let n = cols.len();
    let mut k = 0;
    while k < n {
        let i = cols.first[k] as usize;
        let slot_i = i.wrapping_sub(b.head_end);
        let mut run = [0.0; K];
        if slot_i < owned {
            run = std::array::from_fn(|c| s[c][slot_i]);
        }
        while k < n && cols.first[k] as usize == i {
            if let Some((t_first, t_second)) = terms.terms(cols, k, true) {
                let slot_j = (cols.second[k] as usize).wrapping_sub(b.head_end);
                if slot_j < owned {
                    terms.add(s.each_mut().map(|part| &mut part[slot_j]), true, t_second);
                }
                terms.add(run.each_mut(), true, t_first);
            }
            k += 1;
        }
        if slot_i < owned {
            for (part, sum) in s.iter_mut().zip(run) {
                part[slot_i] = sum;
            }
        }
    }
}

/// The pair arrays the predictor's passes read, cut to the pairs `lo..hi` (row k is pair
/// lo + k): every column has the same length, so the compiler sees each row index below it and
/// drops the bounds checks of the pass's loop.
struct PairColumns<'a> {
    first: &'a [u32],
    second: &'a [u32],
    state: &'a [PairState],
    distance: &'a [f64],
    /// r^(n+1) of stage B.
    next_distance: &'a [f64],
    contact_distance: &'a [f64],
    normal_stress: &'a [f64],
    strain_first: &'a [f64],
    strain_second: &'a [f64],
    area_index: &'a [u8],
    area_table: &'a [f64; PALETTE_SIZE],
}

impl<'a> PairColumns<'a> {
    fn of(p: &'a Pairs, next_distance: &'a [f64], lo: usize, hi: usize) -> PairColumns<'a> {
        let (area_index, area_table) = p.area.parts();
        PairColumns {
            first: &p.first[lo..hi],
            second: &p.second[lo..hi],
            state: &p.state[lo..hi],
            distance: &p.distance[lo..hi],
            next_distance: &next_distance[lo..hi],
            contact_distance: &p.contact_distance[lo..hi],
            normal_stress: &p.normal_stress[lo..hi],
            strain_first: &p.strain_first[lo..hi],
            strain_second: &p.strain_second[lo..hi],
            area_index: &area_index[lo..hi],
            area_table,
        }
    }

    #[inline(always)]
    fn len(&self) -> usize {
        self.first.len()
    }

    /// The same columns, each cut to [`len`](Self::len) where the caller's loop runs: a kernel
    /// that takes the columns by reference reads their lengths from memory and cannot see that
    /// they are equal, so it would check (and reload) the length of each column it reads.
    #[inline(always)]
    fn rows(&self) -> PairColumns<'a> {
        let n = self.len();
        PairColumns {
            first: &self.first[..n],
            second: &self.second[..n],
            state: &self.state[..n],
            distance: &self.distance[..n],
            next_distance: &self.next_distance[..n],
            contact_distance: &self.contact_distance[..n],
            normal_stress: &self.normal_stress[..n],
            strain_first: &self.strain_first[..n],
            strain_second: &self.strain_second[..n],
            area_index: &self.area_index[..n],
            area_table: self.area_table,
        }
    }

    /// S_p of row `k` (the palette's entry of its index byte).
    #[inline(always)]
    fn area(&self, k: usize) -> f64 {
        self.area_table[self.area_index[k] as usize]
    }

    /// Pass 1's terms of row `k`: (S_p Δr, S_p) for a pair that interacts, None for an open one.
    #[inline(always)]
    fn first_pass_term(&self, k: usize) -> Option<(f64, f64)> {
        // written out rather than through `bool::then`, whose closure was left out of line
        if self.state[k] == PairState::Open {
            return None;
        }
        let area = self.area(k);
        Some((area * self.distance_increment(k), area))
    }

    /// The normal distance increment Δr of row `k` over the step, from stage B's r^(n+1) and the
    /// state's r^n (so from stage B until the pair stage writes r^(n+1)): r^(n+1) − r^n for a
    /// bonded pair, the increment of min(r, r_c) for a broken one.
    #[inline(always)]
    fn distance_increment(&self, k: usize) -> f64 {
        increment_of(
            self.state[k],
            self.distance[k],
            self.next_distance[k],
            self.contact_distance[k],
        )
    }
}

/// Δr of a pair in `state` (as stage B leaves it) moving from `r_old` to `r_new`, gap `r_c`.
#[inline(always)]
fn increment_of(state: PairState, r_old: f64, r_new: f64, r_c: f64) -> f64 {
    if state == PairState::Bonded {
        r_new - r_old
    } else {
        CoulombContact::effective_increment(r_old, r_new, r_c)
    }
}

/// The contact arm q_ij of pair `q`'s `first` as the pair stage leaves it (q_ji = r − q_ij),
/// from the pair's state after that stage: r/2 for an open pair, else the arms
/// (1 + ε_ij, 1 + ε_ji) rescaled to sum to r, the same expression as the pair stage's (so the
/// same bits).
#[inline(always)]
fn contact_arm(p: &Pairs, q: usize) -> f64 {
    arm_of(
        p.state[q],
        p.distance[q],
        p.strain_first[q],
        p.strain_second[q],
    )
}

/// [`contact_arm`] of a pair in `state` at distance `r` with strains `eij`, `eji`.
#[inline(always)]
fn arm_of(state: PairState, r: f64, eij: f64, eji: f64) -> f64 {
    if state == PairState::Open {
        return 0.5 * r;
    }
    let (qa, qb) = (1.0 + eij, 1.0 + eji);
    qa * (r / (qa + qb))
}

/// Runs `f(block, parts, p_off, a_off)` on each of `blocks`, `parts` split between them by
/// `split(parts, pair, automaton)` before a block's first pair and first automaton (relative
/// to the parts, which start at pair `p_off` and automaton `a_off`), halving the run for
/// `rayon::join` (no allocation in the step).
fn for_blocks<P, S, F>(blocks: &[Block], parts: P, p_off: usize, a_off: usize, split: &S, f: &F)
where
    P: Send,
    S: Fn(P, usize, usize) -> (P, P) + Sync,
    F: Fn(&Block, P, usize, usize) + Sync,
{
    if let [b] = blocks {
        f(b, parts, p_off, a_off);
        return;
    }
    let mid = blocks.len() / 2;
    let at = blocks[mid];
    let (left, right) = split(parts, at.pairs.0 - p_off, at.lo - a_off);
    rayon::join(
        || for_blocks(&blocks[..mid], left, p_off, a_off, split, f),
        || for_blocks(&blocks[mid..], right, at.pairs.0, at.lo, split, f),
    );
}

/// The pair ids of automaton `i`'s pair list (ascending).
#[inline(always)]
fn pairs_of(p: &Pairs, i: usize) -> impl Iterator<Item = usize> + '_ {
    p.pairs_of(i)
}

/// Stage F: the pair laws. Reads r^(n+1) from `next_distance`, forms Δr from it and r^n, and
/// n^n from the reference positions and r^n. The pair force on `first`, S_p (σ_p n + τ_p), and
/// the contact arm are left for the gather to form from the updated state.
fn pair_update(
    a: &Automata,
    p: &mut Pairs,
    mean_stress_increment: &[f64],
    next_distance: &[f64],
    k: &StepConstants,
) {
    let (inputs, all) = pair_stage_views(
        [&a.position, &a.reference_position, &a.angular_velocity],
        p,
        mean_stress_increment,
        next_distance,
        k,
    );
    for_chunks(all, 0, &|p_off, chunk: PairSlices| {
        let range = (p_off, p_off + chunk.st.len());
        update_pairs(range, chunk, p_off, &inputs, |_| {});
    });
}

/// Runs `f` on chunks of `PAIR_CHUNK` consecutive pairs of `slices` (starting at pair `p_off`),
/// halving the run for `rayon::join`.
fn for_chunks<F>(slices: PairSlices, p_off: usize, f: &F)
where
    F: Fn(usize, PairSlices) + Sync,
{
    let n = slices.st.len();
    if n <= PAIR_CHUNK {
        f(p_off, slices);
        return;
    }
    let mid = (n / PAIR_CHUNK).div_ceil(2) * PAIR_CHUNK;
    let (left, right) = slices.split(mid);
    rayon::join(
        || for_chunks(left, p_off, f),
        || for_chunks(right, p_off + mid, f),
    );
}

/// What stage F reads and writes, split into the inputs it shares between workers and the
/// arrays of the pairs it updates; `ends` are the automata's positions, reference positions
/// and angular velocities.
fn pair_stage_views<'a>(
    ends: [&'a [[f64; 3]]; 3],
    p: &'a mut Pairs,
    mean_stress_increment: &'a [f64],
    next_distance: &'a [f64],
    k: &'a StepConstants,
) -> (BlockInputs<'a>, PairSlices<'a>) {
    let [position, xp, w] = ends;
    let Pairs {
        first,
        second,
        state,
        distance,
        normal_stress,
        strain_first,
        strain_second,
        shear_stress,
        moment,
        area,
        contact_distance,
        sample_pairs,
        ..
    } = p;
    let inputs = BlockInputs {
        first,
        second,
        area,
        next_distance,
        pair: PairInputs {
            x: position,
            xp,
            w,
            dsm: mean_stress_increment,
            sample_pairs: *sample_pairs,
            k,
        },
    };
    let slices = PairSlices {
        st: state,
        rr: distance,
        sig: normal_stress,
        eij: strain_first,
        eji: strain_second,
        tau: shear_stress,
        mu: moment,
        rc: contact_distance,
    };
    (inputs, slices)
}

/// A pair as stage F leaves it: what the sums of its automata read.
struct UpdatedPair {
    q: usize,
    i: usize,
    j: usize,
    /// n^(n+1)
    n: [f64; 3],
    sig: f64,
    tau: [f64; 3],
    mu: [f64; 3],
    /// r^(n+1) and the contact arm q_ij of `first`
    r: f64,
    q_ij: f64,
}

/// Stage F on the pairs `range.0..range.1` (slices starting at pair `p_off`), in ascending
/// order, handing each updated pair to `after`.
fn update_pairs(
    range: (usize, usize),
    sl: PairSlices,
    p_off: usize,
    inputs: &BlockInputs,
    mut after: impl FnMut(UpdatedPair),
) {
    let PairSlices {
        st,
        rr,
        sig,
        eij,
        eji,
        tau,
        mu,
        rc,
    } = sl;
    // every slice cut to the range, so that the compiler sees each index below its length and
    // drops the bounds checks (a dozen per pair otherwise, each reloading a length)
    let (len, o) = (range.1 - range.0, range.0 - p_off);
    let (st, rr, sig) = (
        &mut st[o..o + len],
        &mut rr[o..o + len],
        &mut sig[o..o + len],
    );
    let (eij, eji, rc) = (
        &mut eij[o..o + len],
        &mut eji[o..o + len],
        &mut rc[o..o + len],
    );
    let (tau, mu) = (&mut tau[o..o + len], &mut mu[o..o + len]);
    let first = &inputs.first[range.0..range.1];
    let second = &inputs.second[range.0..range.1];
    let next_distance = &inputs.next_distance[range.0..range.1];
    for m in 0..len {
        let q = range.0 + m;
        let (i, j) = (first[m] as usize, second[m] as usize);
        let (n, q_ij) = update_pair(
            q,
            i,
            j,
            next_distance[m],
            PairSlot {
                st: &mut st[m],
                rr: &mut rr[m],
                sig: &mut sig[m],
                eij: &mut eij[m],
                eji: &mut eji[m],
                tau: &mut tau[m],
                mu: &mut mu[m],
                rc: &mut rc[m],
            },
            &inputs.pair,
        );
        after(UpdatedPair {
            q,
            i,
            j,
            n,
            sig: sig[m],
            tau: tau[m],
            mu: mu[m],
            r: rr[m],
            q_ij,
        });
    }
}

/// One pair's mutable state and its step slot, as stage F updates them.
struct PairSlot<'a> {
    st: &'a mut PairState,
    rr: &'a mut f64,
    sig: &'a mut f64,
    eij: &'a mut f64,
    eji: &'a mut f64,
    tau: &'a mut [f64; 3],
    mu: &'a mut [f64; 3],
    rc: &'a mut f64,
}

/// What stage F reads of the automata and the step.
struct PairInputs<'a> {
    x: &'a [[f64; 3]],
    xp: &'a [[f64; 3]],
    w: &'a [[f64; 3]],
    dsm: &'a [f64],
    sample_pairs: usize,
    k: &'a StepConstants,
}

/// Stage F for pair `q` of automata `i` → `j` at the new distance `r`: returns the new
/// direction n^(n+1) = (x_j − x_i)/r, which is [`direction`] of the positions and r, and the
/// contact arm q_ij of `first`, which is [`contact_arm`] of the updated pair.
#[inline(always)]
fn update_pair(
    q: usize,
    i: usize,
    j: usize,
    r: f64,
    s: PairSlot,
    a: &PairInputs,
) -> ([f64; 3], f64) {
    let PairSlot {
        st,
        rr,
        sig,
        eij,
        eji,
        tau,
        mu,
        rc,
    } = s;
    let (x, xp, w, dsm, k) = (a.x, a.xp, a.w, a.dsm, a.k);
    let dt = k.dt;
    // The normal law and the three divisions first, in program order: they head the pair's
    // longest dependency chain (Δε → the contact arms → the shear increment and the torques),
    // and an out-of-order core starts them only once it has read this far. The values are the
    // law's; an open pair, or one that opens below, discards the new strains and stress.
    let state = *st;
    // Δr from r^n and the gap before this stage changes them
    let dr = increment_of(state, *rr, r, *rc);
    // normal law (spec step 5); a new contact has no many-body term
    let (dsm_i, dsm_j) = many_body_increments(q < a.sample_pairs, dsm, i, j);
    let (de_ij, de_ji, dsig) = k.normal.increment(dr, dsm_i, dsm_j);
    let s = *sig + dsig;
    let (e_ij, e_ji) = (*eij + de_ij, *eji + de_ji);
    // contact arms, rescaled so that q_ij + q_ji = r exactly (angular momentum)
    let (qa, qb) = (1.0 + e_ij, 1.0 + e_ji);
    let f = r / (qa + qb);
    // r^(n+1) computed by stage B (no second square root)
    let inv_r = 1.0 / r;
    // n^n as the previous step formed it: (x_j − x_i)/r^n of its positions
    let n_old = direction(xp, i, j, *rr);
    let n = scale(sub(x[j], x[i]), inv_r);
    let dphi = cross(n_old, n);
    *rr = r;
    if state == PairState::Open {
        *sig = 0.0;
        *tau = [0.0; 3];
        *mu = [0.0; 3];
        return (n, 0.5 * r);
    }
    *eij = e_ij;
    *eji = e_ji;
    // a broken pair pulled into tension opens (spec step 6)
    if state == PairState::Contact && s > 0.0 {
        *st = PairState::Open;
        *rc = r;
        *sig = 0.0;
        *tau = [0.0; 3];
        *mu = [0.0; 3];
        return (n, 0.5 * r);
    }
    *sig = s;
    let (q_ij, q_ji) = (qa * f, qb * f);
    // objective rotation of the histories with the pair (spec step 7)
    let dth_i = scale(w[i], dt);
    let dth_j = scale(w[j], dt);
    let spin = 0.5 * dot(add(dth_i, dth_j), n);
    let psi = add(dphi, scale(n, spin));
    let rot = Rotation::new(psi);
    let mut t = rot.apply(*tau);
    t = sub(t, scale(n, dot(t, n)));
    let mut u = rot.apply(*mu);
    // increments (spec steps 8–9)
    t = add(
        t,
        k.shear
            .increment(r, inv_r, n_old, n, q_ij, q_ji, dth_i, dth_j),
    );
    u = add(u, k.rotation.increment(q_ij, q_ji, dth_i, dth_j));
    if state == PairState::Contact {
        (t, u) = k.contact.cap(s, t, u);
    }
    *tau = t;
    *mu = u;
    (n, q_ij)
}

/// Where stage G takes each automaton's pair sums from.
#[derive(Clone, Copy)]
enum GatherFrom<'a> {
    /// Its pair list, for every automaton (the CSR gather).
    PairLists,
    /// The pair stage's sums, except for the block heads (gathered over their pair lists).
    Sums(&'a [PairSums], &'a [Block]),
    /// The fused pass, which has already run [`finish_translation`] for every automaton but
    /// the block heads, leaving its work in `work`: those get [`finish_rotation`] only, the
    /// heads the whole of stage G from their pair lists.
    Translated {
        blocks: &'a [Block],
        work: &'a [f64],
    },
}

/// Stage G: gathers F_i, M_i and σ_i over each automaton's pairs in ascending order (or takes
/// them from where `from` says), the work of the internal forces over the step, then the
/// final kick and the boundary velocities; the positions become the reference of the next
/// step's directions. The energies are summed per chunk of `AUTOMATON_CHUNK` automata in
/// ascending order, whatever `from` is.
/// The chunks of `v` (σm^(n−1)) beside the other per-automaton arrays of `n` automata: `Some`
/// chunks when it is kept, as many `None`s when it is empty.
fn optional_chunks(
    v: &mut [f64],
    n: usize,
) -> impl IndexedParallelIterator<Item = Option<&mut [f64]>> {
    debug_assert!(v.is_empty() || v.len() == n);
    if v.is_empty() {
        rayon::iter::Either::Left(
            (0..n.div_ceil(AUTOMATON_CHUNK))
                .into_par_iter()
                .map(|_| None),
        )
    } else {
        rayon::iter::Either::Right(v.par_chunks_mut(AUTOMATON_CHUNK).map(Some))
    }
}

fn gather_kick(
    a: &mut Automata,
    p: &Pairs,
    k: &StepConstants,
    bc: &Prescribed,
    partials: &mut [Partial],
    from: GatherFrom,
) {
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
    } = a;
    let fin = FinishInputs {
        position,
        mass: *mass,
        inertia: *inertia,
        volume,
        group,
        half: 0.5 * k.dt,
        bc,
    };
    let position = &*position;
    (
        force.par_chunks_mut(AUTOMATON_CHUNK),
        torque.par_chunks_mut(AUTOMATON_CHUNK),
        stress.par_chunks_mut(AUTOMATON_CHUNK),
        mean_stress.par_chunks_mut(AUTOMATON_CHUNK),
        optional_chunks(mean_stress_prev, position.len()),
        velocity.par_chunks_mut(AUTOMATON_CHUNK),
        angular_velocity.par_chunks_mut(AUTOMATON_CHUNK),
        reference_position.par_chunks_mut(AUTOMATON_CHUNK),
        partials.par_iter_mut(),
    )
        .into_par_iter()
        .enumerate()
        .for_each(|(c, (fo, to, sg, sm, mut smp, v, w, xr, part))| {
            let i0 = c * AUTOMATON_CHUNK;
            // the chunks cut to one length: no bounds checks on them in the loop
            let len = fo.len();
            let (to, v, w, xr) = (&mut to[..len], &mut v[..len], &mut w[..len], &mut xr[..len]);
            // most chunks hold no block head: they skip the per-automaton search
            let heads_here = match from {
                GatherFrom::Translated { blocks, .. } | GatherFrom::Sums(_, blocks) => {
                    holds_a_head(blocks, i0, i0 + len)
                }
                GatherFrom::PairLists => false,
            };
            let in_a_head = |i: usize, blocks: &[Block]| heads_here && in_head(blocks, i);
            let mut kinetic = 0.0;
            let mut work = 0.0;
            let mut bad = u32::MAX;
            for m in 0..len {
                let i = i0 + m;
                let done = match from {
                    GatherFrom::Translated { blocks, work } if !in_a_head(i, blocks) => {
                        let mut done =
                            finish_rotation(i, &mut w[m], &mut xr[m], (fo[m], to[m], v[m]), &fin);
                        done.work = work[i];
                        done
                    }
                    _ => {
                        let sums_i = match from {
                            GatherFrom::Sums(sums, blocks) if !in_a_head(i, blocks) => sums[i],
                            _ => gather_sums(p, position, i),
                        };
                        let slot = AutomatonSlot {
                            translation: TranslationSlot {
                                force: &mut fo[m],
                                torque: &mut to[m],
                                stress: &mut sg[m],
                                mean_stress: &mut sm[m],
                                mean_stress_prev: smp.as_mut().map(|s| &mut s[m]),
                                velocity: &mut v[m],
                            },
                            angular_velocity: &mut w[m],
                            reference_position: &mut xr[m],
                        };
                        finish_automaton(i, &sums_i, slot, &fin)
                    }
                };
                work += done.work;
                kinetic += done.kinetic;
                if !done.finite() && bad == u32::MAX {
                    bad = i as u32;
                }
            }
            *part = Partial {
                kinetic,
                work,
                first_non_finite: bad,
            };
        });
}

/// What finishing an automaton reads beside its own slots: the state's fixed arrays, the half
/// step and the boundary velocities at t + Δt.
struct FinishInputs<'a> {
    position: &'a [[f64; 3]],
    mass: f64,
    inertia: f64,
    volume: &'a [f64],
    group: &'a [u8],
    half: f64,
    bc: &'a Prescribed,
}

/// The slots of one automaton that finishing it writes: those of [`finish_translation`], and
/// the two [`finish_rotation`] writes.
struct AutomatonSlot<'a> {
    translation: TranslationSlot<'a>,
    angular_velocity: &'a mut [f64; 3],
    reference_position: &'a mut [f64; 3],
}

/// What finishing one automaton adds to its chunk's partial sums.
#[derive(Clone, Copy)]
struct Finished {
    /// Its kinetic energy after the final kick.
    kinetic: f64,
    /// The work of its internal forces over the step.
    work: f64,
    /// 0 (of either sign) when its new force, torque, velocities and position are all finite,
    /// NaN otherwise.
    probe: f64,
}

impl Finished {
    #[inline(always)]
    fn finite(&self) -> bool {
        self.probe == 0.0
    }
}

/// Stage G for automaton `i` from the sums of its pairs: [`finish_translation`], then
/// [`finish_rotation`] (the fused pass runs them apart, the second after every pair is done).
#[inline(always)]
fn finish_automaton(i: usize, sums: &PairSums, s: AutomatonSlot, c: &FinishInputs) -> Finished {
    let AutomatonSlot {
        translation,
        angular_velocity,
        reference_position,
    } = s;
    let (work, kicked) = finish_translation(i, sums, translation, *angular_velocity, c);
    let mut done = finish_rotation(i, angular_velocity, reference_position, kicked, c);
    done.work = work;
    done
}

/// The new force, torque and velocity of an automaton, from [`finish_translation`] to
/// [`finish_rotation`].
type Kicked = ([f64; 3], [f64; 3], [f64; 3]);

/// The slots of one automaton that [`finish_translation`] writes.
struct TranslationSlot<'a> {
    force: &'a mut [f64; 3],
    torque: &'a mut [f64; 3],
    stress: &'a mut [f64; 6],
    mean_stress: &'a mut f64,
    /// Absent unless the lagged predictor keeps σm^(n−1) ([`Automata::mean_stress_prev`]).
    mean_stress_prev: Option<&'a mut f64>,
    velocity: &'a mut [f64; 3],
}

/// The first half of stage G for automaton `i`: σ_i and σm_i from the sums of its pairs (the
/// previous σm kept), the new force and torque, the final kick of the velocity and the
/// boundary velocities; returns the work of the internal forces over the step, with `w` the
/// angular velocity at the half step, and the new force, torque and velocity (what
/// [`finish_rotation`] takes). It writes nothing that the pair stage reads.
#[inline(always)]
fn finish_translation(
    i: usize,
    sums: &PairSums,
    s: TranslationSlot,
    w: [f64; 3],
    c: &FinishInputs,
) -> (f64, Kicked) {
    let PairSums {
        force: f,
        torque: t,
        stress: s9,
    } = *sums;
    let half = c.half;
    let iv = 1.0 / c.volume[i];
    let s6 = [
        s9[0] * iv,
        s9[4] * iv,
        s9[8] * iv,
        0.5 * (s9[5] + s9[7]) * iv,
        0.5 * (s9[2] + s9[6]) * iv,
        0.5 * (s9[1] + s9[3]) * iv,
    ];
    *s.stress = s6;
    if let Some(prev) = s.mean_stress_prev {
        *prev = *s.mean_stress;
    }
    *s.mean_stress = (s6[0] + s6[1] + s6[2]) / 3.0;
    let v = *s.velocity;
    // work of the internal forces over the step (trapezoid): Δx = Δt v^(n+½)
    let work = half * (dot(v, add(*s.force, f)) + dot(w, add(*s.torque, t)));
    *s.force = f;
    *s.torque = t;
    let mut vi = add(v, scale(f, half / c.mass));
    c.bc.apply(c.group[i], &mut vi);
    *s.velocity = vi;
    (work, (f, t, vi))
}

/// The second half of stage G for automaton `i`, after [`finish_translation`] gave it the new
/// force f, torque t and velocity v: the final kick of the angular velocity, the kinetic
/// energy, and the position as the reference of the next step's directions (both of which the
/// pair stage reads).
#[inline(always)]
fn finish_rotation(
    i: usize,
    w: &mut [f64; 3],
    reference_position: &mut [f64; 3],
    (f, t, vi): Kicked,
    c: &FinishInputs,
) -> Finished {
    let wi = add(*w, scale(t, c.half / c.inertia));
    *w = wi;
    let kinetic = 0.5 * (c.mass * dot(vi, vi) + c.inertia * dot(wi, wi));
    // one test: a NaN or an infinity anywhere makes the sum non-finite (the products with 0.0
    // keep the magnitudes irrelevant and cannot overflow a finite value)
    let x = c.position[i];
    *reference_position = x;
    let probe = (f[0] + f[1] + f[2] + t[0] + t[1] + t[2]) * 0.0
        + (vi[0] + vi[1] + vi[2] + wi[0] + wi[1] + wi[2]) * 0.0
        + (x[0] + x[1] + x[2]) * 0.0;
    Finished {
        kinetic,
        work: 0.0,
        probe,
    }
}

/// Whether any block head overlaps the automata `lo..hi` (when none does, [`in_head`] is false
/// for all of them, and a pass over them can skip the search).
#[inline(always)]
fn holds_a_head(blocks: &[Block], lo: usize, hi: usize) -> bool {
    blocks
        .iter()
        .any(|b| b.lo < b.head_end && b.lo < hi && lo < b.head_end)
}

/// Whether automaton `i` lies in the head of its block (its sums are gathered by stage G).
#[inline(always)]
fn in_head(blocks: &[Block], i: usize) -> bool {
    let b = blocks.partition_point(|b| b.hi <= i);
    b < blocks.len() && i < blocks[b].head_end
}

/// F_i, M_i and the nine products q n ⊗ F of automaton `i`, summed over its pairs in ascending
/// order from the state the pair stage left (the CSR gather).
#[inline(always)]
fn gather_sums(p: &Pairs, position: &[[f64; 3]], i: usize) -> PairSums {
    let mut sums = PairSums::default();
    for q in p.pairs_of(i) {
        // n^(n+1) as the pair stage formed it: (x_j − x_i)/r^(n+1)
        let (fi, fj) = (p.first[q] as usize, p.second[q] as usize);
        let n = direction(position, fi, fj, p.distance[q]);
        let sa = p.area[q];
        let fp = force_of(sa, p.normal_stress[q], p.shear_stress[q], n);
        let sm_ = scale(p.moment[q], sa);
        // the contact arm q_ij of the pair stage; q_ji = r − q_ij
        let q_ij = contact_arm(p, q);
        let is_first = fi == i;
        let arm = if is_first { q_ij } else { p.distance[q] - q_ij };
        add_terms(&mut sums, is_first, fp, sm_, cross(n, fp), arm, n);
    }
    sums
}

/// Adds one pair's terms to the sums of one of its automata, `first` (the force F and the
/// specific moment S μ as they act on it) or `second` (their opposites), with its contact arm:
/// the torque q n × F and the stress products q n ⊗ F. The pair stage's sums and the CSR gather
/// both add through here, in ascending pair order, which is what makes them bit-identical.
#[inline(always)]
fn add_terms(
    sums: &mut PairSums,
    is_first: bool,
    fp: [f64; 3],
    sm_: [f64; 3],
    n_cross_f: [f64; 3],
    arm: f64,
    n: [f64; 3],
) {
    if is_first {
        sums.force = add(sums.force, fp);
        sums.torque = add(sums.torque, sm_);
    } else {
        sums.force = sub(sums.force, fp);
        sums.torque = sub(sums.torque, sm_);
    }
    // torque of the contact force at the contact point: q n × F (both sides)
    sums.torque = add(sums.torque, scale(n_cross_f, arm));
    // stress: q n ⊗ F (the same outer product for both sides)
    add_outer(&mut sums.stress, arm, n, fp);
}

/// s9 += (arm n) ⊗ F, row-major.
#[inline(always)]
fn add_outer(s9: &mut [f64; 9], arm: f64, n: [f64; 3], fp: [f64; 3]) {
    for al in 0..3 {
        let an = arm * n[al];
        for be in 0..3 {
            s9[3 * al + be] += an * fp[be];
        }
    }
}

/// The mutable pair arrays of a run of consecutive pairs (stage F with sums).
struct PairSlices<'a> {
    st: &'a mut [PairState],
    rr: &'a mut [f64],
    sig: &'a mut [f64],
    eij: &'a mut [f64],
    eji: &'a mut [f64],
    tau: &'a mut [[f64; 3]],
    mu: &'a mut [[f64; 3]],
    rc: &'a mut [f64],
}

impl<'a> PairSlices<'a> {
    /// Splits before pair `at` (relative to the slices).
    fn split(self, at: usize) -> (PairSlices<'a>, PairSlices<'a>) {
        let (st0, st1) = self.st.split_at_mut(at);
        let (rr0, rr1) = self.rr.split_at_mut(at);
        let (sig0, sig1) = self.sig.split_at_mut(at);
        let (eij0, eij1) = self.eij.split_at_mut(at);
        let (eji0, eji1) = self.eji.split_at_mut(at);
        let (tau0, tau1) = self.tau.split_at_mut(at);
        let (mu0, mu1) = self.mu.split_at_mut(at);
        let (rc0, rc1) = self.rc.split_at_mut(at);

        (
            PairSlices {
                st: st0,
                rr: rr0,
                sig: sig0,
                eij: eij0,
                eji: eji0,
                tau: tau0,
                mu: mu0,
                rc: rc0,
            },
            PairSlices {
                st: st1,
                rr: rr1,
                sig: sig1,
                eij: eij1,
                eji: eji1,
                tau: tau1,
                mu: mu1,
                rc: rc1,
            },
        )
    }
}

/// What the blocks of stage F read: the pair topology and areas, r^(n+1), and the inputs of
/// the pair laws.
struct BlockInputs<'a> {
    first: &'a [u32],
    second: &'a [u32],
    area: &'a Palette,
    next_distance: &'a [f64],
    pair: PairInputs<'a>,
}

/// Stage F with the sums of stage G: each block updates its pairs in ascending order and adds
/// each pair's force, torque and stress terms to the sums of its two automata as soon as the
/// pair is done, so stage G reads the sums instead of visiting every pair twice. An automaton's
/// terms arrive in ascending pair order, as the CSR gather adds them, so the sums are the
/// gather's bit for bit; the automata of a block's head, which also belong to pairs of earlier
/// blocks, are left to the CSR gather (see [`Block`]). The pairs the new-contact search
/// appended come after every block: their ids exceed every sample pair's, so adding them last
/// keeps each sum in ascending order.
#[allow(clippy::too_many_arguments)]
fn pair_update_summed(
    a: &Automata,
    p: &mut Pairs,
    mean_stress_increment: &[f64],
    next_distance: &[f64],
    sums: &mut [PairSums],
    blocks: &[Block],
    k: &StepConstants,
) {
    let sample_pairs = p.sample_pairs;
    let (inputs, all) = pair_stage_views(
        [&a.position, &a.reference_position, &a.angular_velocity],
        p,
        mean_stress_increment,
        next_distance,
        k,
    );
    let (sample, appended) = all.split(sample_pairs);
    run_blocks(blocks, sample, &mut *sums, 0, 0, &inputs);
    let n_appended = appended.st.len();
    if n_appended > 0 {
        add_pairs(
            (sample_pairs, sample_pairs + n_appended),
            appended,
            sums,
            sample_pairs,
            0,
            &inputs,
            |i| !in_head(blocks, i),
        );
    }
}

/// Runs the blocks `blocks` of stage F, whose slices start at pair `p_off` and automaton
/// `a_off`.
fn run_blocks(
    blocks: &[Block],
    pairs: PairSlices,
    sums: &mut [PairSums],
    p_off: usize,
    a_off: usize,
    inputs: &BlockInputs,
) {
    for_blocks(
        blocks,
        (pairs, sums),
        p_off,
        a_off,
        &|(pairs, sums): (PairSlices, &mut [PairSums]), pair_at, automaton_at| {
            let (pl, pr) = pairs.split(pair_at);
            let (sl, sr) = sums.split_at_mut(automaton_at);
            ((pl, sl), (pr, sr))
        },
        &|b, (pairs, sums), p_off, a_off| {
            sums[b.head_end - a_off..b.hi - a_off].fill(PairSums::default());
            add_pairs(b.pairs, pairs, sums, p_off, a_off, inputs, |i| {
                (b.head_end..b.hi).contains(&i)
            });
        },
    );
}

/// Updates the pairs `range.0..range.1` (slices starting at pair `p_off`) in ascending order and
/// adds each pair's terms to the sums (starting at automaton `a_off`) of those of its automata
/// that `owns` (see [`pair_update_summed`]).
fn add_pairs(
    range: (usize, usize),
    sl: PairSlices,
    sums: &mut [PairSums],
    p_off: usize,
    a_off: usize,
    inputs: &BlockInputs,
    owns: impl Fn(usize) -> bool,
) {
    update_pairs(range, sl, p_off, inputs, |u| {
        let sa = inputs.area[u.q];
        let fp = force_of(sa, u.sig, u.tau, u.n);
        let sm_ = scale(u.mu, sa);
        let c = cross(u.n, fp);
        if owns(u.i) {
            add_terms(&mut sums[u.i - a_off], true, fp, sm_, c, u.q_ij, u.n);
        }
        if owns(u.j) {
            add_terms(&mut sums[u.j - a_off], false, fp, sm_, c, u.r - u.q_ij, u.n);
        }
    });
}

/// Stage H: breaks the bonded pairs whose pair-averaged tensor exceeds min(σc_i, σc_j).
///
/// A criterion is a convex function of the tensor (Mises is a norm of the deviator; Drucker–Prager
/// adds a linear term), and the pair tensor is a convex combination of the two automata's
/// (weights q/r ∈ (0, 1)), so σ_eq(pair) ≤ max(σ_eq(σ_i), σ_eq(σ_j)). The per-automaton values
/// are computed first, into `equivalent_stress` (the workspace buffer that held Δσm until the
/// pair stage, so no array is added), and pairs whose bound stays below the strength skip the
/// pair tensor.
fn fracture<C: FractureCriterion>(
    a: &Automata,
    p: &mut Pairs,
    equivalent_stress: &mut [f64],
    criterion: &C,
) -> usize {
    let stress = &a.stress;
    equivalent_stress
        .par_chunks_mut(AUTOMATON_CHUNK)
        .enumerate()
        .for_each(|(c, eq)| {
            let i0 = c * AUTOMATON_CHUNK;
            for m in 0..eq.len() {
                eq[m] = criterion.equivalent_stress(&stress[i0 + m]);
            }
        });
    let bound = &*equivalent_stress;
    let Pairs {
        first,
        second,
        state,
        distance,
        contact_distance,
        strain_first,
        strain_second,
        ..
    } = p;
    let (first, second, distance, eij, eji) = (
        &*first,
        &*second,
        &*distance,
        &*strain_first,
        &*strain_second,
    );
    let (stress, strength) = (&a.stress, &a.strength);
    (
        state.par_chunks_mut(PAIR_CHUNK),
        contact_distance.par_chunks_mut(PAIR_CHUNK),
    )
        .into_par_iter()
        .enumerate()
        .map(|(c, (st, rc))| {
            let p0 = c * PAIR_CHUNK;
            // the pair columns cut to the chunk: no bounds checks on them in the loop
            let pairs = p0..p0 + st.len();
            let (first, second) = (&first[pairs.clone()], &second[pairs.clone()]);
            let (distance, eij, eji) = (&distance[pairs.clone()], &eij[pairs.clone()], &eji[pairs]);
            let mut broken = 0usize;
            for m in 0..st.len() {
                if st[m] != PairState::Bonded {
                    continue;
                }
                let (i, j) = (first[m] as usize, second[m] as usize);
                let limit = *strength;
                if bound[i].max(bound[j]) <= limit {
                    continue;
                }
                let arm = arm_of(st[m], distance[m], eij[m], eji[m]);
                let s = pair_tensor(arm / distance[m], &stress[i], &stress[j]);
                if criterion.equivalent_stress(&s) > limit {
                    st[m] = PairState::Contact;
                    rc[m] = f64::INFINITY;
                    broken += 1;
                }
            }
            broken
        })
        .sum()
}

/// The mean-stress increments the normal law of a pair of automata `i` → `j` sees: theirs for
/// a `sample` pair, none for a pair added by the new-contact search (a contact spring without
/// the many-body term).
#[inline(always)]
fn many_body_increments(sample: bool, dsm: &[f64], i: usize, j: usize) -> (f64, f64) {
    if sample { (dsm[i], dsm[j]) } else { (0.0, 0.0) }
}

/// The force S_p (σ_p n + τ_p) of a pair with area `sa`, stresses `sig` and `tau` and direction
/// `n` on its `first` automaton (zero for an open pair, whose σ_p and τ_p are zero).
#[inline(always)]
fn force_of(sa: f64, sig: f64, tau: [f64; 3], n: [f64; 3]) -> [f64; 3] {
    [
        sa * (sig * n[0] + tau[0]),
        sa * (sig * n[1] + tau[1]),
        sa * (sig * n[2] + tau[2]),
    ]
}

/// The pair-averaged tensor σ_(ij) = w_i σ_i + (1 − w_i) σ_j, w_i = q_ij / r (the weights of the
/// contact arms, q_ij + q_ji = r).
#[inline(always)]
fn pair_tensor(wi: f64, si: &[f64; 6], sj: &[f64; 6]) -> [f64; 6] {
    let wj = 1.0 - wi;
    [
        wi * si[0] + wj * sj[0],
        wi * si[1] + wj * sj[1],
        wi * si[2] + wj * sj[2],
        wi * si[3] + wj * sj[3],
        wi * si[4] + wj * sj[4],
        wi * si[5] + wj * sj[5],
    ]
}

/// Recomputes the forces F_i, torques M_i, stresses σ_i and mean stresses σm_i of every automaton
/// from the pair histories as they stand (σ_p, τ_p, μ_p, ε_ij, ε_ji, r; n from the positions), without moving
/// anything: the contact arms of stage F, then the gather of stage G with a zero time step (no
/// kick, no work). Afterwards σm^(n−1) = σm^n, as in a steady state. For a state
/// set up between steps (the elastic start of a loading run).
pub(crate) fn refresh_forces(state: &mut State, k: &StepConstants, partials: &mut [Partial]) {
    let State {
        automata, pairs, ..
    } = state;
    let at_rest = StepConstants { dt: 0.0, ..*k };
    gather_kick(
        automata,
        pairs,
        &at_rest,
        &Prescribed::default(),
        partials,
        GatherFrom::PairLists,
    );
    if !automata.mean_stress_prev.is_empty() {
        automata
            .mean_stress_prev
            .copy_from_slice(&automata.mean_stress);
    }
}

/// The largest ratio σ_eq(σ_(ij)) / min(σc_i, σc_j) over the bonded pairs, with the stresses and
/// the contact arms left by [`refresh_forces`] (0 when no pair is bonded): the factor by which a
/// state whose stresses scale linearly with the load reaches the fracture criterion, since every
/// criterion is positively homogeneous of degree one in the tensor.
pub(crate) fn max_criterion_ratio<C: FractureCriterion>(
    a: &Automata,
    p: &Pairs,
    criterion: &C,
) -> f64 {
    (0..p.first.len())
        .into_par_iter()
        .with_min_len(PAIR_CHUNK)
        .filter(|&q| p.state[q] == PairState::Bonded)
        .map(|q| {
            let (i, j) = (p.first[q] as usize, p.second[q] as usize);
            let limit = a.strength;
            let s = pair_tensor(
                contact_arm(p, q) / p.distance[q],
                &a.stress[i],
                &a.stress[j],
            );
            criterion.equivalent_stress(&s) / limit
        })
        .reduce(|| 0.0, f64::max)
}
