//! Ctrl-C (SIGINT) on `point-bench run`: the runs under way finish and are
//! kept, no new run starts, the exit code is 130, and running the same
//! command again resumes to the full results.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn sigint_stops_the_run_keeps_the_finished_runs_and_resume_completes_it() {
    let out = std::env::temp_dir().join(format!("point-sigint-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let args = [
        "run",
        "--split",
        "dev",
        "--methods",
        "pdm-closed",
        "--llm",
        "rules",
        "--limit",
        "12",
        "-j",
        "1",
        "--quiet",
        "--out",
    ];
    let child = Command::new(env!("CARGO_BIN_EXE_point-bench"))
        .args(args)
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("point-bench starts");
    // Wait for the first finished run, then interrupt.
    let results = out.join("results.jsonl");
    let t0 = Instant::now();
    while std::fs::read_to_string(&results).map_or(0, |t| t.lines().count()) == 0 {
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "no run finished in 120 s"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(kill.success());
    let stopped = Instant::now();
    let output = child.wait_with_output().expect("point-bench exits");
    // One run under way finishes (about a second of PDM-Closed at -j 1).
    assert!(
        stopped.elapsed() < Duration::from_secs(30),
        "{:?}",
        stopped.elapsed()
    );
    assert_eq!(output.status.code(), Some(130));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("interrupted"), "{stderr}");
    assert!(
        stderr.contains("run the same command again to resume"),
        "{stderr}"
    );
    let kept = std::fs::read_to_string(&results).unwrap();
    let n = kept.lines().count();
    assert!((1..12).contains(&n), "{n} runs kept");
    for line in kept.lines() {
        serde_json::from_str::<serde_json::Value>(line).expect("every kept line is a record");
    }
    // Resume: the same command finishes the rest.
    let status = Command::new(env!("CARGO_BIN_EXE_point-bench"))
        .args(args)
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    let all = std::fs::read_to_string(&results).unwrap();
    assert_eq!(all.lines().count(), 12);
    let _ = std::fs::remove_dir_all(&out);
}
