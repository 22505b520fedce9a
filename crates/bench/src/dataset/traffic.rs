//! The "logged" traffic of generated scenarios: a small, deterministic
//! microscopic traffic model, IDM car following plus MOBIL lane changes
//! (Kesting, Treiber & Helbing 2007), on a multi-lane road.
//!
//! Vehicles live in road coordinates: `s` along the reference line (the
//! rightmost lane's centerline, see [`super::road`]) and a lateral offset
//! `d` (left positive, lane `i` centred at `d = i · width`). A vehicle at
//! offset `d` on a curve of curvature κ advances its reference `s` by
//! `v · dt / (1 − κ d)`, and gaps are scaled back the same way, so speeds and
//! gaps are physical on every lane.
//!
//! Each 0.1 s step:
//! 1. every vehicle's IDM acceleration is computed from the state at the
//!    start of the step, against the nearest vehicle ahead that shares one of
//!    its lanes (a vehicle that is changing lanes occupies both);
//! 2. vehicles whose decision slot has come (once per second, staggered by
//!    id) evaluate MOBIL for both neighbour lanes, in id order, each
//!    committed change being visible to the next decision, so two vehicles
//!    cannot claim the same gap. Safety needs real gaps to the new leader
//!    and follower and at most `safe_decel` braking for either; the
//!    incentive follows keep-right rules (moving left only for one's own
//!    gain, moving right also for the followers');
//! 3. everyone integrates (speeds never go negative); a lane change moves `d`
//!    along a quintic smooth step over the driver's lane-change time.
//!
//! **Scripts.** A vehicle may carry a [`Script`]: a speed profile (stand
//! still, brake hard, stop-and-go) that caps its IDM acceleration from a
//! given time, or a forced cut-in into a neighbour lane (no MOBIL check)
//! followed by braking. Scripts make the dangerous situations of the v3
//! families; the vehicles still never drive into what is ahead of them,
//! since the script only ever lowers IDM's acceleration.
//!
//! **Ending lanes.** A lane may end at a reference arc length
//! ([`Road::lane_ends`]): its end is a standstill obstacle for the vehicles
//! in it, nobody changes into it within [`ENDING_LANE_AVOID`] of the end
//! (or into a lane that ends before one's own),
//! and within [`MERGE_ZONE`] of the end everyone in it (ghosts included)
//! merges into the neighbour lane as soon as MOBIL's safety criterion
//! holds, every step, without the incentive test.
//!
//! *Ghosts* are vehicles the model drives like any other, that never change
//! lanes and that the generator does not store as agents: the IDM egos
//! whose trajectories become the scenario's experts. Traffic reacts to them
//! as it would to the logged ego of a real log.
//!
//! Car following is the simulator's IDM, [`point_sim::idm::IdmParams::accel`]
//! (one law for the log and the closed loop, exponent 4, braking bounded by
//! [`IdmParams::MAX_BRAKE`]); a vehicle may carry a [`Script`] (a planned
//! braking or stop-and-go profile) that caps it.
//!
//! Everything is `f64` arithmetic and `sqrt` (no transcendental functions),
//! so a run is bit-reproducible on any IEEE-754 machine.

use super::road::CurvatureProfile;
use point_sim::AgentKind;
use point_sim::idm::IdmParams;

/// Simulation step (s), the scenario format's 0.1 s.
pub const DT: f64 = point_sim::DT;
/// How often a driver reconsiders its lane (steps).
pub const DECISION_PERIOD: u32 = 10;
/// Time a driver keeps its lane after finishing a change (s).
pub const LANE_CHANGE_COOLDOWN: f64 = 8.0;
/// Slowest speed at which drivers start a lane change (m/s).
pub const MIN_CHANGE_SPEED: f64 = 3.0;
/// Vehicles in a lane that ends merge once they are this close to the end
/// (physical m along the reference).
pub const MERGE_ZONE: f64 = 250.0;
/// Nobody changes into a lane that ends within this distance ahead (m).
pub const ENDING_LANE_AVOID: f64 = 120.0;

/// A planned manoeuvre that overrides a driver's own choices. Times are
/// from the start of the run (s); speed profiles start from the vehicle's
/// initial speed and only ever cap the IDM acceleration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Script {
    /// Stands still for the whole run (a stopped or broken-down vehicle).
    Stopped,
    /// From `at`, brakes at `decel` (m/s², positive) down to `to` (m/s),
    /// holds that speed for `hold` s, then drives on under IDM.
    Brake {
        /// Start of the braking (s).
        at: f64,
        /// Deceleration (m/s², positive).
        decel: f64,
        /// Speed braked to (m/s).
        to: f64,
        /// Time held at `to` (s).
        hold: f64,
    },
    /// From `at`, a stop-and-go cycle repeated to the end: brake at
    /// `decel` to `low`, hold `hold` s, accelerate at `accel` back to the
    /// initial speed, cruise `cruise` s.
    StopAndGo {
        /// Start of the first braking (s).
        at: f64,
        /// Deceleration (m/s², positive).
        decel: f64,
        /// Lowest speed of a wave (m/s).
        low: f64,
        /// Time held at `low` (s).
        hold: f64,
        /// Acceleration back (m/s²).
        accel: f64,
        /// Time cruised at the initial speed between waves (s).
        cruise: f64,
    },
    /// At `at`, starts a lane change into lane `lane` whatever MOBIL says;
    /// when the change is done, brakes at `decel` to `to` and holds it.
    CutIn {
        /// Start of the change (s).
        at: f64,
        /// The lane cut into.
        lane: usize,
        /// Deceleration after the change (m/s², positive; 0: none).
        decel: f64,
        /// Speed braked to (m/s).
        to: f64,
    },
}

impl Script {
    /// The scripted speed at time `t` for a vehicle that started at `v0`
    /// and changes lanes in `change_time` s; `None` when the script does
    /// not constrain the speed then.
    pub fn speed_at(&self, t: f64, v0: f64, change_time: f64) -> Option<f64> {
        let ramp = |t0: f64, decel: f64, to: f64, hold: f64| -> Option<f64> {
            if t < t0 {
                return None;
            }
            let down = (v0 - to).max(0.0) / decel.max(1e-9);
            if t < t0 + down {
                Some(v0 - decel * (t - t0))
            } else if t < t0 + down + hold {
                Some(to)
            } else {
                None
            }
        };
        match *self {
            Script::Stopped => Some(0.0),
            Script::Brake {
                at,
                decel,
                to,
                hold,
            } => ramp(at, decel, to, hold),
            Script::CutIn { at, decel, to, .. } => {
                if decel > 0.0 {
                    ramp(at + change_time, decel, to, f64::INFINITY)
                } else {
                    None
                }
            }
            Script::StopAndGo {
                at,
                decel,
                low,
                hold,
                accel,
                cruise,
            } => {
                if t < at {
                    return None;
                }
                let dv = (v0 - low).max(0.0);
                let (t_down, t_up) = (dv / decel.max(1e-9), dv / accel.max(1e-9));
                let period = t_down + hold + t_up + cruise;
                let mut x = t - at;
                while x >= period {
                    x -= period;
                }
                Some(if x < t_down {
                    v0 - decel * x
                } else if x < t_down + hold {
                    low
                } else if x < t_down + hold + t_up {
                    low + accel * (x - t_down - hold)
                } else {
                    v0
                })
            }
        }
    }
}

/// A driver: IDM car-following and MOBIL lane-change parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Driver {
    /// Desired speed v₀ (m/s).
    pub desired_speed: f64,
    /// Desired time headway T (s).
    pub headway: f64,
    /// Standstill gap s₀ (m).
    pub min_gap: f64,
    /// Maximum acceleration a (m/s²).
    pub max_accel: f64,
    /// Comfortable deceleration b (m/s², positive).
    pub comfortable_decel: f64,
    /// MOBIL politeness p (0 = selfish).
    pub politeness: f64,
    /// MOBIL switching threshold Δa_th (m/s²).
    pub change_threshold: f64,
    /// MOBIL safe deceleration b_safe imposed on the new follower (m/s²).
    pub safe_decel: f64,
    /// Extra incentive needed to move left, and bonus for moving right
    /// (m/s²): a keep-right bias.
    pub keep_right_bias: f64,
    /// Whether the driver changes lanes at all.
    pub may_change_lanes: bool,
    /// Duration of a lane change (s).
    pub lane_change_time: f64,
}

impl Driver {
    /// A typical car driver with desired speed `v0`.
    pub fn car(v0: f64) -> Self {
        Self {
            desired_speed: v0,
            headway: 1.4,
            min_gap: 2.0,
            max_accel: 1.4,
            comfortable_decel: 2.0,
            politeness: 0.3,
            change_threshold: 0.25,
            safe_decel: 3.0,
            keep_right_bias: 0.15,
            may_change_lanes: true,
            lane_change_time: 4.0,
        }
    }

    /// The driver's car-following law as the simulator's IDM parameters
    /// (exponent 4, the desired speed as target), as stored for the agent.
    pub fn idm(&self) -> IdmParams {
        IdmParams {
            target_speed: Some(self.desired_speed),
            min_gap: self.min_gap,
            headway: self.headway,
            max_accel: self.max_accel,
            comfortable_decel: self.comfortable_decel,
            exponent: 4.0,
        }
    }

    /// IDM acceleration at speed `v` behind a leader at bumper gap `gap`
    /// moving at `v_lead` (`None` on a free road): [`IdmParams::accel`] of
    /// [`Driver::idm`], clamped to `[-IdmParams::MAX_BRAKE, max_accel]`.
    pub fn idm_accel(&self, v: f64, leader: Option<(f64, f64)>) -> f64 {
        self.idm().accel(v, self.desired_speed, leader)
    }
}

/// A vehicle's initial configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vehicle {
    /// Identifier (agents keep it as their track id).
    pub id: u32,
    /// Kind, for the stored agent.
    pub kind: AgentKind,
    /// Box length (m).
    pub length: f64,
    /// Box width (m).
    pub width: f64,
    /// The driver.
    pub driver: Driver,
    /// Lane index from the right.
    pub lane: usize,
    /// Box-centre arc length along the reference line (m).
    pub s: f64,
    /// Speed (m/s).
    pub v: f64,
    /// Time before the first lane-change decision may be taken (s).
    pub initial_cooldown: f64,
    /// An IDM ego that traffic sees but that is not stored as an agent.
    pub ghost: bool,
    /// A planned manoeuvre, if any.
    pub script: Option<Script>,
}

/// A vehicle's state at one step, in road coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Box-centre arc length along the reference line (m).
    pub s: f64,
    /// Lateral offset from the reference line (m, left positive).
    pub d: f64,
    /// Longitudinal speed (m/s).
    pub v: f64,
    /// Lateral speed (m/s).
    pub d_rate: f64,
    /// Lane the vehicle is in or changing into.
    pub lane: usize,
    /// Longitudinal acceleration applied during the step that led here
    /// (m/s²; 0 at step 0).
    pub accel: f64,
}

/// The road the traffic drives on.
#[derive(Debug, Clone, PartialEq)]
pub struct Road {
    /// Number of lanes.
    pub lane_count: usize,
    /// Lane width (m).
    pub lane_width: f64,
    /// Curvature of the reference line.
    pub curvature: CurvatureProfile,
    /// Per lane, the reference arc length where it ends (`None`: it goes
    /// on to the end of the road). A lane shorter than `lane_ends.len()`
    /// entries goes on.
    pub lane_ends: Vec<Option<f64>>,
}

impl Road {
    /// Lateral offset of lane `lane`'s centre (m).
    pub fn lane_offset(&self, lane: usize) -> f64 {
        lane as f64 * self.lane_width
    }

    /// Where `lane` ends (reference arc length), if it does.
    pub fn lane_end(&self, lane: usize) -> Option<f64> {
        self.lane_ends.get(lane).copied().flatten()
    }

    /// Physical length of a stretch of reference arc length `ds` at
    /// reference position `s` and lateral offset `d`.
    pub fn physical(&self, s: f64, d: f64, ds: f64) -> f64 {
        ds * (1.0 - self.curvature.kappa_at(s) * d)
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Change {
    from: usize,
    /// Steps of the change done so far.
    steps: u32,
    d_from: f64,
    d_to: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct State {
    lane: usize,
    s: f64,
    d: f64,
    v: f64,
    d_rate: f64,
    accel: f64,
    change: Option<Change>,
    cooldown: f64,
}

/// The traffic simulation.
#[derive(Debug, Clone)]
pub struct TrafficSim {
    road: Road,
    vehicles: Vec<Vehicle>,
    states: Vec<State>,
    step: u32,
    lane_changes: usize,
}

/// A finished run: `samples[i][k]` is vehicle `i` at step `k`.
#[derive(Debug, Clone, PartialEq)]
pub struct TrafficLog {
    /// The vehicles, as given.
    pub vehicles: Vec<Vehicle>,
    /// Per vehicle, one sample per step including step 0.
    pub samples: Vec<Vec<Sample>>,
    /// Lane changes started during the run.
    pub lane_changes: usize,
}

impl TrafficSim {
    /// Starts a run; every vehicle starts centred in its lane.
    pub fn new(road: Road, vehicles: Vec<Vehicle>) -> Self {
        let states = vehicles
            .iter()
            .map(|v| State {
                lane: v.lane,
                s: v.s,
                d: road.lane_offset(v.lane),
                v: v.v.max(0.0),
                d_rate: 0.0,
                accel: 0.0,
                change: None,
                cooldown: v.initial_cooldown,
            })
            .collect();
        Self {
            road,
            vehicles,
            states,
            step: 0,
            lane_changes: 0,
        }
    }

    /// Runs `steps` steps and returns the log (steps + 1 samples each).
    pub fn run(road: Road, vehicles: Vec<Vehicle>, steps: u32) -> TrafficLog {
        let mut sim = Self::new(road, vehicles);
        let mut samples: Vec<Vec<Sample>> = sim
            .samples()
            .into_iter()
            .map(|s| {
                let mut v = Vec::with_capacity(steps as usize + 1);
                v.push(s);
                v
            })
            .collect();
        for _ in 0..steps {
            sim.step();
            for (log, s) in samples.iter_mut().zip(sim.samples()) {
                log.push(s);
            }
        }
        TrafficLog {
            vehicles: sim.vehicles,
            samples,
            lane_changes: sim.lane_changes,
        }
    }

    /// The current state of every vehicle.
    pub fn samples(&self) -> Vec<Sample> {
        self.states
            .iter()
            .map(|st| Sample {
                s: st.s,
                d: st.d,
                v: st.v,
                d_rate: st.d_rate,
                lane: st.lane,
                accel: st.accel,
            })
            .collect()
    }

    /// Lane changes started so far.
    pub fn lane_changes(&self) -> usize {
        self.lane_changes
    }

    /// Whether vehicle `j` occupies `lane` (its own, or both lanes of a
    /// change in progress).
    fn occupies(&self, j: usize, lane: usize) -> bool {
        let st = &self.states[j];
        st.lane == lane || st.change.is_some_and(|c| c.from == lane)
    }

    /// Whether `j` is ahead of `i` (ties broken by index).
    fn ahead(&self, j: usize, i: usize) -> bool {
        let (sj, si) = (self.states[j].s, self.states[i].s);
        sj > si || (sj == si && j > i)
    }

    /// Bumper-to-bumper gap from `rear` to `front`, physical (m).
    fn gap(&self, rear: usize, front: usize) -> f64 {
        let (a, b) = (&self.states[rear], &self.states[front]);
        let mid = 0.5 * (a.s + b.s);
        let d = 0.5 * (a.d + b.d);
        self.road.physical(mid, d, b.s - a.s)
            - 0.5 * (self.vehicles[rear].length + self.vehicles[front].length)
    }

    /// Nearest vehicle ahead of `i` occupying any of `lanes`, excluding
    /// `skip`.
    fn leader_in(&self, i: usize, lanes: &[usize], skip: Option<usize>) -> Option<usize> {
        (0..self.states.len())
            .filter(|&j| j != i && Some(j) != skip)
            .filter(|&j| lanes.iter().any(|&l| self.occupies(j, l)) && self.ahead(j, i))
            .min_by(|&a, &b| {
                self.states[a]
                    .s
                    .total_cmp(&self.states[b].s)
                    .then(a.cmp(&b))
            })
    }

    /// Nearest vehicle behind `i` occupying `lane`, excluding `skip`.
    fn follower_in(&self, i: usize, lane: usize, skip: Option<usize>) -> Option<usize> {
        (0..self.states.len())
            .filter(|&j| j != i && Some(j) != skip)
            .filter(|&j| self.occupies(j, lane) && self.ahead(i, j))
            .max_by(|&a, &b| {
                self.states[a]
                    .s
                    .total_cmp(&self.states[b].s)
                    .then(a.cmp(&b))
            })
    }

    /// IDM acceleration of `i` behind `leader`, in its current lane
    /// (whose end, if it ends, is a standstill obstacle).
    fn accel_behind(&self, i: usize, leader: Option<usize>) -> f64 {
        self.accel_behind_in(i, self.states[i].lane, leader)
    }

    /// IDM acceleration of `i` behind `leader` were it in `lane`.
    fn accel_behind_in(&self, i: usize, lane: usize, leader: Option<usize>) -> f64 {
        let mut lead = leader.map(|j| (self.gap(i, j), self.states[j].v));
        if let Some(end) = self.road.lane_end(lane) {
            let st = &self.states[i];
            let gap = self.road.physical(st.s, st.d, end - st.s) - 0.5 * self.vehicles[i].length;
            if lead.is_none_or(|(g, _)| gap < g) {
                lead = Some((gap, 0.0));
            }
        }
        self.vehicles[i].driver.idm_accel(self.states[i].v, lead)
    }

    /// The scripted cap on `i`'s acceleration this step, if any.
    fn script_cap(&self, i: usize) -> Option<f64> {
        let v = &self.vehicles[i];
        let script = v.script?;
        let t_next = f64::from(self.step + 1) * DT;
        let target = script.speed_at(t_next, v.v, v.driver.lane_change_time)?;
        Some(((target - self.states[i].v) / DT).max(-IdmParams::MAX_BRAKE))
    }

    /// Physical distance from `i` to the end of `lane` (infinite for a lane
    /// that goes on).
    fn to_lane_end(&self, i: usize, lane: usize) -> f64 {
        let st = &self.states[i];
        self.road.lane_end(lane).map_or(f64::INFINITY, |end| {
            self.road.physical(st.s, st.d, end - st.s)
        })
    }

    /// The lanes `i` occupies.
    fn lanes_of(&self, i: usize) -> Vec<usize> {
        let st = &self.states[i];
        match st.change {
            Some(c) => vec![st.lane, c.from],
            None => vec![st.lane],
        }
    }

    /// MOBIL: the best neighbour lane for `i`, if a change is safe and
    /// worth it. Within [`MERGE_ZONE`] of the end of its lane the change is
    /// mandatory: any safe neighbour lane that does not end will do.
    fn mobil(&self, i: usize) -> Option<usize> {
        let me = &self.states[i];
        let driver = &self.vehicles[i].driver;
        let lane = me.lane;
        let old_leader = self.leader_in(i, &[lane], None);
        let a_me = self.accel_behind(i, old_leader);
        let old_follower = self.follower_in(i, lane, None);
        let d_old_f = match old_follower {
            Some(f) => self.accel_behind(f, old_leader) - self.accel_behind(f, Some(i)),
            None => 0.0,
        };
        let mut best: Option<(usize, f64)> = None;
        let mut targets = Vec::with_capacity(2);
        if lane > 0 {
            targets.push(lane - 1);
        }
        if lane + 1 < self.road.lane_count {
            targets.push(lane + 1);
        }
        let forced = self.to_lane_end(i, lane) < MERGE_ZONE;
        for target in targets {
            if self.to_lane_end(i, target) < ENDING_LANE_AVOID.max(self.to_lane_end(i, lane)) {
                continue;
            }
            let new_leader = self.leader_in(i, &[target], None);
            let new_follower = self.follower_in(i, target, None);
            // Safety: real gaps on both sides and a bearable deceleration.
            let min_front = 2.0 + 0.3 * me.v;
            if let Some(l) = new_leader
                && self.gap(i, l) < min_front
            {
                continue;
            }
            let a_me_new = self.accel_behind_in(i, target, new_leader);
            if a_me_new < -driver.safe_decel {
                continue;
            }
            let mut d_new_f = 0.0;
            if let Some(f) = new_follower {
                let fv = self.states[f].v;
                if self.gap(f, i) < 2.0 + 0.5 * fv {
                    continue;
                }
                let after = self.accel_behind(f, Some(i));
                if after < -driver.safe_decel {
                    continue;
                }
                let before = self.accel_behind(f, new_leader);
                d_new_f = after - before;
            }
            // Keep-right rules: a move to the left must pay for itself
            // (the old follower's gain does not count, so slow drivers do
            // not pull out to let others by) and beat the keep-right bias; a
            // move to the right counts everyone and earns the bias.
            let (incentive, bias) = if target > lane {
                (
                    a_me_new - a_me + driver.politeness * d_new_f,
                    driver.keep_right_bias,
                )
            } else {
                (
                    a_me_new - a_me + driver.politeness * (d_new_f + d_old_f),
                    -driver.keep_right_bias,
                )
            };
            let margin = if forced {
                // Mandatory: safety alone decides (a_me_new ≥ −b_safe here);
                // prefer the better lane.
                IdmParams::MAX_BRAKE + a_me_new
            } else {
                incentive - driver.change_threshold - bias
            };
            if margin > 0.0 && best.is_none_or(|(_, m)| margin > m) {
                best = Some((target, margin));
            }
        }
        best.map(|(t, _)| t)
    }

    /// Advances the traffic by one step.
    pub fn step(&mut self) {
        let n = self.states.len();
        // 1. Car following, from the state at the start of the step.
        let mut accel: Vec<f64> = (0..n)
            .map(|i| {
                let lanes = self.lanes_of(i);
                self.accel_behind(i, self.leader_in(i, &lanes, None))
            })
            .collect();
        // 2. Lane-change decisions, in index order, each visible to the next:
        // scripted cut-ins when their time comes, mandatory merges every
        // step, MOBIL in the decision slots.
        let now = f64::from(self.step) * DT;
        for (i, acc) in accel.iter_mut().enumerate() {
            let v = &self.vehicles[i];
            let st = &self.states[i];
            if st.change.is_some() {
                continue;
            }
            let scripted = match v.script {
                Some(Script::CutIn { at, lane, .. })
                    if lane != st.lane
                        && lane.abs_diff(st.lane) == 1
                        && lane < self.road.lane_count
                        && now >= at
                        && now < at + DT =>
                {
                    Some(lane)
                }
                _ => None,
            };
            let forced = self.to_lane_end(i, st.lane) < MERGE_ZONE && st.v > 0.0;
            let choice = if scripted.is_some() {
                scripted
            } else if forced {
                self.mobil(i)
            } else if v.ghost
                || !v.driver.may_change_lanes
                || st.cooldown > 0.0
                || st.v < MIN_CHANGE_SPEED
                || !(self.step + v.id).is_multiple_of(DECISION_PERIOD)
            {
                None
            } else {
                self.mobil(i)
            };
            if let Some(target) = choice {
                let from = self.states[i].lane;
                let d_to = self.road.lane_offset(target);
                let st = &mut self.states[i];
                st.change = Some(Change {
                    from,
                    steps: 0,
                    d_from: st.d,
                    d_to,
                });
                st.lane = target;
                self.lane_changes += 1;
                let lanes = self.lanes_of(i);
                let a = self.accel_behind(i, self.leader_in(i, &lanes, None));
                *acc = acc.min(a);
            }
        }
        // Scripts cap the acceleration.
        for (i, acc) in accel.iter_mut().enumerate() {
            if let Some(cap) = self.script_cap(i) {
                *acc = acc.min(cap);
            }
        }
        // 3. Integration.
        for (i, a) in accel.into_iter().enumerate() {
            let change_time = self.vehicles[i].driver.lane_change_time;
            let road = &self.road;
            let st = &mut self.states[i];
            let v_new = (st.v + a * DT).max(0.0);
            let applied = (v_new - st.v) / DT;
            let ds = 0.5 * (st.v + v_new) * DT;
            let scale = 1.0 - road.curvature.kappa_at(st.s) * st.d;
            st.s += ds / scale;
            st.v = v_new;
            st.accel = applied;
            match st.change {
                Some(mut c) => {
                    c.steps += 1;
                    let u = (f64::from(c.steps) * DT / change_time).min(1.0);
                    let shape = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
                    let slope = 30.0 * u * u * (1.0 - u) * (1.0 - u) / change_time;
                    st.d = c.d_from + (c.d_to - c.d_from) * shape;
                    st.d_rate = (c.d_to - c.d_from) * slope;
                    if u >= 1.0 {
                        st.d = c.d_to;
                        st.d_rate = 0.0;
                        st.change = None;
                        st.cooldown = LANE_CHANGE_COOLDOWN;
                    } else {
                        st.change = Some(c);
                    }
                }
                None => {
                    st.cooldown = (st.cooldown - DT).max(0.0);
                }
            }
        }
        self.step += 1;
    }
}

/// The smallest bumper-to-bumper gap (m) between two vehicles of a log
/// that share a lane at the same step, in road coordinates; `None` when no
/// two vehicles ever share a lane. Negative means their boxes overlap
/// longitudinally while laterally overlapping.
pub fn min_same_lane_gap(road: &Road, log: &TrafficLog) -> Option<f64> {
    let n = log.vehicles.len();
    let steps = log.samples.first().map_or(0, Vec::len);
    let mut best: Option<f64> = None;
    for k in 0..steps {
        for i in 0..n {
            for j in (i + 1)..n {
                let (a, b) = (&log.samples[i][k], &log.samples[j][k]);
                let wa = log.vehicles[i].width;
                let wb = log.vehicles[j].width;
                if (a.d - b.d).abs() >= 0.5 * (wa + wb) {
                    continue;
                }
                let (rear, front, lr, lf) = if a.s <= b.s {
                    (a, b, log.vehicles[i].length, log.vehicles[j].length)
                } else {
                    (b, a, log.vehicles[j].length, log.vehicles[i].length)
                };
                let gap = road.physical(
                    0.5 * (rear.s + front.s),
                    0.5 * (rear.d + front.d),
                    front.s - rear.s,
                ) - 0.5 * (lr + lf);
                best = Some(best.map_or(gap, |g: f64| g.min(gap)));
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn road(lanes: usize) -> Road {
        Road {
            lane_count: lanes,
            lane_width: 3.5,
            curvature: CurvatureProfile::straight(),
            lane_ends: vec![],
        }
    }

    fn car(id: u32, lane: usize, s: f64, v: f64, v0: f64) -> Vehicle {
        Vehicle {
            id,
            kind: AgentKind::Vehicle,
            length: 4.5,
            width: 1.9,
            driver: Driver::car(v0),
            lane,
            s,
            v,
            initial_cooldown: 0.0,
            ghost: false,
            script: None,
        }
    }

    #[test]
    fn script_speed_profiles_by_hand() {
        let brake = Script::Brake {
            at: 1.0,
            decel: 5.0,
            to: 5.0,
            hold: 2.0,
        };
        // From 20 m/s: 3 s of braking from 1 s, held from 4 s to 6 s.
        assert_eq!(brake.speed_at(0.5, 20.0, 4.0), None);
        assert_eq!(brake.speed_at(2.0, 20.0, 4.0), Some(15.0));
        assert_eq!(brake.speed_at(5.0, 20.0, 4.0), Some(5.0));
        assert_eq!(brake.speed_at(6.5, 20.0, 4.0), None);
        // 10 m/s → 0 at 2 m/s² (5 s), 1 s stopped, back at 1 m/s² (10 s),
        // 2 s cruising: a period of 18 s.
        let wave = Script::StopAndGo {
            at: 0.0,
            decel: 2.0,
            low: 0.0,
            hold: 1.0,
            accel: 1.0,
            cruise: 2.0,
        };
        assert_eq!(wave.speed_at(2.5, 10.0, 4.0), Some(5.0));
        assert_eq!(wave.speed_at(5.5, 10.0, 4.0), Some(0.0));
        assert_eq!(wave.speed_at(8.0, 10.0, 4.0), Some(2.0));
        assert_eq!(wave.speed_at(17.0, 10.0, 4.0), Some(10.0));
        assert_eq!(wave.speed_at(20.5, 10.0, 4.0), Some(5.0));
        assert_eq!(Script::Stopped.speed_at(3.0, 12.0, 4.0), Some(0.0));
        // A cut-in at 1 s taking 3 s, then braking at 4 m/s² to 8 m/s.
        let cut = Script::CutIn {
            at: 1.0,
            lane: 0,
            decel: 4.0,
            to: 8.0,
        };
        assert_eq!(cut.speed_at(3.9, 20.0, 3.0), None);
        assert_eq!(cut.speed_at(5.0, 20.0, 3.0), Some(16.0));
        assert_eq!(cut.speed_at(60.0, 20.0, 3.0), Some(8.0));
    }

    #[test]
    fn a_scripted_hard_brake_is_followed_without_collision() {
        let mut leader = car(2, 0, 40.0, 20.0, 20.0);
        leader.script = Some(Script::Brake {
            at: 1.0,
            decel: 5.0,
            to: 0.0,
            hold: f64::INFINITY,
        });
        let log = TrafficSim::run(road(1), vec![car(1, 0, 0.0, 20.0, 20.0), leader], 100);
        let lead = &log.samples[1];
        // Free road until 1 s, then −5 m/s² (the cap, below IDM's
        // acceleration): 15 m/s at 2 s, standing from 5 s.
        assert!((lead[20].v - 15.0).abs() < 1e-9, "{}", lead[20].v);
        assert!((lead[20].accel + 5.0).abs() < 1e-9);
        assert!(lead[55].v.abs() < 1e-9, "{}", lead[55].v);
        assert!(min_same_lane_gap(&road(1), &log).unwrap() > 0.5);
    }

    #[test]
    fn a_scripted_cut_in_changes_lane_when_told() {
        let mut cutter = car(2, 1, 20.0, 20.0, 20.0);
        cutter.driver.may_change_lanes = false;
        cutter.script = Some(Script::CutIn {
            at: 1.0,
            lane: 0,
            decel: 0.0,
            to: 0.0,
        });
        let log = TrafficSim::run(road(2), vec![car(1, 0, 0.0, 15.0, 15.0), cutter], 80);
        let c = &log.samples[1];
        // Decided in the step from 1.0 s, so the sample at 1.1 s is in lane 0.
        assert_eq!(c.iter().position(|x| x.lane == 0), Some(11));
        // The 4 s change ends centred in lane 0 (d = 0) at 5.0 s.
        assert_eq!(c.iter().position(|x| x.d == 0.0), Some(50));
        assert_eq!(log.lane_changes, 1);
    }

    #[test]
    fn traffic_merges_before_its_lane_ends() {
        let mut r = road(2);
        r.lane_ends = vec![Some(300.0)];
        // One car in the ending lane, one beside it a little behind.
        let log = TrafficSim::run(
            r.clone(),
            vec![car(1, 0, 100.0, 15.0, 15.0), car(2, 1, 60.0, 15.0, 15.0)],
            300,
        );
        let merging = &log.samples[0];
        assert!(merging.last().unwrap().lane == 1);
        // Never beyond the end of lane 0 while in it.
        assert!(
            merging
                .iter()
                .all(|x| x.lane == 1 || x.s + 2.25 <= 300.0 + 1e-9)
        );
        assert!(min_same_lane_gap(&r, &log).unwrap() > 1.0);
        // Within the merge zone from the start, it merged at once (the
        // other car is 35.5 m behind): decided in the first step.
        assert_eq!(merging[1].lane, 1);
        // Nobody moves into the ending lane.
        assert!(log.samples[1].iter().all(|x| x.lane == 1));
    }

    #[test]
    fn idm_matches_hand_computed_values() {
        let d = Driver::car(20.0);
        // Free road at rest: a = a_max.
        assert!((d.idm_accel(0.0, None) - 1.4).abs() < 1e-12);
        // Free road at half the desired speed: 1.4 · (1 − 1/16).
        assert!((d.idm_accel(10.0, None) - 1.4 * 0.9375).abs() < 1e-12);
        // 10 m/s behind a leader at the same speed, 16 m away:
        // s* = 2 + 14 = 16, so a = 1.4 · (1 − 1/16 − 1).
        let a = d.idm_accel(10.0, Some((16.0, 10.0)));
        assert!((a - 1.4 * (1.0 - 0.0625 - 1.0)).abs() < 1e-12, "{a}");
        // Closing fast on a stopped car: full braking, bounded.
        assert_eq!(d.idm_accel(25.0, Some((5.0, 0.0))), -IdmParams::MAX_BRAKE);
    }

    #[test]
    fn follower_settles_behind_a_slow_leader_without_collision() {
        // One lane: a car at 20 m/s closes on one at 10 m/s, 60 m ahead.
        let log = TrafficSim::run(
            road(1),
            vec![car(1, 0, 0.0, 20.0, 25.0), car(2, 0, 64.5, 10.0, 10.0)],
            600,
        );
        let last = log.samples[0].last().unwrap();
        let lead = log.samples[1].last().unwrap();
        assert!((last.v - 10.0).abs() < 0.1, "{}", last.v);
        // IDM equilibrium gap at 10 m/s with v0 = 25: (s0 + vT)/sqrt(1 − (v/v0)^4).
        let eq = (2.0 + 14.0) / (1.0f64 - 0.4f64.powi(4)).sqrt();
        let gap = lead.s - last.s - 4.5;
        assert!((gap - eq).abs() < 0.5, "gap {gap} vs {eq}");
        assert!(min_same_lane_gap(&road(1), &log).unwrap() > 5.0);
        assert_eq!(log.lane_changes, 0);
    }

    #[test]
    fn mobil_overtakes_a_slow_leader_when_the_left_lane_is_free() {
        // Two lanes, the left one empty: the fast car pulls out to the left.
        let log = TrafficSim::run(
            road(2),
            vec![car(1, 0, 0.0, 20.0, 25.0), car(2, 0, 50.0, 8.0, 8.0)],
            300,
        );
        assert_eq!(log.lane_changes, 1);
        let fast = &log.samples[0];
        let change = fast.iter().position(|s| s.lane == 1).unwrap();
        // It decides before it has had to brake to the leader's speed.
        assert!(fast[change].v > 12.0, "{}", fast[change].v);
        // The change takes 4 s (40 steps; the first sample in lane 1
        // already holds one) and ends centred in lane 1.
        let done = fast.iter().position(|s| s.d == 3.5).unwrap();
        assert_eq!(done - change, 39);
        assert!(fast.last().unwrap().s > log.samples[1].last().unwrap().s + 30.0);
        assert!(min_same_lane_gap(&road(2), &log).unwrap() > 5.0);
    }

    #[test]
    fn mobil_waits_when_the_target_lane_is_blocked() {
        // The same fast car and slow leader, but the left lane is a queue
        // of short-headway drivers that keep their lane (an exit queue),
        // at the leader's speed and their IDM
        // equilibrium gap (2 + 0.5 · 8) / sqrt(1 − 0.8⁴) = 7.8 m: no gap is
        // safe, so the fast car stays and settles behind the leader.
        let mut cars = vec![car(1, 0, 0.0, 20.0, 25.0), car(2, 0, 50.0, 8.0, 8.0)];
        let gap = 6.0 / (1.0f64 - 0.8f64.powi(4)).sqrt();
        let mut s = 120.0;
        let mut id = 3;
        while s > -120.0 {
            let mut c = car(id, 1, s, 8.0, if id == 3 { 8.0 } else { 10.0 });
            c.driver.headway = 0.5;
            c.driver.may_change_lanes = false;
            cars.push(c);
            s -= 4.5 + gap;
            id += 1;
        }
        let log = TrafficSim::run(road(2), cars, 300);
        assert_eq!(log.lane_changes, 0);
        assert!(log.samples[0].iter().all(|s| s.lane == 0));
        assert!((log.samples[0].last().unwrap().v - 8.0).abs() < 0.2);
        assert!(min_same_lane_gap(&road(2), &log).unwrap() > 4.0);
    }

    #[test]
    fn slow_drivers_do_not_pull_out_to_the_left() {
        // A slow car with a fast one behind it does not move left to let
        // it by (keep-right rules); the fast one overtakes on the left.
        let log = TrafficSim::run(
            road(2),
            vec![car(1, 0, 0.0, 20.0, 25.0), car(2, 0, 50.0, 8.0, 8.0)],
            100,
        );
        assert!(log.samples[1].iter().all(|s| s.lane == 0));
        assert!(log.samples[0].iter().any(|s| s.lane == 1));
    }

    #[test]
    fn ghosts_never_change_lanes_but_are_respected() {
        let mut ghost = car(1, 0, 0.0, 20.0, 25.0);
        ghost.ghost = true;
        // A car in lane 1 behind a slow one would like to move right, where
        // the ghost is beside it: it must not cut the ghost off.
        let log = TrafficSim::run(
            road(2),
            vec![
                ghost,
                car(2, 1, 3.0, 20.0, 25.0),
                car(3, 1, 45.0, 9.0, 9.0),
                car(4, 0, 200.0, 25.0, 25.0),
            ],
            100,
        );
        assert!(log.samples[0].iter().all(|s| s.lane == 0));
        assert!(min_same_lane_gap(&road(2), &log).unwrap() > 3.0);
    }
}
