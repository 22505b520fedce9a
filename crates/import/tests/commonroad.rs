//! The CommonRoad importer on the real files in `shared/data/commonroad`
//! (path from `POINT_SHARED_DATA`, default `../shared/data` beside the
//! repository), and on broken ones.

use point_import::commonroad::{self, parse};
use point_import::{EgoChoice, ImportError, Options};
use point_sim::lane_graph::LaneKind;
use point_sim::{AgentKind, Scenario, SignalState};
use std::path::PathBuf;

fn shared_data() -> PathBuf {
    let dir = std::env::var_os("POINT_SHARED_DATA").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
        PathBuf::from,
    );
    assert!(
        dir.join("commonroad").is_dir(),
        "the shared data is missing: expected {}/commonroad (set POINT_SHARED_DATA to the folder holding commonroad/)",
        dir.display()
    );
    dir
}

fn file(name: &str) -> PathBuf {
    shared_data().join("commonroad").join(name)
}

fn all_files() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(shared_data().join("commonroad"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "xml"))
        .collect();
    v.sort();
    v
}

#[test]
fn all_53_real_files_import_and_validate() {
    let files = all_files();
    assert_eq!(files.len(), 53);
    let mut agents = 0;
    for f in &files {
        let s = commonroad::import(f, &Options::default())
            .unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        let raw = commonroad::read_raw(f).unwrap();
        assert_eq!(s.map.lanes.len(), raw.lanelets.len(), "{}", f.display());
        assert!(s.duration >= 0.9, "{}: {} s", f.display(), s.duration);
        agents += s.agents.len();
        // Round trip through the native format.
        let text = serde_json::to_string(&s).unwrap();
        assert_eq!(Scenario::from_json_str(&text).unwrap(), s);
    }
    // SOURCE.md counts 1,169 vehicles over the 53 files.
    assert_eq!(agents, 1169);
}

#[test]
fn us101_lanes_neighbours_and_recordings_carry_over() {
    let path = file("USA_US101-4_1_T-1.xml");
    let raw = commonroad::read_raw(&path).unwrap();
    assert_eq!(raw.version, "2020a");
    assert_eq!(raw.lanelets.len(), 12);
    assert_eq!(raw.obstacles.len(), 22);
    let s = commonroad::import(&path, &Options::default()).unwrap();
    let map = s.build_map().unwrap();
    // Lanelet 2 has lanelet 6 on its right (adjacentRight same), so 6 has 2 on its left.
    let l2 = map.lane(point_sim::LaneId(2));
    let right = l2.right.expect("lanelet 2 has a right neighbour");
    assert_eq!(map.lane(right).left, Some(point_sim::LaneId(2)));
    // The centre is the bounds' midpoint, point by point.
    let lanelet2 = raw.lanelets.iter().find(|l| l.id == 2).unwrap();
    let c0 = l2.centerline.points()[0];
    assert!((c0.x - 0.5 * (lanelet2.left[0][0] + lanelet2.right[0][0])).abs() < 1e-12);
    // Obstacle 373: 0.1 s recording kept exactly.
    let o = raw.obstacles.iter().find(|o| o.id == 373).unwrap();
    let a = s.agents.iter().find(|a| a.id == 373).unwrap();
    assert_eq!(a.kind, AgentKind::Vehicle);
    assert_eq!(a.recording.states.len(), o.states.len());
    assert_eq!(a.recording.states[1].pose.x, 22.0989);
    assert_eq!(a.recording.states[1].v, 16.4744);
    assert!((a.length - 4.7244).abs() < 1e-12 && (a.width - 2.1031).abs() < 1e-12);
    // 2020a US-101 is tagged highway: no limits in the file, the freeway default.
    assert!((l2.speed_limit - point_import::speed_limit::FREEWAY).abs() < 1e-12);
    assert!(
        s.metadata["speed_limit_source"]
            .as_str()
            .unwrap()
            .contains("highway")
    );
    // The planning problem's ego is at the rear axle, 1.461 m behind (0, 0).
    let e = &s.ego.initial;
    assert!((e.pose.x.hypot(e.pose.y) - 1.461).abs() < 1e-9);
    assert_eq!(s.metadata["ego_source"], "planning problem 458");
    assert!(s.expert.is_none());
}

#[test]
fn a_recorded_vehicle_as_ego_is_removed_and_becomes_the_expert() {
    let path = file("USA_US101-4_1_T-1.xml");
    let opts = Options {
        ego: EgoChoice::Agent(373),
        ..Options::default()
    };
    let s = commonroad::import(&path, &opts).unwrap();
    assert_eq!(s.agents.len(), 21);
    assert!(s.agents.iter().all(|a| a.id != 373));
    let expert = s.expert.as_ref().unwrap();
    // Box centre (20.8465, -38.8751), heading -0.74444: the rear axle is
    // 1.461 m behind along the heading.
    let (h, x, y) = (-0.74444f64, 20.8465, -38.8751);
    assert!((expert[0].pose.x - (x - 1.461 * h.cos())).abs() < 1e-9);
    assert!((expert[0].pose.y - (y - 1.461 * h.sin())).abs() < 1e-9);
    assert_eq!(s.ego.initial.v, 16.322);
    assert_eq!(s.metadata["ego_source"], "agent 373");
    let missing = commonroad::import(
        &path,
        &Options {
            ego: EgoChoice::Agent(999_999),
            ..Options::default()
        },
    );
    assert!(missing.unwrap_err().to_string().contains("obstacle 999999"));
}

#[test]
fn the_a9_file_at_0_2_s_is_interpolated_to_0_1_s() {
    let path = file("DEU_A9-3_1_T-1.xml");
    let raw = commonroad::read_raw(&path).unwrap();
    assert_eq!(raw.dt, 0.2);
    let s = commonroad::import(&path, &Options::default()).unwrap();
    assert_eq!(s.metadata["source_dt"], 0.2);
    let o = &raw.obstacles[0];
    let a = s.agents.iter().find(|a| u64::from(a.id) == o.id).unwrap();
    assert_eq!(a.recording.states.len(), 2 * (o.states.len() - 1) + 1);
    // Step 1 (0.1 s) lies halfway between the file's steps 0 and 1.
    let mid = 0.5 * (o.states[0].x + o.states[1].x);
    assert!((a.recording.states[1].pose.x - mid).abs() < 1e-9);
    assert_eq!(a.recording.states[2].pose.x, o.states[1].x);
    // The A9 file states 27.78 m/s on every lanelet.
    assert!(s.map.lanes.iter().all(|l| l.speed_limit == 27.78));
    assert_eq!(s.metadata["speed_limit_source"], "file");
}

#[test]
fn lankershim_2020a_has_lights_intersections_and_sign_limits() {
    let path = file("USA_Lanker-1_3_T-1.xml");
    let raw = commonroad::read_raw(&path).unwrap();
    assert_eq!(raw.traffic_lights.len(), 8);
    assert_eq!(raw.intersections.len(), 1);
    let s = commonroad::import(&path, &Options::default()).unwrap();
    assert!(!s.traffic_lights.is_empty());
    let map = s.build_map().unwrap();
    assert!(!map.intersections().is_empty());
    let connectors = s
        .map
        .lanes
        .iter()
        .filter(|l| l.kind == LaneKind::Connector)
        .count();
    assert!(connectors > 0);
    // The inside of the intersection is in an intersection area.
    let c = s
        .map
        .lanes
        .iter()
        .find(|l| l.kind == LaneKind::Connector)
        .unwrap();
    let mid = c.centerline.point_at(c.length() / 2.0);
    assert!(map.in_intersection(mid));
    // Speed limits from the R2-1 signs: 13.4112 m/s = 30 mph.
    assert!(
        s.map
            .lanes
            .iter()
            .any(|l| (l.speed_limit - 13.4112).abs() < 1e-9)
    );
    // Light 11522 cycles green 170, yellow 30, red 800 with offset 790.
    let light = raw.traffic_lights.iter().find(|l| l.id == 11522).unwrap();
    let at = |t: f64| point_import::commonroad::convert::signal_at(light, t);
    assert_eq!(at(0.0), SignalState::Red); // (0 - 790) mod 1000 = 210: red
    assert_eq!(at(790.0), SignalState::Green);
    assert_eq!(at(965.0), SignalState::Yellow);
    // Opposite-direction neighbours carry over.
    assert!(s.map.lanes.iter().any(|l| l.left_opposite.is_some()));
}

fn write_temp(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("point-import-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

const HEADER: &str = r#"<?xml version="1.0"?>
<commonRoad commonRoadVersion="2020a" benchmarkID="T-1" timeStepSize="0.1">"#;

fn lanelet(id: u32, left: &[(f64, f64)], right: &[(f64, f64)]) -> String {
    let pts = |v: &[(f64, f64)]| {
        v.iter()
            .map(|(x, y)| format!("<point><x>{x}</x><y>{y}</y></point>"))
            .collect::<String>()
    };
    format!(
        "<lanelet id=\"{id}\"><leftBound>{}</leftBound><rightBound>{}</rightBound></lanelet>",
        pts(left),
        pts(right)
    )
}

fn import_text(text: &str) -> Result<Scenario, ImportError> {
    static CASE: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = CASE.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let p = write_temp(&format!("case{n}.xml"), text);
    let r = commonroad::import(&p, &Options::default());
    std::fs::remove_file(&p).unwrap();
    r
}

#[test]
fn a_truncated_file_is_a_syntax_error_with_its_line() {
    let text = std::fs::read_to_string(file("USA_US101-4_1_T-1.xml")).unwrap();
    let cut = &text[..text.len() / 2];
    let err = import_text(cut).unwrap_err();
    assert!(matches!(err, ImportError::Syntax { .. }), "{err}");
    assert!(err.to_string().contains(".xml: line"), "{err}");
}

#[test]
fn a_bound_with_one_point_is_named() {
    let l = lanelet(7, &[(0.0, 2.0)], &[(0.0, -2.0)]);
    let err = import_text(&format!("{HEADER}{l}</commonRoad>")).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("lanelet 7: leftBound needs at least 2 points, got 1"),
        "{msg}"
    );
}

#[test]
fn bounds_of_different_lengths_are_refused() {
    let l = lanelet(
        8,
        &[(0.0, 2.0), (10.0, 2.0), (20.0, 2.0)],
        &[(0.0, -2.0), (20.0, -2.0)],
    );
    let msg = import_text(&format!("{HEADER}{l}</commonRoad>"))
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("lanelet 8: leftBound has 3 points and rightBound 2"),
        "{msg}"
    );
}

#[test]
fn an_obstacle_without_states_is_named() {
    let l = lanelet(1, &[(0.0, 2.0), (50.0, 2.0)], &[(0.0, -2.0), (50.0, -2.0)]);
    let o = "<dynamicObstacle id=\"42\"><type>car</type><shape><rectangle><length>4</length><width>2</width></rectangle></shape></dynamicObstacle>";
    let msg = import_text(&format!("{HEADER}{l}{o}</commonRoad>"))
        .unwrap_err()
        .to_string();
    assert!(msg.contains("obstacle 42: no states"), "{msg}");
}

#[test]
fn an_unknown_version_and_a_bad_number_are_refused_not_guessed() {
    let l = lanelet(1, &[(0.0, 2.0), (50.0, 2.0)], &[(0.0, -2.0), (50.0, -2.0)]);
    let msg = import_text(&format!(
        "<commonRoad commonRoadVersion=\"2018a\" timeStepSize=\"0.1\">{l}</commonRoad>"
    ))
    .unwrap_err()
    .to_string();
    assert!(msg.contains("2018a"), "{msg}");
    let bad = lanelet(1, &[(0.0, 2.0), (50.0, 2.0)], &[(0.0, -2.0), (50.0, -2.0)])
        .replace("<x>50</x>", "<x>fifty</x>");
    let msg = import_text(&format!("{HEADER}{bad}</commonRoad>"))
        .unwrap_err()
        .to_string();
    assert!(msg.contains("`fifty` is not a finite number"), "{msg}");
}

#[test]
fn a_minimal_2018b_file_with_a_planning_problem_imports() {
    let l = lanelet(
        1,
        &[(0.0, 2.0), (100.0, 2.0)],
        &[(0.0, -2.0), (100.0, -2.0)],
    );
    let text = format!(
        r#"<commonRoad commonRoadVersion="2018b" timeStepSize="0.1">{l}
<obstacle id="5"><role>dynamic</role><type>truck</type>
<initialState><position><point><x>30</x><y>0</y></point></position><orientation><exact>0</exact></orientation><time><exact>0</exact></time><velocity><exact>10</exact></velocity></initialState>
<trajectory><state><position><point><x>31</x><y>0</y></point></position><orientation><exact>0</exact></orientation><time><exact>1</exact></time><velocity><exact>10</exact></velocity></state></trajectory></obstacle>
<planningProblem id="9"><initialState><position><point><x>10</x><y>0</y></point></position><orientation><exact>0</exact></orientation><time><exact>0</exact></time><velocity><exact>8</exact></velocity></initialState></planningProblem>
</commonRoad>"#
    );
    let s = import_text(&text).unwrap();
    assert_eq!(s.agents.len(), 1);
    assert_eq!(s.agents[0].kind, AgentKind::Truck);
    // No shape: the truck's nominal box.
    assert_eq!((s.agents[0].length, s.agents[0].width), (10.0, 2.5));
    assert!((s.ego.initial.pose.x - (10.0 - 1.461)).abs() < 1e-12);
    assert_eq!(s.ego.initial.v, 8.0);
    // 4 m wide lane, no limit and no road type: the urban default.
    assert!((s.map.lanes[0].width - 4.0).abs() < 1e-12);
    assert_eq!(s.map.lanes[0].speed_limit, point_import::speed_limit::URBAN);
    let _ = parse::parse(&text, "x").unwrap();
}

#[test]
fn stitching_joins_the_sections_of_every_real_map() {
    let opts = Options {
        stitch: true,
        ..Options::default()
    };
    for f in all_files() {
        let plain = commonroad::import(&f, &Options::default()).unwrap();
        let s = commonroad::import(&f, &opts).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        assert!(
            s.map.lanes.len() <= plain.map.lanes.len(),
            "{}",
            f.display()
        );
        let total = |m: &point_sim::MapSpec| m.lanes.iter().map(|l| l.length()).sum::<f64>();
        // Joining keeps the road's length (junction points are shared).
        assert!(
            (total(&s.map) - total(&plain.map)).abs() < 1.0,
            "{}",
            f.display()
        );
    }
    // US-101 4_1: 12 lanelets in sections; stitched, the longest lane runs the map.
    let s = commonroad::import(&file("USA_US101-4_1_T-1.xml"), &opts).unwrap();
    let longest = s.map.lanes.iter().map(|l| l.length()).fold(0.0, f64::max);
    assert!(s.map.lanes.len() < 12, "{} lanes", s.map.lanes.len());
    assert!(longest > 110.0, "{longest}");
    let map = s.build_map().unwrap();
    let widest = s
        .map
        .lanes
        .iter()
        .map(|l| map.lane_count(l.id))
        .max()
        .unwrap();
    assert!(widest >= 5, "{widest} lanes across");
}
