//! The physics crate's error type.
//!
//! Every fallible library function returns [`Result`]. Errors caused by user input
//! (a parameter value, a gait file, an STL) are
//! distinguished from internal failures by [`Error::is_user_error`], so the binary can
//! exit with status 2 and a one-line reason instead of a backtrace.

use std::path::PathBuf;

/// Everything that can go wrong in the physics.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A parameter has a wrong name, type or value. `key` is the full dotted ROS name
    /// (`friction.mu_c`), `message` says what was wrong and what is allowed.
    #[error("parameter `{key}`: {message}")]
    Param { key: String, message: String },

    /// An implant geometry (STL or generated) is unusable.
    #[error("geometry {path}: {message}")]
    Geometry { path: String, message: String },

    /// A gait input is unusable; `row` is 1-based (the header is row 1 of a CSV).
    #[error("gait {path}: row {row}, column `{column}`: {message}")]
    Gait {
        path: String,
        row: usize,
        column: String,
        message: String,
    },

    /// The simulation left its physical domain (NaN state, penetration deeper than the
    /// insert, the minimum step hit continuously). `message` says what the state was.
    #[error("simulation diverged at t = {t:.6} s: {message}")]
    Diverged { t: f64, message: String },

    /// An input file larger than the limit for its kind ([`crate::limits`]); nothing
    /// beyond the limit was read.
    #[error("{path}: larger than {limit} bytes ({limit_human}), the limit for {what}; {hint}")]
    TooLarge {
        path: PathBuf,
        what: String,
        limit: u64,
        limit_human: String,
        hint: String,
    },

    /// A file system error, with the path it concerned.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

impl Error {
    /// Shorthand for a parameter error. Key and message are clipped (to 200 and 1,000
    /// characters) so that a huge value given by mistake is not echoed back whole.
    pub fn param(key: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Param {
            key: clip(key.into(), 200),
            message: clip(message.into(), 1000),
        }
    }

    /// Shorthand for an I/O error on a path.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }

    /// True when the error was caused by the user's input (exit status 2), false for a
    /// failure of the run itself (exit status 1).
    pub fn is_user_error(&self) -> bool {
        matches!(
            self,
            Error::Param { .. }
                | Error::Geometry { .. }
                | Error::Gait { .. }
                | Error::TooLarge { .. }
        )
    }
}

/// `s` cut to at most `max` characters, saying how long it was.
pub fn clip(s: String, max: usize) -> String {
    match s.char_indices().nth(max) {
        None => s,
        Some((at, _)) => format!("{}… ({} bytes in all)", &s[..at], s.len()),
    }
}

/// `Result` with the library's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
