//! A recipe's layout: which role each lane plays (free, slow leader,
//! truck, open gap, ...), where the ego starts, and the road's curvature,
//! drawn from the recipe's seeded generator.

use crate::dataset::road::{CurvatureProfile, round3};
use crate::dataset::situations::{self};
use crate::dataset::traffic::Vehicle;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::recipe::*;

/// The role of a lane in a scenario's layout.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Role {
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
    pub(super) fn is_start(self) -> bool {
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
    pub(super) fn is_overtake(self) -> bool {
        matches!(
            self,
            Role::SlowLeader | Role::TruckLeader | Role::BusLeader | Role::Stopped
        )
    }
}

pub(super) struct Layout {
    pub(super) lanes: usize,
    pub(super) width: f64,
    pub(super) limit_kmh: u32,
    pub(super) limit: f64,
    pub(super) duration: f64,
    pub(super) ego_speed: f64,
    pub(super) curvature: CurvatureProfile,
    pub(super) length: f64,
    pub(super) roles: Vec<Role>,
    /// A second slow car ahead of the truck leader.
    pub(super) truck_convoy: bool,
    /// Range of the bumper gap to a slow leader or truck ahead (m).
    pub(super) leader_gap: (f64, f64),
    /// Points of interest: name and distance ahead of the ego's centre
    /// along the rightmost lane (m).
    pub(super) pois: Vec<(&'static str, f64)>,
    pub(super) default_lane: usize,
    /// Where the rightmost lane ends, ahead of the ego's rear axle along it
    /// (physical m), in the lane-drop family.
    pub(super) lane_end: Option<f64>,
}

/// A vehicle being placed, before ids are assigned.
pub(super) struct Placed {
    pub(super) vehicle: Vehicle,
    /// Speed and desired speed were chosen deliberately; not adjusted.
    pub(super) fixed_speed: bool,
}

pub(super) fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    round3(rng.random_range(lo..hi))
}

pub(super) fn weighted(rng: &mut ChaCha8Rng, options: &[(usize, f64)]) -> usize {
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

pub(super) fn pick(rng: &mut ChaCha8Rng, choices: &[usize]) -> Option<usize> {
    if choices.is_empty() {
        None
    } else {
        Some(choices[rng.random_range(0..choices.len())])
    }
}

pub(super) fn curved_profile(rng: &mut ChaCha8Rng, length: f64, limit: f64) -> CurvatureProfile {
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

pub(super) fn layout(recipe: &Recipe, rng: &mut ChaCha8Rng) -> Layout {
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
            let names = crate::dataset::instructions::POI_NAMES;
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

/// Four places to pull over at, near to far, for pull-overs across none to
/// three lanes and for slowing down first; distances scale with the limit.
/// The names are half of them, the halves alternating with `k`.
pub(super) fn four_places(rng: &mut ChaCha8Rng, limit: f64, k: usize) -> Vec<(&'static str, f64)> {
    let names = crate::dataset::instructions::POI_NAMES;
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
