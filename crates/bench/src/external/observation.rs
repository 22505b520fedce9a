//! The observation an external simulator hands the [`super::Driver`] each
//! tick: a plain, documented structure (a Python dict in the wheel, JSON
//! anywhere else) that any simulator able to describe its state can fill.
//!
//! Conventions: a right-handed world frame (x forward or east, y left or
//! north, headings counter-clockwise from +x), SI units (m, s, m/s, rad,
//! rad/s). Lanes are polylines with a travel direction; their `left` and
//! `right` name same-direction neighbours in that frame. The point
//! `(x, y)` of the ego is its box centre unless `reference` says
//! `rear_axle`; other vehicles are given at their box centre.

use point_sim::lane_graph::LaneKind;
use point_sim::polyline::Polyline;
use point_sim::scenario::{FORMAT_VERSION, PointOfInterest};
use point_sim::{
    AgentKind, EgoSpec, EgoState, Lane, LaneGraph, LaneId, MapSpec, Pose, Scenario, TrackedAgent,
    Vec2, VehicleParams,
};
use serde::{Deserialize, Serialize};

/// Why an observation cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("observation: {at}: {reason}")]
pub struct ObservationError {
    /// Where in the observation (`lanes[2].centerline`).
    pub at: String,
    /// What is wrong.
    pub reason: String,
}

fn bad(at: impl Into<String>, reason: impl Into<String>) -> ObservationError {
    ObservationError {
        at: at.into(),
        reason: reason.into(),
    }
}

/// Which point of the ego `x, y` give.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reference {
    /// The box centre (most simulators).
    #[default]
    Center,
    /// The rear axle (nuPlan, point's own frame).
    RearAxle,
}

/// The travel direction of a lane's polyline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// The points are in the travel direction.
    #[default]
    Forward,
    /// The points run against it (they are reversed on reading).
    Backward,
}

/// The ego's state and, optionally, its geometry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EgoObservation {
    /// Position x (m).
    pub x: f64,
    /// Position y (m).
    pub y: f64,
    /// Heading (rad, counter-clockwise from +x).
    pub heading: f64,
    /// Speed along the heading (m/s).
    pub speed: f64,
    /// Yaw rate (rad/s); the steering angle is estimated from it.
    #[serde(default)]
    pub yaw_rate: f64,
    /// Which point `x, y` are.
    #[serde(default)]
    pub reference: Reference,
    /// Box length (m); the Pacifica's 5.176 when absent.
    #[serde(default)]
    pub length: Option<f64>,
    /// Box width (m); the Pacifica's 2.297 when absent.
    #[serde(default)]
    pub width: Option<f64>,
    /// Wheelbase of the bicycle model (m); the Pacifica's 3.089 when absent.
    #[serde(default)]
    pub wheelbase: Option<f64>,
    /// Rear axle to box centre (m); the Pacifica's 1.461 when absent.
    #[serde(default)]
    pub rear_axle_to_center: Option<f64>,
}

/// One lane.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LaneObservation {
    /// Identifier, unique among the lanes.
    pub id: u32,
    /// Centre line, at least two points `[x, y]`.
    pub centerline: Vec<[f64; 2]>,
    /// Whether the points run in the travel direction.
    #[serde(default)]
    pub direction: Direction,
    /// Width (m).
    pub width: f64,
    /// Speed limit (m/s).
    pub speed_limit: f64,
    /// Same-direction neighbour on the left.
    #[serde(default)]
    pub left: Option<u32>,
    /// Same-direction neighbour on the right.
    #[serde(default)]
    pub right: Option<u32>,
    /// Lanes that continue this one.
    #[serde(default)]
    pub successors: Vec<u32>,
    /// Lanes this one continues.
    #[serde(default)]
    pub predecessors: Vec<u32>,
}

/// Another vehicle (or road user), at its box centre.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleObservation {
    /// Track id, stable across ticks.
    pub id: u32,
    /// Box centre x (m).
    pub x: f64,
    /// Box centre y (m).
    pub y: f64,
    /// Heading (rad).
    pub heading: f64,
    /// Speed along the heading (m/s).
    pub speed: f64,
    /// Box length (m).
    pub length: f64,
    /// Box width (m).
    pub width: f64,
    /// `vehicle` (default), `truck`, `bus`, `motorcycle`, `cyclist`,
    /// `pedestrian` or `static_object`.
    #[serde(default = "vehicle_kind")]
    pub kind: AgentKind,
}

fn vehicle_kind() -> AgentKind {
    AgentKind::Vehicle
}

/// A named place ("the exit", "the pharmacy") that instructions may name.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlaceObservation {
    /// Name, as instructions and schedules use it.
    pub name: String,
    /// x (m).
    pub x: f64,
    /// y (m).
    pub y: f64,
}

/// Everything the driver sees on one tick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExternalObservation {
    /// Simulation time (s).
    pub time: f64,
    /// The ego.
    pub ego: EgoObservation,
    /// The lanes: required on `reset`; on `step`, absent or empty means
    /// "unchanged".
    #[serde(default)]
    pub lanes: Vec<LaneObservation>,
    /// Other vehicles.
    #[serde(default)]
    pub vehicles: Vec<VehicleObservation>,
    /// Named places.
    #[serde(default)]
    pub places: Vec<PlaceObservation>,
}

fn finite(at: &str, v: f64) -> Result<f64, ObservationError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(bad(at, format!("must be a finite number, got {v}")))
    }
}

fn positive(at: &str, v: f64) -> Result<f64, ObservationError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(bad(at, format!("must be a positive number, got {v}")))
    }
}

impl EgoObservation {
    /// The vehicle parameters: the given geometry over the Pacifica's.
    pub fn vehicle(&self) -> Result<VehicleParams, ObservationError> {
        let p = VehicleParams::PACIFICA;
        let v = VehicleParams {
            length: positive("ego.length", self.length.unwrap_or(p.length))?,
            width: positive("ego.width", self.width.unwrap_or(p.width))?,
            wheelbase: positive("ego.wheelbase", self.wheelbase.unwrap_or(p.wheelbase))?,
            rear_axle_to_center: finite(
                "ego.rear_axle_to_center",
                self.rear_axle_to_center.unwrap_or(p.rear_axle_to_center),
            )?,
            ..p
        };
        Ok(v)
    }

    /// The ego state at the rear axle, with the steering angle of a
    /// bicycle turning at `yaw_rate` (the previous command's below 1 m/s,
    /// where the yaw rate says little), and `accel` and `steer_rate` as
    /// last commanded.
    pub fn state(
        &self,
        vehicle: &VehicleParams,
        last_steer: f64,
        accel: f64,
        steer_rate: f64,
    ) -> Result<EgoState, ObservationError> {
        let x = finite("ego.x", self.x)?;
        let y = finite("ego.y", self.y)?;
        let heading = finite("ego.heading", self.heading)?;
        let speed = finite("ego.speed", self.speed)?;
        let yaw_rate = finite("ego.yaw_rate", self.yaw_rate)?;
        let back = match self.reference {
            Reference::Center => vehicle.rear_axle_to_center,
            Reference::RearAxle => 0.0,
        };
        let pose = Pose::new(x - back * heading.cos(), y - back * heading.sin(), heading);
        let steer = if speed.abs() >= 1.0 {
            (vehicle.wheelbase * yaw_rate / speed).atan()
        } else {
            last_steer
        }
        .clamp(-vehicle.max_steer, vehicle.max_steer);
        Ok(EgoState {
            pose,
            v: speed,
            a: accel,
            steer,
            steer_rate,
        })
    }
}

/// Builds the map of `lanes` (ids kept; lane-index order comes from the
/// `left`/`right` links, counted from the right as everywhere in point).
pub fn map_spec(lanes: &[LaneObservation]) -> Result<MapSpec, ObservationError> {
    if lanes.is_empty() {
        return Err(bad("lanes", "at least one lane is needed"));
    }
    let mut out = Vec::with_capacity(lanes.len());
    for (i, l) in lanes.iter().enumerate() {
        let at = |f: &str| format!("lanes[{i}].{f}");
        let mut points = Vec::with_capacity(l.centerline.len());
        for (k, p) in l.centerline.iter().enumerate() {
            let x = finite(&at(&format!("centerline[{k}][0]")), p[0])?;
            let y = finite(&at(&format!("centerline[{k}][1]")), p[1])?;
            points.push(Vec2::new(x, y));
        }
        if l.direction == Direction::Backward {
            points.reverse();
        }
        // Repeated points (a sampler's duplicate end point) carry no
        // direction: drop them.
        points.dedup_by(|a, b| (*a - *b).norm() < 1e-9);
        let centerline = Polyline::new(points).map_err(|e| bad(at("centerline"), e.to_string()))?;
        out.push(Lane {
            id: LaneId(l.id),
            kind: LaneKind::Lane,
            centerline,
            width: positive(&at("width"), l.width)?,
            boundaries: None,
            speed_limit: positive(&at("speed_limit"), l.speed_limit)?,
            left: l.left.map(LaneId),
            right: l.right.map(LaneId),
            successors: l.successors.iter().copied().map(LaneId).collect(),
            predecessors: l.predecessors.iter().copied().map(LaneId).collect(),
            left_opposite: None,
            merges_into: None,
        });
    }
    Ok(MapSpec {
        lanes: out,
        ..MapSpec::default()
    })
}

/// The agents of one tick.
pub fn agents(vehicles: &[VehicleObservation]) -> Result<Vec<TrackedAgent>, ObservationError> {
    vehicles
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let at = |f: &str| format!("vehicles[{i}].{f}");
            Ok(TrackedAgent {
                id: v.id,
                kind: v.kind,
                pose: Pose::new(
                    finite(&at("x"), v.x)?,
                    finite(&at("y"), v.y)?,
                    finite(&at("heading"), v.heading)?,
                ),
                v: finite(&at("speed"), v.speed)?,
                length: positive(&at("length"), v.length)?,
                width: positive(&at("width"), v.width)?,
            })
        })
        .collect()
}

/// The places as points of interest on the lane nearest to each.
pub fn places(
    places: &[PlaceObservation],
    map: &LaneGraph,
) -> Result<Vec<PointOfInterest>, ObservationError> {
    places
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let at = format!("places[{i}]");
            let point = Vec2::new(finite(&at, p.x)?, finite(&at, p.y)?);
            let pose = Pose::new(point.x, point.y, 0.0);
            let hit = map
                .lane_at(&pose)
                .or_else(|| map.nearest_lane(&pose, 20.0))
                .ok_or_else(|| {
                    bad(
                        &at,
                        format!("`{}` is more than 20 m from every lane", p.name),
                    )
                })?;
            Ok(PointOfInterest {
                name: p.name.clone(),
                lane: hit.lane,
                s: hit.frenet.s,
            })
        })
        .collect()
}

/// The scenario an episode runs in: the map, the ego at reset, the
/// places, and `horizon` seconds to go (the checker's timeout bound).
pub fn scenario(
    spec: MapSpec,
    ego: EgoState,
    vehicle: VehicleParams,
    pois: Vec<PointOfInterest>,
    horizon: f64,
) -> Scenario {
    Scenario {
        version: FORMAT_VERSION,
        name: "external".into(),
        map: spec,
        ego: EgoSpec {
            initial: ego,
            vehicle,
        },
        agents: vec![],
        expert: None,
        route: vec![],
        duration: horizon,
        pois,
        traffic_lights: vec![],
        stop_lines: vec![],
        metadata: Default::default(),
    }
}
