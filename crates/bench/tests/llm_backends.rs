//! The LLM backends of `point-bench` against a real OpenAI-compatible server
//! on loopback: `interpret` with a URL, `record:` then `replay:` with the
//! server gone, a replay cache miss, and a bench run replayed
//! deterministically across thread counts.

use point_schedule_dsl::{Behaviour, Context, compile};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Prompt and completion tokens the mock reports per call.
const PROMPT_TOKENS: u64 = 1000;
const COMPLETION_TOKENS: u64 = 50;

#[derive(Default)]
struct Seen {
    hits: AtomicUsize,
    auth: Mutex<Option<String>>,
    max_tokens: Mutex<Vec<u64>>,
}

/// An OpenAI-style chat server on loopback that answers every request with
/// one fixed schedule after 20 ms, on its own thread and runtime.
struct Mock {
    url: String,
    seen: Arc<Seen>,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Mock {
    fn start(content: String) -> Mock {
        let seen = Arc::new(Seen::default());
        let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
        let (url_tx, url_rx) = std::sync::mpsc::channel();
        let shared = seen.clone();
        let thread = std::thread::spawn(move || {
            let rt = tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build()
                .unwrap();
            rt.block_on(async move {
                let app = axum::Router::new().route(
                    "/v1/chat/completions",
                    axum::routing::post(move |headers: axum::http::HeaderMap, body: String| {
                        let (seen, content) = (shared.clone(), content.clone());
                        async move {
                            seen.hits.fetch_add(1, Ordering::SeqCst);
                            *seen.auth.lock().unwrap() = headers
                                .get("authorization")
                                .and_then(|v| v.to_str().ok())
                                .map(str::to_string);
                            let body: Value = serde_json::from_str(&body).unwrap();
                            if let Some(n) = body["max_tokens"].as_u64() {
                                seen.max_tokens.lock().unwrap().push(n);
                            }
                            tokio::time::sleep(Duration::from_millis(20)).await;
                            axum::Json(json!({
                                "id": "chatcmpl-1",
                                "object": "chat.completion",
                                "model": body["model"],
                                "choices": [{"index": 0, "finish_reason": "stop",
                                             "message": {"role": "assistant", "content": content}}],
                                "usage": {"prompt_tokens": PROMPT_TOKENS,
                                          "completion_tokens": COMPLETION_TOKENS,
                                          "total_tokens": PROMPT_TOKENS + COMPLETION_TOKENS},
                            }))
                        }
                    }),
                );
                let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
                url_tx
                    .send(format!("http://{}/v1", listener.local_addr().unwrap()))
                    .unwrap();
                axum::serve(listener, app)
                    .with_graceful_shutdown(async {
                        let _ = stop_rx.await;
                    })
                    .await
                    .unwrap();
            });
        });
        Mock {
            url: url_rx.recv().unwrap(),
            seen,
            stop: Some(stop_tx),
            thread: Some(thread),
        }
    }

    fn hits(&self) -> usize {
        self.seen.hits.load(Ordering::SeqCst)
    }

    /// Shuts the server down and waits until its port is closed.
    fn shut_down(&mut self) {
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
        if let Some(t) = self.thread.take() {
            t.join().unwrap();
        }
    }
}

impl Drop for Mock {
    fn drop(&mut self) {
        self.shut_down();
    }
}

/// The fixed answer: a compiled single left change (valid wherever a left
/// lane exists; no speeds, so no limit can reject it).
fn change_left_schedule() -> String {
    let mut schedule = compile(&[Behaviour::ChangeLeft], &Context::road(3, 0, 10.0, 20.0));
    // What the model says it understood.
    schedule.intents = vec![point_schedule_dsl::IntentSpec::plain(
        point_schedule_dsl::Intent::ChangeLeft,
    )];
    serde_json::to_string(&schedule).unwrap()
}

fn bench(args: &[&str], envs: &[(&str, &str)]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_point-bench"));
    cmd.args(args).env_remove("POINT_LLM_API_KEY");
    for (k, v) in envs {
        cmd.env(k, v);
    }
    cmd.output().unwrap()
}

fn ok(out: &Output) -> String {
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "exit {:?}\nstdout:\n{stdout}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// The stderr of a failed command, with miette's line wrapping undone.
fn failed(out: &Output) -> String {
    assert!(!out.status.success(), "expected a failure");
    String::from_utf8_lossy(&out.stderr)
        .replace('│', " ")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

fn lines(path: &Path) -> Vec<Value> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn write_input(dir: &Path, items: &[(&str, &str, usize, usize)]) -> PathBuf {
    let path = dir.join("in.jsonl");
    let text: String = items
        .iter()
        .map(|(id, text, lanes, ego)| {
            json!({"id": id, "instruction": text,
                   "context": {"lane_count": lanes, "ego_lane": ego}})
            .to_string()
                + "\n"
        })
        .collect();
    std::fs::write(&path, text).unwrap();
    path
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn url_backend_interprets_with_the_served_schedule_and_sends_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let mock = Mock::start(change_left_schedule());
    let input = write_input(
        dir.path(),
        &[
            ("a", "Could we get away from this truck?", 3, 0),
            ("b", "The lane on the other side looks free.", 2, 0),
        ],
    );
    let pred = dir.path().join("pred.jsonl");
    let stdout = ok(&bench(
        &[
            "interpret",
            "--llm",
            &mock.url,
            "--model",
            "m",
            "--input",
            s(&input),
            "--out",
            s(&pred),
            "-j",
            "2",
        ],
        &[("POINT_LLM_API_KEY", "sekret")],
    ));
    assert!(
        stdout.contains(&format!("2 instructions with {} (m): 2 accepted, 0 repaired, 0 fallback; 2 calls, 2000 prompt + 100 completion tokens", mock.url)),
        "{stdout}"
    );
    let out = lines(&pred);
    assert_eq!(out.len(), 2);
    for (line, id) in out.iter().zip(["a", "b"]) {
        assert_eq!(line["id"], id);
        assert_eq!(line["behaviours"], json!(["change_left"]));
        assert_eq!(line["fallback"], false);
        assert_eq!(
            line["schedule"]["steps"][0]["plan"]["planner"], "change_left",
            "{line}"
        );
    }
    assert_eq!(mock.hits(), 2);
    assert_eq!(
        mock.seen.auth.lock().unwrap().as_deref(),
        Some("Bearer sekret")
    );

    // A URL without a model is refused before anything is sent.
    let err = failed(&bench(
        &[
            "interpret",
            "--llm",
            &mock.url,
            "--input",
            s(&input),
            "--out",
            s(&pred),
        ],
        &[],
    ));
    assert!(err.contains("needs --model NAME"), "{err}");
    assert_eq!(mock.hits(), 2);
}

#[test]
fn record_then_replay_gives_identical_predictions_without_the_server() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache.jsonl");
    let mut mock = Mock::start(change_left_schedule());
    let input = write_input(
        dir.path(),
        &[
            ("x", "This truck is crawling.", 3, 1),
            ("y", "Let's move over one, the exit is on that side.", 4, 2),
            ("z", "Get us out of this lane.", 2, 0),
        ],
    );
    let (rec, rep) = (dir.path().join("rec.jsonl"), dir.path().join("rep.jsonl"));
    let record = format!("record:{}@{}", s(&cache), mock.url);
    ok(&bench(
        &[
            "interpret",
            "--llm",
            &record,
            "--model",
            "m",
            "--input",
            s(&input),
            "--out",
            s(&rec),
        ],
        &[],
    ));
    assert_eq!(mock.hits(), 3);
    let entries = lines(&cache);
    assert_eq!(entries.len(), 3, "one cache line per exchange");
    for e in &entries {
        assert_eq!(e["backend"]["endpoint"], mock.url.as_str());
        assert_eq!(e["backend"]["model"], "m");
        assert_eq!(e["reply"]["usage"]["prompt_tokens"], PROMPT_TOKENS);
    }
    mock.shut_down();

    let full = dir.path().join("full.jsonl");
    let stdout = ok(&bench(
        &[
            "interpret",
            "--llm",
            &format!("replay:{}", s(&cache)),
            "--input",
            s(&input),
            "--out",
            s(&rep),
            "--records",
            s(&full),
            "-j",
            "1",
        ],
        &[],
    ));
    assert!(stdout.contains("3 accepted"), "{stdout}");
    assert!(
        stdout.contains("3 calls, 3000 prompt + 150 completion tokens"),
        "{stdout}"
    );
    assert_eq!(
        std::fs::read(&rec).unwrap(),
        std::fs::read(&rep).unwrap(),
        "replay reproduces the recorded predictions byte for byte"
    );
    for r in lines(&full) {
        assert_eq!(r["calls"][0]["from_cache"], true);
        assert_eq!(r["backend"]["kind"], "replay");
    }
}

#[test]
fn replay_cache_miss_falls_back_with_a_cache_miss_diagnostic() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache.jsonl");
    let mut mock = Mock::start(change_left_schedule());
    let known = write_input(dir.path(), &[("k", "Pass the truck, please.", 3, 1)]);
    let out = dir.path().join("out.jsonl");
    ok(&bench(
        &[
            "interpret",
            "--llm",
            &format!("record:{}@{}", s(&cache), mock.url),
            "--model",
            "m",
            "--input",
            s(&known),
            "--out",
            s(&out),
        ],
        &[],
    ));
    mock.shut_down();

    let both = write_input(
        dir.path(),
        &[
            ("k", "Pass the truck, please.", 3, 1),
            ("new", "Never recorded, this one.", 3, 1),
        ],
    );
    let full = dir.path().join("full.jsonl");
    let stdout = ok(&bench(
        &[
            "interpret",
            "--llm",
            &format!("replay:{}", s(&cache)),
            "--input",
            s(&both),
            "--out",
            s(&out),
            "--records",
            s(&full),
        ],
        &[],
    ));
    assert!(
        stdout.contains("1 accepted, 0 repaired, 1 fallback"),
        "{stdout}"
    );
    let pred = lines(&out);
    assert_eq!(pred[0]["behaviours"], json!(["change_left"]));
    assert_eq!(pred[0]["fallback"], false);
    assert_eq!(pred[1]["behaviours"], json!(["keep_lane"]));
    assert_eq!(pred[1]["fallback"], true);
    let d = &pred[1]["diagnostics"][0];
    assert_eq!(d["name"], "cache-miss", "{d}");
    let msg = d["message"].as_str().unwrap();
    assert!(
        msg.contains("has no entry for key") && msg.contains("cache.jsonl"),
        "{msg}"
    );
    // The full record keeps the transport failure of the one call (no repair
    // round after a failure without a reply).
    let records = lines(&full);
    let calls = records[1]["calls"].as_array().unwrap();
    assert_eq!(calls.len(), 1);
    assert_eq!(calls[0]["failure"]["stage"], "transport");
}

#[test]
fn setup_failures_are_reported_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_input(dir.path(), &[("a", "Hi.", 2, 0)]);
    let out = dir.path().join("out.jsonl");
    let missing = dir.path().join("nothing.jsonl");
    let err = failed(&bench(
        &[
            "interpret",
            "--llm",
            &format!("replay:{}", s(&missing)),
            "--input",
            s(&input),
            "--out",
            s(&out),
        ],
        &[],
    ));
    assert!(err.contains("does not exist"), "{err}");
    let err = failed(&bench(
        &[
            "interpret",
            "--llm",
            "local",
            "--input",
            s(&input),
            "--out",
            s(&out),
        ],
        &[("POINT_LLAMA_SERVER", s(&dir.path().join("nollamaserver")))],
    ));
    assert!(
        err.contains("install-llama.sh") && err.contains("nollamaserver"),
        "{err}"
    );
    let err = failed(&bench(
        &[
            "interpret",
            "--llm",
            "record:x.jsonl",
            "--input",
            s(&input),
            "--out",
            s(&out),
        ],
        &[],
    ));
    assert!(err.contains("record:FILE@local"), "{err}");
    assert!(!out.exists(), "nothing was written");
}

/// Records with `timing` removed: the deterministic part.
fn without_timing(path: &Path) -> Vec<Value> {
    let mut v = lines(path);
    for r in &mut v {
        r.as_object_mut().unwrap().remove("timing");
    }
    v
}

#[test]
fn bench_run_replays_recorded_pairs_deterministically() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache.jsonl");
    let mut mock = Mock::start(change_left_schedule());
    // The first two change_left pairs of the smoke split (P0040: 3 lanes,
    // P0090: 2 lanes, ego in lane 0 in both).
    let common = [
        "run",
        "--split",
        "smoke",
        "--methods",
        "ours",
        "--filter",
        "intent=change_left",
        "--limit",
        "2",
        "--latency",
        "measured",
        "--quiet",
    ];
    let run = |llm: &str, out: &Path, jobs: &str, model: Option<&str>| {
        let mut args: Vec<&str> = common.to_vec();
        args.extend(["--llm", llm, "--out", s(out), "-j", jobs]);
        if let Some(m) = model {
            args.extend(["--model", m]);
        }
        ok(&bench(&args, &[]))
    };
    let recorded = dir.path().join("recorded");
    run(
        &format!("record:{}@{}", s(&cache), mock.url),
        &recorded,
        "2",
        Some("m"),
    );
    assert_eq!(mock.hits(), 2);
    mock.shut_down();

    let replay = format!("replay:{}", s(&cache));
    let (one, two) = (dir.path().join("j1"), dir.path().join("j2"));
    run(&replay, &one, "1", None);
    run(&replay, &two, "2", None);
    let (a, b) = (
        without_timing(&one.join("results.jsonl")),
        without_timing(&two.join("results.jsonl")),
    );
    assert_eq!(a, b, "records are identical for -j 1 and -j 2");
    assert_eq!(a.len(), 2);

    let cached_ms: Vec<u64> = lines(&cache)
        .iter()
        .map(|e| e["reply"]["latency_ms"].as_u64().unwrap())
        .collect();
    let rec = without_timing(&recorded.join("results.jsonl"));
    for (r, recd) in a.iter().zip(&rec) {
        assert_eq!(r["llm"], replay.as_str());
        assert_eq!(r["model"], "m");
        assert!(
            r["key"]
                .as_str()
                .unwrap()
                .ends_with(&format!("/ours@{replay}#m/measured")),
            "{}",
            r["key"]
        );
        assert_eq!(r["llm_usage"]["calls"], 1);
        assert_eq!(r["llm_usage"]["prompt_tokens"], PROMPT_TOKENS);
        assert_eq!(r["llm_usage"]["completion_tokens"], COMPLETION_TOKENS);
        assert_eq!(r["predicted"], json!(["change_left"]));
        assert_eq!(r["intent_correct"], true);
        assert_eq!(r["fallback"], false);
        assert_eq!(r["latency_model"], "measured");
        // The applied delay is the recorded latency of the one call (the
        // server answers after 20 ms, so at least 0.02 s).
        let lat = r["latency_s"].as_f64().unwrap();
        assert!(
            cached_ms.iter().any(|&ms| ms as f64 / 1000.0 == lat) && lat >= 0.02,
            "{lat} vs {cached_ms:?}"
        );
        assert_eq!(r["llm_usage"]["sim_latency_s"], r["latency_s"]);
        // Replay drives exactly what the recording drove.
        for field in [
            "latency_s",
            "scores",
            "realization",
            "steps",
            "trace",
            "metrics",
            "predicted",
        ] {
            assert_eq!(r[field], recd[field], "{field}");
        }
    }
}

#[test]
fn sampled_and_measured_latencies_are_applied_and_reported() {
    use point_bench::latency::Latency;
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let stdout = ok(&bench(
        &[
            "run",
            "--split",
            "smoke",
            "--methods",
            "ours",
            "--llm",
            "oracle",
            "--filter",
            "intent=change_left",
            "--limit",
            "2",
            "--seed",
            "7",
            "--latency",
            "0,lognormal:0:0.5,measured",
            "--quiet",
            "--out",
            s(&out),
            "-j",
            "2",
        ],
        &[],
    ));
    let recs = lines(&out.join("results.jsonl"));
    assert_eq!(recs.len(), 6);
    let sampled = Latency::LogNormal {
        mu: 0.0,
        sigma: 0.5,
    };
    for r in &recs {
        let pair = r["pair_id"].as_str().unwrap();
        let lat = r["latency_s"].as_f64().unwrap();
        let expected = match r["latency_model"].as_str().unwrap() {
            "0" => 0.0,
            // The oracle makes no model call: nothing measured.
            "measured" => 0.0,
            "lognormal:0:0.5" => sampled.presampled(7, pair).unwrap(),
            other => panic!("unexpected latency setting {other}"),
        };
        assert_eq!(lat, expected, "{}", r["key"]);
        assert_eq!(r["llm_usage"]["sim_latency_s"], r["latency_s"]);
        assert!(
            r["key"]
                .as_str()
                .unwrap()
                .ends_with(&format!("/{}", r["latency_model"].as_str().unwrap()))
        );
    }
    let lognormal: Vec<f64> = recs
        .iter()
        .filter(|r| r["latency_model"] == "lognormal:0:0.5")
        .map(|r| r["latency_s"].as_f64().unwrap())
        .collect();
    assert_ne!(lognormal[0], lognormal[1], "one draw per pair");
    // Table 1 holds the latency-0 runs; the sweep has a row per setting.
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["methods"]["ours [oracle]"]["runs"], 2);
    let sweep = summary["by_latency"]["ours [oracle]"].as_object().unwrap();
    let mut keys: Vec<&str> = sweep.keys().map(String::as_str).collect();
    keys.sort_unstable();
    assert_eq!(keys, ["0", "lognormal:0:0.5", "measured"]);
    assert!(stdout.contains("Table 1"), "{stdout}");
}

#[test]
fn max_tokens_reaches_the_server() {
    let dir = tempfile::tempdir().unwrap();
    let mock = Mock::start(change_left_schedule());
    let input = write_input(
        dir.path(),
        &[("a", "Could we get away from this truck?", 3, 0)],
    );
    let pred = dir.path().join("pred.jsonl");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "interpret",
            "--llm",
            &mock.url,
            "--model",
            "m",
            "--input",
            s(&input),
            "--out",
            s(&pred),
        ];
        args.extend_from_slice(extra);
        ok(&bench(&args, &[]));
    };
    run(&[]);
    run(&["--max-tokens", "300"]);
    // The schedule default, then the cap given on the command line.
    assert_eq!(*mock.seen.max_tokens.lock().unwrap(), [2048, 300]);
}
