//! The five example schedules in data/schedules: the JSON and text forms
//! of each give the same AST, are checker-clean in the context they are
//! written for, and validate against the strict JSON Schema.

mod common;

use common::{EXAMPLES, example_context, schedules_dir};
use point_schedule_dsl::{Document, Format, check, json, syntax};

fn load(name: &str, ext: &str) -> Document {
    let path = schedules_dir().join(format!("{name}.{ext}"));
    Document::load(&path).unwrap_or_else(|e| panic!("{}", e.render()))
}

#[test]
fn json_and_text_forms_are_the_same_schedule() {
    for name in EXAMPLES {
        let text = load(name, "dsl");
        let json = load(name, "json");
        assert_eq!(text.format, Format::Text);
        assert_eq!(json.format, Format::Json);
        assert_eq!(text.schedule, json.schedule, "{name}");
        // The JSON file is exactly the canonical serialization.
        assert_eq!(
            json.text,
            json::to_json_pretty(&text.schedule),
            "{name}.json is stale"
        );
        // Printing and re-parsing the text gives the same AST.
        let printed = syntax::print(&text.schedule);
        assert_eq!(syntax::parse(&printed).unwrap().0, text.schedule, "{name}");
    }
}

#[test]
fn examples_are_checker_clean_in_their_context() {
    for name in EXAMPLES {
        let doc = load(name, "dsl");
        let findings = doc.check(&example_context(name));
        assert!(findings.is_empty(), "{name}:\n{}", doc.render(&findings));
    }
}

#[test]
fn examples_validate_against_the_strict_schema() {
    let schema = point_schedule_dsl::json_schema();
    let validator = jsonschema::validator_for(&schema).expect("the schema compiles");
    for name in EXAMPLES {
        let doc = load(name, "json");
        let value: serde_json::Value = serde_json::from_str(&doc.text).unwrap();
        let errors: Vec<String> = validator
            .iter_errors(&value)
            .map(|e| e.to_string())
            .collect();
        assert!(errors.is_empty(), "{name}: {errors:?}");
    }
}

#[test]
fn examples_show_their_context_errors_elsewhere() {
    // The overtake starts with a left change: on a one-lane road that
    // leaves the road, and the checker says where.
    let doc = load("overtake", "dsl");
    let ctx = point_schedule_dsl::Context::road(1, 0, 30.0, 15.0);
    let findings = check(&doc.schedule, &ctx);
    let codes: Vec<&str> = findings.iter().map(|d| d.code.as_str()).collect();
    assert!(codes.contains(&"E302"), "{codes:?}");
    let e = findings.iter().find(|d| d.code.as_str() == "E302").unwrap();
    assert_eq!(e.pointer, "/steps/0/plan");
}
