//! The real-data subcommands of `point-bench`:
//!
//! * `point-bench import FORMAT PATH -o scenario.json` converts a
//!   CommonRoad, nuPlan or Argoverse 2 file into a native scenario. The
//!   output is written atomically: a failed import leaves no file.
//! * `point-bench inspect FILE [--format text|json] [--raw]` prints the
//!   lanes, agents by kind, duration, ego source and speed-limit source of
//!   a file in any format; `--raw` prints a CommonRoad file as the file
//!   states it (its own points and time steps, not resampled), which the
//!   commonroad-io parity test compares against.

use miette::{IntoDiagnostic, Result, miette};
use point_import::{EgoChoice, Format, Options};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Options shared by `import` and `inspect`.
#[derive(clap::Args, Debug, Clone)]
pub struct ImportOptions {
    /// Take this recorded vehicle as the ego (removed from the agents; its log becomes the expert).
    #[arg(long, value_name = "ID")]
    pub ego_agent: Option<u32>,
    /// The map file of formats that keep it apart (nuPlan GPKG, Argoverse 2 map JSON); looked up beside the file by default.
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// Scenario duration (s); the recorded window by default.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Road type for default speed limits where the file has neither limits nor road classes: highway, urban or country.
    #[arg(long)]
    pub road_type: Option<String>,
}

impl ImportOptions {
    /// The importer options.
    pub fn options(&self) -> Options {
        Options {
            ego: self.ego_agent.map_or(EgoChoice::Native, EgoChoice::Agent),
            map: self.map.clone(),
            duration: self.duration,
            road_type: self.road_type.clone(),
            ..Options::default()
        }
    }
}

/// How `inspect` prints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum InspectFormat {
    /// Lines for people.
    #[default]
    Text,
    /// JSON for machines.
    Json,
}

fn format_of(name: Option<&str>, path: &Path) -> Result<Format> {
    match name {
        Some(n) => Format::parse(n).into_diagnostic(),
        None => Format::detect(path).into_diagnostic(),
    }
}

/// `point-bench import`.
pub fn import(format: &str, path: &Path, out: &Path, opts: &ImportOptions) -> Result<ExitCode> {
    let format = format_of(Some(format), path)?;
    let scenario = point_import::import(path, Some(format), &opts.options()).into_diagnostic()?;
    let text = serde_json::to_string_pretty(&scenario).into_diagnostic()? + "\n";
    let tmp = out.with_extension("json.tmp");
    std::fs::write(&tmp, text).map_err(|e| miette!("{}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, out).map_err(|e| miette!("{}: {e}", out.display()))?;
    println!("{}", point_import::inspect::summarize(&scenario));
    println!("wrote {}", out.display());
    Ok(ExitCode::SUCCESS)
}

/// `point-bench inspect`.
pub fn inspect(
    path: &Path,
    format: Option<&str>,
    output: InspectFormat,
    raw: bool,
    opts: &ImportOptions,
) -> Result<ExitCode> {
    let format = format_of(format, path)?;
    if raw {
        if format != Format::CommonRoad {
            return Err(miette!(
                "--raw prints CommonRoad files as written; {} is {}",
                path.display(),
                format.as_str()
            ));
        }
        let raw = point_import::commonroad::read_raw(path).into_diagnostic()?;
        out(&serde_json::to_string(&raw).into_diagnostic()?);
        return Ok(ExitCode::SUCCESS);
    }
    let scenario = point_import::import(path, Some(format), &opts.options()).into_diagnostic()?;
    let summary = point_import::inspect::summarize(&scenario);
    match output {
        InspectFormat::Text => println!("{summary}"),
        InspectFormat::Json => println!(
            "{}",
            serde_json::to_string_pretty(&summary).into_diagnostic()?
        ),
    }
    Ok(ExitCode::SUCCESS)
}

/// Prints a line on stdout; a closed pipe (`| head`) is not an error.
fn out(text: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stdout().lock(), "{text}");
}
