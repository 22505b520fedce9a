//! CommonRoad XML, formats 2018b and 2020a: [`parse`] reads the document
//! as the file states it (also what `inspect --raw` prints), [`convert`]
//! turns that into the native scenario; its module docs give the mapping.

pub mod convert;
pub mod parse;

use crate::{ImportError, Options};
use point_sim::Scenario;
use std::path::Path;

pub use parse::RawFile;

/// Reads the CommonRoad file at `path` as written, without conversion.
pub fn read_raw(path: &Path) -> Result<RawFile, ImportError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| ImportError::io(&name, e))?;
    parse::parse(&text, &name)
}

/// Imports the CommonRoad file at `path`.
pub fn import(path: &Path, opts: &Options) -> Result<Scenario, ImportError> {
    let raw = read_raw(path)?;
    convert::convert(&raw, &path.display().to_string(), opts)
}
