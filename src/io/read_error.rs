//! Why a recording could not be read: shared by the text reader and the bag readers (each
//! imports it from here, and the text reader's format dispatch calls the bags').

/// A recording that could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    // Not a `source` field: the message carries the cause once, and `{:#}` would repeat it.
    #[error("{path}: cannot read the file: {cause}")]
    Io { path: String, cause: std::io::Error },
    #[error("{path}:{line}:{column}: {message}")]
    At { path: String, line: usize, column: usize, message: String },
    #[error("{path}: {message}")]
    File { path: String, message: String },
    /// The file is fine, but cannot be read block by block (the streamed path): read it whole.
    #[error("{path}: {message}")]
    NotStreamed { path: String, message: String },
    /// The file reads, but physics contradicts the reading (the accelerometer does not read
    /// gravity at rest, the roles look swapped): refused, with the reading it was refused
    /// for, so that a user can give the columns other roles.
    #[error("{path}: {message}")]
    Refused { path: String, message: String, reading: Box<crate::calib::reading::Reading> },
}

impl ReadError {
    /// The reading a refusal was made on, to show and change.
    pub fn reading(&self) -> Option<&crate::calib::reading::Reading> {
        match self {
            ReadError::Refused { reading, .. } => Some(reading),
            _ => None,
        }
    }
}
