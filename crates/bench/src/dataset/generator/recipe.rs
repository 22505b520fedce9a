//! The scenario recipes: the generator's constants, the templates (the
//! v2 situations and the v3 traffic families), densities, and the seeded
//! list of 280 recipes.

use crate::dataset::seed::splitmix64;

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

/// The template pattern, repeated: per 28 scenarios the 16 of v2 (2 POI, 2
/// POI with a leader, 3 slow leader, 2 truck leader, 2 fast follower, 2
/// dense lane, 2 truck beside, 1 plain) and 12 of the v3 families (2
/// cut-in, 2 hard-braking leader, 2 lane drop, and one each of stop-and-go,
/// slow truck in the target lane, blind spot, tailgater, bus leader and
/// stopped vehicle).
pub(super) const PATTERN: [Template; 28] = [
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
