//! The seeded procedural scenario generator.
//!
//! Each scenario comes from a [`Recipe`]: its index, its seed and a
//! [`Template`], the situation it is built around. From the seed the
//! generator draws the road (2–5 lanes of 3.0–3.75 m, straight or curved
//! along clothoid-entered arcs, a 30–120 km/h limit), the traffic density,
//! the start lanes and the special vehicles of the template (a slow leader,
//! a truck ahead, a truck beside the ego, a fast follower, a dense platoon in
//! a neighbour lane, points of interest on the rightmost lane ahead), fills
//! the lanes with ordinary traffic and pre-simulates all of it with
//! [`super::traffic`] for the scenario's duration. The recordings are stored
//! at 0.1 s with `LogThenIdm` policies, so agents drive on under IDM after
//! the log.
//!
//! **Made to be realizable.** The situations are built so that the labels
//! paired with them can be carried out (the closed-loop
//! [`super::admission`] checks each pair):
//! - the ego mostly ([`ROOM_SPEED_P`]) starts at least
//!   [`situations::ROOM_HEADROOM`] + 0.5 m/s below the limit, so it can
//!   speed up;
//! - an *open* lane ([`OPEN_BEHIND`], [`OPEN_AHEAD`]) has no ordinary traffic
//!   for a stretch ahead of the start: the lane left of every slow leader or
//!   truck ahead (room to overtake), the plain template's lane and some
//!   others (room to accelerate). Ordinary drivers near an open lane, and
//!   behind the ego in a slow leader's lane, keep their lanes, so the open
//!   stretch stays open and the queue does not pull out in front of the
//!   overtaking ego;
//! - a dense platoon has one gap, placed so that the ego, faster than the
//!   platoon, comes level with it after [`GAP_OPENS`]: it has to wait for a
//!   gap, but one comes;
//! - points of interest lie at distances that scale with the limit: four
//!   places from 6–9 s of driving at the limit out to about 30 s (POI
//!   template), or four far ones from 16–18 s on (POI-with-leader template,
//!   where a leader is overtaken first);
//! - overtakes take 20 s or more, so most slow-leader and truck scenarios
//!   last 30 s ([`LONG_OVERTAKE_P`]), and some 45 s
//!   ([`EXTRA_LONG_DURATION`]: two overtakes; overtake, then pull over).
//!
//! **The v3 families** (generator version 3; 12 of every 28 scenarios,
//! [`Template::V3_FAMILIES`]) add what real traffic has and a naive
//! follower gets wrong. Speeds are relative to the ego's start speed v_e
//! and the limit; gaps are bumper to bumper, ahead of the ego's front or
//! behind its rear; times are from the start. Scripted vehicles
//! ([`super::traffic::Script`]) follow a speed profile that only ever caps
//! their IDM acceleration.
//! - `cut_in` (2 per 28, 20 s): a car in a neighbour lane (not a start
//!   lane), 0.5–2.5 m/s faster than the ego, starts a forced lane change
//!   into the start lane at 1.0–2.5 s, taking 2.5–3.2 s; half-way through
//!   it its rear is 2–5 m ahead of the ego's front. Once in, it brakes at
//!   5–7 m/s² to 0.2–0.4 v_e and holds that speed. It is replayed as
//!   logged (`LogReplay`): it does not abandon the change for the ego.
//! - `hard_braking_leader` (2, 20 s): a leader at the ego's speed, 2 m +
//!   0.7–1.1 s × v_e ahead, brakes at 5–7 m/s² from 1.5–4.0 s down to
//!   0–0.35 v_e, holds 1.5–3.5 s, then drives on.
//! - `lane_drop` (2, 30 s): the rightmost lane ends 9–14 s at the limit
//!   ahead (150–400 m) and merges into lane 1 (`merges_into`); its traffic,
//!   the lane-0 expert included, merges when MOBIL's safety criterion holds
//!   within 250 m of the end. Lane 0 is a `lane_drop` start lane, lane 1 a
//!   `merging_vehicle` one: a car in lane 0, 5–25 m ahead of the ego's
//!   front at 0.95–1.05 v_e, merges in front of it.
//! - `stop_and_go` (1, 30 s): a wave leader repeats from 1–3 s: brake at
//!   2.5–3.5 m/s² to 0–2.5 m/s, hold 1.0–2.5 s, accelerate at 1.0–1.5 m/s²
//!   back to v_e, cruise 1.5–3.5 s; a short-headway car (0.9 s) between it
//!   and the ego (12–22 m + 0.8 s × v_e ahead) passes the waves on.
//! - `slow_truck_target_lane` (1, 20 s): a truck of 12–16.5 m in a
//!   neighbour lane (not a start lane), its rear 8–35 m ahead of the ego's
//!   front, at 0.45–0.65 of the limit and at least 2 m/s below v_e.
//! - `blind_spot` (1, 20 s): a car in a neighbour lane (not a start lane),
//!   its front between 3 m behind the ego's rear bumper and 0.5 m behind
//!   its centre, at v_e and driving like the experts, so it stays there.
//! - `tailgater` (1, 20 s): a car 1 m + 0.25–0.45 s × v_e behind the ego
//!   at v_e, with a 0.3–0.5 s headway, 1 m standstill gap and a desired
//!   speed of 1.1 × the limit.
//! - `bus_leader` (1, 30 s mostly): a bus of 11.5–13.5 m ahead, 35–70 m,
//!   at 0.45–0.7 of the limit and at least 2.5 m/s below v_e; the lane to
//!   its left is open.
//! - `stopped_vehicle` (1, 30 s mostly): a stopped car ahead, far enough
//!   for an IDM driver to stop from v_e (s*/1.6 to s*/1.6 + 30 m, s* the
//!   IDM desired gap at v_e); the lane to its left is open.
//!
//! Experts in the braking families (stop-and-go, lane drop) may brake up to
//! [`EXPERT_MAX_BRAKE_HARD`], and behind a forced cut-in or a hard-braking
//! leader up to the physical limit ([`EXPERT_MAX_BRAKE_CUT_IN`]): a careful
//! driver can drive them without collision, a naive one may not.
//!
//! **Experts.** In every start lane an IDM ego (a *ghost* of the traffic
//! model) drives the lane in the same simulation, and the traffic reacts to
//! it as it would to the ego of a real log; its rear-axle trajectory is the
//! lane's expert (see [`super::start`] for where each is stored). Ghosts are
//! not agents, so a start lane other than the pair's is free where its ghost
//! drives.
//!
//! **Checks.** An attempt is rejected, and the next attempt (a new random
//! stream from the same seed) tried, when any two boxes of the log (agents
//! and experts) overlap at any step, an expert brakes harder than
//! [`EXPERT_MAX_BRAKE`], a start region is not clear, or a lane's situation
//! is not found by [`super::situations::evaluate`]: a slow leader, truck or
//! fast follower where one was placed, a dense lane beside a start lane with
//! a gap within [`situations::GAP_WAIT`], room to accelerate in an open lane
//! (after a change, left of a leader).
//!
//! **Stored values** are rounded to 3 decimals; driver parameters and
//! initial states are rounded before simulating. Metadata holds the
//! generator name and version, seed, attempt, template, `tags` (density,
//! road shape, lane count, situations present), the road parameters, the
//! start lanes and their situations, and the other lanes' experts.

use super::DatasetError;
use super::lane_traffic::{FRONT_TTC, GAP_FRONT, GAP_REAR};
use super::road::{CurvatureProfile, round3};
use super::situations::{self, StartFacts};
use super::start::{
    META_ALT_EXPERTS, META_EGO_LANE, META_START_LANES, blocking_agent, start_lanes,
};
use super::traffic::{Driver, Road, Sample, Script, TrafficLog, TrafficSim, Vehicle};
use point_sim::lane_graph::road_from_reference;
use point_sim::polyline::Polyline;
use point_sim::scenario::FORMAT_VERSION;
use point_sim::{
    AgentKind, AgentPolicy, AgentSpec, AgentState, EgoSpec, EgoState, OrientedBox, PointOfInterest,
    Pose, Recording, Scenario, VehicleParams,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};
use std::collections::BTreeMap;

/// Version of the generator; bump it whenever its output changes.
pub const GENERATOR_VERSION: u32 = 3;
/// Generator name stored in the metadata.
pub const GENERATOR_NAME: &str = "point-bench dataset::generator";
/// Seed of the whole dataset; recipe seeds derive from it.
pub const DATASET_SEED: u64 = 0x504f_494e_5421;
/// Number of scenarios in the dataset.
pub const SCENARIO_COUNT: usize = 280;
/// Attempts per recipe before giving up.
pub const MAX_ATTEMPTS: u32 = 80;
/// Rear-axle arc length of the ego's start along the reference line (m).
pub const START_S: f64 = 140.0;
/// Ordinary traffic is placed up to this far ahead of the start (m).
pub const TRAFFIC_AHEAD: f64 = 260.0;
/// Hardest braking an expert may need (m/s², positive).
pub const EXPERT_MAX_BRAKE: f64 = 5.0;
/// Hardest braking an expert may need in the families built around braking
/// (cut-in, hard-braking leader, stop-and-go, lane drop), below the
/// physical limit [`point_sim::idm::IdmParams::MAX_BRAKE`] (m/s², positive).
pub const EXPERT_MAX_BRAKE_HARD: f64 = 7.0;
/// Hardest braking an expert may need behind a forced cut-in or a
/// hard-braking leader: the physical limit of the simulator's IDM (m/s²,
/// positive). A car that cuts in 2–5 m ahead and then brakes leaves no room
/// for a gentler answer.
pub const EXPERT_MAX_BRAKE_CUT_IN: f64 = point_sim::idm::IdmParams::MAX_BRAKE;
/// Short scenario duration (s).
pub const SHORT_DURATION: f64 = 20.0;
/// Long scenario duration, for pairs that need it (s).
pub const LONG_DURATION: f64 = 30.0;
/// Longest scenario duration, for three-behaviour requests (s).
pub const EXTRA_LONG_DURATION: f64 = 45.0;
/// Share of slow-leader and truck scenarios that are long: an overtake
/// takes 20 s or more.
pub const LONG_OVERTAKE_P: f64 = 0.85;
/// When the gap of a dense platoon comes level with the ego (s, range).
pub const GAP_OPENS: (f64, f64) = (2.0, 3.5);
/// Share of scenarios whose ego starts at least
/// [`situations::ROOM_HEADROOM`] + 0.5 m/s below the limit.
pub const ROOM_SPEED_P: f64 = 0.8;
/// Farthest point of interest ahead (m).
pub const POI_FAR_MAX: f64 = 700.0;
/// Ordinary traffic keeps out of an open lane from this far behind the
/// ego's rear axle (m) ...
pub const OPEN_BEHIND: f64 = 35.0;
/// ... to this far ahead, plus [`OPEN_AHEAD_PER_MPS`] per m/s of the limit
/// (m).
pub const OPEN_AHEAD: f64 = 110.0;
/// See [`OPEN_AHEAD`] (s).
pub const OPEN_AHEAD_PER_MPS: f64 = 2.5;

/// The situation a scenario is built around.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Template {
    /// Ordinary traffic, with one open start lane (room to accelerate).
    Plain,
    /// A slow vehicle ahead in a start lane with a lane to its left.
    SlowLeader,
    /// A slow truck ahead in a start lane with a lane to its left.
    TruckLeader,
    /// A truck beside the start position in a neighbour lane.
    TruckAdjacent,
    /// A faster car close behind in a start lane with a lane to its right.
    FastFollower,
    /// A dense platoon in a lane next to start lanes.
    DenseLane,
    /// Points of interest on the rightmost lane ahead; 30 s long, some
    /// 45 s.
    Poi,
    /// Points of interest ahead and a slow vehicle or truck to overtake in
    /// one of the two rightmost lanes (overtake, then pull over); 45 s long.
    PoiLeader,
    /// A slow bus ahead in a start lane with a lane to its left.
    BusLeader,
    /// A stopped (broken-down) vehicle ahead in a start lane with a lane to
    /// its left.
    StoppedVehicle,
    /// A faster car in a neighbour lane cuts in ahead of a start lane's ego
    /// at a short gap early in the run, then brakes.
    CutIn,
    /// The leader ahead in a start lane, at a short headway, brakes hard
    /// early in the run.
    HardBrakingLeader,
    /// The rightmost lane ends ahead (a lane drop): its traffic, one car
    /// just ahead of the ego in the lane to its left included, merges.
    LaneDrop,
    /// A stop-and-go wave ahead in a start lane.
    StopAndGo,
    /// A slow truck just ahead in a neighbour lane of a start lane.
    SlowTruckTargetLane,
    /// A car in a neighbour lane alongside-behind the ego: in its blind
    /// spot.
    BlindSpot,
    /// An aggressive driver close behind the ego.
    Tailgater,
}

impl Template {
    /// The name stored in the metadata.
    pub fn as_str(self) -> &'static str {
        match self {
            Template::Plain => "plain",
            Template::SlowLeader => "slow_leader",
            Template::TruckLeader => "truck_leader",
            Template::TruckAdjacent => "truck_adjacent",
            Template::FastFollower => "fast_follower",
            Template::DenseLane => "dense_lane",
            Template::Poi => "poi",
            Template::PoiLeader => "poi_leader",
            Template::BusLeader => "bus_leader",
            Template::StoppedVehicle => "stopped_vehicle",
            Template::CutIn => "cut_in",
            Template::HardBrakingLeader => "hard_braking_leader",
            Template::LaneDrop => "lane_drop",
            Template::StopAndGo => "stop_and_go",
            Template::SlowTruckTargetLane => "slow_truck_target_lane",
            Template::BlindSpot => "blind_spot",
            Template::Tailgater => "tailgater",
        }
    }

    /// Every template: v2's, then v3's families.
    pub const ALL: [Template; 17] = [
        Template::Plain,
        Template::SlowLeader,
        Template::TruckLeader,
        Template::TruckAdjacent,
        Template::FastFollower,
        Template::DenseLane,
        Template::Poi,
        Template::PoiLeader,
        Template::BusLeader,
        Template::StoppedVehicle,
        Template::CutIn,
        Template::HardBrakingLeader,
        Template::LaneDrop,
        Template::StopAndGo,
        Template::SlowTruckTargetLane,
        Template::BlindSpot,
        Template::Tailgater,
    ];

    /// The template stored under `name` in the metadata.
    pub fn from_name(name: &str) -> Option<Template> {
        Template::ALL.into_iter().find(|t| t.as_str() == name)
    }

    /// Whether the template is one of v3's harder-traffic families.
    pub fn is_v3_family(self) -> bool {
        Template::V3_FAMILIES.contains(&self)
    }

    /// v3's harder-traffic families.
    pub const V3_FAMILIES: [Template; 9] = [
        Template::BusLeader,
        Template::StoppedVehicle,
        Template::CutIn,
        Template::HardBrakingLeader,
        Template::LaneDrop,
        Template::StopAndGo,
        Template::SlowTruckTargetLane,
        Template::BlindSpot,
        Template::Tailgater,
    ];

    /// Hardest braking the template's experts may need (m/s², positive):
    /// [`EXPERT_MAX_BRAKE`], or [`EXPERT_MAX_BRAKE_HARD`] for the families
    /// built around braking ([`EXPERT_MAX_BRAKE_CUT_IN`] for a cut-in).
    pub fn expert_max_brake(self) -> f64 {
        match self {
            Template::CutIn | Template::HardBrakingLeader => EXPERT_MAX_BRAKE_CUT_IN,
            Template::StopAndGo | Template::LaneDrop => EXPERT_MAX_BRAKE_HARD,
            _ => EXPERT_MAX_BRAKE,
        }
    }

    /// Whether the template places points of interest.
    pub fn has_pois(self) -> bool {
        matches!(self, Template::Poi | Template::PoiLeader)
    }
}

/// Traffic density.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Density {
    /// About 7 vehicles per km and lane.
    Low,
    /// About 14 vehicles per km and lane.
    Medium,
    /// About 25 vehicles per km and lane.
    High,
}

impl Density {
    /// All densities.
    pub const ALL: [Density; 3] = [Density::Low, Density::Medium, Density::High];

    /// The tag name.
    pub fn as_str(self) -> &'static str {
        match self {
            Density::Low => "low",
            Density::Medium => "medium",
            Density::High => "high",
        }
    }

    /// Mean vehicles per km and lane.
    pub fn per_km(self) -> f64 {
        match self {
            Density::Low => 7.0,
            Density::Medium => 14.0,
            Density::High => 25.0,
        }
    }
}

/// What a scenario is generated from.
#[derive(Debug, Clone, PartialEq)]
pub struct Recipe {
    /// Position in the dataset (0-based).
    pub index: usize,
    /// Scenario name, `S0001`, ....
    pub name: String,
    /// Seed (below 2⁵³, so JSON readers keep it exact).
    pub seed: u64,
    /// The situation it is built around.
    pub template: Template,
    /// Traffic density.
    pub density: Density,
}

pub use super::seed::splitmix64;

/// The template pattern, repeated: per 28 scenarios the 16 of v2 (2 POI, 2
/// POI with a leader, 3 slow leader, 2 truck leader, 2 fast follower, 2
/// dense lane, 2 truck beside, 1 plain) and 12 of the v3 families (2
/// cut-in, 2 hard-braking leader, 2 lane drop, and one each of stop-and-go,
/// slow truck in the target lane, blind spot, tailgater, bus leader and
/// stopped vehicle).
const PATTERN: [Template; 28] = [
    Template::Poi,
    Template::SlowLeader,
    Template::TruckLeader,
    Template::FastFollower,
    Template::Plain,
    Template::PoiLeader,
    Template::DenseLane,
    Template::SlowLeader,
    Template::TruckAdjacent,
    Template::TruckLeader,
    Template::Poi,
    Template::FastFollower,
    Template::SlowLeader,
    Template::DenseLane,
    Template::TruckAdjacent,
    Template::PoiLeader,
    Template::CutIn,
    Template::HardBrakingLeader,
    Template::LaneDrop,
    Template::StopAndGo,
    Template::BusLeader,
    Template::BlindSpot,
    Template::CutIn,
    Template::HardBrakingLeader,
    Template::LaneDrop,
    Template::SlowTruckTargetLane,
    Template::StoppedVehicle,
    Template::Tailgater,
];

/// The dataset's recipes: [`SCENARIO_COUNT`] of them, templates from a
/// fixed pattern, densities rotating so every template meets every density.
pub fn recipes() -> Vec<Recipe> {
    (0..SCENARIO_COUNT)
        .map(|index| Recipe {
            index,
            name: format!("S{:04}", index + 1),
            seed: splitmix64(DATASET_SEED ^ index as u64) & ((1u64 << 53) - 1),
            template: PATTERN[index % PATTERN.len()],
            density: Density::ALL[(index + index / PATTERN.len()) % 3],
        })
        .collect()
}

/// Generates the recipe's scenario, trying attempts until one passes the
/// checks.
pub fn generate(recipe: &Recipe) -> Result<Scenario, DatasetError> {
    let mut last = String::new();
    for attempt in 0..MAX_ATTEMPTS {
        match generate_attempt(recipe, attempt) {
            Ok(s) => return Ok(s),
            Err(why) => last = format!("attempt {attempt}: {why}"),
        }
    }
    Err(DatasetError::Generation {
        scenario: recipe.name.clone(),
        seed: recipe.seed,
        message: format!("no attempt passed the checks; last {last}"),
    })
}

/// The role of a lane in a scenario's layout.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Role {
    Free,
    SlowLeader,
    TruckLeader,
    FastFollower,
    /// Holds the dense platoon; not a start lane.
    Dense,
    /// Holds the truck beside the start; not a start lane.
    TruckBeside,
    /// A start lane with no ordinary traffic for a stretch ahead: room to
    /// accelerate (left of a slow leader: room to overtake).
    Open,
    /// A slow bus ahead.
    BusLeader,
    /// A stopped vehicle ahead.
    Stopped,
    /// A start lane a car from a neighbour lane ([`Role::CutInSource`])
    /// cuts into.
    CutInTarget,
    /// Holds the car that cuts in; not a start lane.
    CutInSource,
    /// A leader at a short headway that brakes hard.
    HardBraking,
    /// A stop-and-go wave ahead.
    StopAndGo,
    /// Holds a slow truck just ahead of the start; not a start lane.
    SlowTruckBeside,
    /// Holds a car alongside-behind the start; not a start lane.
    BlindSpotCar,
    /// A tailgater behind.
    Tailgater,
    /// The rightmost lane, which ends ahead (lane drop).
    Ending,
    /// The lane the ending lane merges into, with a car merging in ahead.
    MergeTarget,
}

impl Role {
    /// Whether an ego may start in a lane with this role.
    fn is_start(self) -> bool {
        !matches!(
            self,
            Role::Dense
                | Role::TruckBeside
                | Role::CutInSource
                | Role::SlowTruckBeside
                | Role::BlindSpotCar
        )
    }

    /// A slow or stopped vehicle ahead that the lane to the left lets one
    /// overtake.
    fn is_overtake(self) -> bool {
        matches!(
            self,
            Role::SlowLeader | Role::TruckLeader | Role::BusLeader | Role::Stopped
        )
    }
}

struct Layout {
    lanes: usize,
    width: f64,
    limit_kmh: u32,
    limit: f64,
    duration: f64,
    ego_speed: f64,
    curvature: CurvatureProfile,
    length: f64,
    roles: Vec<Role>,
    /// A second slow car ahead of the truck leader.
    truck_convoy: bool,
    /// Range of the bumper gap to a slow leader or truck ahead (m).
    leader_gap: (f64, f64),
    /// Points of interest: name and distance ahead of the ego's centre
    /// along the rightmost lane (m).
    pois: Vec<(&'static str, f64)>,
    default_lane: usize,
    /// Where the rightmost lane ends, ahead of the ego's rear axle along it
    /// (physical m), in the lane-drop family.
    lane_end: Option<f64>,
}

/// A vehicle being placed, before ids are assigned.
struct Placed {
    vehicle: Vehicle,
    /// Speed and desired speed were chosen deliberately; not adjusted.
    fixed_speed: bool,
}

fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    round3(rng.random_range(lo..hi))
}

fn weighted(rng: &mut ChaCha8Rng, options: &[(usize, f64)]) -> usize {
    let total: f64 = options.iter().map(|o| o.1).sum();
    let mut x = rng.random_range(0.0..total);
    for &(v, w) in options {
        if x < w {
            return v;
        }
        x -= w;
    }
    options[options.len() - 1].0
}

fn pick(rng: &mut ChaCha8Rng, choices: &[usize]) -> Option<usize> {
    if choices.is_empty() {
        None
    } else {
        Some(choices[rng.random_range(0..choices.len())])
    }
}

fn curved_profile(rng: &mut ChaCha8Rng, length: f64, limit: f64) -> CurvatureProfile {
    // Lateral acceleration at the limit stays under 1.5 m/s².
    let r_min = (limit * limit / 1.5).max(150.0);
    let mut knots = vec![(0.0, 0.0)];
    let mut s = uniform(rng, 40.0, 160.0);
    knots.push((s, 0.0));
    let mut sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
    while s < length {
        let radius = uniform(rng, r_min, 3.5 * r_min);
        let kappa = sign / radius;
        let ramp = uniform(rng, 40.0, 120.0);
        // At most 0.7 rad of heading change per curve.
        let arc = uniform(rng, 50.0, 250.0).min((0.7 * radius - ramp).max(20.0));
        knots.push((s + ramp, kappa));
        knots.push((s + ramp + arc, kappa));
        s += 2.0 * ramp + arc;
        knots.push((s, 0.0));
        s += uniform(rng, 0.0, 150.0);
        knots.push((s, 0.0));
        sign = -sign;
    }
    CurvatureProfile::new(knots)
}

fn layout(recipe: &Recipe, rng: &mut ChaCha8Rng) -> Layout {
    let t = recipe.template;
    let lanes = match t {
        Template::TruckAdjacent => weighted(rng, &[(4, 0.65), (5, 0.35)]),
        _ => weighted(rng, &[(2, 0.25), (3, 0.35), (4, 0.25), (5, 0.15)]),
    };
    let width = round3(3.0 + 0.05 * rng.random_range(0..=15) as f64);
    let (lo, hi) = match lanes {
        2 => (3, 8),
        3 => (5, 11),
        _ => (7, 12),
    };
    let limit_kmh = 10 * rng.random_range(lo..=hi) as u32;
    let limit = round3(limit_kmh as f64 / 3.6);
    let long = match t {
        Template::Poi | Template::PoiLeader => true,
        Template::SlowLeader
        | Template::TruckLeader
        | Template::BusLeader
        | Template::StoppedVehicle => rng.random_bool(LONG_OVERTAKE_P),
        Template::Plain => lanes >= 4 && rng.random_bool(0.6),
        Template::StopAndGo | Template::LaneDrop => true,
        _ => false,
    };
    // Some POI and truck scenarios are longer still, for three-behaviour
    // requests (overtake, then pull over at a named place; two overtakes).
    let extra = long
        && match t {
            Template::Poi => rng.random_bool(0.5),
            Template::PoiLeader => true,
            Template::TruckLeader => rng.random_bool(0.4),
            _ => false,
        };
    let duration = if extra {
        EXTRA_LONG_DURATION
    } else if long {
        LONG_DURATION
    } else {
        SHORT_DURATION
    };
    // Mostly room to speed up: at least ROOM_HEADROOM (+0.5 m/s) below the
    // limit.
    let mut ego_speed = limit * rng.random_range(0.6..0.9);
    if rng.random_bool(ROOM_SPEED_P) {
        ego_speed = ego_speed.min(limit - situations::ROOM_HEADROOM - 0.5);
    }
    let ego_speed = round3(ego_speed);
    let length = (START_S + TRAFFIC_AHEAD + 1.2 * limit * duration + 80.0).ceil();
    let curvature = if rng.random_bool(0.5) {
        curved_profile(rng, length, limit)
    } else {
        CurvatureProfile::straight()
    };
    let mut roles = vec![Role::Free; lanes];
    let mut truck_convoy = false;
    let mut pois = Vec::new();
    let free = |roles: &[Role], ok: &dyn Fn(usize) -> bool| -> Vec<usize> {
        (0..roles.len())
            .filter(|&l| roles[l] == Role::Free && ok(l))
            .collect()
    };
    let mut primary: Option<usize> = None;
    let mut lane_end = None;
    // A start lane and a neighbour of it, for the families with a vehicle
    // in the neighbour lane.
    let beside = |rng: &mut ChaCha8Rng| -> (usize, usize) {
        let l = rng.random_range(0..lanes);
        let n = if l == 0 || (l + 1 < lanes && rng.random_bool(0.5)) {
            l + 1
        } else {
            l - 1
        };
        (l, n)
    };
    match t {
        Template::BusLeader | Template::StoppedVehicle => {
            primary = pick(rng, &free(&roles, &|l| l + 1 < lanes));
            if let Some(l) = primary {
                roles[l] = if t == Template::BusLeader {
                    Role::BusLeader
                } else {
                    Role::Stopped
                };
                roles[l + 1] = Role::Open;
            }
        }
        Template::CutIn => {
            let (l, n) = beside(rng);
            roles[l] = Role::CutInTarget;
            roles[n] = Role::CutInSource;
            primary = Some(l);
        }
        Template::SlowTruckTargetLane | Template::BlindSpot => {
            let (l, n) = beside(rng);
            roles[n] = if t == Template::BlindSpot {
                Role::BlindSpotCar
            } else {
                Role::SlowTruckBeside
            };
            primary = Some(l);
        }
        Template::HardBrakingLeader | Template::StopAndGo | Template::Tailgater => {
            primary = pick(rng, &free(&roles, &|_| true));
            if let Some(l) = primary {
                roles[l] = match t {
                    Template::HardBrakingLeader => Role::HardBraking,
                    Template::StopAndGo => Role::StopAndGo,
                    _ => Role::Tailgater,
                };
            }
        }
        Template::LaneDrop => {
            roles[0] = Role::Ending;
            roles[1] = Role::MergeTarget;
            primary = Some(rng.random_range(0..2));
            lane_end = Some(round3(
                (limit * rng.random_range(9.0..14.0)).clamp(150.0, 400.0),
            ));
        }
        Template::Plain => {
            primary = pick(rng, &free(&roles, &|_| true));
            if let Some(l) = primary {
                roles[l] = Role::Open;
            }
        }
        Template::SlowLeader => {
            primary = pick(rng, &free(&roles, &|l| l + 1 < lanes));
            if let Some(l) = primary {
                roles[l] = Role::SlowLeader;
                roles[l + 1] = Role::Open;
            }
        }
        Template::TruckLeader => {
            primary = pick(rng, &free(&roles, &|l| l + 1 < lanes));
            if let Some(l) = primary {
                roles[l] = Role::TruckLeader;
                roles[l + 1] = Role::Open;
                truck_convoy = duration > SHORT_DURATION && rng.random_bool(0.5);
            }
        }
        Template::FastFollower => {
            primary = pick(rng, &free(&roles, &|l| l >= 1));
            if let Some(l) = primary {
                roles[l] = Role::FastFollower;
            }
        }
        Template::TruckAdjacent => {
            // The truck is in lane t; the ego starts beside it. Moving left
            // away from a truck on the right is the common case.
            let t_lane = if lanes == 4 {
                weighted(rng, &[(1, 0.7), (2, 0.3)])
            } else {
                weighted(rng, &[(1, 0.3), (2, 0.5), (3, 0.2)])
            };
            roles[t_lane] = Role::TruckBeside;
            primary = Some(if t_lane + 2 < lanes {
                t_lane + 1
            } else {
                t_lane - 1
            });
        }
        Template::DenseLane => {
            let d = rng.random_range(0..lanes);
            roles[d] = Role::Dense;
            primary = Some(if d + 1 < lanes && (d == 0 || rng.random_bool(0.5)) {
                d + 1
            } else {
                d - 1
            });
        }
        Template::Poi | Template::PoiLeader => {
            let names = super::instructions::POI_NAMES;
            // Scenarios of this template so far: the names (and the
            // leader's kind) rotate over them.
            let k = (0..recipe.index)
                .filter(|&i| PATTERN[i % PATTERN.len()] == t)
                .count();
            if t == Template::PoiLeader {
                // Four places, all far (the leader is overtaken first),
                // spread so that several requests find one at the right
                // distance. Names: half of them, alternating halves.
                let mut at = limit * rng.random_range(16.0..18.0);
                for j in 0..4 {
                    pois.push((
                        names[(4 * k + j) % names.len()],
                        round3(at.clamp(110.0, POI_FAR_MAX)),
                    ));
                    at += limit * rng.random_range(2.0..3.5);
                }
            } else {
                pois = four_places(rng, limit, k);
            }
            if t == Template::PoiLeader {
                primary = pick(rng, &free(&roles, &|l| l <= 1 && l + 1 < lanes));
                if let Some(l) = primary {
                    // Every name meets both kinds.
                    roles[l] = if (k / 2) % 2 == 0 {
                        Role::TruckLeader
                    } else {
                        Role::SlowLeader
                    };
                    roles[l + 1] = Role::Open;
                }
            }
        }
    }
    // Secondary situations in other lanes, sometimes: for POI scenarios
    // mostly a leader near the right (overtake, then pull over) and
    // sometimes a truck beside the start.
    let secondary: Vec<usize> = if t.has_pois() {
        let mut v = Vec::new();
        if t == Template::Poi && rng.random_bool(0.85) {
            v.push(weighted(rng, &[(0, 0.5), (1, 0.5)]));
        }
        if rng.random_bool(0.7) {
            v.push(3);
        }
        v
    } else if !t.is_v3_family() && rng.random_bool(0.5) {
        vec![weighted(
            rng,
            &[(0, 0.35), (1, 0.3), (2, 0.1), (3, 0.05), (4, 0.2)],
        )]
    } else {
        Vec::new()
    };
    for kind in secondary {
        let near_right = |l: usize| !t.has_pois() || l <= 1;
        match kind {
            0 | 1 => {
                let ok = |l: usize| l + 1 < lanes && near_right(l) && roles[l + 1] == Role::Free;
                if let Some(l) = pick(rng, &free(&roles, &ok)) {
                    roles[l] = if kind == 0 {
                        Role::SlowLeader
                    } else {
                        Role::TruckLeader
                    };
                }
            }
            2 => {
                if let Some(l) = pick(rng, &free(&roles, &|l| l >= 1)) {
                    roles[l] = Role::FastFollower;
                }
            }
            4 => {
                if let Some(l) = pick(rng, &free(&roles, &|_| true)) {
                    roles[l] = Role::Open;
                }
            }
            _ => {
                // A truck beside the start, with start lanes beside it and
                // a lane to the right of the one to its right.
                let ok = |l: usize| {
                    l >= 2
                        && !matches!(roles[l - 1], Role::Dense | Role::TruckBeside)
                        && (l + 1 >= lanes
                            || !matches!(roles[l + 1], Role::Dense | Role::TruckBeside))
                };
                if let Some(l) = pick(rng, &free(&roles, &ok)) {
                    roles[l] = Role::TruckBeside;
                }
            }
        }
    }
    // The lane left of a slow leader or truck is open: room to overtake.
    for l in 0..lanes.saturating_sub(1) {
        if roles[l].is_overtake() && roles[l + 1] == Role::Free {
            roles[l + 1] = Role::Open;
        }
    }
    let starts: Vec<usize> = (0..lanes).filter(|&l| roles[l].is_start()).collect();
    let default_lane = match primary {
        Some(l) if starts.contains(&l) => l,
        _ if t.has_pois() => *starts.last().expect("a start lane exists"),
        _ => starts[rng.random_range(0..starts.len())],
    };
    Layout {
        lanes,
        width,
        limit_kmh,
        limit,
        duration,
        ego_speed,
        curvature,
        length,
        roles,
        truck_convoy,
        // Closer when the overtake is followed by a pull-over.
        leader_gap: if t == Template::PoiLeader {
            (30.0, 45.0)
        } else {
            (40.0, 70.0)
        },
        pois,
        default_lane,
        lane_end,
    }
}

/// Whether an ordinary driver placed at reference `s` in `lane` keeps its
/// lane: near an open lane (so that the open stretch stays open) and behind
/// the ego in a slow leader's lane (a queue that does not pull out in front
/// of the overtaking ego).
fn keeps_lane(lay: &Layout, b: &Build, lane: usize, s: f64) -> bool {
    let open_end = b.at(lane, OPEN_AHEAD + OPEN_AHEAD_PER_MPS * lay.limit + 60.0);
    let near = s > b.at(lane, -90.0) && s < open_end;
    let beside_open = (lane > 0 && lay.roles[lane - 1] == Role::Open)
        || (lane + 1 < lay.lanes && lay.roles[lane + 1] == Role::Open);
    let queue = lay.roles[lane].is_overtake() && s < START_S;
    (beside_open && near) || queue
}

/// Four places to pull over at, near to far, for pull-overs across none to
/// three lanes and for slowing down first; distances scale with the limit.
/// The names are half of them, the halves alternating with `k`.
fn four_places(rng: &mut ChaCha8Rng, limit: f64, k: usize) -> Vec<(&'static str, f64)> {
    let names = super::instructions::POI_NAMES;
    let mut at = (limit * rng.random_range(6.0..9.0)).clamp(110.0, 230.0);
    let mut out = Vec::new();
    for j in 0..4 {
        out.push((
            names[(4 * k + j) % names.len()],
            round3(at.min(POI_FAR_MAX)),
        ));
        at += limit * rng.random_range(4.0..7.0);
    }
    out
}

/// The ego's box relative to its rear axle: (rear overhang, front reach).
fn ego_extent() -> (f64, f64) {
    let p = VehicleParams::PACIFICA;
    (
        p.length / 2.0 - p.rear_axle_to_center,
        p.length / 2.0 + p.rear_axle_to_center,
    )
}

fn truck_driver(v0: f64) -> Driver {
    Driver {
        headway: 1.8,
        min_gap: 3.0,
        max_accel: 0.7,
        comfortable_decel: 1.5,
        may_change_lanes: false,
        lane_change_time: 6.0,
        ..Driver::car(v0)
    }
}

fn round_driver(d: Driver) -> Driver {
    Driver {
        desired_speed: round3(d.desired_speed),
        headway: round3(d.headway),
        min_gap: round3(d.min_gap),
        max_accel: round3(d.max_accel),
        comfortable_decel: round3(d.comfortable_decel),
        politeness: round3(d.politeness),
        change_threshold: round3(d.change_threshold),
        safe_decel: round3(d.safe_decel),
        keep_right_bias: round3(d.keep_right_bias),
        may_change_lanes: d.may_change_lanes,
        lane_change_time: round3(d.lane_change_time),
    }
}

/// The expert's driver: IDM towards the limit.
fn expert_driver(limit: f64) -> Driver {
    Driver {
        desired_speed: limit,
        headway: 1.5,
        min_gap: 2.0,
        max_accel: 1.5,
        comfortable_decel: 2.0,
        may_change_lanes: false,
        ..Driver::car(limit)
    }
}

struct Build {
    road: Road,
    reference: Polyline,
    placed: Vec<Placed>,
    /// Per lane, reference-s intervals ordinary traffic must not overlap.
    blocked: Vec<Vec<(f64, f64)>>,
}

impl Build {
    /// Reference arc length per physical metre on `lane` at the start.
    fn per_metre(&self, lane: usize) -> f64 {
        1.0 / (1.0 - self.road.curvature.kappa_at(START_S) * self.road.lane_offset(lane))
    }

    /// Reference s of a point `dx` physical metres from the ego's rear axle
    /// along `lane`.
    fn at(&self, lane: usize, dx: f64) -> f64 {
        START_S + dx * self.per_metre(lane)
    }

    #[allow(clippy::too_many_arguments)]
    fn add(
        &mut self,
        kind: AgentKind,
        length: f64,
        width: f64,
        driver: Driver,
        lane: usize,
        centre_dx: f64,
        v: f64,
        ghost: bool,
    ) {
        self.add_scripted(kind, length, width, driver, lane, centre_dx, v, ghost, None);
    }

    #[allow(clippy::too_many_arguments)]
    fn add_scripted(
        &mut self,
        kind: AgentKind,
        length: f64,
        width: f64,
        driver: Driver,
        lane: usize,
        centre_dx: f64,
        v: f64,
        ghost: bool,
        script: Option<Script>,
    ) {
        let s = round3(self.at(lane, centre_dx));
        let half = 0.5 * length * self.per_metre(lane);
        self.blocked[lane].push((s - half, s + half));
        self.placed.push(Placed {
            vehicle: Vehicle {
                id: 0,
                kind,
                length: round3(length),
                width: round3(width),
                driver: round_driver(driver),
                lane,
                s,
                v: round3(v),
                initial_cooldown: 0.0,
                ghost,
                script,
            },
            fixed_speed: true,
        });
    }
}

fn generate_attempt(recipe: &Recipe, attempt: u32) -> Result<Scenario, String> {
    let mut rng = ChaCha8Rng::seed_from_u64(
        recipe
            .seed
            .wrapping_add(u64::from(attempt).wrapping_mul(0x9e37_79b9_7f4a_7c15)),
    );
    let lay = layout(recipe, &mut rng);
    let road = Road {
        lane_count: lay.lanes,
        lane_width: lay.width,
        curvature: lay.curvature.clone(),
        lane_ends: Vec::new(),
    };
    let reference = lay.curvature.reference(lay.length);
    let mut b = Build {
        road,
        reference,
        placed: Vec::new(),
        blocked: vec![Vec::new(); lay.lanes],
    };
    if let Some(ahead) = lay.lane_end {
        // The rightmost lane ends: no ordinary traffic from shortly before
        // its end on.
        let end = round3(b.at(0, ahead));
        b.road.lane_ends = vec![Some(end)];
        b.blocked[0].push((end - 40.0, f64::INFINITY));
    }
    let (rear, front) = ego_extent();
    let v_e = lay.ego_speed;
    let limit = lay.limit;
    let pac = VehicleParams::PACIFICA;
    let starts: Vec<usize> = (0..lay.lanes)
        .filter(|&l| lay.roles[l].is_start())
        .collect();
    // Ghost egos and their clear regions (with 2 m of margin).
    for &l in &starts {
        b.add(
            AgentKind::Vehicle,
            pac.length,
            pac.width,
            expert_driver(limit),
            l,
            pac.rear_axle_to_center,
            v_e,
            true,
        );
        let (lo, hi) = (b.at(l, -rear - 10.0), b.at(l, front + 17.0));
        let iv = (lo, hi);
        b.blocked[l].push(iv);
    }
    // Special vehicles.
    for l in 0..lay.lanes {
        match lay.roles[l] {
            Role::Free => {}
            Role::SlowLeader => {
                let len = uniform(&mut rng, 4.3, 6.5);
                let gap = uniform(&mut rng, lay.leader_gap.0, lay.leader_gap.1 + 5.0);
                let v = round3(
                    (limit * rng.random_range(0.35..0.6))
                        .min(v_e - 3.0)
                        .max(2.5),
                );
                let mut d = Driver::car(v);
                d.may_change_lanes = false;
                let dx = front + gap + len / 2.0;
                b.add(
                    AgentKind::Vehicle,
                    len,
                    uniform(&mut rng, 1.9, 2.2),
                    d,
                    l,
                    dx,
                    v,
                    false,
                );
                let iv = (b.at(l, 0.0), b.at(l, dx + len / 2.0 + 12.0 + 1.5 * v));
                b.blocked[l].push(iv);
            }
            Role::TruckLeader => {
                let len = uniform(&mut rng, 12.0, 16.5);
                let gap = uniform(&mut rng, lay.leader_gap.0 - 5.0, lay.leader_gap.1);
                let upper = (v_e - 2.5).clamp(3.0, 24.0);
                let v = round3((limit * rng.random_range(0.45..0.7)).clamp(3.0, upper));
                let dx = front + gap + len / 2.0;
                b.add(AgentKind::Truck, len, 2.5, truck_driver(v), l, dx, v, false);
                let mut end = dx + len / 2.0;
                if lay.truck_convoy {
                    let len2 = uniform(&mut rng, 4.3, 6.0);
                    let gap2 = uniform(&mut rng, 50.0, 80.0);
                    let v2 = round3(v * rng.random_range(0.92..1.0));
                    let mut d = Driver::car(v2);
                    d.may_change_lanes = false;
                    let dx2 = end + gap2 + len2 / 2.0;
                    b.add(AgentKind::Vehicle, len2, 2.0, d, l, dx2, v2, false);
                    end = dx2 + len2 / 2.0;
                }
                let iv = (b.at(l, 0.0), b.at(l, end + 12.0 + 1.5 * v));
                b.blocked[l].push(iv);
            }
            Role::FastFollower => {
                let len = uniform(&mut rng, 4.3, 5.0);
                let gap = uniform(&mut rng, 10.0, 16.0);
                let v = round3(v_e + rng.random_range(2.5..4.0));
                let d = Driver {
                    headway: 0.6,
                    max_accel: 2.0,
                    comfortable_decel: 3.0,
                    may_change_lanes: false,
                    ..Driver::car(limit * 1.12)
                };
                let dx = -rear - gap - len / 2.0;
                b.add(AgentKind::Vehicle, len, 1.9, d, l, dx, v, false);
                let iv = (b.at(l, dx - len / 2.0 - 10.0 - 1.5 * v), b.at(l, 0.0));
                b.blocked[l].push(iv);
            }
            Role::TruckBeside => {
                let len = uniform(&mut rng, 12.0, 16.5);
                let v = round3(v_e.min(25.0));
                let v0 = round3((v_e * rng.random_range(0.97..1.03)).min(25.0));
                let dx = pac.rear_axle_to_center + uniform(&mut rng, -6.0, 6.0);
                b.add(
                    AgentKind::Truck,
                    len,
                    2.5,
                    truck_driver(v0),
                    l,
                    dx,
                    v,
                    false,
                );
                let iv = (
                    b.at(l, dx - len / 2.0 - 10.0 - 1.5 * v),
                    b.at(l, dx + len / 2.0 + 10.0),
                );
                b.blocked[l].push(iv);
            }
            Role::Dense => {
                // A slow platoon at short headways with one gap, placed so
                // that the ego, faster than the platoon, comes level with
                // it after GAP_OPENS seconds: the ego has to wait, but not
                // for long.
                let v_p = round3((v_e * rng.random_range(0.55..0.8)).min(16.0));
                let headway = 0.5;
                let min_gap = 2.0;
                let ratio: f64 = 1.0 / 1.3;
                let eq = (min_gap + v_p * headway) / (1.0 - ratio.powi(4)).sqrt();
                let rel = (v_e + 1.0 - v_p).max(2.0);
                let centre = pac.rear_axle_to_center;
                let half = pac.length / 2.0;
                let opens = uniform(&mut rng, GAP_OPENS.0, GAP_OPENS.1);
                // Front bumper of the car behind the gap, rear bumper of the
                // one ahead of it; the gap stays acceptable for 2–3 s.
                let x_r = centre - half - GAP_REAR + rel * opens;
                let span = 2.0 * half
                    + GAP_REAR
                    + GAP_FRONT.max(FRONT_TTC * rel)
                    + rel * rng.random_range(2.0..3.0)
                    + 3.0;
                let x_f = x_r + span;
                let car = |rng: &mut ChaCha8Rng, v0: f64| {
                    let len = uniform(rng, 4.2, 5.0);
                    let d = Driver {
                        headway,
                        min_gap,
                        max_accel: 1.2,
                        may_change_lanes: false,
                        ..Driver::car(v0)
                    };
                    (len, d)
                };
                // Ahead of the gap, back to front; the frontmost leads.
                let mut ahead: Vec<(f64, f64)> = Vec::new();
                let mut rear_end = x_f;
                while rear_end < (x_f + 40.0).max(90.0) {
                    let len = uniform(&mut rng, 4.2, 5.0);
                    ahead.push((rear_end + len / 2.0, len));
                    rear_end += len + eq + uniform(&mut rng, -1.0, 2.0);
                }
                let head = ahead.len() - 1;
                let mut front_most = x_f;
                for (i, &(dx, len)) in ahead.iter().enumerate() {
                    let (_, d) = car(&mut rng, if i == head { v_p } else { v_p * 1.3 });
                    b.add(AgentKind::Vehicle, len, 1.9, d, l, dx, v_p, false);
                    front_most = front_most.max(dx + len / 2.0);
                }
                // Behind the gap, front to back; the frontmost keeps the gap.
                let mut front_end = x_r;
                let mut first = true;
                while front_end > -60.0 {
                    let (len, d) = car(&mut rng, if first { v_p } else { v_p * 1.3 });
                    b.add(
                        AgentKind::Vehicle,
                        len,
                        1.9,
                        d,
                        l,
                        front_end - len / 2.0,
                        v_p,
                        false,
                    );
                    first = false;
                    front_end -= len + eq + uniform(&mut rng, -1.0, 2.0);
                }
                let iv = (b.at(l, -80.0), b.at(l, (front_most + 20.0).max(110.0)));
                b.blocked[l].push(iv);
            }
            Role::Open => {
                let iv = (
                    b.at(l, -rear - OPEN_BEHIND),
                    b.at(l, front + OPEN_AHEAD + OPEN_AHEAD_PER_MPS * limit),
                );
                b.blocked[l].push(iv);
            }
            Role::BusLeader => {
                let len = uniform(&mut rng, 11.5, 13.5);
                let gap = uniform(&mut rng, lay.leader_gap.0 - 5.0, lay.leader_gap.1);
                let upper = (v_e - 2.5).clamp(3.0, 22.0);
                let v = round3((limit * rng.random_range(0.45..0.7)).clamp(3.0, upper));
                let dx = front + gap + len / 2.0;
                b.add(AgentKind::Bus, len, 2.55, truck_driver(v), l, dx, v, false);
                let iv = (b.at(l, 0.0), b.at(l, dx + len / 2.0 + 12.0 + 1.5 * v));
                b.blocked[l].push(iv);
            }
            Role::Stopped => {
                // Far enough that an IDM driver at the start speed stops
                // without braking harder than the experts may.
                let len = uniform(&mut rng, 4.3, 5.2);
                let s_star = 2.0 + 1.5 * v_e + v_e * v_e / 3.46;
                let gap = uniform(&mut rng, s_star / 1.6, s_star / 1.6 + 30.0).max(50.0);
                let mut d = Driver::car(0.0);
                d.may_change_lanes = false;
                let dx = front + gap + len / 2.0;
                b.add_scripted(
                    AgentKind::Vehicle,
                    len,
                    uniform(&mut rng, 1.8, 2.0),
                    d,
                    l,
                    dx,
                    0.0,
                    false,
                    Some(Script::Stopped),
                );
                let iv = (b.at(l, 0.0), b.at(l, dx + len / 2.0 + 30.0));
                b.blocked[l].push(iv);
            }
            Role::CutInTarget => {
                // The car in the neighbour lane, faster than the ego, starts
                // its change at `at`; half-way through it (its centre
                // crossing into the ego lane) its rear is `gap_x` ahead of
                // the ego's front. Then it brakes.
                let n = if l + 1 < lay.lanes && lay.roles[l + 1] == Role::CutInSource {
                    l + 1
                } else {
                    l - 1
                };
                let len = uniform(&mut rng, 4.3, 4.9);
                let v_c = round3(v_e + rng.random_range(0.5..2.5));
                let lct = uniform(&mut rng, 2.5, 3.2);
                let at = uniform(&mut rng, 1.0, 2.5);
                let gap_x = rng.random_range(2.0..5.0);
                let g0 = gap_x - (v_c - v_e) * (at + lct / 2.0);
                let dx = front + g0 + len / 2.0;
                let d = Driver {
                    headway: 0.8,
                    min_gap: 1.5,
                    max_accel: 2.0,
                    comfortable_decel: 3.0,
                    may_change_lanes: false,
                    lane_change_time: lct,
                    ..Driver::car(v_c)
                };
                let script = Script::CutIn {
                    at,
                    lane: l,
                    decel: uniform(&mut rng, 5.0, 7.0),
                    to: round3(v_e * rng.random_range(0.2..0.4)),
                };
                b.add_scripted(
                    AgentKind::Vehicle,
                    len,
                    1.9,
                    d,
                    n,
                    dx,
                    v_c,
                    false,
                    Some(script),
                );
                let iv = (
                    b.at(n, dx - len / 2.0 - 25.0),
                    b.at(n, dx + len / 2.0 + 60.0),
                );
                b.blocked[n].push(iv);
                let iv = (b.at(l, 0.0), b.at(l, front + 90.0 + 2.0 * v_c));
                b.blocked[l].push(iv);
            }
            Role::CutInSource => {}
            Role::HardBraking => {
                let len = uniform(&mut rng, 4.3, 5.0);
                let gap = 2.0 + v_e * rng.random_range(0.7..1.1);
                let mut d = Driver::car(v_e);
                d.may_change_lanes = false;
                let script = Script::Brake {
                    at: uniform(&mut rng, 1.5, 4.0),
                    decel: uniform(&mut rng, 5.0, 7.0),
                    to: round3(v_e * rng.random_range(0.0..0.35)),
                    hold: uniform(&mut rng, 1.5, 3.5),
                };
                let dx = front + gap + len / 2.0;
                b.add_scripted(
                    AgentKind::Vehicle,
                    len,
                    uniform(&mut rng, 1.8, 2.0),
                    d,
                    l,
                    dx,
                    v_e,
                    false,
                    Some(script),
                );
                let iv = (b.at(l, 0.0), b.at(l, dx + len / 2.0 + 40.0 + 2.0 * v_e));
                b.blocked[l].push(iv);
            }
            Role::StopAndGo => {
                // A wave leader that stops and goes, and a short-headway car
                // between it and the ego that passes the wave on.
                let len1 = uniform(&mut rng, 4.3, 5.0);
                let gap1 = uniform(&mut rng, 12.0, 22.0) + 0.8 * v_e;
                let dx1 = front + gap1 + len1 / 2.0;
                let mid = Driver {
                    headway: 0.9,
                    min_gap: 2.0,
                    max_accel: 1.5,
                    comfortable_decel: 2.5,
                    may_change_lanes: false,
                    ..Driver::car(v_e * 1.05)
                };
                b.add(AgentKind::Vehicle, len1, 1.9, mid, l, dx1, v_e, false);
                let len2 = uniform(&mut rng, 4.3, 5.0);
                let gap2 = 2.0 + v_e * rng.random_range(0.9..1.2);
                let dx2 = dx1 + len1 / 2.0 + gap2 + len2 / 2.0;
                let mut d = Driver::car(v_e);
                d.may_change_lanes = false;
                let script = Script::StopAndGo {
                    at: uniform(&mut rng, 1.0, 3.0),
                    decel: uniform(&mut rng, 2.5, 3.5),
                    low: uniform(&mut rng, 0.0, 2.5),
                    hold: uniform(&mut rng, 1.0, 2.5),
                    accel: uniform(&mut rng, 1.0, 1.5),
                    cruise: uniform(&mut rng, 1.5, 3.5),
                };
                b.add_scripted(
                    AgentKind::Vehicle,
                    len2,
                    1.9,
                    d,
                    l,
                    dx2,
                    v_e,
                    false,
                    Some(script),
                );
                let iv = (b.at(l, 0.0), b.at(l, dx2 + len2 / 2.0 + 40.0 + 2.0 * v_e));
                b.blocked[l].push(iv);
            }
            Role::SlowTruckBeside => {
                let len = uniform(&mut rng, 12.0, 16.5);
                let v = round3(
                    (limit * rng.random_range(0.45..0.65))
                        .min(v_e - 2.0)
                        .max(3.0),
                );
                let dx = front + uniform(&mut rng, 8.0, 35.0) + len / 2.0;
                b.add(AgentKind::Truck, len, 2.5, truck_driver(v), l, dx, v, false);
                let iv = (
                    b.at(l, dx - len / 2.0 - 15.0 - 1.5 * v),
                    b.at(l, dx + len / 2.0 + 12.0 + 1.5 * v),
                );
                b.blocked[l].push(iv);
            }
            Role::BlindSpotCar => {
                // Its front between 3 m behind the ego's rear and just
                // behind the ego's centre; it drives like the experts, so
                // it stays there.
                let len = uniform(&mut rng, 4.3, 4.9);
                let front_dx = uniform(&mut rng, -rear - 3.0, pac.rear_axle_to_center - 0.5);
                let dx = front_dx - len / 2.0;
                let d = Driver {
                    may_change_lanes: false,
                    ..expert_driver(limit)
                };
                b.add(AgentKind::Vehicle, len, 1.9, d, l, dx, v_e, false);
                let iv = (
                    b.at(l, dx - len / 2.0 - 10.0 - 1.5 * v_e),
                    b.at(l, dx + len / 2.0 + 20.0),
                );
                b.blocked[l].push(iv);
            }
            Role::Tailgater => {
                let len = uniform(&mut rng, 4.3, 4.9);
                let gap = 1.0 + v_e * rng.random_range(0.25..0.45);
                let d = Driver {
                    headway: uniform(&mut rng, 0.3, 0.5),
                    min_gap: 1.0,
                    max_accel: 2.0,
                    comfortable_decel: 3.0,
                    may_change_lanes: false,
                    ..Driver::car(limit * 1.1)
                };
                let dx = -rear - gap - len / 2.0;
                b.add(AgentKind::Vehicle, len, 1.9, d, l, dx, v_e, false);
                let iv = (b.at(l, dx - len / 2.0 - 10.0 - 1.5 * v_e), b.at(l, 0.0));
                b.blocked[l].push(iv);
            }
            Role::Ending => {}
            Role::MergeTarget => {
                // A car in the ending lane just ahead of the ego that merges
                // in front of it; room for it in this lane.
                let len = uniform(&mut rng, 4.3, 4.9);
                let dx = front + uniform(&mut rng, 5.0, 25.0) + len / 2.0;
                let v = round3(v_e * rng.random_range(0.95..1.05));
                let d = Driver::car(v);
                b.add(AgentKind::Vehicle, len, 1.9, d, 0, dx, v, false);
                let iv = (
                    b.at(0, dx - len / 2.0 - 15.0),
                    b.at(0, dx + len / 2.0 + 30.0),
                );
                b.blocked[0].push(iv);
                let iv = (b.at(l, front), b.at(l, front + 60.0 + 1.5 * v));
                b.blocked[l].push(iv);
            }
        }
    }
    // Ordinary traffic.
    let spacing_mean = 1000.0 / recipe.density.per_km();
    for l in 0..lay.lanes {
        let flow =
            (limit * rng.random_range(0.75..0.95) + limit * 0.03 * l as f64).min(1.02 * limit);
        let mut blocked = b.blocked[l].clone();
        blocked.sort_by(|a, c| a.0.total_cmp(&c.0));
        let mut s = 15.0 + rng.random_range(0.0..spacing_mean.min(60.0));
        let end = START_S + TRAFFIC_AHEAD;
        while s < end {
            let truck_p = if l == 0 || (l == 1 && lay.lanes >= 3) {
                if lay.limit_kmh >= 60 { 0.12 } else { 0.04 }
            } else {
                0.0
            };
            let is_truck = rng.random_bool(truck_p);
            let (kind, len, wid) = if is_truck {
                (AgentKind::Truck, uniform(&mut rng, 12.0, 16.5), 2.5)
            } else if rng.random_bool(0.1) {
                (
                    AgentKind::Vehicle,
                    uniform(&mut rng, 5.2, 6.0),
                    uniform(&mut rng, 2.0, 2.1),
                )
            } else {
                (
                    AgentKind::Vehicle,
                    uniform(&mut rng, 4.2, 5.0),
                    uniform(&mut rng, 1.75, 2.0),
                )
            };
            let keeps_lane = keeps_lane(&lay, &b, l, s);
            let driver = if is_truck {
                truck_driver(flow.min(25.0) * rng.random_range(0.85..0.95))
            } else {
                Driver {
                    may_change_lanes: !keeps_lane,
                    desired_speed: (flow * rng.random_range(0.95..1.08)).min(1.08 * limit),
                    headway: rng.random_range(1.2..1.7),
                    min_gap: rng.random_range(1.5..2.5),
                    max_accel: rng.random_range(1.0..1.8),
                    comfortable_decel: rng.random_range(1.6..2.4),
                    politeness: rng.random_range(0.1..0.5),
                    change_threshold: rng.random_range(0.15..0.35),
                    keep_right_bias: rng.random_range(0.05..0.2),
                    lane_change_time: rng.random_range(3.5..5.0),
                    ..Driver::car(flow)
                }
            };
            let min_spacing = len + 2.0 + 1.0 * flow;
            // Uniform around the density's mean spacing (no transcendental
            // functions, so placement is exact on every machine).
            let spacing =
                min_spacing + rng.random_range(0.0..2.0) * (spacing_mean - min_spacing).max(4.0);
            let half = 0.5 * len;
            let margin = 2.0 + 0.6 * flow;
            let conflict = blocked
                .iter()
                .find(|&&(a, c)| s + half + margin > a && s - half - margin < c)
                .copied();
            match conflict {
                Some((_, c)) => {
                    s = c + half + margin + 0.5;
                }
                None => {
                    let cooldown = uniform(&mut rng, 0.0, 3.0);
                    b.placed.push(Placed {
                        vehicle: Vehicle {
                            id: 0,
                            kind,
                            length: round3(len),
                            width: round3(wid),
                            driver: round_driver(driver),
                            lane: l,
                            s: round3(s),
                            v: 0.0,
                            initial_cooldown: cooldown,
                            ghost: false,
                            script: None,
                        },
                        fixed_speed: false,
                    });
                    blocked.push((s - half, s + half));
                    blocked.sort_by(|a, c| a.0.total_cmp(&c.0));
                    s += spacing;
                }
            }
        }
    }
    // Initial speeds of ordinary traffic, front to back in each lane.
    for l in 0..lay.lanes {
        let mut idx: Vec<usize> = (0..b.placed.len())
            .filter(|&i| b.placed[i].vehicle.lane == l)
            .collect();
        idx.sort_by(|&x, &y| b.placed[y].vehicle.s.total_cmp(&b.placed[x].vehicle.s));
        // The leader's rear reference s and speed.
        let mut leader: Option<(f64, f64)> = None;
        for i in idx {
            let veh = b.placed[i].vehicle;
            if !b.placed[i].fixed_speed {
                let d = &veh.driver;
                let mut v = d.desired_speed * 0.97;
                if let Some((lead_rear, lead_v)) = leader {
                    let gap = (lead_rear - (veh.s + veh.length / 2.0)) / b.per_metre(l);
                    let room = (gap - d.min_gap).max(0.0);
                    v = v
                        .min(room / d.headway)
                        .min(lead_v + (room - lead_v * d.headway).max(0.0) / 3.0);
                }
                b.placed[i].vehicle.v = round3(v.max(0.0));
            }
            let veh = b.placed[i].vehicle;
            leader = Some((veh.s - veh.length / 2.0 * b.per_metre(l), veh.v));
        }
    }
    // Ids: agents by lane and position; ghosts after them.
    b.placed.sort_by(|x, y| {
        let (a, c) = (&x.vehicle, &y.vehicle);
        (a.ghost, a.lane)
            .cmp(&(c.ghost, c.lane))
            .then(a.s.total_cmp(&c.s))
    });
    let vehicles: Vec<Vehicle> = b
        .placed
        .iter()
        .enumerate()
        .map(|(k, p)| Vehicle {
            id: k as u32 + 1,
            ..p.vehicle
        })
        .collect();
    let steps = (lay.duration / point_sim::DT).round() as u32;
    let log = TrafficSim::run(b.road.clone(), vehicles, steps);
    // World states, rounded.
    let world: Vec<Vec<AgentState>> = log
        .samples
        .iter()
        .map(|samples| samples.iter().map(|s| to_world(&b.reference, s)).collect())
        .collect();
    // Experts: ghost box centres to rear axles.
    let mut experts: BTreeMap<usize, Vec<AgentState>> = BTreeMap::new();
    for (i, v) in log.vehicles.iter().enumerate() {
        if !v.ghost {
            continue;
        }
        if let Some(k) = log.samples[i]
            .iter()
            .position(|s| s.accel < -recipe.template.expert_max_brake())
        {
            return Err(format!("expert in lane {} brakes at step {k}", v.lane));
        }
        let states: Vec<AgentState> = world[i]
            .iter()
            .map(|st| {
                let p = st.pose.advanced(-pac.rear_axle_to_center);
                AgentState {
                    pose: Pose::new(round3(p.x), round3(p.y), st.pose.heading),
                    v: st.v,
                }
            })
            .collect();
        experts.insert(v.lane, states);
    }
    if let Some(msg) = first_overlap(&log, &world, &experts) {
        return Err(msg);
    }
    if let Some((i, _)) = log
        .samples
        .iter()
        .enumerate()
        .find(|(_, s)| s.last().is_some_and(|x| x.s > lay.length - 20.0))
    {
        return Err(format!("vehicle {} reaches the end of the road", i + 1));
    }
    let scenario = assemble(recipe, attempt, &lay, &b, &log, world, experts)?;
    check_situations(recipe, &lay, scenario)
}

fn to_world(reference: &Polyline, s: &Sample) -> AgentState {
    let p = reference.frenet_to_world(s.s, s.d);
    let heading = reference.heading_at(s.s) + s.d_rate.atan2(s.v.max(0.5));
    let speed = s.v.hypot(s.d_rate);
    AgentState {
        pose: Pose::new(round3(p.x), round3(p.y), round3(heading)),
        v: round3(speed),
    }
}

/// The first step at which two boxes (agents and experts, as stored)
/// overlap, described.
fn first_overlap(
    log: &TrafficLog,
    world: &[Vec<AgentState>],
    experts: &BTreeMap<usize, Vec<AgentState>>,
) -> Option<String> {
    let pac = VehicleParams::PACIFICA;
    let steps = world.first().map_or(0, Vec::len);
    for k in 0..steps {
        let mut boxes: Vec<(String, OrientedBox)> = Vec::new();
        for (i, v) in log.vehicles.iter().enumerate() {
            if v.ghost {
                continue;
            }
            boxes.push((
                format!("agent {}", v.id),
                OrientedBox::new(world[i][k].pose, v.length, v.width),
            ));
        }
        for (lane, e) in experts {
            let centre = e[k].pose.advanced(pac.rear_axle_to_center);
            boxes.push((
                format!("expert of lane {lane}"),
                OrientedBox::new(centre, pac.length, pac.width),
            ));
        }
        for a in 0..boxes.len() {
            for c in (a + 1)..boxes.len() {
                if boxes[a].1.intersects(&boxes[c].1) {
                    return Some(format!(
                        "{} and {} collide at step {k}",
                        boxes[a].0, boxes[c].0
                    ));
                }
            }
        }
    }
    None
}

fn states_json(states: &[AgentState]) -> Value {
    serde_json::to_value(states).expect("states serialize")
}

fn assemble(
    recipe: &Recipe,
    attempt: u32,
    lay: &Layout,
    b: &Build,
    log: &TrafficLog,
    world: Vec<Vec<AgentState>>,
    experts: BTreeMap<usize, Vec<AgentState>>,
) -> Result<Scenario, String> {
    let mut map = road_from_reference(&b.reference, lay.lanes, lay.width, lay.limit);
    for lane in &mut map.lanes {
        let pts = lane
            .centerline
            .points()
            .iter()
            .map(|p| point_sim::Vec2::new(round3(p.x), round3(p.y)))
            .collect();
        lane.centerline = Polyline::new(pts).map_err(|e| format!("rounded centerline: {e}"))?;
    }
    if let Some(end) = b.road.lane_end(0) {
        // The rightmost lane follows the reference line; it ends at `end`
        // and merges into its left neighbour.
        let lane = &mut map.lanes[0];
        let mut pts: Vec<point_sim::Vec2> = Vec::new();
        let mut acc = 0.0;
        for w in lane.centerline.points().windows(2) {
            if pts.is_empty() {
                pts.push(w[0]);
            }
            let seg = (w[1] - w[0]).norm();
            if acc + seg >= end {
                let p = b.reference.frenet_to_world(end, 0.0);
                let p = point_sim::Vec2::new(round3(p.x), round3(p.y));
                if pts.last().is_none_or(|q| (p - *q).norm() > 0.01) {
                    pts.push(p);
                }
                break;
            }
            acc += seg;
            pts.push(w[1]);
        }
        lane.centerline = Polyline::new(pts).map_err(|e| format!("ending lane: {e}"))?;
        lane.merges_into = Some(point_sim::LaneId(1));
    }
    let agents: Vec<AgentSpec> = log
        .vehicles
        .iter()
        .zip(world)
        .filter(|(v, _)| !v.ghost)
        .map(|(v, states)| AgentSpec {
            id: v.id,
            kind: v.kind,
            length: v.length,
            width: v.width,
            // A forced cut-in is replayed as logged: under `LogThenIdm`
            // the simulator would abandon a change that makes the ego
            // brake hard, and that is the point of this family.
            policy: if matches!(v.script, Some(Script::CutIn { .. })) {
                AgentPolicy::LogReplay
            } else {
                AgentPolicy::LogThenIdm
            },
            idm: Some(v.driver.idm()),
            recording: Recording {
                start_step: 0,
                states,
            },
        })
        .collect();
    let default = lay.default_lane;
    let expert = experts
        .get(&default)
        .cloned()
        .ok_or_else(|| "no expert for the default lane".to_string())?;
    let first = expert[0];
    let centre = START_S + VehicleParams::PACIFICA.rear_axle_to_center;
    let pois = lay
        .pois
        .iter()
        .map(|(name, ahead)| PointOfInterest {
            name: (*name).to_string(),
            lane: point_sim::LaneId(0),
            s: round3(centre + ahead),
        })
        .collect();
    let starts: Vec<usize> = experts.keys().copied().collect();
    let mut alt: BTreeMap<String, Value> = BTreeMap::new();
    for (lane, states) in &experts {
        if *lane != default {
            alt.insert(lane.to_string(), states_json(states));
        }
    }
    let mut metadata: BTreeMap<String, Value> = BTreeMap::new();
    metadata.insert(
        META_ALT_EXPERTS.into(),
        serde_json::to_value(alt).expect("json"),
    );
    metadata.insert("attempt".into(), json!(attempt));
    metadata.insert(META_EGO_LANE.into(), json!(default));
    metadata.insert("ego_speed".into(), json!(lay.ego_speed));
    metadata.insert("generator".into(), json!(GENERATOR_NAME));
    metadata.insert("generator_version".into(), json!(GENERATOR_VERSION));
    metadata.insert("lane_width".into(), json!(lay.width));
    if let Some(ahead) = lay.lane_end {
        metadata.insert("lane_end_ahead_m".into(), json!(ahead));
    }
    let radius = lay.curvature.min_radius();
    metadata.insert(
        "min_radius_m".into(),
        if radius.is_finite() {
            json!(radius.round())
        } else {
            Value::Null
        },
    );
    metadata.insert("seed".into(), json!(recipe.seed));
    metadata.insert("speed_limit_kmh".into(), json!(lay.limit_kmh));
    metadata.insert(META_START_LANES.into(), json!(starts));
    metadata.insert("start_s".into(), json!(START_S));
    metadata.insert("template".into(), json!(recipe.template.as_str()));
    let scenario = Scenario {
        version: FORMAT_VERSION,
        name: recipe.name.clone(),
        map,
        ego: EgoSpec {
            initial: EgoState::at(first.pose, first.v),
            vehicle: VehicleParams::PACIFICA,
        },
        agents,
        expert: Some(expert),
        route: vec![],
        duration: lay.duration,
        pois,
        traffic_lights: vec![],
        stop_lines: vec![],
        metadata,
    };
    Ok(scenario)
}

/// Evaluates every start lane, checks the clear regions and the template's
/// situation, and completes the metadata.
fn check_situations(
    recipe: &Recipe,
    lay: &Layout,
    mut scenario: Scenario,
) -> Result<Scenario, String> {
    let lanes = start_lanes(&scenario).map_err(|e| e.to_string())?;
    let mut facts: Vec<StartFacts> = Vec::new();
    for &l in &lanes {
        if let Some(id) = blocking_agent(&scenario, l).map_err(|e| e.to_string())? {
            return Err(format!("agent {id} blocks the start region of lane {l}"));
        }
        facts.push(situations::evaluate(&scenario, l).map_err(|e| e.to_string())?);
    }
    let at = |l: usize| facts.iter().find(|f| f.lane == l);
    // Every special role must show up as the situation it was made for.
    for (l, role) in lay.roles.iter().enumerate() {
        let ok = match role {
            Role::Free => true,
            Role::SlowLeader => at(l).is_some_and(|f| f.slow_leader),
            Role::TruckLeader => at(l).is_some_and(|f| f.truck_leader),
            Role::FastFollower => at(l).is_some_and(|f| f.fast_follower),
            Role::Dense => {
                let soon = |g: Option<f64>| g.is_some_and(|t| t <= situations::GAP_WAIT);
                at(l + 1).is_some_and(|f| f.dense_right && soon(f.gap_right))
                    || (l > 0 && at(l - 1).is_some_and(|f| f.dense_left && soon(f.gap_left)))
            }
            Role::Open => {
                if l > 0 && lay.roles[l - 1].is_overtake() {
                    at(l - 1).is_some_and(|f| f.room_left)
                } else {
                    at(l).is_some_and(|f| f.room_here)
                }
            }
            Role::TruckBeside => {
                at(l + 1).is_some_and(|f| f.truck_right)
                    || (l > 0 && at(l - 1).is_some_and(|f| f.truck_left))
            }
            Role::BusLeader => at(l).is_some_and(|f| f.bus_leader),
            Role::Stopped => at(l).is_some_and(|f| f.stopped_vehicle),
            Role::CutInTarget => at(l).is_some_and(|f| f.cut_in),
            Role::CutInSource | Role::Ending => true,
            Role::HardBraking => at(l).is_some_and(|f| f.hard_braking_leader),
            Role::StopAndGo => at(l).is_some_and(|f| f.stop_and_go),
            Role::Tailgater => at(l).is_some_and(|f| f.tailgater),
            Role::MergeTarget => {
                at(l).is_some_and(|f| f.merging_vehicle)
                    && (lay.roles[0] != Role::Ending || at(0).is_none_or(|f| f.lane_drop))
            }
            Role::SlowTruckBeside => {
                at(l + 1).is_some_and(|f| f.slow_truck_right)
                    || (l > 0 && at(l - 1).is_some_and(|f| f.slow_truck_left))
            }
            Role::BlindSpotCar => {
                at(l + 1).is_some_and(|f| f.blind_right)
                    || (l > 0 && at(l - 1).is_some_and(|f| f.blind_left))
            }
        };
        if !ok {
            return Err(format!("lane {l}: the {role:?} situation is not found"));
        }
    }
    if recipe.template.has_pois() && facts.iter().any(|f| f.pois.is_empty()) {
        return Err("a start lane sees no point of interest ahead".into());
    }
    let mut lane_situations: BTreeMap<String, Value> = BTreeMap::new();
    let mut present: Vec<&'static str> = Vec::new();
    for f in &facts {
        lane_situations.insert(f.lane.to_string(), json!(f.labels()));
        for n in f.needs() {
            if !present.contains(&n.as_str()) {
                present.push(n.as_str());
            }
        }
    }
    present.sort();
    let mut tags: BTreeMap<String, Value> = BTreeMap::new();
    tags.insert("density".into(), json!(recipe.density.as_str()));
    tags.insert("lane_count".into(), json!(lay.lanes));
    tags.insert(
        "road".into(),
        json!(if lay.curvature.is_straight() {
            "straight"
        } else {
            "curved"
        }),
    );
    tags.insert("situations".into(), json!(present));
    scenario.metadata.insert(
        "lane_situations".into(),
        serde_json::to_value(lane_situations).expect("json"),
    );
    scenario
        .metadata
        .insert("tags".into(), serde_json::to_value(tags).expect("json"));
    Ok(scenario)
}

/// The density tag of a generated scenario (`metadata.tags.density`).
pub fn density_tag(scenario: &Scenario) -> Option<&str> {
    scenario.metadata.get("tags")?.get("density")?.as_str()
}

/// The road-shape tag of a generated scenario (`metadata.tags.road`).
pub fn road_tag(scenario: &Scenario) -> Option<&str> {
    scenario.metadata.get("tags")?.get("road")?.as_str()
}
