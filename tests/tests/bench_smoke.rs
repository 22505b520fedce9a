//! End-to-end: the benchmark's CI smoke split, determinism across thread
//! counts, and resume.

use point_bench::dataset::{self, Split};
use point_bench::method::{LlmSpec, Method};
use point_bench::record::RunRecord;
use point_bench::runner::{self, RunConfig};
use std::path::PathBuf;

fn config(out: PathBuf, methods: Vec<Method>, jobs: usize, limit: Option<usize>) -> RunConfig {
    RunConfig {
        data_dir: dataset::location::repository_data_dir(),
        split: Split::Smoke,
        methods,
        llms: vec![LlmSpec::Oracle],
        model: None,
        jobs,
        limit,
        filters: vec![],
        seed: 0,
        latencies: vec![0.0.into()],
        out_dir: out,
        progress: false,
        real_data: None,
        user: None,
        shard: None,
        cancel: Default::default(),
        variants: None,
        variant_limit: None,
        request_timeout: None,
    }
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("point-e2e-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// The system-level facts CI guards: with the oracle interpreter, the
/// scheduling method realizes at least 80 % of the smoke pairs and stays
/// free of at-fault collisions in at least 95 %.
#[test]
fn smoke_split_ours_oracle_realizes_and_stays_safe() {
    let out = tmp("smoke");
    let outcome = runner::run(&config(
        out.clone(),
        vec![Method::Ours { context: true }],
        2,
        None,
    ))
    .expect("the smoke split runs");
    let n = outcome.records.len();
    assert!(n >= 25, "the smoke split has about 30 pairs, got {n}");
    let errors: Vec<_> = outcome
        .records
        .iter()
        .filter_map(|r| r.error.as_ref())
        .collect();
    assert!(errors.is_empty(), "runs failed: {errors:?}");
    let realized = outcome
        .records
        .iter()
        .filter(|r| r.realization.realized)
        .count() as f64
        / n as f64;
    let safe = outcome
        .records
        .iter()
        .filter(|r| r.scores.no_at_fault_collisions >= 1.0)
        .count() as f64
        / n as f64;
    let failed: Vec<String> = outcome
        .records
        .iter()
        .filter(|r| !r.realization.realized)
        .map(|r| {
            format!(
                "{} {:?} {}/{}",
                r.pair_id, r.label, r.realization.completed, r.realization.total
            )
        })
        .collect();
    assert!(
        realized >= 0.8,
        "realization {realized:.3} < 0.8; not realized: {failed:?}"
    );
    assert!(safe >= 0.95, "at-fault-collision-free {safe:.3} < 0.95");
    // Oracle interpretation is the label by construction.
    assert!(
        outcome
            .records
            .iter()
            .all(|r| r.intent_correct == Some(true))
    );
    for f in ["results.jsonl", "summary.json", "table.md", "table.csv"] {
        assert!(out.join(f).exists(), "{f} written");
    }
    let _ = std::fs::remove_dir_all(&out);
}

fn strip_timing(mut r: RunRecord) -> String {
    r.timing = Default::default();
    serde_json::to_string(&r).unwrap()
}

/// Bit-identical records for -j 1 and -j 2, and resume skips finished runs
/// without redoing or losing them.
#[test]
fn results_are_identical_for_any_thread_count_and_resume_skips() {
    let methods = vec![
        Method::Ours { context: true },
        Method::Idm { safety: false },
    ];
    let a_dir = tmp("j1");
    let b_dir = tmp("j2");
    let a = runner::run(&config(a_dir.clone(), methods.clone(), 1, Some(4))).unwrap();
    let b = runner::run(&config(b_dir.clone(), methods.clone(), 2, Some(4))).unwrap();
    assert_eq!(a.records.len(), 8);
    let a_lines: Vec<String> = a.records.into_iter().map(strip_timing).collect();
    let b_lines: Vec<String> = b.records.into_iter().map(strip_timing).collect();
    assert_eq!(a_lines, b_lines);

    // Resume: a second invocation finds every run done.
    let again = runner::run(&config(b_dir.clone(), methods, 2, Some(4))).unwrap();
    assert_eq!(again.resumed, 8);
    assert_eq!(again.summary.timing.runs_executed, 0);
    let again_lines: Vec<String> = again.records.into_iter().map(strip_timing).collect();
    assert_eq!(again_lines, b_lines);

    // A truncated last line (a crash mid-write) is skipped, not fatal, and
    // that run is redone.
    let path = b_dir.join("results.jsonl");
    let text = std::fs::read_to_string(&path).unwrap();
    let keep: Vec<&str> = text.lines().collect();
    let cut = format!(
        "{}\n{}",
        keep[..7].join("\n"),
        &keep[7][..keep[7].len() / 2]
    );
    std::fs::write(&path, cut).unwrap();
    let redo = runner::run(&config(
        b_dir.clone(),
        vec![
            Method::Ours { context: true },
            Method::Idm { safety: false },
        ],
        2,
        Some(4),
    ))
    .unwrap();
    assert_eq!(redo.resumed, 7);
    assert_eq!(redo.summary.timing.runs_executed, 1);
    let redo_lines: Vec<String> = redo.records.into_iter().map(strip_timing).collect();
    assert_eq!(redo_lines, b_lines);
    let _ = std::fs::remove_dir_all(&a_dir);
    let _ = std::fs::remove_dir_all(&b_dir);
}

/// `--shard i/N` splits the selection into disjoint parts, and `merge`
/// joins their directories into the records of one unsharded run.
#[test]
fn shards_merge_into_the_unsharded_results() {
    let methods = vec![
        Method::Idm { safety: false },
        Method::LogReplay { safety: false },
    ];
    let whole_dir = tmp("whole");
    let whole = runner::run(&config(whole_dir.clone(), methods.clone(), 2, Some(7))).unwrap();
    assert_eq!(whole.records.len(), 14);
    let mut parts = Vec::new();
    let mut counted = 0;
    for i in 1..=3 {
        let dir = tmp(&format!("shard{i}"));
        let mut cfg = config(dir.clone(), methods.clone(), 1, Some(7));
        cfg.shard = Some(runner::Shard::parse(&format!("{i}/3")).unwrap());
        counted += runner::run(&cfg).unwrap().records.len();
        parts.push(dir);
    }
    // 7 pairs over 3 shards: 3 + 2 + 2 pairs, 2 methods each.
    assert_eq!(counted, 14);
    let merged_dir = tmp("merged");
    let merged = runner::merge(&parts, &merged_dir).unwrap();
    let a: Vec<String> = whole.records.into_iter().map(strip_timing).collect();
    let b: Vec<String> = merged.records.into_iter().map(strip_timing).collect();
    assert_eq!(a, b);
    assert_eq!(
        std::fs::read_to_string(merged_dir.join("table.md"))
            .unwrap()
            .lines()
            .find(|l| l.starts_with("| idm |")),
        std::fs::read_to_string(whole_dir.join("table.md"))
            .unwrap()
            .lines()
            .find(|l| l.starts_with("| idm |"))
    );
    // Merging a directory with itself is fine; a conflicting record is not.
    let self_dir = tmp("self");
    runner::merge(&[parts[0].clone(), parts[0].clone()], &self_dir).unwrap();
    let path = parts[1].join("results.jsonl");
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut r: RunRecord = serde_json::from_str(&lines[0]).unwrap();
    r.steps += 1;
    lines[0] = serde_json::to_string(&r).unwrap();
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    let mut conflicting = parts.clone();
    conflicting.push(whole_dir.clone());
    let conflict_dir = tmp("conflict");
    let err = runner::merge(&conflicting, &conflict_dir).unwrap_err();
    assert!(err.to_string().contains("differs between"), "{err}");
    for d in parts
        .iter()
        .chain([&whole_dir, &merged_dir, &self_dir, &conflict_dir])
    {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// A cancelled invocation starts no run, keeps what `results.jsonl`
/// already held, and says so; the next invocation resumes.
#[test]
fn a_cancelled_run_keeps_its_results_and_resumes() {
    let out = tmp("cancel");
    let methods = vec![Method::Idm { safety: false }];
    let first = runner::run(&config(out.clone(), methods.clone(), 1, Some(2))).unwrap();
    assert_eq!(first.records.len(), 2);
    let cfg = config(out.clone(), methods.clone(), 1, Some(3));
    cfg.cancel.cancel();
    match runner::run(&cfg) {
        Err(runner::BenchError::Cancelled {
            finished,
            remaining,
            path,
        }) => {
            assert_eq!((finished, remaining), (0, 1));
            assert!(path.ends_with("results.jsonl"), "{path}");
        }
        other => panic!("expected a cancellation, got {other:?}"),
    }
    let kept = std::fs::read_to_string(out.join("results.jsonl")).unwrap();
    assert_eq!(kept.lines().count(), 2);
    let resumed = runner::run(&config(out.clone(), methods, 1, Some(3))).unwrap();
    assert_eq!((resumed.records.len(), resumed.resumed), (3, 2));
    let _ = std::fs::remove_dir_all(&out);
}
