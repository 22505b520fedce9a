//! End-to-end test of the `local` backend with the real llama-server and SmolLM2 model.
//!
//! Ignored by default (it needs `scripts/install-llama.sh` and a few seconds of CPU); run with
//! `POINT_LOCAL_LLM=1 cargo test -p point-llm-client -- --ignored local`.

use point_llm_client::{ChatMessage, ChatRequest, LlmBackend, LocalBackend, LocalConfig};
use serde_json::{Value, json};

#[tokio::test]
#[ignore = "needs llama-server + model (scripts/install-llama.sh); run with POINT_LOCAL_LLM=1 -- --ignored local"]
async fn local_llama_server_answers_within_json_schema() {
    if std::env::var("POINT_LOCAL_LLM").as_deref() != Ok("1") {
        eprintln!("skipped: set POINT_LOCAL_LLM=1 to run the local llama-server test");
        return;
    }
    let backend = LocalBackend::start(LocalConfig::from_env())
        .await
        .unwrap_or_else(|e| panic!("{e}"));
    let info = backend.describe();
    assert_eq!(
        (info.kind.as_str(), info.endpoint.as_str()),
        ("local", "llama-server")
    );
    assert_eq!(info.model, "SmolLM2-135M-Instruct.Q4_1.gguf");

    let behaviours = point_sim::Behaviour::ALL.map(|b| b.name());
    let schema = json!({
        "type": "object",
        "properties": {"behavior": {"type": "string", "enum": behaviours}},
        "required": ["behavior"],
        "additionalProperties": false,
    });
    let req = ChatRequest::new(vec![
        ChatMessage::system("You choose one driving behaviour. Answer in JSON."),
        ChatMessage::user("The passenger says: I want to overtake this slow truck on the left."),
    ])
    .with_max_tokens(64)
    .with_temperature(0.8) // the local backend forces 0
    .with_schema("behavior", schema);

    let reply = backend
        .chat(&req)
        .await
        .unwrap_or_else(|e| panic!("{e}\nserver log:\n{}", backend.log_tail()));
    eprintln!(
        "local reply {:?}: {} ms, {:?}, {} attempt(s), structured {:?}",
        reply.text, reply.latency_ms, reply.usage, reply.attempts, reply.structured
    );
    assert_eq!(reply.finish_reason, "stop");
    assert!(
        reply.usage.prompt_tokens > 10 && reply.usage.completion_tokens > 0,
        "{:?}",
        reply.usage
    );
    let parsed: Value =
        serde_json::from_str(&reply.text).unwrap_or_else(|e| panic!("{e}: {:?}", reply.text));
    let behavior = parsed["behavior"]
        .as_str()
        .unwrap_or_else(|| panic!("no \"behavior\" string in {parsed}"));
    assert!(behaviours.contains(&behavior), "{behavior}");

    // Temperature 0: the same request gives the same text.
    let again = backend.chat(&req).await.unwrap();
    assert_eq!(again.text, reply.text);
    eprintln!("second local request: {} ms", again.latency_ms);
}
