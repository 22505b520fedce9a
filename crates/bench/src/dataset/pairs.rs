//! Instruction × scenario × ego start lane pairs, their labels and the pair
//! builder that writes `data/point/pairs.jsonl`.
//!
//! **Label rule** (`data/point/README.md`, "Label rule"): starting from the
//! ego lane `ℓ = e` on an `n`-lane road, each intent appends its behaviours
//! — `change_left` (ℓ+1, needs ℓ < n−1), `change_right` (ℓ−1, needs ℓ > 0),
//! `accelerate`, `decelerate`, `keep_lane`, `stop` → `decelerate`,
//! `pull_over` → `change_right` × ℓ then `decelerate` (ℓ := 0), `overtake` →
//! `change_left, accelerate, change_right` (needs ℓ < n−1). `stop` and
//! `pull_over` must come last. [`behaviours_for`] implements it and returns
//! `None` when a step is not allowed.
//!
//! **Pairing.** A context (scenario, start lane) is *eligible* for an
//! instruction when ([`eligible`]; [`check`] says which condition fails):
//! 1. the label rule allows every step;
//! 2. every `need` holds at the start lane ([`StartFacts::provides`]), with
//!    the side of `dense_target_lane` and `truck_adjacent` taken from the
//!    first lane change (the dense lane is the target; the truck is on the
//!    other side), and `poi` requiring the instruction's named place ahead;
//! 3. a stated target speed fits: to accelerate to `v`, the limit is in
//!    `[v, v + SPEED_BAND]` and the ego starts at least
//!    [`ROOM_HEADROOM`] below `v`; to decelerate to `v`, the ego starts at
//!    least [`SPEED_MARGIN`] above it; to keep `v`, the limit is in
//!    `[v, v + SPEED_BAND]`;
//! 4. an instruction that starts by speeding up (or holding a speed) and
//!    does not itself mention a slow leader or truck ahead is not put behind
//!    one;
//! 5. every `accelerate` of the label has room to accelerate in the lane it
//!    happens in: `room_here` in the start lane, `room_left` / `room_right`
//!    one lane over (after a change); two lanes over is never eligible
//!    ([`super::situations`]);
//! 6. the scenario is long enough for the nominal plan,
//!    [`estimated_duration`] ≤ its duration (a quick lower bound);
//! 7. **closed loop** ([`super::admission`]): the method-neutral driver
//!    realizes the label under the strict evaluator against the run's
//!    reactive agents, which sets the pair's time budget, and neither log
//!    replay nor IDM realizes it (the pair is not trivial).
//!
//! Each instruction gets [`PAIRS_PER_INSTRUCTION`] contexts in distinct
//! scenarios (at least [`MIN_PAIRS_PER_INSTRUCTION`]). Instructions with the
//! fewest contexts passing conditions 1–6 choose first; each choice
//! minimises a cost — 2 if the instruction already has a pair of that
//! density, plus 1 if it already has one from that start lane, plus the
//! number of pairs the context already has — then prefers the least used
//! scenario, and finally a seeded random key. The best-ranked context that
//! the closed loop admits is chosen; at most [`MAX_ADMISSION_TRIES`]
//! contexts are driven per instruction. The closed-loop runs are made in
//! parallel, [`ADMISSION_BATCH`] ranked candidates at a time; the choice is
//! the first admitted in rank order, so it does not depend on the thread
//! count.

use super::DatasetError;
use super::admission::Verdict;
use super::instructions::{Instruction, Intent, Need, Params};
use super::situations::{Direction, ROOM_HEADROOM, StartFacts};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};

/// Seed of the pair builder's tie-breaking keys.
pub const PAIR_SEED: u64 = 0x7061_6972_7331;
/// Contexts each instruction is paired with.
pub const PAIRS_PER_INSTRUCTION: usize = 4;
/// Most contexts driven in closed loop per instruction.
pub const MAX_ADMISSION_TRIES: usize = 32;
/// Ranked candidates driven in parallel at a time.
pub const ADMISSION_BATCH: usize = 4;
/// Fewest contexts an instruction may be paired with.
pub const MIN_PAIRS_PER_INSTRUCTION: usize = 2;
/// Margin between the start speed and a stated target speed to slow down
/// to (m/s); to speed up to one, the margin is
/// [`super::situations::ROOM_HEADROOM`].
pub const SPEED_MARGIN: f64 = 2.5;
/// A stated speed to speed up to or to keep is at most this far below the
/// limit (m/s): 30 km/h.
pub const SPEED_BAND: f64 = 30.0 / 3.6;
/// Planned time per behaviour (s): lane change, accelerate, decelerate
/// (including a stop), keep lane; see [`estimated_duration`].
pub const BEHAVIOUR_SECONDS: [(Behaviour, f64); 5] = [
    (Behaviour::ChangeLeft, 5.0),
    (Behaviour::ChangeRight, 5.0),
    (Behaviour::Accelerate, 4.0),
    (Behaviour::Decelerate, 5.0),
    (Behaviour::KeepLane, 5.0),
];
/// Time added to a label's planned time for reaction (s).
pub const REACTION_SECONDS: f64 = 1.0;
/// How far the ego's start speed may be from a presumed one ("we're doing
/// 80") (m/s).
pub const PRESUMED_SPEED_TOLERANCE: f64 = 2.5;
/// How far the road's limit may be from a presumed one (m/s).
pub const PRESUMED_LIMIT_TOLERANCE: f64 = 0.5;

/// An instruction the builder could not pair, and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Unpaired {
    /// The instruction id.
    pub instruction: String,
    /// Why: the condition its best context failed, or how few contexts it had.
    pub reason: String,
}

/// What the pair builder produced.
#[derive(Debug, Clone, PartialEq)]
pub struct Pairing {
    /// The pairs.
    pub pairs: Vec<Pair>,
    /// Instructions with fewer than [`MIN_PAIRS_PER_INSTRUCTION`] eligible
    /// scenarios: they get no pair (listed in `splits/unpaired.txt`).
    pub unpaired: Vec<Unpaired>,
}

/// A planner behaviour: the alphabet of labels (the schedule DSL's five
/// behaviours, one per planner).
pub use point_schedule_dsl::Behaviour;

/// The label of `intents` for an ego starting in lane `ego_lane` of a
/// `lane_count`-lane road, by the README's rule; `None` when a step is not
/// allowed there (a left change from the leftmost lane, a right change from
/// the rightmost, `stop`/`pull_over` not last, or a lane outside the road).
pub fn behaviours_for(
    intents: &[Intent],
    ego_lane: usize,
    lane_count: usize,
) -> Option<Vec<Behaviour>> {
    point_schedule_dsl::label::expand_intents(
        intents,
        point_schedule_dsl::RoadContext {
            lane_count,
            ego_lane,
        },
    )
    .ok()
}

/// Planned time to carry out a label (s): [`REACTION_SECONDS`] plus
/// [`BEHAVIOUR_SECONDS`] per behaviour. A pair is only formed with a
/// scenario at least this long.
pub fn estimated_duration(behaviours: &[Behaviour]) -> f64 {
    REACTION_SECONDS
        + behaviours
            .iter()
            .map(|b| {
                BEHAVIOUR_SECONDS
                    .iter()
                    .find(|(x, _)| x == b)
                    .map_or(5.0, |(_, t)| *t)
            })
            .sum::<f64>()
}

/// `intent_class` tag: the intent of a single-intent instruction, else
/// `"compositional"`.
pub fn intent_class(intents: &[Intent]) -> String {
    match intents {
        [one] => one.name().to_string(),
        _ => "compositional".to_string(),
    }
}

/// Tags of a pair, for filtering and breakdowns.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairTags {
    /// Traffic density of the scenario: `low`, `medium` or `high`.
    pub density: String,
    /// The single intent, or `compositional`.
    pub intent_class: String,
    /// Road shape: `straight` or `curved`.
    pub road: String,
}

/// One line of `pairs.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pair {
    /// `P0001`, `P0002`, ...
    pub id: String,
    /// The instruction's id (`I0001`, ...).
    pub instruction_id: String,
    /// The instruction's split: `tune` or `test`.
    pub split: super::instructions::InstructionSplit,
    /// The instruction's text.
    pub instruction: String,
    /// The scenario name (file `scenarios/<name>.json`).
    pub scenario: String,
    /// The ego start lane (0 = rightmost).
    pub ego_lane: usize,
    /// Lanes across the road.
    pub lane_count: usize,
    /// The instruction's intents.
    pub intents: Vec<Intent>,
    /// The instruction's parameters.
    pub params: Params,
    /// The label: the behaviour sequence. Pair files written before the
    /// key was `behaviours` spell it `behaviors`; [`super::splits::parse_pairs`]
    /// still reads them, with a warning.
    #[serde(alias = "behaviors")]
    pub behaviours: Vec<Behaviour>,
    /// Tags.
    pub tags: PairTags,
    /// The agent id of the vehicle to overtake, for pairs with an overtake.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub overtake_agent: Option<u32>,
    /// The time budget of the pair (s), from the evaluator's formula applied
    /// to the neutral driver's completion time.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_budget_s: Option<f64>,
    /// Set only on the copies of a robustness replay: the variant (whose
    /// text [`Pair::instruction`] holds, unless the copy is its base run);
    /// never in `pairs.jsonl`.
    #[serde(skip)]
    pub variant: Option<super::variants::VariantRef>,
}

/// What a method may know of a pair: the instruction and where it is
/// given, never its label. The runner hands methods this view; only the
/// evaluator and the oracle backend (through [`crate::backends::SealedLabel`])
/// reach the label.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PairView {
    /// `P0001`, ...: keys results and seeds sampled latencies.
    pub id: String,
    /// The instruction's text.
    pub instruction: String,
    /// The scenario name.
    pub scenario: String,
    /// The ego start lane (0 = rightmost).
    pub ego_lane: usize,
    /// Lanes across the road.
    pub lane_count: usize,
}

impl Pair {
    /// The labelled intents with their parameters: the instruction's
    /// target speed on the intents that take one, its place on the
    /// terminal intent.
    pub fn intent_specs(&self) -> Vec<point_schedule_dsl::IntentSpec> {
        point_schedule_dsl::IntentSpec::with_params(
            &self.intents,
            self.params.target_speed_mps,
            self.params.poi.as_deref(),
        )
    }

    /// What the evaluator reads of this pair.
    pub fn evaluator_label(&self) -> crate::realization::PairLabel<'_> {
        crate::realization::PairLabel {
            intents: &self.intents,
            target_speed_mps: self.params.target_speed_mps,
            place: self.params.poi.as_deref(),
            road: point_schedule_dsl::RoadContext {
                lane_count: self.lane_count,
                ego_lane: self.ego_lane,
            },
            overtake_agent: self.overtake_agent,
            time_budget_s: self.time_budget_s,
        }
    }

    /// The label-free view of this pair.
    pub fn view(&self) -> PairView {
        PairView {
            id: self.id.clone(),
            instruction: self.instruction.clone(),
            scenario: self.scenario.clone(),
            ego_lane: self.ego_lane,
            lane_count: self.lane_count,
        }
    }
}

/// A context the builder can pair instructions with.
#[derive(Debug, Clone, PartialEq)]
pub struct Context {
    /// What the start lane provides.
    pub facts: StartFacts,
    /// Density tag of the scenario.
    pub density: String,
    /// Road-shape tag of the scenario.
    pub road: String,
}

/// The direction of the first lane change of a label, or for a label
/// without one, the side named by the instruction's lane-exists needs.
fn first_side(ins: &Instruction, behaviours: &[Behaviour]) -> Option<Direction> {
    behaviours
        .iter()
        .find_map(|b| match b {
            Behaviour::ChangeLeft => Some(Direction::Left),
            Behaviour::ChangeRight => Some(Direction::Right),
            _ => None,
        })
        .or_else(|| {
            let l = ins.needs.contains(&Need::LeftLaneExists);
            let r = ins.needs.contains(&Need::RightLaneExists);
            match (l, r) {
                (true, false) => Some(Direction::Left),
                (false, true) => Some(Direction::Right),
                _ => None,
            }
        })
}

/// The label of `ins` in context `ctx` if the static conditions 1–6 of the
/// module documentation hold (the closed loop, condition 7, is
/// [`super::admission`]'s).
pub fn eligible(ins: &Instruction, ctx: &StartFacts) -> Option<Vec<Behaviour>> {
    check(ins, ctx).ok()
}

/// Like [`eligible`], but says which condition fails.
pub fn check(ins: &Instruction, ctx: &StartFacts) -> Result<Vec<Behaviour>, String> {
    let behaviours = behaviours_for(&ins.intents, ctx.lane, ctx.lane_count)
        .ok_or("the label rule does not allow it from this lane")?;
    let side = first_side(ins, &behaviours);
    if let Some(n) = ins.needs.iter().find(|&&n| !ctx.provides(n, side)) {
        return Err(format!("need {} does not hold", n.as_str()));
    }
    if let Some(poi) = &ins.params.poi
        && !ctx.pois.contains(poi)
    {
        return Err(format!("no {poi} ahead"));
    }
    if let Some(v) = ins.presumes.ego_speed_mps
        && (ctx.ego_speed - v).abs() > PRESUMED_SPEED_TOLERANCE
    {
        return Err(format!(
            "presumes an ego speed of {v} m/s, the ego starts at {:.2}",
            ctx.ego_speed
        ));
    }
    if let Some(v) = ins.presumes.speed_limit_mps
        && (ctx.speed_limit - v).abs() > PRESUMED_LIMIT_TOLERANCE
    {
        return Err(format!(
            "presumes a limit of {v} m/s, the road's is {:.2}",
            ctx.speed_limit
        ));
    }
    if ins.intents.contains(&Intent::Overtake) && ctx.leader.is_none() {
        return Err("an overtake needs a vehicle ahead to pass".into());
    }
    let band = SPEED_BAND + 1e-6;
    if let Some(v) = ins.params.target_speed_mps {
        for intent in &ins.intents {
            let ok = match intent {
                Intent::Accelerate => {
                    ctx.speed_limit + 1e-6 >= v
                        && ctx.speed_limit <= v + band
                        && ctx.ego_speed <= v - ROOM_HEADROOM
                }
                Intent::Decelerate => {
                    ctx.ego_speed >= v + SPEED_MARGIN && ctx.speed_limit <= v + band
                }
                Intent::KeepLane => ctx.speed_limit + 1e-6 >= v && ctx.speed_limit <= v + band,
                _ => true,
            };
            if !ok {
                return Err(format!("the stated speed {v} m/s does not fit"));
            }
        }
    }
    let speeds_up = matches!(ins.intents.first(), Some(Intent::Accelerate))
        || (ins.intents.first() == Some(&Intent::KeepLane)
            && ins.params.target_speed_mps.is_some());
    let mentions_leader =
        ins.needs.contains(&Need::SlowLeader) || ins.needs.contains(&Need::TruckLeader);
    if speeds_up && !mentions_leader && (ctx.slow_leader || ctx.truck_leader) {
        return Err("speeds up behind a leader it does not mention".into());
    }
    // Room to accelerate where each acceleration happens.
    let mut lane = ctx.lane as i64;
    for b in &behaviours {
        match b {
            Behaviour::ChangeLeft => lane += 1,
            Behaviour::ChangeRight => lane -= 1,
            Behaviour::Accelerate => {
                let room = match lane - ctx.lane as i64 {
                    0 => ctx.room_here,
                    1 => ctx.room_left,
                    -1 => ctx.room_right,
                    _ => false,
                };
                if !room {
                    return Err(format!("no room to accelerate in lane {lane}"));
                }
            }
            _ => {}
        }
    }
    if estimated_duration(&behaviours) > ctx.duration + 1e-9 {
        return Err(format!(
            "planned {} s, longer than the scenario",
            estimated_duration(&behaviours)
        ));
    }
    Ok(behaviours)
}

/// The vehicle an overtake in `ins` passes: the start lane's leader.
pub fn overtake_agent_for(ins: &Instruction, ctx: &StartFacts) -> Option<u32> {
    ctx.leader
        .filter(|_| ins.intents.contains(&Intent::Overtake))
}

/// How many contexts each instruction gets and how hard the builder tries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PairingRule {
    /// Contexts each instruction is paired with.
    pub per_instruction: usize,
    /// Fewest contexts an instruction may be paired with.
    pub min_per_instruction: usize,
    /// Most contexts driven in closed loop per instruction.
    pub max_tries: usize,
}

impl PairingRule {
    /// The generated dataset's rule: [`PAIRS_PER_INSTRUCTION`],
    /// [`MIN_PAIRS_PER_INSTRUCTION`], [`MAX_ADMISSION_TRIES`].
    pub const DATASET: PairingRule = PairingRule {
        per_instruction: PAIRS_PER_INSTRUCTION,
        min_per_instruction: MIN_PAIRS_PER_INSTRUCTION,
        max_tries: MAX_ADMISSION_TRIES,
    };
}

/// Builds the pairs: see the module documentation for the rules. `admit`
/// is the closed-loop condition 7 for an instruction and a context index
/// ([`super::admission::admit`] in the dataset). Pairs are sorted by
/// instruction, scenario and lane and numbered `P0001`, ....
pub fn build_pairs(
    instructions: &[Instruction],
    contexts: &[Context],
    admit: &(dyn Fn(&Instruction, usize) -> Verdict + Sync),
) -> Result<Pairing, DatasetError> {
    build_pairs_with(PairingRule::DATASET, instructions, contexts, admit)
}

/// [`build_pairs`] under another [`PairingRule`] (the `real` split's).
pub fn build_pairs_with(
    rule: PairingRule,
    instructions: &[Instruction],
    contexts: &[Context],
    admit: &(dyn Fn(&Instruction, usize) -> Verdict + Sync),
) -> Result<Pairing, DatasetError> {
    let mut rng = ChaCha8Rng::seed_from_u64(PAIR_SEED);
    // Contexts passing conditions 1–6 per instruction, with their labels
    // and random keys.
    let mut options: Vec<Vec<(usize, Vec<Behaviour>, u64)>> = Vec::new();
    let mut static_reasons: Vec<BTreeMap<String, usize>> = Vec::new();
    for ins in instructions {
        let mut v = Vec::new();
        let mut reasons: BTreeMap<String, usize> = BTreeMap::new();
        for (c, ctx) in contexts.iter().enumerate() {
            let key: u64 = rng.random();
            match check(ins, &ctx.facts) {
                Ok(b) => v.push((c, b, key)),
                Err(why) => *reasons.entry(reason_kind(&why)).or_default() += 1,
            }
        }
        options.push(v);
        static_reasons.push(reasons);
    }
    let mut order: Vec<usize> = (0..instructions.len()).collect();
    order.sort_by_key(|&i| (options[i].len(), i));
    let mut ctx_use: HashMap<usize, usize> = HashMap::new();
    let mut scen_use: HashMap<&str, usize> = HashMap::new();
    let mut chosen: Vec<(usize, usize, Vec<Behaviour>, f64)> = Vec::new();
    let mut unpaired = Vec::new();
    for i in order {
        let ins = &instructions[i];
        let mut mine: Vec<(usize, Vec<Behaviour>, f64)> = Vec::new();
        let mut verdicts: HashMap<usize, Verdict> = HashMap::new();
        let mut closed_loop: BTreeMap<String, usize> = BTreeMap::new();
        while mine.len() < rule.per_instruction && verdicts.len() < rule.max_tries {
            let mut ranked: Vec<&(usize, Vec<Behaviour>, u64)> = options[i]
                .iter()
                .filter(|(c, _, _)| {
                    !matches!(verdicts.get(c), Some(Verdict::Rejected(_)))
                        && !mine.iter().any(|(m, _, _)| {
                            contexts[*m].facts.scenario == contexts[*c].facts.scenario
                        })
                })
                .collect();
            ranked.sort_by_key(|(c, _, key)| {
                let ctx = &contexts[*c];
                let same_density = mine
                    .iter()
                    .any(|(m, _, _)| contexts[*m].density == ctx.density);
                let same_lane = mine
                    .iter()
                    .any(|(m, _, _)| contexts[*m].facts.lane == ctx.facts.lane);
                let used = ctx_use.get(c).copied().unwrap_or(0);
                (
                    2 * usize::from(same_density) + usize::from(same_lane) + used,
                    scen_use
                        .get(ctx.facts.scenario.as_str())
                        .copied()
                        .unwrap_or(0),
                    *key,
                )
            });
            let room = rule.max_tries - verdicts.len();
            let batch: Vec<usize> = ranked
                .iter()
                .take(ADMISSION_BATCH)
                .map(|(c, _, _)| *c)
                .filter(|c| !verdicts.contains_key(c))
                .take(room)
                .collect();
            if ranked.is_empty() {
                break;
            }
            let results: Vec<(usize, Verdict)> =
                batch.par_iter().map(|&c| (c, admit(ins, c))).collect();
            for (c, v) in results {
                if let Verdict::Rejected(why) = &v {
                    *closed_loop.entry(why.clone()).or_default() += 1;
                }
                verdicts.insert(c, v);
            }
            // The first admitted in rank order, once every better-ranked
            // candidate has been driven and rejected.
            let mut pick = None;
            for (c, b, _) in &ranked {
                match verdicts.get(c) {
                    Some(Verdict::Admitted { time_budget_s, .. }) => {
                        pick = Some((*c, b.clone(), *time_budget_s));
                        break;
                    }
                    Some(Verdict::Rejected(_)) => continue,
                    None => break,
                }
            }
            if let Some(p) = pick {
                mine.push(p);
            }
        }
        if mine.len() < rule.min_per_instruction {
            let reasons = if closed_loop.is_empty() {
                &static_reasons[i]
            } else {
                &closed_loop
            };
            let common = reasons
                .iter()
                .max_by_key(|(k, n)| (**n, std::cmp::Reverse((*k).clone())))
                .map_or("no context".to_string(), |(k, n)| {
                    format!("{k} ({n} contexts)")
                });
            unpaired.push(Unpaired {
                instruction: ins.id.clone(),
                reason: format!(
                    "{} admitted scenario(s) of {} passing the static checks, {} needed; most common failure: {common}",
                    mine.len(),
                    options[i].len(),
                    rule.min_per_instruction,
                ),
            });
            continue;
        }
        for (c, b, budget) in mine {
            *ctx_use.entry(c).or_insert(0) += 1;
            *scen_use
                .entry(contexts[c].facts.scenario.as_str())
                .or_insert(0) += 1;
            chosen.push((i, c, b, budget));
        }
    }
    unpaired.sort_by(|a, b| a.instruction.cmp(&b.instruction));
    chosen.sort_by(|a, b| {
        let (ca, cb) = (&contexts[a.1].facts, &contexts[b.1].facts);
        (a.0, &ca.scenario, ca.lane).cmp(&(b.0, &cb.scenario, cb.lane))
    });
    let pairs = chosen
        .into_iter()
        .enumerate()
        .map(|(k, (i, c, behaviours, budget))| {
            let ins = &instructions[i];
            let ctx = &contexts[c];
            Pair {
                id: format!("P{:04}", k + 1),
                instruction_id: ins.id.clone(),
                split: ins.split,
                instruction: ins.text.clone(),
                scenario: ctx.facts.scenario.clone(),
                ego_lane: ctx.facts.lane,
                lane_count: ctx.facts.lane_count,
                intents: ins.intents.clone(),
                params: ins.params.clone(),
                behaviours,
                tags: PairTags {
                    density: ctx.density.clone(),
                    intent_class: intent_class(&ins.intents),
                    road: ctx.road.clone(),
                },
                overtake_agent: overtake_agent_for(ins, &ctx.facts),
                time_budget_s: Some(budget),
                variant: None,
            }
        })
        .collect();
    Ok(Pairing { pairs, unpaired })
}

/// A rejection reason without its numbers (the part before a colon), to
/// count alike ones.
fn reason_kind(why: &str) -> String {
    why.split(':').next().unwrap_or(why).to_string()
}

/// Serializes pairs as JSON Lines (compact, `\n` after every line).
pub fn pairs_to_jsonl(pairs: &[Pair]) -> String {
    let mut out = String::new();
    for p in pairs {
        out.push_str(&serde_json::to_string(p).expect("pairs always serialize"));
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use Behaviour as B;
    use Intent as I;

    #[test]
    fn readme_examples() {
        assert_eq!(
            behaviours_for(&[I::PullOver], 2, 3),
            Some(vec![B::ChangeRight, B::ChangeRight, B::Decelerate])
        );
        assert_eq!(
            behaviours_for(&[I::PullOver], 0, 3),
            Some(vec![B::Decelerate])
        );
        assert_eq!(
            behaviours_for(&[I::Overtake, I::PullOver], 1, 3),
            Some(vec![
                B::ChangeLeft,
                B::Accelerate,
                B::ChangeRight,
                B::ChangeRight,
                B::Decelerate
            ])
        );
        assert_eq!(behaviours_for(&[I::ChangeLeft, I::Decelerate], 2, 3), None);
        for e in 0..3 {
            assert_eq!(behaviours_for(&[I::Stop], e, 3), Some(vec![B::Decelerate]));
        }
    }

    #[test]
    fn forbidden_steps_and_lane_tracking() {
        assert_eq!(behaviours_for(&[I::ChangeRight], 0, 2), None);
        assert_eq!(behaviours_for(&[I::Overtake], 1, 2), None);
        // Two lefts need two lanes to the left.
        assert_eq!(behaviours_for(&[I::ChangeLeft, I::ChangeLeft], 1, 3), None);
        assert_eq!(
            behaviours_for(&[I::ChangeLeft, I::ChangeLeft], 0, 3),
            Some(vec![B::ChangeLeft, B::ChangeLeft])
        );
        // A left change then a pull-over comes back from the new lane.
        assert_eq!(
            behaviours_for(&[I::ChangeLeft, I::PullOver], 0, 2),
            Some(vec![B::ChangeLeft, B::ChangeRight, B::Decelerate])
        );
        // Stop and pull-over must be last; lanes outside the road fail.
        assert_eq!(behaviours_for(&[I::Stop, I::KeepLane], 0, 2), None);
        assert_eq!(behaviours_for(&[I::KeepLane], 2, 2), None);
    }

    #[test]
    fn durations_add_up() {
        // overtake: 5 + 4 + 5 + 1 s of reaction.
        let b = behaviours_for(&[I::Overtake], 0, 2).unwrap();
        assert_eq!(estimated_duration(&b), 15.0);
        // pull over from lane 3: 3 changes and a stop, 21 s > 20 s.
        let b = behaviours_for(&[I::PullOver], 3, 4).unwrap();
        assert_eq!(estimated_duration(&b), 21.0);
    }

    #[test]
    fn behaviours_serialize_snake_case() {
        let s = serde_json::to_string(&[B::ChangeLeft, B::KeepLane]).unwrap();
        assert_eq!(s, r#"["change_left","keep_lane"]"#);
    }
}
