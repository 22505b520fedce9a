//! `diffusion-es-style`: the LLM's reward terms applied to PDM-Closed.
//!
//! Diffusion-ES lets an LLM rewrite the reward that ranks trajectories
//! sampled from a diffusion model. Here **PDM-Closed's proposals replace
//! the diffusion sampler**: one `reward_terms(instruction, scene)` call on
//! the first tick's scene returns
//! [`RewardTerms`](point_llm_client::paradigms::RewardTerms), which are
//! mapped onto the planner's
//! [`ScoreModifiers`](point_planners::baselines::pdm_closed::ScoreModifiers)
//! (the maths is in `point_planners::baselines::pdm_closed`):
//!
//! - `preferred_lane` (index from the right) → the same index (the scene
//!   graph's convention, which the planner resolves through the map);
//! - `speed_cap` (m/s) → the cap on every proposal's IDM target;
//! - `yield_to` (a vehicle slot such as `left_rear`) → the track id in that
//!   slot in the first tick's scene (dropped when the slot is empty);
//! - `stop_at` (a point of interest's name) → its world point (on its
//!   lane's centerline at its arc length), dropped when unknown.
//!
//! Until the terms arrive (the modelled latency) PDM-Closed runs
//! unmodified. `predicted` is the behaviour sequence the terms imply: the
//! lane changes to the preferred lane, then `decelerate` for a stop point
//! or a speed cap more than 0.5 m/s below the current speed, else
//! `keep_lane`. Reward terms cannot ask for a stop without a place, nor
//! order manoeuvres (no overtake): those are the paradigm's limits.

use crate::drive::Drive;
use crate::llm_spec::LlmSpec;
use point_llm_client::paradigms::RewardTerms;
use point_planners::baselines::pdm_closed::ScoreModifiers;
use point_planners::baselines::{PdmClosed, PdmConfig};
use point_schedule_dsl::{Behaviour, Context};
use point_sim::SceneGraph;

/// A speed cap this far (m/s) below the current speed implies `decelerate`.
pub const CAP_MARGIN: f64 = 0.5;

/// Maps reward terms onto PDM-Closed's modifiers in `scene` and `ctx`.
pub fn modifiers(terms: &RewardTerms, scene: &SceneGraph, ctx: &Context) -> ScoreModifiers {
    ScoreModifiers {
        preferred_lane: terms.preferred_lane.map(|l| l as usize),
        speed_cap: terms.speed_cap.filter(|c| c.is_finite() && *c >= 0.0),
        yield_to: terms.yield_to.and_then(|slot| {
            let (lane, side) = slot.place();
            scene.vehicle(lane, side).map(|v| v.id)
        }),
        stop_at: terms
            .stop_at
            .as_deref()
            .and_then(|name| ctx.poi(name))
            .and_then(|p| p.world),
    }
}

/// The behaviour sequence the modifiers imply for the ego in `scene`.
pub fn implied_behaviours(m: &ScoreModifiers, scene: &SceneGraph) -> Vec<Behaviour> {
    let mut out = Vec::new();
    if let (Some(want), Some(now)) = (m.preferred_lane, scene.lane_index()) {
        let change = if want > now {
            Behaviour::ChangeLeft
        } else {
            Behaviour::ChangeRight
        };
        out.extend(std::iter::repeat_n(change, want.abs_diff(now)));
    }
    let slower = m
        .speed_cap
        .is_some_and(|c| c < scene.ego.speed - CAP_MARGIN);
    if m.stop_at.is_some() || slower {
        out.push(Behaviour::Decelerate);
    }
    if out.is_empty() {
        out.push(Behaviour::KeepLane);
    }
    out
}

/// Runs `diffusion-es-style` for one pair (see the module docs).
pub(crate) fn drive(d: &mut Drive<'_>) -> Result<(), String> {
    let llm = d.llm.cloned().unwrap_or(LlmSpec::Oracle);
    let scene0 = d.first_scene();
    let paradigm = d.backends.paradigm(&llm, d.label);
    let r = d
        .backends
        .block_on(paradigm.reward_terms(&d.view.instruction, &scene0));
    let ctx = Context::from_scenario(d.scenario, d.map);
    let mods = modifiers(&r.output, &scene0, &ctx);
    let latency = d.applied_latency(&r.calls);
    let ego_lane = scene0.lane_index().unwrap_or(d.view.ego_lane);
    let intents = crate::recognition::intents_of_reward(&r.output, ego_lane, scene0.ego.speed);
    d.record_paradigm(implied_behaviours(&mods, &scene0), intents, &r, latency);
    let mut pdm = PdmClosed::new(PdmConfig::default());
    let mut pending = Some(mods);
    let mut ticks = 0u32;
    while !d.sim.is_done() {
        if d.sim.latest().time + 1e-9 >= latency
            && let Some(m) = pending.take()
        {
            pdm.set_modifiers(m);
        }
        if d.lp.tick(d.sim, &mut pdm).is_none() {
            break;
        }
        ticks += 1;
    }
    d.trace.planner_ticks.insert("pdm_closed".into(), ticks);
    d.trace.outcome = if pdm.modifiers().is_empty() {
        "unmodified".into()
    } else {
        "modified".into()
    };
    Ok(())
}
