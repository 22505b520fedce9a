//! nuPlan: a log DB (SQLite, one log per file) and its map GeoPackage
//! (SQLite too), read with the schema of nuplan-devkit.
//!
//! **Log** (`path`, the `.db`):
//! - **Clock.** `lidar_pc` (20 Hz): its `timestamp` (µs) is the time of
//!   every state; t0 is the first frame. Tokens are BLOBs (kept as hex).
//! - **Ego.** `ego_pose`, joined on `lidar_pc.ego_pose_token`: `x`, `y`
//!   (the rear axle, as in point), yaw from the quaternion `qw, qx, qy, qz`,
//!   speed `vx`. The devkit hands `(vx, vy)` to `EgoState` as
//!   `rear_axle_velocity_2d`, a velocity in the vehicle frame, so `vx` is
//!   the speed along the heading (`vy` is the lateral slip, dropped). The
//!   ego is the Pacifica; its log (resampled) is the expert.
//! - **Agents.** `lidar_box` ⋈ `track` ⋈ `category`: box centre `x`, `y`,
//!   `yaw`, speed = world-frame `(vx, vy)` projected on the yaw (a finite
//!   difference where NULL); the box is `track.length`/`width` (the
//!   box's own where the track has none); the kind from `category.name`
//!   ([`crate::kinds::nuplan_kind`]). Agent ids are 1, 2, … in order of first
//!   appearance; `metadata.nuplan_tracks` maps each id to its track token.
//! - **Time.** 20 Hz → 10 Hz by [`crate::recording::resample`] (plain decimation
//!   for frames on the grid). A track that lives between two grid times
//!   is dropped (`metadata.nuplan_dropped_tracks` counts them).
//!
//! **Map** ([`Options::map`](crate::Options::map), else the one `*.gpkg` beside the DB):
//! - `lanes_polygons` → [`point_sim::lane_graph::LaneKind::Lane`] lanes with id = `fid`; the
//!   centerline is the `baseline_paths` row whose `lane_fid` names it
//!   (travel direction = its direction); `left_boundary_fid` /
//!   `right_boundary_fid` → `boundaries` rows → [`point_sim::lane_graph::Boundaries`]
//!   (turned to the travel direction), the width their mean distance (else
//!   polygon area / length); `speed_limit_mps` (NULL → the urban default,
//!   said in `metadata.speed_limit_source`).
//! - **lane_index.** nuPlan numbers the lanes of a lane group
//!   (`lane_group_fid`) from the LEFT, 0 leftmost; point counts from the
//!   right. So within a group, index i's `left` is index i − 1 and its
//!   `right` index i + 1: the highest index is point's lane 0.
//! - `lane_connectors` → [`point_sim::lane_graph::LaneKind::Connector`] lanes with id
//!   `metadata.nuplan_connector_id_offset` + `fid`. **`exit_lane_fid` is
//!   the lane the connector leaves (its predecessor) and `entry_lane_fid`
//!   the lane it enters (its successor)**, as the devkit's
//!   `incoming_edges` / `outgoing_edges` read them. The centerline is the
//!   `baseline_paths` row with that `lane_connector_fid`; the width the mean
//!   of the two lanes'.
//! - `lane_groups_polygons` only checks each lane's `lane_group_fid`;
//!   `drivable_area` and `generic_drivable_areas` → `drivable_areas`;
//!   `intersections` → `intersections` (exterior rings).
//! - **Frame.** Geometry blobs are GeoPackage headers + WKB. nuPlan keeps
//!   the layers in WGS 84 lon/lat and the devkit projects them to
//!   `meta.projectedCoordSystem` (a UTM zone), the frame of `ego_pose`; so
//!   does this importer ([`Utm`]). Layers already in a projected
//!   system are taken as they are.
//!
//! **Dropped:** z and heights, accelerations, traffic lights
//! (`traffic_light_status`), stop lines, crosswalks, walkways, carparks,
//! connector polygons, lane-group connectors, scenario tags, sensor data,
//! and the map outside the lanes (the whole map is imported, not cropped).

mod gpkg;
mod log;
mod map;
mod sql;

pub use gpkg::Utm;

use crate::recording;
use crate::{
    EgoChoice, ImportError, META_EGO_SOURCE, META_RECORDED_DURATION, META_SOURCE, META_SOURCE_DT,
    META_SOURCE_FILE, META_SPEED_LIMIT_SOURCE, Options, speed_limit,
};
use point_sim::lane_graph::LaneKind;
use point_sim::{
    AgentKind, AgentSpec, AgentState, DT, EgoSpec, EgoState, Recording, Scenario, VehicleParams,
};
use serde_json::json;
use std::path::{Path, PathBuf};

/// nuPlan's frame period (s): `lidar_pc` runs at 20 Hz.
pub const SOURCE_DT: f64 = 0.05;

/// The agent id given to nuPlan's own ego when [`EgoChoice::Agent`] makes
/// another track the ego (the recorded ego then drives as traffic).
pub const NUPLAN_EGO_AGENT_ID: u32 = 0;

/// Reads the nuPlan log DB at `path` with its map ([`Options::map`](crate::Options::map), or the
/// single `*.gpkg` beside the DB) and returns the native scenario.
pub fn import(path: &Path, opts: &Options) -> Result<Scenario, ImportError> {
    let name = path.display().to_string();
    let map_path = match &opts.map {
        Some(m) => m.clone(),
        None => find_map(path)?,
    };
    let log_db = sql::Db::open(path)?;
    let map_db = sql::Db::open(&map_path)?;
    let log = log::read(&log_db)?;
    let map = map::read(&map_db)?;

    let ego_rec = recording::resample(&log.ego, 0.0).ok_or_else(|| {
        ImportError::invalid(
            &name,
            "table lidar_pc",
            "the log has no frame on the 0.1 s grid",
        )
    })?;
    let steps = ego_rec.states.len();
    let recorded = (steps.saturating_sub(1)) as f64 * DT;

    let mut agents = Vec::new();
    let mut tracks = serde_json::Map::new();
    let mut dropped = 0usize;
    for (k, track) in log.tracks.iter().enumerate() {
        let id = u32::try_from(k + 1).unwrap_or(u32::MAX);
        let Some(recording) = recording::resample(&track.samples, 0.0) else {
            dropped += 1;
            continue;
        };
        tracks.insert(id.to_string(), json!(track.token));
        agents.push(AgentSpec {
            id,
            kind: track.kind,
            length: track.length,
            width: track.width,
            policy: opts.agent_policy,
            idm: None,
            recording,
        });
    }

    let pacifica = VehicleParams::PACIFICA;
    let (vehicle, expert, ego_source) = match opts.ego {
        EgoChoice::Native => (pacifica, ego_rec.states, "nuplan ego_pose".to_string()),
        EgoChoice::Agent(id) => {
            let Some(i) = agents.iter().position(|a| a.id == id) else {
                return Err(ImportError::invalid(
                    &name,
                    format!("agent {id}"),
                    format!(
                        "no such agent to make the ego (the log has agents 1 to {})",
                        log.tracks.len()
                    ),
                ));
            };
            let chosen = agents.remove(i);
            if chosen.recording.start_step != 0 || !chosen.kind.is_vehicle() {
                return Err(ImportError::invalid(
                    &name,
                    format!("agent {id}"),
                    if chosen.kind.is_vehicle() {
                        format!(
                            "appears only from step {}; the ego must be recorded from step 0",
                            chosen.recording.start_step
                        )
                    } else {
                        format!("is a {:?}, not a vehicle", chosen.kind)
                    },
                ));
            }
            let vehicle = VehicleParams {
                length: chosen.length,
                width: chosen.width,
                rear_axle_to_center: pacifica.rear_axle_to_center.min(chosen.length / 2.0),
                ..pacifica
            };
            let back = vehicle.rear_axle_to_center;
            let expert: Vec<AgentState> = chosen
                .recording
                .states
                .iter()
                .map(|s| AgentState {
                    pose: s.pose.advanced(-back),
                    v: s.v,
                })
                .collect();
            // nuPlan's ego becomes traffic, referenced at its box centre.
            agents.insert(
                0,
                AgentSpec {
                    id: NUPLAN_EGO_AGENT_ID,
                    kind: AgentKind::Vehicle,
                    length: pacifica.length,
                    width: pacifica.width,
                    policy: opts.agent_policy,
                    idm: None,
                    recording: Recording {
                        start_step: 0,
                        states: ego_rec
                            .states
                            .iter()
                            .map(|s| AgentState {
                                pose: s.pose.advanced(pacifica.rear_axle_to_center),
                                v: s.v,
                            })
                            .collect(),
                    },
                },
            );
            tracks.insert(NUPLAN_EGO_AGENT_ID.to_string(), json!("ego_pose"));
            (vehicle, expert, format!("agent {id}"))
        }
    };
    let first = expert[0];

    let lanes = map.spec.lanes.len();
    let connectors = map
        .spec
        .lanes
        .iter()
        .filter(|l| l.kind == LaneKind::Connector)
        .count();
    let limit_source = if map.defaulted_limits == 0 {
        "file".to_string()
    } else {
        format!(
            "default {:.2} m/s (urban) for {} of {lanes} lanes",
            speed_limit::default_for("urban"),
            map.defaulted_limits
        )
    };
    let mut metadata = std::collections::BTreeMap::new();
    metadata.insert(META_SOURCE.into(), json!("nuplan"));
    metadata.insert(META_SOURCE_FILE.into(), json!(name));
    metadata.insert(
        "source_map_file".into(),
        json!(map_path.display().to_string()),
    );
    metadata.insert(META_SOURCE_DT.into(), json!(SOURCE_DT));
    metadata.insert(META_EGO_SOURCE.into(), json!(ego_source));
    metadata.insert(META_SPEED_LIMIT_SOURCE.into(), json!(limit_source));
    metadata.insert(META_RECORDED_DURATION.into(), json!(recorded));
    metadata.insert("nuplan_t0_us".into(), json!(log.t0_us));
    metadata.insert("nuplan_tracks".into(), serde_json::Value::Object(tracks));
    metadata.insert("nuplan_dropped_tracks".into(), json!(dropped));
    metadata.insert(
        "nuplan_connector_id_offset".into(),
        json!(map.connector_offset),
    );
    metadata.insert("nuplan_connectors".into(), json!(connectors));
    if let Some(p) = &map.projection {
        metadata.insert(
            "nuplan_map_projection".into(),
            json!(format!("WGS 84 to {p}")),
        );
    }

    let scenario = Scenario {
        version: point_sim::scenario::FORMAT_VERSION,
        name: path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "nuplan".into()),
        map: map.spec,
        ego: EgoSpec {
            initial: EgoState::at(first.pose, first.v),
            vehicle,
        },
        agents,
        expert: Some(expert),
        route: Vec::new(),
        duration: opts.duration.unwrap_or(recorded),
        pois: Vec::new(),
        traffic_lights: Vec::new(),
        stop_lines: Vec::new(),
        metadata,
    };
    scenario
        .validate()
        .map_err(|source| ImportError::Validation { path: name, source })?;
    Ok(scenario)
}

/// The single `*.gpkg` in the DB's folder.
fn find_map(db: &Path) -> Result<PathBuf, ImportError> {
    crate::map_beside(db, "*.gpkg", |p| {
        p.extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("gpkg"))
    })
}
