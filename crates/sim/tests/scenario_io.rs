//! Loading scenario files: every validation error names the offending path,
//! broken or hostile input is an error and never a panic, and files load
//! with their name in the error.

use point_sim::lane_graph::straight_road;
use point_sim::scenario::FORMAT_VERSION;
use point_sim::{
    AgentKind, AgentPolicy, AgentSpec, AgentState, EgoSpec, EgoState, LaneId, PointOfInterest,
    Pose, Recording, Scenario, ScenarioError, SceneGraph, Simulation, TrafficMode, VehicleParams,
};
use proptest::prelude::*;
use serde_json::{Value, json};
use std::collections::BTreeMap;

fn valid() -> Scenario {
    let states = (0..30)
        .map(|k| AgentState {
            pose: Pose::new(40.0 + 0.8 * k as f64, 3.5, 0.0),
            v: 8.0,
        })
        .collect();
    let mut metadata = BTreeMap::new();
    metadata.insert("seed".to_string(), json!(7));
    Scenario {
        version: FORMAT_VERSION,
        name: "io".into(),
        map: straight_road(2, 3.5, 200.0, 15.0),
        ego: EgoSpec {
            initial: EgoState::at(Pose::new(10.0, 0.0, 0.0), 8.0),
            vehicle: VehicleParams::PACIFICA,
        },
        agents: vec![
            AgentSpec {
                id: 1,
                kind: AgentKind::Vehicle,
                length: 4.5,
                width: 1.9,
                policy: AgentPolicy::LogThenIdm,
                idm: Some(point_sim::idm::IdmParams::NUPLAN_AGENT),
                recording: Recording {
                    start_step: 0,
                    states,
                },
            },
            AgentSpec {
                id: 2,
                kind: AgentKind::StaticObject,
                length: 0.5,
                width: 0.5,
                policy: AgentPolicy::LogReplay,
                idm: None,
                recording: Recording {
                    start_step: 0,
                    states: vec![
                        AgentState {
                            pose: Pose::new(150.0, -2.5, 0.0),
                            v: 0.0
                        };
                        50
                    ],
                },
            },
        ],
        expert: Some(
            (0..50)
                .map(|k| AgentState {
                    pose: Pose::new(10.0 + 0.8 * k as f64, 0.0, 0.0),
                    v: 8.0,
                })
                .collect(),
        ),
        route: vec![LaneId(0)],
        duration: 5.0,
        pois: vec![PointOfInterest {
            name: "pharmacy".into(),
            lane: LaneId(0),
            s: 150.0,
        }],
        traffic_lights: vec![],
        stop_lines: vec![],
        metadata,
    }
}

/// The valid scenario with every format-version-2 field in use: a bus and a
/// motorcycle, an opposite-direction lane on the left, a right lane that
/// ends at 120 m and merges into lane 1, a traffic light and a stop line.
fn valid_v2() -> Scenario {
    use point_sim::lane_graph::{Lane, LaneKind};
    use point_sim::polyline::Polyline;
    use point_sim::{SignalState, StopLine, TrafficLight, Vec2};
    let mut s = valid();
    s.map.lanes[0].centerline =
        Polyline::straight(Vec2::new(0.0, 0.0), Vec2::new(120.0, 0.0)).unwrap();
    s.map.lanes[0].merges_into = Some(LaneId(1));
    s.map.lanes[1].left_opposite = Some(LaneId(2));
    s.map.lanes.push(Lane {
        id: LaneId(2),
        kind: LaneKind::Lane,
        centerline: Polyline::straight(Vec2::new(200.0, 7.0), Vec2::new(0.0, 7.0)).unwrap(),
        width: 3.5,
        boundaries: None,
        speed_limit: 15.0,
        left: None,
        right: None,
        successors: vec![],
        predecessors: vec![],
        left_opposite: Some(LaneId(1)),
        merges_into: None,
    });
    s.agents[0].kind = AgentKind::Bus;
    s.agents[1].kind = AgentKind::Motorcycle;
    s.pois[0].s = 100.0;
    s.traffic_lights = vec![TrafficLight {
        id: 4,
        lane: LaneId(1),
        s: 180.0,
        states: vec![SignalState::Green, SignalState::Yellow, SignalState::Red],
    }];
    s.stop_lines = vec![StopLine {
        lane: LaneId(1),
        s: 178.0,
    }];
    s
}

fn v2_error_after(edit: impl FnOnce(&mut Value)) -> String {
    let mut v: Value = serde_json::from_str(&valid_v2().to_json_string()).unwrap();
    edit(&mut v);
    match Scenario::from_json_str(&v.to_string()) {
        Ok(_) => panic!("the edited scenario was accepted"),
        Err(e) => e.to_string(),
    }
}

fn valid_json() -> Value {
    serde_json::from_str(&valid().to_json_string()).unwrap()
}

/// Applies `edit` to the valid scenario's JSON and returns the load error.
fn error_after(edit: impl FnOnce(&mut Value)) -> String {
    let mut v = valid_json();
    edit(&mut v);
    match Scenario::from_json_str(&v.to_string()) {
        Ok(_) => panic!("the edited scenario was accepted"),
        Err(e) => e.to_string(),
    }
}

#[track_caller]
fn starts(err: &str, prefix: &str) {
    assert!(
        err.starts_with(prefix),
        "{err:?} does not start with {prefix:?}"
    );
}

#[test]
fn the_valid_scenario_round_trips() {
    let s = valid();
    let text = s.to_json_string();
    assert_eq!(Scenario::from_json_str(&text).unwrap(), s);
    assert_eq!(Scenario::from_json_str(&s.to_json_pretty()).unwrap(), s);
    assert_eq!(s.steps(), 50);
}

#[test]
fn version_and_duration_errors() {
    let e = error_after(|v| v["version"] = json!(3));
    assert_eq!(
        e,
        "version: unsupported format version 3, this build reads version 2 \
         (regenerate or convert the file)"
    );
    starts(
        &error_after(|v| v["duration"] = json!(-1.0)),
        "duration: must be in (0, 3600] s",
    );
    starts(&error_after(|v| v["duration"] = json!(0.0)), "duration: ");
    starts(
        &error_after(|v| v["duration"] = json!(7200.0)),
        "duration: ",
    );
}

#[test]
fn negative_or_zero_lengths_name_their_field() {
    assert_eq!(
        error_after(|v| v["map"]["lanes"][1]["width"] = json!(-3.5)),
        "map: lanes[1].width: must be a positive finite number, got -3.5"
    );
    assert_eq!(
        error_after(|v| v["map"]["lanes"][0]["speed_limit"] = json!(0.0)),
        "map: lanes[0].speed_limit: must be a positive finite number, got 0"
    );
    assert_eq!(
        error_after(|v| v["agents"][0]["length"] = json!(-4.5)),
        "agents[0].length: must be a positive finite number, got -4.5"
    );
    assert_eq!(
        error_after(|v| v["agents"][1]["width"] = json!(0.0)),
        "agents[1].width: must be a positive finite number, got 0"
    );
    assert_eq!(
        error_after(|v| v["ego"]["vehicle"]["length"] = json!(-5.176)),
        "ego.vehicle.length: must be a positive finite number, got -5.176"
    );
    starts(
        &error_after(|v| v["ego"]["vehicle"]["wheelbase"] = json!(0.0)),
        "ego.vehicle.wheelbase: ",
    );
    starts(
        &error_after(|v| v["ego"]["vehicle"]["accel_time_constant"] = json!(-0.2)),
        "ego.vehicle.accel_time_constant: must be a non-negative",
    );
    starts(
        &error_after(|v| v["ego"]["vehicle"]["max_steer"] = json!(2.0)),
        "ego.vehicle.max_steer: must be in (0, π/2)",
    );
    starts(
        &error_after(|v| v["agents"][0]["idm"]["comfortable_decel"] = json!(0.0)),
        "agents[0].idm.comfortable_decel: must be a positive",
    );
    starts(
        &error_after(|v| v["agents"][0]["idm"]["min_gap"] = json!(-1.0)),
        "agents[0].idm.min_gap: must be a non-negative",
    );
    starts(
        &error_after(|v| v["agents"][0]["idm"]["target_speed"] = json!(-3.0)),
        "agents[0].idm.target_speed: ",
    );
}

#[test]
fn recording_errors() {
    assert_eq!(
        error_after(|v| v["agents"][1]["recording"]["states"] = json!([])),
        "agents[1].recording.states: needs at least 1 state"
    );
    assert_eq!(
        error_after(|v| v["agents"][1]["id"] = json!(1)),
        "agents[1].id: duplicate agent id 1"
    );
    starts(
        &error_after(|v| v["agents"][0]["recording"]["start_step"] = json!(u32::MAX)),
        "agents[0].recording.start_step: 4294967295 plus 30 states overflows",
    );
    assert_eq!(
        error_after(|v| v["expert"] = json!([])),
        "expert: needs at least 1 state"
    );
    // A state must be exactly [x, y, heading, v].
    starts(
        &error_after(|v| v["agents"][0]["recording"]["states"][3] = json!([1.0, 2.0, 3.0])),
        "agents[0].recording.states[3]: invalid length 3",
    );
}

#[test]
fn route_and_poi_errors() {
    assert_eq!(
        error_after(|v| v["route"] = json!([0, 9])),
        "route[1]: unknown lane 9"
    );
    assert_eq!(
        error_after(|v| v["pois"][0]["lane"] = json!(9)),
        "pois[0].lane: unknown lane 9"
    );
    assert_eq!(
        error_after(|v| v["pois"][0]["s"] = json!(250.0)),
        "pois[0].s: must lie on the lane, in [0, 200.0] m"
    );
    starts(
        &error_after(|v| v["pois"][0]["s"] = json!(-1.0)),
        "pois[0].s: ",
    );
    assert_eq!(
        error_after(|v| v["pois"][0]["name"] = json!("  ")),
        "pois[0].name: is empty"
    );
    starts(
        &error_after(|v| v["pois"][0]["radius"] = json!(3.0)),
        "pois[0].radius: unknown field `radius`",
    );
}

#[test]
fn map_errors() {
    starts(
        &error_after(|v| v["map"]["lanes"][1]["centerline"] = json!([[0.0, 0.0]])),
        "map.lanes[1].centerline: needs at least 2 points, got 1",
    );
    starts(
        &error_after(|v| v["map"]["lanes"][0]["centerline"] = json!([[0.0, 0.0], [0.0, 0.0]])),
        "map.lanes[0].centerline: points 0 and 1 coincide",
    );
    assert_eq!(
        error_after(|v| v["map"]["lanes"][0]["successors"] = json!([5])),
        "map: lanes[0].successors[0]: unknown lane id 5"
    );
    assert_eq!(
        error_after(|v| v["map"]["lanes"][1]["id"] = json!(0)),
        "map: lanes[1].id: duplicate lane id 0"
    );
    // One-sided neighbour links would make lane indices inconsistent.
    assert_eq!(
        error_after(|v| v["map"]["lanes"][1]["right"] = Value::Null),
        "map: lanes[0].left: lane 0 has lane 1 as left neighbour, but lane 1.right is none"
    );
}

#[test]
fn non_finite_numbers_are_reported_where_they_are() {
    // JSON has no NaN: serde_json writes it as null, which is then a type
    // error at its path.
    let mut s = valid();
    s.agents[0].recording.states[2].pose.y = f64::NAN;
    let err = Scenario::from_json_str(&s.to_json_string()).unwrap_err();
    starts(
        &err.to_string(),
        "agents[0].recording.states[2][1]: invalid type: null, expected f64",
    );
    // Numbers too large for f64 are syntax errors at their path.
    let text = valid()
        .to_json_string()
        .replacen("\"duration\":5.0", "\"duration\":1e999", 1);
    let err = Scenario::from_json_str(&text).unwrap_err();
    assert!(matches!(err, ScenarioError::Syntax { .. }), "{err}");
    assert!(err.to_string().contains("number out of range"), "{err}");
    // Built in memory, validation catches them by path.
    let mut s = valid();
    s.agents[0].recording.states[2].v = f64::NAN;
    assert_eq!(
        s.validate().unwrap_err().to_string(),
        "agents[0].recording.states[2]: must be finite"
    );
    let mut s = valid();
    s.ego.initial.pose.heading = f64::INFINITY;
    assert_eq!(
        s.validate().unwrap_err().to_string(),
        "ego.initial.heading: must be finite"
    );
    let mut s = valid();
    s.ego.initial.steer = f64::NAN;
    assert_eq!(
        s.validate().unwrap_err().to_string(),
        "ego.initial.steer: must be finite"
    );
    let mut s = valid();
    s.expert.as_mut().unwrap()[4].pose.x = f64::NAN;
    assert_eq!(
        s.validate().unwrap_err().to_string(),
        "expert[4]: must be finite"
    );
    let mut s = valid();
    s.agents[0].idm.as_mut().unwrap().headway = f64::NAN;
    starts(
        &s.validate().unwrap_err().to_string(),
        "agents[0].idm.headway: must be a non-negative finite number, got NaN",
    );
}

#[test]
fn syntax_errors_name_their_path() {
    starts(
        &error_after(|v| v["version"] = json!("one")),
        "version: invalid type: string",
    );
    starts(
        &error_after(|v| v["agents"][0]["kind"] = json!("tank")),
        "agents[0].kind: unknown variant `tank`",
    );
    starts(
        &error_after(|v| v["agents"][0]["policy"] = json!(3)),
        "agents[0].policy: ",
    );
    starts(
        &error_after(|v| {
            v.as_object_mut().unwrap().remove("ego");
        }),
        ".: missing field `ego`",
    );
    starts(
        &error_after(|v| v["ego"]["initial"]["pose"]["x"] = json!(null)),
        "ego.initial.pose.x: invalid type: null",
    );
    for text in [
        "",
        "{",
        "[]",
        "null",
        "42",
        "{\"version\": 1,}",
        "\u{feff}{}",
    ] {
        let err = Scenario::from_json_str(text).unwrap_err();
        assert!(
            matches!(err, ScenarioError::Syntax { .. }),
            "{text:?}: {err}"
        );
        assert!(!err.to_string().is_empty());
    }
    // A missing comma is reported with its line and column.
    let text = valid().to_json_pretty();
    let broken = text.replacen("\"name\": \"io\",", "\"name\": \"io\"", 1);
    let err = Scenario::from_json_str(&broken).unwrap_err().to_string();
    assert_eq!(err, ".: expected `,` or `}` at line 4 column 3");
    let broken = text.replacen("\"start_step\": 0,", "\"start_step\": 0", 1);
    let err = Scenario::from_json_str(&broken).unwrap_err().to_string();
    starts(&err, "agents[0].recording: expected `,` or `}` at line ");
}

#[test]
fn every_truncation_is_an_error() {
    let text = valid().to_json_string();
    let body = text.trim_end();
    let mut checked = 0;
    for cut in (0..body.len()).step_by(5) {
        if !body.is_char_boundary(cut) {
            continue;
        }
        let err = Scenario::from_json_str(&body[..cut])
            .unwrap_err()
            .to_string();
        assert!(err.contains("EOF") || cut == 0, "cut {cut}: {err}");
        checked += 1;
    }
    assert!(checked > 100);
    // A truncation deep inside a recording names the place.
    let cut = body.find("\"states\":[[").unwrap() + 20;
    let err = Scenario::from_json_str(&body[..cut])
        .unwrap_err()
        .to_string();
    starts(&err, "agents[0].recording.states[");
}

fn temp_file(name: &str, contents: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("point-sim-scenario-io-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, contents).unwrap();
    path
}

#[test]
fn files_load_and_errors_name_the_file() {
    let good = temp_file("good.json", &valid().to_json_pretty());
    assert_eq!(Scenario::load(&good).unwrap(), valid());

    let mut v = valid_json();
    v["pois"][0]["lane"] = json!(4);
    let bad = temp_file("bad-poi.json", &v.to_string());
    let err = Scenario::load(&bad).unwrap_err().to_string();
    assert_eq!(
        err,
        format!("{}: pois[0].lane: unknown lane 4", bad.display())
    );

    let text = valid().to_json_string();
    let truncated = temp_file("truncated.json", &text[..text.len() / 2]);
    let err = Scenario::load(&truncated).unwrap_err();
    assert!(matches!(err, ScenarioError::Syntax { .. }));
    let err = err.to_string();
    assert!(
        err.starts_with(&format!("{}: ", truncated.display())),
        "{err}"
    );
    assert!(err.contains("EOF"), "{err}");

    let missing = good.with_file_name("does-not-exist.json");
    let err = Scenario::load(&missing).unwrap_err();
    assert!(matches!(err, ScenarioError::Io { .. }));
    assert!(
        err.to_string()
            .starts_with(&format!("{}: ", missing.display()))
    );

    let binary = temp_file("binary.json", "");
    std::fs::write(&binary, [0xff, 0xfe, 0x00, 0x7b]).unwrap();
    let err = Scenario::load(&binary).unwrap_err().to_string();
    assert!(err.starts_with(&binary.display().to_string()), "{err}");

    std::fs::remove_dir_all(good.parent().unwrap()).unwrap();
}

/// A scenario that loaded must also simulate without panicking.
fn simulate_a_little(s: Scenario) {
    let pois = s.pois.clone();
    let vehicle = s.ego.vehicle;
    for mode in [TrafficMode::AsRecorded, TrafficMode::Reactive] {
        let mut sim = Simulation::from_scenario(s.clone(), mode).expect("it validated");
        for _ in 0..3 {
            sim.step(Default::default());
            SceneGraph::build(sim.map(), &vehicle, sim.latest(), &pois);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    /// Random byte edits (overwrite, insert, delete) of a valid file never
    /// panic the loader; whatever still loads also simulates.
    #[test]
    fn byte_mutations_never_panic(
        edits in proptest::collection::vec(
            (any::<proptest::sample::Index>(), any::<u8>(), 0u8..3),
            1..6,
        )
    ) {
        let mut bytes = valid().to_json_string().into_bytes();
        for (at, byte, op) in edits {
            let i = at.index(bytes.len());
            match op {
                0 => bytes[i] = byte,
                1 => bytes.insert(i, byte),
                _ => {
                    bytes.remove(i);
                }
            }
            if bytes.is_empty() {
                break;
            }
        }
        let text = String::from_utf8_lossy(&bytes);
        match Scenario::from_json_str(&text) {
            Ok(s) => simulate_a_little(s),
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
    }

    /// Digit edits keep the JSON well-formed, so they reach validation and
    /// the simulator with odd but parseable numbers.
    #[test]
    fn digit_mutations_never_panic(
        edits in proptest::collection::vec(
            (any::<proptest::sample::Index>(), 0u8..14),
            1..6,
        )
    ) {
        let mut bytes = valid().to_json_string().into_bytes();
        let digits: Vec<usize> = bytes
            .iter()
            .enumerate()
            .filter(|(_, b)| b.is_ascii_digit())
            .map(|(i, _)| i)
            .collect();
        for (at, d) in edits {
            let i = digits[at.index(digits.len())];
            bytes[i] = match d {
                10 => b'-',
                11 => b'e',
                12 => b'9',
                13 => b'.',
                d => b'0' + d,
            };
        }
        let text = String::from_utf8(bytes).unwrap();
        match Scenario::from_json_str(&text) {
            Ok(s) => simulate_a_little(s),
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
    }
}

#[test]
fn version_1_files_are_refused_with_the_version_this_build_reads() {
    assert_eq!(FORMAT_VERSION, 2);
    // A version-1 file, even one that also lacks nothing version 2 needs.
    let e = error_after(|v| v["version"] = json!(1));
    assert_eq!(
        e,
        "version: unsupported format version 1, this build reads version 2 \
         (regenerate or convert the file)"
    );
    // The version is checked before the rest: a field version 1 did not
    // know about is not what the error talks about.
    let e = error_after(|v| {
        v["version"] = json!(1);
        v["unknown_field"] = json!(true);
    });
    starts(&e, "version: unsupported format version 1");
}

#[test]
fn version_2_fields_round_trip() {
    let s = valid_v2();
    let text = s.to_json_string();
    let back = Scenario::from_json_str(&text).unwrap();
    assert_eq!(back, s);
    assert_eq!(back.to_json_string(), text);
    let v: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["agents"][0]["kind"], json!("bus"));
    assert_eq!(v["agents"][1]["kind"], json!("motorcycle"));
    assert_eq!(v["map"]["lanes"][0]["merges_into"], json!(1));
    assert_eq!(v["map"]["lanes"][1]["left_opposite"], json!(2));
    assert_eq!(
        v["traffic_lights"][0]["states"],
        json!(["green", "yellow", "red"])
    );
    assert_eq!(v["stop_lines"][0], json!({"lane": 1, "s": 178.0}));
    // Absent optional fields are not written (version-2 files without
    // them look like version-1 files but for the version).
    let plain: Value = valid_json();
    assert!(plain.get("traffic_lights").is_none());
    assert!(plain.get("stop_lines").is_none());
    assert!(plain["map"]["lanes"][0].get("merges_into").is_none());
    assert!(plain["map"]["lanes"][0].get("left_opposite").is_none());
    // The light's state per step, the last one holding.
    let light = &back.traffic_lights[0];
    assert_eq!(light.state_at(1), Some(point_sim::SignalState::Yellow));
    assert_eq!(light.state_at(99), Some(point_sim::SignalState::Red));
    // The ending lane is known to the map.
    let map = back.build_map().unwrap();
    assert_eq!(map.lane_end(LaneId(0)), Some((120.0, LaneId(1))));
    assert_eq!(map.lane_end(LaneId(1)), None);
}

#[test]
fn agent_kinds_of_version_2() {
    use point_sim::AgentKind as K;
    for (k, vehicle, vulnerable) in [
        (K::Vehicle, true, false),
        (K::Truck, true, false),
        (K::Bus, true, false),
        (K::Motorcycle, true, false),
        (K::Cyclist, false, true),
        (K::Pedestrian, false, true),
        (K::StaticObject, false, false),
    ] {
        assert_eq!(k.is_vehicle(), vehicle, "{k:?}");
        assert_eq!(k.is_vulnerable(), vulnerable, "{k:?}");
    }
    starts(
        &v2_error_after(|v| v["agents"][0]["kind"] = json!("tram")),
        "agents[0].kind: unknown variant `tram`",
    );
}

#[test]
fn invalid_version_2_values_name_their_path() {
    assert_eq!(
        v2_error_after(|v| v["map"]["lanes"][1]["left_opposite"] = json!(7)),
        "map: lanes[1].left_opposite: unknown lane id 7"
    );
    assert_eq!(
        v2_error_after(|v| v["map"]["lanes"][1]["left_opposite"] = json!(0)),
        "map: lanes[1].left_opposite: lane 0 cannot be both opposite and a same-direction lane"
    );
    assert_eq!(
        v2_error_after(|v| v["map"]["lanes"][0]["merges_into"] = json!(2)),
        "map: lanes[0].merges_into: lane 2 is not a same-direction neighbour of lane 0"
    );
    assert_eq!(
        v2_error_after(|v| v["map"]["lanes"][0]["successors"] = json!([1])),
        "map: lanes[0].merges_into: lane 0 has successors, so it does not end"
    );
    assert_eq!(
        v2_error_after(|v| v["traffic_lights"][0]["lane"] = json!(9)),
        "traffic_lights[0].lane: unknown lane 9"
    );
    assert_eq!(
        v2_error_after(|v| v["traffic_lights"][0]["s"] = json!(201.0)),
        "traffic_lights[0].s: must lie on the lane, in [0, 200.0] m, got 201"
    );
    assert_eq!(
        v2_error_after(|v| v["traffic_lights"][0]["states"] = json!([])),
        "traffic_lights[0].states: needs at least 1 state"
    );
    starts(
        &v2_error_after(|v| v["traffic_lights"][0]["states"][1] = json!("blue")),
        "traffic_lights[0].states[1]: unknown variant `blue`",
    );
    assert_eq!(
        v2_error_after(|v| {
            let dup = v["traffic_lights"][0].clone();
            v["traffic_lights"].as_array_mut().unwrap().push(dup);
        }),
        "traffic_lights[1].id: duplicate traffic light id 4"
    );
    assert_eq!(
        v2_error_after(|v| v["stop_lines"][0]["s"] = json!(-1.0)),
        "stop_lines[0].s: must lie on the lane, in [0, 200.0] m, got -1"
    );
    assert_eq!(
        v2_error_after(|v| v["stop_lines"][0]["lane"] = json!(5)),
        "stop_lines[0].lane: unknown lane 5"
    );
    // The ending lane is 120 m long: a stop line beyond its end is off it.
    assert_eq!(
        v2_error_after(|v| v["stop_lines"][0] = json!({"lane": 0, "s": 150.0})),
        "stop_lines[0].s: must lie on the lane, in [0, 120.0] m, got 150"
    );
}
