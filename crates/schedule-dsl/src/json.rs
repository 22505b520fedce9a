//! The JSON wire format: loading with errors that say where (JSON pointer
//! and byte span), and a locator that maps every value's pointer to its
//! span so checker findings can be shown in the JSON text.

use crate::ast::Schedule;
use crate::diagnostic::{Code, Diagnostic, Span, SpanMap};

/// Parses a schedule from JSON text. Unknown fields, wrong types and
/// malformed JSON come back as one [`Code::Json`] diagnostic with the
/// pointer and span of the offending value.
pub fn load_json(text: &str) -> Result<(Schedule, SpanMap), Diagnostic> {
    let de = &mut serde_json::Deserializer::from_str(text);
    let parsed: Result<Schedule, _> = serde_path_to_error::deserialize(de);
    let schedule = match parsed {
        Ok(s) => s,
        Err(e) => {
            let pointer = pointer_of(e.path());
            let inner = e.into_inner();
            let spans = locate(text);
            let span = if inner.line() > 0 {
                let at = offset_of(text, inner.line(), inner.column());
                Some(Span::new(at.saturating_sub(1), at))
            } else {
                crate::diagnostic::span_for(&spans, &pointer)
            };
            let mut d = Diagnostic::new(
                Code::Json,
                pointer,
                inner.to_string(),
                "the schedule must match the JSON Schema printed by `point-bench schema`",
            );
            d.span = span;
            return Err(d);
        }
    };
    // Deserialization consumed the whole document, so it is valid JSON.
    let spans = locate(text);
    // serde refuses unknown fields of structs and struct variants, but not
    // of unit variants in tagged unions (`{"q": "speed", "x": 1}`): compare
    // the keys with the canonical serialization, which has every field.
    if let (Ok(input), Ok(canonical)) = (
        serde_json::from_str::<serde_json::Value>(text),
        serde_json::to_value(&schedule),
    ) && let Some((pointer, key, expected)) = unknown_field(&input, &canonical, String::new())
    {
        let mut d = Diagnostic::new(
            Code::Json,
            pointer.clone(),
            format!("unknown field `{key}`, expected one of {expected}"),
            "the schedule must match the JSON Schema printed by `point-bench schema`",
        );
        d.span = crate::diagnostic::span_for(&spans, &pointer);
        return Err(d);
    }
    Ok((schedule, spans))
}

/// The first key of `input` that `canonical` lacks: its pointer, the key
/// and the keys expected there.
fn unknown_field(
    input: &serde_json::Value,
    canonical: &serde_json::Value,
    pointer: String,
) -> Option<(String, String, String)> {
    use serde_json::Value;
    match (input, canonical) {
        (Value::Object(a), Value::Object(b)) => {
            for (k, v) in a {
                let here = format!("{pointer}/{}", escape(k));
                match b.get(k) {
                    None => {
                        let expected: Vec<String> = b.keys().map(|k| format!("`{k}`")).collect();
                        return Some((here, k.clone(), expected.join(", ")));
                    }
                    Some(w) => {
                        if let Some(found) = unknown_field(v, w, here) {
                            return Some(found);
                        }
                    }
                }
            }
            None
        }
        (Value::Array(a), Value::Array(b)) => a
            .iter()
            .zip(b)
            .enumerate()
            .find_map(|(i, (v, w))| unknown_field(v, w, format!("{pointer}/{i}"))),
        _ => None,
    }
}

/// Serializes a schedule as indented JSON (every optional field present,
/// `null` when absent).
pub fn to_json_pretty(schedule: &Schedule) -> String {
    serde_json::to_string_pretty(schedule).unwrap_or_default() + "\n"
}

fn pointer_of(path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let mut out = String::new();
    for seg in path.iter() {
        match seg {
            Segment::Seq { index } => {
                out.push('/');
                out.push_str(&index.to_string());
            }
            Segment::Map { key } => {
                out.push('/');
                out.push_str(&escape(key));
            }
            Segment::Enum { .. } | Segment::Unknown => {}
        }
    }
    out
}

/// Escapes a key for a JSON pointer (RFC 6901).
pub fn escape(key: &str) -> String {
    key.replace('~', "~0").replace('/', "~1")
}

fn offset_of(text: &str, line: usize, column: usize) -> usize {
    let mut offset = 0;
    for (i, l) in text.split_inclusive('\n').enumerate() {
        if i + 1 == line {
            return (offset + column).min(text.len());
        }
        offset += l.len();
    }
    text.len()
}

/// Maps the pointer of every value in a JSON document to its span. Returns
/// what it could map when the text is not valid JSON.
pub fn locate(text: &str) -> SpanMap {
    let mut l = Locator {
        b: text.as_bytes(),
        i: 0,
        spans: SpanMap::new(),
    };
    l.value(String::new(), 0);
    l.spans
}

struct Locator<'a> {
    b: &'a [u8],
    i: usize,
    spans: SpanMap,
}

impl Locator<'_> {
    fn ws(&mut self) {
        while self.i < self.b.len() && self.b[self.i].is_ascii_whitespace() {
            self.i += 1;
        }
    }

    fn string(&mut self) -> Option<String> {
        let start = self.i;
        self.i += 1;
        while self.i < self.b.len() {
            match self.b[self.i] {
                b'\\' => self.i += 2,
                b'"' => {
                    self.i += 1;
                    let raw = std::str::from_utf8(&self.b[start..self.i]).ok()?;
                    return serde_json::from_str(raw).ok();
                }
                _ => self.i += 1,
            }
        }
        None
    }

    fn value(&mut self, pointer: String, depth: usize) -> Option<()> {
        if depth > 256 {
            return None;
        }
        self.ws();
        let start = self.i;
        match *self.b.get(self.i)? {
            b'{' => {
                self.i += 1;
                loop {
                    self.ws();
                    match *self.b.get(self.i)? {
                        b'}' => {
                            self.i += 1;
                            break;
                        }
                        b',' => self.i += 1,
                        b'"' => {
                            let key = self.string()?;
                            self.ws();
                            if self.b.get(self.i) != Some(&b':') {
                                return None;
                            }
                            self.i += 1;
                            self.value(format!("{pointer}/{}", escape(&key)), depth + 1)?;
                        }
                        _ => return None,
                    }
                }
            }
            b'[' => {
                self.i += 1;
                let mut k = 0;
                loop {
                    self.ws();
                    match *self.b.get(self.i)? {
                        b']' => {
                            self.i += 1;
                            break;
                        }
                        b',' => self.i += 1,
                        _ => {
                            self.value(format!("{pointer}/{k}"), depth + 1)?;
                            k += 1;
                        }
                    }
                }
            }
            b'"' => {
                self.string()?;
            }
            _ => {
                while self.i < self.b.len()
                    && !matches!(self.b[self.i], b',' | b'}' | b']')
                    && !self.b[self.i].is_ascii_whitespace()
                {
                    self.i += 1;
                }
                if self.i == start {
                    return None;
                }
            }
        }
        self.spans.insert(pointer, Span::new(start, self.i));
        Some(())
    }
}
