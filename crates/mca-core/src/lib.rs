//! # mca-core
//!
//! The movable cellular automaton (MCA) physics of `docs/mca-model.md`: state as struct of
//! arrays, the fixed stage sequence of a time step, interaction laws, fracture criteria,
//! boundary conditions, and the observer through which a run reports.
//!
//! Must not know about: files, TOML/JSON/CSV, the command line, progress bars.
