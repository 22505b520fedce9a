//! CommonRoad XML (in progress).

use crate::{ImportError, Options};
use point_sim::Scenario;
use std::path::Path;

/// Reads a CommonRoad XML file.
pub fn import(path: &Path, _opts: &Options) -> Result<Scenario, ImportError> {
    Err(ImportError::Unsupported {
        path: path.display().to_string(),
        reason: "not yet".into(),
    })
}
