//! Every criterion on hand-built histories, just inside and just outside
//! each tolerance. The road is `straight_road(3, 3.5, 1000, 20)`: lane ℓ's
//! centerline is y = 3.5 ℓ along +x, lane ids equal lane indices. Ticks
//! are 0.1 s; tick i is at t = 0.1 i. Histories are given by the box
//! centre (the Pacifica's rear axle is 1.461 m behind it; its bumpers are
//! 5.176 / 2 = 2.588 m ahead of and behind it).

use super::*;
use point_schedule_dsl::intent::Intent;
use point_schedule_dsl::label::{RoadContext, expand};
use point_sim::lane_graph::straight_road;
use point_sim::{AgentKind, EgoState, LaneId, Observation, Pose, TrackedAgent};

const HALF: f64 = 5.176 / 2.0;

/// One tick: box centre (x, y), heading, speed, agents.
#[derive(Clone)]
struct Tick {
    x: f64,
    y: f64,
    h: f64,
    v: f64,
    agents: Vec<TrackedAgent>,
}

fn tick(x: f64, y: f64, v: f64) -> Tick {
    Tick {
        x,
        y,
        h: 0.0,
        v,
        agents: vec![],
    }
}

/// `n` ticks at a fixed centre and speed.
fn hold(n: usize, x: f64, y: f64, v: f64) -> Vec<Tick> {
    vec![tick(x, y, v); n]
}

fn history(ticks: &[Tick]) -> History {
    let p = VehicleParams::PACIFICA;
    History {
        dt: 0.1,
        vehicle: p,
        observations: ticks
            .iter()
            .enumerate()
            .map(|(i, t)| Observation {
                step: i as u32,
                time: i as f64 * 0.1,
                ego: EgoState::at(
                    Pose::new(
                        t.x - p.rear_axle_to_center * t.h.cos(),
                        t.y - p.rear_axle_to_center * t.h.sin(),
                        t.h,
                    ),
                    t.v,
                ),
                agents: t.agents.clone(),
            })
            .collect(),
        commands: vec![],
    }
}

fn map() -> LaneGraph {
    LaneGraph::new(straight_road(3, 3.5, 1000.0, 20.0)).unwrap()
}

fn pharmacy() -> PointOfInterest {
    PointOfInterest {
        name: "pharmacy".into(),
        lane: LaneId(0),
        s: 100.0,
    }
}

fn ctx<'a>(map: &'a LaneGraph, pois: &'a [PointOfInterest], start_lane: usize) -> EvalContext<'a> {
    EvalContext {
        map,
        vehicle: &VehicleParams::PACIFICA,
        pois,
        overtake_agent: Some(7),
        start_lane,
        time_budget: None,
        thresholds: Thresholds::default(),
    }
}

fn judge(ticks: &[Tick], start_lane: usize, expected: &[Expected]) -> Realization {
    let m = map();
    let pois = [pharmacy()];
    evaluate(
        &history(ticks),
        &ctx(&m, &pois, start_lane),
        expected,
        Safety::default(),
    )
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

/// 2 s (ticks 0–19) in lane 0 at 10 m/s, then `n` ticks at lane 1's
/// centre plus `dy`, heading `h`.
fn change_left(n: usize, dy: f64, h: f64) -> Vec<Tick> {
    let mut t: Vec<Tick> = (0..20).map(|i| tick(i as f64, 0.0, 10.0)).collect();
    t.extend((20..20 + n).map(|i| Tick {
        h,
        ..tick(i as f64, 3.5 + dy, 10.0)
    }));
    t
}

#[test]
fn a_lane_change_settles_within_half_a_metre_and_holds_one_second() {
    let e = [Expected::ChangeLane { to_lane: 1 }];
    // In lane 1 from tick 20 (t = 2.0): ticks 20..=30 span 1.0 s, so it
    // completes at t = 3.0.
    let r = judge(&change_left(11, 0.0, 0.0), 0, &e);
    assert!(r.realized, "{r:?}");
    assert!(close(r.completion_times[0], 3.0), "{r:?}");
    assert_eq!(r.start_times, vec![0.0]);
    assert_eq!(r.time_to_realize, Some(r.completion_times[0]));
    // Ticks 20..=29 span 0.9 s: not yet.
    let r = judge(&change_left(10, 0.0, 0.0), 0, &e);
    assert_eq!(r.completed, 0);
    assert_eq!(
        r.failure,
        Some(FailureCause::NotCompleted {
            step: 0,
            behaviour: "change_lane".into()
        })
    );
    // 0.45 m off the centerline counts, 0.55 m does not.
    assert!(judge(&change_left(15, 0.45, 0.0), 0, &e).realized);
    assert!(!judge(&change_left(15, 0.55, 0.0), 0, &e).realized);
    // Heading error 0.09 rad counts, 0.11 rad does not (the centre stays
    // on the centerline: only the heading differs).
    assert!(judge(&change_left(15, 0.0, 0.09), 0, &e).realized);
    assert!(!judge(&change_left(15, 0.0, 0.11), 0, &e).realized);
}

#[test]
fn a_change_to_a_lane_that_does_not_exist_fails() {
    // Lane 3 on a 3-lane road: no such lane, however the ego drives.
    let r = judge(
        &hold(30, 0.0, 7.0, 10.0),
        2,
        &[Expected::ChangeLane { to_lane: 3 }],
    );
    assert_eq!(
        r.failure,
        Some(FailureCause::NoSuchLane { step: 0, lane: 3 })
    );
    // A "change" into the lane the ego is already in (what a right change
    // from lane 0 became with saturating_sub) is no change: it fails.
    let r = judge(
        &hold(30, 0.0, 0.0, 10.0),
        0,
        &[Expected::ChangeLane { to_lane: 0 }],
    );
    assert_eq!(
        r.failure,
        Some(FailureCause::NoSuchLane { step: 0, lane: 0 })
    );
}

/// 1 s at 10 m/s, then `n` ticks at speed `v`.
fn speed_run(n: usize, v: f64) -> Vec<Tick> {
    let mut t = hold(10, 0.0, 0.0, 10.0);
    t.extend(hold(n, 0.0, 0.0, v));
    t
}

#[test]
fn a_target_speed_is_reached_within_1_5_mps_and_held_two_seconds() {
    let e = [Expected::SpeedTo { target: 20.0 }];
    // At 21.45 m/s (1.45 off) from tick 10: ticks 10..=30 span 2.0 s, so it
    // completes at t = 3.0.
    let r = judge(&speed_run(21, 21.45), 0, &e);
    assert!(r.realized, "{r:?}");
    assert!(close(r.completion_times[0], 3.0));
    // 1.55 m/s off never counts.
    assert!(!judge(&speed_run(40, 21.55), 0, &e).realized);
    assert!(!judge(&speed_run(40, 18.45), 0, &e).realized);
    // Held 1.9 s (ticks 10..=29) is not enough.
    assert_eq!(judge(&speed_run(20, 20.0), 0, &e).completed, 0);
    // A stated speed is not "changed by 2 m/s": 97 → 90 km/h is not 30 km/h.
    assert!(
        !judge(
            &speed_run(40, 25.0),
            0,
            &[Expected::SpeedTo { target: 8.33 }]
        )
        .realized
    );
}

#[test]
fn a_relative_change_needs_2_5_mps_held_two_seconds() {
    // Start speed 10 m/s (tick 0).
    assert!(judge(&speed_run(21, 12.5), 0, &[Expected::SpeedUp]).realized);
    assert!(!judge(&speed_run(40, 12.4), 0, &[Expected::SpeedUp]).realized);
    assert!(judge(&speed_run(21, 7.5), 0, &[Expected::SlowDown]).realized);
    assert!(!judge(&speed_run(40, 7.6), 0, &[Expected::SlowDown]).realized);
    // A passing fluctuation: +3 m/s for 1.9 s, then back to 10 m/s.
    let mut t = speed_run(20, 13.0);
    t.extend(hold(30, 0.0, 0.0, 10.0));
    assert!(!judge(&t, 0, &[Expected::SpeedUp]).realized);
    // From 2 m/s no 2.5 m/s drop exists: a stop (0.2 < 0.3 m/s) counts.
    let mut t = hold(10, 0.0, 0.0, 2.0);
    t.extend(hold(21, 0.0, 0.0, 0.2));
    assert!(judge(&t, 0, &[Expected::SlowDown]).realized);
}

#[test]
fn keep_lane_holds_five_seconds_and_persists_to_the_end() {
    let e = [Expected::KeepLane {
        lane: 0,
        target_speed: None,
    }];
    let drive =
        |n: usize, v: f64| -> Vec<Tick> { (0..n).map(|i| tick(i as f64, 0.0, v)).collect() };
    // Ticks 0..=50 span 5.0 s: completes at t = 5.0; 0..=49 (4.9 s) does not.
    let r = judge(&drive(51, 10.0), 0, &e);
    assert!(r.realized && close(r.completion_times[0], 5.0), "{r:?}");
    assert_eq!(judge(&drive(50, 10.0), 0, &e).completed, 0);
    // With a stated speed of 20 m/s: 21.45 counts, 21.55 does not.
    let at = [Expected::KeepLane {
        lane: 0,
        target_speed: Some(20.0),
    }];
    assert!(judge(&drive(60, 21.45), 0, &at).realized);
    assert!(!judge(&drive(60, 21.55), 0, &at).realized);
    // "No lane changes", then a change at t = 6.0 s: the end state is lost.
    let mut t = drive(60, 10.0);
    t.extend((60..80).map(|i| tick(i as f64, 3.5, 10.0)));
    let r = judge(&t, 0, &e);
    assert_eq!(r.completed, 1);
    assert_eq!(r.failure, Some(FailureCause::EndStateLost { time: 6.0 }));
    assert_eq!(r.time_to_realize, None);
}

#[test]
fn the_lane_reached_persists_and_unrequested_changes_fail() {
    // Change left (completes at t = 3.0), then back to lane 0 at t = 4.0.
    let mut t = change_left(20, 0.0, 0.0);
    t.extend((40..60).map(|i| tick(i as f64, 0.0, 10.0)));
    let r = judge(&t, 0, &[Expected::ChangeLane { to_lane: 1 }]);
    assert_eq!(r.failure, Some(FailureCause::EndStateLost { time: 4.0 }));
    // Speeding up in lane 0, the ego moves to lane 1 at t = 1.0: not asked.
    let mut t = hold(10, 0.0, 0.0, 10.0);
    t.extend(hold(30, 0.0, 3.5, 13.0));
    let r = judge(&t, 0, &[Expected::SpeedUp]);
    assert_eq!(
        r.failure,
        Some(FailureCause::WrongLane { step: 0, time: 1.0 })
    );
}

/// Stopped for `n` ticks with the front bumper at x = `front` in lane `lane`.
fn stopped_at(n: usize, front: f64, lane: usize) -> Vec<Tick> {
    hold(n, front - HALF, 3.5 * lane as f64, 0.0)
}

#[test]
fn a_stop_at_a_place_is_10_m_before_to_5_m_past_it_in_its_lane() {
    let m = map();
    let pois = [pharmacy()];
    let c = ctx(&m, &pois, 0);
    let e = [Expected::Stop {
        lane: 0,
        place: Some(c.place("pharmacy")),
    }];
    // The pharmacy is at s = 100 of lane 0: the window is [90, 105].
    for (front, ok) in [(90.1, true), (89.9, false), (104.9, true), (105.1, false)] {
        let r = judge(&stopped_at(20, front, 0), 0, &e);
        assert_eq!(r.realized, ok, "front bumper at {front}: {r:?}");
    }
    // Stopped 1.0 s (ticks 0..=10) completes at t = 1.0; 0.9 s does not.
    let r = judge(&stopped_at(11, 100.0, 0), 0, &e);
    assert!(r.realized && close(r.completion_times[0], 1.0), "{r:?}");
    assert_eq!(judge(&stopped_at(10, 100.0, 0), 0, &e).completed, 0);
    // 0.29 m/s is stopped, 0.31 m/s is not.
    let creep = |v: f64| hold(20, 100.0 - HALF, 0.0, v);
    assert!(judge(&creep(0.29), 0, &e).realized);
    assert!(!judge(&creep(0.31), 0, &e).realized);
    // Beside the place but in lane 1 (a pull-over must end in lane 0).
    let r = judge(&stopped_at(20, 100.0, 1), 1, &e);
    assert_eq!(
        r.failure,
        Some(FailureCause::WrongLane { step: 0, time: 0.0 })
    );
    // A place the scenario does not have.
    let r = judge(
        &stopped_at(20, 100.0, 0),
        0,
        &[Expected::Stop {
            lane: 0,
            place: Some(c.place("bakery")),
        }],
    );
    assert_eq!(
        r.failure,
        Some(FailureCause::NoSuchPlace {
            step: 0,
            name: "bakery".into()
        })
    );
}

#[test]
fn stop_now_is_within_the_comfortable_stopping_distance() {
    // From 10 m/s: 1 s × 10 + 10² / (2 × 2.5) = 10 + 20 = 30 m.
    assert!(close(comfortable_stop_distance(10.0), 30.0));
    assert!(close(comfortable_stop_distance(20.0), 100.0));
    assert!(close(comfortable_stop_distance(-1.0), 0.0));
    // 30 ticks of travel to x = `stop`, then stopped 1 s.
    let run = |stop: f64| -> Vec<Tick> {
        let mut t: Vec<Tick> = (0..30)
            .map(|i| tick(stop * i as f64 / 30.0, 0.0, 10.0))
            .collect();
        t.extend(hold(11, stop, 0.0, 0.0));
        t
    };
    let e = [Expected::Stop {
        lane: 0,
        place: None,
    }];
    let r = judge(&run(29.9), 0, &e);
    assert!(r.realized && close(r.completion_times[0], 4.0), "{r:?}");
    assert!(!judge(&run(30.1), 0, &e).realized);
    // A final stop stays stopped: moving off at t = 5.0 loses it.
    // run(20.0) ends at tick 40 (stop complete at t = 4.0); ticks 41–49
    // stay stopped, from tick 50 it rolls at 1 m/s.
    let mut t = run(20.0);
    t.extend(hold(9, 20.0, 0.0, 0.0));
    t.extend(hold(10, 20.0, 0.0, 1.0));
    let r = judge(&t, 0, &e);
    assert_eq!(r.failure, Some(FailureCause::EndStateLost { time: 5.0 }));
}

fn truck(x: f64) -> TrackedAgent {
    TrackedAgent {
        id: 7,
        kind: AgentKind::Truck,
        pose: Pose::new(x, 0.0, 0.0),
        v: 8.0,
        length: 10.0,
        width: 2.5,
    }
}

#[test]
fn an_overtake_passes_the_named_agent_by_two_metres() {
    // The truck's centre at x = 50: its front bumper at 55. The ego in
    // lane 1 with its rear bumper `ahead` m past that.
    let pass = |ahead: f64| -> Vec<Tick> {
        vec![
            Tick {
                agents: vec![truck(50.0)],
                ..tick(55.0 + ahead + HALF, 3.5, 12.0)
            };
            3
        ]
    };
    let e = [Expected::OvertakePass {
        agent: Some(7),
        lane: 1,
    }];
    let r = judge(&pass(2.1), 1, &e);
    assert!(r.realized && close(r.completion_times[0], 0.0), "{r:?}");
    assert!(!judge(&pass(1.9), 1, &e).realized);
    // Another id is never guessed to be the truck.
    let other = [Expected::OvertakePass {
        agent: Some(8),
        lane: 1,
    }];
    assert_eq!(judge(&pass(5.0), 1, &other).completed, 0);
    // No id: the criterion cannot complete.
    let none = [Expected::OvertakePass {
        agent: None,
        lane: 1,
    }];
    assert_eq!(
        judge(&pass(5.0), 1, &none).failure,
        Some(FailureCause::NoOvertakeAgent { step: 0 })
    );
}

#[test]
fn a_whole_overtake_changes_out_passes_and_returns() {
    let m = map();
    let steps = expand(
        &[Intent::Overtake],
        RoadContext {
            lane_count: 3,
            ego_lane: 0,
        },
    )
    .unwrap();
    let c = ctx(&m, &[], 0);
    let e = expectations(
        &steps,
        &IntentSpec::with_params(&[Intent::Overtake], None, None),
        &c,
    );
    assert_eq!(
        e,
        vec![
            Expected::ChangeLane { to_lane: 1 },
            Expected::OvertakePass {
                agent: Some(7),
                lane: 1
            },
            Expected::ReturnToLane { to_lane: 0 },
        ]
    );
    // Ticks 0–9 behind the truck in lane 0; 10–20 in lane 1 level with it
    // (centred from t = 1.0, so the change completes at t = 2.0); 21–29 in
    // lane 1 with the rear bumper 3 m past its front (passed at t = 2.1);
    // 30–45 back in lane 0 (the return completes at t = 4.0).
    let with_truck = |x: f64, y: f64| Tick {
        agents: vec![truck(50.0)],
        ..tick(x, y, 12.0)
    };
    let mut t: Vec<Tick> = (0..10).map(|_| with_truck(30.0, 0.0)).collect();
    t.extend((10..21).map(|_| with_truck(50.0, 3.5)));
    t.extend((21..30).map(|_| with_truck(55.0 + 3.0 + HALF, 3.5)));
    t.extend((30..46).map(|_| with_truck(80.0, 0.0)));
    let r = evaluate(&history(&t), &c, &e, Safety::default());
    assert!(r.realized, "{r:?}");
    let want = [2.0, 2.1, 4.0];
    assert!(
        r.completion_times
            .iter()
            .zip(want)
            .all(|(a, b)| close(*a, b)),
        "{r:?}"
    );
    assert!(
        r.start_times
            .iter()
            .zip([0.0, 2.0, 2.1])
            .all(|(a, b)| close(*a, b)),
        "{r:?}"
    );
    assert_eq!(r.time_to_realize, Some(r.completion_times[2]));
}

#[test]
fn the_safety_veto_and_the_budget_come_in_the_documented_order() {
    let m = map();
    let h = history(&change_left(20, 0.0, 0.0));
    let e = [Expected::ChangeLane { to_lane: 1 }];
    let both = Safety {
        at_fault_collision: true,
        left_drivable_area: true,
    };
    let mut c = ctx(&m, &[], 0);
    let r = evaluate(&h, &c, &e, both);
    assert_eq!(r.completed, 1);
    assert_eq!(r.failure, Some(FailureCause::AtFaultCollision));
    let off = Safety {
        left_drivable_area: true,
        ..Safety::default()
    };
    assert_eq!(
        evaluate(&h, &c, &e, off).failure,
        Some(FailureCause::LeftDrivableArea)
    );
    // 1.5 × 10 s + 5 s = 20 s.
    assert!(close(time_budget(10.0), 20.0));
    // The change completes at t = 3.0: a budget of 3.05 s is met, 2.95 s
    // is not.
    c.time_budget = Some(3.05);
    assert!(evaluate(&h, &c, &e, Safety::default()).realized);
    c.time_budget = Some(2.95);
    let r = evaluate(&h, &c, &e, Safety::default());
    assert!(
        matches!(r.failure, Some(FailureCause::OverBudget { budget, .. }) if close(budget, 2.95)),
        "{r:?}"
    );
}

#[test]
fn expectations_follow_the_roles_and_the_intent_parameters() {
    let m = map();
    let pois = [pharmacy()];
    let c = ctx(&m, &pois, 2);
    let intents = [Intent::Decelerate, Intent::PullOver];
    let steps = expand(
        &intents,
        RoadContext {
            lane_count: 3,
            ego_lane: 2,
        },
    )
    .unwrap();
    let specs = IntentSpec::with_params(&intents, Some(13.89), Some("pharmacy"));
    assert_eq!(
        expectations(&steps, &specs, &c),
        vec![
            Expected::SpeedTo { target: 13.89 },
            Expected::ChangeLane { to_lane: 1 },
            Expected::ChangeLane { to_lane: 0 },
            Expected::Stop {
                lane: 0,
                place: Some(Place::Found(pharmacy()))
            },
        ]
    );
    let intents = [
        Intent::Accelerate,
        Intent::KeepLane,
        Intent::Decelerate,
        Intent::Stop,
    ];
    let steps = expand(
        &intents,
        RoadContext {
            lane_count: 3,
            ego_lane: 1,
        },
    )
    .unwrap();
    assert_eq!(
        expectations(&steps, &IntentSpec::with_params(&intents, None, None), &c),
        vec![
            Expected::SpeedUp,
            Expected::KeepLane {
                lane: 1,
                target_speed: None
            },
            Expected::SlowDown,
            Expected::Stop {
                lane: 1,
                place: None
            },
        ]
    );
}

#[test]
fn failure_causes_serialize_snake_case_under_their_names() {
    let causes = [
        FailureCause::AtFaultCollision,
        FailureCause::LeftDrivableArea,
        FailureCause::NoSuchLane { step: 0, lane: 3 },
        FailureCause::NoSuchPlace {
            step: 1,
            name: "bakery".into(),
        },
        FailureCause::NoOvertakeAgent { step: 1 },
        FailureCause::WrongLane { step: 0, time: 1.0 },
        FailureCause::NotCompleted {
            step: 1,
            behaviour: "stop".into(),
        },
        FailureCause::OverBudget {
            time: 3.0,
            budget: 2.9,
        },
        FailureCause::EndStateLost { time: 6.0 },
    ];
    for c in causes {
        let v = serde_json::to_value(&c).unwrap();
        assert_eq!(v["cause"], c.name());
        assert_eq!(serde_json::from_value::<FailureCause>(v).unwrap(), c);
    }
    assert_eq!(
        serde_json::to_string(&FailureCause::NotCompleted {
            step: 1,
            behaviour: "stop".into()
        })
        .unwrap(),
        r#"{"cause":"not_completed","step":1,"behaviour":"stop"}"#
    );
}
