//! The scratch of a time step: the intermediate arrays the stages hand each other within one
//! step (the stage table of [`step`](crate::step)), allocated once by the simulation and owned
//! by it, apart from the [`State`](crate::state::State) that observers read.
//!
//! To keep the memory per automaton down, a buffer carries two quantities in turn, and a value
//! that a later stage can recompute from the state as cheaply as it could read it back (the
//! pair force, from σ_p, τ_p, S_p and n; the direction n, from the positions and r, `State::pair_direction`) is not kept
//! at all; the stages that write and read
//! each buffer are listed on the field, and the stage kernels take the buffers as slices named
//! by what they hold in that stage. No value is read outside the step
//! that wrote it: each quantity is written for every automaton or pair before any stage reads
//! it, so the contents between steps mean nothing (which is why they are not in the state).
//!
//! Owns: the layout of the stage scratch and which stage uses which slot. Knows nothing about
//! the laws.

/// The stage scratch of one step, sized to one state.
#[derive(Debug, Clone)]
pub(crate) struct StepWorkspace {
    /// Two stresses per automaton (Pa), the mean-stress increments Δσm_i of the predictor in
    /// turn: the pass that is read (by every pair of the automaton, so it cannot be overwritten
    /// while it is read) and the pass that is written (stage E writes one while it reads the
    /// other, then they swap). Stage F reads the last pass written. Stage H reuses one of them
    /// for the equivalent stress σ_eq(σ_i) under the fracture criterion, the upper bound of the
    /// pair values.
    pub automaton_stress: [Vec<f64>; 2],
    /// One length per pair (m), two quantities in turn:
    /// - stages B–F: the normal distance increment Δr of the step (min(r, r_c) for broken pairs);
    /// - stages F–H: the contact arm q_ij of `first`, q_ji = r − q_ij (written by F once it has
    ///   read Δr, read by G and by the fracture stage's pair average).
    pub pair_length: Vec<f64>,
    /// The distance r^(n+1) per pair (m), from stage B to stage F (so the pair stage takes no
    /// second square root).
    pub next_distance: Vec<f64>,
}

impl StepWorkspace {
    pub fn new(n_automata: usize, n_pairs: usize) -> StepWorkspace {
        StepWorkspace {
            automaton_stress: [vec![0.0; n_automata], vec![0.0; n_automata]],
            pair_length: vec![0.0; n_pairs],
            next_distance: vec![0.0; n_pairs],
        }
    }

    /// Memory held by the workspace, in bytes (capacities of every array).
    pub fn memory_bytes(&self) -> usize {
        self.automaton_stress
            .iter()
            .map(|v| v.capacity() * 8)
            .sum::<usize>()
            + self.pair_length.capacity() * 8
            + self.next_distance.capacity() * 8
            + std::mem::size_of_val(self)
    }
}
