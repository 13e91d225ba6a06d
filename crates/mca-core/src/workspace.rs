//! The scratch of a time step: the intermediate arrays the stages hand each other within one
//! step (the stage table of [`step`](crate::step)), allocated once by the simulation and owned
//! by it, apart from the [`State`](crate::state::State) that observers read.
//!
//! To keep the memory per automaton down, a buffer carries two or three quantities in turn; the
//! stages that write and read each one are listed on the field, and the stage kernels take the
//! buffers as slices named by what they hold in that stage. No value is read outside the step
//! that wrote it: each quantity is written for every automaton or pair before any stage reads
//! it, so the contents between steps mean nothing (which is why they are not in the state).
//!
//! Owns: the layout of the stage scratch and which stage uses which slot. Knows nothing about
//! the laws.

/// Slot of [`StepWorkspace::pair_triple`] that carries r^(n+1) from stage B to stage F.
pub(crate) const NEXT_DISTANCE: usize = 2;
/// Slots of [`StepWorkspace::pair_triple`] that carry the trial mean-stress contributions of
/// `first` and of `second` from stage D to stage E.
pub(crate) const TRIAL_FIRST: usize = 0;
pub(crate) const TRIAL_SECOND: usize = 1;

/// The stage scratch of one step, sized to one state.
#[derive(Debug, Clone)]
pub(crate) struct StepWorkspace {
    /// One stress per automaton (Pa), two quantities in turn:
    /// - stages C–F: the mean-stress increment Δσm_i of the step (written by the predictor, C and
    ///   E, or by the lagged difference; read by D and F);
    /// - stage H: the equivalent stress σ_eq(σ_i) under the fracture criterion, the upper bound
    ///   of the pair values (written and read by H only).
    pub automaton_stress: Vec<f64>,
    /// One length per pair (m), two quantities in turn:
    /// - stages B–F: the normal distance increment Δr of the step (min(r, r_c) for broken pairs);
    /// - stages F–H: the contact arm q_ij of `first`, q_ji = r − q_ij (written by F once it has
    ///   read Δr, read by G and by the fracture stage's pair average).
    pub pair_length: Vec<f64>,
    /// Three values per pair, three quantities in turn:
    /// - stages B–F: slot [`NEXT_DISTANCE`], the distance r^(n+1) (so the pair stage takes no
    ///   second square root);
    /// - stages D–E: slots [`TRIAL_FIRST`] and [`TRIAL_SECOND`], the trial mean-stress
    ///   contributions q_ij S σ and q_ji S σ (the r^(n+1) slot is left alone);
    /// - stages F–G: the pair force F_p on `first` (written by F once it has read r^(n+1)).
    pub pair_triple: Vec<[f64; 3]>,
}

impl StepWorkspace {
    pub fn new(n_automata: usize, n_pairs: usize) -> StepWorkspace {
        StepWorkspace {
            automaton_stress: vec![0.0; n_automata],
            pair_length: vec![0.0; n_pairs],
            pair_triple: vec![[0.0; 3]; n_pairs],
        }
    }

    /// Memory held by the workspace, in bytes (capacities of every array).
    pub fn memory_bytes(&self) -> usize {
        self.automaton_stress.capacity() * 8
            + self.pair_length.capacity() * 8
            + self.pair_triple.capacity() * 24
            + std::mem::size_of_val(self)
    }
}
