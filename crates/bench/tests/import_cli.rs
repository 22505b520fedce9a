//! Tests of `point-bench import` and `inspect` (`src/import_cli.rs`, a
//! module of the binary, compiled into this test), on a real CommonRoad
//! file from `shared/data` (`POINT_SHARED_DATA`) and on broken input.

#[path = "../src/import_cli.rs"]
mod import_cli;

use import_cli::{ImportOptions, InspectFormat};
use std::path::PathBuf;

fn us101() -> PathBuf {
    let shared = std::env::var_os("POINT_SHARED_DATA").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
        PathBuf::from,
    );
    let f = shared.join("commonroad/USA_US101-4_1_T-1.xml");
    assert!(
        f.is_file(),
        "the shared data is missing: expected {} (set POINT_SHARED_DATA)",
        f.display()
    );
    f
}

fn opts() -> ImportOptions {
    ImportOptions {
        ego_agent: None,
        map: None,
        duration: None,
        road_type: None,
    }
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("point-import-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn import_writes_a_scenario_that_loads() {
    let dir = temp_dir("ok");
    let out = dir.join("us101.json");
    import_cli::import("commonroad", &us101(), &out, &opts()).unwrap();
    let s = point_sim::Scenario::load(&out).unwrap();
    assert_eq!(s.map.lanes.len(), 12);
    assert_eq!(s.agents.len(), 22);
    // Nothing else is left behind.
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
}

#[test]
fn a_broken_file_leaves_no_output() {
    let dir = temp_dir("broken");
    let text = std::fs::read_to_string(us101()).unwrap();
    let broken = dir.join("broken.xml");
    std::fs::write(&broken, &text[..text.len() / 3]).unwrap();
    let out = dir.join("out.json");
    let err = import_cli::import("commonroad", &broken, &out, &opts()).unwrap_err();
    assert!(format!("{err:?}").contains("broken.xml"), "{err:?}");
    assert!(!out.exists());
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        1,
        "only the input remains"
    );
    // A format name that does not exist is refused before reading.
    let err = import_cli::import("opendrive", &us101(), &out, &opts()).unwrap_err();
    assert!(
        format!("{err:?}").contains("unknown format `opendrive`"),
        "{err:?}"
    );
}

#[test]
fn inspect_reads_any_format_and_raw_is_for_commonroad_only() {
    import_cli::inspect(&us101(), None, InspectFormat::Json, false, &opts()).unwrap();
    import_cli::inspect(&us101(), None, InspectFormat::Text, true, &opts()).unwrap();
    let dir = temp_dir("inspect");
    let native = dir.join("s.json");
    import_cli::import("commonroad", &us101(), &native, &opts()).unwrap();
    import_cli::inspect(&native, None, InspectFormat::Text, false, &opts()).unwrap();
    let err = import_cli::inspect(&native, None, InspectFormat::Text, true, &opts()).unwrap_err();
    assert!(
        format!("{err:?}").contains("--raw prints CommonRoad files"),
        "{err:?}"
    );
}
