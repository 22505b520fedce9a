//! Hand-built scene graphs and contexts for the tests.
#![allow(dead_code)]

use point_schedule_dsl::Context;
use point_sim::AgentKind;
use point_sim::LaneId;
use point_sim::frenet::Frenet;
use point_sim::scene_graph::{EgoFacts, LaneView, PoiView, SceneGraph, VehicleRelation};
use std::path::PathBuf;

/// The repository's `data/schedules` folder.
pub fn schedules_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/schedules")
}

/// The context each example schedule is written for.
pub fn example_context(name: &str) -> Context {
    match name {
        "overtake" => Context::road(2, 0, 30.0, 15.0).with_ego_speed(20.0),
        "pull_over" => Context::road(3, 2, 20.0, 20.0)
            .with_ego_speed(15.0)
            .with_poi("pharmacy", 0, Some(point_sim::Vec2::new(120.0, 0.0))),
        "gap_change_right" => Context::road(2, 1, 30.0, 15.0),
        "late" => Context::road(2, 0, 30.0, 20.0).with_ego_speed(20.0),
        "let_pass" => Context::road(2, 1, 30.0, 15.0).with_ego_speed(22.0),
        other => panic!("no context for example {other}"),
    }
}

/// The five example names.
pub const EXAMPLES: [&str; 5] = [
    "overtake",
    "pull_over",
    "gap_change_right",
    "late",
    "let_pass",
];

/// A vehicle `gap` m away with the given speed, relative to an ego at
/// `ego_speed`; `front` says whether it leads.
pub fn vehicle(id: u32, gap: f64, speed: f64, ego_speed: f64, front: bool) -> VehicleRelation {
    let (closing, follower) = if front {
        (ego_speed - speed, ego_speed)
    } else {
        (speed - ego_speed, speed)
    };
    VehicleRelation {
        id,
        kind: AgentKind::Vehicle,
        gap,
        speed,
        rel_speed: speed - ego_speed,
        ttc: (closing > 1e-6).then(|| gap.max(0.0) / closing),
        headway: (follower > 0.1).then(|| gap.max(0.0) / follower),
        length: 4.5,
    }
}

fn view(index: usize) -> LaneView {
    LaneView {
        lane: LaneId(index as u32),
        index,
        lead: None,
        rear: None,
        speed_limit: 30.0,
    }
}

/// A scene at step `step` (t = step / 10 s) with the ego in `lane` of
/// `lanes` at `speed`, no traffic.
pub fn scene(step: u32, lane: usize, lanes: usize, speed: f64) -> SceneGraph {
    SceneGraph {
        step,
        time: step as f64 * 0.1,
        ego: EgoFacts {
            speed,
            accel: 0.0,
            frenet: Frenet {
                s: 0.0,
                d: 0.0,
                heading_error: 0.0,
            },
            fully_in_lane: true,
        },
        current: Some(view(lane)),
        left: (lane + 1 < lanes).then(|| view(lane + 1)),
        right: (lane > 0).then(|| view(lane - 1)),
        lane_count: lanes,
        speed_limit: 30.0,
        dist_to_lane_end: 1000.0,
        pois: Vec::<PoiView>::new(),
    }
}
