//! How dangerous the v3 traffic families are for a naive follower: nuPlan's
//! IDM planner driven in closed loop *without* the safety layer (LQR
//! tracking, as the runner does), from every start lane of a scenario,
//! scored with [`point_sim::metrics::evaluate`].
//!
//! The target for the families together: below 98 % of runs free of
//! at-fault collisions and below 95 % TTC-compliant, while every scenario
//! has a collision-free expert (the generator checks that). The example
//! `family_aggression` prints the figures per family.

use super::DatasetError;
use super::start::{instantiate, start_lanes};
use point_controller::{LqrConfig, LqrTracker};
use point_planners::baselines::IdmPlanner;
use point_planners::closed_loop::ClosedLoop;
use point_sim::{Scenario, Simulation, TrafficMode};
use std::collections::BTreeMap;
use std::sync::Arc;

/// One naive-IDM run from one start lane.
#[derive(Debug, Clone, PartialEq)]
pub struct NaiveRun {
    /// The scenario.
    pub scenario: String,
    /// Its template (`metadata.template`), `"?"` when absent.
    pub family: String,
    /// The start lane (from the right).
    pub lane: usize,
    /// No at-fault collision.
    pub collision_free: bool,
    /// TTC above nuPlan's bound at every step.
    pub ttc_compliant: bool,
    /// Smallest TTC of the run (s), if a projected collision was found.
    pub min_ttc: Option<f64>,
}

/// The share of runs free of at-fault collisions and TTC-compliant.
#[derive(Debug, Clone, PartialEq)]
pub struct Figures {
    /// The family, or `"all"` for every run.
    pub family: String,
    /// Runs counted.
    pub runs: usize,
    /// Percentage of runs without an at-fault collision.
    pub collision_free_pct: f64,
    /// Percentage of TTC-compliant runs.
    pub ttc_pct: f64,
}

/// Runs the IDM planner without the safety layer from every start lane of
/// `scenario`.
pub fn naive_idm_runs(scenario: &Scenario) -> Result<Vec<NaiveRun>, DatasetError> {
    let family = scenario
        .metadata
        .get("template")
        .and_then(|v| v.as_str())
        .unwrap_or("?")
        .to_string();
    let mut out = Vec::new();
    for lane in start_lanes(scenario)? {
        let inst = Arc::new(instantiate(scenario, lane)?);
        let map = Arc::new(inst.build_map()?);
        let mut sim = Simulation::new(inst.clone(), map.clone(), TrafficMode::AsRecorded);
        let mut lp = ClosedLoop::new(None, LqrTracker::new(LqrConfig::nuplan()), "idm");
        let mut planner = IdmPlanner::new(Default::default());
        while lp.tick(&mut sim, &mut planner).is_some() {}
        let m =
            point_sim::metrics::evaluate(sim.history(), &map, inst.expert.as_deref(), &inst.route);
        out.push(NaiveRun {
            scenario: scenario.name.clone(),
            family: family.clone(),
            lane,
            collision_free: m.no_at_fault_collision(),
            ttc_compliant: m.time_to_collision_within_bound.score >= 1.0,
            min_ttc: m.time_to_collision_within_bound.min_ttc,
        });
    }
    Ok(out)
}

/// Figures per family (sorted by name), then `"all"`.
pub fn figures(runs: &[NaiveRun]) -> Vec<Figures> {
    let mut groups: BTreeMap<&str, Vec<&NaiveRun>> = BTreeMap::new();
    for r in runs {
        groups.entry(r.family.as_str()).or_default().push(r);
    }
    let pct = |rs: &[&NaiveRun], f: &dyn Fn(&NaiveRun) -> bool| {
        if rs.is_empty() {
            0.0
        } else {
            100.0 * rs.iter().filter(|r| f(r)).count() as f64 / rs.len() as f64
        }
    };
    let summarize = |family: &str, rs: &[&NaiveRun]| Figures {
        family: family.to_string(),
        runs: rs.len(),
        collision_free_pct: pct(rs, &|r| r.collision_free),
        ttc_pct: pct(rs, &|r| r.ttc_compliant),
    };
    let mut out: Vec<Figures> = groups.iter().map(|(f, rs)| summarize(f, rs)).collect();
    let all: Vec<&NaiveRun> = runs.iter().collect();
    out.push(summarize("all", &all));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(family: &str, collision_free: bool, ttc_compliant: bool) -> NaiveRun {
        NaiveRun {
            scenario: "S".into(),
            family: family.into(),
            lane: 0,
            collision_free,
            ttc_compliant,
            min_ttc: None,
        }
    }

    #[test]
    fn figures_are_shares_per_family_and_overall() {
        let runs = vec![
            run("cut_in", true, false),
            run("cut_in", false, false),
            run("cut_in", true, true),
            run("cut_in", true, true),
            run("tailgater", true, true),
        ];
        let f = figures(&runs);
        assert_eq!(f.len(), 3);
        assert_eq!(f[0].family, "cut_in");
        assert_eq!(f[0].runs, 4);
        assert_eq!(f[0].collision_free_pct, 75.0);
        assert_eq!(f[0].ttc_pct, 50.0);
        assert_eq!(f[1].family, "tailgater");
        assert_eq!(f[1].ttc_pct, 100.0);
        // Overall: 4 of 5 collision-free, 3 of 5 TTC-compliant.
        assert_eq!(f[2].family, "all");
        assert_eq!(f[2].collision_free_pct, 80.0);
        assert_eq!(f[2].ttc_pct, 60.0);
        assert!(figures(&[]).iter().all(|x| x.runs == 0));
    }
}
