//! Evaluation of quantities and predicates on one scene-graph snapshot.
//!
//! Undefined quantities (a vehicle that is not there, a lane that does not
//! exist, an unknown point of interest) evaluate to `None`, and any
//! comparison involving them is false. Gaps are +inf when the lane exists
//! but holds no vehicle; `ttc` and `headway` are +inf when the vehicle is
//! absent, not closing, or the follower is stopped.

use crate::ast::*;
use crate::syntax::printer;
use point_sim::SceneGraph;
use point_sim::behaviour::PlannerStatus;
use point_sim::scene_graph::{Side, VehicleRelation};
use serde::Serialize;

/// A vehicle captured when a step started.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Captured {
    /// The capture's name.
    pub name: String,
    /// The slot it was captured from.
    pub slot: VehicleSlot,
    /// Its track id; `None` when the slot was empty.
    pub id: Option<u32>,
}

/// One atom's value at a firing, for the trace.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AtomValue {
    /// The atom in text syntax.
    pub atom: String,
    /// Left-hand value of a comparison (`None` when undefined).
    pub lhs: Option<f64>,
    /// Right-hand value of a comparison.
    pub rhs: Option<f64>,
    /// Its truth value.
    pub value: bool,
}

/// Everything a predicate can read at one tick.
#[derive(Debug, Clone, Copy)]
pub struct Env<'a> {
    /// The snapshot.
    pub scene: &'a SceneGraph,
    /// Seconds since the phase started.
    pub elapsed: f64,
    /// Metres driven since the phase started.
    pub traveled: f64,
    /// Ego lane index when the phase started.
    pub start_lane: Option<usize>,
    /// Lane delta of the running planner (+1 left, -1 right, 0).
    pub lane_delta: i64,
    /// Vehicles captured at step start.
    pub captures: &'a [Captured],
    /// The running planner's status from the previous tick; `None` on the
    /// tick it starts.
    pub status: Option<PlannerStatus>,
}

impl<'a> Env<'a> {
    /// An environment with zero clocks, no captures and no status.
    pub fn at(scene: &'a SceneGraph) -> Env<'a> {
        Env {
            scene,
            elapsed: 0.0,
            traveled: 0.0,
            start_lane: scene.lane_index(),
            lane_delta: 0,
            captures: &[],
            status: None,
        }
    }

    fn vehicle(&self, v: &VehicleRef) -> Option<(&'a VehicleRelation, Side)> {
        match v {
            VehicleRef::Captured { name } => {
                let id = self.captures.iter().find(|c| &c.name == name)?.id?;
                VehicleSlot::ALL.into_iter().find_map(|slot| {
                    let (lane, side) = slot.place();
                    self.scene
                        .vehicle(lane, side)
                        .filter(|r| r.id == id)
                        .map(|r| (r, side))
                })
            }
            other => {
                let (lane, side) = other.slot()?.place();
                self.scene.vehicle(lane, side).map(|r| (r, side))
            }
        }
    }

    /// The value of a quantity, `None` when undefined.
    pub fn quantity(&self, q: &Quantity) -> Option<f64> {
        let s = self.scene;
        match q {
            Quantity::Speed => Some(s.ego.speed),
            Quantity::Accel => Some(s.ego.accel),
            Quantity::SpeedLimit => Some(s.speed_limit),
            Quantity::Gap { lane, side } => s.lane(lane.slot()).map(|l| l.gap(side.side())),
            Quantity::RelSpeed { vehicle } => self.vehicle(vehicle).map(|(r, _)| r.rel_speed),
            Quantity::Ttc { vehicle } => Some(
                self.vehicle(vehicle)
                    .and_then(|(r, _)| r.ttc)
                    .unwrap_or(f64::INFINITY),
            ),
            Quantity::Headway { vehicle } => Some(
                self.vehicle(vehicle)
                    .and_then(|(r, _)| r.headway)
                    .unwrap_or(f64::INFINITY),
            ),
            Quantity::AheadOf { vehicle } => self.vehicle(vehicle).map(|(r, side)| match side {
                Side::Front => -r.gap,
                Side::Rear => r.gap,
            }),
            Quantity::LaneIndex => s.lane_index().map(|i| i as f64),
            Quantity::LaneCount => Some(s.lane_count as f64),
            Quantity::DistTo { poi } => s.dist_to(poi),
            Quantity::Elapsed => Some(self.elapsed),
            Quantity::Traveled => Some(self.traveled),
            Quantity::Const { value, .. } => Some(*value),
        }
    }

    fn lane_is(&self, target: Option<i64>) -> bool {
        match (self.scene.lane_index(), target) {
            (Some(l), Some(t)) => l as i64 == t,
            _ => false,
        }
    }

    /// Whether the predicate holds.
    pub fn holds(&self, p: &Predicate) -> bool {
        let s = self.scene;
        match p {
            Predicate::All { args } => args.iter().all(|a| self.holds(a)),
            Predicate::Any { args } => args.iter().any(|a| self.holds(a)),
            Predicate::Not { arg } => !self.holds(arg),
            Predicate::Compare { cmp, lhs, rhs } => {
                match (self.quantity(lhs), self.quantity(rhs)) {
                    (Some(a), Some(b)) => cmp.apply(a, b),
                    _ => false,
                }
            }
            Predicate::LaneExists { side } => match side {
                Neighbour::Left => s.left.is_some(),
                Neighbour::Right => s.right.is_some(),
            },
            Predicate::IsRightmost => s.lane_index() == Some(0),
            Predicate::IsLeftmost => s.lane_index().is_some_and(|l| l + 1 == s.lane_count),
            Predicate::InLane { lane } => match lane {
                LaneRef::Target => {
                    self.lane_is(self.start_lane.map(|l| l as i64 + self.lane_delta))
                }
                LaneRef::Start => self.lane_is(self.start_lane.map(|l| l as i64)),
                LaneRef::Index { index } => self.lane_is(Some(*index as i64)),
            },
            Predicate::PlannerIs { status } => self.status == Some(*status),
        }
    }

    /// The values of the predicate's atoms, in reading order.
    pub fn explain(&self, p: &Predicate) -> Vec<AtomValue> {
        let mut out = Vec::new();
        self.explain_into(p, &mut out);
        out
    }

    fn explain_into(&self, p: &Predicate, out: &mut Vec<AtomValue>) {
        match p {
            Predicate::All { args } | Predicate::Any { args } => {
                args.iter().for_each(|a| self.explain_into(a, out))
            }
            Predicate::Not { arg } => self.explain_into(arg, out),
            Predicate::Compare { lhs, rhs, .. } => out.push(AtomValue {
                atom: printer::predicate(p),
                lhs: self.quantity(lhs),
                rhs: self.quantity(rhs),
                value: self.holds(p),
            }),
            _ => out.push(AtomValue {
                atom: printer::predicate(p),
                lhs: None,
                rhs: None,
                value: self.holds(p),
            }),
        }
    }
}
