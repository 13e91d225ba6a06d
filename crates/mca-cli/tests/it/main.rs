//! mca-cli's integration tests (one binary): each command run as a user runs it, its exit
//! codes, its output files, and the numerical extremes at the command line.

mod common;
mod extremes;
mod fit_cli;
mod modulus_cli;
mod restart;
mod robustness;
mod run_cli;
mod sample_cli;
mod sweep_cli;
