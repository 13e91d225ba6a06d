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
pub mod stdout;
pub mod sweep;

/// `println!` for command output: a closed stdout (`mca sample | head -1`) ends the command
/// quietly with exit 0 instead of a panic, as Unix tools do; any other write error is reported
/// and exits 1. Every command's stdout goes through it.
#[macro_export]
macro_rules! outln {
    () => {
        $crate::stdout::write_line(format_args!(""))
    };
    ($($arg:tt)*) => {
        $crate::stdout::write_line(format_args!($($arg)*))
    };
}
