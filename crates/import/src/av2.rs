//! Argoverse 2 motion-forecasting scenarios: a Parquet track file
//! (`scenario_<id>.parquet`) and its map (`log_map_archive_<id>.json`).
//!
//! **Licence.** The Argoverse 2 data are © Argo AI and published under
//! CC BY-NC-SA 4.0 (non-commercial, share-alike); a scenario imported from
//! them is a derivative and carries that in `metadata.attribution`
//! ([`ATTRIBUTION`]). The format itself follows the MIT-licensed av2 API.
//!
//! **Tracks.** Each row of the Parquet file is one track at one timestep
//! (10 Hz, timestep `k` at `t = k·0.1 s`, so the grid is point's own). The
//! columns read are `track_id`, `object_type`, `timestep`, `position_x`,
//! `position_y`, `heading`, `velocity_x` and `velocity_y`; `scenario_id`,
//! `city` and `focal_track_id` go to the metadata when present. A missing
//! column is an error that names it.
//! - Every track but `AV` gets a stable `u32` id in the order of its first
//!   row in the file (0, 1, ...); `metadata.av2_tracks` maps the ids back to
//!   the AV2 track ids.
//! - Kinds come from [`kinds::av2_kind`], boxes from [`kinds::nominal_box`]
//!   (AV2 records no shapes). Positions are box centres; the speed is the
//!   velocity projected on the heading.
//! - Tracks start late and may skip timesteps. A track is resampled with
//!   [`recording::resample`] from timestep 0; a skipped timestep is
//!   **interpolated** linearly between its neighbours (heading along the
//!   shorter arc) rather than splitting the track, so an agent keeps one id
//!   and one consecutive recording. `metadata.av2_interpolated_states`
//!   counts the states made up that way.
//!
//! **Ego.** [`EgoChoice::Native`] takes the `AV` track; [`EgoChoice::Agent`]
//! takes the agent with that id (then the `AV` becomes an ordinary agent
//! with the next free id). The ego is the Pacifica, referenced at its rear
//! axle: the AV2 box centre is moved back along the heading by
//! [`VehicleParams::rear_axle_to_center`]. Its log is the expert, which
//! must start at timestep 0.
//!
//! **Map.** One [`Lane`] per lane segment, with the AV2 segment id as lane
//! id (`lane_type` `BIKE` and `BUS` lanes included, listed in
//! `metadata.av2_non_vehicle_lanes`):
//! - the centerline as given (or the mean of the two boundaries when it has
//!   fewer than 2 distinct points); the width is the mean, over the
//!   centerline's vertices, of the distance to the left plus the distance to
//!   the right boundary ([`DEFAULT_WIDTH`] without boundaries); `boundaries`
//!   when both have at least 2 distinct points;
//! - `is_intersection` segments are [`LaneKind::Connector`]s, and their
//!   polygons are the map's `intersections` (one polygon per connector, not
//!   their union);
//! - AV2 names a lane's left and right neighbours whatever their direction.
//!   A neighbour that runs the same way (headings within 90° where the
//!   lanes are closest) becomes `left`/`right`; an opposite-direction one on
//!   the left becomes `left_opposite`; one on the right is dropped.
//!   Same-direction links are then made symmetric, as
//!   [`point_sim::LaneGraph::new`] requires: a missing back link is added,
//!   a link whose target points back at another lane is dropped, and a
//!   link that closes a cycle is dropped (`metadata.av2_neighbour_links`
//!   counts each case);
//! - successors and predecessors outside the map are dropped
//!   (`metadata.av2_dropped_lane_links`);
//! - AV2 maps have no speed limits: every lane gets the urban default
//!   ([`speed_limit::URBAN`], 35 mph), as `metadata.speed_limit_source`
//!   says;
//! - `drivable_areas` become the map's drivable areas; pedestrian crossings
//!   have no native counterpart and are only counted
//!   (`metadata.av2_pedestrian_crossings`).
//!
//! **Duration.** The recorded window is `(last timestep + 1) · 0.1 s` (11 s
//! for the 110 timesteps of a forecasting scenario), or
//! [`Options::duration`].

use crate::{
    EgoChoice, ImportError, META_ATTRIBUTION, META_EGO_SOURCE, META_RECORDED_DURATION, META_SOURCE,
    META_SOURCE_DT, META_SOURCE_FILE, META_SPEED_LIMIT_SOURCE, Options, kinds, recording,
    speed_limit,
};
use parquet::basic::Type as PhysicalType;
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::record::Field;
use point_sim::geometry::{segment_distance, wrap_angle};
use point_sim::lane_graph::{Boundaries, LaneKind};
use point_sim::polyline::Polyline;
use point_sim::scenario::FORMAT_VERSION;
use point_sim::{
    AgentSpec, AgentState, DT, EgoSpec, EgoState, Lane, LaneId, MapSpec, Polygon, Pose, Recording,
    Scenario, Vec2, VehicleParams,
};
use serde::Deserialize;
use serde_json::{Value, json};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

/// `metadata.attribution` of every imported scenario.
pub const ATTRIBUTION: &str = "Argoverse 2 Motion Forecasting Dataset, Argo AI \
     (Wilson et al., NeurIPS Datasets and Benchmarks 2021), CC BY-NC-SA 4.0: \
     non-commercial use, share-alike, attribute Argo AI";

/// The AV2 track id of the autonomous vehicle that recorded the scenario.
pub const AV_TRACK: &str = "AV";

/// Metadata key: the AV2 track id of each agent id (`{"0": "138902"}`).
pub const META_AV2_TRACKS: &str = "av2_tracks";

/// Lane width (m) used when a segment lacks boundaries.
pub const DEFAULT_WIDTH: f64 = 3.5;

/// The AV2 time step (s).
const SOURCE_DT: f64 = 0.1;

/// The columns read, with the physical type each must have.
const COLUMNS: [(&str, ColumnType); 8] = [
    ("track_id", ColumnType::Text),
    ("object_type", ColumnType::Text),
    ("timestep", ColumnType::Integer),
    ("position_x", ColumnType::Real),
    ("position_y", ColumnType::Real),
    ("heading", ColumnType::Real),
    ("velocity_x", ColumnType::Real),
    ("velocity_y", ColumnType::Real),
];

/// Columns copied into the metadata when present.
const OPTIONAL_COLUMNS: [&str; 3] = ["scenario_id", "city", "focal_track_id"];

#[derive(Debug, Clone, Copy, PartialEq)]
enum ColumnType {
    Text,
    Integer,
    Real,
}

impl ColumnType {
    fn accepts(self, t: PhysicalType) -> bool {
        match self {
            ColumnType::Text => t == PhysicalType::BYTE_ARRAY,
            ColumnType::Integer => matches!(t, PhysicalType::INT64 | PhysicalType::INT32),
            ColumnType::Real => matches!(t, PhysicalType::DOUBLE | PhysicalType::FLOAT),
        }
    }

    fn describe(self) -> &'static str {
        match self {
            ColumnType::Text => "a string (BYTE_ARRAY)",
            ColumnType::Integer => "an integer (INT64 or INT32)",
            ColumnType::Real => "a number (DOUBLE or FLOAT)",
        }
    }
}

/// Reads the Argoverse 2 scenario `path` (the Parquet track file) with its
/// map JSON ([`Options::map`], or the one `log_map_archive_*.json` beside
/// it) and returns the native scenario. See the module documentation for
/// the mapping.
pub fn import(path: &Path, opts: &Options) -> Result<Scenario, ImportError> {
    let file = path.display().to_string();
    let map_path = match &opts.map {
        Some(m) => m.clone(),
        None => find_map(path)?,
    };
    let tracks = read_tracks(path)?;
    let map = read_map(&map_path)?;
    build(&file, &map_path, tracks, map, opts)
}

/// The single `log_map_archive_*.json` in the directory of `path`.
pub fn find_map(path: &Path) -> Result<PathBuf, ImportError> {
    crate::map_beside(path, "log_map_archive_*.json", |p| {
        p.file_name()
            .and_then(|n| n.to_str())
            .is_some_and(|n| n.starts_with("log_map_archive_") && n.ends_with(".json"))
    })
}

// ---------------------------------------------------------------- tracks

/// One Parquet row, as read.
#[derive(Debug, Clone)]
struct Row {
    timestep: i64,
    state: AgentState,
}

/// One AV2 track: its rows in file order.
#[derive(Debug, Clone)]
struct Track {
    track_id: String,
    object_type: String,
    rows: Vec<Row>,
}

/// The tracks of a file, in the order of their first rows, and the values
/// of the optional columns (first row).
#[derive(Debug, Default)]
struct Tracks {
    tracks: Vec<Track>,
    info: BTreeMap<String, String>,
    rows: usize,
}

fn read_tracks(path: &Path) -> Result<Tracks, ImportError> {
    let file = path.display().to_string();
    let handle = std::fs::File::open(path).map_err(|e| ImportError::io(&file, e))?;
    // The Parquet decoder is third-party code fed with untrusted bytes:
    // should it panic on a corrupt file, that becomes a syntax error too.
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        read_tracks_from(&file, handle)
    }))
    .unwrap_or_else(|_| {
        Err(syntax(
            &file,
            "parquet",
            "the Parquet decoder failed on this file (corrupt data)",
        ))
    })
}

fn syntax(path: &str, at: impl Into<String>, reason: impl Into<String>) -> ImportError {
    ImportError::Syntax {
        path: path.to_string(),
        at: at.into(),
        reason: reason.into(),
    }
}

fn read_tracks_from(file: &str, handle: std::fs::File) -> Result<Tracks, ImportError> {
    let reader = SerializedFileReader::new(handle)
        .map_err(|e| syntax(file, "parquet", format!("not a readable Parquet file: {e}")))?;
    let schema = reader
        .metadata()
        .file_metadata()
        .schema_descr()
        .root_schema();
    let fields = schema.get_fields();
    let names: Vec<&str> = fields.iter().map(|f| f.name()).collect();
    let mut index = [0usize; COLUMNS.len()];
    for (slot, (name, kind)) in index.iter_mut().zip(COLUMNS) {
        let Some(i) = names.iter().position(|n| *n == name) else {
            return Err(ImportError::invalid(
                file,
                format!("column {name}"),
                format!(
                    "missing; an Argoverse 2 scenario needs {} (the file has {})",
                    COLUMNS.map(|c| c.0).join(", "),
                    names.join(", ")
                ),
            ));
        };
        let f = &fields[i];
        if !f.is_primitive() || !kind.accepts(f.get_physical_type()) {
            return Err(ImportError::invalid(
                file,
                format!("column {name}"),
                format!(
                    "must be {}, got {}",
                    kind.describe(),
                    if f.is_primitive() {
                        format!("{:?}", f.get_physical_type())
                    } else {
                        "a group".to_string()
                    }
                ),
            ));
        }
        *slot = i;
    }
    let optional: Vec<(&str, usize)> = OPTIONAL_COLUMNS
        .iter()
        .filter_map(|name| names.iter().position(|n| n == name).map(|i| (*name, i)))
        .collect();

    let mut out = Tracks::default();
    let mut by_id: HashMap<String, usize> = HashMap::new();
    let rows = reader
        .get_row_iter(None)
        .map_err(|e| syntax(file, "parquet", e.to_string()))?;
    for (r, row) in rows.enumerate() {
        let row = row.map_err(|e| syntax(file, format!("row {r}"), e.to_string()))?;
        let cols = row.into_columns();
        if cols.len() != names.len() {
            return Err(syntax(
                file,
                format!("row {r}"),
                format!("has {} columns, the schema {}", cols.len(), names.len()),
            ));
        }
        let at = |c: usize| format!("row {r}: column {}", COLUMNS[c].0);
        let text = |c: usize| -> Result<String, ImportError> {
            field_text(&cols[index[c]].1)
                .ok_or_else(|| ImportError::invalid(file, at(c), "must be a non-null UTF-8 string"))
        };
        let real = |c: usize| -> Result<f64, ImportError> {
            match &cols[index[c]].1 {
                Field::Double(v) if v.is_finite() => Ok(*v),
                Field::Float(v) if v.is_finite() => Ok(f64::from(*v)),
                other => Err(ImportError::invalid(
                    file,
                    at(c),
                    format!("must be a finite number, got {other}"),
                )),
            }
        };
        let track_id = text(0)?;
        let object_type = text(1)?;
        let timestep = match &cols[index[2]].1 {
            Field::Long(v) => *v,
            Field::Int(v) => i64::from(*v),
            other => {
                return Err(ImportError::invalid(
                    file,
                    at(2),
                    format!("must be a non-null integer, got {other}"),
                ));
            }
        };
        if !(0..=i64::from(u32::MAX / 2)).contains(&timestep) {
            return Err(ImportError::invalid(
                file,
                at(2),
                format!("must be a non-negative timestep, got {timestep}"),
            ));
        }
        let (x, y, heading) = (real(3)?, real(4)?, real(5)?);
        let (vx, vy) = (real(6)?, real(7)?);
        let state = AgentState {
            pose: Pose::new(x, y, heading),
            v: vx * heading.cos() + vy * heading.sin(),
        };
        if r == 0 {
            for (name, i) in &optional {
                if let Some(v) = field_text(&cols[*i].1) {
                    out.info.insert((*name).to_string(), v);
                }
            }
        }
        let k = *by_id.entry(track_id.clone()).or_insert_with(|| {
            out.tracks.push(Track {
                track_id: track_id.clone(),
                object_type: object_type.clone(),
                rows: Vec::new(),
            });
            out.tracks.len() - 1
        });
        out.tracks[k].rows.push(Row { timestep, state });
        out.rows += 1;
    }
    if out.tracks.is_empty() {
        return Err(ImportError::invalid(
            file,
            "rows",
            "the file holds no track",
        ));
    }
    Ok(out)
}

fn field_text(f: &Field) -> Option<String> {
    match f {
        Field::Str(s) => Some(s.clone()),
        Field::Bytes(b) => std::str::from_utf8(b.data()).ok().map(str::to_string),
        _ => None,
    }
}

/// A track's rows on the 0.1 s grid from timestep 0; gaps interpolated.
/// Returns the recording and how many states were interpolated.
fn track_recording(file: &str, track: &Track) -> Result<(Recording, usize), ImportError> {
    let mut rows = track.rows.clone();
    rows.sort_by_key(|r| r.timestep);
    if let Some(w) = rows.windows(2).find(|w| w[0].timestep == w[1].timestep) {
        return Err(ImportError::invalid(
            file,
            format!("track {}", track.track_id),
            format!("two rows for timestep {}", w[0].timestep),
        ));
    }
    let samples: Vec<recording::Sample> = rows
        .iter()
        .map(|r| recording::Sample {
            t: r.timestep as f64 * SOURCE_DT,
            state: r.state,
        })
        .collect();
    let rec = recording::resample(&samples, 0.0).ok_or_else(|| {
        ImportError::invalid(
            file,
            format!("track {}", track.track_id),
            "no state falls on the 0.1 s grid",
        )
    })?;
    let interpolated = rec.states.len().saturating_sub(rows.len());
    Ok((rec, interpolated))
}

// ------------------------------------------------------------------- map

#[derive(Debug, Deserialize)]
struct MapFile {
    lane_segments: BTreeMap<String, Segment>,
    #[serde(default)]
    drivable_areas: BTreeMap<String, DrivableArea>,
    #[serde(default)]
    pedestrian_crossings: BTreeMap<String, serde::de::IgnoredAny>,
}

#[derive(Debug, Deserialize)]
struct Point {
    x: f64,
    y: f64,
}

#[derive(Debug, Deserialize)]
struct Segment {
    id: u64,
    #[serde(default)]
    centerline: Vec<Point>,
    #[serde(default)]
    left_lane_boundary: Vec<Point>,
    #[serde(default)]
    right_lane_boundary: Vec<Point>,
    #[serde(default)]
    left_neighbor_id: Option<u64>,
    #[serde(default)]
    right_neighbor_id: Option<u64>,
    #[serde(default)]
    predecessors: Vec<u64>,
    #[serde(default)]
    successors: Vec<u64>,
    #[serde(default)]
    is_intersection: bool,
    #[serde(default)]
    lane_type: String,
}

#[derive(Debug, Deserialize)]
struct DrivableArea {
    area_boundary: Vec<Point>,
}

/// A parsed map and the file it came from.
struct Map {
    file: String,
    data: MapFile,
}

fn read_map(path: &Path) -> Result<Map, ImportError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| ImportError::io(&file, e))?;
    let data: MapFile = serde_json::from_str(&text).map_err(|e| {
        syntax(
            &file,
            format!("line {}, column {}", e.line(), e.column()),
            format!("not an Argoverse 2 map JSON: {e}"),
        )
    })?;
    Ok(Map { file, data })
}

/// Consecutive points closer than this are merged (m).
const SAME_POINT: f64 = 1e-6;

fn polyline(points: &[Point]) -> Option<Polyline> {
    let mut pts: Vec<Vec2> = Vec::with_capacity(points.len());
    for p in points {
        let v = Vec2::new(p.x, p.y);
        if pts
            .last()
            .is_none_or(|q: &Vec2| (v - q).norm() > SAME_POINT)
        {
            pts.push(v);
        }
    }
    Polyline::new(pts).ok()
}

/// The mean of two polylines, matched by arc-length fraction.
fn mean_line(a: &Polyline, b: &Polyline) -> Option<Polyline> {
    let n = a.points().len().max(b.points().len()).max(2);
    let pts: Vec<Point> = (0..n)
        .map(|i| {
            let u = i as f64 / (n - 1) as f64;
            let p = (a.point_at(u * a.length()) + b.point_at(u * b.length())) / 2.0;
            Point { x: p.x, y: p.y }
        })
        .collect();
    polyline(&pts)
}

fn distance_to(line: &Polyline, p: Vec2) -> f64 {
    line.points()
        .windows(2)
        .map(|w| segment_distance(p, w[0], w[1]))
        .fold(f64::INFINITY, f64::min)
}

/// Whether lane `b` runs the same way as lane `a`, compared where `b` is
/// closest to the middle of `a`.
fn same_direction(a: &Polyline, b: &Polyline) -> bool {
    let mid = a.length() / 2.0;
    let s_b = b.project(a.point_at(mid)).s.clamp(0.0, b.length());
    wrap_angle(b.heading_at(s_b) - a.heading_at(mid)).abs() < std::f64::consts::FRAC_PI_2
}

/// What happened to the AV2 neighbour links, for the metadata.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct NeighbourStats {
    /// Same-direction links kept as `left`/`right` (counting both ends).
    pub same_direction: usize,
    /// Opposite-direction neighbours on the left, kept as `left_opposite`.
    pub left_opposite: usize,
    /// Opposite-direction neighbours on the right, dropped.
    pub dropped_opposite_right: usize,
    /// Links naming a segment that is not in the map, dropped.
    pub dropped_unknown: usize,
    /// Back links added to make a one-sided link symmetric.
    pub repaired_asymmetric: usize,
    /// Links dropped because their target's back link names another lane
    /// (or the lane itself, or both sides name one lane).
    pub dropped_asymmetric: usize,
    /// Links dropped because they closed a cycle.
    pub dropped_cyclic: usize,
}

/// Makes the same-direction links of `lanes` symmetric and acyclic, as
/// [`point_sim::LaneGraph::new`] requires: `a.left = b` exactly when
/// `b.right = a`, and no walk left or right returns to its start. A
/// one-sided link gains its back link when the target's side is free;
/// otherwise, and for self links, it is dropped; a link closing a cycle is
/// dropped with its back link. `left_opposite` links that coincide with a
/// same-direction link are dropped too.
pub fn repair_neighbours(lanes: &mut [Lane], stats: &mut NeighbourStats) {
    let by_id: HashMap<LaneId, usize> = lanes.iter().enumerate().map(|(i, l)| (l.id, i)).collect();
    for i in 0..lanes.len() {
        let id = lanes[i].id;
        for left_side in [true, false] {
            let link = if left_side {
                lanes[i].left
            } else {
                lanes[i].right
            };
            let Some(other) = link else { continue };
            let j = match by_id.get(&other) {
                Some(&j) if j != i => j,
                _ => {
                    set_side(&mut lanes[i], left_side, None);
                    stats.dropped_asymmetric += 1;
                    continue;
                }
            };
            let back = if left_side {
                lanes[j].right
            } else {
                lanes[j].left
            };
            match back {
                Some(b) if b == id => {}
                None => {
                    set_side(&mut lanes[j], !left_side, Some(id));
                    stats.repaired_asymmetric += 1;
                }
                Some(_) => {
                    set_side(&mut lanes[i], left_side, None);
                    stats.dropped_asymmetric += 1;
                }
            }
        }
        if lanes[i].left.is_some() && lanes[i].left == lanes[i].right {
            // Both sides name one lane: keep the link the other lane agrees with.
            let other = lanes[i].left.and_then(|o| by_id.get(&o).copied());
            if let Some(j) = other {
                if lanes[j].right == Some(id) {
                    lanes[i].right = None;
                    if lanes[j].left == Some(id) {
                        lanes[j].left = None;
                    }
                } else {
                    lanes[i].left = None;
                }
            }
            stats.dropped_asymmetric += 1;
        }
    }
    // Whatever is still one-sided (after the double-side fixes) goes.
    for i in 0..lanes.len() {
        let id = lanes[i].id;
        for left_side in [true, false] {
            let link = if left_side {
                lanes[i].left
            } else {
                lanes[i].right
            };
            let Some(j) = link.and_then(|o| by_id.get(&o).copied()) else {
                continue;
            };
            let back = if left_side {
                lanes[j].right
            } else {
                lanes[j].left
            };
            if back != Some(id) {
                set_side(&mut lanes[i], left_side, None);
                stats.dropped_asymmetric += 1;
            }
        }
    }
    // Cycles: walk left from every lane; the link that returns is cut.
    for i in 0..lanes.len() {
        let start = lanes[i].id;
        let mut cur = i;
        for _ in 0..=lanes.len() {
            let Some(next) = lanes[cur].left else { break };
            let Some(&n) = by_id.get(&next) else { break };
            if next == start {
                lanes[cur].left = None;
                lanes[n].right = None;
                stats.dropped_cyclic += 1;
                break;
            }
            cur = n;
        }
    }
    for lane in lanes.iter_mut() {
        if let Some(o) = lane.left_opposite
            && (o == lane.id || lane.left == Some(o) || lane.right == Some(o))
        {
            lane.left_opposite = None;
            stats.dropped_asymmetric += 1;
        }
    }
}

fn set_side(lane: &mut Lane, left: bool, value: Option<LaneId>) {
    if left {
        lane.left = value;
    } else {
        lane.right = value;
    }
}

/// The lanes, drivable areas and intersections of a map, with what the
/// conversion dropped or repaired.
struct BuiltMap {
    spec: MapSpec,
    neighbours: NeighbourStats,
    dropped_links: usize,
    dropped_areas: usize,
    non_vehicle: BTreeMap<String, String>,
    crossings: usize,
}

fn build_map(map: &Map) -> Result<BuiltMap, ImportError> {
    let file = &map.file;
    let mut segments: Vec<&Segment> = map.data.lane_segments.values().collect();
    segments.sort_by_key(|s| s.id);
    if let Some(w) = segments.windows(2).find(|w| w[0].id == w[1].id) {
        return Err(ImportError::invalid(
            file,
            format!("lane_segments.{}", w[0].id),
            "duplicate lane segment id",
        ));
    }
    let mut lanes = Vec::with_capacity(segments.len());
    let mut centerlines = HashMap::new();
    let mut non_vehicle = BTreeMap::new();
    for seg in &segments {
        let at = format!("lane_segments.{}", seg.id);
        let id = u32::try_from(seg.id).map_err(|_| {
            ImportError::invalid(file, &at, "id does not fit a 32-bit native lane id")
        })?;
        let left = polyline(&seg.left_lane_boundary);
        let right = polyline(&seg.right_lane_boundary);
        let centerline = match (polyline(&seg.centerline), &left, &right) {
            (Some(c), _, _) => c,
            (None, Some(l), Some(r)) => mean_line(l, r).ok_or_else(|| {
                ImportError::invalid(file, &at, "its boundaries meet: no centerline")
            })?,
            (None, _, _) => {
                return Err(ImportError::invalid(
                    file,
                    format!("{at}.centerline"),
                    "needs at least 2 distinct points (or two boundaries to average)",
                ));
            }
        };
        let width = match (&left, &right) {
            (Some(l), Some(r)) => {
                let pts = centerline.points();
                pts.iter()
                    .map(|&p| distance_to(l, p) + distance_to(r, p))
                    .sum::<f64>()
                    / pts.len() as f64
            }
            _ => DEFAULT_WIDTH,
        };
        let width = if width.is_finite() && width > 0.1 {
            width
        } else {
            DEFAULT_WIDTH
        };
        if !seg.lane_type.eq_ignore_ascii_case("VEHICLE") {
            non_vehicle.insert(id.to_string(), seg.lane_type.clone());
        }
        centerlines.insert(seg.id, centerline.clone());
        lanes.push(Lane {
            id: LaneId(id),
            kind: if seg.is_intersection {
                LaneKind::Connector
            } else {
                LaneKind::Lane
            },
            centerline,
            width,
            boundaries: match (left, right) {
                (Some(left), Some(right)) => Some(Boundaries { left, right }),
                _ => None,
            },
            speed_limit: speed_limit::URBAN,
            left: None,
            right: None,
            successors: Vec::new(),
            predecessors: Vec::new(),
            left_opposite: None,
            merges_into: None,
        });
    }
    let mut stats = NeighbourStats::default();
    let mut dropped_links = 0;
    for (lane, seg) in lanes.iter_mut().zip(&segments) {
        let own = &centerlines[&seg.id];
        let mut keep = |ids: &[u64]| -> Vec<LaneId> {
            let mut out: Vec<LaneId> = Vec::new();
            for &l in ids {
                match u32::try_from(l) {
                    Ok(v) if centerlines.contains_key(&l) => {
                        if !out.contains(&LaneId(v)) {
                            out.push(LaneId(v));
                        }
                    }
                    _ => dropped_links += 1,
                }
            }
            out
        };
        lane.successors = keep(&seg.successors);
        lane.predecessors = keep(&seg.predecessors);
        for (left_side, n) in [(true, seg.left_neighbor_id), (false, seg.right_neighbor_id)] {
            let Some(n) = n else { continue };
            let (Some(other), Ok(nid)) = (centerlines.get(&n), u32::try_from(n)) else {
                stats.dropped_unknown += 1;
                continue;
            };
            let nid = LaneId(nid);
            match (same_direction(own, other), left_side) {
                (true, true) => lane.left = Some(nid),
                (true, false) => lane.right = Some(nid),
                (false, true) => {
                    lane.left_opposite = Some(nid);
                    stats.left_opposite += 1;
                }
                (false, false) => stats.dropped_opposite_right += 1,
            }
        }
    }
    repair_neighbours(&mut lanes, &mut stats);
    stats.same_direction = lanes
        .iter()
        .map(|l| usize::from(l.left.is_some()) + usize::from(l.right.is_some()))
        .sum();
    stats.left_opposite = lanes.iter().filter(|l| l.left_opposite.is_some()).count();

    let mut drivable_areas = Vec::new();
    let mut dropped_areas = 0;
    let mut areas: Vec<(&String, &DrivableArea)> = map.data.drivable_areas.iter().collect();
    areas.sort_by_key(|(k, _)| k.parse::<u64>().unwrap_or(u64::MAX));
    for (_, area) in areas {
        let mut pts: Vec<Vec2> = area
            .area_boundary
            .iter()
            .map(|p| Vec2::new(p.x, p.y))
            .collect();
        if pts.len() > 1 && (pts[0] - pts[pts.len() - 1]).norm() <= SAME_POINT {
            pts.pop();
        }
        if pts.len() >= 3 && pts.iter().all(|p| p.x.is_finite() && p.y.is_finite()) {
            drivable_areas.push(Polygon { points: pts });
        } else {
            dropped_areas += 1;
        }
    }
    let intersections = lanes
        .iter()
        .filter(|l| l.kind == LaneKind::Connector)
        .map(Lane::polygon)
        .collect();
    Ok(BuiltMap {
        spec: MapSpec {
            lanes,
            drivable_areas,
            intersections,
        },
        neighbours: stats,
        dropped_links,
        dropped_areas,
        non_vehicle,
        crossings: map.data.pedestrian_crossings.len(),
    })
}

// -------------------------------------------------------------- scenario

fn build(
    file: &str,
    map_path: &Path,
    tracks: Tracks,
    map: Map,
    opts: &Options,
) -> Result<Scenario, ImportError> {
    let built = build_map(&map)?;
    let vehicle = VehicleParams::PACIFICA;

    // Ids: every track but the AV, in order of first appearance.
    let mut agents: Vec<(u32, &Track, Recording)> = Vec::new();
    let mut av: Option<(&Track, Recording)> = None;
    let mut interpolated = 0;
    let mut last_step = 0u32;
    for track in &tracks.tracks {
        let (rec, n) = track_recording(file, track)?;
        interpolated += n;
        last_step = last_step.max(rec.end_step());
        if track.track_id == AV_TRACK {
            av = Some((track, rec));
        } else {
            let id = u32::try_from(agents.len())
                .map_err(|_| ImportError::invalid(file, "rows", "more tracks than 32-bit ids"))?;
            agents.push((id, track, rec));
        }
    }
    let mut track_ids: BTreeMap<u32, String> = agents
        .iter()
        .map(|(id, t, _)| (*id, t.track_id.clone()))
        .collect();

    let (ego_track, ego_rec, ego_source) = match opts.ego {
        EgoChoice::Native => {
            let (t, r) = av.take().ok_or_else(|| {
                ImportError::invalid(
                    file,
                    "column track_id",
                    format!("no track {AV_TRACK}; choose a recorded vehicle with EgoChoice::Agent"),
                )
            })?;
            (t, r, format!("av2 track {AV_TRACK}"))
        }
        EgoChoice::Agent(id) => {
            let i = agents
                .iter()
                .position(|(a, _, _)| *a == id)
                .ok_or_else(|| {
                    ImportError::invalid(
                        file,
                        format!("agent {id}"),
                        format!("no such agent; the ids are 0..{}", agents.len()),
                    )
                })?;
            let (_, t, r) = agents.remove(i);
            (t, r, format!("agent {id} (av2 track {})", t.track_id))
        }
    };
    // With another ego, the AV is traffic like any other vehicle.
    if let Some((t, r)) = av {
        let id = u32::try_from(track_ids.len()).unwrap_or(u32::MAX);
        track_ids.insert(id, t.track_id.clone());
        agents.push((id, t, r));
    }
    if ego_rec.start_step != 0 {
        return Err(ImportError::invalid(
            file,
            format!("track {}", ego_track.track_id),
            format!(
                "first recorded at timestep {}; the ego must be recorded from timestep 0",
                ego_rec.start_step
            ),
        ));
    }
    let expert: Vec<AgentState> = ego_rec
        .states
        .iter()
        .map(|s| AgentState {
            pose: s.pose.advanced(-vehicle.rear_axle_to_center),
            v: s.v,
        })
        .collect();
    let initial = EgoState::at(expert[0].pose, expert[0].v);

    let mut agent_specs = Vec::with_capacity(agents.len());
    for (id, track, rec) in agents {
        let kind = kinds::av2_kind(&track.object_type).ok_or_else(|| {
            ImportError::invalid(
                file,
                format!("track {}: column object_type", track.track_id),
                format!("unknown Argoverse 2 object type `{}`", track.object_type),
            )
        })?;
        let (length, width) = kinds::nominal_box(kind);
        agent_specs.push(AgentSpec {
            id,
            kind,
            length,
            width,
            policy: opts.agent_policy,
            idm: None,
            recording: rec,
        });
    }

    // Steps over steps-per-second, so 110 steps are exactly 11 s.
    let recorded = f64::from(last_step) / (1.0 / DT).round();
    let duration = opts.duration.unwrap_or(recorded);
    let lanes = built.spec.lanes.len();
    let ns = built.neighbours;
    let mut metadata: BTreeMap<String, Value> = BTreeMap::new();
    metadata.insert(META_SOURCE.into(), json!("av2"));
    metadata.insert(META_SOURCE_FILE.into(), json!(file));
    metadata.insert(META_SOURCE_DT.into(), json!(SOURCE_DT));
    metadata.insert(META_EGO_SOURCE.into(), json!(ego_source));
    metadata.insert(
        META_SPEED_LIMIT_SOURCE.into(),
        json!(format!(
            "default: urban {:.2} m/s (35 mph) for all {lanes} lanes; Argoverse 2 maps have no speed limits",
            speed_limit::URBAN
        )),
    );
    metadata.insert(META_ATTRIBUTION.into(), json!(ATTRIBUTION));
    metadata.insert(META_RECORDED_DURATION.into(), json!(recorded));
    metadata.insert(META_AV2_TRACKS.into(), json!(track_ids));
    metadata.insert("av2_map_file".into(), json!(map_path.display().to_string()));
    metadata.insert("av2_rows".into(), json!(tracks.rows));
    metadata.insert("av2_interpolated_states".into(), json!(interpolated));
    metadata.insert("av2_dropped_lane_links".into(), json!(built.dropped_links));
    metadata.insert(
        "av2_neighbour_links".into(),
        json!({
            "same_direction": ns.same_direction,
            "left_opposite": ns.left_opposite,
            "dropped_opposite_right": ns.dropped_opposite_right,
            "dropped_unknown": ns.dropped_unknown,
            "repaired_asymmetric": ns.repaired_asymmetric,
            "dropped_asymmetric": ns.dropped_asymmetric,
            "dropped_cyclic": ns.dropped_cyclic,
        }),
    );
    metadata.insert("av2_non_vehicle_lanes".into(), json!(built.non_vehicle));
    metadata.insert("av2_pedestrian_crossings".into(), json!(built.crossings));
    if built.dropped_areas > 0 {
        metadata.insert(
            "av2_dropped_drivable_areas".into(),
            json!(built.dropped_areas),
        );
    }
    for (name, value) in &tracks.info {
        metadata.insert(format!("av2_{name}"), json!(value));
    }
    let name = tracks.info.get("scenario_id").cloned().unwrap_or_else(|| {
        Path::new(file)
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("scenario")
            .trim_start_matches("scenario_")
            .to_string()
    });

    let scenario = Scenario {
        version: FORMAT_VERSION,
        name: format!("av2-{name}"),
        map: built.spec,
        ego: EgoSpec { initial, vehicle },
        agents: agent_specs,
        expert: Some(expert),
        route: Vec::new(),
        duration,
        pois: Vec::new(),
        traffic_lights: Vec::new(),
        stop_lines: Vec::new(),
        metadata,
    };
    scenario
        .validate()
        .map_err(|source| ImportError::Validation {
            path: file.to_string(),
            source,
        })?;
    Ok(scenario)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lane(id: u32, left: Option<u32>, right: Option<u32>) -> Lane {
        Lane {
            id: LaneId(id),
            kind: LaneKind::Lane,
            centerline: Polyline::straight(Vec2::new(0.0, 0.0), Vec2::new(10.0, 0.0)).unwrap(),
            width: 3.5,
            boundaries: None,
            speed_limit: 10.0,
            left: left.map(LaneId),
            right: right.map(LaneId),
            successors: vec![],
            predecessors: vec![],
            left_opposite: None,
            merges_into: None,
        }
    }

    fn graph_ok(lanes: &[Lane]) -> bool {
        point_sim::LaneGraph::new(MapSpec {
            lanes: lanes.to_vec(),
            ..MapSpec::default()
        })
        .is_ok()
    }

    #[test]
    fn a_one_sided_link_gains_its_back_link() {
        let mut lanes = vec![lane(1, Some(2), None), lane(2, None, None)];
        let mut stats = NeighbourStats::default();
        repair_neighbours(&mut lanes, &mut stats);
        assert_eq!(lanes[1].right, Some(LaneId(1)));
        assert_eq!(stats.repaired_asymmetric, 1);
        assert!(graph_ok(&lanes));
    }

    #[test]
    fn a_conflicting_link_is_dropped() {
        // 1.left = 2, but 2.right = 3 (and 3.left = 2).
        let mut lanes = vec![
            lane(1, Some(2), None),
            lane(2, None, Some(3)),
            lane(3, Some(2), None),
        ];
        let mut stats = NeighbourStats::default();
        repair_neighbours(&mut lanes, &mut stats);
        assert_eq!(lanes[0].left, None);
        assert_eq!(stats.dropped_asymmetric, 1);
        assert!(graph_ok(&lanes));
    }

    #[test]
    fn a_cycle_is_cut() {
        // 1 -> 2 -> 3 -> 1 to the left, symmetric.
        let mut lanes = vec![
            lane(1, Some(2), Some(3)),
            lane(2, Some(3), Some(1)),
            lane(3, Some(1), Some(2)),
        ];
        assert!(!graph_ok(&lanes));
        let mut stats = NeighbourStats::default();
        repair_neighbours(&mut lanes, &mut stats);
        assert_eq!(stats.dropped_cyclic, 1);
        assert!(graph_ok(&lanes));
    }

    #[test]
    fn self_links_and_double_sides_are_dropped() {
        let mut lanes = vec![
            lane(1, Some(1), None),
            lane(2, Some(3), Some(3)),
            lane(3, None, Some(2)),
        ];
        let mut stats = NeighbourStats::default();
        repair_neighbours(&mut lanes, &mut stats);
        assert_eq!(lanes[0].left, None);
        assert!(graph_ok(&lanes), "{lanes:?}");
    }

    #[test]
    fn opposite_lanes_are_told_apart_from_same_direction_ones() {
        let a = Polyline::straight(Vec2::new(0.0, 0.0), Vec2::new(10.0, 0.0)).unwrap();
        let same = Polyline::straight(Vec2::new(0.0, 3.5), Vec2::new(10.0, 3.5)).unwrap();
        let opposite = Polyline::straight(Vec2::new(10.0, 3.5), Vec2::new(0.0, 3.5)).unwrap();
        assert!(same_direction(&a, &same));
        assert!(!same_direction(&a, &opposite));
    }

    #[test]
    fn the_mean_of_two_boundaries_is_the_centerline() {
        let l = Polyline::straight(Vec2::new(0.0, 2.0), Vec2::new(10.0, 2.0)).unwrap();
        let r = Polyline::new(vec![
            Vec2::new(0.0, -2.0),
            Vec2::new(5.0, -2.0),
            Vec2::new(10.0, -2.0),
        ])
        .unwrap();
        let c = mean_line(&l, &r).unwrap();
        assert!(c.points().iter().all(|p| p.y.abs() < 1e-12));
        assert!((c.length() - 10.0).abs() < 1e-12);
    }
}
