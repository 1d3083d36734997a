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
            value: bounded_numbers(&value.to_string()),
            allowed: bounded_numbers(&allowed.into()),
        }
    }

    /// Shorthand for a bad-file error.
    pub fn bad_file(path: impl fmt::Display, reason: impl Into<String>) -> Self {
        Error::BadFile {
            path: path.to_string(),
            reason: bounded_numbers(&reason.into()),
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

/// `text` with every long plain number in exponent form: `{}` prints an f64 in full
/// (`1e300` as 301 digits, `1e-300` as 302), which no message should carry. A number of up to
/// 16 characters, or an integer of up to 20 digits, is kept as written; a longer one becomes the shortest exponent form that
/// reads back to the same f64 (`1e300`).
pub fn bounded_numbers(text: &str) -> String {
    const LONGEST: usize = 16;
    let mut out = String::with_capacity(text.len().min(256));
    let mut number = String::new();
    let flush = |number: &mut String, out: &mut String| {
        match number.parse::<f64>() {
            // Integers of up to 20 digits (every u64: seeds, counts) stay exact.
            Ok(x) if number.len() > LONGEST && (number.contains('.') || number.len() > 20) => {
                out.push_str(&format!("{x:e}"))
            }
            _ => out.push_str(number),
        }
        number.clear();
    };
    for c in text.chars() {
        if c.is_ascii_digit() || c == '.' {
            number.push(c);
        } else {
            flush(&mut number, &mut out);
            out.push(c);
        }
    }
    flush(&mut number, &mut out);
    out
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_carry_no_long_numbers() {
        let e = Error::input("x", 1e300, format!("must be <= {}", 1e-300));
        let text = e.to_string();
        assert_eq!(text, "invalid input: x = 1e300: must be <= 1e-300");
        assert_eq!(
            bounded_numbers("seed 12345 at 0.0042 m"),
            "seed 12345 at 0.0042 m"
        );
        let max = u64::MAX.to_string();
        assert_eq!(bounded_numbers(&max), max);
        assert_eq!(
            bounded_numbers(&format!("{}", 0.1 + 0.2)),
            "0.30000000000000004"
                .parse::<f64>()
                .map(|x| format!("{x:e}"))
                .unwrap()
        );
    }
}
