//! End-to-end: the `real` split built from the recorded NGSIM traffic in
//! `shared/data/commonroad` (path from `POINT_SHARED_DATA`, default
//! `../shared/data` beside the repository), run through the runner.

use point_bench::dataset::{self, Split, real};
use point_bench::method::{LlmSpec, Method};
use point_bench::runner::{self, RunConfig};
use std::collections::BTreeSet;
use std::path::PathBuf;

fn commonroad_dir() -> PathBuf {
    let shared = std::env::var_os("POINT_SHARED_DATA").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data"),
        PathBuf::from,
    );
    let dir = shared.join("commonroad");
    assert!(
        dir.is_dir(),
        "the shared recordings are missing: expected {} (set POINT_SHARED_DATA to the folder holding commonroad/)",
        dir.display()
    );
    dir
}

#[test]
fn the_real_split_has_200_pairs_on_both_road_kinds_and_runs_without_crashing() {
    let dir = commonroad_dir();
    let data = dataset::location::repository_data_dir();
    // Built on one thread here, on two inside the runner below: the pairs
    // must not depend on the thread count.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let split = pool
        .install(|| real::build(&dir, &data))
        .expect("the real split builds");
    assert!(split.pairs.len() >= 200, "{} real pairs", split.pairs.len());
    assert_eq!(
        split.recordings, 52,
        "US-101, Lankershim and Peachtree files"
    );
    let roads: BTreeSet<&str> = split.pairs.iter().map(|p| p.tags.road.as_str()).collect();
    assert_eq!(roads, BTreeSet::from(["arterial", "freeway"]));
    for (k, p) in split.pairs.iter().enumerate() {
        assert_eq!(p.id, format!("R{:04}", k + 1));
        assert_eq!(p.split, dataset::InstructionSplit::Test, "{}", p.id);
        let s = &split.scenarios[&p.scenario];
        s.validate().unwrap();
        // The ego is a recorded vehicle, taken out of the traffic.
        let ego = s.metadata["real"]["ego"].as_u64().unwrap() as u32;
        assert!(s.agents.iter().all(|a| a.id != ego), "{}", p.scenario);
        assert_eq!(s.expert.as_ref().unwrap().len() as u32, s.steps() + 1);
        assert!((s.duration - real::HORIZON_S).abs() < 1e-9);
        assert!(p.time_budget_s.is_some());
    }

    let out = std::env::temp_dir().join(format!("point-real-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let limit = 16;
    let cfg = RunConfig {
        data_dir: data,
        split: Split::Real,
        methods: vec![
            Method::Ours { context: true },
            Method::Idm { safety: false },
        ],
        llms: vec![LlmSpec::Oracle],
        model: None,
        jobs: 2,
        limit: Some(limit),
        filters: vec![],
        seed: 0,
        latencies: vec![0.0.into()],
        out_dir: out.clone(),
        progress: false,
        real_data: Some(dir),
        user: None,
        shard: None,
        cancel: Default::default(),
        variants: None,
        variant_limit: None,
        request_timeout: None,
    };
    let outcome = runner::run(&cfg).expect("the real split runs");
    assert_eq!(outcome.records.len(), 2 * limit);
    for r in &outcome.records {
        assert!(r.error.is_none(), "{}: {:?}", r.key, r.error);
        let p = split.pairs.iter().find(|p| p.id == r.pair_id).unwrap();
        assert_eq!((&p.scenario, p.ego_lane), (&r.scenario, r.ego_lane));
        let real = r
            .real
            .as_ref()
            .expect("real runs carry the recorded window");
        assert!(real.window.steps <= r.steps);
        assert!(matches!(real.ended.as_str(), "horizon" | "map_end"));
        // Other agents replay their logs, then hand over: every hand-over
        // is marked.
        assert!(!real.handovers.is_empty(), "{}", r.key);
    }
    let ours_realized = outcome
        .records
        .iter()
        .filter(|r| r.method == "ours" && r.realization.realized)
        .count();
    assert!(
        ours_realized >= limit / 4,
        "ours realized {ours_realized} of {limit}"
    );
    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    assert!(table.contains("recorded window only"));
    assert!(table.contains("recorded NGSIM data"));
}
