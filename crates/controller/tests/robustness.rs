//! Bad inputs: the tracker brakes instead of panicking, and says why.

use point_controller::{LqrConfig, LqrTracker, TrackError};
use point_sim::{EgoCommand, EgoState, Pose, Trajectory, TrajectoryPoint, VehicleParams};
use proptest::prelude::*;

fn point(t: f64, x: f64, v: f64) -> TrajectoryPoint {
    TrajectoryPoint {
        t,
        pose: Pose::new(x, 0.0, 0.0),
        v,
        a: 0.0,
        curvature: 0.0,
    }
}

/// 2 s of straight driving at 10 m/s from t = 0.
fn straight() -> Trajectory {
    Trajectory::new(
        (0..=20)
            .map(|k| point(k as f64 * 0.1, k as f64, 10.0))
            .collect(),
    )
}

fn ego(v: f64) -> EgoState {
    EgoState::at(Pose::new(0.0, 0.0, 0.0), v)
}

const BRAKE: EgoCommand = EgoCommand {
    accel: -3.0,
    steer_rate: 0.0,
};

#[test]
fn empty_reference_brakes() {
    let t = LqrTracker::default();
    let p = VehicleParams::PACIFICA;
    let empty = Trajectory::default();
    assert_eq!(
        t.try_track(&ego(10.0), 0.0, &empty, &p),
        Err(TrackError::EmptyReference)
    );
    assert_eq!(t.track(&ego(10.0), 0.0, &empty, &p), BRAKE);
    // Near rest the brake is the stopping law a = −0.5 v, so it cannot
    // push the ego into reverse.
    let slow = t.track(&ego(0.1), 0.0, &empty, &p);
    assert!((slow.accel + 0.05).abs() < 1e-15 && slow.steer_rate == 0.0);
    // Rolling backwards, braking means accelerating forwards.
    assert_eq!(t.track(&ego(-1.0), 0.0, &empty, &p).accel, 3.0);
}

#[test]
fn non_finite_inputs_are_rejected_with_their_location() {
    let t = LqrTracker::default();
    let p = VehicleParams::PACIFICA;
    let r = straight();

    let mut bad = ego(10.0);
    bad.pose.heading = f64::NAN;
    assert!(matches!(
        t.try_track(&bad, 0.0, &r, &p),
        Err(TrackError::Ego {
            field: "pose.heading",
            ..
        })
    ));
    assert_eq!(t.track(&bad, 0.0, &r, &p), BRAKE);

    let mut bad_ref = straight();
    bad_ref.points[7].curvature = f64::INFINITY;
    assert!(matches!(
        t.try_track(&ego(10.0), 0.0, &bad_ref, &p),
        Err(TrackError::ReferenceNotFinite {
            index: 7,
            field: "curvature",
            ..
        })
    ));
    assert_eq!(t.track(&ego(10.0), 0.0, &bad_ref, &p), BRAKE);

    assert!(matches!(
        t.try_track(&ego(10.0), f64::NAN, &r, &p),
        Err(TrackError::Time(now)) if now.is_nan()
    ));

    let p_bad = VehicleParams {
        wheelbase: 0.0,
        ..VehicleParams::PACIFICA
    };
    assert!(matches!(
        t.try_track(&ego(10.0), 0.0, &r, &p_bad),
        Err(TrackError::Vehicle {
            field: "wheelbase",
            ..
        })
    ));
}

#[test]
fn unordered_or_expired_references_are_rejected() {
    let t = LqrTracker::default();
    let p = VehicleParams::PACIFICA;
    let mut r = straight();
    r.points[5].t = r.points[4].t;
    assert!(matches!(
        t.try_track(&ego(10.0), 0.0, &r, &p),
        Err(TrackError::ReferenceTimeNotIncreasing { index: 5, .. })
    ));
    assert_eq!(t.track(&ego(10.0), 0.0, &r, &p), BRAKE);

    let r = straight();
    assert_eq!(
        t.try_track(&ego(10.0), 2.5, &r, &p),
        Err(TrackError::ReferenceExpired { end: 2.0, now: 2.5 })
    );
    // Exactly at the last sample is still valid (lookahead clamps to it).
    assert!(t.try_track(&ego(10.0), 2.0, &r, &p).is_ok());
    // A one-sample reference is valid at its time.
    let single = Trajectory::new(vec![point(0.0, 0.0, 10.0)]);
    let cmd = t.try_track(&ego(10.0), 0.0, &single, &p).unwrap();
    assert_eq!(cmd, EgoCommand::default());
}

#[test]
fn invalid_config_is_reported_and_brakes() {
    let config = LqrConfig {
        r_longitudinal: -1.0,
        ..LqrConfig::nuplan()
    };
    assert_eq!(
        LqrTracker::try_new(config).unwrap_err().field,
        "r_longitudinal"
    );
    let t = LqrTracker::new(config);
    let p = VehicleParams::PACIFICA;
    assert!(matches!(
        t.try_track(&ego(10.0), 0.0, &straight(), &p),
        Err(TrackError::Config(_))
    ));
    assert_eq!(t.track(&ego(10.0), 0.0, &straight(), &p), BRAKE);
}

#[test]
fn valid_inputs_give_the_hand_computed_command() {
    // On a straight reference 1 m/s faster than the ego, exactly on it:
    // accel = 10/11 m/s², and no steering (all lateral errors are zero).
    let t = LqrTracker::default();
    let r = Trajectory::new(
        (0..=20)
            .map(|k| point(k as f64 * 0.1, k as f64 * 1.1, 11.0))
            .collect(),
    );
    let cmd = t.track(&ego(10.0), 0.0, &r, &VehicleParams::PACIFICA);
    assert!((cmd.accel - 10.0 / 11.0).abs() < 1e-14);
    assert_eq!(cmd.steer_rate, 0.0);
}

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -50.0..50.0f64,
        1 => any::<f64>(),
        1 => Just(f64::NAN),
        1 => Just(0.0),
    ]
}

fn any_point() -> impl Strategy<Value = TrajectoryPoint> {
    (
        any_f64(),
        any_f64(),
        any_f64(),
        any_f64(),
        any_f64(),
        any_f64(),
        any_f64(),
    )
        .prop_map(|(t, x, y, h, v, a, k)| TrajectoryPoint {
            t,
            pose: Pose::new(x, y, h),
            v,
            a,
            curvature: k,
        })
}

proptest! {
    #[test]
    fn never_panics_and_always_returns_finite_commands(
        (x, y, h, v, a, steer, rate) in (any_f64(), any_f64(), any_f64(), any_f64(), any_f64(), any_f64(), any_f64()),
        now in any_f64(),
        mut points in prop::collection::vec(any_point(), 0..30),
        sort in any::<bool>(),
    ) {
        if sort {
            // Mostly well-ordered references, to reach the LQR path.
            points.sort_by(|p, q| p.t.total_cmp(&q.t));
        }
        let ego = EgoState { pose: Pose::new(x, y, h), v, a, steer, steer_rate: rate };
        let cmd = LqrTracker::default().track(&ego, now, &Trajectory::new(points), &VehicleParams::PACIFICA);
        prop_assert!(cmd.accel.is_finite() && cmd.steer_rate.is_finite(), "{cmd:?}");
    }
}

/// Well-formed references (strictly increasing times, finite values) with
/// wide-ranging content, so the LQR path itself is exercised.
fn valid_reference() -> impl Strategy<Value = Trajectory> {
    (
        -5.0..5.0f64,
        prop::collection::vec(
            (
                0.01..0.5f64,
                -1e3..1e3f64,
                -1e3..1e3f64,
                -10.0..10.0f64,
                -60.0..60.0f64,
                -10.0..10.0f64,
                -2.0..2.0f64,
            ),
            1..40,
        ),
    )
        .prop_map(|(t0, rows)| {
            let mut t = t0;
            Trajectory::new(
                rows.into_iter()
                    .map(|(dt, x, y, h, v, a, k)| {
                        t += dt;
                        TrajectoryPoint {
                            t,
                            pose: Pose::new(x, y, h),
                            v,
                            a,
                            curvature: k,
                        }
                    })
                    .collect(),
            )
        })
}

proptest! {
    #[test]
    fn valid_inputs_always_give_finite_lqr_commands(
        reference in valid_reference(),
        (x, y, h) in (-1e3..1e3f64, -1e3..1e3f64, -10.0..10.0f64),
        (v, steer) in (-60.0..60.0f64, -1.1..1.1f64),
        frac in 0.0..1.0f64,
        riccati in any::<bool>(),
    ) {
        let first = reference.points[0].t;
        let now = first + frac * reference.duration();
        let config = LqrConfig {
            lateral_solver: if riccati {
                point_controller::LateralSolver::Riccati
            } else {
                point_controller::LateralSolver::OneStep
            },
            ..LqrConfig::nuplan()
        };
        let ego = EgoState { pose: Pose::new(x, y, h), v, a: 0.0, steer, steer_rate: 0.0 };
        let cmd = LqrTracker::new(config)
            .try_track(&ego, now, &reference, &VehicleParams::PACIFICA);
        prop_assert!(cmd.is_ok(), "{cmd:?}");
        let cmd = cmd.unwrap();
        prop_assert!(cmd.accel.is_finite() && cmd.steer_rate.is_finite(), "{cmd:?}");
    }
}
