//! The Argoverse 2 importer on the real scenario in shared/data
//! (`av2-forecasting/`, from the av2 API's test data), and on broken files.
//!
//! The data directory is `$POINT_SHARED_DATA` or `../../../shared/data`
//! from this crate; when it is missing the tests fail and say where they
//! looked.

use parquet::data_type::{ByteArray, ByteArrayType, DoubleType, Int64Type};
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::parser::parse_message_type;
use point_import::{EgoChoice, Format, ImportError, Options, av2};
use point_sim::lane_graph::LaneKind;
use point_sim::{AgentKind, LaneId, Scenario, VehicleParams};
use std::path::{Path, PathBuf};
use std::sync::Arc;

const ID: &str = "0a1e6f0a-1817-4a98-b02e-db8c9327d151";

fn data_dir() -> PathBuf {
    let dir = std::env::var_os("POINT_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"))
        .join("av2-forecasting");
    assert!(
        dir.is_dir(),
        "Argoverse 2 test data not found at {} (set POINT_SHARED_DATA to the shared data directory)",
        dir.display()
    );
    dir
}

fn parquet_path() -> PathBuf {
    data_dir().join(format!("scenario_{ID}.parquet"))
}

fn map_path() -> PathBuf {
    data_dir().join(format!("log_map_archive_{ID}.json"))
}

fn import_default() -> Scenario {
    av2::import(&parquet_path(), &Options::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// A fresh scratch directory for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("av2-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn the_real_scenario_imports_with_its_tracks_lanes_and_duration() {
    let s = import_default();
    // 58 tracks in the file, one of them the AV: 57 agents.
    assert_eq!(s.agents.len(), 57);
    let tracks = s.metadata["av2_tracks"].as_object().unwrap();
    assert_eq!(tracks.len(), 57);
    assert_eq!(tracks["0"], "138902", "ids follow the order of first rows");
    assert!(tracks.values().all(|t| t != "AV"));
    let ids: Vec<u32> = s.agents.iter().map(|a| a.id).collect();
    assert_eq!(ids, (0..57).collect::<Vec<_>>());
    // Timesteps 0..=109: 110 steps, 11 s.
    assert_eq!(s.duration, 11.0);
    assert_eq!(s.steps(), 110);
    assert_eq!(s.metadata["recorded_duration"], 11.0);
    assert_eq!(s.metadata["av2_rows"], 2434);
    assert_eq!(s.metadata["av2_interpolated_states"], 0);
    assert_eq!(s.expert.as_ref().unwrap().len(), 110);
    assert_eq!(s.map.lanes.len(), 71);
    assert_eq!(s.map.drivable_areas.len(), 2);
    assert_eq!(s.metadata["av2_pedestrian_crossings"], 6);
    let connectors = s
        .map
        .lanes
        .iter()
        .filter(|l| l.kind == LaneKind::Connector)
        .count();
    assert_eq!(connectors, 32);
    assert_eq!(s.map.intersections.len(), 32);
    assert_eq!(s.metadata["av2_dropped_lane_links"], 17);
    assert_eq!(
        s.metadata["av2_non_vehicle_lanes"]
            .as_object()
            .unwrap()
            .len(),
        37
    );
    assert_eq!(s.metadata["ego_source"], "av2 track AV");
    assert_eq!(s.metadata["source"], "av2");
    assert!(
        s.metadata["attribution"]
            .as_str()
            .unwrap()
            .contains("CC BY-NC-SA 4.0")
    );
    assert!(
        s.metadata["speed_limit_source"]
            .as_str()
            .unwrap()
            .contains("no speed limits")
    );
    assert_eq!(s.name, format!("av2-{ID}"));
    s.validate().unwrap();
    // Kinds: the first track is a vehicle, 139397 a pedestrian.
    assert_eq!(s.agents[0].kind, AgentKind::Vehicle);
    assert_eq!((s.agents[0].length, s.agents[0].width), (4.5, 1.8));
    let ped = tracks.iter().find(|(_, t)| *t == "139397").unwrap().0;
    let ped: u32 = ped.parse().unwrap();
    assert_eq!(s.agents[ped as usize].kind, AgentKind::Pedestrian);
    // Track 139482 is recorded from timestep 3 to 33.
    let late = tracks.iter().find(|(_, t)| *t == "139482").unwrap().0;
    let late = &s.agents[late.parse::<usize>().unwrap()];
    assert_eq!(late.recording.start_step, 3);
    assert_eq!(late.recording.states.len(), 31);
}

#[test]
fn the_ego_starts_at_the_avs_first_row_moved_back_to_the_rear_axle() {
    let s = import_default();
    // The AV's row at timestep 0 (read with pyarrow).
    let (x, y, h): (f64, f64, f64) = (-433.71031511630383, 1326.4229802368, 1.5022921725578375);
    let (vx, vy): (f64, f64) = (0.3878261697650487, 5.8702444105824725);
    let back = VehicleParams::PACIFICA.rear_axle_to_center;
    let e = s.expert.as_ref().unwrap()[0];
    assert!((e.pose.x - (x - back * h.cos())).abs() < 1e-9);
    assert!((e.pose.y - (y - back * h.sin())).abs() < 1e-9);
    assert!((e.pose.heading - h).abs() < 1e-9);
    assert!((e.v - (vx * h.cos() + vy * h.sin())).abs() < 1e-9);
    assert_eq!(s.ego.initial.pose, e.pose);
    assert_eq!(s.ego.initial.v, e.v);
    assert_eq!(s.ego.vehicle, VehicleParams::PACIFICA);
    // The box centre is 1.461 m ahead of the rear axle again.
    let c = s.ego.initial.center(&s.ego.vehicle);
    assert!((c.x - x).abs() < 1e-9 && (c.y - y).abs() < 1e-9);
    // The last expert state is the AV's row at timestep 109, shifted too.
    let (x, y, h): (f64, f64, f64) = (-428.6008051649256, 1381.2213703040652, 1.407924459324114);
    let (vx, vy): (f64, f64) = (1.575673061887528, 9.645218023204052);
    let e = s.expert.as_ref().unwrap()[109];
    assert!((e.pose.x - (x - back * h.cos())).abs() < 1e-9);
    assert!((e.pose.y - (y - back * h.sin())).abs() < 1e-9);
    assert!((e.pose.heading - h).abs() < 1e-9);
    assert!((e.v - (vx * h.cos() + vy * h.sin())).abs() < 1e-9);
}

#[test]
fn lanes_have_plausible_widths_and_a_consistent_graph() {
    let s = import_default();
    let graph = s.build_map().unwrap();
    for lane in &s.map.lanes {
        assert!(
            (0.5..8.0).contains(&lane.width),
            "{} width {}",
            lane.id,
            lane.width
        );
        assert!(lane.boundaries.is_some(), "{}", lane.id);
        assert!((lane.speed_limit - point_import::speed_limit::URBAN).abs() < 1e-12);
    }
    // 205119186, a vehicle lane: 3.62 m between its boundaries
    // (the same mean computed with Python from the JSON).
    let l = graph.lane(LaneId(205119186));
    assert!((l.width - 3.62).abs() < 0.01, "width {}", l.width);
    // The 34 vehicle lanes: 2.48 to 5.17 m (a short flare and a wide
    // connector are the extremes), median in the usual 2.5-5 m.
    let non_vehicle = s.metadata["av2_non_vehicle_lanes"].as_object().unwrap();
    let mut widths: Vec<f64> = s
        .map
        .lanes
        .iter()
        .filter(|l| !non_vehicle.contains_key(&l.id.0.to_string()))
        .map(|l| l.width)
        .collect();
    assert_eq!(widths.len(), 34);
    widths.sort_by(f64::total_cmp);
    assert!(widths[0] > 2.4 && widths[33] < 5.2, "{widths:?}");
    assert!((2.5..=5.0).contains(&widths[17]), "{widths:?}");
    // 205119390 has a same-direction neighbour on its right (205119623)
    // and an opposite one on its left (205119535).
    let l = graph.lane(LaneId(205119390));
    assert_eq!(l.right, Some(LaneId(205119623)));
    assert_eq!(l.left, None);
    assert_eq!(l.left_opposite, Some(LaneId(205119535)));
    assert_eq!(graph.lane(LaneId(205119623)).left, Some(LaneId(205119390)));
    let stats = &s.metadata["av2_neighbour_links"];
    // 7 same-direction pairs, 28 opposite neighbours on the left, and
    // nothing to repair in this map.
    assert_eq!(stats["same_direction"], 14);
    assert_eq!(stats["left_opposite"], 28);
    assert_eq!(stats["repaired_asymmetric"], 0);
    assert_eq!(stats["dropped_asymmetric"], 0);
    assert_eq!(stats["dropped_cyclic"], 0);
}

#[test]
fn the_scenario_round_trips_through_json() {
    let s = import_default();
    let text = s.to_json_string();
    let back: Scenario = serde_json::from_str(&text).unwrap();
    assert_eq!(back, s);
    let loaded = Scenario::from_json_str(&text).unwrap();
    assert_eq!(loaded, s);
}

#[test]
fn import_dispatches_parquet_files_to_the_av2_importer() {
    let s = point_import::import(&parquet_path(), None, &Options::default()).unwrap();
    assert_eq!(s, import_default());
    let explicit = Options {
        map: Some(map_path()),
        ..Options::default()
    };
    let s2 = point_import::import(&parquet_path(), Some(Format::Av2), &explicit).unwrap();
    assert_eq!(s2.agents.len(), 57);
}

#[test]
fn another_vehicle_can_be_the_ego_and_the_av_becomes_traffic() {
    let base = import_default();
    // The focal track 138951 is recorded for all 110 steps.
    let tracks = base.metadata["av2_tracks"].as_object().unwrap();
    let focal: u32 = tracks
        .iter()
        .find(|(_, t)| *t == "138951")
        .unwrap()
        .0
        .parse()
        .unwrap();
    let opts = Options {
        ego: EgoChoice::Agent(focal),
        duration: Some(15.0),
        ..Options::default()
    };
    let s = av2::import(&parquet_path(), &opts).unwrap();
    assert_eq!(s.agents.len(), 57);
    assert!(s.agents.iter().all(|a| a.id != focal));
    let av = s.agents.iter().find(|a| a.id == 57).unwrap();
    assert_eq!(s.metadata["av2_tracks"]["57"], "AV");
    assert_eq!(av.recording.states.len(), 110);
    assert_eq!(
        s.metadata["ego_source"],
        format!("agent {focal} (av2 track 138951)")
    );
    assert_eq!(s.duration, 15.0);
    assert_eq!(s.metadata["recorded_duration"], 11.0);
    // A late track cannot be the ego.
    let late: u32 = tracks
        .iter()
        .find(|(_, t)| *t == "139482")
        .unwrap()
        .0
        .parse()
        .unwrap();
    let err = av2::import(
        &parquet_path(),
        &Options {
            ego: EgoChoice::Agent(late),
            ..Options::default()
        },
    )
    .unwrap_err();
    assert!(err.to_string().contains("timestep 3"), "{err}");
    let err = av2::import(
        &parquet_path(),
        &Options {
            ego: EgoChoice::Agent(999),
            ..Options::default()
        },
    )
    .unwrap_err();
    assert!(err.to_string().contains("agent 999"), "{err}");
}

/// Writes a small Parquet file of AV2 columns without `heading`.
fn write_without_heading(path: &Path) {
    let schema = parse_message_type(
        "message schema {
            required binary track_id (UTF8);
            required binary object_type (UTF8);
            required int64 timestep;
            required double position_x;
            required double position_y;
            required double velocity_x;
            required double velocity_y;
        }",
    )
    .unwrap();
    let file = std::fs::File::create(path).unwrap();
    let props = Arc::new(WriterProperties::builder().build());
    let mut writer = SerializedFileWriter::new(file, Arc::new(schema), props).unwrap();
    let mut group = writer.next_row_group().unwrap();
    let mut i = 0;
    while let Some(mut col) = group.next_column().unwrap() {
        match i {
            0 => col.typed::<ByteArrayType>().write_batch(
                &[ByteArray::from("AV"), ByteArray::from("AV")],
                None,
                None,
            ),
            1 => col.typed::<ByteArrayType>().write_batch(
                &[ByteArray::from("vehicle"), ByteArray::from("vehicle")],
                None,
                None,
            ),
            2 => col.typed::<Int64Type>().write_batch(&[0, 1], None, None),
            _ => col
                .typed::<DoubleType>()
                .write_batch(&[1.0, 2.0], None, None),
        }
        .unwrap();
        col.close().unwrap();
        i += 1;
    }
    group.close().unwrap();
    writer.close().unwrap();
}

#[test]
fn a_missing_column_is_named() {
    let dir = scratch("missing-column");
    let path = dir.join("scenario_broken.parquet");
    write_without_heading(&path);
    std::fs::copy(map_path(), dir.join("log_map_archive_broken.json")).unwrap();
    let err = av2::import(&path, &Options::default()).unwrap_err();
    assert!(matches!(err, ImportError::Invalid { .. }), "{err:?}");
    let msg = err.to_string();
    assert!(msg.contains("column heading"), "{msg}");
    assert!(msg.contains("scenario_broken.parquet"), "{msg}");
}

#[test]
fn a_truncated_map_is_a_syntax_error_naming_the_file() {
    let dir = scratch("truncated-map");
    let text = std::fs::read(map_path()).unwrap();
    let map = dir.join("log_map_archive_truncated.json");
    std::fs::write(&map, &text[..text.len() / 2]).unwrap();
    let opts = Options {
        map: Some(map.clone()),
        ..Options::default()
    };
    let err = av2::import(&parquet_path(), &opts).unwrap_err();
    assert!(matches!(err, ImportError::Syntax { .. }), "{err:?}");
    let msg = err.to_string();
    assert!(msg.contains("log_map_archive_truncated.json"), "{msg}");
    assert!(msg.contains("line 1"), "{msg}");
}

#[test]
fn a_missing_or_ambiguous_map_is_reported() {
    let dir = scratch("no-map");
    let path = dir.join(format!("scenario_{ID}.parquet"));
    std::fs::copy(parquet_path(), &path).unwrap();
    let err = av2::import(&path, &Options::default()).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("no log_map_archive_*.json"), "{msg}");
    std::fs::copy(map_path(), dir.join("log_map_archive_a.json")).unwrap();
    std::fs::copy(map_path(), dir.join("log_map_archive_b.json")).unwrap();
    let msg = av2::import(&path, &Options::default())
        .unwrap_err()
        .to_string();
    assert!(msg.contains("2 map files"), "{msg}");
    assert!(msg.contains("log_map_archive_b.json"), "{msg}");
}

#[test]
fn garbage_and_truncated_parquet_files_are_errors_not_panics() {
    let dir = scratch("garbage");
    std::fs::copy(map_path(), dir.join("log_map_archive_x.json")).unwrap();
    let garbage = dir.join("garbage.parquet");
    std::fs::write(&garbage, b"this is not parquet at all").unwrap();
    let err = av2::import(&garbage, &Options::default()).unwrap_err();
    assert!(matches!(err, ImportError::Syntax { .. }), "{err:?}");
    assert!(err.to_string().contains("garbage.parquet"));
    let bytes = std::fs::read(parquet_path()).unwrap();
    for cut in [8, bytes.len() / 3, bytes.len() - 9] {
        let p = dir.join(format!("cut{cut}.parquet"));
        std::fs::write(&p, &bytes[..cut]).unwrap();
        let err = av2::import(&p, &Options::default()).unwrap_err();
        assert!(
            err.to_string().contains(&format!("cut{cut}.parquet")),
            "{err}"
        );
    }
    // A flipped byte in the middle of the data pages.
    let mut flipped = bytes.clone();
    let mid = bytes.len() / 2;
    flipped[mid] ^= 0xff;
    let p = dir.join("flipped.parquet");
    std::fs::write(&p, &flipped).unwrap();
    let _ = av2::import(&p, &Options::default());
    let missing = av2::import(&dir.join("absent.parquet"), &Options::default()).unwrap_err();
    assert!(matches!(missing, ImportError::Io { .. }), "{missing:?}");
}
