//! The textual scene description that prompts carry, generated from the scene graph.
//!
//! The text is deterministic (same [`SceneGraph`] → byte-identical text) and says, in this order:
//! - the road: how many lanes, counted from the right, and which one the ego is in;
//! - the ego's speed and the speed limit, in m/s and km/h;
//! - the lead and rear vehicle in each lane (ego, left, right) with kind, gap and speed,
//!   or that the neighbour lane does not exist;
//! - the points of interest ahead, nearest first, with distance and the lane they are beside.
//!
//! Lanes are numbered as everywhere in point: from the right, 0 = rightmost. Gaps are
//! bumper-to-bumper; a negative gap (overlapping extents) is reported as "alongside".
//! [`describe_road`] gives the road line alone, for contexts that have no scene graph
//! (e.g. `point-bench interpret`, whose input has only `lane_count` and `ego_lane`).

use std::fmt::Write as _;

use point_sim::AgentKind;
use point_sim::scene_graph::{LaneView, RANGE, SceneGraph, VehicleRelation};

/// Converts m/s to km/h.
pub fn kmh(mps: f64) -> f64 {
    mps * 3.6
}

/// The position of lane `index` among `lane_count` lanes in words: `"rightmost"`,
/// `"leftmost"`, `"middle"`, `"second from the right"`, ... (`"only lane"` on a one-lane road).
pub fn lane_position(index: usize, lane_count: usize) -> String {
    if lane_count <= 1 {
        return "only lane".into();
    }
    let from_left = lane_count.saturating_sub(1).saturating_sub(index);
    if index == 0 {
        "rightmost".into()
    } else if from_left == 0 {
        "leftmost".into()
    } else if index == from_left {
        "middle".into()
    } else if index < from_left {
        format!("{} from the right", ordinal(index + 1))
    } else {
        format!("{} from the left", ordinal(from_left + 1))
    }
}

fn ordinal(n: usize) -> String {
    match n {
        2 => "second".into(),
        3 => "third".into(),
        4 => "fourth".into(),
        5 => "fifth".into(),
        n => format!("{n}th"),
    }
}

/// The road line: `"Road: 3 lanes, counted from the right (lane 0 = rightmost): you are in
/// lane 1 (middle)."`. An `ego_lane` outside the road is stated as such rather than hidden.
pub fn describe_road(lane_count: usize, ego_lane: usize) -> String {
    let lanes = if lane_count == 1 {
        "1 lane".to_string()
    } else {
        format!("{lane_count} lanes")
    };
    if ego_lane >= lane_count {
        return format!(
            "Road: {lanes}, counted from the right (lane 0 = rightmost): your lane {ego_lane} is not on this road."
        );
    }
    format!(
        "Road: {lanes}, counted from the right (lane 0 = rightmost): you are in lane {ego_lane} ({}).",
        lane_position(ego_lane, lane_count)
    )
}

/// The description of what a DSL context knows, for callers without a scene graph: the road
/// line, the speeds that are known, and the names of known points of interest.
pub fn describe_context(ctx: &point_schedule_dsl::Context) -> String {
    let mut lines = Vec::new();
    match (ctx.lane_count, ctx.ego_lane) {
        (Some(n), Some(e)) => lines.push(describe_road(n, e)),
        (Some(n), None) => lines.push(format!(
            "Road: {n} lanes, counted from the right (lane 0 = rightmost); your lane is unknown."
        )),
        _ => lines.push("Road: unknown.".to_string()),
    }
    match (ctx.ego_speed, ctx.speed_limit) {
        (Some(v), Some(limit)) => lines.push(format!(
            "Speed: you drive at {}; the speed limit is {}.",
            speed_with_kmh(v),
            speed_with_kmh(limit)
        )),
        (Some(v), None) => lines.push(format!("Speed: you drive at {}.", speed_with_kmh(v))),
        (None, Some(limit)) => lines.push(format!(
            "Speed: the speed limit is {}.",
            speed_with_kmh(limit)
        )),
        (None, None) => {}
    }
    if let Some(pois) = &ctx.pois {
        let names: Vec<String> = pois
            .iter()
            .map(|p| match p.lane_index {
                Some(lane) => format!("{} (beside lane {lane})", p.name),
                None => p.name.clone(),
            })
            .collect();
        if names.is_empty() {
            lines.push("Points of interest: none.".into());
        } else {
            lines.push(format!("Points of interest: {}.", names.join("; ")));
        }
    }
    lines.join("\n")
}

/// The full scene description of `scene`, one fact group per line (see the module docs).
pub fn describe_scene(scene: &SceneGraph) -> String {
    let mut out = String::new();
    match &scene.current {
        Some(current) => out.push_str(&describe_road(scene.lane_count, current.index)),
        None => out.push_str("Road: you are off the mapped road."),
    }
    out.push('\n');
    let _ = writeln!(
        out,
        "Speed: you drive at {}; the speed limit is {}.",
        speed_with_kmh(scene.ego.speed),
        speed_with_kmh(scene.speed_limit)
    );
    if let Some(current) = &scene.current {
        let _ = writeln!(out, "{}", lane_line("Your lane", current));
        match &scene.left {
            Some(left) => {
                let _ = writeln!(out, "{}", lane_line("Left lane", left));
            }
            None => out.push_str("Left lane: none (you are in the leftmost lane).\n"),
        }
        match &scene.right {
            Some(right) => {
                let _ = writeln!(out, "{}", lane_line("Right lane", right));
            }
            None => out.push_str("Right lane: none (you are in the rightmost lane).\n"),
        }
    }
    let ahead: Vec<String> = scene
        .pois
        .iter()
        .filter(|p| p.distance > 0.0)
        .map(|p| {
            format!(
                "{} in {:.0} m (beside lane {})",
                p.name, p.distance, p.lane_index
            )
        })
        .collect();
    if ahead.is_empty() {
        out.push_str("Points of interest ahead: none.");
    } else {
        let _ = write!(out, "Points of interest ahead: {}.", ahead.join("; "));
    }
    out
}

fn speed_with_kmh(mps: f64) -> String {
    format!("{mps:.1} m/s ({:.0} km/h)", kmh(mps))
}

fn lane_line(label: &str, lane: &LaneView) -> String {
    format!(
        "{label} (lane {}): ahead, {}; behind, {}.",
        lane.index,
        vehicle_text(lane.lead.as_ref(), true),
        vehicle_text(lane.rear.as_ref(), false)
    )
}

/// The article and noun of an agent kind: `"a truck"`.
pub fn kind_text(kind: AgentKind) -> &'static str {
    match kind {
        AgentKind::Vehicle => "a car",
        AgentKind::Truck => "a truck",
        AgentKind::Bus => "a bus",
        AgentKind::Motorcycle => "a motorcycle",
        AgentKind::Cyclist => "a cyclist",
        AgentKind::Pedestrian => "a pedestrian",
        AgentKind::StaticObject => "a static obstacle",
    }
}

fn vehicle_text(vehicle: Option<&VehicleRelation>, ahead: bool) -> String {
    let Some(v) = vehicle else {
        return format!("nothing within {RANGE:.0} m");
    };
    let kind = kind_text(v.kind);
    let mut text = if v.gap < 0.0 {
        format!("{kind} alongside you (overlapping by {:.1} m)", -v.gap)
    } else {
        format!("{kind} {:.1} m away", v.gap)
    };
    let _ = write!(text, " at {:.1} m/s", v.speed);
    if let Some(ttc) = v.ttc.filter(|t| t.is_finite()) {
        let closing = if ahead {
            "you are closing in"
        } else {
            "it is closing in"
        };
        let _ = write!(text, " ({closing}, {ttc:.1} s to contact)");
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lane_positions_in_words() {
        assert_eq!(lane_position(0, 1), "only lane");
        assert_eq!(lane_position(0, 2), "rightmost");
        assert_eq!(lane_position(1, 2), "leftmost");
        assert_eq!(lane_position(1, 3), "middle");
        assert_eq!(lane_position(1, 4), "second from the right");
        assert_eq!(lane_position(2, 4), "second from the left");
        assert_eq!(lane_position(2, 5), "middle");
        assert_eq!(lane_position(1, 5), "second from the right");
    }

    #[test]
    fn road_line_for_bench_contexts() {
        assert_eq!(
            describe_road(3, 1),
            "Road: 3 lanes, counted from the right (lane 0 = rightmost): you are in lane 1 (middle)."
        );
        assert_eq!(
            describe_road(1, 0),
            "Road: 1 lane, counted from the right (lane 0 = rightmost): you are in lane 0 (only lane)."
        );
        assert!(describe_road(2, 5).contains("your lane 5 is not on this road"));
    }

    #[test]
    fn context_without_scene_graph() {
        let ctx = point_schedule_dsl::Context {
            lane_count: Some(2),
            ego_lane: Some(0),
            ..Default::default()
        };
        assert_eq!(
            describe_context(&ctx),
            "Road: 2 lanes, counted from the right (lane 0 = rightmost): you are in lane 0 (rightmost)."
        );
        let ctx = point_schedule_dsl::Context::road(3, 2, 25.0, 20.0)
            .with_ego_speed(20.0)
            .with_poi("hotel", 0, None);
        assert_eq!(
            describe_context(&ctx),
            "Road: 3 lanes, counted from the right (lane 0 = rightmost): you are in lane 2 (leftmost).\n\
             Speed: you drive at 20.0 m/s (72 km/h); the speed limit is 25.0 m/s (90 km/h).\n\
             Points of interest: hotel (beside lane 0)."
        );
        assert_eq!(
            describe_context(&point_schedule_dsl::Context::unknown()),
            "Road: unknown."
        );
    }

    #[test]
    fn km_per_hour() {
        assert!((kmh(27.777_777_777_777_78) - 100.0).abs() < 1e-9);
    }
}
