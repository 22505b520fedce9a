//! A schedule together with its source text: loading from JSON or text,
//! checking with spans attached, rendering and formatting.

use crate::ast::Schedule;
use crate::checker::check;
use crate::context::Context;
use crate::diagnostic::{Diagnostic, SpanMap, render_text, to_json};
use crate::{json, syntax};
use std::path::Path;

/// The concrete form of a schedule.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// The JSON wire format.
    Json,
    /// The text syntax.
    Text,
}

impl Format {
    /// Guesses the format: `.json` files and text starting with `{` are
    /// JSON, everything else is text.
    pub fn detect(name: &str, text: &str) -> Format {
        if name.ends_with(".json") || text.trim_start().starts_with('{') {
            Format::Json
        } else {
            Format::Text
        }
    }
}

/// Why a file could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is not a well-formed schedule.
    #[error("{name}: {diagnostic}")]
    Invalid {
        /// The file.
        name: String,
        /// Its text.
        text: String,
        /// What is wrong, with its location.
        diagnostic: Box<Diagnostic>,
    },
}

impl LoadError {
    /// Renders the error with miette (source excerpt for parse errors).
    pub fn render(&self) -> String {
        match self {
            LoadError::Io { .. } => format!("{self}\n"),
            LoadError::Invalid {
                name,
                text,
                diagnostic,
            } => render_text(std::slice::from_ref(diagnostic.as_ref()), name, text),
        }
    }

    /// The diagnostic of a parse error.
    pub fn diagnostic(&self) -> Option<&Diagnostic> {
        match self {
            LoadError::Io { .. } => None,
            LoadError::Invalid { diagnostic, .. } => Some(diagnostic),
        }
    }
}

/// A parsed schedule with its source.
#[derive(Debug, Clone, PartialEq)]
pub struct Document {
    /// The schedule.
    pub schedule: Schedule,
    /// The source's format.
    pub format: Format,
    /// Name for messages (usually the path).
    pub name: String,
    /// The source text.
    pub text: String,
    /// Spans of the AST nodes, by JSON pointer.
    pub spans: SpanMap,
}

impl Document {
    /// Parses `text` in `format`.
    pub fn parse(name: &str, text: &str, format: Format) -> Result<Document, LoadError> {
        let parsed = match format {
            Format::Json => json::load_json(text),
            Format::Text => syntax::parse(text),
        };
        match parsed {
            Ok((schedule, spans)) => Ok(Document {
                schedule,
                format,
                name: name.to_string(),
                text: text.to_string(),
                spans,
            }),
            Err(diagnostic) => Err(LoadError::Invalid {
                name: name.to_string(),
                text: text.to_string(),
                diagnostic: Box::new(diagnostic),
            }),
        }
    }

    /// Reads and parses a file, detecting its format.
    pub fn load(path: &Path) -> Result<Document, LoadError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| LoadError::Io {
            path: name.clone(),
            source,
        })?;
        Document::parse(&name, &text, Format::detect(&name, &text))
    }

    /// Checks the schedule; findings carry spans into this source.
    pub fn check(&self, ctx: &Context) -> Vec<Diagnostic> {
        let mut diags = check(&self.schedule, ctx);
        for d in &mut diags {
            d.locate(&self.spans);
        }
        diags
    }

    /// Renders findings with miette against this source.
    pub fn render(&self, diagnostics: &[Diagnostic]) -> String {
        render_text(diagnostics, &self.name, &self.text)
    }

    /// Findings as a JSON array with line and column.
    pub fn to_json(&self, diagnostics: &[Diagnostic]) -> serde_json::Value {
        to_json(diagnostics, Some(&self.text))
    }

    /// The canonical form in the document's own format.
    pub fn formatted(&self) -> String {
        match self.format {
            Format::Json => json::to_json_pretty(&self.schedule),
            Format::Text => syntax::print(&self.schedule),
        }
    }
}
