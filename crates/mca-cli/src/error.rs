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

/// An engine error as the CLI reports it: an input error (exit 2) when mca-core says it was
/// found before the run started ([`mca_core::ErrorKind::Input`]), a failure (exit 1) otherwise.
pub fn core_error(err: mca_core::CoreError) -> anyhow::Error {
    match err.kind() {
        mca_core::ErrorKind::Input => input_error(err.to_string()),
        mca_core::ErrorKind::Run => anyhow::Error::new(err),
    }
}

/// 2 when any error in the chain is an [`InputError`], else 1.
pub fn exit_code(err: &anyhow::Error) -> i32 {
    if err.chain().any(|e| e.is::<InputError>()) {
        2
    } else {
        1
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mca_core::CoreError;

    /// The exit code follows the engine's error kind, not its message.
    #[test]
    fn exit_code_follows_the_engine_error_kind() {
        let input = CoreError::OutOfRange {
            key: "loading.max_strain",
            value: 0.7,
            requirement: "must be in (0, 0.5)",
        };
        let run = CoreError::NonFinite {
            step: 12,
            automaton: 3,
        };
        assert_eq!(exit_code(&core_error(input)), 2);
        assert_eq!(exit_code(&core_error(run)), 1);
        let pool = CoreError::ThreadPool {
            threads: 4,
            reason: "out of threads".into(),
        };
        assert_eq!(exit_code(&core_error(pool)), 1);
    }
}
