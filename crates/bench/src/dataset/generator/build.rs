//! The scenario under construction: the road, its reference line and
//! the vehicles placed on it so far.

use crate::dataset::road::round3;
use crate::dataset::traffic::{Driver, Road, Script, Vehicle};
use point_sim::AgentKind;
use point_sim::polyline::Polyline;

use super::layout::*;
use super::recipe::*;

pub(super) struct Build {
    pub(super) road: Road,
    pub(super) reference: Polyline,
    pub(super) placed: Vec<Placed>,
    /// Per lane, reference-s intervals ordinary traffic must not overlap.
    pub(super) blocked: Vec<Vec<(f64, f64)>>,
}

impl Build {
    /// Reference arc length per physical metre on `lane` at the start.
    pub(super) fn per_metre(&self, lane: usize) -> f64 {
        1.0 / (1.0 - self.road.curvature.kappa_at(START_S) * self.road.lane_offset(lane))
    }

    /// Reference s of a point `dx` physical metres from the ego's rear axle
    /// along `lane`.
    pub(super) fn at(&self, lane: usize, dx: f64) -> f64 {
        START_S + dx * self.per_metre(lane)
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn add(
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
    pub(super) fn add_scripted(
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

pub(super) fn round_driver(d: Driver) -> Driver {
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
