//! Gap acceptance for lane changes.
//!
//! A gap in the target lane is accepted when both of these hold:
//!
//! 1. **Screening** on the scene graph's figures: the front and rear
//!    vehicles' bumper-to-bumper gaps are at least the minimum gaps (a car
//!    alongside has a negative gap and always fails), and where a vehicle
//!    is closing in, its time to collision is at least the minimum TTC.
//! 2. **The longitudinal QP** with the target lane's front and rear gap rows
//!    (constant-velocity forecasts, headway τ_c) has zero slack on both
//!    groups, i.e. it is feasible: there is a speed plan within the speed,
//!    acceleration and jerk bounds that keeps both gaps over the horizon.
//!
//! While a change is under way and the ego centre has not yet crossed the
//! lane line, the same tests run with looser thresholds (scaled by
//! `abort_factor`, slack tolerance `abort_slack`) so that a marginal gap
//! does not flip between accept and abort; failing them aborts the change.

use crate::longitudinal::GapSlacks;
use point_sim::scene_graph::{LaneView, VehicleRelation};
use serde::{Deserialize, Serialize};

/// Thresholds of gap acceptance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GapAcceptanceConfig {
    /// Minimum gap to the target lane's front vehicle (m).
    pub min_front_gap: f64,
    /// Minimum gap to the target lane's rear vehicle (m).
    pub min_rear_gap: f64,
    /// Minimum time to collision with the front vehicle when closing (s).
    pub min_front_ttc: f64,
    /// Minimum time to collision with the rear vehicle when closing (s).
    pub min_rear_ttc: f64,
    /// Largest gap-row slack that still counts as feasible (m).
    pub slack_tolerance: f64,
    /// Factor on the gap and TTC thresholds while changing (abort test).
    pub abort_factor: f64,
    /// Slack tolerance while changing (abort test) (m).
    pub abort_slack: f64,
}

impl Default for GapAcceptanceConfig {
    fn default() -> Self {
        Self {
            min_front_gap: 3.0,
            min_rear_gap: 3.0,
            min_front_ttc: 4.0,
            min_rear_ttc: 4.0,
            slack_tolerance: 0.05,
            abort_factor: 0.5,
            abort_slack: 0.5,
        }
    }
}

/// Which test to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Strictness {
    /// Before starting a change.
    Accept,
    /// During a change, before crossing: the abort test.
    Continue,
}

impl GapAcceptanceConfig {
    fn factor(&self, strictness: Strictness) -> f64 {
        match strictness {
            Strictness::Accept => 1.0,
            Strictness::Continue => self.abort_factor,
        }
    }

    /// Screens the target lane's vehicles; `Err` says why the gap is unsafe.
    pub fn screen(&self, target: &LaneView, strictness: Strictness) -> Result<(), String> {
        let f = self.factor(strictness);
        let check = |v: Option<&VehicleRelation>, what: &str, min_gap: f64, min_ttc: f64| {
            let Some(v) = v else { return Ok(()) };
            if v.gap < min_gap * f {
                return Err(format!(
                    "gap unsafe: {what} vehicle {} gap {:.1} m < {:.1} m",
                    v.id,
                    v.gap,
                    min_gap * f
                ));
            }
            match v.ttc {
                Some(ttc) if ttc < min_ttc * f => Err(format!(
                    "gap unsafe: {what} vehicle {} ttc {:.1} s < {:.1} s",
                    v.id,
                    ttc,
                    min_ttc * f
                )),
                _ => Ok(()),
            }
        };
        check(
            target.lead.as_ref(),
            "front",
            self.min_front_gap,
            self.min_front_ttc,
        )?;
        check(
            target.rear.as_ref(),
            "rear",
            self.min_rear_gap,
            self.min_rear_ttc,
        )
    }

    /// Judges the QP's gap-row slacks; `Err` says which rows are infeasible.
    pub fn judge(&self, slacks: &GapSlacks, strictness: Strictness) -> Result<(), String> {
        let tol = match strictness {
            Strictness::Accept => self.slack_tolerance,
            Strictness::Continue => self.abort_slack,
        };
        if slacks.front > tol {
            return Err(format!(
                "gap unsafe: front rows infeasible (slack {:.2} m)",
                slacks.front
            ));
        }
        if slacks.rear > tol {
            return Err(format!(
                "gap unsafe: rear rows infeasible (slack {:.2} m)",
                slacks.rear
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use point_sim::AgentKind;
    use point_sim::LaneId;

    fn rel(gap: f64, ttc: Option<f64>) -> VehicleRelation {
        VehicleRelation {
            id: 7,
            kind: AgentKind::Vehicle,
            gap,
            speed: 10.0,
            rel_speed: 0.0,
            ttc,
            headway: None,
            length: 4.5,
        }
    }

    fn view(lead: Option<VehicleRelation>, rear: Option<VehicleRelation>) -> LaneView {
        LaneView {
            lane: LaneId(1),
            index: 1,
            lead,
            rear,
            speed_limit: 20.0,
        }
    }

    #[test]
    fn screening_thresholds() {
        let cfg = GapAcceptanceConfig::default();
        assert!(cfg.screen(&view(None, None), Strictness::Accept).is_ok());
        // Alongside: negative gap.
        let err = cfg
            .screen(&view(Some(rel(-2.0, None)), None), Strictness::Accept)
            .unwrap_err();
        assert!(err.contains("front vehicle 7 gap -2.0 m"), "{err}");
        // Closing from behind with a 3 s TTC fails acceptance, passes the
        // looser abort test (2 s).
        let v = view(None, Some(rel(20.0, Some(3.0))));
        assert!(cfg.screen(&v, Strictness::Accept).is_err());
        assert!(cfg.screen(&v, Strictness::Continue).is_ok());
    }

    #[test]
    fn slack_judgement() {
        let cfg = GapAcceptanceConfig::default();
        let mut s = GapSlacks::default();
        assert!(cfg.judge(&s, Strictness::Accept).is_ok());
        s.rear = 0.2;
        assert!(cfg.judge(&s, Strictness::Accept).is_err());
        assert!(cfg.judge(&s, Strictness::Continue).is_ok());
    }
}
