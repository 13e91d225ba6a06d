//! Command output on stdout, robust to a reader that goes away.
//!
//! `println!` panics when stdout is a closed pipe (exit 101 and a panic message for
//! `mca sample | head -1`). [`write_line`] (through the `outln!` macro) ends the process
//! quietly with exit 0 instead: the reader asked for no more. Files the command writes are
//! complete before anything is printed, so nothing is lost.

use std::io::Write;

/// Writes one line to stdout; see the module doc for what a closed pipe does.
pub fn write_line(args: std::fmt::Arguments<'_>) {
    let mut out = std::io::stdout().lock();
    let written = out
        .write_fmt(args)
        .and_then(|()| out.write_all(b"\n"))
        .and_then(|()| out.flush());
    if let Err(e) = written {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("error: writing to stdout: {e}");
        std::process::exit(1);
    }
}
