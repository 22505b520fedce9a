//! The native scenario format: a versioned serde document holding the map,
//! the agents with their recordings, the ego's start, the expert, the route,
//! the points of interest and free-form metadata.
//!
//! **Version 2** (this build) adds to version 1: the agent kinds `bus` and
//! `motorcycle`; lanes' `left_opposite` (the opposite-direction lane on the
//! left) and `merges_into` (what an ending lane merges into); and the
//! optional `traffic_lights` and `stop_lines`, carried as data. A file of
//! another version is refused before anything else is read.
//!
//! Loading never panics: syntax and type errors come back with the JSON path
//! of the offending value (`map.lanes[3].centerline: needs at least 2
//! points, got 1`), semantic errors likewise.

use crate::agent::{AgentSpec, AgentState};
use crate::ego::{EgoState, VehicleParams};
use crate::idm::IdmParams;
use crate::lane_graph::{LaneGraph, LaneId, MapError, MapSpec};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// The scenario format version this build reads and writes.
pub const FORMAT_VERSION: u32 = 2;

/// Simulation step (s), nuPlan's 10 Hz.
pub const DT: f64 = 0.1;

/// A named place along the road, e.g. "pharmacy" or "bus stop".
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointOfInterest {
    /// Name used by instructions and the DSL (`dist_to("pharmacy")`).
    pub name: String,
    /// The lane the place is beside (usually the rightmost).
    pub lane: LaneId,
    /// Arc length along that lane (m).
    pub s: f64,
}

/// The state of a traffic light at one step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SignalState {
    /// Go.
    Green,
    /// About to turn red.
    Yellow,
    /// Stop.
    Red,
    /// Not known (not observed at this step).
    Unknown,
}

/// A traffic light controlling a lane at a position along it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrafficLight {
    /// Identifier, unique among the scenario's lights.
    pub id: u32,
    /// The lane it controls.
    pub lane: LaneId,
    /// Arc length along that lane where traffic must stop on red (m).
    pub s: f64,
    /// Its state per step from step 0; the last state holds after the end.
    pub states: Vec<SignalState>,
}

impl TrafficLight {
    /// The light's state at `step` (the last recorded one after the end).
    pub fn state_at(&self, step: u32) -> Option<SignalState> {
        self.states
            .get(step as usize)
            .or(self.states.last())
            .copied()
    }
}

/// A stop line across a lane (a stop sign or a light's line).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StopLine {
    /// The lane it crosses.
    pub lane: LaneId,
    /// Arc length along that lane (m).
    pub s: f64,
}

/// The ego's configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EgoSpec {
    /// Initial state (rear-axle pose).
    pub initial: EgoState,
    /// Vehicle parameters; the Pacifica when omitted.
    #[serde(default)]
    pub vehicle: VehicleParams,
}

/// A complete scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Format version; must equal [`FORMAT_VERSION`].
    pub version: u32,
    /// Scenario name, unique within a dataset.
    pub name: String,
    /// The map.
    pub map: MapSpec,
    /// The ego.
    pub ego: EgoSpec,
    /// Traffic.
    #[serde(default)]
    pub agents: Vec<AgentSpec>,
    /// The expert's (logged or reference) ego trajectory, rear-axle states at
    /// 0.1 s from step 0.
    #[serde(default)]
    pub expert: Option<Vec<AgentState>>,
    /// The route as a lane sequence; empty means "follow successors".
    #[serde(default)]
    pub route: Vec<LaneId>,
    /// Duration (s).
    pub duration: f64,
    /// Named places.
    #[serde(default)]
    pub pois: Vec<PointOfInterest>,
    /// Traffic lights (format version 2), carried as data.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub traffic_lights: Vec<TrafficLight>,
    /// Stop lines (format version 2), carried as data.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub stop_lines: Vec<StopLine>,
    /// Free-form metadata: generator seed and version, source, tags.
    #[serde(default)]
    pub metadata: BTreeMap<String, serde_json::Value>,
}

/// Why a scenario could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// Not valid JSON, or a value of the wrong shape.
    #[error("{path}: {message}")]
    Syntax {
        /// JSON path of the value (`.` when at the top).
        path: String,
        /// What is wrong.
        message: String,
    },
    /// Well-formed but inconsistent.
    #[error("{path}: {message}")]
    Invalid {
        /// JSON path of the value.
        path: String,
        /// What is wrong.
        message: String,
    },
}

impl ScenarioError {
    fn invalid(path: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Invalid {
            path: path.into(),
            message: message.into(),
        }
    }
}

impl Scenario {
    /// Parses and validates a scenario from JSON text.
    pub fn from_json_str(text: &str) -> Result<Self, ScenarioError> {
        // The version first, so a file of another version is refused with
        // that reason rather than with whatever field it lacks or adds.
        if let Ok(probe) = serde_json::from_str::<VersionProbe>(text)
            && let Some(v) = probe.version
            && v != FORMAT_VERSION
        {
            return Err(unsupported_version(v));
        }
        let de = &mut serde_json::Deserializer::from_str(text);
        let scenario: Scenario =
            serde_path_to_error::deserialize(de).map_err(|e| ScenarioError::Syntax {
                path: tidy_path(&e.path().to_string()),
                message: e.inner().to_string(),
            })?;
        scenario.validate()?;
        Ok(scenario)
    }

    /// Reads, parses and validates a scenario file. Errors name the file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ScenarioError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_json_str(&text).map_err(|e| match e {
            ScenarioError::Syntax { path: p, message } => ScenarioError::Syntax {
                path: format!("{}: {p}", path.display()),
                message,
            },
            ScenarioError::Invalid { path: p, message } => ScenarioError::Invalid {
                path: format!("{}: {p}", path.display()),
                message,
            },
            io => io,
        })
    }

    /// Serializes to compact JSON with a trailing newline. Field order is
    /// fixed, so regeneration is byte-identical.
    pub fn to_json_string(&self) -> String {
        serde_json::to_string(self).expect("scenarios always serialize") + "\n"
    }

    /// Serializes to indented JSON, for reading.
    pub fn to_json_pretty(&self) -> String {
        serde_json::to_string_pretty(self).expect("scenarios always serialize") + "\n"
    }

    /// Number of simulation steps in the horizon.
    pub fn steps(&self) -> u32 {
        (self.duration / DT).round() as u32
    }

    /// Builds the lane graph.
    pub fn build_map(&self) -> Result<LaneGraph, ScenarioError> {
        LaneGraph::new(self.map.clone())
            .map_err(|e: MapError| ScenarioError::invalid("map", e.to_string()))
    }

    /// Checks the invariants serde cannot express. Returns the first error.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        if self.version != FORMAT_VERSION {
            return Err(unsupported_version(self.version));
        }
        if !(self.duration.is_finite() && self.duration > 0.0 && self.duration <= 3600.0) {
            return Err(ScenarioError::invalid(
                "duration",
                format!("must be in (0, 3600] s, got {}", self.duration),
            ));
        }
        let map = self.build_map()?;
        let ego = &self.ego.initial;
        for (field, value) in [
            ("x", ego.pose.x),
            ("y", ego.pose.y),
            ("heading", ego.pose.heading),
            ("v", ego.v),
        ] {
            if !value.is_finite() {
                return Err(ScenarioError::invalid(
                    format!("ego.initial.{field}"),
                    "must be finite",
                ));
            }
        }
        for (field, value) in [
            ("a", ego.a),
            ("steer", ego.steer),
            ("steer_rate", ego.steer_rate),
        ] {
            if !value.is_finite() {
                return Err(ScenarioError::invalid(
                    format!("ego.initial.{field}"),
                    "must be finite",
                ));
            }
        }
        validate_vehicle(&self.ego.vehicle)?;
        let mut ids = std::collections::HashSet::new();
        for (i, a) in self.agents.iter().enumerate() {
            if !ids.insert(a.id) {
                return Err(ScenarioError::invalid(
                    format!("agents[{i}].id"),
                    format!("duplicate agent id {}", a.id),
                ));
            }
            for (field, value) in [("length", a.length), ("width", a.width)] {
                if !(value.is_finite() && value > 0.0) {
                    return Err(ScenarioError::invalid(
                        format!("agents[{i}].{field}"),
                        format!("must be a positive finite number, got {value}"),
                    ));
                }
            }
            if a.recording.states.is_empty() {
                return Err(ScenarioError::invalid(
                    format!("agents[{i}].recording.states"),
                    "needs at least 1 state",
                ));
            }
            if let Some(k) = a.recording.states.iter().position(|s| !state_is_finite(s)) {
                return Err(ScenarioError::invalid(
                    format!("agents[{i}].recording.states[{k}]"),
                    "must be finite",
                ));
            }
            if u64::from(a.recording.start_step) + a.recording.states.len() as u64
                > u64::from(u32::MAX)
            {
                return Err(ScenarioError::invalid(
                    format!("agents[{i}].recording.start_step"),
                    format!(
                        "{} plus {} states overflows the step counter",
                        a.recording.start_step,
                        a.recording.states.len()
                    ),
                ));
            }
            if let Some(idm) = &a.idm {
                validate_idm(idm, &format!("agents[{i}].idm"))?;
            }
        }
        if let Some(expert) = &self.expert {
            if expert.is_empty() {
                return Err(ScenarioError::invalid("expert", "needs at least 1 state"));
            }
            if let Some(k) = expert.iter().position(|s| !state_is_finite(s)) {
                return Err(ScenarioError::invalid(
                    format!("expert[{k}]"),
                    "must be finite",
                ));
            }
        }
        for (i, lane) in self.route.iter().enumerate() {
            if map.get(*lane).is_none() {
                return Err(ScenarioError::invalid(
                    format!("route[{i}]"),
                    format!("unknown {lane}"),
                ));
            }
        }
        for (i, poi) in self.pois.iter().enumerate() {
            let Some(lane) = map.get(poi.lane) else {
                return Err(ScenarioError::invalid(
                    format!("pois[{i}].lane"),
                    format!("unknown {}", poi.lane),
                ));
            };
            if poi.name.trim().is_empty() {
                return Err(ScenarioError::invalid(
                    format!("pois[{i}].name"),
                    "is empty",
                ));
            }
            if !(poi.s.is_finite() && poi.s >= 0.0 && poi.s <= lane.length()) {
                return Err(ScenarioError::invalid(
                    format!("pois[{i}].s"),
                    format!("must lie on the lane, in [0, {:.1}] m", lane.length()),
                ));
            }
        }
        let mut light_ids = std::collections::HashSet::new();
        for (i, light) in self.traffic_lights.iter().enumerate() {
            let path = format!("traffic_lights[{i}]");
            if !light_ids.insert(light.id) {
                return Err(ScenarioError::invalid(
                    format!("{path}.id"),
                    format!("duplicate traffic light id {}", light.id),
                ));
            }
            validate_on_lane(&map, light.lane, light.s, &path)?;
            if light.states.is_empty() {
                return Err(ScenarioError::invalid(
                    format!("{path}.states"),
                    "needs at least 1 state",
                ));
            }
        }
        for (i, line) in self.stop_lines.iter().enumerate() {
            validate_on_lane(&map, line.lane, line.s, &format!("stop_lines[{i}]"))?;
        }
        Ok(())
    }
}

/// Only the version, read before the rest.
#[derive(Deserialize)]
struct VersionProbe {
    version: Option<u32>,
}

fn unsupported_version(v: u32) -> ScenarioError {
    ScenarioError::invalid(
        "version",
        format!(
            "unsupported format version {v}, this build reads version {FORMAT_VERSION} \
             (regenerate or convert the file)"
        ),
    )
}

/// A lane that exists and an arc length on it, for `{path}.lane` and
/// `{path}.s`.
fn validate_on_lane(
    map: &LaneGraph,
    lane: LaneId,
    s: f64,
    path: &str,
) -> Result<(), ScenarioError> {
    let Some(l) = map.get(lane) else {
        return Err(ScenarioError::invalid(
            format!("{path}.lane"),
            format!("unknown {lane}"),
        ));
    };
    if !(s.is_finite() && s >= 0.0 && s <= l.length()) {
        return Err(ScenarioError::invalid(
            format!("{path}.s"),
            format!("must lie on the lane, in [0, {:.1}] m, got {s}", l.length()),
        ));
    }
    Ok(())
}

/// serde_path_to_error writes `?` for a position it cannot name (between
/// the keys of an object, e.g. at a missing comma); report the enclosing
/// value instead, `.` at the top.
fn tidy_path(path: &str) -> String {
    let mut p = path;
    while let Some(rest) = p.strip_suffix(".?") {
        p = rest;
    }
    if p == "?" || p.is_empty() {
        ".".to_string()
    } else {
        p.to_string()
    }
}

fn state_is_finite(s: &AgentState) -> bool {
    s.pose.x.is_finite() && s.pose.y.is_finite() && s.pose.heading.is_finite() && s.v.is_finite()
}

/// Vehicle parameters the bicycle model can integrate: positive sizes,
/// non-negative lags and a steering limit in (0, π/2).
fn validate_vehicle(p: &VehicleParams) -> Result<(), ScenarioError> {
    for (field, value) in [
        ("wheelbase", p.wheelbase),
        ("length", p.length),
        ("width", p.width),
    ] {
        if !(value.is_finite() && value > 0.0) {
            return Err(ScenarioError::invalid(
                format!("ego.vehicle.{field}"),
                format!("must be a positive finite number, got {value}"),
            ));
        }
    }
    if !p.rear_axle_to_center.is_finite() {
        return Err(ScenarioError::invalid(
            "ego.vehicle.rear_axle_to_center",
            "must be finite",
        ));
    }
    for (field, value) in [
        ("accel_time_constant", p.accel_time_constant),
        ("steer_time_constant", p.steer_time_constant),
    ] {
        if !(value.is_finite() && value >= 0.0) {
            return Err(ScenarioError::invalid(
                format!("ego.vehicle.{field}"),
                format!("must be a non-negative finite number, got {value}"),
            ));
        }
    }
    if !(p.max_steer > 0.0 && p.max_steer < std::f64::consts::FRAC_PI_2) {
        return Err(ScenarioError::invalid(
            "ego.vehicle.max_steer",
            format!("must be in (0, π/2) rad, got {}", p.max_steer),
        ));
    }
    Ok(())
}

/// IDM parameters that give finite accelerations.
fn validate_idm(p: &IdmParams, path: &str) -> Result<(), ScenarioError> {
    for (field, value, strict) in [
        ("min_gap", p.min_gap, false),
        ("headway", p.headway, false),
        ("max_accel", p.max_accel, true),
        ("comfortable_decel", p.comfortable_decel, true),
        ("exponent", p.exponent, true),
    ] {
        let ok = value.is_finite() && if strict { value > 0.0 } else { value >= 0.0 };
        if !ok {
            let what = if strict { "positive" } else { "non-negative" };
            return Err(ScenarioError::invalid(
                format!("{path}.{field}"),
                format!("must be a {what} finite number, got {value}"),
            ));
        }
    }
    if let Some(v) = p.target_speed
        && !(v.is_finite() && v >= 0.0)
    {
        return Err(ScenarioError::invalid(
            format!("{path}.target_speed"),
            format!("must be a non-negative finite number, got {v}"),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose;
    use crate::lane_graph::straight_road;

    fn minimal() -> Scenario {
        Scenario {
            version: FORMAT_VERSION,
            name: "t".into(),
            map: straight_road(2, 3.5, 200.0, 20.0),
            ego: EgoSpec {
                initial: EgoState::at(Pose::new(10.0, 0.0, 0.0), 10.0),
                vehicle: VehicleParams::PACIFICA,
            },
            agents: vec![],
            expert: None,
            route: vec![],
            duration: 15.0,
            pois: vec![PointOfInterest {
                name: "pharmacy".into(),
                lane: LaneId(0),
                s: 150.0,
            }],
            traffic_lights: vec![],
            stop_lines: vec![],
            metadata: BTreeMap::new(),
        }
    }

    #[test]
    fn round_trip_through_json() {
        let s = minimal();
        let text = s.to_json_string();
        let back = Scenario::from_json_str(&text).unwrap();
        assert_eq!(back, s);
        assert_eq!(back.to_json_string(), text);
        assert_eq!(back.steps(), 150);
    }

    #[test]
    fn short_centerline_is_reported_with_its_path() {
        let mut v: serde_json::Value = serde_json::from_str(&minimal().to_json_string()).unwrap();
        v["map"]["lanes"][1]["centerline"] = serde_json::json!([[0.0, 0.0]]);
        let err = Scenario::from_json_str(&v.to_string()).unwrap_err();
        assert!(
            err.to_string()
                .starts_with("map.lanes[1].centerline: needs at least 2 points, got 1"),
            "{err}"
        );
    }

    #[test]
    fn semantic_errors_name_the_field() {
        let mut s = minimal();
        s.pois[0].lane = LaneId(7);
        let err = Scenario::from_json_str(&s.to_json_string()).unwrap_err();
        assert_eq!(err.to_string(), "pois[0].lane: unknown lane 7");
        let mut s = minimal();
        s.version = 99;
        let err = Scenario::from_json_str(&s.to_json_string()).unwrap_err();
        assert!(
            err.to_string()
                .starts_with("version: unsupported format version 99")
        );
        let mut s = minimal();
        s.map.lanes[0].left = Some(LaneId(5));
        let err = Scenario::from_json_str(&s.to_json_string()).unwrap_err();
        assert_eq!(err.to_string(), "map: lanes[0].left: unknown lane id 5");
    }

    #[test]
    fn garbage_is_an_error_not_a_panic() {
        for text in ["", "{", "[]", "{\"version\": \"one\"}", "null"] {
            assert!(Scenario::from_json_str(text).is_err(), "{text:?}");
        }
    }
}
