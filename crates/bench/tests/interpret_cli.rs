//! `point-bench interpret` with the offline backends, run as the real
//! binary: predictions against the dataset's label rule, and malformed input.

use serde_json::{Value, json};
use std::path::Path;
use std::process::{Command, Output};

fn bench(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_point-bench"))
        .args(args)
        .output()
        .unwrap()
}

/// Stderr with miette's line wrapping undone.
fn unwrapped(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr)
        .replace('│', " ")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

fn lines(path: &Path) -> Vec<Value> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// Instructions from `data/point/instructions.jsonl`, with contexts, and
/// the behaviours the label rule gives there:
/// - I0169 overtake: change_left, accelerate, change_right;
/// - I0005 change_left: change_left;
/// - pull_over from lane 2 of 3: change_right twice, then a stop
///   (a decelerate to 0 m/s);
/// - I0056 change_right: change_right (all three are `tune` lines).
const INPUT: &str = r#"{"id":"truck","instruction":"Please, the car ahead is too slow, we pass it?","context":{"lane_count":3,"ego_lane":1}}
{"id":"left","instruction":"Potholes everywhere in this lane. Any chance the one on the left is better?","context":{"lane_count":3,"ego_lane":0}}
{"id":"right","instruction":"Our turn-off is on the right side, a few kilometres on.","context":{"lane_count":4,"ego_lane":2}}
"#;

fn expected() -> [(&'static str, Value); 3] {
    [
        (
            "truck",
            json!(["change_left", "accelerate", "change_right"]),
        ),
        ("left", json!(["change_left"])),
        ("right", json!(["change_right"])),
    ]
}

fn run_offline(llm: &str) -> (Vec<Value>, String) {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.jsonl");
    let out = dir.path().join("pred.jsonl");
    std::fs::write(&input, INPUT).unwrap();
    let o = bench(&[
        "interpret",
        "--llm",
        llm,
        "--input",
        input.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        o.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    (lines(&out), stdout)
}

#[test]
fn oracle_predicts_the_labelled_behaviours() {
    let (pred, stdout) = run_offline("oracle");
    assert_eq!(pred.len(), 3);
    for (line, (id, behaviours)) in pred.iter().zip(expected()) {
        assert_eq!(line["id"], id);
        assert_eq!(line["behaviours"], behaviours, "{id}");
        assert_eq!(line["fallback"], false);
        assert!(!line["schedule"]["steps"].as_array().unwrap().is_empty());
    }
    assert!(
        stdout.contains("3 instructions with oracle: 3 accepted, 0 repaired, 0 fallback; 0 calls"),
        "{stdout}"
    );
}

#[test]
fn oracle_pull_over_uses_the_context() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.jsonl");
    let out = dir.path().join("pred.jsonl");
    let labels = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/point/instructions.jsonl"),
    )
    .unwrap();
    let pull_over = labels
        .lines()
        .map(|l| serde_json::from_str::<Value>(l).unwrap())
        .find(|v| v["intents"] == json!(["pull_over"]))
        .expect("the dataset has a pull-over instruction");
    let text = pull_over["text"].as_str().unwrap();
    let mut body = String::new();
    for (id, lanes, ego) in [("from2", 3, 2), ("from0", 2, 0)] {
        body += &json!({"id": id, "instruction": text,
                        "context": {"lane_count": lanes, "ego_lane": ego}})
        .to_string();
        body.push('\n');
    }
    std::fs::write(&input, body).unwrap();
    let o = bench(&[
        "interpret",
        "--llm",
        "oracle",
        "--input",
        input.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let pred = lines(&out);
    // Two lanes to the right of lane 2, none to the right of lane 0.
    assert_eq!(
        pred[0]["behaviours"],
        json!(["change_right", "change_right", "decelerate"])
    );
    assert_eq!(pred[1]["behaviours"], json!(["decelerate"]));
}

#[test]
fn rules_classifies_the_slow_car_ahead_as_an_overtake() {
    let (pred, stdout) = run_offline("rules");
    assert_eq!(pred.len(), 3);
    assert_eq!(pred[0]["behaviours"], expected()[0].1);
    for line in &pred {
        assert_eq!(line["fallback"], false);
    }
    assert!(stdout.contains("3 instructions with rules"), "{stdout}");
}

#[test]
fn unknown_instruction_falls_back_with_the_oracles_reason() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.jsonl");
    let out = dir.path().join("pred.jsonl");
    std::fs::write(
        &input,
        r#"{"id":"q","instruction":"Sing me a song.","context":{"lane_count":2,"ego_lane":0}}"#,
    )
    .unwrap();
    let o = bench(&[
        "interpret",
        "--llm",
        "oracle",
        "--input",
        input.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let pred = lines(&out);
    assert_eq!(pred[0]["behaviours"], json!(["keep_lane"]));
    assert_eq!(pred[0]["fallback"], true);
    assert_eq!(
        pred[0]["diagnostics"][0]["message"],
        "no label for this instruction"
    );
}

#[test]
fn malformed_input_exits_non_zero_naming_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("pred.jsonl");
    for (body, line, why) in [
        (
            "{\"id\":\"a\",\"instruction\":\"x\",\"context\":{\"lane_count\":3,\"ego_lane\":1}}\n\n{\"id\":\"b\",\"instruction\":\"y\",\"context\":{\"lane_count\":3}}\n",
            3,
            "missing field `ego_lane`",
        ),
        (
            "{\"id\":\"a\",\"instruction\":\"x\",\"context\":{\"lane_count\":2,\"ego_lane\":2}}\n",
            1,
            "not a lane of a 2-lane road",
        ),
        ("not json\n", 1, "expected"),
    ] {
        let input = dir.path().join("in.jsonl");
        std::fs::write(&input, body).unwrap();
        let o = bench(&[
            "interpret",
            "--llm",
            "rules",
            "--input",
            input.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let err = unwrapped(&o);
        assert!(!o.status.success(), "{body}");
        assert!(
            err.contains(&format!("in.jsonl:{line}: malformed input line")),
            "{err}"
        );
        assert!(err.contains(why), "{err}");
        assert!(!out.exists(), "no output for a bad input");
    }
    let o = bench(&[
        "interpret",
        "--llm",
        "nonsense",
        "--input",
        "x",
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = unwrapped(&o);
    assert!(
        !o.status.success() && err.contains("unsupported --llm backend `nonsense`"),
        "{err}"
    );
}
