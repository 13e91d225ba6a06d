//! # xtask: project automation (`cargo xtask <command>`)
//!
//! Paper reproductions, benchmarks and chores, as a plain binary crate behind the cargo
//! alias in `.cargo/config.toml`. It holds no physics: it calls the libraries or the `mca`
//! binary.

fn main() -> anyhow::Result<()> {
    let task = std::env::args().nth(1);
    match task.as_deref() {
        None | Some("help") | Some("--help") => {
            println!("cargo xtask <command>\n\ncommands:\n  help    this text");
            Ok(())
        }
        Some(other) => anyhow::bail!("unknown xtask command `{other}` (try `cargo xtask help`)"),
    }
}
