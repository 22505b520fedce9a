//! Tests of the `point-bench` DSL subcommands (`src/dsl_cli.rs`, a module
//! of the binary, compiled into this test).

#[path = "../src/dsl_cli.rs"]
mod dsl_cli;

use std::process::ExitCode;

use dsl_cli::{OutputFormat, check_report, fmt_string, schema};
use std::path::PathBuf;

/// The repository's `data/schedules` folder.
fn schedules_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/schedules")
}

fn temp(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("point-dsl-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn clean_examples_report_clean() {
    for ext in ["dsl", "json"] {
        let r = check_report(
            &schedules_dir().join(format!("late.{ext}")),
            None,
            OutputFormat::Text,
        )
        .unwrap();
        assert_eq!((r.errors, r.warnings), (0, 0), "{}", r.output);
        assert!(r.output.ends_with(": clean\n"), "{}", r.output);
    }
}

#[test]
fn errors_render_as_text_and_json() {
    let bad = std::fs::read_to_string(schedules_dir().join("late.dsl"))
        .unwrap()
        .replace("speed >= 29.5 m/s", "speed >= 29.5 m");
    let p = temp("bad.dsl", &bad);
    let r = check_report(&p, None, OutputFormat::Text).unwrap();
    assert_eq!(r.errors, 1, "{}", r.output);
    assert!(r.output.contains("E201"), "{}", r.output);
    assert!(
        r.output.contains("1 error(s), 0 warning(s)"),
        "{}",
        r.output
    );
    let r = check_report(&p, None, OutputFormat::Json).unwrap();
    let v: serde_json::Value = serde_json::from_str(&r.output).unwrap();
    assert_eq!(v[0]["code"], "E201");
    assert_eq!(v[0]["pointer"], "/steps/0/done/args/1");
}

#[test]
fn parse_errors_are_findings() {
    let p = temp("broken.json", "{\"version\": 1, \"steps\": [}");
    let r = check_report(&p, None, OutputFormat::Json).unwrap();
    assert_eq!(r.errors, 1);
    let v: serde_json::Value = serde_json::from_str(&r.output).unwrap();
    assert_eq!(v[0]["code"], "E002");
    assert_eq!(v[0]["span"]["line"], 1);
}

#[test]
fn missing_files_are_command_errors() {
    let e = check_report(
        &PathBuf::from("/no/such/file.dsl"),
        None,
        OutputFormat::Text,
    )
    .unwrap_err();
    assert!(format!("{e:?}").contains("/no/such/file.dsl"));
    let e = check_report(
        &schedules_dir().join("late.dsl"),
        Some(&PathBuf::from("/no/such/scenario.json")),
        OutputFormat::Text,
    )
    .unwrap_err();
    assert!(format!("{e:?}").contains("scenario"));
}

#[test]
fn scenario_context_is_used() {
    // A one-lane road: the overtake's left change would leave it.
    let mut scenario = serde_json::json!({
        "version": 2,
        "name": "one-lane",
        "map": point_sim::lane_graph::straight_road(1, 3.5, 500.0, 30.0),
        "ego": {"initial": {"pose": {"x": 10.0, "y": 0.0, "heading": 0.0}, "v": 20.0, "a": 0.0, "steer": 0.0, "steer_rate": 0.0}},
        "duration": 15.0,
    });
    scenario["pois"] = serde_json::json!([]);
    let sp = temp("one-lane.json", &scenario.to_string());
    let r = check_report(
        &schedules_dir().join("overtake.dsl"),
        Some(&sp),
        OutputFormat::Json,
    )
    .unwrap();
    let v: serde_json::Value = serde_json::from_str(&r.output).unwrap();
    let codes: Vec<&str> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d["code"].as_str().unwrap())
        .collect();
    assert!(codes.contains(&"E302"), "{codes:?}");
    assert!(r.errors >= 1);
}

#[test]
fn fmt_prints_the_canonical_form() {
    let messy = "schedule version 1 behaviours [keep_lane]\n\n\nstep a { timeout 2 s -> skip done when elapsed>=1 s plan keep_lane() }";
    let p = temp("messy.dsl", messy);
    let out = fmt_string(&p).unwrap();
    assert!(out.contains("step a {\n  plan keep_lane()\n  done when elapsed >= 1 s\n  timeout 2 s -> skip\n  next end\n}"), "{out}");
    let json = fmt_string(&schedules_dir().join("late.json")).unwrap();
    assert_eq!(
        json,
        std::fs::read_to_string(schedules_dir().join("late.json")).unwrap()
    );
    assert!(fmt_string(&temp("truncated.dsl", "schedule version")).is_err());
}

#[test]
fn schema_is_the_strict_schema() {
    let v: serde_json::Value = serde_json::from_str(&schema()).unwrap();
    assert_eq!(v, point_schedule_dsl::json_schema());
}

#[test]
fn check_exit_codes() {
    let clean =
        dsl_cli::check(&schedules_dir().join("late.dsl"), None, OutputFormat::Text).unwrap();
    assert_eq!(format!("{clean:?}"), format!("{:?}", ExitCode::SUCCESS));
    let bad = temp("exit.dsl", "schedule version 1 behaviours []");
    let failed = dsl_cli::check(&bad, None, OutputFormat::Json).unwrap();
    assert_eq!(format!("{failed:?}"), format!("{:?}", ExitCode::from(1)));
    dsl_cli::fmt(&schedules_dir().join("late.dsl")).unwrap();
}
