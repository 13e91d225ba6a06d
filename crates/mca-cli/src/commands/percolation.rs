//! `mca percolation ...`: site-percolation thresholds of the built-in lattices.
//!
//! Owns: the `threshold` subcommand's flags, their validation (bad input is an
//! [`input_error`], exit code 2), the per-lattice default size and trial count, timing,
//! and the text / JSON report.
//!
//! Must not know about: how clusters are found or how the estimate is computed; that is
//! all `mca_percolation::estimate_threshold`.

use std::time::Instant;

use clap::{Args, Subcommand, ValueEnum};
use mca_percolation::{
    Criterion, LatticeKind, Method, Par, ThresholdConfig, ThresholdError, estimate_threshold,
};

use crate::error::input_error;

#[derive(Subcommand)]
pub enum PercolationCommand {
    /// Estimate a site-percolation threshold (Newman–Ziff, wrapping on a torus).
    Threshold(ThresholdArgs),
}

/// Flags of `mca percolation threshold`.
#[derive(Args)]
pub struct ThresholdArgs {
    /// Lattice.
    #[arg(long, value_enum)]
    lattice: LatticeArg,
    /// Linear size L in cells (periodic). Default per lattice: square/triangular 64,
    /// sc 32, bcc 24, fcc 16.
    #[arg(long)]
    size: Option<u32>,
    /// Independent Newman–Ziff trials at each of the sizes L and L/2. Default per
    /// lattice: square/triangular 20000, sc/bcc 5000, fcc 10000.
    #[arg(long)]
    trials: Option<u32>,
    /// Seed of the random streams (the result depends on it, not on --threads).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Worker threads (default: one per CPU).
    #[arg(long)]
    threads: Option<usize>,
}

#[derive(Clone, Copy, ValueEnum)]
enum LatticeArg {
    Square,
    Triangular,
    Sc,
    Bcc,
    Fcc,
}

impl LatticeArg {
    fn kind(self) -> LatticeKind {
        match self {
            LatticeArg::Square => LatticeKind::Square,
            LatticeArg::Triangular => LatticeKind::Triangular,
            LatticeArg::Sc => LatticeKind::SimpleCubic,
            LatticeArg::Bcc => LatticeKind::Bcc,
            LatticeArg::Fcc => LatticeKind::Fcc,
        }
    }
}

/// Default `(size, trials)`: measured to land within 0.003 of the published value with
/// a wide margin (jackknife error about 5e-4 in 2D and 2e-4 in 3D) in a few seconds on
/// two cores; see the crate docs of mca-percolation for the figures.
fn defaults(kind: LatticeKind) -> (u32, u32) {
    match kind {
        LatticeKind::Square | LatticeKind::Triangular => (64, 20_000),
        LatticeKind::SimpleCubic => (32, 5_000),
        LatticeKind::Bcc => (24, 5_000),
        LatticeKind::Fcc => (16, 10_000),
    }
}

/// Sizes whose neighbour table stays within 2^26 entries (256 MiB).
fn max_size(kind: LatticeKind) -> u32 {
    let budget = (1u64 << 26) / (kind.coordination() * kind.basis_len()) as u64;
    let root = (budget as f64).powf(1.0 / kind.dim() as f64).floor() as u32;
    // floating roots can be one off; settle on the exact largest L
    (root.saturating_sub(1)..=root + 1)
        .rev()
        .find(|&l| u64::from(l).pow(kind.dim() as u32) <= budget)
        .unwrap_or(root)
}

const MIN_SIZE: u32 = 4;
const MAX_THREADS: usize = 1024;

pub fn execute(cmd: PercolationCommand) -> anyhow::Result<()> {
    match cmd {
        PercolationCommand::Threshold(args) => threshold(args),
    }
}

fn threshold(args: ThresholdArgs) -> anyhow::Result<()> {
    let kind = args.lattice.kind();
    let (default_size, default_trials) = defaults(kind);
    let size = args.size.unwrap_or(default_size);
    let trials = args.trials.unwrap_or(default_trials);
    let max = max_size(kind);
    if !(MIN_SIZE..=max).contains(&size) {
        // L >= 4 because the estimator also runs size L/2 >= 2
        return Err(input_error(format!(
            "--size {size} is out of range for {kind}: allowed {MIN_SIZE}..={max}"
        )));
    }
    if trials < 2 {
        return Err(input_error(format!(
            "--trials {trials} is out of range: allowed 2..={}",
            u32::MAX
        )));
    }
    let par = match args.threads {
        None => Par::Rayon,
        Some(t) if (1..=MAX_THREADS).contains(&t) => Par::Threads(t),
        Some(t) => {
            return Err(input_error(format!(
                "--threads {t} is out of range: allowed 1..={MAX_THREADS}"
            )));
        }
    };

    let mut config = ThresholdConfig::new(kind, size, trials, args.seed);
    config.par = par;
    let start = Instant::now();
    let est = match estimate_threshold(&config) {
        Ok(est) => est,
        // too few trials for the two curves to cross is a consequence of the input
        Err(e @ ThresholdError::NoCrossing { .. }) => {
            return Err(input_error(format!("--trials {trials}: {e}")));
        }
        Err(e) => return Err(e.into()),
    };
    let wall_s = start.elapsed().as_secs_f64();
    let published = kind.published_pc();
    let small = match config.method {
        Method::Crossing { small } => small,
        _ => size,
    };
    let criterion = match config.criterion {
        Criterion::Any => "any",
        Criterion::X => "x",
        Criterion::All => "all",
    };

    if args.json {
        let out = serde_json::json!({
            "lattice": kind.name(),
            "size": size,
            "trials": trials,
            "seed": args.seed,
            "pc": est.pc,
            "pc_stderr": est.pc_stderr,
            "published_pc": published,
            "deviation": est.pc - published,
            "wall_s": wall_s,
            "threads": est.threads,
            "n_sites": est.n_sites,
            "method": "crossing",
            "comparison_size": small,
            "criterion": criterion,
            "wrap_probability_at_pc": est.wrap_at_pc,
            "mean_first_wrap": est.mean_first_wrap,
            "mean_first_wrap_deviation": est.mean_first_wrap - published,
        });
        crate::outln!("{out}");
    } else {
        let dev = est.pc - published;
        crate::outln!(
            "{kind} lattice, L = {size} ({} sites), {trials} trials per size, seed {}",
            est.n_sites,
            args.seed
        );
        crate::outln!("p_c = {:.6} ± {:.6}", est.pc, est.pc_stderr);
        if est.pc_stderr > 0.0 {
            crate::outln!(
                "published {published}, deviation {dev:+.6} ({:+.1} standard errors)",
                dev / est.pc_stderr
            );
        } else {
            crate::outln!("published {published}, deviation {dev:+.6}");
        }
        crate::outln!(
            "estimator: crossing of R_{size}(p) and R_{small}(p), {criterion}-direction wrapping; \
             {wall_s:.2} s on {} threads",
            est.threads
        );
    }
    Ok(())
}
