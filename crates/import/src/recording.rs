//! Recorded states on the simulator's clock: sources sample at 0.1 s
//! (NGSIM in CommonRoad), 0.2 s (CommonRoad's A9 file), 20 Hz (nuPlan) or
//! 10 Hz with gaps (Argoverse 2); the native format holds one state per
//! 0.1 s step.
//!
//! [`resample`] places a track on the grid `t0 + k·DT`: each grid time
//! inside the track's span gets the linear interpolation of its two
//! neighbouring samples (heading along the shorter arc). A sample that lies
//! on the grid is kept exactly, so 20 Hz → 10 Hz is plain decimation.

use point_sim::geometry::wrap_angle;
use point_sim::{AgentState, DT, Pose, Recording};

/// Grid times closer than this to a sample count as the sample (s).
const ON_GRID: f64 = 1e-6;

/// One recorded state at an absolute time (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time (s), in the source's clock.
    pub t: f64,
    /// The state (box centre, speed along the heading).
    pub state: AgentState,
}

/// The track `samples` (strictly increasing times) on the 0.1 s grid that
/// starts at `t0`. `None` when no grid time falls within the track's span
/// (a track that ends before `t0` or lives between two grid times).
pub fn resample(samples: &[Sample], t0: f64) -> Option<Recording> {
    let first = samples.first()?;
    let last = samples.last()?;
    let k_first = ((first.t - t0) / DT - ON_GRID / DT).ceil().max(0.0);
    let k_last = ((last.t - t0) / DT + ON_GRID / DT).floor();
    if !(k_first.is_finite() && k_last.is_finite()) || k_last < k_first {
        return None;
    }
    let (k_first, k_last) = (k_first as u32, k_last as u32);
    let mut states = Vec::with_capacity((k_last - k_first + 1) as usize);
    let mut j = 0;
    for k in k_first..=k_last {
        let t = t0 + f64::from(k) * DT;
        while j + 1 < samples.len() && samples[j + 1].t <= t + ON_GRID {
            j += 1;
        }
        let a = samples[j];
        let state = if (a.t - t).abs() <= ON_GRID || j + 1 == samples.len() {
            a.state
        } else {
            let b = samples[j + 1];
            interpolate(&a.state, &b.state, (t - a.t) / (b.t - a.t))
        };
        states.push(state);
    }
    Some(Recording {
        start_step: k_first,
        states,
    })
}

/// The state a fraction `u` ∈ [0, 1] of the way from `a` to `b`.
pub fn interpolate(a: &AgentState, b: &AgentState, u: f64) -> AgentState {
    let lerp = |p: f64, q: f64| p + (q - p) * u;
    let dh = wrap_angle(b.pose.heading - a.pose.heading);
    AgentState {
        pose: Pose::new(
            lerp(a.pose.x, b.pose.x),
            lerp(a.pose.y, b.pose.y),
            wrap_angle(a.pose.heading + dh * u),
        ),
        v: lerp(a.v, b.v),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(t: f64, x: f64, heading: f64) -> Sample {
        Sample {
            t,
            state: AgentState {
                pose: Pose::new(x, 0.0, heading),
                v: x,
            },
        }
    }

    #[test]
    fn a_track_on_the_grid_is_kept_exactly() {
        let track: Vec<Sample> = (0..5)
            .map(|k| s(f64::from(k) * 0.1, f64::from(k), 0.0))
            .collect();
        let r = resample(&track, 0.0).unwrap();
        assert_eq!(r.start_step, 0);
        assert_eq!(r.states.len(), 5);
        for (k, st) in r.states.iter().enumerate() {
            assert_eq!(st.pose.x, k as f64);
        }
    }

    #[test]
    fn twenty_hertz_is_decimated_and_five_hertz_interpolated() {
        let fast: Vec<Sample> = (0..11)
            .map(|k| s(f64::from(k) * 0.05, f64::from(k), 0.0))
            .collect();
        let r = resample(&fast, 0.0).unwrap();
        assert_eq!(r.states.len(), 6);
        assert_eq!(r.states[3].pose.x, 6.0);
        // 0.2 s steps: the midpoints are the averages.
        let slow: Vec<Sample> = (0..4)
            .map(|k| s(f64::from(k) * 0.2, f64::from(k) * 2.0, 0.0))
            .collect();
        let r = resample(&slow, 0.0).unwrap();
        assert_eq!(r.states.len(), 7);
        assert!((r.states[1].pose.x - 1.0).abs() < 1e-12);
        assert!((r.states[5].pose.x - 5.0).abs() < 1e-12);
    }

    #[test]
    fn a_late_track_starts_at_its_first_grid_step_and_heading_takes_the_short_arc() {
        let pi = std::f64::consts::PI;
        let track = vec![s(0.25, 0.0, pi - 0.1), s(0.45, 2.0, -pi + 0.1)];
        let r = resample(&track, 0.0).unwrap();
        assert_eq!(r.start_step, 3);
        assert_eq!(r.states.len(), 2);
        let h = r.states[0].pose.heading;
        assert!((h.abs() - (pi - 0.05)).abs() < 1e-9, "heading {h}");
        assert!((r.states[0].pose.x - 0.5).abs() < 1e-9);
    }

    #[test]
    fn a_track_between_grid_times_has_no_recording() {
        assert!(resample(&[s(0.02, 0.0, 0.0), s(0.08, 1.0, 0.0)], 0.0).is_none());
        assert!(resample(&[], 0.0).is_none());
    }
}
