//! `no_ego_at_fault_collisions`, after nuPlan's
//! `EgoAtFaultCollisionStatistics`.
//!
//! A collision is the ego's box intersecting a track's box (touching
//! counts). Each track counts once, at the first step it touches the ego;
//! later overlaps with it are ignored. The collision is classified, in this
//! order:
//!
//! 1. **stopped ego**: ego speed ≤ 0.05 m/s;
//! 2. **stopped track**: a static object, or a track at ≤ 0.05 m/s
//!    (nuPlan's `is_track_stopped`, `stopped_speed_threshhold = 5e-02`);
//! 3. **active rear**: the track is behind, i.e. the angle between the ego's
//!    heading and the vector from the rear axle to the track's centre
//!    exceeds 150°;
//! 4. **active front**: the ego's front bumper (the segment from its
//!    front-left to its front-right corner) intersects the track's box;
//! 5. **active lateral**: anything else.
//!
//! Front and stopped-track collisions are at fault; a lateral one is at
//! fault when the ego is not in one lane at that step (see
//! [`LaneOccupancy`]). The score multiplies nuPlan's per-category scores
//! `max(0, 1 − n / (allowed + 1))`, with no collision allowed with vehicles
//! (cars and trucks) or vulnerable road users (cyclists and pedestrians)
//! and one with static objects: one at-fault object collision gives 0.5,
//! two give 0, and one with a vehicle or a pedestrian gives 0.

use super::lane_occupancy::LaneOccupancy;
use crate::agent::{AgentKind, TrackedAgent};
use crate::ego::EgoState;
use crate::geometry::{OrientedBox, Vec2};
use crate::simulation::History;
use serde::{Deserialize, Serialize};

/// Ego speed at or below which a collision is a stopped-ego one (m/s):
/// nuPlan's `_get_collision_type`, `stopped_speed_threshold = 5e-02`.
pub const EGO_STOPPED_SPEED: f64 = 0.05;
/// Track speed at or below which a track is stopped (m/s): nuPlan's
/// `is_track_stopped` default, `stopped_speed_threshhold = 5e-02`. (The TTC
/// metric's own stopped-ego threshold is ten times smaller.)
pub const TRACK_STOPPED_SPEED: f64 = 0.05;
/// Angle from the ego's heading beyond which a track is behind (rad): 150°.
pub const BEHIND_ANGLE: f64 = 150.0 * std::f64::consts::PI / 180.0;

/// How a collision happened, as nuPlan's `CollisionType`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CollisionType {
    /// The ego was (nearly) standing still.
    StoppedEgo,
    /// The track was a static object or (nearly) standing still.
    StoppedTrack,
    /// Both moving, the track's front touching the ego's front bumper.
    ActiveFront,
    /// Both moving, the track behind the ego (it ran into the ego).
    ActiveRear,
    /// Both moving, side contact.
    ActiveLateral,
}

/// The category a track is scored in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrackCategory {
    /// Cars and trucks.
    Vehicle,
    /// Pedestrians and cyclists.
    VulnerableRoadUser,
    /// Static objects.
    Object,
}

impl TrackCategory {
    /// The category of an agent kind.
    pub fn of(kind: AgentKind) -> Self {
        if kind.is_vehicle() {
            TrackCategory::Vehicle
        } else if kind.is_vulnerable() {
            TrackCategory::VulnerableRoadUser
        } else {
            TrackCategory::Object
        }
    }

    /// At-fault collisions tolerated before the category's score reaches 0
    /// is this number plus one (nuPlan's `max_violation_threshold_*`).
    pub fn allowed(self) -> usize {
        match self {
            TrackCategory::Object => 1,
            _ => 0,
        }
    }
}

/// One collision: the first step a track touched the ego.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CollisionEvent {
    /// Step index of the observation.
    pub step: u32,
    /// Simulation time (s).
    pub time: f64,
    /// Track id.
    pub track_id: u32,
    /// The track's kind.
    pub kind: AgentKind,
    /// How it happened.
    pub collision_type: CollisionType,
    /// Whether the ego is at fault.
    pub at_fault: bool,
    /// nuPlan's collision energy: the ego's loss of speed for equal masses,
    /// `½·|v_ego − v_track|` (m/s).
    pub ego_delta_v: f64,
}

/// The metric's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CollisionReport {
    /// Score in [0, 1].
    pub score: f64,
    /// Every collision, at fault or not, in step order.
    pub events: Vec<CollisionEvent>,
    /// At-fault collisions with vehicles.
    pub at_fault_vehicles: usize,
    /// At-fault collisions with pedestrians and cyclists.
    pub at_fault_vulnerable: usize,
    /// At-fault collisions with static objects.
    pub at_fault_objects: usize,
}

impl CollisionReport {
    /// Number of at-fault collisions.
    pub fn at_fault_count(&self) -> usize {
        self.at_fault_vehicles + self.at_fault_vulnerable + self.at_fault_objects
    }

    /// Whether there was no at-fault collision.
    pub fn no_at_fault_collision(&self) -> bool {
        self.at_fault_count() == 0
    }
}

/// The per-category score `max(0, 1 − n / (allowed + 1))`.
pub fn category_score(category: TrackCategory, n: usize) -> f64 {
    (1.0 - n as f64 / (category.allowed() + 1) as f64).max(0.0)
}

/// Finds and classifies the collisions of a run and scores them.
pub fn no_ego_at_fault_collisions(history: &History, occupancy: &LaneOccupancy) -> CollisionReport {
    let params = &history.vehicle;
    let mut collided: Vec<u32> = Vec::new();
    let mut events = Vec::new();
    for (k, obs) in history.observations.iter().enumerate() {
        let ego_box = obs.ego.bounding_box(params);
        for agent in &obs.agents {
            if collided.contains(&agent.id) || !ego_box.intersects(&agent.bounding_box()) {
                continue;
            }
            collided.push(agent.id);
            let collision_type = collision_type(
                &obs.ego,
                &ego_box,
                agent.kind,
                agent.v,
                &agent.bounding_box(),
            );
            let at_fault = collision_type.at_fault(occupancy.in_one_lane(k));
            events.push(CollisionEvent {
                step: obs.step,
                time: obs.time,
                track_id: agent.id,
                kind: agent.kind,
                collision_type,
                at_fault,
                ego_delta_v: ego_delta_v(&obs.ego, agent),
            });
        }
    }
    let count = |c: TrackCategory| {
        events
            .iter()
            .filter(|e| e.at_fault && TrackCategory::of(e.kind) == c)
            .count()
    };
    let at_fault_vehicles = count(TrackCategory::Vehicle);
    let at_fault_vulnerable = count(TrackCategory::VulnerableRoadUser);
    let at_fault_objects = count(TrackCategory::Object);
    let score = category_score(TrackCategory::Vehicle, at_fault_vehicles)
        * category_score(TrackCategory::VulnerableRoadUser, at_fault_vulnerable)
        * category_score(TrackCategory::Object, at_fault_objects);
    CollisionReport {
        score,
        events,
        at_fault_vehicles,
        at_fault_vulnerable,
        at_fault_objects,
    }
}

impl CollisionType {
    /// Whether a collision of this type is the ego's fault: front and
    /// stopped-track ones always, a lateral one when the ego is not in one
    /// lane (`ego_in_one_lane`), a rear or stopped-ego one never.
    pub fn at_fault(self, ego_in_one_lane: bool) -> bool {
        match self {
            CollisionType::ActiveFront | CollisionType::StoppedTrack => true,
            CollisionType::ActiveLateral => !ego_in_one_lane,
            CollisionType::StoppedEgo | CollisionType::ActiveRear => false,
        }
    }
}

/// nuPlan's `_get_collision_type` of a contact between the ego (`ego`, its
/// box `ego_box`) and a track of `kind` moving at `track_speed` with box
/// `track_box` (its centre the track's position).
pub fn collision_type(
    ego: &EgoState,
    ego_box: &OrientedBox,
    kind: AgentKind,
    track_speed: f64,
    track_box: &OrientedBox,
) -> CollisionType {
    if ego.v.abs() <= EGO_STOPPED_SPEED {
        CollisionType::StoppedEgo
    } else if kind == AgentKind::StaticObject || track_speed.abs() <= TRACK_STOPPED_SPEED {
        CollisionType::StoppedTrack
    } else if relative_angle(&ego.pose, track_box.center.position()) > BEHIND_ANGLE {
        CollisionType::ActiveRear
    } else {
        let c = ego_box.corners();
        if segment_intersects_box(c[0], c[3], track_box) {
            CollisionType::ActiveFront
        } else {
            CollisionType::ActiveLateral
        }
    }
}

/// The angle (rad, in [0, π]) between a pose's heading and the vector from
/// it to `p`; 0 when `p` is at the pose.
pub fn relative_angle(from: &crate::geometry::Pose, p: Vec2) -> f64 {
    let v = p - from.position();
    let n = v.norm();
    if n < 1e-12 {
        return 0.0;
    }
    (from.forward().dot(&v) / n).clamp(-1.0, 1.0).acos()
}

/// Whether the segment `a`–`b` touches the box (Liang–Barsky clipping in
/// the box frame).
pub fn segment_intersects_box(a: Vec2, b: Vec2, bx: &OrientedBox) -> bool {
    let c = bx.center.position();
    let (f, l) = (bx.center.forward(), bx.center.left());
    let local = |p: Vec2| Vec2::new((p - c).dot(&f), (p - c).dot(&l));
    let (p0, p1) = (local(a), local(b));
    let d = p1 - p0;
    let (hx, hy) = (bx.length / 2.0, bx.width / 2.0);
    let mut t0: f64 = 0.0;
    let mut t1: f64 = 1.0;
    for (p, q) in [
        (-d.x, p0.x + hx),
        (d.x, hx - p0.x),
        (-d.y, p0.y + hy),
        (d.y, hy - p0.y),
    ] {
        let q = q + 1e-12;
        if p.abs() < 1e-15 {
            if q < 0.0 {
                return false;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

/// nuPlan's `ego_delta_v_collision` with equal masses (static objects have
/// no speed).
fn ego_delta_v(ego: &EgoState, track: &TrackedAgent) -> f64 {
    let vt = if track.kind == AgentKind::StaticObject {
        0.0
    } else {
        track.v.abs()
    };
    let ve = ego.v.abs();
    let cos = (ego.pose.heading - track.pose.heading).cos();
    0.5 * (ve * ve + vt * vt - 2.0 * ve * vt * cos).max(0.0).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose;

    #[test]
    fn front_bumper_segment_test() {
        let b = OrientedBox::new(Pose::new(0.0, 0.0, 0.0), 4.0, 2.0);
        // Crossing the box.
        assert!(segment_intersects_box(
            Vec2::new(-3.0, 0.5),
            Vec2::new(3.0, 0.5),
            &b
        ));
        // Inside entirely.
        assert!(segment_intersects_box(
            Vec2::new(0.0, 0.0),
            Vec2::new(0.5, 0.5),
            &b
        ));
        // Touching the front face counts.
        assert!(segment_intersects_box(
            Vec2::new(2.0, -3.0),
            Vec2::new(2.0, 3.0),
            &b
        ));
        // Just beyond it does not.
        assert!(!segment_intersects_box(
            Vec2::new(2.01, -3.0),
            Vec2::new(2.01, 3.0),
            &b
        ));
        // Rotated box: a 4x2 box turned 90° spans x in [-1, 1].
        let r = OrientedBox::new(Pose::new(0.0, 0.0, std::f64::consts::FRAC_PI_2), 4.0, 2.0);
        assert!(!segment_intersects_box(
            Vec2::new(1.1, -5.0),
            Vec2::new(1.1, 5.0),
            &r
        ));
        assert!(segment_intersects_box(
            Vec2::new(0.9, -5.0),
            Vec2::new(0.9, 5.0),
            &r
        ));
    }

    #[test]
    fn relative_angles() {
        let p = Pose::new(0.0, 0.0, 0.0);
        assert!(relative_angle(&p, Vec2::new(5.0, 0.0)).abs() < 1e-12);
        assert!((relative_angle(&p, Vec2::new(-5.0, 0.0)) - std::f64::consts::PI).abs() < 1e-12);
        assert!(
            (relative_angle(&p, Vec2::new(0.0, -2.0)) - std::f64::consts::FRAC_PI_2).abs() < 1e-12
        );
        assert_eq!(relative_angle(&p, Vec2::new(0.0, 0.0)), 0.0);
    }

    #[test]
    fn category_scores_follow_nuplan_thresholds() {
        assert_eq!(category_score(TrackCategory::Vehicle, 0), 1.0);
        assert_eq!(category_score(TrackCategory::Vehicle, 1), 0.0);
        assert_eq!(category_score(TrackCategory::VulnerableRoadUser, 1), 0.0);
        assert_eq!(category_score(TrackCategory::Object, 1), 0.5);
        assert_eq!(category_score(TrackCategory::Object, 2), 0.0);
        assert_eq!(category_score(TrackCategory::Object, 3), 0.0);
        assert_eq!(TrackCategory::of(AgentKind::Truck), TrackCategory::Vehicle);
        assert_eq!(
            TrackCategory::of(AgentKind::Cyclist),
            TrackCategory::VulnerableRoadUser
        );
    }
}
