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

/// The strict JSON Schema as indented text, with every object's
/// properties (and `required`) in the AST's field order, discriminators
/// first: `behaviours` comes before `steps`, `id` and `plan` before the
/// triggers. Structured-output servers generate properties in schema
/// order, so this is the form to send (a `serde_json::Value` sorts keys).
pub fn json_schema_string() -> String {
    let mut out = String::new();
    write_ordered(&json_schema(), 0, &mut out);
    out.push('\n');
    out
}

/// Property order: discriminators, then the fields of each AST type in
/// declaration order.
pub const PROPERTY_ORDER: [&str; 49] = [
    "op",
    "q",
    "ref",
    "planner",
    "action",
    "kind",
    "version",
    "behaviours",
    "intents",
    "steps",
    "guards",
    "rationale",
    "id",
    "plan",
    "capture",
    "start",
    "done",
    "when",
    "hold",
    "for",
    "repeat",
    "until",
    "max_times",
    "timeout",
    "after",
    "then",
    "next",
    "step",
    "target_speed",
    "headway",
    "accel",
    "decel",
    "stop_at",
    "args",
    "arg",
    "cmp",
    "lhs",
    "rhs",
    "lane",
    "side",
    "status",
    "index",
    "name",
    "vehicle",
    "poi",
    "value",
    "intent",
    "place",
    "target_speed_mps",
];

fn rank(key: &str) -> (usize, &str) {
    let r = PROPERTY_ORDER
        .iter()
        .position(|k| *k == key)
        .unwrap_or(PROPERTY_ORDER.len() + usize::from(key != "unit"));
    (r, key)
}

fn write_ordered(v: &Value, indent: usize, out: &mut String) {
    let pad = |n: usize| "  ".repeat(n);
    match v {
        Value::Object(map) if !map.is_empty() => {
            out.push_str("{\n");
            let mut keys: Vec<&String> = map.keys().collect();
            keys.sort();
            for (i, key) in keys.iter().enumerate() {
                out.push_str(&pad(indent + 1));
                out.push_str(&Value::String((*key).clone()).to_string());
                out.push_str(": ");
                match (key.as_str(), &map[*key]) {
                    ("properties", Value::Object(props)) if !props.is_empty() => {
                        let mut names: Vec<&String> = props.keys().collect();
                        names.sort_by_key(|k| rank(k));
                        out.push_str("{\n");
                        for (j, name) in names.iter().enumerate() {
                            out.push_str(&pad(indent + 2));
                            out.push_str(&Value::String((*name).clone()).to_string());
                            out.push_str(": ");
                            write_ordered(&props[*name], indent + 2, out);
                            out.push_str(if j + 1 < names.len() { ",\n" } else { "\n" });
                        }
                        out.push_str(&pad(indent + 1));
                        out.push('}');
                    }
                    ("required", Value::Array(items)) => {
                        let mut items: Vec<&Value> = items.iter().collect();
                        items.sort_by_key(|k| rank(k.as_str().unwrap_or("")));
                        let v = Value::Array(items.into_iter().cloned().collect());
                        write_ordered(&v, indent + 1, out);
                    }
                    (_, child) => write_ordered(child, indent + 1, out),
                }
                out.push_str(if i + 1 < keys.len() { ",\n" } else { "\n" });
            }
            out.push_str(&pad(indent));
            out.push('}');
        }
        Value::Array(items) if !items.is_empty() => {
            out.push_str("[\n");
            for (i, item) in items.iter().enumerate() {
                out.push_str(&pad(indent + 1));
                write_ordered(item, indent + 1, out);
                out.push_str(if i + 1 < items.len() { ",\n" } else { "\n" });
            }
            out.push_str(&pad(indent));
            out.push(']');
        }
        other => out.push_str(&other.to_string()),
    }
}

/// Rewrites a schemars schema, in place, into the strict dialect.
pub fn strictify(v: &mut Value) {
    match v {
        Value::Object(map) => {
            for (key, child) in map.iter_mut() {
                match (key.as_str(), child) {
                    // Maps from names to schemas: recurse into the schemas.
                    ("properties" | "$defs" | "definitions", Value::Object(named)) => {
                        named.values_mut().for_each(strictify)
                    }
                    (_, child) => strictify(child),
                }
            }
            strictify_object(map);
        }
        Value::Array(items) => items.iter_mut().for_each(strictify),
        _ => {}
    }
}

/// Turns an `anyOf` of one-value string enums (schemars' form for
/// documented unit variants) into one `enum`, keeping the variants'
/// descriptions in the parent's description.
fn collapse_string_enums(map: &mut Map<String, Value>) {
    let Some(Value::Array(any)) = map.get("anyOf") else {
        return;
    };
    let mut values = Vec::new();
    let mut docs = Vec::new();
    for member in any {
        let single = member.get("type") == Some(&Value::String("string".into()))
            && member
                .get("enum")
                .and_then(Value::as_array)
                .is_some_and(|e| e.len() == 1 && e[0].is_string());
        if !single {
            return;
        }
        let value = member["enum"][0].clone();
        if let Some(d) = member.get("description").and_then(Value::as_str) {
            docs.push(format!(
                "{}: {}",
                value.as_str().unwrap_or(""),
                d.trim_end_matches('.')
            ));
        }
        values.push(value);
    }
    map.remove("anyOf");
    map.insert("type".into(), Value::String("string".into()));
    map.insert("enum".into(), Value::Array(values));
    if !docs.is_empty() {
        let base = map
            .get("description")
            .and_then(Value::as_str)
            .map(|d| format!("{d} "))
            .unwrap_or_default();
        map.insert(
            "description".into(),
            Value::String(format!("{base}{}", docs.join("; "))),
        );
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
    collapse_string_enums(map);
    if let Some(Value::Object(props)) = map.get("properties") {
        let mut names: Vec<&String> = props.keys().collect();
        names.sort_by_key(|k| rank(k));
        let keys: Vec<Value> = names.into_iter().cloned().map(Value::String).collect();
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
