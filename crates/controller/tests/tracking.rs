//! Closed-loop tracking: the LQR tracker driving point-sim's kinematic
//! bicycle at 0.1 s along references built in code.

mod common;

use common::{DT, Path, closed_loop, on_reference, reference, rms};
use point_controller::{LateralSolver, LqrConfig, LqrTracker};

const SPEEDS: [f64; 4] = [10.0, 15.0, 20.0, 25.0];
/// Closed-loop steps: 12 s.
const STEPS: usize = 120;
/// Reference duration (s), longer than the run plus the 1 s lookahead.
const REF_DURATION: f64 = 15.0;

/// The three test roads at speed `v`, long enough for the reference.
fn roads(v: f64) -> [(&'static str, Path); 3] {
    let length = v * REF_DURATION + 60.0;
    [
        ("straight", Path::straight(length)),
        ("arc R=100 m", Path::arc(100.0, length)),
        // 3.5 m to the left over 5 s of travel, starting after 2 s.
        (
            "lane change",
            Path::lane_change(2.0 * v, 5.0 * v, 3.5, length),
        ),
    ]
}

struct Case {
    name: &'static str,
    v: f64,
    lateral_rms: f64,
    lateral_max: f64,
    speed_rms: f64,
    final_offset: f64,
}

/// Runs every road at every speed at constant speed from on the reference.
fn constant_speed_cases(config: LqrConfig) -> Vec<Case> {
    let tracker = LqrTracker::new(config);
    let mut cases = Vec::new();
    for v in SPEEDS {
        for (name, path) in roads(v) {
            let r = reference(&path, REF_DURATION, |_| (v, 0.0));
            let run = closed_loop(&tracker, &r, &path.polyline(0.5), on_reference(&r), STEPS);
            let lateral_max = run.lateral.iter().fold(0.0f64, |m, d| m.max(d.abs()));
            let last_offset = run.lateral.last().copied().unwrap_or(f64::NAN);
            cases.push(Case {
                name,
                v,
                lateral_rms: rms(&run.lateral),
                lateral_max,
                speed_rms: rms(&run.speed_error),
                final_offset: last_offset,
            });
        }
    }
    cases
}

#[test]
fn nuplan_tracker_keeps_lateral_rms_within_0_2_m() {
    for c in constant_speed_cases(LqrConfig::nuplan()) {
        let what = format!("{} at {} m/s", c.name, c.v);
        assert!(c.lateral_rms <= 0.2, "{what}: RMS {}", c.lateral_rms);
        assert!(c.lateral_max <= 0.4, "{what}: max {}", c.lateral_max);
        // Constant reference speed, started at it: the longitudinal LQR
        // commands 10/11·(v_ref − v) = 0, so the speed stays exact.
        assert!(c.speed_rms < 1e-9, "{what}: speed RMS {}", c.speed_rms);
        // It ends on the path (the lane change has finished by 7 s).
        assert!(
            c.final_offset.abs() < 0.1,
            "{what}: final offset {}",
            c.final_offset
        );
        if c.name == "straight" {
            assert!(c.lateral_max < 1e-9, "{what}: {}", c.lateral_max);
        }
    }
}

#[test]
fn riccati_lateral_solver_tracks_tighter() {
    // The 10-step Riccati recursion penalises the error at every step, not
    // only at the end of the lookahead, so it follows the lane change and
    // the arc's entry transient closely.
    let config = LqrConfig {
        lateral_solver: LateralSolver::Riccati,
        ..LqrConfig::nuplan()
    };
    for c in constant_speed_cases(config) {
        let what = format!("{} at {} m/s", c.name, c.v);
        assert!(c.lateral_rms <= 0.05, "{what}: RMS {}", c.lateral_rms);
        assert!(c.lateral_max <= 0.15, "{what}: max {}", c.lateral_max);
        assert!(
            c.final_offset.abs() < 0.05,
            "{what}: final offset {}",
            c.final_offset
        );
    }
}

#[test]
fn lane_change_reaches_the_target_lane() {
    // Absolute check of the manoeuvre: 12 s in, the rear axle is 3.5 m left
    // of where it started.
    let tracker = LqrTracker::default();
    for v in SPEEDS {
        let path = Path::lane_change(2.0 * v, 5.0 * v, 3.5, v * REF_DURATION + 60.0);
        let r = reference(&path, REF_DURATION, |_| (v, 0.0));
        let vehicle = point_sim::VehicleParams::PACIFICA;
        let bicycle = point_sim::KinematicBicycle::new(vehicle);
        let mut ego = on_reference(&r);
        for k in 0..STEPS {
            let cmd = tracker.track(&ego, k as f64 * DT, &r, &vehicle);
            ego = bicycle.step(&ego, &cmd, DT);
        }
        assert!(
            (ego.pose.y - 3.5).abs() < 0.1,
            "{v} m/s: y = {}",
            ego.pose.y
        );
        assert!(
            ego.pose.heading.abs() < 0.01,
            "{v} m/s: heading {}",
            ego.pose.heading
        );
    }
}

/// Mean lateral offset over the last 2 s on the 100 m arc at 25 m/s.
fn arc_steady_offset(chord_correction: bool) -> (f64, f64) {
    let tracker = LqrTracker::new(LqrConfig {
        chord_correction,
        ..LqrConfig::nuplan()
    });
    let v = 25.0;
    let path = Path::arc(100.0, v * REF_DURATION + 60.0);
    let r = reference(&path, REF_DURATION, |_| (v, 0.0));
    let run = closed_loop(&tracker, &r, &path.polyline(0.5), on_reference(&r), STEPS);
    let tail = &run.lateral[STEPS - 20..];
    (
        tail.iter().sum::<f64>() / tail.len() as f64,
        rms(&run.lateral),
    )
}

#[test]
fn chord_correction_removes_the_outward_offset_on_curves() {
    // Without the chord term the Euler plant drifts outside the curve
    // (negative = right of a left-turning arc) by roughly the offset at
    // which the lateral cost balances the v²κdt²/2 chord error per step.
    let (with, with_rms) = arc_steady_offset(true);
    let (without, without_rms) = arc_steady_offset(false);
    assert!(with.abs() < 0.03, "corrected steady offset {with}");
    assert!(without < -0.15, "uncorrected steady offset {without}");
    assert!(without_rms > 3.0 * with_rms, "{without_rms} vs {with_rms}");
}

#[test]
fn recovers_from_a_lateral_offset() {
    // Start 0.5 m left of a straight road: the error decays without a large
    // overshoot.
    let tracker = LqrTracker::default();
    for v in SPEEDS {
        let path = Path::straight(v * REF_DURATION + 60.0);
        let r = reference(&path, REF_DURATION, |_| (v, 0.0));
        let mut ego = on_reference(&r);
        ego.pose.y = 0.5;
        let run = closed_loop(&tracker, &r, &path.polyline(0.5), ego, STEPS);
        let undershoot = run.lateral.iter().fold(0.0f64, |m, d| m.min(*d));
        assert!(run.lateral[29].abs() < 0.25, "{v} m/s: {}", run.lateral[29]);
        assert!(
            run.lateral[STEPS - 1].abs() < 0.05,
            "{v} m/s: {}",
            run.lateral[STEPS - 1]
        );
        assert!(undershoot > -0.2, "{v} m/s: overshoot to {undershoot}");
    }
}

#[test]
fn follows_a_two_metre_per_second_speed_ramp() {
    // +2 m/s at 1 m/s² between 2 s and 4 s. In the ramp the LQR law
    // a = 10/11 (v_ref(t + 1 s) − v) settles at v − v_ref(t) = −0.1 r.
    let tracker = LqrTracker::default();
    for v in SPEEDS {
        let path = Path::straight(v * REF_DURATION + 100.0);
        let profile = move |t: f64| match t {
            t if t < 2.0 => (v, 0.0),
            t if t < 4.0 => (v + (t - 2.0), 1.0),
            _ => (v + 2.0, 0.0),
        };
        let r = reference(&path, REF_DURATION, profile);
        let run = closed_loop(&tracker, &r, &path.polyline(0.5), on_reference(&r), STEPS);
        let max = run.speed_error.iter().fold(0.0f64, |m, e| m.max(e.abs()));
        assert!(
            rms(&run.speed_error) < 0.3,
            "{v} m/s: RMS {}",
            rms(&run.speed_error)
        );
        assert!(max < 0.5, "{v} m/s: max {max}");
        assert!(run.speed_error[STEPS - 1].abs() < 0.01);
        assert!(run.lateral.iter().all(|d| d.abs() < 1e-9));
    }
}

#[test]
fn recovers_from_a_two_metre_per_second_speed_step() {
    // The ego starts 2 m/s below a constant reference speed.
    let tracker = LqrTracker::default();
    for v in SPEEDS {
        let path = Path::straight((v + 2.0) * REF_DURATION + 60.0);
        let r = reference(&path, REF_DURATION, |_| (v + 2.0, 0.0));
        let mut ego = on_reference(&r);
        ego.v = v;
        let run = closed_loop(&tracker, &r, &path.polyline(0.5), ego, STEPS);
        // First command by hand: a = qT(v_ref − v)/(qT² + r) = 10·2/11.
        assert!((run.commands[0].accel - 20.0 / 11.0).abs() < 1e-12);
        // Closed-loop time constant ≈ 1.1 s (plus the 0.2 s lag): from
        // 2 m/s the error is ≈ 2 e^{−5/1.1} ≈ 0.02 m/s at 5 s.
        assert!(run.speed_error[49].abs() < 0.05, "{}", run.speed_error[49]);
        // It approaches from below and never overshoots.
        assert!(run.speed_error.iter().all(|e| *e < 1e-3));
        // RMS after the first 2 s.
        let after = rms(&run.speed_error[20..]);
        assert!(after < 0.3, "{v} m/s: RMS after 2 s {after}");
    }
}

#[test]
fn stops_without_reversing() {
    let tracker = LqrTracker::default();
    for (v0, decel) in [(5.0, 1.0), (10.0, 2.0), (15.0, 3.0), (20.0, 4.0)] {
        let t_stop = v0 / decel;
        let path = Path::straight(250.0);
        let profile = move |t: f64| {
            if t < t_stop {
                (v0 - decel * t, -decel)
            } else {
                (0.0, 0.0)
            }
        };
        let r = reference(&path, 20.0, profile);
        let run = closed_loop(&tracker, &r, &path.polyline(0.5), on_reference(&r), 200);
        let final_v = *run.speed.last().unwrap();
        let min_v = run.speed.iter().fold(f64::INFINITY, |m, v| m.min(*v));
        assert!(final_v.abs() < 0.2, "from {v0}: final {final_v}");
        // After 20 s of the P law (e^{−0.5 t} from ≤ 0.2 m/s) it is ~rest.
        assert!(final_v.abs() < 0.01, "from {v0}: final {final_v}");
        assert!(min_v >= -0.05, "from {v0}: reversed to {min_v}");
        // At rest, the stopping controller: a = −0.5 (v − 0), no steering.
        let last = run.commands.last().unwrap();
        let v_before = run.speed[run.speed.len() - 2];
        assert!((last.accel + 0.5 * v_before).abs() < 1e-12);
        assert_eq!(last.steer_rate, 0.0);
    }
}
