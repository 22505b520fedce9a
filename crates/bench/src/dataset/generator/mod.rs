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

mod assemble;
mod build;
mod layout;
mod recipe;

use super::DatasetError;
use super::lane_traffic::{FRONT_TTC, GAP_FRONT, GAP_REAR};
use super::road::round3;
use super::traffic::{Driver, Road, Script, TrafficSim, Vehicle};
use point_sim::{AgentKind, AgentState, Pose, Scenario, VehicleParams};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;

use assemble::*;
pub use assemble::{density_tag, road_tag};
use build::{Build, round_driver};
use layout::*;
pub use recipe::*;

pub use super::seed::splitmix64;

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
