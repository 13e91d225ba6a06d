//! Output writers: the loading diagram (CSV, streamed so a stop loses nothing finished),
//! summaries (JSON, written atomically), VTK XML snapshots for ParaView, and the output
//! directory that holds them (one writer at a time).

pub mod atomic;
pub mod checkpoint;
pub mod diagram;
pub mod dump;
pub mod run_dir;
pub mod snapshot;
pub mod vtk;
