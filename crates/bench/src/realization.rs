//! The realization evaluator: did the ego do what the passenger asked?
//!
//! It is independent of the schedule's own claims. It replays the ego's
//! history and tracks `k_t`, the number of labelled behaviours completed in
//! order, each through its *completion set*. All thresholds live in
//! [`Thresholds`].
//!
//! | behaviour | completes when |
//! |---|---|
//! | lane change | box centre within 0.5 m of the target lane's centerline, heading error < 0.1 rad, held 1 s |
//! | accelerate | speed ≥ start speed + 2 m/s, or ≥ 95 % of the requested (or allowed) speed |
//! | decelerate | speed ≤ start speed − 2 m/s, or stopped |
//! | stop (and the end of a pull-over) | speed < 0.3 m/s for 1 s, in the target lane |
//! | keep lane | 5 s in lane |
//!
//! "Start speed" is the speed at the tick the behaviour became the current
//! one. Realization means every behaviour completes in order within the
//! horizon, with no at-fault collision.

use point_sim::{History, LaneGraph, LaneId, VehicleParams};
use serde::{Deserialize, Serialize};

/// What the evaluator checks for, one per labelled behaviour.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Expected {
    /// Stay in lane.
    KeepLane,
    /// Change one lane to the left.
    ChangeLeft,
    /// Change one lane to the right.
    ChangeRight,
    /// Speed up, optionally to a requested speed (m/s).
    Accelerate {
        /// Requested speed, if the instruction named one.
        target_speed: Option<f64>,
    },
    /// Slow down, optionally to a requested speed (m/s).
    Decelerate {
        /// Requested speed, if the instruction named one.
        target_speed: Option<f64>,
    },
    /// Come to a stop in the current target lane.
    Stop,
}

/// The thresholds of the completion sets, in one place.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Thresholds {
    /// Lateral distance to the target centerline for a change (m).
    pub lane_change_offset: f64,
    /// Heading error for a change (rad).
    pub lane_change_heading: f64,
    /// How long the change condition must hold (s).
    pub lane_change_hold: f64,
    /// Speed gain that counts as accelerating (m/s).
    pub speed_delta: f64,
    /// Fraction of the requested/allowed speed that counts as reached.
    pub speed_fraction: f64,
    /// Speed below which the ego counts as stopped (m/s).
    pub stop_speed: f64,
    /// How long a stop must last (s).
    pub stop_hold: f64,
    /// How long keep-lane must last (s).
    pub keep_lane_hold: f64,
    /// How close to a stated target speed counts as reached (m/s).
    pub target_speed_tolerance: f64,
}

impl Default for Thresholds {
    fn default() -> Self {
        Self {
            lane_change_offset: 0.5,
            lane_change_heading: 0.1,
            lane_change_hold: 1.0,
            speed_delta: 2.0,
            speed_fraction: 0.95,
            stop_speed: 0.3,
            stop_hold: 1.0,
            keep_lane_hold: 5.0,
            target_speed_tolerance: 1.5,
        }
    }
}

/// The evaluator's verdict.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Realization {
    /// Behaviours completed in order.
    pub completed: usize,
    /// Behaviours labelled.
    pub total: usize,
    /// Time each completed behaviour completed (s).
    pub completion_times: Vec<f64>,
    /// Every behaviour completed and no at-fault collision.
    pub realized: bool,
}

/// Evaluates `expected` (in order) over a run's history. `at_fault_collision`
/// comes from the collision metric.
pub fn evaluate(
    history: &History,
    map: &LaneGraph,
    vehicle: &VehicleParams,
    expected: &[Expected],
    at_fault_collision: bool,
    th: &Thresholds,
) -> Realization {
    let dt = history.dt;
    let obs = &history.observations;
    let mut k = 0usize;
    let mut times = Vec::new();
    // Target lane index (from the right) that the current behaviour aims at.
    let start_lane = obs
        .first()
        .and_then(|o| map.lane_at(&o.ego.center(vehicle)))
        .map(|h| map.lane_index(h.lane));
    let Some(mut target_index) = start_lane else {
        return Realization {
            completed: 0,
            total: expected.len(),
            completion_times: vec![],
            realized: expected.is_empty() && !at_fault_collision,
        };
    };
    let mut start_speed = obs[0].ego.v;
    let mut held = 0.0;
    if let Some(e) = expected.first() {
        target_index = retarget(target_index, e);
    }
    for o in obs {
        let Some(e) = expected.get(k) else { break };
        let center = o.ego.center(vehicle);
        let here = map
            .lane_at(&center)
            .or_else(|| map.nearest_lane(&center, 3.0));
        let in_target = here.and_then(|h| lane_with_index(map, h.lane, target_index));
        let v = o.ego.v;
        let ok = match e {
            Expected::ChangeLeft | Expected::ChangeRight => in_target.is_some_and(|lane| {
                let f = map.lane(lane).to_frenet(&center);
                f.d.abs() <= th.lane_change_offset && f.heading_error.abs() < th.lane_change_heading
            }),
            Expected::KeepLane => here.is_some_and(|h| map.lane_index(h.lane) == target_index),
            Expected::Stop => v < th.stop_speed && in_target.is_some(),
            Expected::Accelerate { target_speed } => {
                let limit = here.map_or(f64::INFINITY, |h| map.lane(h.lane).speed_limit);
                let goal = target_speed.map_or(limit, |t| t.min(limit));
                v >= start_speed + th.speed_delta || v >= th.speed_fraction * goal
            }
            Expected::Decelerate { target_speed } => {
                v <= start_speed - th.speed_delta
                    || v < th.stop_speed
                    || target_speed.is_some_and(|t| v <= t / th.speed_fraction)
            }
        };
        let hold = match e {
            Expected::ChangeLeft | Expected::ChangeRight => th.lane_change_hold,
            Expected::KeepLane => th.keep_lane_hold,
            Expected::Stop => th.stop_hold,
            Expected::Accelerate { .. } | Expected::Decelerate { .. } => 0.0,
        };
        held = if ok { held + dt } else { 0.0 };
        // A condition observed at one tick has held for zero time; `hold`
        // seconds means hold/dt further ticks.
        if ok && held - dt >= hold - 1e-9 {
            times.push(o.time);
            k += 1;
            held = 0.0;
            start_speed = v;
            if let Some(next) = expected.get(k) {
                target_index = retarget(target_index, next);
            }
        }
    }
    Realization {
        completed: k,
        total: expected.len(),
        completion_times: times,
        realized: k == expected.len() && !at_fault_collision,
    }
}

fn retarget(index: usize, e: &Expected) -> usize {
    match e {
        Expected::ChangeLeft => index + 1,
        Expected::ChangeRight => index.saturating_sub(1),
        _ => index,
    }
}

/// The lane across the road from `from` whose index is `index`, if any.
fn lane_with_index(map: &LaneGraph, from: LaneId, index: usize) -> Option<LaneId> {
    let here = map.lane_index(from);
    match index.cmp(&here) {
        std::cmp::Ordering::Equal => Some(from),
        std::cmp::Ordering::Greater => map.chain(from, true).nth(index - here - 1),
        std::cmp::Ordering::Less => map.chain(from, false).nth(here - index - 1),
    }
}

/// Intent recognition, one rule for every method: the predicted behaviour
/// sequence equals the label, up to one trailing `keep_lane` on either
/// side (kept when it is the only behaviour). Lane keeping after the last
/// manoeuvre is what every method does anyway (a finished schedule falls
/// back to it; a Mode II policy idles in it), so it is not a prediction.
pub fn intent_matches(predicted: &[String], label: &[String]) -> bool {
    fn trim(v: &[String]) -> &[String] {
        match v {
            [rest @ .., last] if !rest.is_empty() && last == "keep_lane" => rest,
            _ => v,
        }
    }
    trim(predicted) == trim(label)
}

#[cfg(test)]
mod tests {
    use super::*;
    use point_sim::lane_graph::straight_road;
    use point_sim::{EgoState, Observation, Pose};

    fn history(states: &[(f64, f64, f64)]) -> History {
        History {
            dt: 0.1,
            vehicle: VehicleParams::PACIFICA,
            observations: states
                .iter()
                .enumerate()
                .map(|(i, &(x, y, v))| Observation {
                    step: i as u32,
                    time: i as f64 * 0.1,
                    ego: EgoState::at(Pose::new(x, y, 0.0), v),
                    agents: vec![],
                })
                .collect(),
            commands: vec![],
        }
    }

    fn map() -> LaneGraph {
        LaneGraph::new(straight_road(3, 3.5, 1000.0, 20.0)).unwrap()
    }

    #[test]
    fn lane_change_needs_a_one_second_hold() {
        // 2 s in lane 0, then jump to lane 1's centre: completes after the
        // 1 s hold, i.e. at t = 2.0 + 1.0.
        let mut s: Vec<(f64, f64, f64)> = (0..20).map(|i| (i as f64, 0.0, 10.0)).collect();
        s.extend((20..40).map(|i| (i as f64, 3.5, 10.0)));
        let r = evaluate(
            &history(&s),
            &map(),
            &VehicleParams::PACIFICA,
            &[Expected::ChangeLeft],
            false,
            &Thresholds::default(),
        );
        assert!(r.realized);
        assert!(
            (r.completion_times[0] - 3.0).abs() < 1e-9,
            "{:?}",
            r.completion_times
        );
        // Only 0.5 s in the target lane: not realized.
        let short: Vec<_> = s[..26].to_vec();
        let r = evaluate(
            &history(&short),
            &map(),
            &VehicleParams::PACIFICA,
            &[Expected::ChangeLeft],
            false,
            &Thresholds::default(),
        );
        assert_eq!(r.completed, 0);
        // 0.6 m off the centerline never counts.
        let off: Vec<_> = (0..40).map(|i| (i as f64, 3.5 + 0.6, 10.0)).collect();
        let r = evaluate(
            &history(&off),
            &map(),
            &VehicleParams::PACIFICA,
            &[Expected::ChangeLeft],
            false,
            &Thresholds::default(),
        );
        assert_eq!(r.completed, 0);
    }

    #[test]
    fn behaviours_complete_in_order_and_collisions_veto() {
        // Accelerate from 10 to 12.5 m/s, then decelerate back to 9.5 m/s.
        let v = |i: usize| {
            if i < 25 {
                10.0 + 0.1 * (i + 1) as f64
            } else {
                12.5 - 0.1 * (i - 24) as f64
            }
        };
        let s: Vec<_> = (0..60).map(|i| (i as f64, 0.0, v(i))).collect();
        let exp = [
            Expected::Accelerate { target_speed: None },
            Expected::Decelerate { target_speed: None },
        ];
        let r = evaluate(
            &history(&s),
            &map(),
            &VehicleParams::PACIFICA,
            &exp,
            false,
            &Thresholds::default(),
        );
        // +2 m/s reached at i = 19 (v = 12.0); then −2 from 12.0 at v = 10.0.
        assert_eq!(r.completed, 2);
        assert!(
            (r.completion_times[0] - 2.0).abs() < 1e-6,
            "{:?}",
            r.completion_times
        );
        let r = evaluate(
            &history(&s),
            &map(),
            &VehicleParams::PACIFICA,
            &exp,
            true,
            &Thresholds::default(),
        );
        assert!(!r.realized);
        // Order matters: decelerate first never starts with a +2 m/s rise.
        let rev = [exp[1], exp[0]];
        let r = evaluate(
            &history(&s[..25]),
            &map(),
            &VehicleParams::PACIFICA,
            &rev,
            false,
            &Thresholds::default(),
        );
        assert_eq!(r.completed, 0);
    }

    #[test]
    fn stop_and_keep_lane_holds() {
        // Stopped from t = 1.0 s: completes at 2.0 s.
        let s: Vec<_> = (0..30)
            .map(|i| (0.0, 0.0, if i < 10 { 1.0 } else { 0.0 }))
            .collect();
        let r = evaluate(
            &history(&s),
            &map(),
            &VehicleParams::PACIFICA,
            &[Expected::Stop],
            false,
            &Thresholds::default(),
        );
        assert!((r.completion_times[0] - 2.0).abs() < 1e-9);
        let s: Vec<_> = (0..49).map(|i| (i as f64, 0.0, 10.0)).collect();
        let r = evaluate(
            &history(&s),
            &map(),
            &VehicleParams::PACIFICA,
            &[Expected::KeepLane],
            false,
            &Thresholds::default(),
        );
        assert_eq!(r.completed, 0, "4.8 s is not 5 s");
        let s: Vec<_> = (0..60).map(|i| (i as f64, 0.0, 10.0)).collect();
        let r = evaluate(
            &history(&s),
            &map(),
            &VehicleParams::PACIFICA,
            &[Expected::KeepLane],
            false,
            &Thresholds::default(),
        );
        assert!((r.completion_times[0] - 5.0).abs() < 1e-9);
    }

    fn s(v: &[&str]) -> Vec<String> {
        v.iter().map(|x| x.to_string()).collect()
    }

    #[test]
    fn a_trailing_keep_lane_is_idling() {
        let label = s(&["change_left"]);
        assert!(intent_matches(&s(&["change_left", "keep_lane"]), &label));
        assert!(intent_matches(&s(&["change_left"]), &label));
        assert!(!intent_matches(&s(&["keep_lane"]), &label));
        assert!(intent_matches(
            &s(&["change_left"]),
            &s(&["change_left", "keep_lane"])
        ));
        assert!(intent_matches(&s(&["keep_lane"]), &s(&["keep_lane"])));
        assert!(!intent_matches(&s(&["change_left", "change_left"]), &label));
    }
}
