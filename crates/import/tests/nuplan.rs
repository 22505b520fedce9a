//! The nuPlan importer on a small log DB and map GeoPackage built here with
//! nuplan-devkit's schema (no real nuPlan file is shipped).

// Fixture rows are plain tuples, one per table row.
#![allow(clippy::type_complexity)]

use point_import::{EgoChoice, Format, ImportError, Options, speed_limit};
use point_sim::lane_graph::LaneKind;
use point_sim::{AgentKind, LaneId, Scenario};
use rusqlite::{Connection, params};
use std::path::{Path, PathBuf};

const T0: i64 = 1_630_000_000_000_000;
const SRS: i64 = 32611;

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("point-nuplan-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn token(kind: u8, k: u32) -> Vec<u8> {
    let mut t = vec![kind; 12];
    t.extend(k.to_be_bytes());
    t
}

fn hex(t: &[u8]) -> String {
    t.iter().map(|b| format!("{b:02x}")).collect()
}

// ---- a test-only GeoPackage geometry encoder (header + little-endian WKB) ----

fn header(wkb: Vec<u8>) -> Vec<u8> {
    // Flags: little endian, envelope [minx, maxx, miny, maxy] (32 bytes).
    let mut b = b"GP\0\x03".to_vec();
    b.extend((SRS as i32).to_le_bytes());
    b.extend([0u8; 32]);
    b.extend(wkb);
    b
}

fn coords(out: &mut Vec<u8>, pts: &[(f64, f64)]) {
    out.extend((pts.len() as u32).to_le_bytes());
    for (x, y) in pts {
        out.extend(x.to_le_bytes());
        out.extend(y.to_le_bytes());
    }
}

fn line(pts: &[(f64, f64)]) -> Vec<u8> {
    let mut w = vec![1u8];
    w.extend(2u32.to_le_bytes());
    coords(&mut w, pts);
    header(w)
}

fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<u8> {
    let mut w = vec![1u8];
    w.extend(3u32.to_le_bytes());
    w.extend(1u32.to_le_bytes());
    coords(&mut w, &[(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]);
    header(w)
}

/// The map: lane group 10 with lanes 1 (lane_index 0, leftmost) and 2
/// (lane_index 1, rightmost) along +x from 0 to 100; lane group 20 with lane
/// 3 from 110 to 200 (no speed limit); connector 1 from lane 2 to lane 3.
fn write_map(path: &Path) {
    let c = Connection::open(path).unwrap();
    c.execute_batch(
        "CREATE TABLE gpkg_spatial_ref_sys (srs_name TEXT, srs_id INTEGER PRIMARY KEY, \
           organization TEXT, organization_coordsys_id INTEGER, definition TEXT, description TEXT);
         INSERT INTO gpkg_spatial_ref_sys VALUES ('WGS 84 / UTM zone 11N', 32611, 'EPSG', 32611, '', '');
         CREATE TABLE gpkg_geometry_columns (table_name TEXT, column_name TEXT, geometry_type_name TEXT, \
           srs_id INTEGER, z TINYINT, m TINYINT);
         CREATE TABLE meta (fid INTEGER PRIMARY KEY, key TEXT, value TEXT);
         INSERT INTO meta (key, value) VALUES ('projectedCoordSystem', 'epsg:32611');
         CREATE TABLE lanes_polygons (fid INTEGER PRIMARY KEY, geom POLYGON, lane_fid TEXT, \
           lane_index INTEGER, creator_id INTEGER, lane_group_fid INTEGER, speed_limit_mps REAL, \
           left_boundary_fid INTEGER, right_boundary_fid INTEGER, from_edge_fid INTEGER, to_edge_fid INTEGER);
         CREATE TABLE baseline_paths (fid INTEGER PRIMARY KEY, geom LINESTRING, lane_fid INTEGER, \
           lane_connector_fid INTEGER, path_type_fid INTEGER, creator_id INTEGER);
         CREATE TABLE lane_connectors (fid INTEGER PRIMARY KEY, geom LINESTRING, exit_lane_fid INTEGER, \
           entry_lane_fid INTEGER, lane_group_connector_fid INTEGER, intersection_fid INTEGER, \
           speed_limit_mps REAL, traffic_light_stop_line_fids TEXT, creator_id INTEGER);
         CREATE TABLE lane_groups_polygons (fid INTEGER PRIMARY KEY, geom POLYGON, \
           from_edge_fid INTEGER, to_edge_fid INTEGER, creator_id INTEGER);
         CREATE TABLE boundaries (fid INTEGER PRIMARY KEY, geom LINESTRING, boundary_type_fid INTEGER, \
           boundary_segment_fids TEXT, creator_id INTEGER);
         CREATE TABLE intersections (fid INTEGER PRIMARY KEY, geom POLYGON, intersection_type_fid INTEGER);
         CREATE TABLE drivable_area (fid INTEGER PRIMARY KEY, geom POLYGON);",
    )
    .unwrap();
    for t in [
        "lanes_polygons",
        "baseline_paths",
        "lane_connectors",
        "lane_groups_polygons",
        "boundaries",
        "intersections",
        "drivable_area",
    ] {
        c.execute(
            "INSERT INTO gpkg_geometry_columns VALUES (?1, 'geom', 'GEOMETRY', ?2, 0, 0)",
            params![t, SRS],
        )
        .unwrap();
    }
    // Boundaries; 102 is stored against the travel direction.
    for (fid, pts) in [
        (100, vec![(0.0, 3.5), (100.0, 3.5)]),
        (101, vec![(0.0, 0.0), (50.0, 0.0), (100.0, 0.0)]),
        (102, vec![(100.0, -3.5), (0.0, -3.5)]),
        (103, vec![(110.0, 0.0), (200.0, 0.0)]),
        (104, vec![(110.0, -3.5), (200.0, -3.5)]),
    ] {
        c.execute(
            "INSERT INTO boundaries (fid, geom) VALUES (?1, ?2)",
            params![fid, line(&pts)],
        )
        .unwrap();
    }
    for (fid, geom) in [
        (10, rect(0.0, -3.5, 100.0, 3.5)),
        (20, rect(110.0, -3.5, 200.0, 0.0)),
    ] {
        c.execute(
            "INSERT INTO lane_groups_polygons (fid, geom) VALUES (?1, ?2)",
            params![fid, geom],
        )
        .unwrap();
    }
    // fid, lane_index, group, limit, left, right, polygon
    let lanes: [(i64, i64, i64, Option<f64>, i64, i64, Vec<u8>); 3] = [
        (1, 0, 10, Some(13.4), 100, 101, rect(0.0, 0.0, 100.0, 3.5)),
        (2, 1, 10, Some(13.4), 101, 102, rect(0.0, -3.5, 100.0, 0.0)),
        (3, 0, 20, None, 103, 104, rect(110.0, -3.5, 200.0, 0.0)),
    ];
    for (fid, index, group, limit, left, right, geom) in lanes {
        c.execute(
            "INSERT INTO lanes_polygons (fid, geom, lane_index, lane_group_fid, speed_limit_mps, \
             left_boundary_fid, right_boundary_fid) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
            params![fid, geom, index, group, limit, left, right],
        )
        .unwrap();
    }
    let paths: [(i64, Option<i64>, Option<i64>, Vec<(f64, f64)>); 4] = [
        (
            1,
            Some(1),
            None,
            vec![(0.0, 1.75), (50.0, 1.75), (100.0, 1.75)],
        ),
        (
            2,
            Some(2),
            None,
            vec![(0.0, -1.75), (50.0, -1.75), (100.0, -1.75)],
        ),
        (3, Some(3), None, vec![(110.0, -1.75), (200.0, -1.75)]),
        (
            4,
            None,
            Some(1),
            vec![(100.0, -1.75), (105.0, -1.75), (110.0, -1.75)],
        ),
    ];
    for (fid, lane, conn, pts) in paths {
        c.execute(
            "INSERT INTO baseline_paths (fid, geom, lane_fid, lane_connector_fid) VALUES (?1, ?2, ?3, ?4)",
            params![fid, line(&pts), lane, conn],
        )
        .unwrap();
    }
    // exit_lane_fid = 2 (where traffic comes from), entry_lane_fid = 3.
    c.execute(
        "INSERT INTO lane_connectors (fid, geom, exit_lane_fid, entry_lane_fid, speed_limit_mps) \
         VALUES (1, ?1, 2, 3, 8.9)",
        params![line(&[(100.0, -1.75), (110.0, -1.75)])],
    )
    .unwrap();
    c.execute(
        "INSERT INTO intersections (fid, geom) VALUES (1, ?1)",
        params![rect(100.0, -3.5, 110.0, 3.5)],
    )
    .unwrap();
    c.execute(
        "INSERT INTO drivable_area (fid, geom) VALUES (1, ?1)",
        params![rect(-5.0, -8.0, 205.0, 8.0)],
    )
    .unwrap();
}

/// The ego at frame k (20 Hz): rear axle, heading, speed.
fn ego_at(k: u32) -> (f64, f64, f64, f64) {
    let t = f64::from(k) * 0.05;
    (
        10.0 + 5.0 * t + 0.3 * t * t,
        -1.75 + 0.02 * t,
        0.004,
        5.0 + 0.6 * t,
    )
}

/// The log: 2 s at 20 Hz (41 lidar_pc frames, written in reverse), the ego
/// and three tracks: a vehicle (all frames), a traffic cone (all frames, no
/// velocities) and a pedestrian (frames 5 to 30).
fn write_log(path: &Path) {
    let c = Connection::open(path).unwrap();
    c.execute_batch(
        "CREATE TABLE log (token BLOB PRIMARY KEY, vehicle_name TEXT, date TEXT, timestamp INTEGER, \
           logfile TEXT, location TEXT, map_version TEXT);
         CREATE TABLE ego_pose (token BLOB PRIMARY KEY, timestamp INTEGER, x REAL, y REAL, z REAL, \
           qw REAL, qx REAL, qy REAL, qz REAL, vx REAL, vy REAL, vz REAL, acceleration_x REAL, \
           acceleration_y REAL, acceleration_z REAL, angular_rate_x REAL, angular_rate_y REAL, \
           angular_rate_z REAL, epsg INTEGER, log_token BLOB);
         CREATE TABLE lidar_pc (token BLOB PRIMARY KEY, next_token BLOB, prev_token BLOB, \
           scene_token BLOB, ego_pose_token BLOB, lidar_token BLOB, filename TEXT, timestamp INTEGER);
         CREATE TABLE category (token BLOB PRIMARY KEY, name TEXT, description TEXT);
         CREATE TABLE track (token BLOB PRIMARY KEY, category_token BLOB, width REAL, length REAL, height REAL);
         CREATE TABLE lidar_box (token BLOB PRIMARY KEY, lidar_pc_token BLOB, track_token BLOB, \
           next_token BLOB, prev_token BLOB, x REAL, y REAL, z REAL, width REAL, length REAL, \
           height REAL, vx REAL, vy REAL, vz REAL, yaw REAL, confidence REAL);",
    )
    .unwrap();
    for (k, name) in ["vehicle", "pedestrian", "traffic_cone"].iter().enumerate() {
        c.execute(
            "INSERT INTO category (token, name) VALUES (?1, ?2)",
            params![token(0xc0, k as u32), name],
        )
        .unwrap();
    }
    for (k, (cat, w, l)) in [(0u32, 1.9, 4.6), (1, 0.7, 0.7), (2, 0.4, 0.4)]
        .into_iter()
        .enumerate()
    {
        c.execute(
            "INSERT INTO track (token, category_token, width, length, height) VALUES (?1, ?2, ?3, ?4, 1.5)",
            params![token(0x70, k as u32), token(0xc0, cat), w, l],
        )
        .unwrap();
    }
    let mut boxes = 0;
    for k in (0..41u32).rev() {
        let (x, y, h, v) = ego_at(k);
        let ts = T0 + i64::from(k) * 50_000;
        c.execute(
            "INSERT INTO ego_pose (token, timestamp, x, y, z, qw, qx, qy, qz, vx, vy) \
             VALUES (?1, ?2, ?3, ?4, 0, ?5, 0, 0, ?6, ?7, 0.05)",
            params![
                token(0xe0, k),
                ts,
                x,
                y,
                (h / 2.0).cos(),
                (h / 2.0).sin(),
                v
            ],
        )
        .unwrap();
        c.execute(
            "INSERT INTO lidar_pc (token, ego_pose_token, timestamp) VALUES (?1, ?2, ?3)",
            params![token(0x1d, k), token(0xe0, k), ts],
        )
        .unwrap();
    }
    for k in 0..41u32 {
        let t = f64::from(k) * 0.05;
        // track, x, y, yaw, vx, vy
        let mut rows: Vec<(u32, f64, f64, f64, Option<f64>, Option<f64>)> = vec![
            (0, 30.0 + 8.0 * t, 1.75, 0.0, Some(8.0), Some(0.0)),
            (2, 150.0, -3.0, 0.3, None, None),
        ];
        if (5..=30).contains(&k) {
            rows.push((
                1,
                60.0,
                4.0 - 1.2 * t,
                -std::f64::consts::FRAC_PI_2,
                Some(0.0),
                Some(-1.2),
            ));
        }
        for (tr, x, y, yaw, vx, vy) in rows {
            boxes += 1;
            c.execute(
                "INSERT INTO lidar_box (token, lidar_pc_token, track_token, x, y, z, width, length, \
                 height, vx, vy, yaw, confidence) VALUES (?1, ?2, ?3, ?4, ?5, 0, 2.0, 4.5, 1.5, ?6, ?7, ?8, 0.9)",
                params![token(0xb0, boxes), token(0x1d, k), token(0x70, tr), x, y, vx, vy, yaw],
            )
            .unwrap();
        }
    }
}

fn fixture(name: &str) -> (PathBuf, PathBuf) {
    let dir = tmp(name);
    let db = dir.join("2021.07.16.20.45.29_veh-35_01095_01486.db");
    let gpkg = dir.join("map.gpkg");
    write_log(&db);
    write_map(&gpkg);
    (db, gpkg)
}

fn import(db: &Path, opts: &Options) -> Result<Scenario, ImportError> {
    point_import::import(db, Some(Format::NuPlan), opts)
}

#[test]
fn map_lanes_neighbours_connector_and_speed_limits_round_trip() {
    let (db, _) = fixture("map");
    let s = import(&db, &Options::default()).unwrap();
    let lanes = &s.map.lanes;
    assert_eq!(lanes.len(), 4, "3 lanes + 1 connector");
    let lane = |id: u32| lanes.iter().find(|l| l.id == LaneId(id)).unwrap();
    // lane_index 0 is nuPlan's leftmost: lane 2 (index 1) is the rightmost.
    assert_eq!(lane(2).right, None);
    assert_eq!(lane(2).left, Some(LaneId(1)));
    assert_eq!(lane(1).right, Some(LaneId(2)));
    assert_eq!(lane(1).left, None);
    assert_eq!((lane(3).left, lane(3).right), (None, None));
    // The connector: id = offset 4 + fid 1; from lane 2 (exit_lane_fid) to 3.
    assert_eq!(s.metadata["nuplan_connector_id_offset"], 4);
    let conn = lane(5);
    assert_eq!(conn.kind, LaneKind::Connector);
    assert_eq!(conn.predecessors, vec![LaneId(2)]);
    assert_eq!(conn.successors, vec![LaneId(3)]);
    assert_eq!(lane(2).successors, vec![LaneId(5)]);
    assert_eq!(lane(3).predecessors, vec![LaneId(5)]);
    assert!(lane(1).successors.is_empty());
    // Speed limits: file values, and the urban default for lane 3.
    assert_eq!(lane(1).speed_limit, 13.4);
    assert_eq!(conn.speed_limit, 8.9);
    assert_eq!(lane(3).speed_limit, speed_limit::URBAN);
    let src = s.metadata["speed_limit_source"].as_str().unwrap();
    assert!(
        src.starts_with("default 15.65 m/s") && src.contains("1 of 4"),
        "{src}"
    );
    // Widths from the boundaries; boundary 102 was turned to the travel direction.
    for id in [1, 2, 3] {
        assert!(
            (lane(id).width - 3.5).abs() < 1e-9,
            "lane {id}: {}",
            lane(id).width
        );
    }
    let b = lane(2).boundaries.as_ref().unwrap();
    assert_eq!(b.right.points()[0].x, 0.0);
    assert_eq!(b.left.points()[0].y, 0.0);
    assert_eq!(lane(2).centerline.points()[2].x, 100.0);
    assert_eq!(s.map.intersections.len(), 1);
    assert_eq!(s.map.intersections[0].points.len(), 4);
    assert_eq!(s.map.drivable_areas.len(), 1);
}

#[test]
fn log_ego_expert_agents_and_ids_round_trip() {
    let (db, gpkg) = fixture("log");
    let s = import(&db, &Options::default()).unwrap();
    assert_eq!(s.version, point_sim::scenario::FORMAT_VERSION);
    assert_eq!(s.name, "2021.07.16.20.45.29_veh-35_01095_01486");
    assert_eq!(s.duration, 2.0);
    let m = &s.metadata;
    assert_eq!(m["source"], "nuplan");
    assert_eq!(m["source_dt"], 0.05);
    assert_eq!(m["ego_source"], "nuplan ego_pose");
    assert_eq!(m["recorded_duration"], 2.0);
    assert_eq!(m["source_file"], db.display().to_string());
    assert_eq!(m["source_map_file"], gpkg.display().to_string());
    // 2 s at 10 Hz, decimated from 20 Hz: the even frames exactly.
    let expert = s.expert.as_ref().unwrap();
    assert_eq!(expert.len(), 21);
    for (k, st) in expert.iter().enumerate() {
        let (x, y, h, v) = ego_at(2 * k as u32);
        assert_eq!((st.pose.x, st.pose.y, st.v), (x, y, v), "step {k}");
        assert!((st.pose.heading - h).abs() < 1e-12);
    }
    assert_eq!(s.ego.initial.pose.x, 10.0);
    assert_eq!(s.ego.initial.v, 5.0);
    assert_eq!(s.ego.vehicle, point_sim::VehicleParams::PACIFICA);
    // Agents: ids by first appearance (vehicle, cone, then pedestrian).
    assert_eq!(s.agents.len(), 3);
    let a = |id: u32| s.agents.iter().find(|a| a.id == id).unwrap();
    assert_eq!(a(1).kind, AgentKind::Vehicle);
    assert_eq!((a(1).length, a(1).width), (4.6, 1.9), "the track's box");
    assert_eq!(a(1).recording.start_step, 0);
    assert_eq!(a(1).recording.states.len(), 21);
    let st = a(1).recording.states[10];
    assert!((st.pose.x - 38.0).abs() < 1e-9 && st.pose.y == 1.75 && st.v == 8.0);
    assert_eq!(a(2).kind, AgentKind::StaticObject);
    assert_eq!((a(2).length, a(2).width), (0.4, 0.4));
    assert!(a(2).recording.states.iter().all(|s| s.v == 0.0));
    assert_eq!(a(3).kind, AgentKind::Pedestrian);
    assert_eq!(a(3).recording.start_step, 3, "first box at 0.25 s");
    assert_eq!(a(3).recording.states.len(), 13, "0.3 s to 1.5 s");
    assert!((a(3).recording.states[0].v - 1.2).abs() < 1e-6);
    let tracks = m["nuplan_tracks"].as_object().unwrap();
    assert_eq!(tracks.len(), 3);
    assert_eq!(tracks["1"], hex(&token(0x70, 0)));
    assert_eq!(tracks["2"], hex(&token(0x70, 2)));
    assert_eq!(tracks["3"], hex(&token(0x70, 1)));
    // The scenario survives a JSON round trip.
    let back = Scenario::from_json_str(&s.to_json_string()).unwrap();
    assert_eq!(back.agents.len(), 3);
}

#[test]
fn a_recorded_vehicle_can_be_the_ego() {
    let (db, gpkg) = fixture("agent-ego");
    let opts = Options {
        ego: EgoChoice::Agent(1),
        map: Some(gpkg),
        duration: Some(5.0),
        ..Options::default()
    };
    let s = import(&db, &opts).unwrap();
    assert_eq!(s.metadata["ego_source"], "agent 1");
    assert_eq!(s.duration, 5.0);
    assert_eq!(s.metadata["recorded_duration"], 2.0);
    assert!(s.agents.iter().all(|a| a.id != 1));
    // nuPlan's ego drives as agent 0, at its box centre.
    let ego0 = s.agents.iter().find(|a| a.id == 0).unwrap();
    assert!((ego0.recording.states[0].pose.x - (10.0 + 1.461)).abs() < 1e-3);
    let expert = s.expert.as_ref().unwrap();
    assert_eq!(expert.len(), 21);
    assert!(
        (expert[0].pose.x - (30.0 - 1.461)).abs() < 1e-9,
        "rear axle"
    );
    assert_eq!((s.ego.vehicle.length, s.ego.vehicle.width), (4.6, 1.9));
    let err = import(
        &db,
        &Options {
            ego: EgoChoice::Agent(3),
            ..Options::default()
        },
    )
    .unwrap_err();
    assert!(
        err.to_string()
            .contains("agent 3: is a Pedestrian, not a vehicle"),
        "{err}"
    );
    let err = import(
        &db,
        &Options {
            ego: EgoChoice::Agent(99),
            ..Options::default()
        },
    )
    .unwrap_err();
    assert!(err.to_string().contains("agent 99"), "{err}");
}

#[test]
fn a_missing_table_is_named() {
    let (db, _) = fixture("missing-table");
    Connection::open(&db)
        .unwrap()
        .execute_batch("DROP TABLE lidar_box")
        .unwrap();
    let err = import(&db, &Options::default()).unwrap_err().to_string();
    assert!(err.contains(&db.display().to_string()), "{err}");
    assert!(
        err.contains("table lidar_box") && err.contains("missing"),
        "{err}"
    );

    let (db, gpkg) = fixture("missing-layer");
    Connection::open(&gpkg)
        .unwrap()
        .execute_batch("DROP TABLE lane_connectors")
        .unwrap();
    let err = import(&db, &Options::default()).unwrap_err().to_string();
    assert!(
        err.contains("map.gpkg") && err.contains("table lane_connectors"),
        "{err}"
    );
}

#[test]
fn a_corrupt_geometry_names_layer_fid_and_reason() {
    let (db, gpkg) = fixture("corrupt");
    let c = Connection::open(&gpkg).unwrap();
    let mut blob = line(&[(0.0, 0.0), (50.0, 0.0), (100.0, 0.0)]);
    blob.truncate(blob.len() - 10);
    c.execute(
        "UPDATE boundaries SET geom = ?1 WHERE fid = 101",
        params![blob],
    )
    .unwrap();
    let err = import(&db, &Options::default()).unwrap_err().to_string();
    assert!(err.contains("map.gpkg"), "{err}");
    assert!(err.contains("table boundaries fid 101"), "{err}");
    assert!(err.contains("bad WKB"), "{err}");
    // Not a GeoPackage blob at all.
    c.execute(
        "UPDATE lanes_polygons SET geom = x'00010203' WHERE fid = 3",
        [],
    )
    .unwrap();
    c.execute(
        "UPDATE boundaries SET geom = ?1 WHERE fid = 101",
        params![line(&[(0.0, 0.0), (100.0, 0.0)])],
    )
    .unwrap();
    let err = import(&db, &Options::default()).unwrap_err().to_string();
    assert!(
        err.contains("table lanes_polygons fid 3") && err.contains("shorter than"),
        "{err}"
    );
}

#[test]
fn a_missing_or_bad_map_or_log_is_an_error_not_a_panic() {
    let (db, gpkg) = fixture("no-map");
    std::fs::remove_file(&gpkg).unwrap();
    let err = import(&db, &Options::default()).unwrap_err().to_string();
    assert!(err.contains("no map"), "{err}");
    let opts = Options {
        map: Some(gpkg.clone()),
        ..Options::default()
    };
    let err = import(&db, &opts).unwrap_err();
    assert!(matches!(err, ImportError::Io { .. }), "{err}");
    // A file that is not SQLite.
    std::fs::write(&gpkg, b"this is not a database, just some text long enough").unwrap();
    let err = import(&db, &opts).unwrap_err();
    assert!(matches!(err, ImportError::Syntax { .. }), "{err}");
    assert!(err.to_string().contains("map.gpkg"), "{err}");
    // A lidar_box naming no track.
    let (db, _) = fixture("dangling");
    Connection::open(&db)
        .unwrap()
        .execute_batch("DELETE FROM track WHERE rowid = 2")
        .unwrap();
    let err = import(&db, &Options::default()).unwrap_err().to_string();
    assert!(
        err.contains("table lidar_box row") && err.contains("track_token"),
        "{err}"
    );
}
