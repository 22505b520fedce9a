//! `--request-timeout` end to end: `point-bench interpret` and `point-bench run` against
//! loopback servers that never answer or trickle their body end within the timeout times
//! the client's default 4 tries plus its retry waits, with a transport diagnostic and the
//! lane-keeping fallback; `reply:FILE` set-up errors and bad timeouts are refused up front.

#[path = "../../llm-client/tests/support/raw.rs"]
mod raw;

use raw::{Misbehaviour, RawServer};
use serde_json::{Value, json};
use std::path::Path;
use std::process::{Command, Output};
use std::time::{Duration, Instant};

/// The client's default tries per call.
const TRIES: u32 = 4;
/// The most the default retry policy waits between 4 tries without `Retry-After`:
/// 0.5 + 1 + 2 s (each jittered downwards).
const WAITS: Duration = Duration::from_millis(3500);
/// Process start, scenario loading, the closed loop of a debug build.
const SLACK: Duration = Duration::from_secs(4);

fn bench(args: &[&str]) -> (Output, Duration) {
    let started = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_point-bench"))
        .args(args)
        .env_remove("POINT_LLM_API_KEY")
        .output()
        .unwrap();
    (out, started.elapsed())
}

fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn lines(path: &Path) -> Vec<Value> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn scenario() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/point/scenarios/S0051.json")
        .display()
        .to_string()
}

#[test]
fn interpret_gives_up_on_a_silent_server_after_four_timeouts() {
    let server = RawServer::start(Misbehaviour::NeverAnswers);
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.jsonl");
    std::fs::write(
        &input,
        json!({"id": "a", "instruction": "change to the left lane",
               "context": {"lane_count": 2, "ego_lane": 0}})
        .to_string()
            + "\n",
    )
    .unwrap();
    let out_path = dir.path().join("out.jsonl");
    let (out, took) = bench(&[
        "interpret",
        "--llm",
        &server.url,
        "--model",
        "m",
        "--request-timeout",
        "1",
        "--input",
        s(&input),
        "--out",
        s(&out_path),
    ]);
    ok(&out);
    let bound = Duration::from_secs(1) * TRIES + WAITS + SLACK;
    println!(
        "interpret, silent server, --request-timeout 1: {:.2} s (bound {:.2} s)",
        took.as_secs_f64(),
        bound.as_secs_f64()
    );
    assert!(
        took >= Duration::from_secs(4),
        "{took:?}: four tries of 1 s"
    );
    assert!(took <= bound, "{took:?} > {bound:?}");
    assert_eq!(server.connections(), 4);
    let line = &lines(&out_path)[0];
    assert_eq!(line["fallback"], true);
    assert_eq!(line["behaviours"], json!(["keep_lane"]));
    let d = &line["diagnostics"][0];
    assert_eq!(
        (d["code"].as_str(), d["name"].as_str()),
        (Some("T001"), Some("transport"))
    );
    assert!(
        d["message"]
            .as_str()
            .unwrap()
            .contains("timed out after 1000 ms"),
        "{d}"
    );
}

#[test]
fn run_cuts_off_a_trickling_server_and_keeps_the_lane() {
    let server = RawServer::start(Misbehaviour::Trickles);
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("out");
    let (out, took) = bench(&[
        "run",
        "--scenario",
        &scenario(),
        "--instruction",
        "change to the left lane",
        "--methods",
        "ours",
        "--llm",
        &server.url,
        "--model",
        "m",
        "--request-timeout",
        "0.5",
        "--quiet",
        "--out",
        s(&out_dir),
    ]);
    ok(&out);
    let bound = Duration::from_millis(500) * TRIES + WAITS + SLACK;
    println!(
        "run, trickling server, --request-timeout 0.5: {:.2} s (bound {:.2} s)",
        took.as_secs_f64(),
        bound.as_secs_f64()
    );
    assert!(
        took >= Duration::from_secs(2),
        "{took:?}: four tries of 0.5 s"
    );
    assert!(took <= bound, "{took:?} > {bound:?}");
    assert_eq!(server.connections(), 4);
    let records = lines(&out_dir.join("results.jsonl"));
    assert_eq!(records.len(), 1);
    let r = &records[0];
    assert_eq!(r["fallback"], true);
    assert_eq!(r["error"], Value::Null);
    assert_eq!(r["steps"], 200, "the run simulated the whole scenario");
    assert_eq!(r["predicted"], json!(["keep_lane"]));
    assert_eq!(
        r["llm_usage"]["calls"], 1,
        "no repair after a transport failure"
    );
}

#[test]
fn bad_timeouts_and_missing_reply_files_are_refused_before_any_work() {
    for bad in ["0", "-3", "nan", "1e9", "soon"] {
        let flag = format!("--request-timeout={bad}");
        let (out, _) = bench(&["run", &flag, "--quiet"]);
        assert_eq!(out.status.code(), Some(2), "{bad}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("--request-timeout"), "{bad}: {err}");
    }
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no-such-reply.json");
    let out_dir = dir.path().join("out");
    let (out, _) = bench(&[
        "run",
        "--scenario",
        &scenario(),
        "--instruction",
        "change to the left lane",
        "--methods",
        "ours",
        "--llm",
        &format!("reply:{}", missing.display()),
        "--quiet",
        "--out",
        s(&out_dir),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr).replace(['│', '\n'], " ");
    let err = err.split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(
        err.contains("cannot read the reply file") && err.contains("no-such-reply.json"),
        "{err}"
    );
    assert!(!out_dir.join("results.jsonl").exists(), "no run started");
}

#[test]
fn a_hand_written_dsl_schedule_runs_in_closed_loop() {
    let dir = tempfile::tempdir().unwrap();
    let dsl = dir.path().join("my.dsl");
    std::fs::write(
        &dsl,
        r#"schedule version 1
behaviours [change_left]
intents [change_left]
rationale "Change left when the gaps allow."

step go_left {
  plan change_left()
  start when all(gap(left, front) >= 15 m, gap(left, rear) >= 10 m) hold keep_lane()
  done when all(in_lane(target), planner_is(done))
  timeout 12 s -> abort
  next end
}
"#,
    )
    .unwrap();
    let out_dir = dir.path().join("out");
    let spec = format!("reply:{}", dsl.display());
    let (out, _) = bench(&[
        "run",
        "--scenario",
        &scenario(),
        "--instruction",
        "change to the left lane",
        "--intent",
        "change_left",
        "--methods",
        "ours",
        "--llm",
        &spec,
        "--quiet",
        "--out",
        s(&out_dir),
    ]);
    ok(&out);
    let r = &lines(&out_dir.join("results.jsonl"))[0];
    assert_eq!(r["key"], format!("U0001/ours@{spec}#reply/0"));
    assert_eq!(r["fallback"], false);
    assert_eq!(r["predicted"], json!(["change_left"]));
    assert_eq!(r["trace"]["steps_entered"], json!(["go_left"]));
    assert_eq!(r["llm_usage"]["calls"], 1);
    assert_eq!(r["realization"]["realized"], true, "{}", r["realization"]);
}
