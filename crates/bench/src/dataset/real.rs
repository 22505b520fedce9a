//! The `real` split: pairs built at run time from recorded NGSIM traffic,
//! the CommonRoad scenarios of US-101 (freeway) and Lankershim Blvd and
//! Peachtree St (urban arterials) in `shared/data/commonroad`. The traffic
//! is recorded NGSIM data (US DOT FHWA); the CommonRoad conversions are by
//! the CommonRoad authors at TU Munich (each file's header names them; see
//! the folder's SOURCE.md). The A9 scene is left out: its data terms are
//! not stated.
//!
//! **Scenes.** Each recording is imported with its lanelets stitched into
//! lanes ([`point_import::Options::stitch`]). Candidate egos are recorded
//! vehicles present from step 0 for at least [`MIN_RECORDED_S`], moving at
//! least [`MIN_EGO_SPEED`], on an ordinary lane (not in an intersection)
//! within [`MAX_HEADING_ERROR`] of its direction, on a road of at least
//! two lanes, with at least [`MIN_ROAD_AHEAD`] of lane ahead of the front
//! bumper and no other box within [`MIN_CLEARANCE`]. Up to
//! [`EGOS_PER_RECORDING`] per recording are taken, those with the most
//! road ahead first (then by id). The chosen vehicle is removed from the
//! traffic and its log becomes the expert; every other agent replays its
//! log non-reactively and then hands over to IDM
//! ([`point_sim::AgentPolicy::LogThenIdm`]); the run's horizon is
//! [`HORIZON_S`], and it ends earlier where the map ends
//! ([`point_sim::simulation::MAP_END_MARGIN`]). After its log the expert
//! drives on at its last speed along its lane (it stops at the map's end),
//! so progress has a reference for the whole run.
//!
//! **Places.** Scene `k` gets one point of interest, named after the
//! `k mod n`-th place of the instructions (sorted by name), on the
//! rightmost lane beside the ego, [`POI_AHEAD`] ahead of the ego's centre,
//! when that leaves [`POI_STOP_ROOM`] to the lane's end; elsewhere it has
//! none. The place is in the scenario and so recorded with the pair.
//!
//! **Pairing.** The `test` instructions are paired with the scenes by the
//! generated dataset's rules and its strict evaluator
//! ([`super::pairs::build_pairs_with`] under [`REAL_RULE`]: the label rule,
//! the needs, the speed fits, the closed-loop admission by the neutral
//! driver and the non-trivial filter). Pairs are numbered `R0001`, ....
//!
//! **Tags.** `road` is `freeway` or `arterial`; `density` counts vehicles
//! within [`DENSITY_RADIUS`] of the ego at step 0: `low` below
//! [`DENSITY_MEDIUM`], `high` from [`DENSITY_HIGH`], else `medium`.

use super::DatasetError;
use super::admission::{self, Scene};
use super::instructions::{Instruction, InstructionSplit, load_instructions};
use super::pairs::{Context, Pair, PairingRule, build_pairs_with, overtake_agent_for};
use super::situations;
use super::start::{META_EGO_LANE, META_START_LANES};
use point_import::{EgoChoice, Options};
use point_sim::metrics::progress::route_reference;
use point_sim::{AgentPolicy, AgentState, DT, LaneGraph, PointOfInterest, Pose, Scenario};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Environment variable naming the folder of CommonRoad recordings.
pub const REAL_DATA_ENV: &str = "POINT_REAL_DATA";
/// The run's horizon (s).
pub const HORIZON_S: f64 = 20.0;
/// Egos taken per recording.
pub const EGOS_PER_RECORDING: usize = 6;
/// Shortest recording of a candidate ego (s).
pub const MIN_RECORDED_S: f64 = 2.0;
/// Slowest candidate ego at step 0 (m/s).
pub const MIN_EGO_SPEED: f64 = 2.0;
/// Largest heading error of a candidate ego to its lane (rad).
pub const MAX_HEADING_ERROR: f64 = 0.3;
/// Least lane ahead of a candidate ego's front bumper, successors
/// included (m).
pub const MIN_ROAD_AHEAD: f64 = 40.0;
/// Least distance from a candidate ego's box to any other box (m).
pub const MIN_CLEARANCE: f64 = 1.0;
/// Where a scene's point of interest lies ahead of the ego's centre (m):
/// just inside the pairing's `poi` range.
pub const POI_AHEAD: f64 = super::situations::POI_MIN_AHEAD + 5.0;
/// Lane left beyond a point of interest for stopping (m).
pub const POI_STOP_ROOM: f64 = 15.0;
/// Radius of the density count (m).
pub const DENSITY_RADIUS: f64 = 100.0;
/// Vehicles in the radius from which a scene is `medium`.
pub const DENSITY_MEDIUM: usize = 8;
/// Vehicles in the radius from which a scene is `high`.
pub const DENSITY_HIGH: usize = 16;
/// The real split's pairing rule: up to two scenes per instruction (at
/// least one), up to 8 tried.
pub const REAL_RULE: PairingRule = PairingRule {
    per_instruction: 2,
    min_per_instruction: 1,
    max_tries: 8,
};

/// The recording sites: file-name prefix, road type for default speed
/// limits (US-101 is posted 65 mph, the arterials 35 mph where the files
/// state nothing) and the `road` tag.
pub const SITES: [(&str, &str, &str); 3] = [
    ("USA_US101", "highway", "freeway"),
    ("USA_Lanker", "urban", "arterial"),
    ("USA_Peach", "urban", "arterial"),
];

/// Metadata key of a real scene: the recording, the ego, the recorded
/// window and the site.
pub const META_REAL: &str = "real";

/// The folder of recordings: `flag`, else [`REAL_DATA_ENV`], else
/// `shared/data/commonroad` beside the repository holding `data_dir`.
pub fn real_dir(data_dir: &Path, flag: Option<&Path>) -> PathBuf {
    if let Some(f) = flag {
        return f.to_path_buf();
    }
    if let Some(e) = std::env::var_os(REAL_DATA_ENV) {
        return PathBuf::from(e);
    }
    data_dir.join("../../../shared/data/commonroad")
}

/// The `real` split, built.
#[derive(Debug, Clone)]
pub struct RealSplit {
    /// The pairs, `R0001`, ....
    pub pairs: Vec<Pair>,
    /// The scenes by name (`<recording>@<ego id>`), as the runner drives them.
    pub scenarios: BTreeMap<String, Scenario>,
    /// Recordings read.
    pub recordings: usize,
    /// Instructions that got no pair, and why.
    pub unpaired: Vec<super::pairs::Unpaired>,
}

fn bad(path: &Path, message: impl Into<String>) -> DatasetError {
    DatasetError::BadScenario {
        scenario: path.display().to_string(),
        message: message.into(),
    }
}

fn site(name: &str) -> Option<(&'static str, &'static str)> {
    SITES
        .iter()
        .find(|(p, _, _)| name.starts_with(p))
        .map(|&(_, road_type, tag)| (road_type, tag))
}

/// The recordings of `dir` that belong to a site, sorted by name.
pub fn recordings(dir: &Path) -> Result<Vec<PathBuf>, DatasetError> {
    let entries = std::fs::read_dir(dir).map_err(|e| DatasetError::NotYetAvailable {
        split: "real".into(),
        reason: format!(
            "it is built from the recorded NGSIM traffic in CommonRoad XML expected in {} ({e}); \
             that folder is the project's shared data (shared/data/commonroad, see its SOURCE.md); \
             point --real-data or {REAL_DATA_ENV} at it",
            dir.display()
        ),
    })?;
    let mut v: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "xml"))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| site(n).is_some())
        })
        .collect();
    v.sort();
    if v.is_empty() {
        return Err(DatasetError::NotYetAvailable {
            split: "real".into(),
            reason: format!(
                "{} holds no US-101, Lankershim or Peachtree CommonRoad file (shared/data/commonroad, see its SOURCE.md)",
                dir.display()
            ),
        });
    }
    Ok(v)
}

/// Lane ahead of `pose` (a box centre) along its lane and first
/// successors (m).
fn road_ahead(map: &LaneGraph, pose: &Pose) -> Option<f64> {
    let hit = map.lane_at(pose)?;
    let mut ahead = map.lane(hit.lane).length() - hit.frenet.s;
    let mut cur = hit.lane;
    let mut seen = vec![cur];
    while let Some(&n) = map.lane(cur).successors.first() {
        if seen.contains(&n) {
            break;
        }
        ahead += map.lane(n).length();
        seen.push(n);
        cur = n;
    }
    Some(ahead)
}

/// The candidate egos of a stitched recording, best first.
pub fn candidates(s: &Scenario, map: &LaneGraph) -> Vec<u32> {
    let min_states = (MIN_RECORDED_S / DT).round() as usize;
    let boxes: Vec<_> = s
        .agents
        .iter()
        .filter_map(|a| {
            let st = a.recording.at(0)?;
            Some((
                a.id,
                point_sim::OrientedBox::new(st.pose, a.length, a.width),
            ))
        })
        .collect();
    let mut found: Vec<(f64, u32)> = s
        .agents
        .iter()
        .filter(|a| a.kind.is_vehicle() && a.recording.start_step == 0)
        .filter(|a| a.recording.states.len() >= min_states)
        .filter_map(|a| {
            let st = a.recording.states[0];
            if st.v < MIN_EGO_SPEED {
                return None;
            }
            let hit = map.lane_at(&st.pose)?;
            let lane = map.lane(hit.lane);
            if lane.kind != point_sim::lane_graph::LaneKind::Lane
                || hit.frenet.heading_error.abs() > MAX_HEADING_ERROR
                || map.lane_count(hit.lane) < 2
            {
                return None;
            }
            let ahead = road_ahead(map, &st.pose)? - a.length / 2.0;
            if ahead < MIN_ROAD_AHEAD {
                return None;
            }
            let me = point_sim::OrientedBox::new(st.pose, a.length, a.width);
            let crowded = boxes
                .iter()
                .any(|(id, b)| *id != a.id && me.distance(b) < MIN_CLEARANCE);
            (!crowded).then_some((ahead, a.id))
        })
        .collect();
    found.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    found.into_iter().map(|(_, id)| id).collect()
}

/// The expert's log continued to `steps + 1` states: after the log, at
/// its last speed along its lane and first successors, holding its lateral
/// offset; it stops at the end of the lanes.
pub fn extend_expert(map: &LaneGraph, log: &[AgentState], steps: u32) -> Vec<AgentState> {
    let mut out = log.to_vec();
    let Some(&last) = log.last() else {
        return out;
    };
    let want = steps as usize + 1;
    if out.len() >= want {
        out.truncate(want);
        return out;
    }
    let Some(line) = route_reference(map, &[], &[last.pose]) else {
        out.resize(want, AgentState { v: 0.0, ..last });
        return out;
    };
    let p = line.project(last.pose.position());
    let end = line.length();
    for k in 1..=(want - out.len()) {
        let s = p.s + last.v.max(0.0) * k as f64 * DT;
        let (s, v) = if s >= end { (end, 0.0) } else { (s, last.v) };
        let xy = line.frenet_to_world(s, p.d);
        out.push(AgentState {
            pose: Pose::new(xy.x, xy.y, line.heading_at(s)),
            v,
        });
    }
    out
}

/// Places point of interest `name` on the rightmost lane beside the ego,
/// [`POI_AHEAD`] ahead, when there is room to stop there.
fn place_poi(s: &Scenario, map: &LaneGraph, name: &str) -> Option<PointOfInterest> {
    let centre = s.ego.initial.center(&s.ego.vehicle);
    let hit = map.lane_at(&centre)?;
    let right = map.lane_across(hit.lane, 0)?;
    let lane = map.lane(right);
    let at = lane.to_frenet(&centre).s + POI_AHEAD;
    (at + POI_STOP_ROOM <= lane.length()).then(|| PointOfInterest {
        name: name.to_string(),
        lane: right,
        s: at,
    })
}

fn density(s: &Scenario) -> &'static str {
    let e = s.ego.initial.center(&s.ego.vehicle);
    let n = s
        .agents
        .iter()
        .filter(|a| a.kind.is_vehicle())
        .filter_map(|a| a.recording.at(0))
        .filter(|st| (st.pose.position() - e.position()).norm() <= DENSITY_RADIUS)
        .count();
    if n >= DENSITY_HIGH {
        "high"
    } else if n >= DENSITY_MEDIUM {
        "medium"
    } else {
        "low"
    }
}

/// The scenes of one recording, with their pairing contexts.
fn scenes_of(
    path: &Path,
    places: &[String],
    first_index: usize,
) -> Result<Vec<(Scenario, Context)>, DatasetError> {
    let file = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
    let (road_type, road_tag) = site(file).ok_or_else(|| bad(path, "not a known site"))?;
    let base_opts = Options {
        stitch: true,
        road_type: Some(road_type.to_string()),
        agent_policy: AgentPolicy::LogThenIdm,
        duration: Some(HORIZON_S),
        ..Options::default()
    };
    let base = point_import::import(path, Some(point_import::Format::CommonRoad), &base_opts)
        .map_err(|e| bad(path, e.to_string()))?;
    let map = base.build_map()?;
    let mut out = Vec::new();
    for (k, id) in candidates(&base, &map)
        .into_iter()
        .take(EGOS_PER_RECORDING)
        .enumerate()
    {
        let opts = Options {
            ego: EgoChoice::Agent(id),
            ..base_opts.clone()
        };
        let mut s = point_import::import(path, Some(point_import::Format::CommonRoad), &opts)
            .map_err(|e| bad(path, e.to_string()))?;
        let log = s.expert.clone().unwrap_or_default();
        let recorded = log.len();
        s.expert = Some(extend_expert(&map, &log, s.steps()));
        let centre = s.ego.initial.center(&s.ego.vehicle);
        let Some(hit) = map.lane_at(&centre) else {
            continue;
        };
        let lane = map.lane_index(hit.lane);
        s.name = format!("{}@{id}", base.name);
        let place = &places[(first_index + k) % places.len().max(1)];
        if let Some(poi) = (!places.is_empty())
            .then(|| place_poi(&s, &map, place))
            .flatten()
        {
            s.pois.push(poi);
        }
        s.metadata
            .insert(META_START_LANES.into(), serde_json::json!([lane]));
        s.metadata
            .insert(META_EGO_LANE.into(), serde_json::json!(lane));
        s.metadata.insert(
            META_REAL.into(),
            serde_json::json!({
                "recording": base.name,
                "ego": id,
                "site": road_tag,
                "recorded_steps": recorded.saturating_sub(1),
            }),
        );
        s.validate()?;
        let facts = situations::evaluate(&s, lane)?;
        let ctx = Context {
            facts,
            density: density(&s).to_string(),
            road: road_tag.to_string(),
        };
        out.push((s, ctx));
    }
    Ok(out)
}

/// Builds the `real` split from the recordings in `dir` and the `test`
/// instructions of `data_dir`. Deterministic, whatever the thread count.
pub fn build(dir: &Path, data_dir: &Path) -> Result<RealSplit, DatasetError> {
    let files = recordings(dir)?;
    let instructions: Vec<Instruction> =
        load_instructions(&data_dir.join(super::INSTRUCTIONS_FILE))?
            .into_iter()
            .filter(|i| i.split == InstructionSplit::Test)
            .collect();
    let mut places: Vec<String> = instructions
        .iter()
        .filter_map(|i| i.params.poi.clone())
        .collect();
    places.sort();
    places.dedup();
    let per: Vec<Vec<(Scenario, Context)>> = files
        .par_iter()
        .enumerate()
        .map(|(i, f)| scenes_of(f, &places, i * EGOS_PER_RECORDING))
        .collect::<Result<_, _>>()?;
    let (scenarios, contexts): (Vec<Scenario>, Vec<Context>) = per.into_iter().flatten().unzip();
    let scenes: Vec<Scene> = scenarios
        .par_iter()
        .zip(&contexts)
        .map(|(s, c)| Scene::new(s, c.facts.lane, c.facts.lane_count))
        .collect::<Result<_, _>>()?;
    let admit = |ins: &Instruction, c: usize| {
        admission::admit(&scenes[c], ins, overtake_agent_for(ins, &contexts[c].facts))
    };
    let pairing = build_pairs_with(REAL_RULE, &instructions, &contexts, &admit)?;
    let pairs = pairing
        .pairs
        .into_iter()
        .map(|mut p| {
            p.id = p.id.replacen('P', "R", 1);
            p
        })
        .collect();
    Ok(RealSplit {
        pairs,
        scenarios: scenarios.into_iter().map(|s| (s.name.clone(), s)).collect(),
        recordings: files.len(),
        unpaired: pairing.unpaired,
    })
}
