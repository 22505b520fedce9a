//! Hostile servers behind the interpreter: each case ends within the request timeout times
//! the tries plus the retry waits (plus slack), with the transport failure recorded in the
//! interpretation and lane keeping as the schedule. Timeouts here are 1 s; the measured wall
//! times are printed.

mod support;

use std::sync::Arc;
use std::time::{Duration, Instant};

use point_llm_client::interpreter::{InterpretationRecord, Interpreter, LlmInterpreter};
use point_llm_client::pipeline::Stage;
use point_llm_client::{
    LlmBackend, OpenAiBackend, OpenAiConfig, Recording, Replay, RetryPolicy, Usage,
};
use point_schedule_dsl::{Behaviour, Context, IntentSpec, compile};
use support::raw::{Misbehaviour, RawServer};
use support::{Behaviour as Reply, MockServer};

/// Scheduling noise allowed on top of the computed bound.
const SLACK: Duration = Duration::from_secs(1);

const TIMEOUT: Duration = Duration::from_secs(1);

fn retry(max_attempts: u32, max_delay: Duration) -> RetryPolicy {
    RetryPolicy {
        max_attempts,
        base_delay: Duration::from_millis(100),
        max_delay,
    }
}

fn backend(url: &str, retry: &RetryPolicy) -> OpenAiBackend {
    OpenAiBackend::new(OpenAiConfig {
        request_timeout: TIMEOUT,
        connect_timeout: TIMEOUT,
        retry: retry.clone(),
        ..OpenAiConfig::new(url, "hostile")
    })
    .unwrap()
}

/// The most a call may take: every try timing out, every wait at its cap.
fn bound(retry: &RetryPolicy) -> Duration {
    TIMEOUT * retry.max_attempts + retry.max_total_delay() + SLACK
}

fn ctx() -> Context {
    Context::road(2, 0, 8.333, 20.0).with_ego_speed(5.0)
}

async fn interpret(backend: impl LlmBackend + 'static) -> (InterpretationRecord, Duration) {
    let interpreter = LlmInterpreter::new(Arc::new(backend));
    let started = Instant::now();
    let record = interpreter
        .interpret("change to the left lane", None, &ctx(), true)
        .await;
    (record, started.elapsed())
}

/// A transport failure: one call (no repair: the model said nothing), lane keeping, and the
/// error in the call's failure.
fn assert_transport_fallback(case: &str, record: &InterpretationRecord, says: &str) {
    assert!(record.fallback, "{case}");
    assert_eq!(record.behaviours, vec![Behaviour::KeepLane], "{case}");
    assert_eq!(
        record.schedule,
        compile(&[Behaviour::KeepLane], &ctx()),
        "{case}"
    );
    assert_eq!(
        record.calls.len(),
        1,
        "{case}: no repair after a transport failure"
    );
    let failure = record.calls[0].failure.as_ref().unwrap();
    assert_eq!(failure.stage, Stage::Transport, "{case}");
    assert!(
        failure.message.contains(says),
        "{case}: {:?} does not say {says:?}",
        failure.message
    );
    assert_eq!(record.calls[0].reply, None, "{case}");
}

fn report(case: &str, took: Duration, bound: Duration) {
    println!(
        "{case}: {:.2} s (bound {:.2} s)",
        took.as_secs_f64(),
        bound.as_secs_f64()
    );
    assert!(took <= bound, "{case}: {took:?} > {bound:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_server_that_never_answers_times_out_on_every_try() {
    let server = RawServer::start(Misbehaviour::NeverAnswers);
    let policy = retry(2, Duration::from_millis(200));
    let (record, took) = interpret(backend(&server.url, &policy)).await;
    assert_transport_fallback("never answers", &record, "timed out after 1000 ms");
    assert_eq!(server.connections(), 2, "both tries were made");
    assert!(took >= TIMEOUT * 2, "{took:?}: each try waited its timeout");
    report("never answers", took, bound(&policy));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_server_that_trickles_is_cut_off_by_the_whole_request_deadline() {
    // Headers at once, then a byte a second of a 1,000-byte body: only a deadline on the
    // whole request (reqwest's `timeout`, body included) ends this before 1,000 s.
    let server = RawServer::start(Misbehaviour::Trickles);
    let policy = retry(2, Duration::from_millis(200));
    let (record, took) = interpret(backend(&server.url, &policy)).await;
    assert_transport_fallback("trickles", &record, "timed out after 1000 ms");
    assert_eq!(server.connections(), 2);
    assert!(took >= TIMEOUT * 2, "{took:?}");
    report("trickles one byte a second", took, bound(&policy));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_server_that_closes_mid_body_is_an_interrupted_transport_failure() {
    let server = RawServer::start(Misbehaviour::ClosesMidBody);
    let policy = retry(2, Duration::from_millis(200));
    let (record, took) = interpret(backend(&server.url, &policy)).await;
    assert_transport_fallback(
        "closes mid-body",
        &record,
        "lost while reading the response",
    );
    assert_eq!(server.connections(), 2, "a lost connection is retried");
    report("closes mid-body", took, bound(&policy));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_html_error_page_with_status_200_is_a_bad_response() {
    let html = "<!DOCTYPE html><html><body><h1>502 Bad Gateway</h1></body></html>";
    let server = MockServer::always(Reply::Raw(html.into())).await;
    let policy = retry(2, Duration::from_millis(200));
    let (record, took) = interpret(backend(&server.url, &policy)).await;
    assert_transport_fallback("HTML page", &record, "bad response from");
    let message = &record.calls[0].failure.as_ref().unwrap().message;
    assert!(message.contains("<!DOCTYPE html>"), "{message}");
    assert_eq!(server.received().len(), 1, "a malformed 200 is not retried");
    report("200 with an HTML page", took, bound(&policy));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_reply_cut_at_max_tokens_records_its_usage_and_falls_back() {
    let cut = r#"{"version": 1, "behaviours": ["change_le"#;
    let server = MockServer::always(Reply::Complete {
        content: cut.into(),
        finish_reason: "length".into(),
    })
    .await;
    let policy = retry(2, Duration::from_millis(200));
    let (record, took) = interpret(backend(&server.url, &policy)).await;
    assert!(record.fallback);
    let stages: Vec<Stage> = record
        .calls
        .iter()
        .map(|c| c.failure.as_ref().unwrap().stage)
        .collect();
    assert_eq!(
        stages,
        [Stage::Truncated, Stage::Truncated],
        "repaired once"
    );
    // The mock counts words as tokens: every message's words in, the reply's words out.
    let received = server.received();
    for (call, sent) in record.calls.iter().zip(&received) {
        let words: u32 = sent.body["messages"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| m["content"].as_str().unwrap().split_whitespace().count() as u32)
            .sum();
        assert!(words > 100);
        assert_eq!(
            call.usage,
            Usage {
                prompt_tokens: words,
                completion_tokens: 4
            },
            "a truncated reply's tokens are recorded"
        );
        assert_eq!(call.reply.as_deref(), Some(cut));
    }
    assert_eq!(
        record.usage.completion_tokens, 8,
        "the record sums both calls"
    );
    report("finish_reason length", took, bound(&policy) * 2);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_rate_limit_storm_longer_than_the_retry_budget_gives_up() {
    let server = MockServer::always(Reply::Status {
        code: 429,
        body: "slow down".into(),
        retry_after: Some("0.5".into()),
    })
    .await;
    let policy = retry(3, Duration::from_secs(5));
    let (record, took) = interpret(backend(&server.url, &policy)).await;
    assert_transport_fallback("429 storm", &record, "HTTP 429");
    assert_eq!(server.received().len(), 3, "max_attempts tries");
    assert!(
        took >= Duration::from_millis(1000),
        "{took:?}: Retry-After 0.5 s honoured twice"
    );
    // Three quick refusals and the two waits the server asked for.
    report(
        "429 storm (Retry-After 0.5 s)",
        took,
        TIMEOUT * 3 + Duration::from_secs(1) + SLACK,
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn hostile_retry_after_values_neither_panic_nor_stall() {
    // A day is capped at max_delay; 1e300 s (once a panic in Duration::from_secs_f64) is
    // ignored in favour of the computed backoff.
    for (after, at_least) in [
        ("86400", Duration::from_millis(600)),
        ("1e300", Duration::ZERO),
    ] {
        let server = MockServer::always(Reply::Status {
            code: 503,
            body: "busy".into(),
            retry_after: Some(after.into()),
        })
        .await;
        let policy = retry(3, Duration::from_millis(300));
        let (record, took) = interpret(backend(&server.url, &policy)).await;
        assert_transport_fallback(after, &record, "HTTP 503");
        assert_eq!(server.received().len(), 3);
        assert!(took >= at_least, "{after}: {took:?}");
        report(
            &format!("503 storm (Retry-After {after})"),
            took,
            bound(&policy),
        );
    }
}

/// A compiled schedule stating `intent`, as JSON.
fn schedule(behaviour: Behaviour, intent: point_schedule_dsl::Intent) -> String {
    let mut s = compile(&[behaviour], &ctx());
    s.intents = vec![IntentSpec::plain(intent)];
    serde_json::to_string(&s).unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_server_answering_the_same_request_differently_keeps_the_first_recording() {
    use point_schedule_dsl::Intent;
    let first = schedule(Behaviour::ChangeLeft, Intent::ChangeLeft);
    let second = schedule(Behaviour::KeepLane, Intent::KeepLane);
    let complete = |content: &str| Reply::Complete {
        content: content.into(),
        finish_reason: "stop".into(),
    };
    let server =
        MockServer::start(vec![complete(&first), complete(&second), complete(&second)]).await;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("llm.jsonl");
    let policy = retry(1, Duration::from_millis(100));
    let live = backend(&server.url, &policy);
    let info = live.describe();

    let (a, _) = interpret(Recording::new(live, &path).unwrap()).await;
    assert!(!a.fallback && a.notes.is_empty(), "{:?}", a.notes);
    assert_eq!(a.behaviours, vec![Behaviour::ChangeLeft]);

    // A second recording run into the same file: the server now says keep_lane.
    let (b, _) = interpret(Recording::new(backend(&server.url, &policy), &path).unwrap()).await;
    assert_eq!(server.received().len(), 2, "the server was asked again");
    assert_eq!(
        b.behaviours,
        vec![Behaviour::ChangeLeft],
        "the first reply answers"
    );
    assert_eq!(b.schedule, a.schedule);
    assert!(b.calls[0].from_cache);
    assert_eq!(b.notes.len(), 1, "{:?}", b.notes);
    let note = &b.notes[0];
    assert!(
        note.starts_with("initial call: record cache")
            && note.contains("already holds a reply")
            && note.contains(&b.calls[0].request_key)
            && note.contains(&format!("({} characters", second.len())),
        "{note}"
    );

    // The file kept one line, the first reply; a replay answers as both runs did.
    let lines = std::fs::read_to_string(&path).unwrap();
    assert_eq!(lines.lines().count(), 1);
    let kept: point_llm_client::CacheEntry = serde_json::from_str(lines.trim()).unwrap();
    assert_eq!(kept.reply.text, first);
    let (c, _) = interpret(Replay::open(&path, info).unwrap()).await;
    assert_eq!(c.schedule, a.schedule);
    assert!(c.notes.is_empty());

    // The same within one recording: the third answer differs again and is reported.
    let recording = Recording::new(backend(&server.url, &policy), &path).unwrap();
    let interpreter = LlmInterpreter::new(Arc::new(recording));
    let d = interpreter
        .interpret("change to the left lane", None, &ctx(), true)
        .await;
    assert_eq!(d.behaviours, vec![Behaviour::ChangeLeft]);
    assert_eq!(d.notes.len(), 1);
    assert_eq!(std::fs::read_to_string(&path).unwrap().lines().count(), 1);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_body_beyond_16_mib_is_refused_not_buffered() {
    let limit = point_llm_client::openai::MAX_BODY_BYTES;
    let server = MockServer::always(Reply::Raw(" ".repeat(limit + 1))).await;
    let policy = retry(2, Duration::from_millis(200));
    let (record, took) = interpret(backend(&server.url, &policy)).await;
    assert_transport_fallback("huge body", &record, &format!("exceeds {limit} bytes"));
    assert_eq!(server.received().len(), 1, "not retried");
    report("200 with a 16 MiB + 1 body", took, bound(&policy));
}
