//! Closed-loop admission of candidate pairs: the last two conditions of
//! the pair builder ([`super::pairs`]).
//!
//! A candidate (instruction, start context) that passes the static
//! conditions is driven three times in closed loop on the context's
//! instantiated scenario, against the same reactive agents as a benchmark
//! run (`LogThenIdm`, followers included) and with no safety layer:
//!
//! 1. **Realizable.** The method-neutral [`NeutralDriver`] must realize
//!    the label under the strict evaluator ([`realization::judge`]); its
//!    last completion time `t` fixes the pair's time budget,
//!    [`realization::time_budget`]`(t)`.
//! 2. **Not trivial.** Neither log replay (the expert's trajectory,
//!    tracked) nor nuPlan's IDM planner, both blind to the instruction, may
//!    realize it within that budget.
//!
//! The filter decides by the evaluator's verdicts only; it holds no
//! criterion of its own. The two baseline runs do not depend on the
//! instruction, so a [`Scene`] runs them once, on first use.
//!
//! [`NeutralDriver`]: super::neutral::NeutralDriver

use super::DatasetError;
use super::instructions::Instruction;
use super::neutral::{BaselineRuns, baseline_runs, neutral_drive};
use super::start::instantiate;
use crate::realization::{self, PairLabel};
use point_schedule_dsl::intent::IntentSpec;
use point_schedule_dsl::label::{self, RoadContext};
use point_sim::{LaneGraph, Scenario};
use std::sync::{Arc, OnceLock};

/// A start context ready to drive: the scenario instantiated for the start
/// lane, its map, and the baselines' runs (made on first use).
#[derive(Debug)]
pub struct Scene {
    /// The scenario with the ego in the start lane.
    pub scenario: Arc<Scenario>,
    /// Its lane graph.
    pub map: Arc<LaneGraph>,
    /// The road at the start.
    pub road: RoadContext,
    baselines: OnceLock<BaselineRuns>,
}

impl Scene {
    /// Instantiates `base` with the ego in lane `ego_lane` (from the right)
    /// of its `lane_count` lanes.
    pub fn new(base: &Scenario, ego_lane: usize, lane_count: usize) -> Result<Self, DatasetError> {
        let scenario = instantiate(base, ego_lane)?;
        let map = scenario.build_map().map_err(|e| DatasetError::Generation {
            scenario: base.name.clone(),
            seed: 0,
            message: format!("its map does not build: {e}"),
        })?;
        Ok(Scene {
            scenario: Arc::new(scenario),
            map: Arc::new(map),
            road: RoadContext {
                lane_count,
                ego_lane,
            },
            baselines: OnceLock::new(),
        })
    }

    /// A scene from a scenario already instantiated for its start lane.
    pub fn from_instantiated(
        scenario: Arc<Scenario>,
        map: Arc<LaneGraph>,
        road: RoadContext,
    ) -> Self {
        Scene {
            scenario,
            map,
            road,
            baselines: OnceLock::new(),
        }
    }

    /// The log-replay and IDM runs of this scene.
    pub fn baselines(&self) -> &BaselineRuns {
        self.baselines
            .get_or_init(|| baseline_runs(&self.scenario, &self.map))
    }
}

/// The admission's verdict on one candidate.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// The pair enters.
    Admitted {
        /// When the neutral driver completed the label (s).
        neutral_time_s: f64,
        /// The pair's time budget (s).
        time_budget_s: f64,
    },
    /// The pair does not enter, and why (the reason's kind before a colon).
    Rejected(String),
}

/// Decides whether `ins` enters as a pair in `scene`, with the vehicle to
/// overtake `overtake_agent` (see the module documentation).
pub fn admit(scene: &Scene, ins: &Instruction, overtake_agent: Option<u32>) -> Verdict {
    let steps = match label::expand(&ins.intents, scene.road) {
        Ok(s) => s,
        Err(e) => return Verdict::Rejected(format!("label: {e}")),
    };
    let specs = IntentSpec::with_params(
        &ins.intents,
        ins.params.target_speed_mps,
        ins.params.poi.as_deref(),
    );
    let mut lbl = PairLabel {
        intents: &ins.intents,
        target_speed_mps: ins.params.target_speed_mps,
        place: ins.params.poi.as_deref(),
        road: scene.road,
        overtake_agent,
        time_budget_s: None,
    };
    let judge = |history: &point_sim::History, lbl: &PairLabel<'_>| {
        realization::judge(history, lbl, &scene.scenario, &scene.map)
    };
    let neutral = neutral_drive(&scene.scenario, &scene.map, &steps, &specs, overtake_agent);
    let verdict = match judge(&neutral.history, &lbl) {
        Ok(v) => v,
        Err(e) => return Verdict::Rejected(format!("label: {e}")),
    };
    let Some(neutral_time_s) = verdict.time_to_realize.filter(|_| verdict.realized) else {
        let why = verdict.failure.as_ref().map_or("unrealized", |f| f.name());
        return Verdict::Rejected(format!("the neutral driver does not realize it: {why}"));
    };
    // Tick times, and the budget rounded up to 0.1 s, keep the pair file
    // readable.
    let neutral_time_s = (neutral_time_s * 10.0).round() / 10.0;
    let time_budget_s = (realization::time_budget(neutral_time_s) * 10.0 - 1e-9).ceil() / 10.0;
    lbl.time_budget_s = Some(time_budget_s);
    let base = scene.baselines();
    for (name, history) in [("log replay", &base.log_replay), ("IDM", &base.idm)] {
        if judge(history, &lbl).is_ok_and(|r| r.realized) {
            return Verdict::Rejected(format!("trivial: {name} realizes it"));
        }
    }
    Verdict::Admitted {
        neutral_time_s,
        time_budget_s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::test_scenes::{constant_expert, scenario};

    /// A line of `instructions.jsonl` with `intents` and a target speed.
    fn instruction(intents: &str, speed: Option<f64>) -> Instruction {
        let speed = speed.map_or("null".to_string(), |v| v.to_string());
        serde_json::from_str(&format!(
            r#"{{"id": "I9999", "split": "tune", "text": "test", "intents": {intents},
                "params": {{"target_speed_mps": {speed}, "poi": null}},
                "register": "explicit", "tone": "neutral", "needs": [],
                "presumes": {{"ego_speed_mps": null, "speed_limit_mps": null}}}}"#
        ))
        .unwrap()
    }

    /// An empty 3-lane road, the ego in lane `lane` at `v` with an expert
    /// that holds its lane and speed.
    fn empty_road(limit: f64, lane: usize, v: f64, duration: f64) -> Scene {
        let (sc, map) = scenario(limit, lane, v, vec![], vec![], duration);
        let mut s = (*sc).clone();
        s.expert = Some(constant_expert(&s));
        Scene::from_instantiated(
            Arc::new(s),
            map,
            RoadContext {
                lane_count: 3,
                ego_lane: lane,
            },
        )
    }

    #[test]
    fn keeping_the_lane_on_an_empty_road_is_trivial() {
        // The expert holds lane 1, so log replay realizes "keep lane".
        let scene = empty_road(25.0, 1, 20.0, 15.0);
        let v = admit(&scene, &instruction(r#"["keep_lane"]"#, None), None);
        assert_eq!(
            v,
            Verdict::Rejected("trivial: log replay realizes it".into())
        );
    }

    #[test]
    fn a_left_change_is_admitted_with_the_budget_of_the_neutral_time() {
        let scene = empty_road(25.0, 0, 20.0, 20.0);
        let v = admit(&scene, &instruction(r#"["change_left"]"#, None), None);
        let Verdict::Admitted {
            neutral_time_s,
            time_budget_s,
        } = v
        else {
            panic!("{v:?}");
        };
        // The neutral driver looks 0.5 s, then moves over along a 4.5 s
        // smoothstep; the box centre is within the 0.5 m of the target
        // centre once 3.5 · (1 − smoothstep(u)) ≤ 0.5, at u ≈ 0.72, about
        // 3.2 s in, and that must hold 1 s: about 4.7 s after the start,
        // give or take the tracker's lead or lag of a few tenths.
        assert!((3.8..5.5).contains(&neutral_time_s), "{neutral_time_s}");
        // 1.5 t + 5, rounded up to 0.1 s.
        let budget = 1.5 * neutral_time_s + 5.0;
        assert!(time_budget_s >= budget - 1e-9 && time_budget_s < budget + 0.1);
    }

    #[test]
    fn a_target_speed_that_idm_passes_through_on_its_way_to_the_limit_is_trivial() {
        // From 18 m/s towards the 27 m/s limit, nuPlan's IDM (1 m/s²) spends
        // about 3 s within ±1.5 m/s of 24 m/s: it realizes "to 24" by
        // accident. Log replay stays at 18 and does not.
        let scene = empty_road(27.0, 1, 18.0, 25.0);
        let v = admit(&scene, &instruction(r#"["accelerate"]"#, Some(24.0)), None);
        assert_eq!(v, Verdict::Rejected("trivial: IDM realizes it".into()));
        let base = scene.baselines();
        let last = base.log_replay.observations.last().unwrap().ego.v;
        assert!((last - 18.0).abs() < 0.5, "{last}");
    }
}
