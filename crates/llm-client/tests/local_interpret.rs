//! End-to-end interpretation with the real local model (llama-server + SmolLM2-135M).
//!
//! Ignored by default (it needs `scripts/install-llama.sh`); run with
//! `POINT_LOCAL_LLM=1 cargo test -p point-llm-client --test local_interpret -- --ignored`.
//! `POINT_LOCAL_SAMPLE=N` also scores the first N POINT instructions (3 lanes, ego in lane 1)
//! and prints the behaviour-sequence accuracy: expect it to be low, a 135M model is a plumbing
//! test, not an interpreter.

use std::sync::Arc;
use std::time::Duration;

use point_llm_client::interpreter::{Interpreter, LlmInterpreter};
use point_llm_client::oracle::{Intent, RoadContext, expand_intents};
use point_llm_client::pipeline::RequestOptions;
use point_llm_client::{LocalBackend, LocalConfig};
use point_schedule_dsl::{Context, check};

#[tokio::test]
#[ignore = "needs llama-server + model (scripts/install-llama.sh); run with POINT_LOCAL_LLM=1 -- --ignored"]
async fn local_model_gives_a_checked_schedule_back() {
    if std::env::var("POINT_LOCAL_LLM").as_deref() != Ok("1") {
        eprintln!("skipped: set POINT_LOCAL_LLM=1 to run the local interpretation test");
        return;
    }
    let config = LocalConfig {
        // The system prompt with its compiled examples is about 3k tokens, and processing
        // it on 2 busy cores can take minutes.
        ctx_size: 8192,
        request_timeout: Duration::from_secs(900),
        ..LocalConfig::from_env()
    };
    let backend = Arc::new(
        LocalBackend::start(config)
            .await
            .unwrap_or_else(|e| panic!("{e}")),
    );
    let interpreter = LlmInterpreter::new(backend).with_options(RequestOptions {
        max_tokens: 512,
        ..RequestOptions::default()
    });
    let ctx = Context::road(3, 1, 27.78, 30.0).with_ego_speed(20.0);

    let record = interpreter
        .interpret("Please overtake this slow truck.", None, &ctx, true)
        .await;
    eprintln!(
        "local interpretation: fallback {}, repaired {}, {} call(s), {} ms, {:?}",
        record.fallback,
        record.repaired,
        record.calls.len(),
        record.latency_ms,
        record.usage
    );
    for call in &record.calls {
        eprintln!(
            "  {:?}: finish {:?}, {} ms, reply {:?}, failure {:?}",
            call.kind,
            call.finish_reason,
            call.latency_ms,
            call.reply
                .as_deref()
                .map(|r| r.chars().take(300).collect::<String>()),
            call.failure.as_ref().map(|f| &f.message)
        );
    }
    assert!(!record.calls.is_empty() && record.calls.len() <= 2);
    assert!(
        record.calls.iter().all(|c| c.reply.is_some()),
        "the model answered every call"
    );
    for call in &record.calls {
        assert!(call.latency_ms > 0);
        if call.finish_reason.as_deref() == Some("stop") {
            assert!(call.usage.prompt_tokens > 1000, "{:?}", call.usage);
        }
    }
    // Whatever the model said, what runs is a schedule the checker accepts.
    let errors: Vec<_> = check(&record.schedule, &ctx)
        .into_iter()
        .filter(|d| d.is_error())
        .collect();
    assert!(errors.is_empty(), "{errors:?}");

    let sample: usize = std::env::var("POINT_LOCAL_SAMPLE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    if sample == 0 {
        return;
    }
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/point/instructions.jsonl"
    );
    let text = std::fs::read_to_string(path).unwrap();
    let road = RoadContext {
        lane_count: 3,
        ego_lane: 1,
    };
    let (mut scored, mut correct, mut fallbacks) = (0, 0, 0);
    for line in text.lines() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        let intents: Vec<Intent> = serde_json::from_value(v["intents"].clone()).unwrap();
        let Ok(label) = expand_intents(&intents, road) else {
            continue;
        };
        let record = interpreter
            .interpret(v["text"].as_str().unwrap(), None, &ctx, true)
            .await;
        scored += 1;
        correct += usize::from(record.behaviours == label);
        fallbacks += usize::from(record.fallback);
        if scored == sample {
            break;
        }
    }
    eprintln!(
        "SmolLM2-135M on {scored} POINT instructions (3 lanes, lane 1): behaviour sequence \
         correct {correct} ({:.1} %), fallbacks {fallbacks}",
        100.0 * correct as f64 / scored as f64
    );
}
