//! The JSON Schema of the wire format, generated from the AST types with
//! schemars and post-processed into the strict dialect that OpenAI strict
//! mode, vLLM, llama.cpp and Ollama all accept:
//!
//! * every object lists all its properties as `required` (optionals are
//!   nullable instead) and has `additionalProperties: false`;
//! * no `oneOf` (rewritten to `anyOf`), `allOf`, `not`, `if`/`then`/`else`;
//! * `const` becomes a one-element `enum`;
//! * no `format`, `default`, numeric bounds or `$ref` siblings (several
//!   servers reject them); the checker enforces ranges instead;
//! * the root is a plain object schema, never an `anyOf`.

use crate::ast::Schedule;
use serde_json::{Map, Value};

/// The strict JSON Schema of [`Schedule`].
pub fn json_schema() -> Value {
    let settings = schemars::generate::SchemaSettings::draft2020_12().for_deserialize();
    let generator = settings.into_generator();
    let schema = generator.into_root_schema_for::<Schedule>();
    let mut value = schema.to_value();
    strictify(&mut value);
    if let Value::Object(root) = &mut value {
        root.insert("title".into(), Value::String("Schedule".into()));
    }
    value
}

/// The strict JSON Schema as indented text.
pub fn json_schema_string() -> String {
    serde_json::to_string_pretty(&json_schema()).unwrap_or_default() + "\n"
}

/// Rewrites a schemars schema, in place, into the strict dialect.
pub fn strictify(v: &mut Value) {
    match v {
        Value::Object(map) => {
            strictify_object(map);
            for (key, child) in map.iter_mut() {
                match (key.as_str(), child) {
                    // Maps from names to schemas: recurse into the schemas.
                    ("properties" | "$defs" | "definitions", Value::Object(named)) => {
                        named.values_mut().for_each(strictify)
                    }
                    (_, child) => strictify(child),
                }
            }
        }
        Value::Array(items) => items.iter_mut().for_each(strictify),
        _ => {}
    }
}

fn strictify_object(map: &mut Map<String, Value>) {
    if map.contains_key("$ref") {
        map.retain(|k, _| k == "$ref");
        return;
    }
    for key in [
        "format",
        "default",
        "minimum",
        "maximum",
        "exclusiveMinimum",
        "exclusiveMaximum",
        "examples",
        "$schema",
    ] {
        map.remove(key);
    }
    if let Some(one_of) = map.remove("oneOf") {
        match map.get_mut("anyOf") {
            Some(Value::Array(any)) => {
                if let Value::Array(more) = one_of {
                    any.extend(more);
                }
            }
            _ => {
                map.insert("anyOf".into(), one_of);
            }
        }
    }
    if let Some(c) = map.remove("const") {
        map.insert("enum".into(), Value::Array(vec![c]));
    }
    if let Some(Value::Object(props)) = map.get("properties") {
        let keys: Vec<Value> = props.keys().cloned().map(Value::String).collect();
        map.insert("required".into(), Value::Array(keys));
        map.insert("additionalProperties".into(), Value::Bool(false));
        map.insert("type".into(), Value::String("object".into()));
    } else if map.get("type") == Some(&Value::String("object".into())) {
        map.insert("additionalProperties".into(), Value::Bool(false));
        map.entry("properties")
            .or_insert_with(|| Value::Object(Map::new()));
        map.entry("required")
            .or_insert_with(|| Value::Array(Vec::new()));
    }
}
