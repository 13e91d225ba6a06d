//! The simulation state as a VTK snapshot: which per-automaton and per-pair fields a frame
//! carries (displacement, velocity, mean and Mises stress, broken-pair counts, pair states).
//! The XML itself is `vtk.rs`'s business; the equivalent stress is `mca_core::fracture`'s.

use std::path::Path;

use mca_core::State;
use mca_core::fracture::{FractureCriterion, Mises};

use super::vtk::{VtkSnapshot, write_vtu};

/// Writes the state as one `.vtu`: automata as points with displacement (from `reference`),
/// velocity, mean and Mises stress, their broken-pair count, radius and id (the automaton's
/// index in the sample, stable across the frames of a run); pairs as lines with their state.
pub fn write_state_vtu(path: &Path, state: &State, reference: &[[f64; 3]]) -> std::io::Result<()> {
    let n = state.n_automata();
    let pos = &state.automata.position;
    let displacement: Vec<[f64; 3]> = (0..n)
        .map(|a| [0, 1, 2].map(|k| pos[a][k] - reference[a][k]))
        .collect();
    let mises: Vec<f64> = state
        .automata
        .stress
        .iter()
        .map(|s| Mises.equivalent_stress(s))
        .collect();
    let mut broken = vec![0.0; n];
    let line_state: Vec<i32> = state
        .pairs
        .state
        .iter()
        .enumerate()
        .map(|(p, s)| {
            if *s == mca_core::PairState::Bonded {
                1
            } else {
                broken[state.pairs.first[p] as usize] += 1.0;
                broken[state.pairs.second[p] as usize] += 1.0;
                0
            }
        })
        .collect();
    let ids: Vec<i64> = (0..n as i64).collect();
    let radius = vec![state.radius; n];
    let snap = VtkSnapshot {
        points: pos,
        point_scalars: vec![
            ("mean_stress_pa", &state.automata.mean_stress),
            ("mises_stress_pa", &mises),
            ("broken_pairs", &broken),
            ("radius_m", &radius),
        ],
        point_ints: vec![("automaton_id", &ids)],
        point_vectors: vec![
            ("displacement_m", &displacement),
            ("velocity_m_s", &state.automata.velocity),
        ],
        line_first: &state.pairs.first,
        line_second: &state.pairs.second,
        line_state: &line_state,
    };
    write_vtu(path, &snap)
}
