//! Recursive-descent parser for the text syntax. It records the span of
//! every AST node under the node's JSON pointer, so the checker's findings
//! (which carry pointers) can be shown in the text.

use super::lexer::{Tok, Token, lex};
use crate::ast::*;
use crate::diagnostic::{Code, Diagnostic, Span, SpanMap};
use crate::intent::{Intent, IntentSpec};

/// The parser's own recursion limit for predicates and quantities, well
/// above the checker's [`MAX_PREDICATE_DEPTH`]: deeper input is rejected
/// instead of overflowing the stack.
pub const MAX_PARSE_DEPTH: usize = 32;

type PResult<T> = Result<T, Diagnostic>;

/// Parses a schedule, returning the AST and the spans of its nodes.
pub fn parse(src: &str) -> Result<(Schedule, SpanMap), Diagnostic> {
    let toks = lex(src)?;
    let mut p = Parser {
        toks,
        pos: 0,
        last_end: 0,
        spans: SpanMap::new(),
        path: Vec::new(),
        depth: 0,
    };
    let schedule = p.schedule()?;
    Ok((schedule, p.spans))
}

struct Parser {
    toks: Vec<Token>,
    pos: usize,
    last_end: usize,
    spans: SpanMap,
    path: Vec<String>,
    depth: usize,
}

const PLANNERS: &str = "keep_lane, change_left, change_right, accelerate, decelerate";
const VEHICLES: &str = "lead, rear, left_lead, left_rear, right_lead, right_rear, captured(name)";

impl Parser {
    fn pointer(&self) -> String {
        self.path.iter().map(|s| format!("/{s}")).collect()
    }

    fn peek(&self) -> &Token {
        &self.toks[self.pos.min(self.toks.len() - 1)]
    }

    fn bump(&mut self) -> Token {
        let t = self.peek().clone();
        if t.tok != Tok::Eof {
            self.pos += 1;
            self.last_end = t.span.end();
        }
        t
    }

    fn err_at(&self, code: Code, span: Span, message: String, help: &str) -> Diagnostic {
        let mut d = Diagnostic::new(code, self.pointer(), message, help);
        d.span = Some(span);
        d
    }

    fn unexpected(&self, expected: &str, help: &str) -> Diagnostic {
        let t = self.peek();
        self.err_at(
            Code::Syntax,
            t.span,
            format!("expected {expected}, found {}", t.tok.describe()),
            help,
        )
    }

    /// Runs `f` as the node at `seg` below the current path and records
    /// its span.
    fn node<T>(&mut self, seg: &str, f: impl FnOnce(&mut Self) -> PResult<T>) -> PResult<T> {
        self.path.push(seg.to_string());
        let start = self.peek().span.offset;
        let r = f(self);
        if r.is_ok() {
            let span = Span::new(start, self.last_end.max(start));
            self.spans.insert(self.pointer(), span);
        }
        self.path.pop();
        r
    }

    fn eat(&mut self, tok: &Tok) -> bool {
        if &self.peek().tok == tok {
            self.bump();
            true
        } else {
            false
        }
    }

    fn expect(&mut self, tok: Tok) -> PResult<()> {
        if self.eat(&tok) {
            Ok(())
        } else {
            Err(self.unexpected(&tok.describe(), ""))
        }
    }

    fn peek_kw(&self, kw: &str) -> bool {
        matches!(&self.peek().tok, Tok::Ident(s) if s == kw)
    }

    fn eat_kw(&mut self, kw: &str) -> bool {
        if self.peek_kw(kw) {
            self.bump();
            true
        } else {
            false
        }
    }

    fn expect_kw(&mut self, kw: &str, help: &str) -> PResult<()> {
        if self.eat_kw(kw) {
            Ok(())
        } else {
            Err(self.unexpected(&format!("`{kw}`"), help))
        }
    }

    fn ident(&mut self, what: &str) -> PResult<String> {
        match &self.peek().tok {
            Tok::Ident(s) => {
                let s = s.clone();
                self.bump();
                Ok(s)
            }
            _ => Err(self.unexpected(what, "identifiers look like `pass_left`")),
        }
    }

    fn string(&mut self, what: &str) -> PResult<String> {
        match &self.peek().tok {
            Tok::Str(s) => {
                let s = s.clone();
                self.bump();
                Ok(s)
            }
            _ => Err(self.unexpected(what, "strings are written in double quotes")),
        }
    }

    fn integer(&mut self, what: &str) -> PResult<u32> {
        let t = self.peek().clone();
        match &t.tok {
            Tok::Num(_, text) => match text.parse::<u32>() {
                Ok(v) => {
                    self.bump();
                    Ok(v)
                }
                Err(_) => Err(self.err_at(
                    Code::Syntax,
                    t.span,
                    format!("expected {what}, found `{text}`"),
                    "write a whole number such as 3",
                )),
            },
            _ => Err(self.unexpected(what, "write a whole number such as 3")),
        }
    }

    /// A number with a required unit, which must be `unit`.
    fn measure(&mut self, unit: Unit, what: &str) -> PResult<f64> {
        let t = self.peek().clone();
        let Tok::Num(value, text) = &t.tok else {
            return Err(self.unexpected(
                &format!("{what} in {}", unit.symbol()),
                &format!("for example `5 {}`", unit.symbol()),
            ));
        };
        let (value, text) = (*value, text.clone());
        self.bump();
        let u = self.peek().clone();
        match u.tok {
            Tok::Unit(got) if got == unit => {
                self.bump();
                Ok(value)
            }
            Tok::Unit(got) => Err(self.err_at(
                Code::UnitMismatch,
                Span::new(t.span.offset, u.span.end()),
                format!(
                    "{what} is {}, but `{text} {}` is {}",
                    unit.dimension(),
                    got.symbol(),
                    got.dimension()
                ),
                &format!("write it in {}", unit.symbol()),
            )),
            _ => Err(self.err_at(
                Code::Syntax,
                t.span,
                format!("`{text}` needs a unit: {what} is {}", unit.dimension()),
                &format!("write `{text} {}`", unit.symbol()),
            )),
        }
    }

    fn schedule(&mut self) -> PResult<Schedule> {
        let head = "a schedule begins with `schedule version 1`";
        self.expect_kw("schedule", head)?;
        self.expect_kw("version", head)?;
        let version = self.node("version", |p| p.integer("the version number"))?;
        self.expect_kw(
            "behaviours",
            "list the behaviour sequence: `behaviours [change_left, accelerate]`",
        )?;
        let behaviours = self.node("behaviours", |p| p.bracketed(Self::behaviour))?;
        let intents = if self.eat_kw("intents") {
            self.node("intents", |p| p.bracketed(Self::intent))?
        } else {
            Vec::new()
        };
        let rationale = if self.eat_kw("rationale") {
            self.node("rationale", |p| p.string("the rationale string"))?
        } else {
            String::new()
        };
        let mut steps = Vec::new();
        let mut guards = Vec::new();
        loop {
            if self.peek_kw("step") {
                let i = steps.len();
                steps.push(self.node(&format!("steps/{i}"), |p| p.step())?);
            } else if self.peek_kw("guard") {
                let i = guards.len();
                guards.push(self.node(&format!("guards/{i}"), |p| p.guard())?);
            } else if self.peek().tok == Tok::Eof {
                break;
            } else {
                return Err(self.unexpected(
                    "`step`, `guard` or end of input",
                    "steps look like `step name { plan ... done when ... timeout 5 s -> abort }`",
                ));
            }
        }
        Ok(Schedule {
            version,
            behaviours,
            intents,
            steps,
            guards,
            rationale,
        })
    }

    fn behaviour(&mut self) -> PResult<Behaviour> {
        let t = self.peek().clone();
        let name = self.ident("a behaviour")?;
        Behaviour::from_name(&name).ok_or_else(|| {
            self.err_at(
                Code::Syntax,
                t.span,
                format!("unknown behaviour `{name}`"),
                &format!("behaviours are {PLANNERS}"),
            )
        })
    }

    /// A bracketed, comma-separated list `[a, b, ...]`, each item parsed by
    /// `item` as the node at its index.
    fn bracketed<T>(&mut self, mut item: impl FnMut(&mut Self) -> PResult<T>) -> PResult<Vec<T>> {
        self.expect(Tok::LBracket)?;
        let mut out = Vec::new();
        if !self.eat(&Tok::RBracket) {
            loop {
                let i = out.len();
                out.push(self.node(&i.to_string(), &mut item)?);
                if self.eat(&Tok::RBracket) {
                    break;
                }
                self.expect(Tok::Comma)?;
            }
        }
        Ok(out)
    }

    /// One stated intent: `pull_over(place = "pharmacy")`,
    /// `decelerate(target_speed = 13.9 m/s)`, or a bare `change_left`.
    fn intent(&mut self) -> PResult<IntentSpec> {
        let t = self.peek().clone();
        let name = self.ident("an intent")?;
        let Some(intent) = Intent::from_name(&name) else {
            let all: Vec<&str> = Intent::ALL.iter().map(|i| i.name()).collect();
            return Err(self.err_at(
                Code::Syntax,
                t.span,
                format!("unknown intent `{name}`"),
                &format!("intents are {}", all.join(", ")),
            ));
        };
        let mut spec = IntentSpec::plain(intent);
        if !self.eat(&Tok::LParen) {
            return Ok(spec);
        }
        if self.eat(&Tok::RParen) {
            return Ok(spec);
        }
        loop {
            let t = self.peek().clone();
            let param = self.ident("an intent parameter")?;
            let twice = match param.as_str() {
                "place" => spec.place.is_some(),
                "target_speed" => spec.target_speed_mps.is_some(),
                _ => {
                    return Err(self.err_at(
                        Code::Syntax,
                        t.span,
                        format!("intent `{name}` has no parameter `{param}`"),
                        "intent parameters are place and target_speed",
                    ));
                }
            };
            if twice {
                return Err(self.err_at(
                    Code::Syntax,
                    t.span,
                    format!("parameter `{param}` is given twice"),
                    "",
                ));
            }
            self.expect(Tok::Eq)?;
            if param == "place" {
                spec.place = Some(self.node("place", |p| {
                    p.string("the name of a point of interest, in quotes")
                })?);
            } else {
                spec.target_speed_mps = Some(self.node("target_speed_mps", |p| {
                    p.measure(Unit::MPerS, "`target_speed`")
                })?);
            }
            if self.eat(&Tok::RParen) {
                break;
            }
            self.expect(Tok::Comma)?;
        }
        Ok(spec)
    }

    fn duplicate(&self, clause: &str, span: Span) -> Diagnostic {
        self.err_at(
            Code::Syntax,
            span,
            format!("`{clause}` is given twice"),
            "give each clause once per step",
        )
    }

    fn step(&mut self) -> PResult<Step> {
        self.expect_kw("step", "")?;
        let id = self.node("id", |p| p.ident("a step id"))?;
        self.expect(Tok::LBrace)?;
        let mut plan = None;
        let mut capture = Vec::new();
        let mut start = None;
        let mut done = None;
        let mut debounce = None;
        let mut repeat = None;
        let mut timeout = None;
        let mut next = None;
        let mut seen_next = false;
        loop {
            let t = self.peek().clone();
            let Tok::Ident(kw) = &t.tok else {
                if self.eat(&Tok::RBrace) {
                    break;
                }
                return Err(self.unexpected(
                    "a step clause or `}`",
                    "clauses: plan, capture, start when, done when, for, repeat, timeout, next",
                ));
            };
            let kw = kw.clone();
            let seen = |already: bool| {
                if already {
                    Err(self.duplicate(&kw, t.span))
                } else {
                    Ok(())
                }
            };
            match kw.as_str() {
                "plan" => {
                    seen(plan.is_some())?;
                    self.bump();
                    plan = Some(self.node("plan", |p| p.call())?);
                }
                "capture" => {
                    self.bump();
                    let k = capture.len();
                    capture.push(self.node(&format!("capture/{k}"), |p| {
                        let name = p.node("name", |p| p.ident("a capture name"))?;
                        p.expect(Tok::Eq)?;
                        let vehicle = p.node("vehicle", |p| {
                            let t = p.peek().clone();
                            let s = p.ident("a vehicle slot")?;
                            VehicleSlot::from_name(&s).ok_or_else(|| {
                                p.err_at(
                                    Code::Syntax,
                                    t.span,
                                    format!("unknown vehicle slot `{s}`"),
                                    "slots are lead, rear, left_lead, left_rear, right_lead, right_rear",
                                )
                            })
                        })?;
                        Ok(Capture { name, vehicle })
                    })?);
                }
                "start" => {
                    seen(start.is_some())?;
                    self.bump();
                    start = Some(self.node("start", |p| {
                        p.expect_kw("when", "write `start when <predicate> hold <planner call>`")?;
                        let when = p.node("when", |p| p.predicate())?;
                        p.expect_kw(
                            "hold",
                            "say which planner holds meanwhile: `hold keep_lane()`",
                        )?;
                        let hold = p.node("hold", |p| p.call())?;
                        Ok(StartCondition { when, hold })
                    })?);
                }
                "done" => {
                    seen(done.is_some())?;
                    self.bump();
                    self.expect_kw("when", "write `done when <predicate>`")?;
                    done = Some(self.node("done", |p| p.predicate())?);
                }
                "for" => {
                    seen(debounce.is_some())?;
                    self.bump();
                    debounce = Some(self.node("for", |p| p.measure(Unit::S, "the debounce"))?);
                }
                "repeat" => {
                    seen(repeat.is_some())?;
                    self.bump();
                    repeat = Some(self.node("repeat", |p| {
                        let help = "write `repeat until <predicate> at most N times`";
                        p.expect_kw("until", help)?;
                        let until = p.node("until", |p| p.predicate())?;
                        p.expect_kw("at", help)?;
                        p.expect_kw("most", help)?;
                        let max_times = p.node("max_times", |p| p.integer("the bound"))?;
                        p.expect_kw("times", help)?;
                        Ok(Repeat { until, max_times })
                    })?);
                }
                "timeout" => {
                    seen(timeout.is_some())?;
                    self.bump();
                    timeout = Some(self.node("timeout", |p| {
                        let after = p.node("after", |p| p.measure(Unit::S, "the timeout"))?;
                        p.expect(Tok::Arrow)?;
                        let then = p.node("then", |p| p.on_timeout())?;
                        Ok(Timeout { after, then })
                    })?);
                }
                "next" => {
                    seen(seen_next)?;
                    seen_next = true;
                    self.bump();
                    next = self.node("next", |p| {
                        let s = p.ident("a step id or `end`")?;
                        Ok((s != "end").then_some(s))
                    })?;
                }
                _ => {
                    return Err(self.unexpected(
                        "a step clause or `}`",
                        "clauses: plan, capture, start when, done when, for, repeat, timeout, next",
                    ));
                }
            }
        }
        let close = Span::new(self.last_end.saturating_sub(1), self.last_end);
        let missing = |what: &str, example: &str| {
            self.err_at(
                Code::Syntax,
                close,
                format!("step `{id}` has no `{what}` clause"),
                &format!("add e.g. `{example}`"),
            )
        };
        let plan = plan.ok_or_else(|| missing("plan", "plan keep_lane()"))?;
        let done = done.ok_or_else(|| missing("done when", "done when elapsed >= 3 s"))?;
        let timeout = timeout.ok_or_else(|| missing("timeout", "timeout 10 s -> abort"))?;
        Ok(Step {
            id,
            plan,
            capture,
            start,
            done,
            debounce,
            repeat,
            timeout,
            next,
        })
    }

    fn on_timeout(&mut self) -> PResult<OnTimeout> {
        let help = "after a timeout: `abort`, `skip` or `goto <step>`";
        if self.eat_kw("abort") {
            Ok(OnTimeout::Abort)
        } else if self.eat_kw("skip") {
            Ok(OnTimeout::Skip)
        } else if self.eat_kw("goto") {
            let step = self.node("step", |p| p.ident("a step id"))?;
            Ok(OnTimeout::Goto { step })
        } else {
            Err(self.unexpected("`abort`, `skip` or `goto`", help))
        }
    }

    fn guard(&mut self) -> PResult<Guard> {
        self.expect_kw("guard", "")?;
        let id = self.node("id", |p| p.ident("a guard id"))?;
        self.expect(Tok::LBrace)?;
        self.expect_kw("when", "a guard begins with `when <predicate>`")?;
        let when = self.node("when", |p| p.predicate())?;
        let debounce = if self.eat_kw("for") {
            Some(self.node("for", |p| p.measure(Unit::S, "the debounce"))?)
        } else {
            None
        };
        self.expect_kw(
            "then",
            "say what the guard does: `then abort`, `then goto <step>` or `then switch <call>`",
        )?;
        let then = self.node("then", |p| {
            if p.eat_kw("abort") {
                Ok(GuardAction::Abort)
            } else if p.eat_kw("goto") {
                let step = p.node("step", |p| p.ident("a step id"))?;
                Ok(GuardAction::Goto { step })
            } else if p.eat_kw("switch") {
                let plan = p.node("plan", |p| p.call())?;
                Ok(GuardAction::Switch { plan })
            } else {
                Err(p.unexpected("`abort`, `goto` or `switch`", ""))
            }
        })?;
        self.expect(Tok::RBrace)?;
        Ok(Guard {
            id,
            when,
            debounce,
            then,
        })
    }

    fn call(&mut self) -> PResult<PlannerCall> {
        let t = self.peek().clone();
        let name = self.ident("a planner")?;
        let Some(kind) = Behaviour::from_name(&name) else {
            return Err(self.err_at(
                Code::Syntax,
                t.span,
                format!("unknown planner `{name}`"),
                &format!("planners are {PLANNERS}"),
            ));
        };
        let allowed: &[(&str, Option<Unit>)] = match kind {
            Behaviour::KeepLane => &[
                ("target_speed", Some(Unit::MPerS)),
                ("headway", Some(Unit::S)),
            ],
            Behaviour::ChangeLeft | Behaviour::ChangeRight => {
                &[("target_speed", Some(Unit::MPerS))]
            }
            Behaviour::Accelerate => &[
                ("target_speed", Some(Unit::MPerS)),
                ("accel", Some(Unit::MPerS2)),
            ],
            Behaviour::Decelerate => &[
                ("target_speed", Some(Unit::MPerS)),
                ("decel", Some(Unit::MPerS2)),
                ("stop_at", None),
            ],
        };
        let names: Vec<&str> = allowed.iter().map(|(n, _)| *n).collect();
        let mut nums: Vec<(&str, f64)> = Vec::new();
        let mut stop_at: Option<String> = None;
        self.expect(Tok::LParen)?;
        if !self.eat(&Tok::RParen) {
            loop {
                let t = self.peek().clone();
                let param = self.ident("a parameter name")?;
                let Some(&(pname, unit)) = allowed.iter().find(|(n, _)| *n == param) else {
                    return Err(self.err_at(
                        Code::Syntax,
                        t.span,
                        format!("`{name}` has no parameter `{param}`"),
                        &format!("its parameters are {}", names.join(", ")),
                    ));
                };
                if nums.iter().any(|(n, _)| *n == pname)
                    || (pname == "stop_at" && stop_at.is_some())
                {
                    return Err(self.err_at(
                        Code::Syntax,
                        t.span,
                        format!("parameter `{param}` is given twice"),
                        "",
                    ));
                }
                self.expect(Tok::Eq)?;
                match unit {
                    Some(unit) => {
                        let v = self.node(pname, |p| p.measure(unit, &format!("`{pname}`")))?;
                        nums.push((pname, v));
                    }
                    None => {
                        stop_at = Some(self.node(pname, |p| {
                            p.string("the name of a point of interest, in quotes")
                        })?);
                    }
                }
                if self.eat(&Tok::RParen) {
                    break;
                }
                self.expect(Tok::Comma)?;
            }
        }
        let get = |n: &str| nums.iter().find(|(k, _)| *k == n).map(|(_, v)| *v);
        let close = Span::new(self.last_end.saturating_sub(1), self.last_end);
        let required = |n: &str| {
            get(n).ok_or_else(|| {
                self.err_at(
                    Code::Syntax,
                    close,
                    format!("`{name}` needs `{n}`"),
                    &format!("its parameters are {}", names.join(", ")),
                )
            })
        };
        Ok(match kind {
            Behaviour::KeepLane => PlannerCall::KeepLane {
                target_speed: get("target_speed"),
                headway: get("headway"),
            },
            Behaviour::ChangeLeft => PlannerCall::ChangeLeft {
                target_speed: get("target_speed"),
            },
            Behaviour::ChangeRight => PlannerCall::ChangeRight {
                target_speed: get("target_speed"),
            },
            Behaviour::Accelerate => PlannerCall::Accelerate {
                target_speed: required("target_speed")?,
                accel: required("accel")?,
            },
            Behaviour::Decelerate => PlannerCall::Decelerate {
                target_speed: required("target_speed")?,
                decel: required("decel")?,
                stop_at,
            },
        })
    }

    fn deeper<T>(&mut self, f: impl FnOnce(&mut Self) -> PResult<T>) -> PResult<T> {
        if self.depth >= MAX_PARSE_DEPTH {
            let span = self.peek().span;
            return Err(self.err_at(
                Code::NestingTooDeep,
                span,
                format!("nesting deeper than {MAX_PARSE_DEPTH} levels"),
                "predicates may nest at most 4 deep; flatten with all(...) / any(...)",
            ));
        }
        self.depth += 1;
        let r = f(self);
        self.depth -= 1;
        r
    }

    fn args(&mut self, field: &str) -> PResult<Vec<Predicate>> {
        self.node(field, |p| {
            p.expect(Tok::LParen)?;
            let mut out = Vec::new();
            if !p.eat(&Tok::RParen) {
                loop {
                    let i = out.len();
                    out.push(p.node(&i.to_string(), |p| p.predicate())?);
                    if p.eat(&Tok::RParen) {
                        break;
                    }
                    p.expect(Tok::Comma)?;
                }
            }
            Ok(out)
        })
    }

    fn paren<T>(&mut self, f: impl FnOnce(&mut Self) -> PResult<T>) -> PResult<T> {
        self.expect(Tok::LParen)?;
        let v = f(self)?;
        self.expect(Tok::RParen)?;
        Ok(v)
    }

    fn predicate(&mut self) -> PResult<Predicate> {
        self.deeper(|p| {
            let t = p.peek().clone();
            if let Tok::Ident(kw) = &t.tok {
                let pred = match kw.as_str() {
                    "all" | "any" => {
                        p.bump();
                        let args = p.args("args")?;
                        Some(if kw == "all" {
                            Predicate::All { args }
                        } else {
                            Predicate::Any { args }
                        })
                    }
                    "not" => {
                        p.bump();
                        let arg = p.paren(|p| p.node("arg", |p| p.predicate()))?;
                        Some(Predicate::Not { arg: Box::new(arg) })
                    }
                    "lane_exists" => {
                        p.bump();
                        let side = p.paren(|p| {
                            p.node("side", |p| {
                                if p.eat_kw("left") {
                                    Ok(Neighbour::Left)
                                } else if p.eat_kw("right") {
                                    Ok(Neighbour::Right)
                                } else {
                                    Err(p.unexpected("`left` or `right`", ""))
                                }
                            })
                        })?;
                        Some(Predicate::LaneExists { side })
                    }
                    "is_rightmost" => {
                        p.bump();
                        Some(Predicate::IsRightmost)
                    }
                    "is_leftmost" => {
                        p.bump();
                        Some(Predicate::IsLeftmost)
                    }
                    "in_lane" => {
                        p.bump();
                        let lane = p.paren(|p| {
                            p.node("lane", |p| {
                                if p.eat_kw("target") {
                                    Ok(LaneRef::Target)
                                } else if p.eat_kw("start") {
                                    Ok(LaneRef::Start)
                                } else if matches!(p.peek().tok, Tok::Num(..)) {
                                    let index = p.node("index", |p| p.integer("a lane index"))?;
                                    Ok(LaneRef::Index { index })
                                } else {
                                    Err(p.unexpected(
                                        "`target`, `start` or a lane index",
                                        "lane indices count from the right: 0 = rightmost",
                                    ))
                                }
                            })
                        })?;
                        Some(Predicate::InLane { lane })
                    }
                    "planner_is" => {
                        p.bump();
                        let status = p.paren(|p| {
                            p.node("status", |p| {
                                if p.eat_kw("running") {
                                    Ok(PlannerStatus::Running)
                                } else if p.eat_kw("blocked") {
                                    Ok(PlannerStatus::Blocked)
                                } else if p.eat_kw("done") {
                                    Ok(PlannerStatus::Done)
                                } else {
                                    Err(p.unexpected("`running`, `blocked` or `done`", ""))
                                }
                            })
                        })?;
                        Some(Predicate::PlannerIs { status })
                    }
                    _ => None,
                };
                if let Some(pred) = pred {
                    return Ok(pred);
                }
            }
            let lhs = p.node("lhs", |p| p.quantity())?;
            let cmp = p.node("cmp", |p| {
                let t = p.bump();
                match &t.tok {
                    Tok::Lt => Ok(CmpOp::Lt),
                    Tok::Le => Ok(CmpOp::Le),
                    Tok::Gt => Ok(CmpOp::Gt),
                    Tok::Ge => Ok(CmpOp::Ge),
                    Tok::Ident(s) if s == "lt" => Ok(CmpOp::Lt),
                    Tok::Ident(s) if s == "le" => Ok(CmpOp::Le),
                    Tok::Ident(s) if s == "gt" => Ok(CmpOp::Gt),
                    Tok::Ident(s) if s == "ge" => Ok(CmpOp::Ge),
                    other => Err(p.err_at(
                        Code::Syntax,
                        t.span,
                        format!(
                            "expected a comparison (<, <=, >, >=), found {}",
                            other.describe()
                        ),
                        "a comparison reads like `speed > 20 m/s`",
                    )),
                }
            })?;
            let rhs = p.node("rhs", |p| p.quantity())?;
            Ok(Predicate::Compare { cmp, lhs, rhs })
        })
    }

    fn vehicle(&mut self) -> PResult<VehicleRef> {
        self.node("vehicle", |p| {
            let t = p.peek().clone();
            let name = p.ident("a vehicle")?;
            if name == "captured" {
                let name = p.paren(|p| p.node("name", |p| p.ident("a capture name")))?;
                return Ok(VehicleRef::Captured { name });
            }
            VehicleSlot::from_name(&name)
                .map(VehicleRef::of_slot)
                .ok_or_else(|| {
                    p.err_at(
                        Code::Syntax,
                        t.span,
                        format!("unknown vehicle `{name}`"),
                        &format!("vehicles are {VEHICLES}"),
                    )
                })
        })
    }

    fn quantity(&mut self) -> PResult<Quantity> {
        self.deeper(|p| {
            let t = p.peek().clone();
            match &t.tok {
                Tok::Num(value, _) => {
                    let value = *value;
                    p.node("value", |p| {
                        p.bump();
                        Ok(())
                    })?;
                    let unit = match p.peek().tok {
                        Tok::Unit(u) => p.node("unit", |p| {
                            p.bump();
                            Ok(u)
                        })?,
                        _ => Unit::Lanes,
                    };
                    Ok(Quantity::Const { value, unit })
                }
                Tok::Ident(name) => {
                    let name = name.clone();
                    p.bump();
                    Ok(match name.as_str() {
                        "speed" => Quantity::Speed,
                        "accel" => Quantity::Accel,
                        "speed_limit" => Quantity::SpeedLimit,
                        "lane_index" => Quantity::LaneIndex,
                        "lane_count" => Quantity::LaneCount,
                        "elapsed" => Quantity::Elapsed,
                        "traveled" => Quantity::Traveled,
                        "gap" => p.paren(|p| {
                            let lane = p.node("lane", |p| {
                                if p.eat_kw("current") {
                                    Ok(Lane::Current)
                                } else if p.eat_kw("left") {
                                    Ok(Lane::Left)
                                } else if p.eat_kw("right") {
                                    Ok(Lane::Right)
                                } else {
                                    Err(p.unexpected("`current`, `left` or `right`", ""))
                                }
                            })?;
                            p.expect(Tok::Comma)?;
                            let side = p.node("side", |p| {
                                if p.eat_kw("front") {
                                    Ok(GapSide::Front)
                                } else if p.eat_kw("rear") {
                                    Ok(GapSide::Rear)
                                } else {
                                    Err(p.unexpected("`front` or `rear`", ""))
                                }
                            })?;
                            Ok(Quantity::Gap { lane, side })
                        })?,
                        "rel_speed" => Quantity::RelSpeed {
                            vehicle: p.paren(|p| p.vehicle())?,
                        },
                        "ttc" => Quantity::Ttc {
                            vehicle: p.paren(|p| p.vehicle())?,
                        },
                        "headway" => Quantity::Headway {
                            vehicle: p.paren(|p| p.vehicle())?,
                        },
                        "ahead_of" => Quantity::AheadOf {
                            vehicle: p.paren(|p| p.vehicle())?,
                        },
                        "dist_to" => Quantity::DistTo {
                            poi: p.paren(|p| {
                                p.node("poi", |p| p.string("a point of interest in quotes"))
                            })?,
                        },
                        _ => {
                            return Err(p.err_at(
                                Code::Syntax,
                                t.span,
                                format!("unknown quantity or predicate `{name}`"),
                                "quantities: speed, accel, speed_limit, gap(lane, side), rel_speed(v), ttc(v), \
                                 headway(v), ahead_of(v), lane_index, lane_count, dist_to(\"poi\"), elapsed, \
                                 traveled, or a number with a unit",
                            ));
                        }
                    })
                }
                _ => Err(p.unexpected("a predicate or quantity", "")),
            }
        })
    }
}
