//! How a run reports: loading-diagram rows, progress with a cancel hook, and read access to the
//! state for snapshots (the CLI writes VTK from it). mca-core does no IO; an observer does.
//!
//! Owns: the row and progress records and the [`Observer`] trait. Knows nothing about files.

use crate::compression::RunCheckpoint;
use crate::state::State;

/// One row of the loading diagram.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct DiagramRow {
    pub step: u64,
    pub time_s: f64,
    /// Nominal compressive strain: top displacement / loaded length (positive in compression).
    pub strain: f64,
    /// Nominal compressive stress: reaction on the top layer / nominal area (positive in compression), Pa.
    pub stress_pa: f64,
    /// Mean lateral strain of the middle third of the sample (positive = expansion).
    pub lateral_strain: f64,
    pub kinetic_energy_j: f64,
    /// Work done against the internal forces (= stored elastic energy while nothing broke), J.
    pub elastic_energy_j: f64,
    pub broken_pairs: usize,
}

/// Progress of a run, reported every `progress_every_steps`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Progress {
    pub step: u64,
    pub time_s: f64,
    pub strain: f64,
    pub max_strain: f64,
    pub stress_pa: f64,
    pub peak_stress_pa: f64,
    pub broken_pairs: usize,
    pub wall_s: f64,
}

/// What the observer wants after a progress report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Control {
    #[default]
    Continue,
    /// Stop now and keep what was computed (the report is marked incomplete).
    Stop,
}

/// Receives a run's output. Every method has a do-nothing default.
pub trait Observer {
    /// A new loading-diagram row.
    fn row(&mut self, _row: &DiagramRow) {}
    /// Progress, with read access to the state (for a snapshot). Return [`Control::Stop`] to
    /// cancel (e.g. on Ctrl-C).
    fn progress(&mut self, _progress: &Progress, _state: &State) -> Control {
        Control::Continue
    }
    /// After every step, with the step count and the state: keep it cheap (an atomic load, a
    /// clock read). For what must not wait for the next progress report: a cancel request
    /// ([`Control::Stop`]), snapshots at exact step counts, wall-clock log lines. It sees the
    /// state only: nothing it does changes the run, which stays reproducible.
    fn after_step(&mut self, _step: u64, _state: &State) -> Control {
        Control::Continue
    }
    /// Whether to be given a checkpoint of the run after `step` ([`Observer::checkpoint`]). Asked
    /// after every step that did not stop the run: keep it cheap (a modulo, a clock read).
    /// Default: never.
    fn checkpoint_due(&mut self, _step: u64) -> bool {
        false
    }
    /// A checkpoint of the run after a completed step, when [`Observer::checkpoint_due`] said so:
    /// what [`CompressionRun::resume`](crate::compression::CompressionRun::resume) needs to
    /// continue it to the same result. Storing it is the observer's business; return
    /// [`Control::Stop`] to stop the run (e.g. when it cannot be stored).
    fn checkpoint(&mut self, _checkpoint: &RunCheckpoint) -> Control {
        Control::Continue
    }
    /// The final state, once, after the run stopped for any reason.
    fn finished(&mut self, _state: &State) {}
}

/// An observer that ignores everything.
#[derive(Debug, Default, Clone, Copy)]
pub struct NoObserver;
impl Observer for NoObserver {}

/// An observer that keeps every row (tests, small runs).
#[derive(Debug, Default, Clone)]
pub struct Recorder {
    pub rows: Vec<DiagramRow>,
}
impl Observer for Recorder {
    fn row(&mut self, row: &DiagramRow) {
        self.rows.push(*row);
    }
}
