//! `point-import` turns recorded traffic from other people's formats into
//! point's native [`Scenario`]: CommonRoad XML (formats 2018b and 2020a),
//! nuPlan logs (a log SQLite DB plus its map GeoPackage) and Argoverse 2
//! motion-forecasting scenarios (a Parquet track file plus its map JSON).
//! It keeps `point-sim` free of XML, SQLite and Arrow.
//!
//! Every format sits behind one interface, `fn import(path, &Options) ->
//! Result<Scenario, ImportError>` ([`commonroad::import`],
//! [`nuplan::import`], [`av2::import`]), and [`import`] dispatches on a
//! [`Format`] (or detects it from the path). Errors name the file, the
//! element or row, and the reason; a malformed file never panics and never
//! leaves a partial output (importers return values, callers write files).
//!
//! What every importer does the same way:
//! - **Time base.** Recordings are resampled to the simulator's 0.1 s
//!   ([`recording::resample`]); the file's own time base is kept in
//!   `metadata.source_dt`.
//! - **Boxes.** Agent kinds map onto [`point_sim::AgentKind`] by
//!   [`kinds::agent_kind`]; a missing shape gets the kind's nominal box.
//! - **Speed limits.** A lane without one gets a documented default per
//!   road type ([`speed_limit`]); `metadata.speed_limit_source` says which.
//! - **Ego.** Either the format's own ego (CommonRoad's planning problem,
//!   nuPlan's `ego_pose`, Argoverse 2's `AV` track) or, with
//!   [`EgoChoice::Agent`], a recorded vehicle that is removed from the
//!   agents; a recorded ego's log becomes the expert trajectory.
//!   `metadata.ego_source` says which.
//!
//! Cargo features: `av2` (default) builds the Argoverse 2 importer and its
//! `parquet` dependency (Snappy only, no Arrow); without it [`import`]
//! answers [`ImportError::Unsupported`] for Argoverse 2 files.

#[cfg(feature = "av2")]
pub mod av2;
pub mod commonroad;
pub mod error;
pub mod inspect;
pub mod kinds;
pub mod nuplan;
pub mod recording;
pub mod speed_limit;
pub mod stitch;

pub use error::ImportError;

use point_sim::{AgentPolicy, Scenario};
use std::path::{Path, PathBuf};

/// Metadata key: the format and version the scenario came from
/// (`commonroad 2020a`, `nuplan`, `av2`).
pub const META_SOURCE: &str = "source";
/// Metadata key: the file the scenario was imported from.
pub const META_SOURCE_FILE: &str = "source_file";
/// Metadata key: the source's own time step (s).
pub const META_SOURCE_DT: &str = "source_dt";
/// Metadata key: where the ego came from (`planning problem 458`,
/// `agent 12`, `nuplan ego_pose`, `av2 track AV`).
pub const META_EGO_SOURCE: &str = "ego_source";
/// Metadata key: where the speed limits came from (`file`, or the default
/// used and for how many lanes).
pub const META_SPEED_LIMIT_SOURCE: &str = "speed_limit_source";
/// Metadata key: the source's authors and licence, for reports.
pub const META_ATTRIBUTION: &str = "attribution";
/// Metadata key: the length of the recorded window (s); the scenario's
/// `duration` may be longer ([`Options::duration`]).
pub const META_RECORDED_DURATION: &str = "recorded_duration";

/// Where the ego comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum EgoChoice {
    /// The format's own ego: CommonRoad's (first) planning problem,
    /// nuPlan's `ego_pose`, Argoverse 2's `AV` track.
    #[default]
    Native,
    /// The recorded agent with this id, removed from the agents; its log
    /// becomes the expert trajectory.
    Agent(u32),
}

/// What an importer is asked to do.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Options {
    /// Where the ego comes from.
    pub ego: EgoChoice,
    /// How the imported agents move (log replay by default, as nuPlan's
    /// non-reactive closed loop).
    pub agent_policy: AgentPolicy,
    /// The scenario's duration (s); the recorded window's length when
    /// `None`. A longer duration lets agents under
    /// [`AgentPolicy::LogThenIdm`] drive on after their logs.
    pub duration: Option<f64>,
    /// The map file for formats that keep it apart (nuPlan's GeoPackage,
    /// Argoverse 2's map JSON); looked up beside the file when `None`.
    pub map: Option<PathBuf>,
    /// The road type (`highway`, `urban`, `country`) for default speed
    /// limits when the file neither states limits nor classifies its roads
    /// ([`speed_limit`]).
    pub road_type: Option<String>,
    /// Join lanelets that continue one another one to one into one lane
    /// ([`stitch`]); off by default, so lanes keep the file's ids. Only the
    /// CommonRoad importer applies it so far (its lights and stop lines move
    /// with the lanes); nuPlan and Argoverse 2 lanes stay as the file has
    /// them.
    pub stitch: bool,
}

/// The formats point reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Format {
    /// point's own scenario JSON.
    Native,
    /// CommonRoad XML, 2018b or 2020a.
    CommonRoad,
    /// A nuPlan log DB (`.db`) with its map GeoPackage.
    NuPlan,
    /// An Argoverse 2 motion-forecasting scenario (`.parquet`) with its map JSON.
    Av2,
}

impl Format {
    /// Every format, in the order `--help` lists them.
    pub const ALL: [Format; 4] = [
        Format::Native,
        Format::CommonRoad,
        Format::NuPlan,
        Format::Av2,
    ];

    /// The name used on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Format::Native => "native",
            Format::CommonRoad => "commonroad",
            Format::NuPlan => "nuplan",
            Format::Av2 => "av2",
        }
    }

    /// Parses a command-line name.
    pub fn parse(name: &str) -> Result<Format, ImportError> {
        Format::ALL
            .into_iter()
            .find(|f| f.as_str() == name)
            .ok_or_else(|| ImportError::UnknownFormat {
                name: name.to_string(),
            })
    }

    /// The format of `path`, by its extension: `.json` native, `.xml`
    /// CommonRoad, `.db` nuPlan, `.parquet` Argoverse 2.
    pub fn detect(path: &Path) -> Result<Format, ImportError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("json") => Ok(Format::Native),
            Some("xml") => Ok(Format::CommonRoad),
            Some("db") => Ok(Format::NuPlan),
            Some("parquet") => Ok(Format::Av2),
            _ => Err(ImportError::UndetectedFormat {
                path: path.display().to_string(),
            }),
        }
    }
}

/// The single file beside `path` (in its folder) that `wanted` accepts: the
/// map of formats that keep it apart. `what` describes it for the errors
/// (`"log_map_archive_*.json"`, `"*.gpkg"`), which also say how to name
/// the map instead (`Options::map`, `--map`).
pub fn map_beside(
    path: &Path,
    what: &str,
    wanted: impl Fn(&Path) -> bool,
) -> Result<PathBuf, ImportError> {
    let file = path.display().to_string();
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let entries =
        std::fs::read_dir(&dir).map_err(|e| ImportError::io(&dir.display().to_string(), e))?;
    let mut found: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| wanted(p))
        .collect();
    found.sort();
    match found.len() {
        1 => Ok(found.remove(0)),
        0 => Err(ImportError::invalid(
            &file,
            "map",
            format!(
                "no map: no {what} beside it in {}; name the map (Options::map, --map)",
                dir.display()
            ),
        )),
        n => Err(ImportError::invalid(
            &file,
            "map",
            format!(
                "{n} map files beside it ({}); name one (Options::map, --map)",
                found
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        )),
    }
}

/// Reads `path` as `format` (detected from the extension when `None`) and
/// returns the native scenario.
pub fn import(
    path: &Path,
    format: Option<Format>,
    opts: &Options,
) -> Result<Scenario, ImportError> {
    let format = match format {
        Some(f) => f,
        None => Format::detect(path)?,
    };
    match format {
        Format::Native => Scenario::load(path).map_err(ImportError::Native),
        Format::CommonRoad => commonroad::import(path, opts),
        Format::NuPlan => nuplan::import(path, opts),
        #[cfg(feature = "av2")]
        Format::Av2 => av2::import(path, opts),
        #[cfg(not(feature = "av2"))]
        Format::Av2 => Err(ImportError::Unsupported {
            path: path.display().to_string(),
            reason: "the Argoverse 2 importer is not in this build; \
                     enable point-import's cargo feature `av2`"
                .into(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(not(feature = "av2"))]
    #[test]
    fn without_the_av2_feature_parquet_files_name_the_feature() {
        let err = import(Path::new("scenario_x.parquet"), None, &Options::default()).unwrap_err();
        assert!(matches!(err, ImportError::Unsupported { .. }), "{err:?}");
        assert!(err.to_string().contains("feature `av2`"), "{err}");
    }

    #[test]
    fn parquet_files_are_argoverse_2() {
        assert_eq!(
            Format::detect(Path::new("scenario_x.parquet")).unwrap(),
            Format::Av2
        );
    }
}
