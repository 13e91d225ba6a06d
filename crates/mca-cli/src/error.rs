//! Error kinds of the command line and their exit codes.
//!
//! Commands return `anyhow::Result`. Bad input (a scene key out of range, a missing
//! column, malformed TOML) is raised as [`InputError`] and exits with code 2 before
//! anything is written; any other failure exits with code 1.

use std::fmt;

/// Bad user input: the message names the field and the allowed range. Exit code 2.
#[derive(Debug)]
pub struct InputError(pub String);

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for InputError {}

/// Shorthand: `return Err(input_error(format!(...)))`.
pub fn input_error(message: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(InputError(message.into()))
}

/// 2 when any error in the chain is an [`InputError`], else 1.
pub fn exit_code(err: &anyhow::Error) -> i32 {
    if err.chain().any(|e| e.is::<InputError>()) {
        2
    } else {
        1
    }
}
