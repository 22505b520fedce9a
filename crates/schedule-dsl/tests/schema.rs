//! The JSON Schema is in the strict dialect: every property required,
//! optionals nullable, `additionalProperties: false` on every object, no
//! root `anyOf`, no `oneOf`/`allOf`/`not`/`if`, no `$ref` siblings; and it
//! accepts what we emit and rejects what we refuse.

use point_schedule_dsl::schema::{PROPERTY_ORDER, json_schema, json_schema_string};
use serde_json::Value;

fn walk(v: &Value, path: &str, f: &mut impl FnMut(&serde_json::Map<String, Value>, &str)) {
    match v {
        Value::Object(m) => {
            f(m, path);
            for (k, child) in m {
                walk(child, &format!("{path}/{k}"), f);
            }
        }
        Value::Array(items) => {
            for (i, child) in items.iter().enumerate() {
                walk(child, &format!("{path}/{i}"), f);
            }
        }
        _ => {}
    }
}

#[test]
fn root_is_a_plain_object() {
    let s = json_schema();
    assert_eq!(s["type"], "object");
    assert!(s.get("anyOf").is_none() && s.get("oneOf").is_none());
    assert_eq!(s["additionalProperties"], false);
    let required: Vec<&str> = s["required"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    for k in ["version", "behaviours", "steps", "guards", "rationale"] {
        assert!(required.contains(&k), "{k}");
    }
}

#[test]
fn every_object_is_closed_and_requires_all_properties() {
    let s = json_schema();
    let mut objects = 0;
    walk(&s, "", &mut |m, path| {
        if path.ends_with("/properties") || path.ends_with("/$defs") {
            return; // maps from names to schemas
        }
        for bad in [
            "oneOf", "allOf", "not", "if", "then", "else", "const", "format", "default",
        ] {
            assert!(!m.contains_key(bad), "`{bad}` at {path}");
        }
        if m.contains_key("$ref") {
            assert_eq!(m.len(), 1, "$ref with siblings at {path}");
        }
        if m.get("type") == Some(&Value::String("object".into())) {
            objects += 1;
            assert_eq!(
                m.get("additionalProperties"),
                Some(&Value::Bool(false)),
                "{path}"
            );
            let props: Vec<&String> = m["properties"].as_object().unwrap().keys().collect();
            let mut required: Vec<&str> = m["required"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_str().unwrap())
                .collect();
            let mut keys: Vec<&str> = props.iter().map(|k| k.as_str()).collect();
            required.sort();
            keys.sort();
            assert_eq!(required, keys, "{path}");
        }
    });
    assert!(objects > 20, "only {objects} object schemas");
}

#[test]
fn optionals_are_nullable() {
    let s = json_schema();
    let step = &s["$defs"]["Step"]["properties"];
    assert_eq!(step["for"]["type"], serde_json::json!(["number", "null"]));
    assert_eq!(step["next"]["type"], serde_json::json!(["string", "null"]));
    let start = step["start"]["anyOf"].as_array().unwrap();
    assert!(start.contains(&serde_json::json!({"type": "null"})));
}

#[test]
fn text_form_orders_properties_like_the_ast() {
    let text = json_schema_string();
    // The text is the same schema.
    let parsed: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(parsed, json_schema());
    // Behaviours come before steps at the root, id and plan first in a step.
    let root = text.rfind("\"properties\"").unwrap();
    let tail = &text[root..];
    assert!(tail.find("\"behaviours\"").unwrap() < tail.find("\"steps\"").unwrap());
    let step = text.find("\"Step\": {").unwrap();
    let step_text = &text[step..];
    let id = step_text.find("\"id\"").unwrap();
    let plan = step_text.find("\"plan\"").unwrap();
    let done = step_text.find("\"done\"").unwrap();
    assert!(id < plan && plan < done);
    // Every property name has a place in the order.
    let mut names = Vec::new();
    walk(&json_schema(), "", &mut |m, path| {
        if !path.ends_with("/properties")
            && let Some(Value::Object(p)) = m.get("properties")
        {
            names.extend(p.keys().cloned());
        }
    });
    for n in names {
        assert!(
            PROPERTY_ORDER.contains(&n.as_str()) || n == "unit",
            "{n} is not in PROPERTY_ORDER"
        );
    }
}

#[test]
fn schema_rejects_what_the_loader_rejects() {
    let v = jsonschema::validator_for(&json_schema()).unwrap();
    let good = serde_json::json!({"version": 1, "behaviours": ["keep_lane"], "intents": [], "steps": [], "guards": [], "rationale": ""});
    assert!(v.is_valid(&good));
    let mut extra = good.clone();
    extra["colour"] = serde_json::json!(3);
    assert!(!v.is_valid(&extra), "additional properties are refused");
    let mut missing = good.clone();
    missing.as_object_mut().unwrap().remove("guards");
    assert!(!v.is_valid(&missing), "all properties are required");
    let mut bad = good;
    bad["behaviours"] = serde_json::json!(["fly"]);
    assert!(!v.is_valid(&bad));
}
