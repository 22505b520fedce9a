//! Versioned prompt templates and the [`PromptBuilder`] that turns an instruction and a scene
//! description into chat messages.
//!
//! Templates live in files under `crates/llm-client/prompts/<version>/` and are compiled in
//! with `include_str!`, so a run record's `prompt_version` names exactly the text that was
//! sent. A template refers to values as `{{NAME}}`; [`render`] substitutes them in one pass
//! (substituted text is never re-scanned, so an instruction containing `{{SCENE}}` stays
//! literal).
//!
//! The system prompt of the interpretation task holds the five behaviours, a compact DSL
//! reference, the rules (one schedule, speeds within the limit, every wait has a timeout) and
//! few-shot examples whose schedules are **generated with the DSL compiler**
//! ([`crate::oracle::label_schedule`], built on [`point_schedule_dsl::compile`]), so they
//! are always valid; they are printed as compact JSON. The no-context switch (the paper's
//! "w.o. Context" ablation) removes the scene description from the request and from the
//! examples.

use point_schedule_dsl::{Behaviour, Context, Schedule};
use point_sim::AgentKind;
use point_sim::frenet::Frenet;
use point_sim::lane_graph::LaneId;
use point_sim::scene_graph::{EgoFacts, LaneView, PoiView, SceneGraph, VehicleRelation};
use serde::{Deserialize, Serialize};

use crate::oracle::{Intent, Label, label_schedule};
use crate::scene_text::describe_scene;
use crate::{ChatMessage, StructuredSchema};

/// A version of the prompt templates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PromptVersion {
    /// `prompts/v2`: v1's templates with its examples replaced by `tune` instructions and
    /// generic sentences (v1 quoted a held-out `test` instruction; it was removed with it).
    #[default]
    V2,
}

impl PromptVersion {
    /// The directory name, as recorded in run records (`"v2"`).
    pub fn name(self) -> &'static str {
        match self {
            PromptVersion::V2 => "v2",
        }
    }

    /// The templates of this version.
    pub fn templates(self) -> &'static Templates {
        match self {
            PromptVersion::V2 => &V2,
        }
    }
}

/// The template texts of one prompt version.
#[derive(Debug)]
pub struct Templates {
    /// System prompt of schedule interpretation; `{{EXAMPLES}}`.
    pub system: &'static str,
    /// Interpretation request with scene; `{{SCENE}}`, `{{INSTRUCTION}}`.
    pub user: &'static str,
    /// Interpretation request without scene (ablation); `{{INSTRUCTION}}`.
    pub user_no_context: &'static str,
    /// The one repair message; `{{DIAGNOSTICS}}`.
    pub repair: &'static str,
    /// System prompt of Mode I (configure the planner once).
    pub mode1: &'static str,
    /// System prompt of Mode II (DiLu-style behaviour selection).
    pub mode2: &'static str,
    /// Mode II request; `{{SCENE}}`, `{{HISTORY}}`, `{{INSTRUCTION}}`.
    pub mode2_user: &'static str,
    /// System prompt of the Diffusion-ES-style reward terms.
    pub reward: &'static str,
    /// Request of Mode I and reward terms; `{{SCENE}}`, `{{INSTRUCTION}}`.
    pub task_user: &'static str,
    /// The same without scene; `{{INSTRUCTION}}`.
    pub task_user_no_context: &'static str,
}

static V2: Templates = Templates {
    system: include_str!("../prompts/v2/system.md"),
    user: include_str!("../prompts/v2/user.md"),
    user_no_context: include_str!("../prompts/v2/user_no_context.md"),
    repair: include_str!("../prompts/v2/repair.md"),
    mode1: include_str!("../prompts/v2/mode1.md"),
    mode2: include_str!("../prompts/v2/mode2.md"),
    mode2_user: include_str!("../prompts/v2/mode2_user.md"),
    reward: include_str!("../prompts/v2/reward.md"),
    task_user: include_str!("../prompts/v2/task_user.md"),
    task_user_no_context: include_str!("../prompts/v2/task_user_no_context.md"),
};

/// Substitutes `{{NAME}}` placeholders in one pass. A placeholder without a value is left
/// as it is (tests check that every template renders completely).
pub fn render(template: &str, vars: &[(&str, &str)]) -> String {
    let mut out = String::with_capacity(template.len());
    let mut rest = template;
    while let Some(open) = rest.find("{{") {
        out.push_str(&rest[..open]);
        let after = &rest[open + 2..];
        match after.find("}}") {
            Some(close) => {
                let name = &after[..close];
                match vars.iter().find(|(k, _)| *k == name) {
                    Some((_, value)) => out.push_str(value),
                    None => {
                        out.push_str("{{");
                        out.push_str(name);
                        out.push_str("}}");
                    }
                }
                rest = &after[close + 2..];
            }
            None => {
                out.push_str(&rest[open..]);
                rest = "";
            }
        }
    }
    out.push_str(rest);
    out
}

/// The DSL's strict JSON Schema as the structured-output constraint of interpretation
/// requests (name `"schedule"`).
pub fn schedule_schema() -> StructuredSchema {
    StructuredSchema {
        name: "schedule".into(),
        schema: point_schedule_dsl::json_schema(),
    }
}

/// One few-shot example: an instruction in a scene and the compiled schedule answering it.
#[derive(Debug, Clone, PartialEq)]
pub struct FewShot {
    /// The passenger's words.
    pub instruction: String,
    /// The scene description shown with it.
    pub scene_text: String,
    /// The DSL context of that scene (what the example's schedule is checked against).
    pub context: Context,
    /// The labelled behaviour sequence.
    pub behaviours: Vec<Behaviour>,
    /// The schedule compiled from the label in the example's context.
    pub schedule: Schedule,
}

fn example_lane(index: usize, limit: f64) -> LaneView {
    LaneView {
        lane: LaneId(index as u32),
        index,
        lead: None,
        rear: None,
        speed_limit: limit,
    }
}

fn example_vehicle(id: u32, kind: AgentKind, gap: f64, speed: f64, ego: f64) -> VehicleRelation {
    let closing = ego - speed;
    VehicleRelation {
        id,
        kind,
        gap,
        speed,
        rel_speed: speed - ego,
        ttc: (closing > 0.0).then(|| gap / closing),
        headway: (ego > 0.1).then(|| gap / ego),
        length: if kind == AgentKind::Truck { 12.0 } else { 4.6 },
    }
}

/// A scene for the examples: `lane_count` lanes at 27.78 m/s (100 km/h), ego at `speed` in
/// `ego_lane`, optionally with a vehicle ahead in its lane.
fn example_scene(
    lane_count: usize,
    ego_lane: usize,
    speed: f64,
    lead: Option<(AgentKind, f64, f64)>,
    pois: Vec<PoiView>,
) -> SceneGraph {
    let limit = 27.78;
    let mut current = example_lane(ego_lane, limit);
    current.lead = lead.map(|(kind, gap, v)| example_vehicle(1, kind, gap, v, speed));
    SceneGraph {
        step: 0,
        time: 0.0,
        ego: EgoFacts {
            speed,
            accel: 0.0,
            frenet: Frenet {
                s: 0.0,
                d: 0.0,
                heading_error: 0.0,
            },
            fully_in_lane: true,
        },
        current: Some(current),
        left: (ego_lane + 1 < lane_count).then(|| example_lane(ego_lane + 1, limit)),
        right: (ego_lane > 0).then(|| example_lane(ego_lane - 1, limit)),
        lane_count,
        speed_limit: limit,
        dist_to_lane_end: 1000.0,
        pois,
    }
}

/// The built-in few-shot examples, compiled with the DSL compiler: an overtake of a slow
/// truck, a drop-off at a pharmacy from the middle lane, and an explicit "stay in lane".
pub fn default_examples() -> Vec<FewShot> {
    let horizon = 20.0;
    let cases = [
        (
            "The truck in front of us is going so slowly, can we go by it?",
            example_scene(3, 1, 18.0, Some((AgentKind::Truck, 25.0, 14.0)), vec![]),
            Label::new(vec![Intent::Overtake]),
            "Overtake the slow truck on the left, then return to the middle lane.",
        ),
        (
            "Could you drop me at the pharmacy?",
            example_scene(
                3,
                1,
                15.0,
                None,
                vec![PoiView {
                    name: "pharmacy".into(),
                    distance: 120.0,
                    lane_index: 0,
                }],
            ),
            Label {
                poi: Some("pharmacy".into()),
                ..Label::new(vec![Intent::PullOver])
            },
            "Pull over: move to the rightmost lane, then stop at the pharmacy.",
        ),
        (
            "Just stay where you are, no fancy moves.",
            example_scene(2, 0, 22.0, Some((AgentKind::Vehicle, 40.0, 22.0)), vec![]),
            Label::new(vec![Intent::KeepLane]),
            "The passenger wants no manoeuvre: keep the lane.",
        ),
    ];
    cases
        .into_iter()
        .map(|(instruction, scene, label, rationale)| {
            let ctx = Context::from_scene(&scene, horizon);
            let (behaviours, mut schedule) = label_schedule(&label, &ctx)
                .expect("the built-in examples are allowed in their contexts");
            schedule.rationale = rationale.into();
            FewShot {
                instruction: instruction.into(),
                scene_text: describe_scene(&scene),
                context: ctx,
                behaviours,
                schedule,
            }
        })
        .collect()
}

/// Builds the chat messages of every LLM task from the versioned templates.
#[derive(Debug, Clone)]
pub struct PromptBuilder {
    version: PromptVersion,
    examples: Vec<FewShot>,
}

impl Default for PromptBuilder {
    fn default() -> Self {
        Self::new(PromptVersion::default())
    }
}

impl PromptBuilder {
    /// A builder for `version` with the [`default_examples`].
    pub fn new(version: PromptVersion) -> Self {
        Self {
            version,
            examples: default_examples(),
        }
    }

    /// Replaces the few-shot examples (an empty list sends none).
    pub fn with_examples(mut self, examples: Vec<FewShot>) -> Self {
        self.examples = examples;
        self
    }

    /// The template version.
    pub fn version(&self) -> PromptVersion {
        self.version
    }

    /// The few-shot examples.
    pub fn examples(&self) -> &[FewShot] {
        &self.examples
    }

    /// The rendered interpretation system prompt; examples carry their scene only
    /// `with_context`.
    pub fn system_prompt(&self, with_context: bool) -> String {
        let examples: Vec<String> = self
            .examples
            .iter()
            .enumerate()
            .map(|(i, ex)| {
                let json = serde_json::to_string(&ex.schedule)
                    .expect("schedules always serialize to JSON");
                let scene = if with_context {
                    format!("Scene:\n{}\n", ex.scene_text)
                } else {
                    String::new()
                };
                format!(
                    "## Example {}\n{scene}Passenger: \"{}\"\nSchedule:\n{json}\n",
                    i + 1,
                    ex.instruction
                )
            })
            .collect();
        let examples = if examples.is_empty() {
            "(none)".to_string()
        } else {
            examples.join("\n")
        };
        render(self.version.templates().system, &[("EXAMPLES", &examples)])
    }

    /// The messages of an interpretation request: system prompt, then the scene (when
    /// `scene` is `Some`) and the instruction. `None` is the "w.o. Context" ablation.
    pub fn interpretation(&self, instruction: &str, scene: Option<&str>) -> Vec<ChatMessage> {
        let t = self.version.templates();
        let user = match scene {
            Some(scene) => render(t.user, &[("SCENE", scene), ("INSTRUCTION", instruction)]),
            None => render(t.user_no_context, &[("INSTRUCTION", instruction)]),
        };
        vec![
            ChatMessage::system(self.system_prompt(scene.is_some())),
            ChatMessage::user(user),
        ]
    }

    /// The repair request: the conversation so far, the rejected reply as the assistant's
    /// turn, and one user message with the findings as JSON plus the short instruction of
    /// `repair.md`.
    pub fn repair(
        &self,
        conversation: &[ChatMessage],
        rejected_reply: &str,
        findings_json: &str,
    ) -> Vec<ChatMessage> {
        let mut messages = conversation.to_vec();
        messages.push(ChatMessage::assistant(rejected_reply));
        messages.push(ChatMessage::user(render(
            self.version.templates().repair,
            &[("DIAGNOSTICS", findings_json)],
        )));
        messages
    }

    fn task(&self, system: &str, instruction: &str, scene: Option<&str>) -> Vec<ChatMessage> {
        let t = self.version.templates();
        let user = match scene {
            Some(scene) => render(
                t.task_user,
                &[("SCENE", scene), ("INSTRUCTION", instruction)],
            ),
            None => render(t.task_user_no_context, &[("INSTRUCTION", instruction)]),
        };
        vec![ChatMessage::system(system), ChatMessage::user(user)]
    }

    /// Mode I request (configure the planner once).
    pub fn mode1(&self, instruction: &str, scene: Option<&str>) -> Vec<ChatMessage> {
        self.task(self.version.templates().mode1, instruction, scene)
    }

    /// Diffusion-ES-style reward-terms request.
    pub fn reward(&self, instruction: &str, scene: Option<&str>) -> Vec<ChatMessage> {
        self.task(self.version.templates().reward, instruction, scene)
    }

    /// Mode II request: scene, the behaviours completed so far and the instruction, if any.
    pub fn mode2(
        &self,
        scene: &str,
        history: &[Behaviour],
        instruction: Option<&str>,
    ) -> Vec<ChatMessage> {
        let t = self.version.templates();
        let history = if history.is_empty() {
            "none".to_string()
        } else {
            history
                .iter()
                .map(|b| b.name())
                .collect::<Vec<_>>()
                .join(", ")
        };
        let instruction =
            instruction.map_or_else(|| "(nothing)".to_string(), |i| format!("\"{i}\""));
        vec![
            ChatMessage::system(t.mode2),
            ChatMessage::user(render(
                t.mode2_user,
                &[
                    ("SCENE", scene),
                    ("HISTORY", &history),
                    ("INSTRUCTION", &instruction),
                ],
            )),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn render_is_single_pass() {
        assert_eq!(
            render("a {{X}} b {{Y}} c {{Z}}", &[("X", "{{Y}}"), ("Y", "2")]),
            "a {{Y}} b 2 c {{Z}}"
        );
        assert_eq!(render("open {{ never closed", &[]), "open {{ never closed");
    }

    #[test]
    fn every_template_renders_completely() {
        let b = PromptBuilder::default();
        let mut texts = vec![b.system_prompt(true), b.system_prompt(false)];
        for m in [
            b.interpretation("hi {{SCENE}}", Some("scene")),
            b.interpretation("hi", None),
            b.mode1("hi", Some("scene")),
            b.mode1("hi", None),
            b.reward("hi", Some("scene")),
            b.mode2("scene", &[Behaviour::KeepLane], Some("hi")),
            b.repair(&[], "{}", "[]"),
        ] {
            texts.extend(m.into_iter().map(|m| m.content));
        }
        for t in &texts {
            let rest = t.replace("hi {{SCENE}}", "");
            assert!(!rest.contains("{{"), "unrendered placeholder in:\n{t}");
        }
    }
}
