//! Diagnostics: what the loaders and the checker report, with a stable
//! code, a severity, a message, help text, a JSON pointer into the AST and,
//! when the source text is known, a byte span. They render with miette for
//! people and serialize to JSON for the LLM repair round.

use miette::{GraphicalReportHandler, GraphicalTheme, LabeledSpan, NamedSource, SourceCode};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt;

/// How bad a finding is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Severity {
    /// The schedule runs, but probably not as meant.
    Warning,
    /// The schedule must not run.
    Error,
}

/// Stable diagnostic codes. The string form (`E101`, `W402`, ...) never
/// changes meaning; new codes get new numbers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Code {
    /// E001: the text does not parse.
    Syntax,
    /// E002: not valid JSON, or a value of the wrong shape.
    Json,
    /// E003: unsupported format version.
    Version,
    /// E101: an id is used twice (steps, guards, captures of a step).
    DuplicateId,
    /// E102: a step reference does not resolve.
    UnknownStep,
    /// E103: a step can never be reached.
    UnreachableStep,
    /// E104: a loop that is not bounded by `repeat ... at most N times`.
    UnboundedLoop,
    /// E105: the schedule has no steps.
    NoSteps,
    /// E106: a repeat bound outside 1..=10.
    RepeatBound,
    /// E107: `captured(name)` where no such capture is in scope.
    UnknownCapture,
    /// E108: predicate nesting deeper than 4.
    NestingTooDeep,
    /// E109: `all()` or `any()` without operands.
    EmptyCombinator,
    /// E110: an id that is not an identifier.
    InvalidIdentifier,
    /// E111: a holding planner that changes lanes.
    HoldChangesLane,
    /// E201: a comparison of unlike quantities.
    UnitMismatch,
    /// E202: a value outside its sane range.
    OutOfRange,
    /// E203: a duration outside the scenario horizon, or a debounce not
    /// shorter than its timeout.
    DurationOutOfRange,
    /// E301: a right change from the rightmost lane.
    ChangeRightFromRightmost,
    /// E302: more left changes than there are lanes to the left.
    ChangeLeftFromLeftmost,
    /// E303: a speed target above the speed limit.
    SpeedAboveLimit,
    /// E304: an unknown point of interest.
    UnknownPoi,
    /// E305: a lane index beyond the road.
    LaneOutOfRoad,
    /// E401: the steps do not realize the behaviour sequence.
    BehaviourMismatch,
    /// W402: a predicate whose value is fixed when it starts being checked
    /// (it fires at once, or is constant).
    ConstantPredicate,
    /// W403: a predicate that cannot become true under the planner that
    /// runs while it is checked.
    ImpossiblePredicate,
    /// E404: the stated intents do not expand to the declared behaviours
    /// in this context, or a stated intent parameter is invalid.
    IntentMismatch,
}

impl Code {
    /// Every code, in order.
    pub const ALL: [Code; 26] = [
        Code::Syntax,
        Code::Json,
        Code::Version,
        Code::DuplicateId,
        Code::UnknownStep,
        Code::UnreachableStep,
        Code::UnboundedLoop,
        Code::NoSteps,
        Code::RepeatBound,
        Code::UnknownCapture,
        Code::NestingTooDeep,
        Code::EmptyCombinator,
        Code::InvalidIdentifier,
        Code::HoldChangesLane,
        Code::UnitMismatch,
        Code::OutOfRange,
        Code::DurationOutOfRange,
        Code::ChangeRightFromRightmost,
        Code::ChangeLeftFromLeftmost,
        Code::SpeedAboveLimit,
        Code::UnknownPoi,
        Code::LaneOutOfRoad,
        Code::BehaviourMismatch,
        Code::ConstantPredicate,
        Code::ImpossiblePredicate,
        Code::IntentMismatch,
    ];

    /// The stable string form.
    pub fn as_str(self) -> &'static str {
        match self {
            Code::Syntax => "E001",
            Code::Json => "E002",
            Code::Version => "E003",
            Code::DuplicateId => "E101",
            Code::UnknownStep => "E102",
            Code::UnreachableStep => "E103",
            Code::UnboundedLoop => "E104",
            Code::NoSteps => "E105",
            Code::RepeatBound => "E106",
            Code::UnknownCapture => "E107",
            Code::NestingTooDeep => "E108",
            Code::EmptyCombinator => "E109",
            Code::InvalidIdentifier => "E110",
            Code::HoldChangesLane => "E111",
            Code::UnitMismatch => "E201",
            Code::OutOfRange => "E202",
            Code::DurationOutOfRange => "E203",
            Code::ChangeRightFromRightmost => "E301",
            Code::ChangeLeftFromLeftmost => "E302",
            Code::SpeedAboveLimit => "E303",
            Code::UnknownPoi => "E304",
            Code::LaneOutOfRoad => "E305",
            Code::BehaviourMismatch => "E401",
            Code::ConstantPredicate => "W402",
            Code::ImpossiblePredicate => "W403",
            Code::IntentMismatch => "E404",
        }
    }

    /// A short kebab-case name.
    pub fn name(self) -> &'static str {
        match self {
            Code::Syntax => "syntax",
            Code::Json => "json",
            Code::Version => "version",
            Code::DuplicateId => "duplicate-id",
            Code::UnknownStep => "unknown-step",
            Code::UnreachableStep => "unreachable-step",
            Code::UnboundedLoop => "unbounded-loop",
            Code::NoSteps => "no-steps",
            Code::RepeatBound => "repeat-bound",
            Code::UnknownCapture => "unknown-capture",
            Code::NestingTooDeep => "nesting-too-deep",
            Code::EmptyCombinator => "empty-combinator",
            Code::InvalidIdentifier => "invalid-identifier",
            Code::HoldChangesLane => "hold-changes-lane",
            Code::UnitMismatch => "unit-mismatch",
            Code::OutOfRange => "out-of-range",
            Code::DurationOutOfRange => "duration-out-of-range",
            Code::ChangeRightFromRightmost => "change-right-from-rightmost",
            Code::ChangeLeftFromLeftmost => "change-left-from-leftmost",
            Code::SpeedAboveLimit => "speed-above-limit",
            Code::UnknownPoi => "unknown-poi",
            Code::LaneOutOfRoad => "lane-out-of-road",
            Code::BehaviourMismatch => "behaviour-mismatch",
            Code::ConstantPredicate => "constant-predicate",
            Code::ImpossiblePredicate => "impossible-predicate",
            Code::IntentMismatch => "intent-mismatch",
        }
    }

    /// The severity findings with this code have.
    pub fn severity(self) -> Severity {
        if self.as_str().starts_with('W') {
            Severity::Warning
        } else {
            Severity::Error
        }
    }
}

impl fmt::Display for Code {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl Serialize for Code {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

/// A byte range in the source text.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub struct Span {
    /// Byte offset of the start.
    pub offset: usize,
    /// Length in bytes.
    pub len: usize,
}

impl Span {
    /// A span from `start` to `end` (exclusive).
    pub fn new(start: usize, end: usize) -> Span {
        Span {
            offset: start,
            len: end.saturating_sub(start),
        }
    }

    /// One past the last byte.
    pub fn end(&self) -> usize {
        self.offset + self.len
    }
}

/// Spans of AST nodes in a source text, keyed by JSON pointer.
pub type SpanMap = BTreeMap<String, Span>;

/// Looks up the span of `pointer`, falling back to its nearest ancestor.
pub fn span_for(spans: &SpanMap, pointer: &str) -> Option<Span> {
    let mut p = pointer;
    loop {
        if let Some(s) = spans.get(p) {
            return Some(*s);
        }
        match p.rfind('/') {
            Some(i) => p = &p[..i],
            None => return None,
        }
    }
}

/// One finding.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Diagnostic {
    /// Stable code.
    pub code: Code,
    /// Severity.
    pub severity: Severity,
    /// What is wrong.
    pub message: String,
    /// How to fix it.
    pub help: String,
    /// JSON pointer of the offending node (RFC 6901; empty = the root).
    pub pointer: String,
    /// Byte span in the source text, when known.
    pub span: Option<Span>,
}

impl Diagnostic {
    /// A finding with the code's default severity and no span.
    pub fn new(
        code: Code,
        pointer: impl Into<String>,
        message: impl Into<String>,
        help: impl Into<String>,
    ) -> Diagnostic {
        Diagnostic {
            code,
            severity: code.severity(),
            message: message.into(),
            help: help.into(),
            pointer: pointer.into(),
            span: None,
        }
    }

    /// Whether this is an error.
    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }

    /// Fills in the span from a span map, if not yet set.
    pub fn locate(&mut self, spans: &SpanMap) {
        if self.span.is_none() {
            self.span = span_for(spans, &self.pointer);
        }
    }
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let sev = match self.severity {
            Severity::Error => "error",
            Severity::Warning => "warning",
        };
        let at = if self.pointer.is_empty() {
            "/"
        } else {
            &self.pointer
        };
        write!(f, "{sev}[{}] at {at}: {}", self.code, self.message)
    }
}

impl std::error::Error for Diagnostic {}

/// Whether any finding is an error.
pub fn has_errors(diagnostics: &[Diagnostic]) -> bool {
    diagnostics.iter().any(Diagnostic::is_error)
}

/// A diagnostic paired with its source, for miette rendering.
#[derive(Debug)]
pub struct Rendered {
    diagnostic: Diagnostic,
    source: NamedSource<String>,
}

impl Rendered {
    /// Pairs a diagnostic with the named source text it points into.
    pub fn new(diagnostic: Diagnostic, name: &str, text: &str) -> Rendered {
        Rendered {
            diagnostic,
            source: NamedSource::new(name, text.to_string()),
        }
    }
}

impl fmt::Display for Rendered {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.diagnostic.message)
    }
}

impl std::error::Error for Rendered {}

impl miette::Diagnostic for Rendered {
    fn code<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        Some(Box::new(format!(
            "{} {}",
            self.diagnostic.code,
            self.diagnostic.code.name()
        )))
    }

    fn severity(&self) -> Option<miette::Severity> {
        Some(match self.diagnostic.severity {
            Severity::Error => miette::Severity::Error,
            Severity::Warning => miette::Severity::Warning,
        })
    }

    fn help<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        if self.diagnostic.help.is_empty() {
            None
        } else {
            Some(Box::new(&self.diagnostic.help))
        }
    }

    fn source_code(&self) -> Option<&dyn SourceCode> {
        self.diagnostic
            .span
            .map(|_| &self.source as &dyn SourceCode)
    }

    fn labels(&self) -> Option<Box<dyn Iterator<Item = LabeledSpan> + '_>> {
        let span = self.diagnostic.span?;
        let label = if self.diagnostic.pointer.is_empty() {
            "here".to_string()
        } else {
            self.diagnostic.pointer.clone()
        };
        Some(Box::new(std::iter::once(LabeledSpan::new(
            Some(label),
            span.offset,
            span.len.max(1),
        ))))
    }
}

/// Renders findings for people with miette (no colours), one block each.
pub fn render_text(diagnostics: &[Diagnostic], name: &str, text: &str) -> String {
    let handler = GraphicalReportHandler::new_themed(GraphicalTheme::unicode_nocolor());
    let mut out = String::new();
    for d in diagnostics {
        let r = Rendered::new(d.clone(), name, text);
        if handler.render_report(&mut out, &r).is_err() {
            out.push_str(&d.to_string());
            out.push('\n');
        }
    }
    out
}

/// 1-based line and column of a byte offset.
pub fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text.as_bytes()[..offset];
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let line_start = before
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |i| i + 1);
    let column = String::from_utf8_lossy(&before[line_start..])
        .chars()
        .count()
        + 1;
    (line, column)
}

/// Serializes findings as a JSON array for machines (the LLM repair round):
/// each has `code`, `name`, `severity`, `message`, `help`, `pointer`, and,
/// when the source text is known, `span` with `offset`, `len`, `line` and
/// `column`.
pub fn to_json(diagnostics: &[Diagnostic], text: Option<&str>) -> serde_json::Value {
    let items = diagnostics
        .iter()
        .map(|d| {
            let span = match (d.span, text) {
                (Some(s), Some(t)) => {
                    let (line, column) = line_column(t, s.offset);
                    serde_json::json!({"offset": s.offset, "len": s.len, "line": line, "column": column})
                }
                (Some(s), None) => serde_json::json!({"offset": s.offset, "len": s.len}),
                (None, _) => serde_json::Value::Null,
            };
            serde_json::json!({
                "code": d.code.as_str(),
                "name": d.code.name(),
                "severity": d.severity,
                "message": d.message,
                "help": d.help,
                "pointer": d.pointer,
                "span": span,
            })
        })
        .collect();
    serde_json::Value::Array(items)
}
