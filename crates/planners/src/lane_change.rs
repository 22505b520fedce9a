//! Lane changes to the left or right neighbour, as a small state machine.
//!
//! ```text
//!   Waiting ──gap accepted──▶ Changing ──centre within 0.5 m, heading ok──▶ Done
//!      ▲                         │ (before the centre crosses the lane line)
//!      └──back in lane── Aborting ◀──gap closes
//! ```
//!
//! * **Waiting** (status Blocked): keep the current lane; each tick screen
//!   the target lane's front and rear vehicles and solve the longitudinal QP
//!   with their gap rows (see [`crate::gap_acceptance`]). When accepted, that
//!   very speed plan starts the change. While rejected, the speed aims at
//!   the quickest workable gap in the target lane ([`crate::gap_seeking`]),
//!   after [`SEEK_AFTER`] s of waiting, so that a gap comes alongside.
//! * **Changing** (Running): the reference path is the *target* lane, the
//!   lateral target its centerline, the corridor the union of both lanes.
//!   Until the ego's box centre crosses into the target lane the gap rows
//!   stay in the QP and the gap is re-judged with looser thresholds; failing
//!   aborts. After crossing, the target lane's leader is the own-lane leader.
//! * **Aborting** (Blocked): back to the original centerline, corridor still
//!   the union; Waiting again once back within 0.5 m.
//! * **Done** (Done): keep the lane the ego is in — the target lane — for as
//!   long as the command lasts; the change is not repeated.
//!
//! Without a neighbour on that side the planner keeps lane and reports
//! Blocked ("no left lane").

use crate::gap_acceptance::Strictness;
use crate::gap_seeking::{LaneCar, Seek, SeekConfig, SeekInput};
use crate::in_lane::{self, Core, forecast, speed_or, view_of};
use crate::mpc::{LateralRequest, Motion};
use crate::reference::ReferencePath;
use crate::{Plan, PlanInfo, PlanningInput};
use point_sim::behaviour::PlannerStatus;
use point_sim::{LaneId, LaneSlot};
use serde::{Deserialize, Serialize};

/// Where a lane change stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ChangePhase {
    /// Keeping lane until the gap is safe.
    Waiting,
    /// Moving into the target lane.
    Changing,
    /// Returning to the original lane after the gap closed.
    Aborting,
    /// In the target lane.
    Done,
}

/// One lane-change episode.
#[derive(Debug, Clone, PartialEq)]
pub struct LaneChange {
    side: LaneSlot,
    phase: ChangePhase,
    original: Option<LaneId>,
    target: Option<LaneId>,
    reason: Option<String>,
    /// Set on the tick an abort is decided, so that tick plans (and
    /// reports) the abort even when the ego is still near its lane.
    abort_started: bool,
    /// When the current spell of waiting for a gap began (s).
    waiting_since: Option<f64>,
}

/// How long a change waits at the normal speed before lining up with a
/// gap (s): a gap about to pass the check is not given up for another.
pub const SEEK_AFTER: f64 = 2.0;

impl LaneChange {
    /// A change towards `side` (Left or Right; Current means "no change").
    pub fn new(side: LaneSlot) -> Self {
        Self {
            side,
            phase: ChangePhase::Waiting,
            original: None,
            target: None,
            reason: None,
            abort_started: false,
            waiting_since: None,
        }
    }

    /// The phase.
    pub fn phase(&self) -> ChangePhase {
        self.phase
    }

    /// The lane the change started from (set once waiting began).
    pub fn original(&self) -> Option<LaneId> {
        self.original
    }

    /// The lane being changed to (set once a neighbour was seen).
    pub fn target(&self) -> Option<LaneId> {
        self.target
    }

    fn side_name(&self) -> &'static str {
        match self.side {
            LaneSlot::Left => "left",
            LaneSlot::Right => "right",
            LaneSlot::Current => "current",
        }
    }

    /// Plans one tick; `lane` is the ego's current lane.
    pub(crate) fn plan(
        &mut self,
        core: &mut Core,
        input: &PlanningInput<'_>,
        lane: LaneId,
        target_speed: Option<f64>,
    ) -> Plan {
        let mut info = PlanInfo::default();
        let target_v = speed_or(target_speed, f64::INFINITY);
        let headway = core.mpc.longitudinal_config().headway;
        // A phase change may need a re-plan in the same tick; the machine
        // cannot cycle more than Waiting → Changing → Aborting → Waiting.
        for _ in 0..4 {
            match self.phase {
                ChangePhase::Waiting => {
                    self.original = Some(lane);
                    let Some(view) = input
                        .scene
                        .lane(self.side)
                        .filter(|_| self.side != LaneSlot::Current)
                    else {
                        let note = format!("no {} lane", self.side_name());
                        return self.keep(core, input, lane, None, target_v, note, info);
                    };
                    self.target = Some(view.lane);
                    if let Err(why) = core.cfg.gap.screen(view, Strictness::Accept) {
                        return self.wait(core, input, lane, target_v, why, info);
                    }
                    let motion =
                        self.change_motion(core, input, view.lane, lane, target_v, &mut info);
                    let verdict = if motion.speed_solved {
                        core.cfg.gap.judge(&motion.speed.slacks, Strictness::Accept)
                    } else {
                        Err("gap check failed: longitudinal QP not solved".into())
                    };
                    match verdict {
                        Ok(()) => {
                            self.phase = ChangePhase::Changing;
                            self.waiting_since = None;
                            return finish(motion, PlannerStatus::Running, info);
                        }
                        Err(why) => return self.wait(core, input, lane, target_v, why, info),
                    }
                }
                ChangePhase::Changing => {
                    let (Some(original), Some(target)) = (self.original, self.target) else {
                        self.phase = ChangePhase::Waiting;
                        continue;
                    };
                    let target_path = core.path(input, target);
                    if !target_path.contains_lane(lane) {
                        // Not yet across the lane line: re-judge the gap.
                        let view = view_of(input, |l| target_path.contains_lane(l));
                        let screened = match view {
                            Some(v) => core.cfg.gap.screen(v, Strictness::Continue),
                            None => Err("target lane no longer beside the ego".into()),
                        };
                        if let Err(why) = screened {
                            self.abort(why);
                            continue;
                        }
                        let motion =
                            self.change_motion(core, input, target, original, target_v, &mut info);
                        if let Err(why) = core
                            .cfg
                            .gap
                            .judge(&motion.speed.slacks, Strictness::Continue)
                        {
                            self.abort(why);
                            continue;
                        }
                        return finish(motion, PlannerStatus::Running, info);
                    }
                    // Across: keep the target lane, corridor still both lanes.
                    let done = self.centred(core, input, &target_path);
                    if done {
                        self.phase = ChangePhase::Done;
                    }
                    let req = in_lane::keep_request(core, target_v, headway);
                    let extra = (!done).then_some(original);
                    let motion = in_lane::plan_in_lane(core, input, target, req, extra, &mut info);
                    let status = if done {
                        PlannerStatus::Done
                    } else {
                        PlannerStatus::Running
                    };
                    return finish(motion, status, info);
                }
                ChangePhase::Aborting => {
                    let (Some(original), Some(target)) = (self.original, self.target) else {
                        self.phase = ChangePhase::Waiting;
                        continue;
                    };
                    let original_path = core.path(input, original);
                    let fresh = std::mem::take(&mut self.abort_started);
                    if !fresh && self.centred(core, input, &original_path) {
                        self.phase = ChangePhase::Waiting;
                        continue;
                    }
                    let why = format!(
                        "aborting change: {}",
                        self.reason.clone().unwrap_or_default()
                    );
                    return self.keep(core, input, original, Some(target), target_v, why, info);
                }
                ChangePhase::Done => {
                    let req = in_lane::keep_request(core, target_v, headway);
                    let motion = in_lane::plan_in_lane(core, input, lane, req, None, &mut info);
                    return finish(motion, PlannerStatus::Done, info);
                }
            }
        }
        // Unreachable in practice; keep lane rather than panic.
        self.keep(
            core,
            input,
            lane,
            None,
            target_v,
            "lane change undecided".into(),
            info,
        )
    }

    fn abort(&mut self, why: String) {
        self.phase = ChangePhase::Aborting;
        self.reason = Some(why);
        self.abort_started = true;
    }

    /// Whether the box centre is within the done offset of `path`'s
    /// centerline with a small heading error.
    fn centred(&self, core: &Core, input: &PlanningInput<'_>, path: &ReferencePath) -> bool {
        let centre = input.observation.ego.center(input.vehicle);
        let f = path.to_frenet(&centre);
        f.d.abs() < core.cfg.change_done_offset
            && f.heading_error.abs() < core.cfg.change_done_heading
    }

    /// Waiting for a gap: keeps `lane`, status Blocked, at the speed that
    /// lines the ego up with the quickest workable gap in the target lane
    /// (see [`crate::gap_seeking`]), or at `target_v` when there is none.
    fn wait(
        &mut self,
        core: &mut Core,
        input: &PlanningInput<'_>,
        lane: LaneId,
        target_v: f64,
        why: String,
        info: PlanInfo,
    ) -> Plan {
        let now = input.observation.time;
        let since = *self.waiting_since.get_or_insert(now);
        let seek = if now - since >= SEEK_AFTER - 1e-9 {
            self.seek(core, input, lane, target_v)
        } else {
            None
        };
        match seek {
            Some(seek) => {
                let why = format!(
                    "{why}; lining up with the gap {} ({:+.1} m at {:.1} m/s)",
                    if seek.ds >= 0.0 { "ahead" } else { "behind" },
                    seek.ds,
                    seek.gap_speed
                );
                self.keep(core, input, lane, None, seek.speed, why, info)
            }
            None => self.keep(core, input, lane, None, target_v, why, info),
        }
    }

    /// The gap-seeking speed: the target lane's vehicles projected on the
    /// ego's lane as the scene graph does (same-direction agents whose
    /// offset lies in the neighbour's band, within its range).
    fn seek(
        &self,
        core: &Core,
        input: &PlanningInput<'_>,
        lane: LaneId,
        target_v: f64,
    ) -> Option<Seek> {
        let own = input.map.lane(lane);
        let neighbour = match self.side {
            LaneSlot::Left => own.left,
            LaneSlot::Right => own.right,
            LaneSlot::Current => None,
        }?;
        let other = input.map.lane(neighbour);
        let half_w = own.width / 2.0;
        let (lo, hi) = match self.side {
            LaneSlot::Left => (half_w, half_w + other.width),
            _ => (-(half_w + other.width), -half_w),
        };
        let centre = input.observation.ego.center(input.vehicle);
        let ego_s = own.to_frenet(&centre).s;
        let cars: Vec<LaneCar> = input
            .observation
            .agents
            .iter()
            .filter_map(|a| {
                let f = own.to_frenet(&a.pose);
                let along = f.heading_error.abs() <= std::f64::consts::FRAC_PI_2
                    && (f.s - ego_s).abs() <= point_sim::scene_graph::RANGE
                    && f.d > lo
                    && f.d <= hi;
                along.then(|| LaneCar {
                    s: f.s,
                    half_length: a.length / 2.0,
                    speed: a.v * f.heading_error.cos(),
                })
            })
            .collect();
        let lon = core.mpc.longitudinal_config();
        let lead = input
            .scene
            .current
            .as_ref()
            .and_then(|v| v.lead.as_ref())
            .map(|l| (l.gap, l.speed));
        let seek_input = SeekInput {
            ego_s,
            ego_speed: input.scene.ego.speed,
            ego_half_length: input.vehicle.length / 2.0,
            cap: target_v.min(own.speed_limit).min(other.speed_limit),
            min_gap: core.cfg.gap.min_front_gap.max(core.cfg.gap.min_rear_gap),
            row_gap: lon.min_gap,
            change_headway: lon.change_headway,
            lead,
            headway: lon.headway,
        };
        SeekConfig {
            accel: core.cfg.keep_rate,
            ..SeekConfig::default()
        }
        .seek(&seek_input, &cars)
    }

    /// Keeps `lane` (corridor joined with `extra` if given), status Blocked.
    #[allow(clippy::too_many_arguments)]
    fn keep(
        &self,
        core: &mut Core,
        input: &PlanningInput<'_>,
        lane: LaneId,
        extra: Option<LaneId>,
        target_v: f64,
        why: String,
        mut info: PlanInfo,
    ) -> Plan {
        info.note = Some(why);
        let headway = core.mpc.longitudinal_config().headway;
        let req = in_lane::keep_request(core, target_v, headway);
        let motion = in_lane::plan_in_lane(core, input, lane, req, extra, &mut info);
        finish(motion, PlannerStatus::Blocked, info)
    }

    /// The change itself: target-lane frame, both lanes' corridor, own-lane
    /// leader plus the target lane's front and rear gap rows.
    fn change_motion(
        &self,
        core: &mut Core,
        input: &PlanningInput<'_>,
        target: LaneId,
        original: LaneId,
        target_v: f64,
        info: &mut PlanInfo,
    ) -> Motion {
        let target_path = core.path(input, target);
        let original_path = core.path(input, original);
        let fs = core.mpc.initial_state(
            &target_path,
            &input.observation.ego,
            input.vehicle,
            input.observation.time,
        );
        let headway = core.mpc.longitudinal_config().headway;
        let mut req = in_lane::keep_request(core, target_v, headway);
        let own = view_of(input, |l| original_path.contains_lane(l));
        let tgt = view_of(input, |l| target_path.contains_lane(l));
        req.lead = own.and_then(|v| v.lead.as_ref()).map(forecast);
        req.front = tgt.and_then(|v| v.lead.as_ref()).map(forecast);
        req.rear = tgt.and_then(|v| v.rear.as_ref()).map(forecast);
        req.extra_cap = original_path
            .stretch_at(original_path.to_frenet(&input.observation.ego.pose).s)
            .speed_limit;
        let other = input.map.lane(original);
        let extra_lane = Some((
            target_path.offset_of(other, input.observation.ego.pose.position()),
            other.width,
        ));
        core.mpc.plan(
            &target_path,
            &fs,
            input.observation.time,
            &req,
            &LateralRequest {
                d_ref: 0.0,
                extra_lane,
            },
            input.vehicle,
            info,
        )
    }
}

fn finish(motion: Motion, status: PlannerStatus, info: PlanInfo) -> Plan {
    Plan {
        trajectory: motion.trajectory,
        status,
        info,
    }
}
