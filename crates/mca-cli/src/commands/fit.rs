//! `mca fit ...` (filled in by the mca-fit work).

use clap::Args;

#[derive(Args)]
pub struct FitArgs {
    /// Data file (CSV with a header row).
    pub data: std::path::PathBuf,
}

pub fn execute(_args: FitArgs) -> anyhow::Result<()> {
    anyhow::bail!("not built yet")
}
