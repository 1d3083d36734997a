//! One error type for the library. `Input` errors are the user's to fix (exit code 2);
//! `Unstable` means a simulation left its stated bounds; the rest are I/O.

use std::fmt;

/// Result alias used across the crate.
pub type Result<T> = std::result::Result<T, Error>;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad user input: a field, its value and what is allowed.
    #[error("invalid input: {field} = {value}: {allowed}")]
    Input {
        field: String,
        value: String,
        allowed: String,
    },
    /// A file that cannot be used (unreadable, foreign, incomplete).
    #[error("bad file {path}: {reason}")]
    BadFile { path: String, reason: String },
    /// The simulation went out of its stated stability bounds.
    #[error("simulation unstable at t = {time_s:.6e} s (step {step}): {cause}")]
    Unstable {
        time_s: f64,
        step: u64,
        cause: String,
    },
    /// Writing a checkpoint or a result file failed (disk full, permissions): the runner stops
    /// cleanly; files already on disk stay valid.
    #[error(
        "storage error writing {path}: {reason} (files already written are intact; free space or fix permissions and run again)"
    )]
    Storage { path: String, reason: String },
    /// An HDF5 library error.
    #[error("HDF5: {0}")]
    Hdf5(#[from] hdf5::Error),
    /// An operating-system I/O error.
    #[error("I/O: {0}")]
    Io(#[from] std::io::Error),
    /// Anything else, with context.
    #[error("{0}")]
    Other(String),
}

impl Error {
    /// Shorthand for an input error.
    pub fn input(
        field: impl Into<String>,
        value: impl fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        Error::Input {
            field: field.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }

    /// Shorthand for a bad-file error.
    pub fn bad_file(path: impl fmt::Display, reason: impl Into<String>) -> Self {
        Error::BadFile {
            path: path.to_string(),
            reason: reason.into(),
        }
    }

    /// Exit code for the CLI: 2 for anything the user can fix by changing input, 1 otherwise.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input { .. } | Error::BadFile { .. } => 2,
            _ => 1,
        }
    }
}

/// Checks that `value` is finite and strictly positive.
pub fn require_positive(field: &str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::input(field, value, "must be a finite number > 0"))
    }
}

/// Checks that `value` is finite and >= 0.
pub fn require_non_negative(field: &str, value: f64) -> Result<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(Error::input(field, value, "must be a finite number >= 0"))
    }
}

/// Checks that `value` lies in the closed range [lo, hi].
pub fn require_in(field: &str, value: f64, lo: f64, hi: f64) -> Result<()> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(Error::input(
            field,
            value,
            format!("must be in [{lo}, {hi}]"),
        ))
    }
}

/// Puts `prefix` (a table name such as `deposit.`) before the field of an input error.
pub fn prefix_field(err: Error, prefix: &str) -> Error {
    match err {
        Error::Input {
            field,
            value,
            allowed,
        } => Error::Input {
            field: format!("{prefix}{field}"),
            value,
            allowed,
        },
        other => other,
    }
}
