//! The schedule-DSL subcommands of `point-bench`:
//!
//! * `point-bench check FILE [--scenario S] [--format text|json]` checks a
//!   schedule (JSON or text syntax) and exits 0 when it has no errors, 1
//!   otherwise; warnings alone do not fail.
//! * `point-bench fmt FILE` pretty-prints it in its own format.
//! * `point-bench schema` prints the strict JSON Schema.
//!
//! Unreadable files and broken scenarios are errors of the command itself
//! (a `miette` report); a malformed schedule is a finding like any other.

use miette::{IntoDiagnostic, WrapErr};
use point_schedule_dsl::diagnostic::{Diagnostic, Severity, render_text, to_json};
use point_schedule_dsl::{Context, Document, LoadError};
use std::path::Path;
use std::process::ExitCode;

/// How `check` prints its findings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum OutputFormat {
    /// miette reports for people.
    #[default]
    Text,
    /// A JSON array for machines (the LLM repair round).
    Json,
}

/// What `check` found, before printing.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckReport {
    /// What to print on stdout.
    pub output: String,
    /// Number of errors.
    pub errors: usize,
    /// Number of warnings.
    pub warnings: usize,
}

fn context(scenario: Option<&Path>) -> miette::Result<Context> {
    let Some(path) = scenario else {
        return Ok(Context::unknown());
    };
    let opts = point_import::Options {
        stitch: true,
        ..point_import::Options::default()
    };
    let scenario = point_import::import(path, None, &opts)
        .into_diagnostic()
        .wrap_err("cannot load the scenario")?;
    let map = scenario
        .build_map()
        .into_diagnostic()
        .wrap_err_with(|| format!("{}: invalid map", path.display()))?;
    Ok(Context::from_scenario(&scenario, &map))
}

fn load(file: &Path) -> miette::Result<Result<Document, (Diagnostic, String, String)>> {
    match Document::load(file) {
        Ok(doc) => Ok(Ok(doc)),
        Err(LoadError::Invalid {
            name,
            text,
            diagnostic,
        }) => Ok(Err((*diagnostic, name, text))),
        Err(e @ LoadError::Io { .. }) => Err(e).into_diagnostic(),
    }
}

/// Checks `file` against the context of `scenario` (none: scene checks
/// are skipped) and formats the findings.
pub fn check_report(
    file: &Path,
    scenario: Option<&Path>,
    format: OutputFormat,
) -> miette::Result<CheckReport> {
    let ctx = context(scenario)?;
    let (diagnostics, name, text) = match load(file)? {
        Ok(doc) => (doc.check(&ctx), doc.name, doc.text),
        Err((d, name, text)) => (vec![d], name, text),
    };
    let errors = diagnostics
        .iter()
        .filter(|d| d.severity == Severity::Error)
        .count();
    let warnings = diagnostics.len() - errors;
    let output = match format {
        OutputFormat::Json => {
            let v = to_json(&diagnostics, Some(&text));
            serde_json::to_string_pretty(&v).into_diagnostic()? + "\n"
        }
        OutputFormat::Text => {
            let mut out = render_text(&diagnostics, &name, &text);
            if diagnostics.is_empty() {
                out.push_str(&format!("{name}: clean\n"));
            } else {
                out.push_str(&format!(
                    "{name}: {errors} error(s), {warnings} warning(s)\n"
                ));
            }
            out
        }
    };
    Ok(CheckReport {
        output,
        errors,
        warnings,
    })
}

/// `point-bench check`: prints the findings; exit code 0 when there are no
/// errors, 1 otherwise.
pub fn check(
    file: &Path,
    scenario: Option<&Path>,
    format: OutputFormat,
) -> miette::Result<ExitCode> {
    let report = check_report(file, scenario, format)?;
    print!("{}", report.output);
    Ok(if report.errors > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

/// The canonical form of `file`, in its own format (text syntax for text,
/// indented JSON for JSON). A malformed file is an error with its report.
pub fn fmt_string(file: &Path) -> miette::Result<String> {
    match Document::load(file) {
        Ok(doc) => Ok(doc.formatted()),
        Err(e @ LoadError::Invalid { .. }) => Err(miette::miette!("{}", e.render())),
        Err(e) => Err(e).into_diagnostic(),
    }
}

/// `point-bench fmt`: pretty-prints `file` to stdout.
pub fn fmt(file: &Path) -> miette::Result<()> {
    print!("{}", fmt_string(file)?);
    Ok(())
}

/// `point-bench schema`: the strict JSON Schema, properties in AST order.
pub fn schema() -> String {
    point_schedule_dsl::schema::json_schema_string()
}
