//! `mca percolation ...` (filled in by the percolation work).

use clap::Subcommand;

#[derive(Subcommand)]
pub enum PercolationCommand {
    /// Estimate a site-percolation threshold (Newman–Ziff).
    Threshold,
}

pub fn execute(cmd: PercolationCommand) -> anyhow::Result<()> {
    match cmd {
        PercolationCommand::Threshold => anyhow::bail!("not built yet"),
    }
}
