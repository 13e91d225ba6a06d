//! # mca: the command-line front end
//!
//! The only crate that knows about files, TOML scenes, JSON/CSV output, progress bars and
//! exit codes. Subcommands live one per module under `commands/`.
//!
//! Exit codes: 0 success, 2 bad input (usage, scene or data errors; nothing written),
//! 1 a run that failed after it started (what was computed is kept and marked incomplete).

use clap::{CommandFactory, Parser, Subcommand};
use mca_cli::{commands, error};

/// `mca --version`: the version, the commit and the source fingerprint (build.rs) that the sweep
/// cache and checkpoints compare.
const LONG_VERSION: &str = concat!(
    env!("CARGO_PKG_VERSION"),
    " (git ",
    env!("MCA_GIT_REVISION"),
    ", sources ",
    env!("MCA_SOURCE_FINGERPRINT"),
    ")"
);

/// Movable cellular automaton simulations of porous brittle ceramics.
#[derive(Parser)]
#[command(name = "mca", version = LONG_VERSION, about, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Percolation analysis: site-percolation thresholds of built-in lattices.
    #[command(subcommand)]
    Percolation(commands::percolation::PercolationCommand),
    /// Run a uniaxial compression of a scene (the embedded default without a file).
    Run(commands::run::RunArgs),
    /// The effective modulus and Poisson ratio of a scene from a quasi-static solve (no time
    /// integration, no strength): `mca run` with `run.solver = "static"`.
    Modulus(commands::run::ModulusArgs),
    /// Many runs of a scene over a grid of scene keys: resumable, shardable (`--shard I/N`, Slurm
    /// arrays), aggregated into one CSV and JSON.
    Sweep(commands::sweep::SweepArgs),
    /// Build the sample of a scene and report porosity, counts and pore clusters.
    Sample(commands::sample::SampleArgs),
    /// Fit a porosity law or a user formula to tabulated data (Levenberg–Marquardt).
    Fit(commands::fit::FitArgs),
    /// Print a shell completion script: `mca completions bash > /etc/bash_completion.d/mca`.
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
    /// Print the man page (roff): `mca man > mca.1 && man ./mca.1`.
    Man,
}

fn main() {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // clap prints help/version with exit 0 and usage errors with exit 2
            e.exit();
        }
    };
    let result = match cli.command {
        Command::Percolation(cmd) => commands::percolation::execute(cmd),
        Command::Run(args) => commands::run::execute(args),
        Command::Modulus(args) => commands::run::execute_modulus(args),
        Command::Sample(args) => commands::sample::execute(args),
        Command::Sweep(args) => commands::sweep::execute(args),
        Command::Fit(args) => commands::fit::execute(args),
        Command::Completions { shell } => {
            let mut out = Vec::new();
            clap_complete::generate(shell, &mut Cli::command(), "mca", &mut out);
            mca_cli::outln!("{}", String::from_utf8_lossy(&out).trim_end());
            Ok(())
        }
        Command::Man => {
            let mut out = Vec::new();
            clap_mangen::Man::new(Cli::command())
                .render(&mut out)
                .map_err(anyhow::Error::new)
                .map(|()| mca_cli::outln!("{}", String::from_utf8_lossy(&out).trim_end()))
        }
    };
    if let Err(err) = result {
        eprintln!("error: {err:#}");
        std::process::exit(error::exit_code(&err));
    }
}
