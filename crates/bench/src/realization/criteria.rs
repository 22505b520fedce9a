//! The replay behind [`super::evaluate`]: the per-tick test of each
//! criterion, hold tracking, lane discipline and the end state.

use super::{EvalContext, Expected, FailureCause, Place};
use point_sim::lane_graph::LaneHit;
use point_sim::{History, LaneGraph, Observation, Pose};

/// Slack on hold durations for float time stamps (s).
const TIME_EPS: f64 = 1e-6;

/// What the replay found.
#[derive(Debug, Default)]
pub(super) struct Walk {
    /// Start time of each started step (s).
    pub start_times: Vec<f64>,
    /// Completion time of each completed step (s).
    pub completion_times: Vec<f64>,
    /// The step and time of the first unrequested lane, if any.
    pub wrong_lane: Option<(usize, f64)>,
    /// The first time the end state was lost after the last step, if any.
    pub end_state_lost: Option<f64>,
}

/// The state of the running step.
struct Running {
    /// Its index.
    k: usize,
    /// The lane it starts in (from the right).
    lane_before: usize,
    /// The ego's speed at its start (m/s).
    v0: f64,
    /// The ego's path length at its start (m).
    path0: f64,
    /// The time its condition became true and has stayed true since (s).
    since: Option<f64>,
}

/// The lane the box centre is on, if any.
fn lane_here(map: &LaneGraph, center: &Pose) -> Option<LaneHit> {
    map.lane_at(center)
}

/// The first step whose label cannot be met in this scene: a lane the road
/// does not have (counted where the ego starts) or a change that does not
/// go to the next lane, a place the scenario does not have, or an overtake
/// without an agent id.
pub(super) fn label_problem(
    history: &History,
    ctx: &EvalContext,
    expected: &[Expected],
) -> Option<FailureCause> {
    let lanes = history.observations.first().and_then(|o| {
        lane_here(ctx.map, &o.ego.center(ctx.vehicle)).map(|h| ctx.map.lane_count(h.lane))
    });
    let mut lane = ctx.start_lane;
    for (step, e) in expected.iter().enumerate() {
        let before = lane;
        lane = e.lane_after(before);
        // A change goes to the next lane; one to the lane it starts in (a
        // right change from lane 0 clamped) or further is no such lane.
        let not_next = e.is_lateral() && lane.abs_diff(before) != 1;
        if not_next || lanes.is_some_and(|n| lane >= n) {
            return Some(FailureCause::NoSuchLane { step, lane });
        }
        match e {
            Expected::Stop {
                place: Some(Place::Missing(name)),
                ..
            } => {
                return Some(FailureCause::NoSuchPlace {
                    step,
                    name: name.clone(),
                });
            }
            Expected::Stop {
                place: Some(Place::Found(p)),
                ..
            } if ctx.map.get(p.lane).is_none() => {
                return Some(FailureCause::NoSuchPlace {
                    step,
                    name: p.name.clone(),
                });
            }
            Expected::OvertakePass { agent: None, .. } => {
                return Some(FailureCause::NoOvertakeAgent { step });
            }
            _ => {}
        }
    }
    None
}

/// Replays the history (module docs of [`super`]).
pub(super) fn walk(history: &History, ctx: &EvalContext, expected: &[Expected]) -> Walk {
    let mut out = Walk::default();
    let obs = &history.observations;
    let Some(first) = obs.first() else {
        return out;
    };
    let mut prev_center = first.ego.center(ctx.vehicle).position();
    let mut path = 0.0;
    let mut run = Running {
        k: 0,
        lane_before: ctx.start_lane,
        v0: first.ego.v,
        path0: 0.0,
        since: None,
    };
    if !expected.is_empty() {
        out.start_times.push(first.time);
    }
    let mut final_lane = ctx.start_lane;
    for o in obs {
        let center = o.ego.center(ctx.vehicle);
        path += (center.position() - prev_center).norm();
        prev_center = center.position();
        let hit = lane_here(ctx.map, &center);
        let index = hit.map(|h| ctx.map.lane_index(h.lane));
        // Judge the running step; a step that completes hands the same tick
        // to the next one.
        while let Some(e) = expected.get(run.k) {
            let lane_after = e.lane_after(run.lane_before);
            let allowed = |l: usize| l == lane_after || (e.is_lateral() && l == run.lane_before);
            if let Some(l) = index
                && !allowed(l)
            {
                out.wrong_lane = Some((run.k, o.time));
                return out;
            }
            let ok = met(e, o, ctx, hit, index, &run, path);
            if !ok {
                run.since = None;
                break;
            }
            let since = *run.since.get_or_insert(o.time);
            if o.time - since < hold(e, ctx) - TIME_EPS {
                break;
            }
            out.completion_times.push(o.time);
            run = Running {
                k: run.k + 1,
                lane_before: lane_after,
                v0: o.ego.v,
                path0: path,
                since: None,
            };
            final_lane = lane_after;
            if run.k < expected.len() {
                out.start_times.push(o.time);
            }
        }
        // The end state: after the last completion (at a later tick than it
        // or at the same one), the final lane and a final stop persist.
        if run.k == expected.len() && !expected.is_empty() {
            let moved = matches!(expected.last(), Some(Expected::Stop { .. }))
                && o.ego.v >= ctx.thresholds.stop_speed_mps;
            if index.is_some_and(|l| l != final_lane) || moved {
                out.end_state_lost = Some(o.time);
                return out;
            }
        }
    }
    out
}

/// How long `e`'s condition must hold (s).
fn hold(e: &Expected, ctx: &EvalContext) -> f64 {
    let th = &ctx.thresholds;
    match e {
        Expected::ChangeLane { .. } | Expected::ReturnToLane { .. } => th.lane_hold_s,
        Expected::SpeedTo { .. } | Expected::SpeedUp | Expected::SlowDown => th.speed_hold_s,
        Expected::KeepLane { .. } => th.keep_lane_hold_s,
        Expected::Stop { .. } => th.stop_hold_s,
        Expected::OvertakePass { .. } => 0.0,
    }
}

/// Whether `e`'s condition holds at observation `o`.
fn met(
    e: &Expected,
    o: &Observation,
    ctx: &EvalContext,
    hit: Option<LaneHit>,
    index: Option<usize>,
    run: &Running,
    path: f64,
) -> bool {
    let th = &ctx.thresholds;
    let map = ctx.map;
    let v = o.ego.v;
    let center = o.ego.center(ctx.vehicle);
    let near = |target: f64| (v - target).abs() <= th.speed_tolerance_mps;
    match e {
        Expected::ChangeLane { to_lane } | Expected::ReturnToLane { to_lane } => hit
            .and_then(|h| map.lane_across(h.lane, *to_lane))
            .is_some_and(|lane| {
                let f = map.lane(lane).to_frenet(&center);
                f.d.abs() <= th.lane_offset_m && f.heading_error.abs() <= th.lane_heading_rad
            }),
        Expected::SpeedTo { target } => near(*target),
        Expected::SpeedUp => v >= run.v0 + th.relative_change_mps,
        Expected::SlowDown => v <= run.v0 - th.relative_change_mps || v < th.stop_speed_mps,
        Expected::KeepLane { lane, target_speed } => {
            index == Some(*lane) && target_speed.is_none_or(near)
        }
        Expected::Stop { lane, place } => {
            v < th.stop_speed_mps
                && index == Some(*lane)
                && match place {
                    None => path - run.path0 <= th.comfortable_stop_distance(run.v0),
                    Some(Place::Found(p)) => map.get(p.lane).is_some_and(|pl| {
                        let front = center.advanced(ctx.vehicle.length / 2.0);
                        let s = pl.to_frenet(&front).s;
                        s >= p.s - th.place_before_m && s <= p.s + th.place_after_m
                    }),
                    Some(Place::Missing(_)) => false,
                }
        }
        Expected::OvertakePass { agent, .. } => {
            let (Some(id), Some(h)) = (agent, hit) else {
                return false;
            };
            o.agents.iter().find(|a| a.id == *id).is_some_and(|a| {
                let lane = map.lane(h.lane);
                let ego_rear = lane
                    .to_frenet(&center.advanced(-ctx.vehicle.length / 2.0))
                    .s;
                let agent_front = lane.to_frenet(&a.pose.advanced(a.length / 2.0)).s;
                ego_rear - agent_front >= th.pass_margin_m
            })
        }
    }
}
