//! Every entry of the hostile-replies corpus (`tests/hostile/manifest.jsonl`) through the
//! real interpretation pipeline, answered by a [`FixedReply`] backend: each ends in its
//! manifest outcome (accepted, or the lane-keeping fallback with diagnostics naming the
//! stage), never panics, and takes a bounded time.

#[path = "hostile/corpus.rs"]
mod corpus;

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use point_llm_client::interpreter::{
    InterpretationRecord, Interpreter, LlmInterpreter, fallback_schedule,
};
use point_llm_client::pipeline::{CallKind, MAX_ECHOED_REPLY_BYTES, Stage};
use point_llm_client::{
    BackendInfo, ChatReply, ChatRequest, FixedReply, LlmBackend, LlmError, Role,
};
use point_schedule_dsl::{Behaviour, Context};

/// The bound on one entry, debug build included.
const PER_ENTRY: Duration = Duration::from_secs(5);

/// The context of the corpus scenario, as the closed loop computes it.
fn context() -> Context {
    let scenario = point_sim::Scenario::load(corpus::scenario()).unwrap();
    let map = scenario.build_map().unwrap();
    Context::from_scenario(&scenario, &map)
}

fn stage_of(name: &str) -> Stage {
    serde_json::from_value(serde_json::Value::String(name.into()))
        .unwrap_or_else(|e| panic!("manifest stage `{name}`: {e}"))
}

/// A [`FixedReply`] that remembers the assistant turns it was sent (the rejected reply
/// repeated in the repair round).
struct Spy {
    inner: FixedReply,
    echoed: Mutex<Vec<String>>,
}

#[async_trait::async_trait]
impl LlmBackend for Spy {
    fn describe(&self) -> BackendInfo {
        self.inner.describe()
    }

    async fn chat(&self, req: &ChatRequest) -> Result<ChatReply, LlmError> {
        self.echoed.lock().unwrap().extend(
            req.messages
                .iter()
                .filter(|m| m.role == Role::Assistant)
                .map(|m| m.content.clone()),
        );
        self.inner.chat(req).await
    }
}

async fn interpret(
    bytes: Vec<u8>,
    name: &str,
    ctx: &Context,
) -> (InterpretationRecord, Duration, Vec<String>) {
    let backend = Arc::new(Spy {
        inner: FixedReply::from_bytes(&bytes, name),
        echoed: Mutex::default(),
    });
    let interpreter = LlmInterpreter::new(backend.clone());
    let ctx = ctx.clone();
    let started = Instant::now();
    // On its own task, so that a panic is reported with the entry's name.
    let record = tokio::spawn(async move {
        interpreter
            .interpret(corpus::INSTRUCTION, None, &ctx, true)
            .await
    })
    .await
    .unwrap_or_else(|e| panic!("{name}: the pipeline panicked: {e}"));
    let took = started.elapsed();
    let echoed = backend.echoed.lock().unwrap().clone();
    (record, took, echoed)
}

#[test]
fn the_context_is_the_documented_one() {
    let ctx = context();
    assert_eq!((ctx.lane_count, ctx.ego_lane), (Some(2), Some(0)));
    assert_eq!(ctx.speed_limit, Some(8.333));
    assert_eq!(ctx.horizon, Some(20.0));
}

#[test]
fn the_corpus_covers_what_it_must() {
    let entries = corpus::entries();
    assert!(entries.len() >= 30, "{} entries", entries.len());
    let accepted = entries.iter().filter(|e| e.accepted()).count();
    assert!(accepted >= 5, "{accepted} accepted entries");
    for stage in ["parse", "schema", "check"] {
        let n = entries
            .iter()
            .filter(|e| e.stage.as_deref() == Some(stage))
            .count();
        assert!(n >= 5, "only {n} entries rejected at {stage}");
    }
    for e in &entries {
        assert!(
            e.accepted() || (e.expect == "fallback" && e.stage.is_some() && e.code.is_some()),
            "{}: a fallback entry names its stage and code",
            e.name()
        );
        if let Some(f) = &e.file {
            assert!(corpus::dir().join(f).is_file(), "{f} is missing");
        }
    }
    // Every reply file here is in the manifest.
    for file in std::fs::read_dir(corpus::dir()).unwrap() {
        let name = file.unwrap().file_name().into_string().unwrap();
        let listed = entries
            .iter()
            .any(|e| e.file.as_deref() == Some(name.as_str()));
        assert!(
            listed || ["manifest.jsonl", "README.md", "corpus.rs"].contains(&name.as_str()),
            "{name} is not in the manifest"
        );
    }
    assert!(corpus::generate("reply_10mb").len() > 10_000_000);
    assert!(corpus::generate("steps_100000").len() > 10_000_000);
    assert!(corpus::generate("steps_2000").len() < point_llm_client::pipeline::MAX_REPLY_BYTES);
}

/// What is wrong with `record` as the outcome of `entry` (empty: nothing).
fn problems(
    entry: &corpus::Entry,
    bytes: &[u8],
    record: &InterpretationRecord,
    echoed: &[String],
    ctx: &Context,
) -> Vec<String> {
    let mut out = Vec::new();
    let mut ensure = |ok: bool, why: String| {
        if !ok {
            out.push(why);
        }
    };
    // What came back is what the backend said, verbatim (lossily decoded).
    let text = String::from_utf8_lossy(bytes);
    ensure(
        record.calls.first().and_then(|c| c.reply.as_deref()) == Some(text.as_ref()),
        "the recorded reply is not the backend's text".into(),
    );
    if let Some(note) = &entry.note {
        ensure(
            record.notes.iter().any(|n| n.contains(note.as_str())),
            format!("no note with {note:?} in {:?}", record.notes),
        );
    }
    let fallback = fallback_schedule(ctx);
    let diagnostics: Vec<_> = record
        .diagnostics
        .iter()
        .map(|d| format!("{} {}: {}", d.code, d.name, d.message))
        .collect();
    if entry.accepted() {
        ensure(!record.fallback, format!("fell back: {diagnostics:?}"));
        ensure(
            record.calls.len() == 1,
            format!("{} calls", record.calls.len()),
        );
        ensure(
            record.calls.iter().all(|c| c.failure.is_none()),
            "a call failed".into(),
        );
        ensure(
            record.behaviours == [Behaviour::ChangeLeft],
            format!("behaviours {:?}", record.behaviours),
        );
        ensure(record.schedule != fallback, "lane keeping runs".into());
        return out;
    }
    let stage = stage_of(entry.stage.as_deref().unwrap());
    ensure(record.fallback, "accepted, expected a fallback".into());
    ensure(
        record.schedule == fallback,
        "not the lane-keeping schedule".into(),
    );
    ensure(
        record.behaviours == [Behaviour::KeepLane],
        format!("behaviours {:?}", record.behaviours),
    );
    // The one repair round got the same reply and failed the same way.
    let kinds: Vec<CallKind> = record.calls.iter().map(|c| c.kind).collect();
    ensure(
        kinds == [CallKind::Initial, CallKind::Repair],
        format!("calls {kinds:?}"),
    );
    ensure(
        record.calls.windows(2).all(|w| w[0].reply == w[1].reply),
        "the repair got another reply".into(),
    );
    for call in &record.calls {
        match &call.failure {
            Some(f) => ensure(
                f.stage == stage && !f.message.is_empty(),
                format!("{} call failed at {:?}: {}", call.kind, f.stage, f.message),
            ),
            None => ensure(false, format!("{} call did not fail", call.kind)),
        }
    }
    // The repair round repeats the reply whole, or its first MAX_ECHOED_REPLY_BYTES.
    match echoed {
        [once] if text.len() <= MAX_ECHOED_REPLY_BYTES => {
            ensure(*once == text, "the repair repeated another text".into())
        }
        [once] => ensure(
            once.len() < MAX_ECHOED_REPLY_BYTES + 100
                && text.starts_with(&once[..once.find("\n[... ").unwrap_or(0)])
                && once.contains(" more bytes of this reply not repeated]"),
            format!(
                "a {}-byte reply repeated as {} bytes",
                text.len(),
                once.len()
            ),
        ),
        more => ensure(false, format!("{} assistant turns sent", more.len())),
    }
    let code = entry.code.as_deref().unwrap();
    ensure(
        record.diagnostics.iter().any(|d| d.code == code),
        format!("no {code} in {diagnostics:?}"),
    );
    ensure(
        record.diagnostics.iter().all(|d| !d.message.is_empty()),
        "an empty diagnostic".into(),
    );
    if let Some(finding) = &entry.finding {
        ensure(
            record.diagnostics.first().map(|d| &d.name) == Some(finding),
            format!("first diagnostic is not `{finding}`: {diagnostics:?}"),
        );
    }
    out
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_hostile_reply_ends_in_its_manifest_outcome() {
    let ctx = context();
    let mut times = Vec::new();
    let mut wrong = Vec::new();
    for entry in corpus::entries() {
        let name = entry.name();
        let bytes = entry.bytes();
        let (record, took, echoed) = interpret(bytes.clone(), &name, &ctx).await;
        let first = record.diagnostics.first().map_or(String::new(), |d| {
            format!(
                "{} {}: {}",
                d.code,
                d.name,
                d.message.chars().take(90).collect::<String>()
            )
        });
        times.push((name.clone(), bytes.len(), took, record.fallback, first));
        if took >= PER_ENTRY {
            wrong.push(format!("{name}: {took:?}, more than {PER_ENTRY:?}"));
        }
        wrong.extend(
            problems(&entry, &bytes, &record, &echoed, &ctx)
                .into_iter()
                .map(|p| format!("{name}: {p}")),
        );
    }
    let total: Duration = times.iter().map(|t| t.2).sum();
    println!("{:<34} {:>10} {:>9}  outcome", "entry", "bytes", "ms");
    for (name, len, took, fell_back, first) in &times {
        println!(
            "{name:<34} {len:>10} {:>9.1}  {}  {first}",
            took.as_secs_f64() * 1e3,
            if *fell_back { "fallback" } else { "accepted" }
        );
    }
    println!(
        "{} entries in {:.1} ms; slowest {:?}",
        times.len(),
        total.as_secs_f64() * 1e3,
        times.iter().max_by_key(|t| t.2).map(|t| (&t.0, t.2))
    );
    assert!(times.len() >= 30);
    assert!(
        wrong.is_empty(),
        "{} problems:\n{}",
        wrong.len(),
        wrong.join("\n")
    );
}
