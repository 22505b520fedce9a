//! The scene context a schedule is checked and run against: lane count,
//! ego lane, speed limit, ego speed, points of interest and the horizon.
//! Every fact is optional; the checker skips what it does not know.

use point_sim::{LaneGraph, Scenario, SceneGraph, Vec2};
use serde::Serialize;

/// A point of interest as the checker and interpreter see it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PoiInfo {
    /// Name, as used by `dist_to("...")` and `stop_at`.
    pub name: String,
    /// Index of the lane it is beside, counted from the right.
    pub lane_index: Option<usize>,
    /// World point, for `decelerate(stop_at = ...)`.
    pub world: Option<Vec2>,
}

/// What is known about the scene when a schedule is checked or started.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct Context {
    /// Lanes across the road.
    pub lane_count: Option<usize>,
    /// The ego's lane index (0 = rightmost).
    pub ego_lane: Option<usize>,
    /// Speed limit (m/s).
    pub speed_limit: Option<f64>,
    /// Ego speed at the start (m/s).
    pub ego_speed: Option<f64>,
    /// Scenario horizon (s); durations must lie within it.
    pub horizon: Option<f64>,
    /// Points of interest; `None` = unknown (names are not checked).
    pub pois: Option<Vec<PoiInfo>>,
}

impl Context {
    /// A context that knows nothing: only scene-independent checks run.
    pub fn unknown() -> Context {
        Context::default()
    }

    /// A context for a straight road, as used by tests and examples.
    pub fn road(lane_count: usize, ego_lane: usize, speed_limit: f64, horizon: f64) -> Context {
        Context {
            lane_count: Some(lane_count),
            ego_lane: Some(ego_lane),
            speed_limit: Some(speed_limit),
            ego_speed: None,
            horizon: Some(horizon),
            pois: Some(Vec::new()),
        }
    }

    /// Sets the ego speed.
    pub fn with_ego_speed(mut self, speed: f64) -> Context {
        self.ego_speed = Some(speed);
        self
    }

    /// Adds a point of interest.
    pub fn with_poi(mut self, name: &str, lane_index: usize, world: Option<Vec2>) -> Context {
        self.pois.get_or_insert_with(Vec::new).push(PoiInfo {
            name: name.to_string(),
            lane_index: Some(lane_index),
            world,
        });
        self
    }

    /// The context of the first tick of a run: facts from the scene graph,
    /// POI world points from `pois` where given (the scene graph has only
    /// distances).
    pub fn from_scene(scene: &SceneGraph, horizon: f64) -> Context {
        Context {
            lane_count: (scene.lane_count > 0).then_some(scene.lane_count),
            ego_lane: scene.lane_index(),
            speed_limit: (scene.speed_limit > 0.0).then_some(scene.speed_limit),
            ego_speed: Some(scene.ego.speed),
            horizon: Some(horizon),
            pois: Some(
                scene
                    .pois
                    .iter()
                    .map(|p| PoiInfo {
                        name: p.name.clone(),
                        lane_index: Some(p.lane_index),
                        world: None,
                    })
                    .collect(),
            ),
        }
    }

    /// The context at the start of a scenario: the ego's lane from its box
    /// centre on the map, POI world points from their lane and arc length.
    pub fn from_scenario(scenario: &Scenario, map: &LaneGraph) -> Context {
        let vehicle = &scenario.ego.vehicle;
        let center = scenario.ego.initial.center(vehicle);
        let hit = map
            .lane_at(&center)
            .or_else(|| map.nearest_lane(&center, 5.0));
        let pois = scenario
            .pois
            .iter()
            .map(|p| {
                let lane = map.get(p.lane);
                PoiInfo {
                    name: p.name.clone(),
                    lane_index: lane.map(|_| map.lane_index(p.lane)),
                    world: lane.map(|l| l.centerline.point_at(p.s)),
                }
            })
            .collect();
        Context {
            lane_count: hit.as_ref().map(|h| map.lane_count(h.lane)),
            ego_lane: hit.as_ref().map(|h| map.lane_index(h.lane)),
            speed_limit: hit.as_ref().map(|h| map.lane(h.lane).speed_limit),
            ego_speed: Some(scenario.ego.initial.v),
            horizon: Some(scenario.duration),
            pois: Some(pois),
        }
    }

    /// The named point of interest.
    pub fn poi(&self, name: &str) -> Option<&PoiInfo> {
        self.pois.as_ref()?.iter().find(|p| p.name == name)
    }
}
