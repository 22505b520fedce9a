//! Reference paths, trajectories and the closed loop shared by the
//! integration tests.

use point_controller::LqrTracker;
use point_sim::polyline::Polyline;
use point_sim::{
    EgoCommand, EgoState, KinematicBicycle, Pose, Trajectory, TrajectoryPoint, Vec2, VehicleParams,
};

/// The simulation and reference step (s).
pub const DT: f64 = 0.1;

/// A dense table of path samples `(s, x, y, θ, κ)`, linearly interpolated.
pub struct Path {
    samples: Vec<[f64; 5]>,
}

impl Path {
    /// A circle of radius `r` turning left from the origin along +x.
    pub fn arc(r: f64, length: f64) -> Self {
        let n = (length / 0.05).ceil() as usize;
        let samples = (0..=n)
            .map(|i| {
                let s = length * i as f64 / n as f64;
                let phi = s / r;
                [s, r * phi.sin(), r * (1.0 - phi.cos()), phi, 1.0 / r]
            })
            .collect();
        Self { samples }
    }

    /// The graph `y = f(x)` for `x ∈ [0, x_end]`, from `f` returning
    /// `(y, y', y'')`: `θ = atan y'`, `κ = y''/(1 + y'²)^{3/2}`, and `s` by the
    /// trapezoid rule on `√(1 + y'²)`.
    pub fn graph(x_end: f64, f: impl Fn(f64) -> (f64, f64, f64)) -> Self {
        let dx = 0.01;
        let n = (x_end / dx).ceil() as usize;
        let mut samples: Vec<[f64; 5]> = Vec::with_capacity(n + 1);
        let mut s = 0.0;
        let mut prev_speed = 0.0;
        for i in 0..=n {
            let x = i as f64 * dx;
            let (y, dy, ddy) = f(x);
            let speed = (1.0 + dy * dy).sqrt();
            if i > 0 {
                s += 0.5 * (speed + prev_speed) * dx;
            }
            prev_speed = speed;
            samples.push([s, x, y, dy.atan(), ddy / speed.powi(3)]);
        }
        Self { samples }
    }

    /// A straight road along +x.
    pub fn straight(length: f64) -> Self {
        Self::graph(length, |_| (0.0, 0.0, 0.0))
    }

    /// A lane change of `offset` to the left along +x, a quintic
    /// `y = offset (10ξ³ − 15ξ⁴ + 6ξ⁵)`, `ξ = (x − x0)/span`, straight before
    /// and after.
    pub fn lane_change(x0: f64, span: f64, offset: f64, length: f64) -> Self {
        Self::graph(length, move |x| {
            let xi = ((x - x0) / span).clamp(0.0, 1.0);
            let y = offset * xi.powi(3) * (10.0 - 15.0 * xi + 6.0 * xi * xi);
            let inside = if (0.0..=1.0).contains(&((x - x0) / span)) {
                1.0
            } else {
                0.0
            };
            let dy = inside * offset * 30.0 * xi * xi * (1.0 - xi).powi(2) / span;
            let ddy = inside * offset * 60.0 * xi * (1.0 - xi) * (1.0 - 2.0 * xi) / (span * span);
            (y, dy, ddy)
        })
    }

    /// Total arc length (m).
    pub fn length(&self) -> f64 {
        self.samples.last().unwrap()[0]
    }

    /// `(pose, κ)` at arc length `s` (clamped to the table).
    pub fn at(&self, s: f64) -> (Pose, f64) {
        let i = self
            .samples
            .partition_point(|p| p[0] <= s)
            .clamp(1, self.samples.len() - 1);
        let (a, b) = (self.samples[i - 1], self.samples[i]);
        let w = ((s - a[0]) / (b[0] - a[0])).clamp(0.0, 1.0);
        let l = |k: usize| a[k] + (b[k] - a[k]) * w;
        (Pose::new(l(1), l(2), l(3)), l(4))
    }

    /// The path as a polyline with vertices about `ds` apart, for measuring
    /// the lateral error.
    pub fn polyline(&self, ds: f64) -> Polyline {
        let n = (self.length() / ds).ceil() as usize;
        Polyline::new(
            (0..=n)
                .map(|i| self.at(self.length() * i as f64 / n as f64).0.position())
                .collect(),
        )
        .unwrap()
    }
}

/// Samples at 0.1 s from t = 0 to `duration` along `path`, with the speed
/// and acceleration `profile(t) = (v, a)`; `s(t)` is integrated from the
/// speed with 1 ms trapezoid steps.
pub fn reference(path: &Path, duration: f64, profile: impl Fn(f64) -> (f64, f64)) -> Trajectory {
    let n = (duration / DT).round() as usize;
    let sub = 100;
    let mut s = 0.0;
    let mut points = Vec::with_capacity(n + 1);
    for k in 0..=n {
        let t = k as f64 * DT;
        if k > 0 {
            let h = DT / sub as f64;
            for j in 0..sub {
                let t0 = t - DT + j as f64 * h;
                s += 0.5 * (profile(t0).0 + profile(t0 + h).0) * h;
            }
        }
        let (pose, curvature) = path.at(s);
        let (v, a) = profile(t);
        points.push(TrajectoryPoint {
            t,
            pose,
            v,
            a,
            curvature,
        });
    }
    Trajectory::new(points)
}

/// The ego exactly on the reference at t = 0: its pose, speed and
/// acceleration, with the steady-state steering `atan(L κ)`.
pub fn on_reference(reference: &Trajectory) -> EgoState {
    let p = reference.points[0];
    let mut ego = EgoState::at(p.pose, p.v);
    ego.a = p.a;
    ego.steer = (VehicleParams::PACIFICA.wheelbase * p.curvature).atan();
    ego
}

/// What one closed-loop run recorded, one entry per step after the command.
pub struct Run {
    /// Signed lateral offset of the rear axle from the path (m, left +).
    pub lateral: Vec<f64>,
    /// `v − v_ref` (m/s).
    pub speed_error: Vec<f64>,
    /// The ego speed (m/s).
    pub speed: Vec<f64>,
    /// The commands.
    pub commands: Vec<EgoCommand>,
}

/// Root mean square.
pub fn rms(xs: &[f64]) -> f64 {
    (xs.iter().map(|x| x * x).sum::<f64>() / xs.len() as f64).sqrt()
}

/// Tracks `reference` with `tracker` on the Pacifica's kinematic bicycle at
/// 0.1 s for `steps` steps from `ego`, measuring against `path`.
pub fn closed_loop(
    tracker: &LqrTracker,
    reference: &Trajectory,
    path: &Polyline,
    mut ego: EgoState,
    steps: usize,
) -> Run {
    let vehicle = VehicleParams::PACIFICA;
    let bicycle = KinematicBicycle::new(vehicle);
    let mut run = Run {
        lateral: Vec::with_capacity(steps),
        speed_error: Vec::with_capacity(steps),
        speed: Vec::with_capacity(steps),
        commands: Vec::with_capacity(steps),
    };
    for k in 0..steps {
        let now = k as f64 * DT;
        let cmd = tracker.track(&ego, now, reference, &vehicle);
        ego = bicycle.step(&ego, &cmd, DT);
        let v_ref = reference.sample(now + DT).unwrap().v;
        run.lateral
            .push(path.project(Vec2::new(ego.pose.x, ego.pose.y)).d);
        run.speed_error.push(ego.v - v_ref);
        run.speed.push(ego.v);
        run.commands.push(cmd);
    }
    run
}
