//! Why an import failed. Every error names the file; those about the
//! content also name the element or row (`lanelet 3120: leftBound`, `table
//! lidar_box row 17`, `column position_x`) and the reason.

use point_sim::ScenarioError;

/// Why a file could not be imported.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is not well-formed in its container format (XML, SQLite,
    /// Parquet, JSON).
    #[error("{path}: {at}: {reason}")]
    Syntax {
        /// The file.
        path: String,
        /// Where in it (`line 12, column 4`, `table ego_pose`).
        at: String,
        /// What is wrong.
        reason: String,
    },
    /// Well-formed, but the content is missing or inconsistent.
    #[error("{path}: {at}: {reason}")]
    Invalid {
        /// The file.
        path: String,
        /// The element, row or column (`lanelet 3120: leftBound`).
        at: String,
        /// What is wrong.
        reason: String,
    },
    /// The imported scenario fails the native format's validation.
    #[error("{path}: the imported scenario is invalid: {source}")]
    Validation {
        /// The file.
        path: String,
        /// What the native validation says.
        source: ScenarioError,
    },
    /// A native scenario file failed to load.
    #[error(transparent)]
    Native(ScenarioError),
    /// This build cannot read the file.
    #[error("{path}: {reason}")]
    Unsupported {
        /// The file.
        path: String,
        /// Why.
        reason: String,
    },
    /// A format name that is not known.
    #[error("unknown format `{name}`; expected native, commonroad, nuplan or av2")]
    UnknownFormat {
        /// The name given.
        name: String,
    },
    /// The format could not be told from the file name.
    #[error(
        "{path}: cannot tell the format from the extension (.json native, .xml CommonRoad, .db nuPlan, .parquet Argoverse 2); name it"
    )]
    UndetectedFormat {
        /// The file.
        path: String,
    },
}

impl ImportError {
    /// An [`ImportError::Invalid`] for `path` at `at`.
    pub fn invalid(path: &str, at: impl Into<String>, reason: impl Into<String>) -> Self {
        ImportError::Invalid {
            path: path.to_string(),
            at: at.into(),
            reason: reason.into(),
        }
    }

    /// An [`ImportError::Io`] for `path`.
    pub fn io(path: &str, source: std::io::Error) -> Self {
        ImportError::Io {
            path: path.to_string(),
            source,
        }
    }
}
