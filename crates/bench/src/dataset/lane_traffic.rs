//! The recorded traffic of a scenario as seen from one ego start lane: at
//! every 0.1 s step, which vehicles are in which lane and where they are
//! along the start lane, plus the start lane's expert. [`super::situations`]
//! derives its time-dependent facts from it (room to accelerate, the first
//! acceptable gap beside the ego).
//!
//! **Frame.** Positions are arc lengths `s` of box centres along the start
//! lane's centerline; lateral offsets `d` are measured from it (left
//! positive). The generated roads' lanes are parallel and equally wide, so
//! lane `ℓ` is centred at `d = (ℓ − e) · w` for start lane `e` and width `w`.
//! A vehicle *occupies* every lane its box reaches into by more than
//! [`OCCUPY_OVERLAP`] (two lanes while it changes lanes). Its rear and front
//! are `s ∓ length / 2`.
//!
//! **Gap acceptance** ([`LaneTraffic::gap_acceptable`]) is the rule the
//! compiled schedules start a lane change with (front gap ≥
//! [`GAP_FRONT`], rear gap ≥ [`GAP_REAR`], time to collision with a closing
//! rear vehicle > [`TTC_REAR`], here with the margin [`REAR_TTC_MARGIN`]:
//! the rear vehicle does not react to the ego in a log replay) plus what a
//! lane-change planner needs to commit: a closing front vehicle at least
//! [`FRONT_TTC`] away, and a speed plan over [`PLAN_SECONDS`] that keeps
//! constant-speed forecasts of the own lane's leader (at a time headway
//! ramped up to [`LEAD_HEADWAY`] over [`LEAD_HEADWAY_RAMP`]) and of the
//! target lane's front and rear vehicles (at [`CHANGE_HEADWAY`]) at least
//! [`PLAN_MIN_GAP`] away, with the speed between 0 and the limit, the
//! acceleration between −[`PLAN_MAX_BRAKE`] and [`PLAN_MAX_ACCEL`] and the
//! jerk within ±[`PLAN_MAX_JERK`] ([`plan_exists`]; the gap rows of the
//! point-planners longitudinal QP, tried with constant-jerk ramps to a few
//! accelerations).

use super::DatasetError;
use super::start::{instantiate, start_lane};
use point_sim::{DT, Pose, Scenario, Vec2};
use std::collections::BTreeSet;
use std::sync::Arc;

pub use point_schedule_dsl::compiler::{GAP_FRONT, GAP_REAR, TTC_REAR};

/// Lateral overlap a box needs with a lane to occupy it (m).
pub const OCCUPY_OVERLAP: f64 = 0.3;
/// Vehicles farther than this from the expert along the lane are dropped (m).
pub const VIEW_RANGE: f64 = 250.0;
/// Smallest time to collision with a closing front vehicle for a change (s).
pub const FRONT_TTC: f64 = 4.0;
/// Added to [`TTC_REAR`] for the rear vehicle of a change (s).
pub const REAR_TTC_MARGIN: f64 = 1.0;
/// Horizon of the speed plan a change needs (s).
pub const PLAN_SECONDS: f64 = 4.0;
/// Time headway to the own lane's leader in that plan (s) ...
pub const LEAD_HEADWAY: f64 = 1.5;
/// ... reached over this long (s).
pub const LEAD_HEADWAY_RAMP: f64 = 3.0;
/// Time headway to the target lane's vehicles in that plan (s).
pub const CHANGE_HEADWAY: f64 = 0.6;
/// Standstill gap in that plan (m).
pub const PLAN_MIN_GAP: f64 = 2.0;
/// Largest acceleration of that plan (m/s²; the planners allow 2).
pub const PLAN_MAX_ACCEL: f64 = 1.5;
/// Hardest braking of that plan (m/s²).
pub const PLAN_MAX_BRAKE: f64 = 4.0;
/// Largest jerk of that plan (m/s³).
pub const PLAN_MAX_JERK: f64 = 5.0;

/// One vehicle at one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Occupant {
    /// Index of the agent in the scenario's agent list.
    pub agent: u16,
    /// Lowest lane index (from the right) the box occupies.
    pub lane_lo: u8,
    /// Highest lane index the box occupies.
    pub lane_hi: u8,
    /// Rear bumper along the start lane (m).
    pub rear: f32,
    /// Front bumper along the start lane (m).
    pub front: f32,
    /// Speed (m/s).
    pub v: f32,
}

impl Occupant {
    /// Whether the box occupies `lane`.
    pub fn occupies(&self, lane: usize) -> bool {
        (self.lane_lo as usize..=self.lane_hi as usize).contains(&lane)
    }

    /// Box centre along the start lane (m).
    pub fn centre(&self) -> f64 {
        0.5 * (f64::from(self.rear) + f64::from(self.front))
    }
}

/// The ego's box at one step: centre and speed, for gap queries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EgoAt {
    /// Box centre along the start lane (m).
    pub s: f64,
    /// Speed (m/s).
    pub v: f64,
}

/// The traffic around one start lane of one scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct LaneTraffic {
    /// The start lane (from the right).
    pub lane: usize,
    /// Lanes across the road.
    pub lane_count: usize,
    /// Speed limit of the start lane (m/s).
    pub speed_limit: f64,
    /// Ego box length (m).
    pub ego_length: f64,
    /// Per step: the expert's box centre along the lane (m) and speed (m/s).
    pub expert: Vec<(f64, f64)>,
    /// Per step: the vehicles within [`VIEW_RANGE`] of the expert.
    pub steps: Vec<Vec<Occupant>>,
}

/// A start lane's centerline with a hinted local projection: much faster
/// than a global search when a point moves little between calls.
struct Frame {
    points: Vec<Vec2>,
    s: Vec<f64>,
}

impl Frame {
    fn new(points: &[Vec2]) -> Self {
        let mut s = Vec::with_capacity(points.len());
        let mut acc = 0.0;
        for (i, p) in points.iter().enumerate() {
            if i > 0 {
                acc += (*p - points[i - 1]).norm();
            }
            s.push(acc);
        }
        Self {
            points: points.to_vec(),
            s,
        }
    }

    fn segment_distance(&self, i: usize, p: Vec2) -> (f64, f64) {
        let n = self.points.len() - 1;
        let a = self.points[i];
        let ab = self.points[i + 1] - a;
        let mut t = (p - a).dot(&ab) / ab.norm_squared();
        if !((i == 0 && t < 0.0) || (i == n - 1 && t > 1.0)) {
            t = t.clamp(0.0, 1.0);
        }
        ((p - (a + ab * t)).norm_squared(), t)
    }

    /// `(s, d)` of `p`, starting the search at segment `*hint` and leaving
    /// the segment found there.
    fn project(&self, p: Vec2, hint: &mut usize) -> (f64, f64) {
        let n = self.points.len() - 1;
        let mut i = (*hint).min(n - 1);
        let mut best = self.segment_distance(i, p);
        loop {
            let mut moved = false;
            for j in [i.wrapping_sub(1), i + 1] {
                if j < n {
                    let c = self.segment_distance(j, p);
                    if c.0 < best.0 {
                        best = c;
                        i = j;
                        moved = true;
                        break;
                    }
                }
            }
            if !moved {
                break;
            }
        }
        *hint = i;
        let a = self.points[i];
        let ab = self.points[i + 1] - a;
        let t = best.1;
        let q = a + ab * t;
        let cross = ab.x * (p.y - a.y) - ab.y * (p.x - a.x);
        (self.s[i] + t * ab.norm(), (p - q).norm() * cross.signum())
    }
}

impl LaneTraffic {
    /// Extracts the traffic of start lane `lane` of `scenario`.
    pub fn extract(scenario: &Scenario, lane: usize) -> Result<Arc<LaneTraffic>, DatasetError> {
        let inst = instantiate(scenario, lane)?;
        let map = inst.build_map()?;
        let id = start_lane(&inst, &map, lane).ok_or_else(|| DatasetError::BadScenario {
            scenario: scenario.name.clone(),
            message: format!("map: no lane with index {lane}"),
        })?;
        let l = map.lane(id);
        let lane_count = map.lane_count(id);
        let width = l.width;
        let frame = Frame::new(l.centerline.points());
        let params = inst.ego.vehicle;
        let steps = inst.steps() as usize + 1;
        let expert_states = inst.expert.as_deref().unwrap_or(&[]);
        let mut hint = 0usize;
        let expert: Vec<(f64, f64)> = (0..steps)
            .map(|k| {
                let st = expert_states
                    .get(k)
                    .or(expert_states.last())
                    .copied()
                    .unwrap_or(point_sim::AgentState {
                        pose: inst.ego.initial.pose,
                        v: inst.ego.initial.v,
                    });
                let c = st.pose.advanced(params.rear_axle_to_center);
                (frame.project(c.position(), &mut hint).0, st.v)
            })
            .collect();
        let mut out: Vec<Vec<Occupant>> = vec![Vec::new(); steps];
        for (index, a) in inst.agents.iter().enumerate() {
            let mut hint = 0usize;
            let reach = 0.5 * (width + a.width) - OCCUPY_OVERLAP;
            for (k, row) in out.iter_mut().enumerate() {
                let Some(st) = a.recording.at(k as u32) else {
                    continue;
                };
                let pose = Pose::new(st.pose.x, st.pose.y, st.pose.heading);
                let (s, d) = frame.project(pose.position(), &mut hint);
                if (s - expert[k].0).abs() > VIEW_RANGE {
                    continue;
                }
                // Lanes whose centre lies within `reach` of the box centre.
                let rel = d / width;
                let lo = ((d - reach) / width).ceil();
                let hi = ((d + reach) / width).floor();
                let (lo, hi) = if lo <= hi {
                    (lo, hi)
                } else {
                    (rel.round(), rel.round())
                };
                let lo = lane as f64 + lo;
                let hi = lane as f64 + hi;
                if hi < 0.0 || lo > (lane_count - 1) as f64 {
                    continue;
                }
                let lo = lo.max(0.0) as u8;
                let hi = hi.min((lane_count - 1) as f64) as u8;
                row.push(Occupant {
                    agent: index as u16,
                    lane_lo: lo,
                    lane_hi: hi,
                    rear: (s - a.length / 2.0) as f32,
                    front: (s + a.length / 2.0) as f32,
                    v: st.v as f32,
                });
            }
        }
        Ok(Arc::new(LaneTraffic {
            lane,
            lane_count,
            speed_limit: l.speed_limit,
            ego_length: params.length,
            expert,
            steps: out,
        }))
    }

    /// Steps recorded (duration / 0.1 s + 1).
    pub fn len(&self) -> usize {
        self.steps.len()
    }

    /// Whether nothing is recorded.
    pub fn is_empty(&self) -> bool {
        self.steps.is_empty()
    }

    /// The vehicles at step `k` (the last step's beyond the log).
    pub fn at(&self, k: usize) -> &[Occupant] {
        self.steps
            .get(k)
            .or(self.steps.last())
            .map_or(&[], Vec::as_slice)
    }

    /// The nearest vehicle in `lane` whose centre is ahead of (at or
    /// behind) the ego centre `s` at step `k`: `(front, rear)`.
    pub fn neighbours(
        &self,
        k: usize,
        lane: usize,
        s: f64,
    ) -> (Option<Occupant>, Option<Occupant>) {
        let mut front: Option<Occupant> = None;
        let mut rear: Option<Occupant> = None;
        for o in self.at(k).iter().filter(|o| o.occupies(lane)) {
            if o.centre() >= s {
                if front.is_none_or(|f| o.rear < f.rear) {
                    front = Some(*o);
                }
            } else if rear.is_none_or(|r| o.front > r.front) {
                rear = Some(*o);
            }
        }
        (front, rear)
    }

    /// The nearest vehicle ahead of the ego with its box centre at `s` in
    /// any of `lanes` at step `k`, as (bumper gap from the ego's front,
    /// speed), ignoring the agents `behind` (those that came from behind in
    /// the ego's lane: a log replay does not react to the ego, so they may
    /// run into it).
    pub fn leader(
        &self,
        k: usize,
        lanes: &[usize],
        s: f64,
        behind: &BTreeSet<u16>,
    ) -> Option<(f64, f64)> {
        let front = s + self.ego_length / 2.0;
        self.at(k)
            .iter()
            .filter(|o| {
                lanes.iter().any(|&l| o.occupies(l))
                    && o.centre() >= s
                    && !behind.contains(&o.agent)
            })
            .map(|o| (f64::from(o.rear) - front, f64::from(o.v)))
            .min_by(|a, b| a.0.total_cmp(&b.0))
    }

    /// Updates `behind`, the agents that are or were behind the ego's centre
    /// `s` in `lanes` at step `k` and have not left those lanes since.
    pub fn update_behind(&self, k: usize, lanes: &[usize], s: f64, behind: &mut BTreeSet<u16>) {
        for o in self.at(k) {
            if lanes.iter().any(|&l| o.occupies(l)) {
                if o.centre() < s {
                    behind.insert(o.agent);
                }
            } else {
                behind.remove(&o.agent);
            }
        }
    }

    /// Whether the ego at `ego`, in lane `from`, may start a change into
    /// `lane` at step `k` (module docs); `behind` as for [`Self::leader`].
    pub fn gap_acceptable(
        &self,
        k: usize,
        from: usize,
        lane: usize,
        ego: EgoAt,
        behind: &BTreeSet<u16>,
    ) -> bool {
        if lane >= self.lane_count {
            return false;
        }
        let half = self.ego_length / 2.0;
        let (front, rear) = self.neighbours(k, lane, ego.s);
        let front = front.map(|f| (f64::from(f.rear) - (ego.s + half), f64::from(f.v)));
        let rear = rear.map(|r| ((ego.s - half) - f64::from(r.front), f64::from(r.v)));
        let front_ok = front.is_none_or(|(gap, v)| {
            let closing = ego.v - v;
            gap >= GAP_FRONT && (closing <= 0.0 || gap / closing >= FRONT_TTC)
        });
        let rear_ok = rear.is_none_or(|(gap, v)| {
            let closing = v - ego.v;
            gap >= GAP_REAR && (closing <= 0.0 || gap / closing > TTC_REAR + REAR_TTC_MARGIN)
        });
        front_ok && rear_ok && self.plan_ok(k, from, lane, ego, behind)
    }

    /// Whether a speed plan keeps the ego at `ego` clear of its leader in
    /// `from` and of the front and rear vehicles of `lane` at step `k`
    /// ([`plan_exists`]): what a planner needs to start a change into `lane`
    /// and to go on with it until it has crossed into it.
    pub fn plan_ok(
        &self,
        k: usize,
        from: usize,
        lane: usize,
        ego: EgoAt,
        behind: &BTreeSet<u16>,
    ) -> bool {
        let half = self.ego_length / 2.0;
        let (front, rear) = self.neighbours(k, lane, ego.s);
        let front = front.map(|f| (f64::from(f.rear) - (ego.s + half), f64::from(f.v)));
        let rear = rear.map(|r| ((ego.s - half) - f64::from(r.front), f64::from(r.v)));
        plan_exists(
            ego.v,
            self.speed_limit,
            self.leader(k, &[from], ego.s, behind),
            front,
            rear,
        )
    }
}

/// Whether a speed plan from speed `v0` keeps the forecasts of the own
/// lane's `lead`, the target lane's `front` and `rear` vehicles (each as
/// bumper gap now and speed) at their gaps (module docs). The plans tried
/// ramp the acceleration from 0 at the largest jerk to a constant value.
pub fn plan_exists(
    v0: f64,
    limit: f64,
    lead: Option<(f64, f64)>,
    front: Option<(f64, f64)>,
    rear: Option<(f64, f64)>,
) -> bool {
    const TRIES: [f64; 8] = [1.5, 1.0, 0.5, 0.0, -1.0, -2.0, -3.0, -4.0];
    let steps = (PLAN_SECONDS / DT).round() as usize;
    TRIES.iter().any(|&target| {
        let target = target.clamp(-PLAN_MAX_BRAKE, PLAN_MAX_ACCEL);
        let (mut s, mut v, mut a) = (0.0, v0, 0.0f64);
        (1..=steps).all(|k| {
            let t = k as f64 * DT;
            a += (target - a).clamp(-PLAN_MAX_JERK * DT, PLAN_MAX_JERK * DT);
            let v1 = (v + a * DT).clamp(0.0, limit.max(v0));
            s += 0.5 * (v + v1) * DT;
            v = v1;
            let lead_ok = lead.is_none_or(|(g, vl)| {
                let tau = LEAD_HEADWAY * (t / LEAD_HEADWAY_RAMP).min(1.0);
                s + tau * v <= g + vl * t - PLAN_MIN_GAP
            });
            let front_ok =
                front.is_none_or(|(g, vf)| s + CHANGE_HEADWAY * v <= g + vf * t - PLAN_MIN_GAP);
            let rear_ok =
                rear.is_none_or(|(g, vr)| -s <= g - vr * t - PLAN_MIN_GAP - CHANGE_HEADWAY * vr);
            lead_ok && front_ok && rear_ok
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn traffic(steps: Vec<Vec<Occupant>>) -> LaneTraffic {
        LaneTraffic {
            lane: 0,
            lane_count: 2,
            speed_limit: 20.0,
            ego_length: 5.0,
            expert: vec![(0.0, 15.0); steps.len()],
            steps,
        }
    }

    fn car(lane: u8, centre: f32, v: f32) -> Occupant {
        Occupant {
            agent: (centre.abs() * 10.0) as u16,
            lane_lo: lane,
            lane_hi: lane,
            rear: centre - 2.5,
            front: centre + 2.5,
            v,
        }
    }

    #[test]
    fn projection_follows_a_bent_line() {
        // An L-shaped line: 100 m east, then 100 m north.
        let f = Frame::new(&[
            Vec2::new(0.0, 0.0),
            Vec2::new(100.0, 0.0),
            Vec2::new(100.0, 100.0),
        ]);
        let mut hint = 0;
        let (s, d) = f.project(Vec2::new(40.0, 2.0), &mut hint);
        assert!((s - 40.0).abs() < 1e-12 && (d - 2.0).abs() < 1e-12);
        // Walks on to the second segment; west of it is its left side.
        let (s, d) = f.project(Vec2::new(97.0, 60.0), &mut hint);
        assert_eq!(hint, 1);
        assert!(
            (s - 160.0).abs() < 1e-12 && (d - 3.0).abs() < 1e-12,
            "{s} {d}"
        );
    }

    #[test]
    fn gaps_follow_the_schedule_rule() {
        // Ego centre at 0 (bumpers ±2.5), 15 m/s, changing into lane 1.
        let ego = EgoAt { s: 0.0, v: 15.0 };
        let none = BTreeSet::new();
        // Front car with its rear 15 m ahead of the ego's front, same speed;
        // rear car with its front 12 m behind the ego's rear: accepted.
        let t = traffic(vec![vec![car(1, 20.0, 15.0), car(1, -17.0, 15.0)]]);
        assert!(t.gap_acceptable(0, 0, 1, ego, &none));
        // One metre less in front: rejected.
        let t = traffic(vec![vec![car(1, 19.0, 15.0), car(1, -17.0, 15.0)]]);
        assert!(!t.gap_acceptable(0, 0, 1, ego, &none));
        // The schedule's 10 m behind is not enough at 15 m/s: the rear
        // vehicle's headway row needs 2 m + 0.6 s · 15 m/s = 11 m.
        let t = traffic(vec![vec![car(1, 20.0, 15.0), car(1, -15.0, 15.0)]]);
        assert!(!t.gap_acceptable(0, 0, 1, ego, &none));
        // Rear car 30 m back closing at 6 m/s: TTC 5 s is not > 5 s.
        let t = traffic(vec![vec![car(1, -35.0, 21.0)]]);
        assert!(!t.gap_acceptable(0, 0, 1, ego, &none));
        // At 5.5 m/s the TTC is 5.45 s, but no plan keeps it 2 m + 0.6 s
        // behind over 4 s: the ego would have to gain 5.5 m/s · 4 s − 30 m
        // + 14.3 m = 6.3 m, and with an own-lane leader 20 m ahead at
        // 15 m/s it cannot.
        let t = traffic(vec![vec![car(1, -35.0, 20.5), car(0, 22.5, 15.0)]]);
        assert!(!t.gap_acceptable(0, 0, 1, ego, &none));
        // Without that leader it can (the limit is 20 m/s).
        let t = traffic(vec![vec![car(1, -35.0, 20.5)]]);
        assert!(t.gap_acceptable(0, 0, 1, ego, &none));
        // Front car 20 m ahead (bumper gap 15 m) but 4 m/s slower: TTC 3.75 s.
        let t = traffic(vec![vec![car(1, 20.0, 11.0)]]);
        assert!(!t.gap_acceptable(0, 0, 1, ego, &none));
        // A car alongside always blocks; cars in the ego lane do not count.
        let t = traffic(vec![vec![car(1, 1.0, 15.0), car(0, 8.0, 15.0)]]);
        assert!(!t.gap_acceptable(0, 0, 1, ego, &none));
        assert!(
            !t.gap_acceptable(0, 0, 2, ego, &none),
            "no lane 2 on a 2-lane road"
        );
        // A car changing lanes occupies both.
        let mut c = car(0, 8.0, 15.0);
        c.lane_hi = 1;
        let t = traffic(vec![vec![c]]);
        assert!(!t.gap_acceptable(0, 0, 1, ego, &none));
        assert_eq!(t.leader(0, &[1], 0.0, &BTreeSet::new()), Some((3.0, 15.0)));
        // Once it has been behind the ego in its lane, it is never a leader.
        let mut behind = BTreeSet::new();
        let back = car(0, -4.0, 20.0);
        let ahead = Occupant {
            agent: back.agent,
            ..car(0, 1.0, 20.0)
        };
        let t = traffic(vec![vec![back], vec![ahead]]);
        t.update_behind(0, &[0], 0.0, &mut behind);
        assert!(behind.contains(&back.agent));
        assert_eq!(t.leader(1, &[0], 0.0, &behind), None);
        assert!(t.leader(1, &[0], 0.0, &BTreeSet::new()).is_some());
    }
}
