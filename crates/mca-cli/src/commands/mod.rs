//! One module per subcommand. Each exposes a clap `Args`/`Subcommand` type and an
//! `execute` function returning `anyhow::Result<()>`.

pub mod fit;
pub mod percolation;
pub mod run;
pub mod sample;
pub mod sweep;
