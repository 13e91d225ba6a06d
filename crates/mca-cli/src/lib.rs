//! # mca-cli (library part)
//!
//! The modules behind the `mca` binary, public so that `xtask` can drive runs and sweeps
//! without shelling out: scenes (TOML + `--set`), the subcommands, output writers.
//!
//! Owns: files, formats (TOML, JSON, CSV, VTK), the terminal (progress, Ctrl-C), exit codes.
//! The physics and the sample geometry belong to `mca-core` and `mca-lattice`.
#![recursion_limit = "256"]

pub mod commands;
pub mod error;
pub mod job;
pub mod output;
pub mod scene;
pub mod sweep;
