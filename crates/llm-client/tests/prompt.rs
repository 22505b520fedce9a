//! The prompts as sent: templates filled, few-shot examples valid, the no-context switch.

use point_llm_client::Role;
use point_llm_client::pipeline::{ScheduleTask, validate_reply};
use point_llm_client::prompt::{PromptBuilder, PromptVersion, default_examples, schedule_schema};
use point_schedule_dsl::Behaviour;

#[test]
fn system_prompt_holds_behaviours_rules_and_valid_compiled_examples() {
    let builder = PromptBuilder::new(PromptVersion::V2);
    let system = builder.system_prompt(true);
    for b in Behaviour::ALL {
        assert!(system.contains(&format!("`{}`", b.name())), "{}", b.name());
    }
    assert!(system.contains("exactly one schedule"));
    assert!(system.contains("within the speed limit"));
    assert!(system.contains("Every step has a timeout"));
    assert!(system.contains("Lanes are counted from the RIGHT"));

    let examples = default_examples();
    assert_eq!(examples.len(), 3);
    // Every example schedule, exactly as printed in the prompt, passes all stages in its
    // own context, and declares the labelled behaviours.
    let printed: Vec<&str> = system
        .split("Schedule:\n")
        .skip(1)
        .map(|rest| rest.lines().next().unwrap())
        .collect();
    assert_eq!(printed.len(), examples.len());
    for (json, example) in printed.iter().zip(&examples) {
        let (schedule, warnings) =
            validate_reply(ScheduleTask::get(), json, &example.context).unwrap();
        assert_eq!(schedule, example.schedule);
        assert_eq!(schedule.behaviours, example.behaviours);
        assert!(warnings.is_empty(), "{warnings:?}");
        assert!(system.contains(&example.scene_text));
    }
    use Behaviour::*;
    assert_eq!(
        examples[0].behaviours,
        [ChangeLeft, Accelerate, ChangeRight]
    );
    assert_eq!(examples[1].behaviours, [ChangeRight, Decelerate]);
    assert!(
        printed[1].contains(r#""stop_at":"pharmacy""#),
        "{}",
        printed[1]
    );
    assert_eq!(examples[2].behaviours, [KeepLane]);
}

#[test]
fn request_messages_with_and_without_context() {
    let builder = PromptBuilder::default();
    let scene = "Road: 2 lanes, counted from the right (lane 0 = rightmost): you are in lane 0 (rightmost).";
    let with = builder.interpretation("Let him pass.", Some(scene));
    assert_eq!(with.len(), 2);
    assert_eq!((with[0].role, with[1].role), (Role::System, Role::User));
    assert_eq!(
        with[1].content,
        format!(
            "Scene:\n{scene}\n\nPassenger: \"Let him pass.\"\n\nAnswer with the schedule JSON.\n"
        )
    );
    let without = builder.interpretation("Let him pass.", None);
    assert_eq!(
        without[1].content,
        "Passenger: \"Let him pass.\"\n\nAnswer with the schedule JSON.\n"
    );
    assert!(!without[0].content.contains("Scene:"));
    assert!(with[0].content.contains("Scene:"));
    // Nothing else differs: the ablation only removes scene text.
    assert_eq!(
        without[0].content.len(),
        with[0].content.len()
            - default_examples()
                .iter()
                .map(|e| format!("Scene:\n{}\n", e.scene_text).len())
                .sum::<usize>()
    );
}

#[test]
fn structured_output_schema_is_the_dsl_schema() {
    let schema = schedule_schema();
    assert_eq!(schema.name, "schedule");
    assert_eq!(schema.schema, point_schedule_dsl::json_schema());
    assert_eq!(schema.schema["additionalProperties"], false);
}
