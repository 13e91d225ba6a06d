//! New contacts (`engine.new_contacts`): the search against brute force, two automata that were
//! never paired colliding, and the search's effect on determinism and on a restored snapshot.

use mca_core::contact::unlisted_pairs_within;
use mca_core::{
    CompressionScene, EngineParams, InteractionModel, Material, Numerics, PairState, Recorder,
    Simulation, State, SurfaceRule, run_compression,
};
use proptest::prelude::*;

use crate::helpers::{custom, fcc, zro2_elastic};

const D: f64 = 1e-6;

fn with_new_contacts(on: bool, threads: usize) -> EngineParams {
    EngineParams {
        numerics: Numerics {
            threads,
            ..Numerics::default()
        },
        model: InteractionModel {
            surface_rule: SurfaceRule::Plain,
            new_contacts: on,
            ..InteractionModel::default()
        },
    }
}

/// Two automata 1.5 d apart, never paired, sent head-on at each other. Speed of each; the
/// contact lasts a few tens of steps at this speed.
const SPEED: f64 = 50.0;

fn collision(on: bool) -> (Simulation, f64, f64) {
    let s = custom(vec![[0.0; 3], [1.5 * D, 0.0, 0.0]], &[]);
    let mut sim = Simulation::new(&s, &zro2_elastic(), &with_new_contacts(on, 1)).unwrap();
    sim.state_mut().automata.velocity[0] = [SPEED, 0.0, 0.0];
    sim.state_mut().automata.velocity[1] = [-SPEED, 0.0, 0.0];
    // a relative travel of 3 d: free automata end 1.5 d apart on the other side; colliding ones
    // touch after 0.5 d and come apart again
    let steps = (3.0 * D / (2.0 * SPEED) / sim.dt_s()) as usize;
    let mut min_gap = f64::INFINITY;
    let mut touching_force_seen = false;
    for _ in 0..steps {
        sim.step().unwrap();
        let st = sim.state();
        let r = st.automata.position[1][0] - st.automata.position[0][0];
        min_gap = min_gap.min(r);
        let f = st.automata.force[1][0];
        // no force before the automata touch: the open pair exerts nothing while r ≥ d
        if r >= D {
            assert_eq!(f, 0.0, "force {f} N at r = {r} m ≥ d");
        } else if f > 0.0 {
            touching_force_seen = true;
            // a new contact is a spring without the many-body term: the increments below d
            // telescope to σ = G (r − d)/R (with the term it would be (G (r − d)/R)/(1 − D/12))
            let g = zro2_elastic().shear_modulus();
            let expect = g * (r - D) / (0.5 * D);
            let sigma = st.pairs.normal_stress[0];
            // tolerance: rounding of the summed increments, a few ulps per step of contact
            assert!(
                (sigma - expect).abs() <= 1e-9 * expect.abs(),
                "σ = {sigma} Pa against G (r − d)/R = {expect} Pa"
            );
        }
    }
    if on {
        assert!(touching_force_seen, "the contact pushes the automata apart");
    }
    let v_rel = sim.state().automata.velocity[1][0] - sim.state().automata.velocity[0][0];
    (sim, min_gap, v_rel)
}

/// Without the search the two automata pass through each other; with it they bounce off, the
/// contact elastic (broken-pair law, μ_f = 0): the relative velocity reverses with its size.
#[test]
fn automata_that_were_never_paired_collide_with_new_contacts() {
    let (_, gap_off, _) = collision(false);
    assert!(
        gap_off < 0.1 * D,
        "without new contacts they pass through: min distance {gap_off}"
    );
    let (sim, gap_on, v_rel) = collision(true);
    let (searches, added) = sim.contact_searches().unwrap();
    assert_eq!(added, 1, "one new pair ({searches} searches)");
    assert_eq!(sim.state().n_pairs(), 1);
    // the overlap of an elastic contact at this speed: δ = v_rel √(μ/k) ≈ 0.02 d, k = S G/R
    assert!(
        gap_on > 0.95 * D,
        "with new contacts they touch and separate: min distance {gap_on}"
    );
    assert_eq!(sim.state().pairs.state[0], PairState::Open, "apart again");
    // tolerance: the velocity-Verlet energy error over a contact resolved in ~10 steps
    // (ω dt ≈ 0.3: (ω dt)²/8 ≈ 1 %), with a margin
    assert!(
        (v_rel - 2.0 * SPEED).abs() < 0.03 * 2.0 * SPEED,
        "relative velocity after the bounce {v_rel} m/s, before {} m/s",
        -2.0 * SPEED
    );
}

fn state_of(positions: Vec<[f64; 3]>, edges: &[(u32, u32)]) -> State {
    State::new(
        &custom(positions, edges),
        &zro2_elastic(),
        SurfaceRule::Plain,
    )
    .unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// The cell-list search returns exactly the brute-force set: every pair closer than the
    /// cutoff that the pair list does not hold, ascending.
    #[test]
    fn the_search_finds_what_brute_force_finds(
        points in prop::collection::vec((0.0f64..6.0, 0.0f64..4.0, 0.0f64..3.0), 2..70),
        listed_fraction in 0.0f64..1.0,
        cutoff in 0.3f64..2.5,
    ) {
        let positions: Vec<[f64; 3]> = points.iter().map(|p| [p.0 * D, p.1 * D, p.2 * D]).collect();
        let n = positions.len();
        let dist = |i: usize, j: usize| {
            let d: Vec<f64> = (0..3).map(|k| positions[j][k] - positions[i][k]).collect();
            (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
        };
        // list a deterministic share of the close pairs (and a few far ones), as a pair list would
        let mut edges = Vec::new();
        let mut k = 0usize;
        for i in 0..n {
            for j in i + 1..n {
                k += 1;
                let r = dist(i, j);
                if r > 0.0 && (k as f64 * 0.618).fract() < listed_fraction && r < 3.0 * D {
                    edges.push((i as u32, j as u32));
                }
            }
        }
        let st = state_of(positions.clone(), &edges);
        let found = unlisted_pairs_within(&positions, &st.pairs, cutoff * D);
        let mut expect = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                if dist(i, j) < cutoff * D && !edges.contains(&(i as u32, j as u32)) {
                    expect.push((i as u32, j as u32));
                }
            }
        }
        prop_assert_eq!(found, expect);
    }
}

/// A brick crushed to 40 % strain at 10 m/s: fragments pushed into each other make new contacts.
fn crushed(on: bool, threads: usize) -> (mca_core::RunReport, Recorder) {
    let sample = fcc(8.0, 10.0, 0.2, 9);
    let scene = CompressionScene {
        velocity_m_s: 10.0,
        max_strain: 0.4,
        max_steps: 1500,
        ramp_time_s: Some(5e-9),
        row_every_steps: 10,
        ..CompressionScene::default()
    };
    let mut rec = Recorder::default();
    let mut engine = with_new_contacts(on, threads);
    engine.model.surface_rule = InteractionModel::default().surface_rule;
    let r = run_compression(&sample, &Material::zro2(1.0e9), &engine, &scene, &mut rec).unwrap();
    (r, rec)
}

/// With the search on, 1 and 2 threads still give the same bits (the search sorts what it
/// finds, the pair list grows in that order).
#[test]
fn new_contacts_keep_one_and_two_threads_bit_identical() {
    let (a, ra) = crushed(true, 1);
    let (b, rb) = crushed(true, 2);
    let (_, added) = a.summary.new_contacts.unwrap();
    assert!(added > 0, "the test should exercise new contacts");
    assert_eq!(a.summary.new_contacts, b.summary.new_contacts);
    assert_eq!(ra.rows.len(), rb.rows.len());
    for (x, y) in ra.rows.iter().zip(&rb.rows) {
        assert_eq!(
            x.stress_pa.to_bits(),
            y.stress_pa.to_bits(),
            "step {}",
            x.step
        );
        assert_eq!(x.kinetic_energy_j.to_bits(), y.kinetic_energy_j.to_bits());
        assert_eq!(x.broken_pairs, y.broken_pairs);
    }
}

/// A snapshot taken after the search has grown the pair list continues exactly as the run it
/// was taken from, in a simulation built from the sample alone.
#[test]
fn a_snapshot_with_new_contacts_continues_bit_identically() {
    let s = custom(
        vec![[0.0; 3], [1.5 * D, 0.0, 0.0], [0.0, 1.0 * D, 0.0]],
        &[(0, 2)],
    );
    let engine = with_new_contacts(true, 1);
    let start = |sim: &mut Simulation| {
        sim.state_mut().automata.velocity[0] = [SPEED, 0.0, 0.0];
        sim.state_mut().automata.velocity[1] = [-SPEED, 0.0, 0.0];
    };
    let mut a = Simulation::new(&s, &zro2_elastic(), &engine).unwrap();
    start(&mut a);
    for _ in 0..10_000 {
        if a.contact_searches().unwrap().1 > 0 {
            break;
        }
        a.step().unwrap();
    }
    assert!(
        a.contact_searches().unwrap().1 > 0,
        "the automata come close"
    );
    let snap = a.snapshot();
    let mut b = Simulation::new(&s, &zro2_elastic(), &engine).unwrap();
    b.restore(snap).unwrap();
    for _ in 0..200 {
        a.step().unwrap();
        b.step().unwrap();
    }
    assert_eq!(a.state(), b.state());
    assert_eq!(a.contact_searches(), b.contact_searches());
    // and a simulation without the search refuses it
    let mut c = Simulation::new(&s, &zro2_elastic(), &with_new_contacts(false, 1)).unwrap();
    assert!(c.restore(a.snapshot()).is_err());
}

/// The memory a simulation reports counts the search's reference positions (one per automaton)
/// on top of the state and workspace: on an fcc brick no pair is added at the start (no two
/// automata start within the cutoff), so the difference is exactly that array.
#[test]
fn memory_counts_the_search_reference() {
    let s = fcc(4.0, 4.0, 0.0, 1);
    let off = Simulation::new(&s, &zro2_elastic(), &with_new_contacts(false, 1)).unwrap();
    let on = Simulation::new(&s, &zro2_elastic(), &with_new_contacts(true, 1)).unwrap();
    assert_eq!(on.state().n_pairs(), off.state().n_pairs());
    assert!(
        on.memory_bytes() >= off.memory_bytes() + 24 * s.len(),
        "with the search {} B, without {} B, {} automata",
        on.memory_bytes(),
        off.memory_bytes(),
        s.len()
    );
}
