use std::path::PathBuf;

/// Everything that can go wrong reading, validating or writing a volume.
#[derive(Debug, thiserror::Error)]
pub enum VolumeError {
    /// The file could not be opened, read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The file's contents are not a valid volume of the format it claims to be.
    #[error("{path}: {problem}")]
    Format {
        /// The file concerned (empty for in-memory data).
        path: PathBuf,
        /// What is wrong, in words.
        problem: String,
    },
    /// The grid itself is unusable (bad values or dimensions), wherever it came from.
    #[error("{}{problem}", path_prefix(path))]
    InvalidGrid {
        /// The file the grid came from, if any.
        path: Option<PathBuf>,
        /// What is wrong, in words.
        problem: String,
    },
}

fn path_prefix(path: &Option<PathBuf>) -> String {
    match path {
        Some(p) => format!("{}: ", p.display()),
        None => String::new(),
    }
}

impl VolumeError {
    pub(crate) fn format(path: &std::path::Path, problem: impl Into<String>) -> Self {
        VolumeError::Format {
            path: path.to_path_buf(),
            problem: problem.into(),
        }
    }

    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        VolumeError::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    /// Attaches a file path to an [`VolumeError::InvalidGrid`] that has none.
    pub(crate) fn in_file(self, path: &std::path::Path) -> Self {
        match self {
            VolumeError::InvalidGrid {
                path: None,
                problem,
            } => VolumeError::InvalidGrid {
                path: Some(path.to_path_buf()),
                problem,
            },
            other => other,
        }
    }
}
