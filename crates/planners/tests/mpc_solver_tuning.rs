//! What the tuned solver settings cost in accuracy.
//!
//! The planners run Clarabel with tolerances 1e-6, at most 50 iterations
//! and no iterative refinement ([`SolverSettings::TUNED`]); Clarabel's
//! defaults are tolerances 1e-8, 200 iterations, refinement on. On
//! representative lateral and longitudinal QPs (and on a whole closed-loop
//! lane change) the two are compared: objective, solution, slacks,
//! iterations. The figures are printed for the report; the assertions bound
//! the differences far below what matters physically: 1 mm and 1 mm/s on
//! feasible QPs, 2 cm on a QP whose gap rows are infeasible (the slack's
//! exact penalty makes that optimum flat), 1 cm over a closed-loop run.

mod mpc_common;

use point_planners::lateral::{LateralConfig, LateralInput, LateralPlan, LateralQp};
use point_planners::longitudinal::{
    Forecast, LongitudinalConfig, LongitudinalInput, LongitudinalQp, SpeedPlan,
};
use point_planners::{PlannerCommand, PlannerConfig, SolverSettings};
use point_sim::lane_graph::straight_road;
use point_sim::{EgoState, Pose};

const N: usize = 40;

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn lateral(settings: SolverSettings, input: &LateralInput<'_>) -> (LateralPlan, f64, u32) {
    let mut qp = LateralQp::new(LateralConfig::default(), N, 0.1, &settings).unwrap();
    let plan = qp.solve(input).unwrap();
    let st = qp.call_stats();
    (plan, st.objective, st.iterations)
}

fn longitudinal(settings: SolverSettings, input: &LongitudinalInput<'_>) -> (SpeedPlan, f64, u32) {
    let mut qp = LongitudinalQp::new(LongitudinalConfig::default(), N, 0.1, &settings).unwrap();
    let plan = qp.solve(input).unwrap();
    let st = qp.call_stats();
    (plan, st.objective, st.iterations)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1.0)
}

#[test]
fn lateral_qps_agree_with_default_settings() {
    // A curve entry seen from 0.3 m off the centerline, and a lane change.
    let curve: Vec<f64> = (0..=N)
        .map(|k| if k < 15 { 0.0 } else { 225.0 / 200.0 })
        .collect();
    let cases: [(&str, LateralInput<'_>); 2] = [
        (
            "curve entry",
            LateralInput {
                initial: [0.3, 0.0, 0.0],
                d_ref: &[0.0; N],
                lower: &[-0.4; N],
                upper: &[0.4; N],
                speed: &[15.0; N],
                ref_accel: &curve,
            },
        ),
        (
            "lane change",
            LateralInput {
                initial: [-3.5, 0.0, 0.0],
                d_ref: &[0.0; N],
                lower: &[-3.9; N],
                upper: &[0.4; N],
                speed: &[15.0; N],
                ref_accel: &[0.0; N + 1],
            },
        ),
    ];
    for (name, input) in cases {
        let (t, ot, it) = lateral(SolverSettings::TUNED, &input);
        let (d, od, id) = lateral(SolverSettings::CLARABEL_DEFAULT, &input);
        let dd = max_diff(&t.d, &d.d);
        let dv = max_diff(&t.d_dot, &d.d_dot);
        let da = max_diff(&t.d_ddot, &d.d_ddot);
        eprintln!(
            "lateral {name}: objective {ot:.8} vs {od:.8} (rel {:.1e}), max |Δd| {dd:.1e} m, |Δḋ| {dv:.1e} m/s, |Δd̈| {da:.1e} m/s², iterations {it} vs {id}",
            rel(ot, od)
        );
        assert!(rel(ot, od) < 1e-5);
        assert!(dd < 1e-3 && dv < 1e-3 && da < 1e-2);
        assert!(it <= id);
    }
}

#[test]
fn longitudinal_qps_agree_with_default_settings() {
    let base = LongitudinalInput {
        v0: 15.0,
        a0: 0.0,
        v_ref: &[15.0; N],
        v_max: &[15.0; N],
        a_max: 2.0,
        brake: 4.0,
        headway: 1.5,
        lead: None,
        front: None,
        rear: None,
        stop: None,
    };
    let stop_ref: Vec<f64> = (1..=N).map(|k| (12.0 - 0.3 * k as f64).max(0.0)).collect();
    let cases = [
        (
            "leader inside the headway",
            LongitudinalInput {
                lead: Some(Forecast {
                    gap: 15.0,
                    speed: 10.0,
                }),
                ..base
            },
        ),
        (
            "stop 25 m ahead",
            LongitudinalInput {
                v0: 12.0,
                v_ref: &stop_ref,
                stop: Some(25.0),
                ..base
            },
        ),
        (
            "change gap, both rows",
            LongitudinalInput {
                front: Some(Forecast {
                    gap: 20.0,
                    speed: 14.0,
                }),
                rear: Some(Forecast {
                    gap: 15.0,
                    speed: 16.0,
                }),
                ..base
            },
        ),
        (
            "car alongside (infeasible rows)",
            LongitudinalInput {
                front: Some(Forecast {
                    gap: -2.0,
                    speed: 15.0,
                }),
                ..base
            },
        ),
    ];
    for (name, input) in cases {
        let feasible = !name.contains("infeasible");
        let tol = if feasible { 1e-3 } else { 2e-2 };
        let (t, ot, it) = longitudinal(SolverSettings::TUNED, &input);
        let (d, od, id) = longitudinal(SolverSettings::CLARABEL_DEFAULT, &input);
        let ds = max_diff(&t.s, &d.s);
        let dv = max_diff(&t.v, &d.v);
        let da = max_diff(&t.a, &d.a);
        let dslack = [
            (t.slacks.lead - d.slacks.lead).abs(),
            (t.slacks.front - d.slacks.front).abs(),
            (t.slacks.rear - d.slacks.rear).abs(),
            (t.slacks.stop - d.slacks.stop).abs(),
        ]
        .into_iter()
        .fold(0.0, f64::max);
        eprintln!(
            "longitudinal {name}: objective {ot:.6} vs {od:.6} (rel {:.1e}), max |Δs| {ds:.1e} m, |Δv| {dv:.1e} m/s, |Δa| {da:.1e} m/s², |Δslack| {dslack:.1e} m, iterations {it} vs {id}; slacks {:?}",
            rel(ot, od),
            t.slacks
        );
        assert!(rel(ot, od) < 1e-5, "{name}");
        assert!(ds < tol && dv < tol && da < 1e-2, "{name}");
        assert!(dslack < 1e-3, "{name}");
        assert!(it <= id, "{name}");
    }
}

#[test]
fn closed_loop_lane_change_is_the_same_with_default_settings() {
    let run = |solver: SolverSettings| {
        let spec = straight_road(3, 3.5, 1000.0, 20.0);
        let ego = EgoState::at(Pose::new(50.0, 3.5, 0.0), 15.0);
        let (log, sim) = mpc_common::drive_with(
            PlannerConfig {
                solver,
                ..PlannerConfig::default()
            },
            mpc_common::scenario(spec, ego, vec![], 10.0),
            80,
            |_, _, _| PlannerCommand::ChangeLeft { target_speed: None },
        );
        let iterations: u32 = log.iter().map(|t| t.plan.info.qp_iterations).sum();
        (sim.into_history(), iterations)
    };
    let (tuned, it_t) = run(SolverSettings::TUNED);
    let (default, it_d) = run(SolverSettings::CLARABEL_DEFAULT);
    let max_pos = tuned
        .observations
        .iter()
        .zip(&default.observations)
        .map(|(a, b)| (a.ego.pose.position() - b.ego.pose.position()).norm())
        .fold(0.0, f64::max);
    let max_v = tuned
        .observations
        .iter()
        .zip(&default.observations)
        .map(|(a, b)| (a.ego.v - b.ego.v).abs())
        .fold(0.0, f64::max);
    eprintln!(
        "closed-loop change, 8 s: max ego position difference {max_pos:.1e} m, speed {max_v:.1e} m/s; QP iterations {it_t} (tuned) vs {it_d} (default)"
    );
    assert!(max_pos < 1e-2 && max_v < 1e-2);
    assert!(it_t < it_d);
}
