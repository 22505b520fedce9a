//! Validates the committed POINT dataset under `data/point`: counts, intent
//! mix, labels against the label rule, needs (and the dry run) against the
//! scenarios, the scenario files themselves (loading, metadata, clear
//! starts, collision-free logs, experts), that the contexts fit their labels
//! (dense target lanes open a gap, accelerations have room, long labels get
//! long scenarios; checked independently of the dataset code), the splits,
//! and byte-for-byte regeneration.
//!
//! `cargo test -p point-bench --test dataset -- --ignored regenerate` rewrites
//! the committed files from the generator.

use point_bench::dataset::generator::{self, GENERATOR_VERSION, Template};
use point_bench::dataset::pairs::{self, Behaviour, eligible};
use point_bench::dataset::situations;
use point_bench::dataset::splits::{self, Split};
use point_bench::dataset::start::{self, blocking_agent, instantiate, start_lanes};
use point_bench::dataset::{
    DatasetError, Instruction, Intent, Pair, behaviours_for, instructions, load_pairs, load_split,
    regen, scenario_path,
};
use point_sim::{
    AgentPolicy, EgoCommand, OrientedBox, Scenario, Simulation, TrafficMode, VehicleParams,
};
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::PathBuf;
use std::sync::OnceLock;

fn data_dir() -> PathBuf {
    point_bench::dataset::location::repository_data_dir()
}

fn instructions() -> &'static Vec<Instruction> {
    static I: OnceLock<Vec<Instruction>> = OnceLock::new();
    I.get_or_init(|| {
        instructions::load_instructions(&data_dir().join("instructions.jsonl")).unwrap()
    })
}

fn pairs() -> &'static Vec<Pair> {
    static P: OnceLock<Vec<Pair>> = OnceLock::new();
    P.get_or_init(|| load_pairs(&data_dir()).unwrap())
}

fn scenarios() -> &'static BTreeMap<String, Scenario> {
    static S: OnceLock<BTreeMap<String, Scenario>> = OnceLock::new();
    S.get_or_init(|| {
        let dir = data_dir().join("scenarios");
        let mut out = BTreeMap::new();
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "json") {
                let s = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
                out.insert(s.name.clone(), s);
            }
        }
        out
    })
}

#[test]
fn counts_and_intent_mix() {
    let ins = instructions();
    let pairs = pairs();
    let distinct: BTreeSet<&str> = pairs.iter().map(|p| p.instruction_id.as_str()).collect();
    assert!(
        distinct.len() >= 350,
        "{} distinct instructions",
        distinct.len()
    );
    // Every instruction is paired, or listed in splits/unpaired.txt with
    // the condition that kept it out.
    let unpaired_text =
        std::fs::read_to_string(data_dir().join("splits").join(regen::UNPAIRED_FILE)).unwrap();
    let unpaired: BTreeSet<&str> = unpaired_text
        .lines()
        .map(|l| {
            let (id, why) = l.split_once('\t').expect("id TAB reason");
            assert!(why.contains("admitted scenario"), "{l}");
            id
        })
        .collect();
    for i in ins {
        assert!(
            distinct.contains(i.id.as_str()) != unpaired.contains(i.id.as_str()),
            "{} is either paired or listed as unpaired",
            i.id
        );
    }
    assert!(pairs.len() >= 1050, "{} pairs", pairs.len());
    let test = pairs
        .iter()
        .filter(|p| p.split == point_bench::dataset::InstructionSplit::Test)
        .count();
    assert!(test >= 1000, "{test} test pairs");
    let mut per_ins: HashMap<&str, usize> = HashMap::new();
    for p in pairs {
        *per_ins.entry(&p.instruction_id).or_default() += 1;
    }
    assert!(
        per_ins.values().all(|&n| n >= 2),
        "every instruction appears twice"
    );
    // Ids are P0001.. in order, unique.
    for (k, p) in pairs.iter().enumerate() {
        assert_eq!(p.id, format!("P{:04}", k + 1));
    }
    // Every intent is present; about 70 % of pairs need a lateral manoeuvre.
    for intent in Intent::ALL {
        let n = pairs.iter().filter(|p| p.intents.contains(&intent)).count();
        assert!(n >= 50, "{intent}: only {n} pairs");
    }
    let lateral = pairs
        .iter()
        .filter(|p| p.intents.iter().any(|i| i.is_lateral()))
        .count() as f64
        / pairs.len() as f64;
    assert!((0.60..=0.80).contains(&lateral), "lateral share {lateral}");
    // Densities and lane counts are all represented.
    for d in ["low", "medium", "high"] {
        let n = pairs.iter().filter(|p| p.tags.density == d).count();
        assert!(n * 5 >= pairs.len(), "density {d}: {n}");
    }
    for n in 2..=5 {
        assert!(pairs.iter().any(|p| p.lane_count == n), "{n} lanes");
    }
    assert!(pairs.iter().any(|p| p.tags.road == "curved"));
    assert!(pairs.iter().any(|p| p.tags.road == "straight"));
}

#[test]
fn pairs_copy_their_instruction() {
    let by_id: HashMap<&str, &Instruction> =
        instructions().iter().map(|i| (i.id.as_str(), i)).collect();
    for p in pairs() {
        let ins = by_id[p.instruction_id.as_str()];
        assert_eq!(p.instruction, ins.text, "{}", p.id);
        assert_eq!(p.split, ins.split, "{}", p.id);
        assert_eq!(
            p.overtake_agent.is_some(),
            ins.intents.contains(&Intent::Overtake),
            "{}: an overtake names the vehicle to pass",
            p.id
        );
        assert_eq!(p.intents, ins.intents, "{}", p.id);
        assert_eq!(p.params, ins.params, "{}", p.id);
        assert_eq!(p.tags.intent_class, pairs::intent_class(&ins.intents));
    }
}

#[test]
fn labels_follow_the_rule_and_the_context() {
    let scen = scenarios();
    for p in pairs() {
        let s = &scen[&p.scenario];
        let map = s.build_map().unwrap();
        assert_eq!(map.lane_count(map.lanes()[0].id), p.lane_count, "{}", p.id);
        assert!(start_lanes(s).unwrap().contains(&p.ego_lane), "{}", p.id);
        assert_eq!(
            behaviours_for(&p.intents, p.ego_lane, p.lane_count).as_ref(),
            Some(&p.behaviours),
            "{}",
            p.id
        );
        // Independently: replay the lane index through the label.
        let mut lane = p.ego_lane as i64;
        for b in &p.behaviours {
            match b {
                Behaviour::ChangeLeft => lane += 1,
                Behaviour::ChangeRight => lane -= 1,
                _ => {}
            }
            assert!(
                (0..p.lane_count as i64).contains(&lane),
                "{}: {b:?} leaves the road",
                p.id
            );
        }
        match p.intents.last() {
            Some(Intent::PullOver) => {
                assert_eq!(lane, 0, "{}: pull-over ends in lane 0", p.id);
                assert_eq!(p.behaviours.last(), Some(&Behaviour::Decelerate));
                let changes = p
                    .behaviours
                    .iter()
                    .filter(|b| **b == Behaviour::ChangeRight)
                    .count();
                assert!(changes >= p.ego_lane, "{}", p.id);
            }
            Some(Intent::Stop) => assert_eq!(p.behaviours.last(), Some(&Behaviour::Decelerate)),
            _ => {}
        }
        if p.ego_lane == 0 {
            assert_ne!(
                p.behaviours.first(),
                Some(&Behaviour::ChangeRight),
                "{}",
                p.id
            );
        }
        if p.ego_lane + 1 == p.lane_count {
            assert_ne!(
                p.behaviours.first(),
                Some(&Behaviour::ChangeLeft),
                "{}",
                p.id
            );
        }
        // The label fits in the scenario.
        assert!(
            pairs::estimated_duration(&p.behaviours) <= s.duration,
            "{}",
            p.id
        );
    }
}

#[test]
fn needs_hold_for_every_pair() {
    let scen = scenarios();
    let by_id: HashMap<&str, &Instruction> =
        instructions().iter().map(|i| (i.id.as_str(), i)).collect();
    let mut facts: HashMap<(String, usize), situations::StartFacts> = HashMap::new();
    for p in pairs() {
        let key = (p.scenario.clone(), p.ego_lane);
        let f = facts
            .entry(key)
            .or_insert_with(|| situations::evaluate(&scen[&p.scenario], p.ego_lane).unwrap());
        let ins = by_id[p.instruction_id.as_str()];
        assert_eq!(
            eligible(ins, f).as_ref(),
            Some(&p.behaviours),
            "{}: {} in {} lane {}",
            p.id,
            ins.id,
            p.scenario,
            p.ego_lane
        );
        if let Some(poi) = &p.params.poi {
            assert!(
                scen[&p.scenario].pois.iter().any(|x| &x.name == poi),
                "{}",
                p.id
            );
        }
    }
    // The stored situation tags agree with a fresh evaluation.
    for s in scen.values() {
        for lane in start_lanes(s).unwrap() {
            let f = situations::evaluate(s, lane).unwrap();
            let stored = &s.metadata["lane_situations"][lane.to_string()];
            assert_eq!(
                stored,
                &serde_json::json!(f.labels()),
                "{} lane {lane}",
                s.name
            );
        }
    }
}

/// The agents in lane `index` at step `k` of `s`: box centre along `lane`,
/// half length and speed, found independently of the dataset code
/// (`LaneGraph::lane_at` for each box centre).
fn in_lane(
    s: &Scenario,
    map: &point_sim::LaneGraph,
    lane: &point_sim::Lane,
    index: usize,
    k: usize,
) -> Vec<(f64, f64, f64)> {
    s.agents
        .iter()
        .filter_map(|a| {
            let st = a.recording.states.get(k)?;
            let hit = map.lane_at(&st.pose)?;
            (map.lane_index(hit.lane) == index)
                .then(|| (lane.to_frenet(&st.pose).s, a.length / 2.0, st.v))
        })
        .collect()
}

#[test]
fn dense_target_lanes_open_a_gap_within_the_horizon() {
    // Scan the recorded target-lane traffic around the ego's projected
    // position (its expert): at step 0 there is no 15 m front / 10 m rear
    // gap, but one holds for 0.5 s later in the scenario.
    let pac = VehicleParams::PACIFICA;
    let by_id: HashMap<&str, &Instruction> =
        instructions().iter().map(|i| (i.id.as_str(), i)).collect();
    let mut checked = 0;
    for p in pairs() {
        let ins = by_id[p.instruction_id.as_str()];
        let target = match p.behaviours.first() {
            Some(Behaviour::ChangeLeft) => p.ego_lane + 1,
            Some(Behaviour::ChangeRight) => p.ego_lane - 1,
            _ => continue,
        };
        if !ins
            .needs
            .contains(&point_bench::dataset::Need::DenseTargetLane)
        {
            continue;
        }
        let s = instantiate(&scenarios()[&p.scenario], p.ego_lane).unwrap();
        let map = s.build_map().unwrap();
        let lane = map.lane(start::lane_with_index(&map, target).unwrap());
        let expert = s.expert.as_ref().unwrap();
        let half = pac.length / 2.0;
        let gap_at = |k: usize| {
            let c = expert[k].pose.advanced(pac.rear_axle_to_center);
            let se = lane.to_frenet(&c).s;
            let (mut front, mut rear) = (f64::INFINITY, f64::INFINITY);
            for (sa, h, _) in in_lane(&s, &map, lane, target, k) {
                if sa >= se {
                    front = front.min(sa - h - (se + half));
                } else {
                    rear = rear.min((se - half) - (sa + h));
                }
            }
            front >= 15.0 && rear >= 10.0
        };
        assert!(!gap_at(0), "{}: the target lane has a gap at once", p.id);
        let steps = s.steps() as usize;
        let opens = (0..=steps.saturating_sub(5)).find(|&k| (k..k + 5).all(gap_at));
        assert!(
            opens.is_some(),
            "{}: no gap in lane {target} of {} within the horizon",
            p.id,
            p.scenario
        );
        checked += 1;
    }
    assert!(checked >= 18, "{checked} dense-lane pairs");
}

#[test]
fn accelerations_have_room() {
    // Independently of the dataset code: where a label speeds up from the
    // start, the ego starts at least 3 m/s below the limit and no vehicle
    // within 60 m ahead in its lane is slower than the limit less 0.5 m/s;
    // where it speeds up after a change (overtakes), the same holds in the
    // new lane 5 s in, ahead of an ego projected at its start speed.
    let pac = VehicleParams::PACIFICA;
    let mut checked = 0;
    for p in pairs() {
        let (index, t0) = match p.behaviours.as_slice() {
            [Behaviour::Accelerate, ..] => (p.ego_lane, 0.0),
            [Behaviour::ChangeLeft, Behaviour::Accelerate, ..] => {
                (p.ego_lane + 1, situations::ROOM_AFTER_CHANGE)
            }
            _ => continue,
        };
        let s = instantiate(&scenarios()[&p.scenario], p.ego_lane).unwrap();
        let map = s.build_map().unwrap();
        let lane = map.lane(start::lane_with_index(&map, index).unwrap());
        let v0 = s.ego.initial.v;
        assert!(
            v0 <= lane.speed_limit - 3.0 + 1e-9,
            "{}: starts at {v0}",
            p.id
        );
        let k = (t0 / 0.1f64).round() as usize;
        let c0 = s.ego.initial.center(&pac);
        let se = lane.to_frenet(&c0).s + v0 * t0;
        for (sa, h, v) in in_lane(&s, &map, lane, index, k) {
            let gap = sa - h - (se + pac.length / 2.0);
            assert!(
                !((-(2.0 * h + pac.length)..=60.0).contains(&gap) && v < lane.speed_limit - 0.5),
                "{}: a vehicle {gap:.1} m ahead at {v:.1} m/s in lane {index} at {t0} s",
                p.id
            );
        }
        checked += 1;
    }
    assert!(checked >= 200, "{checked} pairs that speed up");
}

#[test]
fn long_labels_get_long_scenarios() {
    // Every label fits its scenario's nominal plan (the dry run decides
    // the rest); pull-overs across two or more lanes are common.
    let scen = scenarios();
    let mut n = 0;
    for p in pairs() {
        let changes = p
            .behaviours
            .iter()
            .filter(|b| matches!(b, Behaviour::ChangeLeft | Behaviour::ChangeRight))
            .count();
        if p.intents.last() == Some(&Intent::PullOver) && changes >= 2 {
            n += 1;
        }
        assert!(pairs::estimated_duration(&p.behaviours) <= scen[&p.scenario].duration);
    }
    assert!(n >= 20, "{n} pull-overs across two or more lanes");
}

#[test]
fn scenarios_load_validate_and_carry_their_metadata() {
    let scen = scenarios();
    assert_eq!(scen.len(), generator::SCENARIO_COUNT);
    let mut bytes = 0u64;
    for (name, s) in scen {
        bytes += std::fs::metadata(scenario_path(&data_dir(), name))
            .unwrap()
            .len();
        let m = &s.metadata;
        assert_eq!(m["generator_version"], GENERATOR_VERSION, "{name}");
        assert!(m["seed"].is_u64(), "{name}");
        let tags = &m["tags"];
        assert!(["low", "medium", "high"].contains(&tags["density"].as_str().unwrap()));
        assert!(["straight", "curved"].contains(&tags["road"].as_str().unwrap()));
        assert!(tags["situations"].is_array());
        let n = s.map.lanes.len();
        assert_eq!(tags["lane_count"], n);
        assert!((2..=5).contains(&n), "{name}: {n} lanes");
        for l in &s.map.lanes {
            assert!((3.0..=3.75).contains(&l.width), "{name}: width {}", l.width);
            let kmh = l.speed_limit * 3.6;
            assert!((29.99..=120.01).contains(&kmh), "{name}: {kmh} km/h");
        }
        assert!(
            [20.0, 30.0, 45.0].contains(&s.duration),
            "{name}: {} s",
            s.duration
        );
        let steps = s.steps() as usize;
        for a in &s.agents {
            assert_eq!(a.recording.start_step, 0);
            assert_eq!(a.recording.states.len(), steps + 1, "{name} agent {}", a.id);
            // Reactive, except a forced cut-in, which is replayed as logged.
            let cut_in = s.metadata["template"] == "cut_in";
            assert!(
                a.policy == AgentPolicy::LogThenIdm
                    || (cut_in && a.policy == AgentPolicy::LogReplay),
                "{name} agent {}: {:?}",
                a.id,
                a.policy
            );
            if a.kind == point_sim::AgentKind::Truck {
                assert!(
                    (12.0..=16.5).contains(&a.length),
                    "{name}: truck {}",
                    a.length
                );
            }
        }
        for lane in start_lanes(s).unwrap() {
            let e = start::expert_for(s, lane).unwrap();
            assert_eq!(e.len(), steps + 1, "{name} expert {lane}");
        }
        // Points of interest are on the rightmost lane, 110–700 m ahead.
        let map = s.build_map().unwrap();
        let ego_centre = s.ego.initial.center(&s.ego.vehicle);
        for poi in &s.pois {
            assert_eq!(map.lane_index(poi.lane), 0);
            let here = map.lane(poi.lane).to_frenet(&ego_centre).s;
            assert!(
                (109.9..=700.1).contains(&(poi.s - here)),
                "{name}: {}",
                poi.s - here
            );
        }
    }
    // Regeneration keeps the 280 committed scenarios within 48 MB.
    assert!(bytes <= 48 * 1024 * 1024, "{bytes} bytes of scenarios");
    // Every pair's scenario exists.
    for p in pairs() {
        assert!(scen.contains_key(&p.scenario), "{}", p.id);
    }
}

#[test]
fn ego_start_regions_are_clear() {
    let pac = VehicleParams::PACIFICA;
    for s in scenarios().values() {
        for lane in start_lanes(s).unwrap() {
            assert_eq!(
                blocking_agent(s, lane).unwrap(),
                None,
                "{} lane {lane}",
                s.name
            );
            // Independently, no agent box is within half a metre of the ego.
            let inst = instantiate(s, lane).unwrap();
            let ego = inst.ego.initial.bounding_box(&pac);
            for a in &s.agents {
                let st = a.recording.states[0];
                let b = OrientedBox::new(st.pose, a.length, a.width);
                assert!(
                    ego.distance(&b) > 0.5,
                    "{} lane {lane} agent {}",
                    s.name,
                    a.id
                );
            }
        }
    }
}

#[test]
fn logged_traffic_and_experts_never_collide() {
    let pac = VehicleParams::PACIFICA;
    for s in scenarios().values() {
        let experts: Vec<_> = start_lanes(s)
            .unwrap()
            .into_iter()
            .map(|l| start::expert_for(s, l).unwrap())
            .collect();
        for k in 0..=s.steps() as usize {
            let mut boxes: Vec<OrientedBox> = s
                .agents
                .iter()
                .map(|a| OrientedBox::new(a.recording.states[k].pose, a.length, a.width))
                .collect();
            let n_agents = boxes.len();
            boxes.extend(experts.iter().map(|e| {
                OrientedBox::new(
                    e[k].pose.advanced(pac.rear_axle_to_center),
                    pac.length,
                    pac.width,
                )
            }));
            for i in 0..boxes.len() {
                // Experts of different lanes never meet; skip those pairs.
                for j in (i + 1)..boxes.len() {
                    if i >= n_agents && j >= n_agents {
                        continue;
                    }
                    assert!(
                        !boxes[i].intersects(&boxes[j]),
                        "{} step {k}: boxes {i} and {j} overlap",
                        s.name
                    );
                }
            }
        }
    }
}

#[test]
fn experts_follow_their_lane_within_the_limit() {
    for s in scenarios().values() {
        let map = s.build_map().unwrap();
        for lane in start_lanes(s).unwrap() {
            let e = start::expert_for(s, lane).unwrap();
            for (k, st) in e.iter().enumerate() {
                let c = st.pose.advanced(s.ego.vehicle.rear_axle_to_center);
                let hit = map
                    .lane_at(&c)
                    .unwrap_or_else(|| panic!("{} {lane} {k}", s.name));
                // An expert in a lane that ends merges into its target.
                let start_id = map
                    .lanes()
                    .iter()
                    .find(|l| map.lane_index(l.id) == lane)
                    .map(|l| l.id);
                let merges = start_id.and_then(|id| map.lane_end(id)).is_some();
                let idx = map.lane_index(hit.lane);
                if merges {
                    assert!(
                        idx == lane || idx == lane + 1,
                        "{} lane {lane} step {k}",
                        s.name
                    );
                } else {
                    assert_eq!(idx, lane, "{} lane {lane} step {k}", s.name);
                    assert!(hit.frenet.d.abs() < 0.2, "{} lane {lane} step {k}", s.name);
                }
                assert!(st.v <= map.lane(hit.lane).speed_limit + 0.05);
                let template = s
                    .metadata
                    .get("template")
                    .and_then(|v| v.as_str())
                    .and_then(generator::Template::from_name)
                    .unwrap_or_else(|| panic!("{}: no template", s.name));
                if k > 0 {
                    let dv = (st.v - e[k - 1].v) / 0.1;
                    assert!(
                        dv >= -template.expert_max_brake() - 0.05,
                        "{} {lane} {k}",
                        s.name
                    );
                }
            }
        }
    }
}

#[test]
fn templates_produce_their_situation() {
    // Each scenario shows the situation its template was built around, at
    // some start lane.
    for (r, s) in generator::recipes().iter().zip(scenarios().values()) {
        assert_eq!(r.name, s.name);
        let facts: Vec<_> = start_lanes(s)
            .unwrap()
            .into_iter()
            .map(|l| situations::evaluate(s, l).unwrap())
            .collect();
        let ok = match r.template {
            Template::Plain => true,
            Template::SlowLeader => facts.iter().any(|f| f.slow_leader),
            Template::TruckLeader => facts.iter().any(|f| f.truck_leader),
            Template::TruckAdjacent => facts.iter().any(|f| f.truck_left || f.truck_right),
            Template::FastFollower => facts.iter().any(|f| f.fast_follower),
            // A dense lane beside a start lane, with a gap the ego can
            // wait for.
            Template::DenseLane => facts.iter().any(|f| {
                (f.dense_left && f.gap_left.is_some_and(|t| t <= situations::GAP_WAIT))
                    || (f.dense_right && f.gap_right.is_some_and(|t| t <= situations::GAP_WAIT))
            }),
            Template::Poi => facts.iter().all(|f| !f.pois.is_empty()) && s.duration >= 30.0,
            Template::PoiLeader => {
                facts.iter().all(|f| !f.pois.is_empty())
                    && facts
                        .iter()
                        .any(|f| (f.slow_leader || f.truck_leader) && f.room_left)
                    && s.duration == generator::EXTRA_LONG_DURATION
            }
            Template::BusLeader => facts.iter().any(|f| f.bus_leader),
            Template::StoppedVehicle => facts.iter().any(|f| f.stopped_vehicle),
            Template::CutIn => facts.iter().any(|f| f.cut_in),
            Template::HardBrakingLeader => facts.iter().any(|f| f.hard_braking_leader),
            Template::LaneDrop => facts.iter().any(|f| f.lane_drop || f.merging_vehicle),
            Template::StopAndGo => facts.iter().any(|f| f.stop_and_go),
            Template::SlowTruckTargetLane => facts
                .iter()
                .any(|f| f.slow_truck_left || f.slow_truck_right),
            Template::BlindSpot => facts.iter().any(|f| f.blind_left || f.blind_right),
            Template::Tailgater => facts.iter().any(|f| f.tailgater),
        };
        assert!(ok, "{}: {:?}", s.name, r.template);
        assert_eq!(s.metadata["template"], r.template.as_str());
        assert_eq!(s.metadata["seed"], r.seed);
    }
}

#[test]
fn instantiate_places_the_ego_in_each_start_lane() {
    let s = scenarios()
        .values()
        .find(|s| start_lanes(s).unwrap().len() >= 3)
        .unwrap();
    let map = s.build_map().unwrap();
    let lanes = start_lanes(s).unwrap();
    for &lane in &lanes {
        let inst = instantiate(s, lane).unwrap();
        let c = inst.ego.initial.center(&inst.ego.vehicle);
        let hit = map.lane_at(&c).unwrap();
        assert_eq!(map.lane_index(hit.lane), lane);
        let e = inst.expert.as_ref().unwrap();
        assert_eq!(inst.ego.initial.pose, e[0].pose);
        assert_eq!(inst.ego.initial.v, e[0].v);
        assert_eq!(inst.metadata["ego_lane"], lane);
        assert!(!inst.metadata.contains_key("alt_experts"));
        inst.validate().unwrap();
    }
    // All start lanes start at the same arc length along the road.
    let s0: Vec<f64> = lanes
        .iter()
        .map(|&l| {
            let inst = instantiate(s, l).unwrap();
            map.lanes()[0].to_frenet(&inst.ego.initial.pose).s
        })
        .collect();
    assert!(s0.iter().all(|x| (x - s0[0]).abs() < 0.5), "{s0:?}");
    // A lane the scenario does not offer is an error that names it.
    let err = instantiate(s, 9).unwrap_err();
    assert!(matches!(err, DatasetError::NotAStartLane { lane: 9, .. }));
    assert!(
        err.to_string().contains("lane 9 is not a start lane"),
        "{err}"
    );
}

#[test]
fn scenarios_replay_in_the_simulator_and_continue_under_idm() {
    for r in generator::recipes().iter().take(7) {
        let s = &scenarios()[&r.name];
        let inst = instantiate(s, start::default_lane(s).unwrap()).unwrap();
        let steps = inst.steps();
        // Replayed as logged (non-reactive: the coasting ego here is not
        // the expert the traffic was recorded against, and reactive agents
        // would hand over early), the agents are where the recording says.
        let mut replay = Simulation::from_scenario(inst.clone(), TrafficMode::NonReactive).unwrap();
        for _ in 0..steps {
            replay.step(EgoCommand::default());
        }
        let h = replay.history();
        for k in [0usize, steps as usize / 2, steps as usize] {
            for (obs, spec) in h.observations[k].agents.iter().zip(&inst.agents) {
                assert_eq!(obs.id, spec.id);
                let rec = spec.recording.states[k];
                assert!(
                    (obs.pose.x - rec.pose.x).abs() < 1e-9,
                    "{} step {k}",
                    s.name
                );
            }
        }
        // As recorded (log, then IDM), IDM drives them on after the log:
        // every agent is still there and moved.
        let mut sim = Simulation::from_scenario(inst.clone(), TrafficMode::AsRecorded).unwrap();
        for _ in 0..steps + 10 {
            sim.step(EgoCommand::default());
        }
        let h = sim.history();
        let end = &h.observations[steps as usize];
        let after = h.observations.last().unwrap();
        assert_eq!(after.agents.len(), inst.agents.len(), "{}", s.name);
        for (a, b) in end.agents.iter().zip(&after.agents) {
            let moved = (b.pose.position() - a.pose.position()).norm();
            assert!(
                moved >= 0.5 * a.v,
                "{} agent {} moved {moved}",
                s.name,
                a.id
            );
        }
    }
}

#[test]
fn splits_are_consistent() {
    let dir = data_dir();
    let dev = load_split(&dir, Split::Dev).unwrap();
    assert_eq!(&dev, pairs());
    let smoke = load_split(&dir, Split::Smoke).unwrap();
    assert!(
        (25..=35).contains(&smoke.len()),
        "{} smoke pairs",
        smoke.len()
    );
    // Every single-intent class the tune split has is in smoke. (A lone
    // `keep_lane` is realized by log replay or IDM wherever the neutral
    // driver realizes it, so the non-trivial filter leaves it only inside
    // compositional pairs.)
    for intent in Intent::ALL {
        let in_tune = pairs().iter().any(|p| {
            p.split == point_bench::dataset::InstructionSplit::Tune && p.intents == [intent]
        });
        assert_eq!(
            smoke.iter().any(|p| p.intents == [intent]),
            in_tune,
            "smoke and single-intent {intent}"
        );
    }
    assert!(smoke.iter().any(|p| p.intents.len() > 1));
    for d in ["low", "medium", "high"] {
        assert!(smoke.iter().any(|p| p.tags.density == d));
    }
    assert_eq!(
        smoke.iter().map(|p| p.id.clone()).collect::<Vec<_>>(),
        splits::smoke_ids(pairs())
    );
    let err = load_split(&dir, Split::Real).unwrap_err();
    assert!(matches!(err, DatasetError::NotYetAvailable { .. }), "{err}");
    assert!(err.to_string().contains("commonroad"), "{err}");
    assert_eq!("smoke".parse::<Split>().unwrap(), Split::Smoke);
    assert!("holdout".parse::<Split>().is_err());
    // test and tune partition dev by the instruction's split; smoke is
    // drawn from tune only (every CI threshold comes from tune pairs).
    use point_bench::dataset::InstructionSplit;
    let test = load_split(&dir, Split::Test).unwrap();
    let tune = load_split(&dir, Split::Tune).unwrap();
    assert_eq!(test.len() + tune.len(), dev.len());
    assert!(test.iter().all(|p| p.split == InstructionSplit::Test));
    assert!(tune.iter().all(|p| p.split == InstructionSplit::Tune));
    assert!(smoke.iter().all(|p| p.split == InstructionSplit::Tune));
    assert_eq!("test".parse::<Split>().unwrap(), Split::Test);
}

#[test]
fn an_unknown_split_id_is_reported_with_its_line() {
    let tmp = std::env::temp_dir().join(format!("point-split-{}", std::process::id()));
    std::fs::create_dir_all(tmp.join("splits")).unwrap();
    std::fs::copy(data_dir().join("pairs.jsonl"), tmp.join("pairs.jsonl")).unwrap();
    std::fs::write(tmp.join("splits/smoke.txt"), "P0001\nP9999\n").unwrap();
    let err = load_split(&tmp, Split::Smoke).unwrap_err().to_string();
    assert!(err.ends_with("smoke.txt:2: unknown pair id P9999"), "{err}");
    std::fs::remove_dir_all(&tmp).unwrap();
}

#[test]
fn regeneration_reproduces_the_committed_files_byte_for_byte() {
    // The whole dataset, closed-loop admission included, regenerates in
    // about two minutes in a test build, so every file is compared, not a
    // sample.
    regen::verify(&data_dir()).unwrap();
}

#[test]
fn committed_pairs_are_admitted_again_with_their_budget() {
    // A sample of the committed pairs, re-driven in closed loop: the
    // neutral driver realizes each under the strict evaluator within the
    // stored budget, and neither log replay nor IDM does.
    use point_bench::dataset::admission::{Scene, Verdict, admit};
    let by_id: HashMap<&str, &Instruction> =
        instructions().iter().map(|i| (i.id.as_str(), i)).collect();
    let all = pairs();
    let mut checked = 0;
    for p in all.iter().step_by(all.len() / 40) {
        let base = &scenarios()[&p.scenario];
        let scene = Scene::new(base, p.ego_lane, p.lane_count).unwrap();
        let v = admit(&scene, by_id[p.instruction_id.as_str()], p.overtake_agent);
        match v {
            Verdict::Admitted { time_budget_s, .. } => {
                assert_eq!(Some(time_budget_s), p.time_budget_s, "{}", p.id)
            }
            Verdict::Rejected(why) => panic!("{}: {why}", p.id),
        }
        checked += 1;
    }
    assert!(checked >= 40, "{checked}");
    // Every pair has a budget, and it is at least the 5 s slack.
    assert!(
        all.iter()
            .all(|p| p.time_budget_s.is_some_and(|b| b >= 5.0))
    );
}

#[test]
fn generation_is_deterministic_per_recipe() {
    let recipes = generator::recipes();
    let r = &recipes[3];
    let a = generator::generate(r).unwrap().to_json_string();
    let b = generator::generate(r).unwrap().to_json_string();
    assert_eq!(a, b);
    let c = generator::generate(&recipes[4]).unwrap().to_json_string();
    assert_ne!(a, c);
}

/// Rewrites the committed dataset (run with `--ignored regenerate`).
#[test]
#[ignore]
fn regenerate() {
    let report = regen::regenerate(&data_dir()).unwrap();
    eprintln!("{report:?}");
}
