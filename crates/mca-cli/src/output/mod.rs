//! Output writers: the loading diagram (CSV, streamed so a stop loses nothing finished),
//! summaries (JSON, written atomically), and VTK XML snapshots for ParaView.

pub mod atomic;
pub mod diagram;
pub mod snapshot;
pub mod vtk;
