//! The library's error type: every variant names the thing that is wrong (parameter, grain, file, row).

use std::path::PathBuf;

/// Errors of the engine, the protocol and the stages.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A parameter outside its allowed range.
    #[error("parameter `{name}` = {value} is invalid: allowed {allowed}")]
    Parameter {
        /// Parameter name as in run.toml.
        name: String,
        /// The offending value.
        value: String,
        /// The allowed range, in words.
        allowed: String,
    },
    /// Initial positions that overlap, sit outside the cell, or are not finite.
    #[error("initial configuration: {0}")]
    InitialState(String),
    /// The integration became unphysical (NaN, or an overlap above the limit).
    #[error("unstable integration at step {step} (t = {time:.6}): {what}")]
    Unstable {
        /// Step index of the engine.
        step: u64,
        /// Simulated time.
        time: f64,
        /// What happened, naming the grain(s).
        what: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A file has content that does not follow the data contract.
    #[error("{path}: {what}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong, naming row or column where it applies.
        what: String,
    },
    /// A point set on which a geometric construction (Voronoi tessellation) is undefined, naming the
    /// grain(s); the calling stage adds file and row.
    #[error("geometry: {0}")]
    Geometry(String),
    /// Another process holds the directory's lock (io::lock); retry when it is done.
    #[error("{path}: in use by {holder}; not touched (retry when it has finished)")]
    Locked {
        /// The locked directory.
        path: PathBuf,
        /// Who holds it: pid, host and since when.
        holder: String,
    },
}

/// Result with the library's error.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
}
