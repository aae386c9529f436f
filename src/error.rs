//! The library's error type. Bad input is always a message naming the file, the line and
//! what was expected — never a panic.

use std::path::{Path, PathBuf};

/// Every fallible operation of the library returns this.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Malformed or unsupported input at a known place in a file.
    #[error("{}:{line}: {msg}", file.display())]
    Parse {
        file: PathBuf,
        line: usize,
        msg: String,
    },
    /// An I/O failure on a named path.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A file that could be read but whose contents are wrong, where no line applies
    /// (binary formats); `what` says what was expected.
    #[error("{}: {what}", path.display())]
    Format { path: PathBuf, what: String },
    /// Invalid job parameters (spp, resolution, sampler limits, …).
    #[error("{0}")]
    Invalid(String),
    /// The job's stop flag ([`crate::sched::RenderJob::cancel`]) was set and work units
    /// were skipped: the film holds an incomplete pass.
    #[error("render cancelled: {skipped} of {units} work units skipped")]
    Cancelled { skipped: usize, units: usize },
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    pub fn parse(file: impl AsRef<Path>, line: usize, msg: impl Into<String>) -> Self {
        Error::Parse {
            file: file.as_ref().to_path_buf(),
            line,
            msg: msg.into(),
        }
    }
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.as_ref().to_path_buf(),
            source,
        }
    }
    pub fn format(path: impl AsRef<Path>, what: impl Into<String>) -> Self {
        Error::Format {
            path: path.as_ref().to_path_buf(),
            what: what.into(),
        }
    }
}
