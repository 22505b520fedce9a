//! The scene description of hand-built scene graphs, checked word for word.

use point_llm_client::scene_text::describe_scene;
use point_sim::AgentKind;
use point_sim::frenet::Frenet;
use point_sim::lane_graph::LaneId;
use point_sim::scene_graph::{EgoFacts, LaneView, PoiView, SceneGraph, VehicleRelation};

fn lane(index: usize) -> LaneView {
    LaneView {
        lane: LaneId(index as u32),
        index,
        lead: None,
        rear: None,
        speed_limit: 27.78,
    }
}

fn vehicle(kind: AgentKind, gap: f64, speed: f64, ttc: Option<f64>) -> Option<VehicleRelation> {
    Some(VehicleRelation {
        id: 7,
        kind,
        gap,
        speed,
        rel_speed: 0.0,
        ttc,
        headway: None,
        length: 4.5,
    })
}

fn scene(current: Option<LaneView>, left: Option<LaneView>, right: Option<LaneView>) -> SceneGraph {
    SceneGraph {
        step: 0,
        time: 0.0,
        ego: EgoFacts {
            speed: 20.0,
            accel: 0.0,
            frenet: Frenet {
                s: 50.0,
                d: 0.0,
                heading_error: 0.0,
            },
            fully_in_lane: true,
        },
        current,
        left,
        right,
        lane_count: 3,
        speed_limit: 27.78,
        dist_to_lane_end: 500.0,
        pois: vec![],
    }
}

#[test]
fn middle_lane_with_truck_ahead_and_poi() {
    // Ego at 20 m/s behind a truck at 15 m/s, 30 m ahead: closing at 5 m/s, 6 s to contact.
    let mut current = lane(1);
    current.lead = vehicle(AgentKind::Truck, 30.0, 15.0, Some(6.0));
    let mut left = lane(2);
    left.rear = vehicle(AgentKind::Vehicle, 12.04, 25.0, Some(2.408));
    let mut right = lane(0);
    right.lead = vehicle(AgentKind::Vehicle, -1.5, 20.0, None);
    let mut graph = scene(Some(current), Some(left), Some(right));
    graph.pois = vec![
        PoiView {
            name: "coffee shop".into(),
            distance: -40.0,
            lane_index: 0,
        },
        PoiView {
            name: "pharmacy".into(),
            distance: 150.4,
            lane_index: 0,
        },
        PoiView {
            name: "bus stop".into(),
            distance: 320.0,
            lane_index: 0,
        },
    ];
    assert_eq!(
        describe_scene(&graph),
        "Road: 3 lanes, counted from the right (lane 0 = rightmost): you are in lane 1 (middle).\n\
         Speed: you drive at 20.0 m/s (72 km/h); the speed limit is 27.8 m/s (100 km/h).\n\
         Your lane (lane 1): ahead, a truck 30.0 m away at 15.0 m/s (you are closing in, 6.0 s to contact); behind, nothing within 200 m.\n\
         Left lane (lane 2): ahead, nothing within 200 m; behind, a car 12.0 m away at 25.0 m/s (it is closing in, 2.4 s to contact).\n\
         Right lane (lane 0): ahead, a car alongside you (overlapping by 1.5 m) at 20.0 m/s; behind, nothing within 200 m.\n\
         Points of interest ahead: pharmacy in 150 m (beside lane 0); bus stop in 320 m (beside lane 0)."
    );
}

#[test]
fn rightmost_lane_of_two_says_there_is_no_right_lane() {
    let mut current = lane(0);
    current.rear = vehicle(AgentKind::Cyclist, 8.0, 5.0, None);
    let mut graph = scene(Some(current), Some(lane(1)), None);
    graph.lane_count = 2;
    graph.ego.speed = 0.0;
    assert_eq!(
        describe_scene(&graph),
        "Road: 2 lanes, counted from the right (lane 0 = rightmost): you are in lane 0 (rightmost).\n\
         Speed: you drive at 0.0 m/s (0 km/h); the speed limit is 27.8 m/s (100 km/h).\n\
         Your lane (lane 0): ahead, nothing within 200 m; behind, a cyclist 8.0 m away at 5.0 m/s.\n\
         Left lane (lane 1): ahead, nothing within 200 m; behind, nothing within 200 m.\n\
         Right lane: none (you are in the rightmost lane).\n\
         Points of interest ahead: none."
    );
}

#[test]
fn off_the_map_has_no_lane_lines() {
    let mut graph = scene(None, None, None);
    graph.lane_count = 0;
    assert_eq!(
        describe_scene(&graph),
        "Road: you are off the mapped road.\n\
         Speed: you drive at 20.0 m/s (72 km/h); the speed limit is 27.8 m/s (100 km/h).\n\
         Points of interest ahead: none."
    );
}

#[test]
fn same_graph_same_text() {
    let mut current = lane(1);
    current.lead = vehicle(AgentKind::Truck, 30.0, 15.0, Some(6.0));
    let graph = scene(Some(current), Some(lane(2)), Some(lane(0)));
    assert_eq!(describe_scene(&graph), describe_scene(&graph.clone()));
}
