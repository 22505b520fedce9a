//! Scene context: lane changes that would leave the road, speed targets
//! above the limit, unknown points of interest, lane indices beyond the
//! road.

use super::lanes::Flow;
use super::{calls, sites, walk};
use crate::ast::*;
use crate::context::Context;
use crate::diagnostic::{Code, Diagnostic};

fn ordinal(k: u32) -> String {
    match k {
        1 => "first".into(),
        2 => "second".into(),
        3 => "third".into(),
        k => format!("{k}th"),
    }
}

pub(super) fn check(s: &Schedule, ctx: &Context, flow: Option<&Flow>, out: &mut Vec<Diagnostic>) {
    if let Some(flow) = flow {
        for (i, st) in s.steps.iter().enumerate() {
            let Some(run) = flow.bad_run[i] else { continue };
            let when = if st.repeat.is_some() {
                format!(" on its {} run", ordinal(run))
            } else {
                String::new()
            };
            let n = flow.lane_count;
            let lanes: Vec<usize> = flow.entry[i].iter().copied().collect();
            match st.plan.behaviour() {
                Behaviour::ChangeRight => out.push(Diagnostic::new(
                    Code::ChangeRightFromRightmost,
                    format!("/steps/{i}/plan"),
                    format!(
                        "step `{}` may change right from the rightmost lane{when} and leave the road (it can be entered in lane(s) {lanes:?}; lane 0 is the rightmost of {n})",
                        st.id
                    ),
                    "remove the change, bound it with `repeat until is_rightmost ...`, or make sure an earlier step changes left first",
                )),
                Behaviour::ChangeLeft => out.push(Diagnostic::new(
                    Code::ChangeLeftFromLeftmost,
                    format!("/steps/{i}/plan"),
                    format!(
                        "step `{}` may change left from the leftmost lane{when}: there are more left changes than lanes to the left (it can be entered in lane(s) {lanes:?}; lane {} is the leftmost of {n})",
                        st.id,
                        n - 1
                    ),
                    "use at most as many left changes as there are lanes to the left of the ego",
                )),
                _ => {}
            }
        }
    }
    if let Some(limit) = ctx.speed_limit {
        for (ptr, call, _) in calls(s) {
            if let Some(v) = call.target_speed()
                && v > limit + 1e-9
            {
                out.push(Diagnostic::new(
                    Code::SpeedAboveLimit,
                    format!("{ptr}/target_speed"),
                    format!("target speed {v} m/s is above the speed limit of {limit} m/s"),
                    format!(
                        "use at most {limit} m/s, or leave `target_speed` out to drive at the limit"
                    ),
                ));
            }
        }
    }
    if let Some(pois) = &ctx.pois {
        let known: Vec<&str> = pois.iter().map(|p| p.name.as_str()).collect();
        let help = if known.is_empty() {
            "this scene has no points of interest".to_string()
        } else {
            format!("known points of interest: {}", known.join(", "))
        };
        let mut unknown = |name: &str, pointer: String| {
            if !known.contains(&name) {
                out.push(Diagnostic::new(
                    Code::UnknownPoi,
                    pointer,
                    format!("unknown point of interest \"{name}\""),
                    help.clone(),
                ));
            }
        };
        for (ptr, call, _) in calls(s) {
            if let PlannerCall::Decelerate {
                stop_at: Some(p), ..
            } = call
            {
                unknown(p, format!("{ptr}/stop_at"));
            }
        }
        for site in sites(s) {
            super::quantities(site.pred, &site.pointer, &mut |q, ptr| {
                if let Quantity::DistTo { poi } = q {
                    unknown(poi, format!("{ptr}/poi"));
                }
            });
        }
    }
    if let Some(n) = ctx.lane_count {
        for site in sites(s) {
            walk(site.pred, &site.pointer, &mut |p, ptr| {
                if let Predicate::InLane {
                    lane: LaneRef::Index { index },
                } = p
                    && *index as usize >= n
                {
                    out.push(Diagnostic::new(
                        Code::LaneOutOfRoad,
                        format!("{ptr}/lane/index"),
                        format!(
                            "lane {index} does not exist: the road has {n} lane(s), 0 to {}",
                            n.saturating_sub(1)
                        ),
                        "lane indices count from the right: 0 is the rightmost",
                    ));
                }
            });
        }
    }
}
