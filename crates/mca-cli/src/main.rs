//! # mca: the command-line front end
//!
//! The only crate that knows about files, TOML scenes, JSON/CSV output, progress bars and
//! exit codes. Subcommands live one per module under `commands/`.
//!
//! Exit codes: 0 success, 2 bad input (usage, scene or data errors; nothing written),
//! 1 a run that failed after it started (what was computed is kept and marked incomplete).

fn main() {
    std::process::exit(0);
}
