//! Entry points for the fuzz targets (`fuzz/fuzz_targets/*.rs`) and their
//! proptest stand-in. Each takes arbitrary bytes and must never panic,
//! except on a genuine bug, which it reports with an assertion:
//! a parsed schedule must print, re-parse to the same AST and check.

use crate::ast::*;
use crate::checker::{check, walk};
use crate::context::Context;
use crate::diagnostic::{render_text, to_json};
use crate::{json, syntax};

/// Whether every id, reference and capture name is an identifier, so the
/// schedule has a text form that parses back.
pub fn has_text_form(s: &Schedule) -> bool {
    let name_ok = |x: &str| is_identifier(x) || x == "end";
    let mut ok = true;
    for st in &s.steps {
        ok &= name_ok(&st.id);
        if let Some(n) = &st.next {
            ok &= is_identifier(n);
        }
        if let OnTimeout::Goto { step } = &st.timeout.then {
            ok &= name_ok(step);
        }
        for c in &st.capture {
            ok &= name_ok(&c.name);
        }
    }
    for g in &s.guards {
        ok &= name_ok(&g.id);
        if let GuardAction::Goto { step } = &g.then {
            ok &= name_ok(step);
        }
    }
    let deep_enough = crate::syntax::MAX_PARSE_DEPTH / 2;
    for site in crate::checker::sites(s) {
        ok &= site.pred.depth() <= deep_enough;
        walk(site.pred, "", &mut |p, _| {
            if let Predicate::Compare { lhs, rhs, .. } = p {
                for q in [lhs, rhs] {
                    if let Some(VehicleRef::Captured { name }) = q.vehicle() {
                        ok &= name_ok(name);
                    }
                }
            }
        });
    }
    ok
}

fn exercise(s: &Schedule, name: &str, text: &str) {
    let diags = check(s, &Context::unknown());
    let _ = render_text(&diags, name, text);
    let _ = to_json(&diags, Some(text));
    let ctx = Context::road(3, 1, 30.0, 15.0).with_ego_speed(20.0);
    let _ = check(s, &ctx);
}

/// The `parse_text` target: parse, and on success print, re-parse (must
/// give the same AST) and check; on failure render the diagnostic.
pub fn parse_text(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match syntax::parse(text) {
        Ok((s, _spans)) => {
            let printed = syntax::print(&s);
            let again = syntax::parse(&printed).map(|(a, _)| a);
            assert_eq!(
                again.as_ref(),
                Ok(&s),
                "printed text must parse back:\n{printed}"
            );
            exercise(&s, "fuzz.dsl", text);
        }
        Err(d) => {
            let _ = render_text(&[d], "fuzz.dsl", text);
        }
    }
}

/// The `load_json` target: load, and on success re-serialize (must load
/// back to the same AST), round-trip through the text form when the
/// schedule has one, and check.
pub fn load_json(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match json::load_json(text) {
        Ok((s, _spans)) => {
            let out = json::to_json_pretty(&s);
            let again = json::load_json(&out).map(|(a, _)| a);
            assert_eq!(again.as_ref(), Ok(&s), "serialized JSON must load back");
            if has_text_form(&s) {
                let printed = syntax::print(&s);
                let back = syntax::parse(&printed).map(|(a, _)| a);
                assert_eq!(
                    back.as_ref(),
                    Ok(&s),
                    "text form must parse back:\n{printed}"
                );
            }
            exercise(&s, "fuzz.json", text);
        }
        Err(d) => {
            let _ = render_text(&[d], "fuzz.json", text);
        }
    }
}
