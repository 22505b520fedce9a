//! Intent recognition: did a method understand what the passenger meant?
//!
//! Recognition compares **intents**, not behaviour sequences: "pull over"
//! answered with a plain slow-down is wrong even from the rightmost lane,
//! where the two share a behaviour sequence. Each method's output is mapped
//! to a predicted intent sequence ([`IntentSpec`]s) by a documented rule,
//! and [`intents_match`] compares it with the label.
//!
//! | method | what it outputs | predicted intents |
//! |---|---|---|
//! | Mode III (`ours`) | a schedule | the schedule's stated `intents` |
//! | Mode I (`mode1`) | planner parameters ([`PlannerConfig`]) | [`intents_of_config`] |
//! | Mode II (`dilu+`, `dilu++`) | one behaviour per decision | [`intents_of_behaviours`] |
//! | reward shaping (`diffusion-es-style`) | scorer terms ([`RewardTerms`]) | [`intents_of_reward`] |
//! | specialized planners, single planners | nothing | none ("–" in the tables) |
//!
//! **Matching rule** ([`intents_match`]): the intent classes agree in
//! order; a named place of the label must be predicted exactly (and a place
//! must not be invented where the label has none); a stated target speed of
//! the label must be predicted within the evaluator's speed tolerance
//! ([`crate::realization::Thresholds`]), while a speed predicted for a
//! relative request ("a bit faster") is accepted. A trailing `keep_lane`
//! without a target speed, on either side, is dropped first (unless it is
//! the only intent): staying in the lane afterwards is the end state of
//! every intent, not a second request.

use crate::realization::Thresholds;
use point_llm_client::paradigms::{PlannerConfig, RewardTerms};
use point_schedule_dsl::Behaviour;
use point_schedule_dsl::intent::{Intent, IntentSpec};

/// Whether `predicted` recognizes `label` (module docs).
pub fn intents_match(predicted: &[IntentSpec], label: &[IntentSpec]) -> bool {
    let tolerance = Thresholds::default().speed_tolerance_mps;
    let (p, l) = (trim(predicted), trim(label));
    p.len() == l.len()
        && p.iter().zip(l).all(|(p, l)| {
            p.intent == l.intent
                && p.place == l.place
                && match (l.target_speed_mps, p.target_speed_mps) {
                    (Some(want), Some(got)) => (want - got).abs() <= tolerance,
                    (Some(_), None) => false,
                    (None, _) => true,
                }
        })
}

fn trim(v: &[IntentSpec]) -> &[IntentSpec] {
    match v {
        [rest @ .., last]
            if !rest.is_empty()
                && last.intent == Intent::KeepLane
                && last.target_speed_mps.is_none() =>
        {
            rest
        }
        _ => v,
    }
}

/// Mode II: the behaviours executed, in order, read as intents. Lane
/// keeping between decisions is idling and is dropped (unless nothing else
/// was done); `change_left, accelerate, change_right` is an overtake; every
/// other behaviour is the intent of the same name. Mode II's five
/// meta-actions cannot say "stop" or "pull over", so those are never
/// predicted.
pub fn intents_of_behaviours(executed: &[Behaviour]) -> Vec<IntentSpec> {
    let acts: Vec<Behaviour> = executed
        .iter()
        .copied()
        .filter(|b| *b != Behaviour::KeepLane)
        .collect();
    if acts.is_empty() {
        return vec![IntentSpec::plain(Intent::KeepLane)];
    }
    let mut out = Vec::new();
    let mut i = 0;
    while i < acts.len() {
        if acts[i..].starts_with(&[
            Behaviour::ChangeLeft,
            Behaviour::Accelerate,
            Behaviour::ChangeRight,
        ]) {
            out.push(IntentSpec::plain(Intent::Overtake));
            i += 3;
            continue;
        }
        out.push(IntentSpec::plain(match acts[i] {
            Behaviour::ChangeLeft => Intent::ChangeLeft,
            Behaviour::ChangeRight => Intent::ChangeRight,
            Behaviour::Accelerate => Intent::Accelerate,
            Behaviour::Decelerate => Intent::Decelerate,
            Behaviour::KeepLane => Intent::KeepLane,
        }));
        i += 1;
    }
    out
}

/// The lane changes from `ego_lane` to `target`, as intents.
fn changes(ego_lane: usize, target: Option<u32>) -> Vec<IntentSpec> {
    let Some(target) = target.map(|t| t as usize) else {
        return Vec::new();
    };
    let (intent, n) = if target > ego_lane {
        (Intent::ChangeLeft, target - ego_lane)
    } else {
        (Intent::ChangeRight, ego_lane - target)
    };
    vec![IntentSpec::plain(intent); n]
}

/// A speed target read as a speed-up or slow-down from `ego_speed`.
fn speed_intent(target: f64, ego_speed: f64) -> IntentSpec {
    IntentSpec {
        intent: if target > ego_speed {
            Intent::Accelerate
        } else {
            Intent::Decelerate
        },
        place: None,
        target_speed_mps: Some(target),
    }
}

/// Mode I: planner parameters read as intents, in the order the plan
/// carries them out. A stop in lane 0 reached by (or requested with)
/// `target_lane = 0` is a pull-over; any other stop is an in-lane stop; both
/// carry `stop_at` as their place. Otherwise lane changes to
/// `target_lane`, then a speed-up or slow-down to `target_speed` (relative
/// to the ego's speed), then, when nothing else, lane keeping. A time
/// headway alone is lane keeping.
pub fn intents_of_config(c: &PlannerConfig, ego_lane: usize, ego_speed: f64) -> Vec<IntentSpec> {
    if c.stop {
        let kind = if c.target_lane == Some(0) {
            Intent::PullOver
        } else {
            Intent::Stop
        };
        let mut out = match kind {
            Intent::PullOver => Vec::new(),
            _ => changes(ego_lane, c.target_lane),
        };
        out.push(IntentSpec {
            intent: kind,
            place: c.stop_at.clone(),
            target_speed_mps: None,
        });
        return out;
    }
    let mut out = changes(ego_lane, c.target_lane);
    if let Some(v) = c.target_speed.filter(|v| v.is_finite()) {
        out.push(speed_intent(v, ego_speed));
    }
    if out.is_empty() {
        out.push(IntentSpec::plain(Intent::KeepLane));
    }
    out
}

/// The reward-shaping method: scorer terms read as intents. A preferred
/// lane gives lane changes toward it; a stop place gives a pull-over when
/// the preferred lane is 0, else an in-lane stop; a speed cap below the
/// ego's speed is a slow-down to it; yielding to a vehicle is a slow-down;
/// no term at all is lane keeping.
pub fn intents_of_reward(t: &RewardTerms, ego_lane: usize, ego_speed: f64) -> Vec<IntentSpec> {
    if let Some(place) = &t.stop_at {
        let pull_over = t.preferred_lane == Some(0);
        let mut out = if pull_over {
            Vec::new()
        } else {
            changes(ego_lane, t.preferred_lane)
        };
        out.push(IntentSpec {
            intent: if pull_over {
                Intent::PullOver
            } else {
                Intent::Stop
            },
            place: Some(place.clone()),
            target_speed_mps: None,
        });
        return out;
    }
    let mut out = changes(ego_lane, t.preferred_lane);
    match t.speed_cap.filter(|v| v.is_finite()) {
        Some(cap) if cap < ego_speed => out.push(speed_intent(cap, ego_speed)),
        _ if t.yield_to.is_some() => out.push(IntentSpec::plain(Intent::Decelerate)),
        _ => {}
    }
    if out.is_empty() {
        out.push(IntentSpec::plain(Intent::KeepLane));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plain(v: &[Intent]) -> Vec<IntentSpec> {
        v.iter().map(|&i| IntentSpec::plain(i)).collect()
    }

    fn with_speed(intent: Intent, v: f64) -> IntentSpec {
        IntentSpec {
            intent,
            place: None,
            target_speed_mps: Some(v),
        }
    }

    #[test]
    fn classes_order_and_places_must_agree() {
        let label = plain(&[Intent::PullOver]);
        // The old behaviour-level rule accepted a slow-down for a pull-over
        // from lane 0; intents do not.
        assert!(!intents_match(&plain(&[Intent::Decelerate]), &label));
        assert!(!intents_match(&plain(&[Intent::Stop]), &label));
        assert!(intents_match(&plain(&[Intent::PullOver]), &label));
        let at = |p: Option<&str>| {
            vec![IntentSpec {
                intent: Intent::PullOver,
                place: p.map(str::to_owned),
                target_speed_mps: None,
            }]
        };
        assert!(intents_match(&at(Some("pharmacy")), &at(Some("pharmacy"))));
        assert!(!intents_match(&at(Some("hotel")), &at(Some("pharmacy"))));
        assert!(!intents_match(&at(None), &at(Some("pharmacy"))));
        assert!(!intents_match(&at(Some("pharmacy")), &at(None)));
        let seq = plain(&[Intent::Overtake, Intent::Decelerate]);
        assert!(!intents_match(
            &plain(&[Intent::Decelerate, Intent::Overtake]),
            &seq
        ));
    }

    #[test]
    fn target_speeds_match_within_the_evaluators_tolerance() {
        let tol = Thresholds::default().speed_tolerance_mps;
        let label = vec![with_speed(Intent::Decelerate, 13.89)];
        assert!(intents_match(
            &[with_speed(Intent::Decelerate, 13.89 + tol - 0.01)],
            &label
        ));
        assert!(!intents_match(
            &[with_speed(Intent::Decelerate, 13.89 + tol + 0.01)],
            &label
        ));
        assert!(!intents_match(&plain(&[Intent::Decelerate]), &label));
        // A relative request may be answered with a concrete target.
        assert!(intents_match(
            &[with_speed(Intent::Decelerate, 20.0)],
            &plain(&[Intent::Decelerate])
        ));
    }

    #[test]
    fn a_trailing_plain_keep_lane_is_the_end_state() {
        let label = plain(&[Intent::ChangeLeft]);
        assert!(intents_match(
            &plain(&[Intent::ChangeLeft, Intent::KeepLane]),
            &label
        ));
        assert!(!intents_match(&plain(&[Intent::KeepLane]), &label));
        assert!(intents_match(
            &plain(&[Intent::KeepLane]),
            &plain(&[Intent::KeepLane])
        ));
        // "... and hold 25 m/s" is a request of its own.
        assert!(!intents_match(
            &[
                IntentSpec::plain(Intent::ChangeLeft),
                with_speed(Intent::KeepLane, 25.0)
            ],
            &label
        ));
    }

    #[test]
    fn mode2_behaviours_read_as_intents() {
        use Behaviour::*;
        assert_eq!(
            intents_of_behaviours(&[KeepLane, ChangeLeft, KeepLane, Accelerate, ChangeRight]),
            plain(&[Intent::Overtake])
        );
        assert_eq!(
            intents_of_behaviours(&[ChangeRight, ChangeRight, Decelerate]),
            plain(&[Intent::ChangeRight, Intent::ChangeRight, Intent::Decelerate])
        );
        assert_eq!(
            intents_of_behaviours(&[KeepLane, KeepLane]),
            plain(&[Intent::KeepLane])
        );
    }

    #[test]
    fn mode1_configs_and_reward_terms_read_as_intents() {
        let pull = PlannerConfig {
            target_lane: Some(0),
            stop: true,
            stop_at: Some("pharmacy".into()),
            ..PlannerConfig::default()
        };
        assert_eq!(
            intents_of_config(&pull, 2, 20.0),
            vec![IntentSpec {
                intent: Intent::PullOver,
                place: Some("pharmacy".into()),
                target_speed_mps: None
            }]
        );
        let left_fast = PlannerConfig {
            target_lane: Some(2),
            target_speed: Some(30.0),
            ..PlannerConfig::default()
        };
        assert_eq!(
            intents_of_config(&left_fast, 1, 20.0),
            vec![
                IntentSpec::plain(Intent::ChangeLeft),
                with_speed(Intent::Accelerate, 30.0)
            ]
        );
        assert_eq!(
            intents_of_config(&PlannerConfig::default(), 1, 20.0),
            plain(&[Intent::KeepLane])
        );
        let slow = RewardTerms {
            speed_cap: Some(15.0),
            ..RewardTerms::default()
        };
        assert_eq!(
            intents_of_reward(&slow, 1, 20.0),
            vec![with_speed(Intent::Decelerate, 15.0)]
        );
        let stop_here = RewardTerms {
            stop_at: Some("hotel".into()),
            ..RewardTerms::default()
        };
        assert_eq!(
            intents_of_reward(&stop_here, 1, 20.0)[0].intent,
            Intent::Stop
        );
        assert_eq!(
            intents_of_reward(&RewardTerms::default(), 1, 20.0),
            plain(&[Intent::KeepLane])
        );
    }
}
