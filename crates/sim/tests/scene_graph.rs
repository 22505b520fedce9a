//! The per-tick scene graph on hand-built scenes, checked against
//! hand-computed gaps, relative speeds, TTCs, headways, lane facts and
//! along-route POI distances.
//!
//! Geometry used throughout: a straight three-lane road along +x, lanes
//! 3.5 m wide, lane 0 (rightmost) centred at y = 0, lane 1 at y = 3.5,
//! lane 2 at y = 7. The ego's rear axle is at x = 100, so its box centre is
//! at x = 101.461 and its half length is 5.176 / 2 = 2.588 m.

use point_sim::agent::TrackedAgent;
use point_sim::lane_graph::{road_from_reference, straight_road};
use point_sim::polyline::Polyline;
use point_sim::{
    AgentKind, EgoState, LaneGraph, LaneId, LaneSlot, MapSpec, Observation, PointOfInterest, Pose,
    SceneGraph, Side, Vec2, VehicleParams,
};

const EGO: VehicleParams = VehicleParams::PACIFICA;
const EGO_CENTER_X: f64 = 101.461;
const EGO_HALF: f64 = 2.588;

fn car(id: u32, x: f64, y: f64, heading: f64, v: f64, length: f64) -> TrackedAgent {
    TrackedAgent {
        id,
        kind: AgentKind::Vehicle,
        pose: Pose::new(x, y, heading),
        v,
        length,
        width: 1.9,
    }
}

fn obs(ego: EgoState, agents: Vec<TrackedAgent>) -> Observation {
    Observation {
        step: 7,
        time: 0.7,
        ego,
        agents,
    }
}

fn ego_at(y: f64, v: f64) -> EgoState {
    EgoState::at(Pose::new(100.0, y, 0.0), v)
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

fn three_lanes() -> LaneGraph {
    LaneGraph::new(straight_road(3, 3.5, 300.0, 15.0)).unwrap()
}

#[test]
fn lead_and_rear_per_lane_with_hand_computed_gaps() {
    let map = three_lanes();
    let agents = vec![
        // Current lane (1): lead at 130, a further car at 160, rear at 80
        // (heading 0.2 rad off the lane), an oncoming car at 120.
        car(1, 130.0, 3.5, 0.0, 8.0, 4.8),
        car(2, 160.0, 3.5, 0.0, 8.0, 4.8),
        car(3, 80.0, 3.6, 0.2, 12.0, 4.5),
        car(4, 120.0, 3.5, std::f64::consts::PI, 10.0, 4.5),
        // Right lane (0): lead at the ego's speed.
        car(5, 110.0, 0.2, 0.0, 10.0, 4.5),
        // Left lane (2): alongside, and a fast rear car.
        car(6, 103.0, 7.0, 0.0, 10.0, 4.5),
        car(7, 60.0, 6.8, 0.0, 15.0, 4.5),
        // Beyond the left lane: ignored.
        car(8, 110.0, 9.5, 0.0, 10.0, 4.5),
    ];
    let sg = SceneGraph::build(&map, &EGO, &obs(ego_at(3.5, 10.0), agents), &[]);
    assert_eq!((sg.step, sg.time), (7, 0.7));
    assert!(close(sg.ego.frenet.s, EGO_CENTER_X));
    assert!(close(sg.ego.frenet.d, 0.0));

    // Lead, lane 1: gap = 130 − 101.461 − 2.588 − 2.4 = 23.551 m, closing
    // at 2 m/s: TTC 11.7755 s, headway 23.551 / 10 = 2.3551 s.
    let lead = sg.vehicle(LaneSlot::Current, Side::Front).unwrap();
    assert_eq!(lead.id, 1);
    assert!(close(lead.gap, 23.551), "{}", lead.gap);
    assert!(close(lead.gap, 130.0 - EGO_CENTER_X - EGO_HALF - 2.4));
    assert!(close(lead.speed, 8.0) && close(lead.rel_speed, -2.0));
    assert!(close(lead.ttc.unwrap(), 11.7755));
    assert!(close(lead.headway.unwrap(), 2.3551));
    assert!(close(sg.gap(LaneSlot::Current, Side::Front), 23.551));

    // Rear, lane 1: gap = 101.461 − 80 − 2.588 − 2.25 = 16.623 m; its speed
    // along the lane is 12·cos 0.2 = 11.7608 m/s, closing at 1.7608 m/s.
    let rear = sg.vehicle(LaneSlot::Current, Side::Rear).unwrap();
    assert_eq!(rear.id, 3);
    assert!(close(rear.gap, 16.623), "{}", rear.gap);
    let along = 12.0 * 0.2f64.cos();
    assert!(close(rear.speed, along) && close(rear.rel_speed, along - 10.0));
    assert!(close(rear.ttc.unwrap(), 16.623 / (along - 10.0)));
    assert!(close(rear.headway.unwrap(), 16.623 / along));

    // Right lane (0): same speed, so no TTC; gap 110 − 101.461 − 4.838.
    let right = sg.lane(LaneSlot::Right).unwrap();
    assert_eq!((right.lane, right.index), (LaneId(0), 0));
    let r = right.lead.unwrap();
    assert_eq!(r.id, 5);
    assert!(close(r.gap, 3.701), "{}", r.gap);
    assert!(close(r.rel_speed, 0.0) && r.ttc.is_none());
    assert!(close(r.headway.unwrap(), 0.3701));
    assert!(right.rear.is_none());
    assert_eq!(sg.gap(LaneSlot::Right, Side::Rear), f64::INFINITY);

    // Left lane (2): the car alongside (centre 1.539 m ahead) is the lead
    // with a negative gap, 1.539 − 2.588 − 2.25 = −3.299 m.
    let left = sg.lane(LaneSlot::Left).unwrap();
    assert_eq!((left.lane, left.index), (LaneId(2), 2));
    let alongside = left.lead.unwrap();
    assert_eq!(alongside.id, 6);
    assert!(close(alongside.gap, -3.299), "{}", alongside.gap);
    assert!(alongside.ttc.is_none(), "same speed is not closing");
    assert_eq!(alongside.headway, Some(0.0));
    let fast = left.rear.unwrap();
    assert_eq!(fast.id, 7);
    assert!(close(fast.gap, 36.623));
    assert!(close(fast.ttc.unwrap(), 36.623 / 5.0));
    assert!(close(fast.headway.unwrap(), 36.623 / 15.0));

    // Lane facts.
    assert_eq!(sg.lane_index(), Some(1));
    assert_eq!(sg.lane_count, 3);
    assert!(sg.lane_exists(LaneSlot::Left) && sg.lane_exists(LaneSlot::Right));
    assert_eq!(sg.speed_limit, 15.0);
    assert!(close(sg.dist_to_lane_end, 300.0 - EGO_CENTER_X));
    assert!(sg.ego.fully_in_lane);
}

#[test]
fn ttc_closing_on_a_slower_lead_and_no_headway_when_stopped() {
    let map = three_lanes();
    // Ego stopped, lead reversing towards it at 1 m/s: closing 1 m/s, but a
    // stopped follower has no headway.
    let agents = vec![car(1, 120.0, 3.5, 0.0, -1.0, 4.0)];
    let sg = SceneGraph::build(&map, &EGO, &obs(ego_at(3.5, 0.0), agents), &[]);
    let lead = sg.vehicle(LaneSlot::Current, Side::Front).unwrap();
    let gap = 120.0 - EGO_CENTER_X - EGO_HALF - 2.0;
    assert!(close(lead.gap, gap));
    assert!(close(lead.ttc.unwrap(), gap / 1.0));
    assert!(lead.headway.is_none());
    // A lead pulling away: not closing.
    let agents = vec![car(1, 120.0, 3.5, 0.0, 14.0, 4.0)];
    let sg = SceneGraph::build(&map, &EGO, &obs(ego_at(3.5, 10.0), agents), &[]);
    let lead = sg.vehicle(LaneSlot::Current, Side::Front).unwrap();
    assert!(lead.ttc.is_none() && close(lead.rel_speed, 4.0));
}

#[test]
fn lane_index_and_existence_at_the_road_edges() {
    let map = three_lanes();
    let right = SceneGraph::build(&map, &EGO, &obs(ego_at(0.0, 5.0), vec![]), &[]);
    assert_eq!(right.lane_index(), Some(0));
    assert_eq!(right.lane_count, 3);
    assert!(!right.lane_exists(LaneSlot::Right) && right.lane_exists(LaneSlot::Left));
    assert_eq!(right.lane(LaneSlot::Left).unwrap().index, 1);
    assert_eq!(right.gap(LaneSlot::Right, Side::Front), f64::INFINITY);
    assert!(right.vehicle(LaneSlot::Right, Side::Rear).is_none());

    let left = SceneGraph::build(&map, &EGO, &obs(ego_at(7.0, 5.0), vec![]), &[]);
    assert_eq!(left.lane_index(), Some(2));
    assert!(left.lane_exists(LaneSlot::Right) && !left.lane_exists(LaneSlot::Left));
    assert_eq!(left.lane(LaneSlot::Right).unwrap().index, 1);

    let single = LaneGraph::new(straight_road(1, 3.5, 300.0, 15.0)).unwrap();
    let one = SceneGraph::build(&single, &EGO, &obs(ego_at(0.0, 5.0), vec![]), &[]);
    assert_eq!((one.lane_index(), one.lane_count), (Some(0), 1));
    assert!(!one.lane_exists(LaneSlot::Left) && !one.lane_exists(LaneSlot::Right));
}

#[test]
fn fully_in_lane_is_false_while_straddling() {
    let map = three_lanes();
    // 1 m left of the centre: the left corners reach 4.5 + 1.1485 = 5.6485,
    // past the lane edge at 5.25.
    let sg = SceneGraph::build(&map, &EGO, &obs(ego_at(4.5, 5.0), vec![]), &[]);
    assert_eq!(sg.lane_index(), Some(1));
    assert!(close(sg.ego.frenet.d, 1.0));
    assert!(!sg.ego.fully_in_lane);
    // 0.4 m off still fits: 3.9 + 1.1485 = 5.0485 < 5.25.
    let sg = SceneGraph::build(&map, &EGO, &obs(ego_at(3.9, 5.0), vec![]), &[]);
    assert!(sg.ego.fully_in_lane);
    // On the lane line itself.
    let sg = SceneGraph::build(&map, &EGO, &obs(ego_at(5.25, 5.0), vec![]), &[]);
    assert!(!sg.ego.fully_in_lane);
    // Heading askew by 0.3 rad in the lane centre: the front-left corner is
    // 1.461·sin 0.3 + 2.588·sin 0.3 + 1.1485·cos 0.3 ≈ 2.29 m left > 1.75.
    let mut e = ego_at(3.5, 5.0);
    e.pose.heading = 0.3;
    let sg = SceneGraph::build(&map, &EGO, &obs(e, vec![]), &[]);
    assert!(!sg.ego.fully_in_lane);
}

#[test]
fn off_map_ego_has_no_lanes() {
    let map = three_lanes();
    let agents = vec![car(1, 130.0, 3.5, 0.0, 8.0, 4.8)];
    let pois = [PointOfInterest {
        name: "pharmacy".into(),
        lane: LaneId(0),
        s: 250.0,
    }];
    let sg = SceneGraph::build(&map, &EGO, &obs(ego_at(40.0, 6.0), agents), &pois);
    assert!(sg.current.is_none() && sg.left.is_none() && sg.right.is_none());
    assert_eq!(sg.lane_index(), None);
    assert_eq!(sg.lane_count, 0);
    for slot in [LaneSlot::Current, LaneSlot::Left, LaneSlot::Right] {
        assert!(!sg.lane_exists(slot));
        assert_eq!(sg.gap(slot, Side::Front), f64::INFINITY);
    }
    assert_eq!(sg.dist_to("pharmacy"), None);
    assert!(!sg.ego.fully_in_lane);
    assert_eq!(sg.ego.speed, 6.0);
    // Slightly off the right edge (centre 1.25 m outside lane 0): still
    // related to the nearest lane, but not in it.
    let sg = SceneGraph::build(&map, &EGO, &obs(ego_at(-3.0, 6.0), vec![]), &[]);
    assert_eq!(sg.lane_index(), Some(0));
    assert!(close(sg.ego.frenet.d, -3.0));
    assert!(!sg.ego.fully_in_lane);
}

/// Two road sections of three lanes: x ∈ [0, 300] (lanes 0–2) and
/// x ∈ [300, 500] (lanes 3–5), joined lane to lane.
fn two_sections() -> MapSpec {
    let mut a = straight_road(3, 3.5, 300.0, 15.0);
    let reference = Polyline::straight(Vec2::new(300.0, 0.0), Vec2::new(500.0, 0.0)).unwrap();
    let b = road_from_reference(&reference, 3, 3.5, 25.0);
    join(&mut a, b);
    a
}

/// Appends `b` to `a`, renumbering `b`'s lanes after `a`'s and linking
/// lane i of `a` to lane i of `b`.
fn join(a: &mut MapSpec, mut b: MapSpec) {
    let n = a.lanes.len() as u32;
    for (i, lane) in b.lanes.iter_mut().enumerate() {
        lane.id = LaneId(lane.id.0 + n);
        lane.left = lane.left.map(|l| LaneId(l.0 + n));
        lane.right = lane.right.map(|l| LaneId(l.0 + n));
        lane.predecessors = vec![LaneId(i as u32)];
        a.lanes[i].successors = vec![lane.id];
    }
    a.lanes.extend(b.lanes);
}

#[test]
fn dist_to_lane_end_follows_unique_successors() {
    let map = LaneGraph::new(two_sections()).unwrap();
    let sg = SceneGraph::build(&map, &EGO, &obs(ego_at(3.5, 10.0), vec![]), &[]);
    // 300 − 101.461 on lane 1, plus the 200 m of lane 4.
    assert!(
        close(sg.dist_to_lane_end, 398.539),
        "{}",
        sg.dist_to_lane_end
    );
    assert_eq!(sg.speed_limit, 15.0);
    // With two successors the lane ends where the choice is made.
    let mut spec = two_sections();
    spec.lanes[1].successors = vec![LaneId(4), LaneId(5)];
    spec.lanes[5].predecessors.push(LaneId(1));
    let map = LaneGraph::new(spec).unwrap();
    let sg = SceneGraph::build(&map, &EGO, &obs(ego_at(3.5, 10.0), vec![]), &[]);
    assert!(close(sg.dist_to_lane_end, 198.539));
    // A lead on the next section is still seen along the lane.
    let map = LaneGraph::new(two_sections()).unwrap();
    let agents = vec![car(1, 301.0, 3.5, 0.0, 10.0, 4.0)];
    let sg = SceneGraph::build(&map, &EGO, &obs(ego_at(3.5, 10.0), agents), &[]);
    let lead = sg.vehicle(LaneSlot::Current, Side::Front).unwrap();
    assert!(close(lead.gap, 301.0 - EGO_CENTER_X - EGO_HALF - 2.0));
    // Beyond the 200 m range (centre 208.5 m ahead) it is not a lead.
    let agents = vec![car(1, 310.0, 3.5, 0.0, 10.0, 4.0)];
    let sg = SceneGraph::build(&map, &EGO, &obs(ego_at(3.5, 10.0), agents), &[]);
    assert!(sg.vehicle(LaneSlot::Current, Side::Front).is_none());
}

#[test]
fn pois_report_along_route_distance_nearest_first() {
    let map = LaneGraph::new(two_sections()).unwrap();
    let pois = [
        PointOfInterest {
            name: "bus stop".into(),
            lane: LaneId(3),
            s: 50.0,
        },
        PointOfInterest {
            name: "pharmacy".into(),
            lane: LaneId(0),
            s: 250.0,
        },
        PointOfInterest {
            name: "cafe".into(),
            lane: LaneId(0),
            s: 20.0,
        },
    ];
    let sg = SceneGraph::build(&map, &EGO, &obs(ego_at(3.5, 10.0), vec![]), &pois);
    assert!(close(sg.dist_to("pharmacy").unwrap(), 148.539));
    assert!(close(sg.dist_to("cafe").unwrap(), -81.461));
    assert!(close(sg.dist_to("bus stop").unwrap(), 248.539));
    assert_eq!(sg.dist_to("bakery"), None);
    let names: Vec<&str> = sg.pois.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["cafe", "pharmacy", "bus stop"]);
    assert!(sg.pois.iter().all(|p| p.lane_index == 0));
}

#[test]
fn poi_distance_is_measured_along_a_curving_road() {
    // Section B turns left on a quarter circle of radius 60 m (rightmost
    // lane); lane 4 (middle) has radius 56.5 m. A POI on lane 3 at s = 60
    // (1 rad into the curve) is 198.539 m + 56.5·1 rad = 255.039 m ahead of
    // the ego along its lane; straight-line projection would say ≈ 249.
    let mut spec = straight_road(3, 3.5, 300.0, 15.0);
    let reference = Polyline::new(
        (0..=180)
            .map(|k| {
                let t = std::f64::consts::FRAC_PI_2 * k as f64 / 180.0;
                Vec2::new(300.0 + 60.0 * t.sin(), 60.0 * (1.0 - t.cos()))
            })
            .collect(),
    )
    .unwrap();
    join(&mut spec, road_from_reference(&reference, 3, 3.5, 15.0));
    let map = LaneGraph::new(spec).unwrap();
    let pois = [
        PointOfInterest {
            name: "pharmacy".into(),
            lane: LaneId(3),
            s: 60.0,
        },
        // Behind, through the predecessor: seen from the curve.
        PointOfInterest {
            name: "cafe".into(),
            lane: LaneId(0),
            s: 280.0,
        },
    ];
    let sg = SceneGraph::build(&map, &EGO, &obs(ego_at(3.5, 10.0), vec![]), &pois);
    let d = sg.dist_to("pharmacy").unwrap();
    assert!((d - 255.039).abs() < 0.05, "{d}");
    // From inside the curve, 20 m along lane 4 (angle 20/56.5 rad): the
    // cafe is 20 m of lane 4 plus 20 m of lane 1 behind.
    let lane4 = map.lane(LaneId(4));
    let c = lane4.centerline.pose_at(20.0);
    let rear_axle = c.advanced(-EGO.rear_axle_to_center);
    let e = EgoState::at(rear_axle, 10.0);
    let sg = SceneGraph::build(&map, &EGO, &obs(e, vec![]), &pois);
    assert_eq!(sg.current.as_ref().unwrap().lane, LaneId(4));
    let back = sg.dist_to("cafe").unwrap();
    assert!((back + 40.0).abs() < 0.05, "{back}");
    let ahead = sg.dist_to("pharmacy").unwrap();
    assert!((ahead - (56.5 - 20.0)).abs() < 0.05, "{ahead}");
}
