//! Cost of one tracker call (PDM-Closed makes hundreds per planning step).

use criterion::{Criterion, criterion_group, criterion_main};
use point_controller::{LateralSolver, LqrConfig, LqrTracker};
use point_sim::{EgoState, Pose, Trajectory, TrajectoryPoint, VehicleParams};
use std::hint::black_box;

/// 8 s at 15 m/s on a 100 m-radius arc, sampled at 0.1 s.
fn arc_reference() -> Trajectory {
    let (v, r) = (15.0, 100.0);
    Trajectory::new(
        (0..=80)
            .map(|k| {
                let t = k as f64 * 0.1;
                let phi = v * t / r;
                TrajectoryPoint {
                    t,
                    pose: Pose::new(r * phi.sin(), r * (1.0 - phi.cos()), phi),
                    v,
                    a: 0.0,
                    curvature: 1.0 / r,
                }
            })
            .collect(),
    )
}

fn bench(c: &mut Criterion) {
    let reference = arc_reference();
    let mut ego = EgoState::at(Pose::new(0.0, 0.3, 0.01), 14.0);
    ego.steer = 0.02;
    for (name, solver) in [
        ("track_one_step", LateralSolver::OneStep),
        ("track_riccati", LateralSolver::Riccati),
    ] {
        let tracker = LqrTracker::new(LqrConfig {
            lateral_solver: solver,
            ..LqrConfig::nuplan()
        });
        c.bench_function(name, |b| {
            b.iter(|| {
                tracker.track(
                    black_box(&ego),
                    black_box(1.0),
                    black_box(&reference),
                    &VehicleParams::PACIFICA,
                )
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
