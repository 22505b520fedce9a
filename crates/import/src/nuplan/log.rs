//! The log DB: the ego from `lidar_pc` ⋈ `ego_pose`, the tracks from
//! `lidar_box` ⋈ `track` ⋈ `category`, all on the `lidar_pc` clock.

use super::sql::{Cells, Db};
use crate::recording::Sample;
use crate::{ImportError, kinds};
use point_sim::{AgentKind, AgentState, Pose};
use std::collections::HashMap;

/// The tables a log DB must have.
pub(crate) const TABLES: [&str; 5] = ["lidar_pc", "ego_pose", "lidar_box", "track", "category"];

/// One recorded track.
pub(crate) struct Track {
    /// `track.token` as hex.
    pub token: String,
    /// From `category.name`.
    pub kind: AgentKind,
    /// Box length and width (m).
    pub length: f64,
    /// Box width (m).
    pub width: f64,
    /// Box-centre samples, times relative to the first `lidar_pc` (s).
    pub samples: Vec<Sample>,
}

/// What the log holds.
pub(crate) struct Log {
    /// The first `lidar_pc.timestamp` (µs).
    pub t0_us: i64,
    /// Rear-axle samples of the ego, relative times (s).
    pub ego: Vec<Sample>,
    /// Tracks in order of first appearance.
    pub tracks: Vec<Track>,
}

/// Yaw of a quaternion (rotation about z of the ZYX Euler decomposition).
fn yaw(qw: f64, qx: f64, qy: f64, qz: f64) -> f64 {
    (2.0 * (qw * qz + qx * qy)).atan2(1.0 - 2.0 * (qy * qy + qz * qz))
}

/// Reads the ego and the tracks.
pub(crate) fn read(db: &Db) -> Result<Log, ImportError> {
    db.require(&TABLES, "a nuPlan log DB")?;
    db.require_columns("lidar_pc", &["token", "ego_pose_token", "timestamp"])?;
    db.require_columns(
        "ego_pose",
        &["token", "x", "y", "qw", "qx", "qy", "qz", "vx", "vy"],
    )?;
    db.require_columns(
        "lidar_box",
        &[
            "lidar_pc_token",
            "track_token",
            "x",
            "y",
            "yaw",
            "vx",
            "vy",
            "length",
            "width",
        ],
    )?;
    db.require_columns("track", &["token", "category_token", "length", "width"])?;
    db.require_columns("category", &["token", "name"])?;
    let path = db.path.as_str();

    // The clock and the ego: one row per lidar_pc, ego_pose joined.
    let mut n = 0usize;
    let frames = db.rows(
        "lidar_pc",
        "SELECT lp.timestamp, ep.token IS NOT NULL, ep.x, ep.y, ep.qw, ep.qx, ep.qy, ep.qz, \
         ep.vx, ep.vy, lp.rowid FROM lidar_pc AS lp \
         LEFT JOIN ego_pose AS ep ON ep.token = lp.ego_pose_token \
         ORDER BY lp.timestamp, lp.rowid",
        |row| {
            n += 1;
            let rowid: i64 = row.get(10).unwrap_or(n as i64);
            let c = Cells {
                row,
                path,
                at: format!("table lidar_pc row {rowid}"),
            };
            let ts = c.i64(0, "timestamp")?;
            let joined: bool = row.get(1).unwrap_or(false);
            if !joined {
                return Err(ImportError::invalid(
                    path,
                    format!("table lidar_pc row {rowid}, column ego_pose_token"),
                    "names no row of table ego_pose",
                ));
            }
            let c = Cells {
                row,
                path,
                at: format!("table ego_pose (for lidar_pc row {rowid})"),
            };
            let x = c.f64(2, "x")?;
            let y = c.f64(3, "y")?;
            let h = yaw(
                c.f64(4, "qw")?,
                c.f64(5, "qx")?,
                c.f64(6, "qy")?,
                c.f64(7, "qz")?,
            );
            // The devkit builds the ego with rear_axle_velocity_2d =
            // (vx, vy), a velocity in the vehicle frame: vx is the speed.
            let vx = c.opt_f64(8, "vx")?.unwrap_or(f64::NAN);
            Ok((ts, rowid, x, y, h, vx))
        },
    )?;
    let Some(&(t0_us, ..)) = frames.first() else {
        return Err(ImportError::invalid(
            path,
            "table lidar_pc",
            "is empty: the log has no frames",
        ));
    };
    let mut ego: Vec<Sample> = Vec::with_capacity(frames.len());
    let mut time_of: HashMap<i64, f64> = HashMap::new();
    for w in frames.windows(2) {
        if w[1].0 == w[0].0 {
            return Err(ImportError::invalid(
                path,
                format!("table lidar_pc row {}, column timestamp", w[1].1),
                format!("repeats the timestamp {} of row {}", w[1].0, w[0].1),
            ));
        }
    }
    for &(ts, _, x, y, h, vx) in &frames {
        let t = (ts - t0_us) as f64 * 1e-6;
        time_of.insert(ts, t);
        ego.push(Sample {
            t,
            state: AgentState {
                pose: Pose::new(x, y, h),
                v: vx,
            },
        });
    }
    fill_speeds(&mut ego);

    // The boxes, on the same clock, in time order.
    let mut tracks: Vec<Track> = Vec::new();
    let mut index: HashMap<String, usize> = HashMap::new();
    let mut last_ts: HashMap<usize, i64> = HashMap::new();
    let boxes = db.rows(
        "lidar_box",
        "SELECT lp.timestamp, lb.track_token, lb.x, lb.y, lb.yaw, lb.vx, lb.vy, \
         lb.length, lb.width, t.token IS NOT NULL, t.length, t.width, c.name, lb.rowid \
         FROM lidar_box AS lb \
         JOIN lidar_pc AS lp ON lp.token = lb.lidar_pc_token \
         LEFT JOIN track AS t ON t.token = lb.track_token \
         LEFT JOIN category AS c ON c.token = t.category_token \
         ORDER BY lp.timestamp, lb.rowid",
        |row| {
            let rowid: i64 = row.get(13).unwrap_or(-1);
            let c = Cells {
                row,
                path,
                at: format!("table lidar_box row {rowid}"),
            };
            let ts = c.i64(0, "timestamp")?;
            let token = c.token(1, "track_token")?;
            let has_track: bool = row.get(9).unwrap_or(false);
            if !has_track {
                return Err(c.bad(
                    "track_token",
                    format!("names no row of table track ({token})"),
                ));
            }
            let x = c.f64(2, "x")?;
            let y = c.f64(3, "y")?;
            let h = c.f64(4, "yaw")?;
            let v = match (c.opt_f64(5, "vx")?, c.opt_f64(6, "vy")?) {
                // lidar_box velocities are in the world frame.
                (Some(vx), Some(vy)) => vx * h.cos() + vy * h.sin(),
                _ => f64::NAN,
            };
            let box_len = c.opt_f64(7, "length")?;
            let box_wid = c.opt_f64(8, "width")?;
            let tc = Cells {
                row,
                path,
                at: format!("table track {token} (for lidar_box row {rowid})"),
            };
            let track_len = tc.opt_f64(10, "length")?;
            let track_wid = tc.opt_f64(11, "width")?;
            let name = match row.get::<_, Option<String>>(12) {
                Ok(Some(name)) => name,
                _ => {
                    return Err(tc.bad(
                        "category_token",
                        "names no row of table category with a name",
                    ));
                }
            };
            Ok((
                ts, rowid, token, x, y, h, v, box_len, box_wid, track_len, track_wid, name,
            ))
        },
    )?;
    for (ts, rowid, token, x, y, h, v, box_len, box_wid, track_len, track_wid, name) in boxes {
        let t = time_of[&ts];
        let i = match index.get(&token) {
            Some(&i) => i,
            None => {
                let Some(kind) = kinds::nuplan_kind(&name) else {
                    return Err(ImportError::invalid(
                        path,
                        format!("table category, name `{name}` (track {token})"),
                        "not a nuPlan category this importer knows (vehicle, bicycle, \
                         pedestrian, traffic_cone, barrier, czone_sign, generic_object)",
                    ));
                };
                let positive = |v: Option<f64>| v.filter(|v| v.is_finite() && *v > 0.0);
                let (length, width) = match (positive(track_len), positive(track_wid)) {
                    (Some(l), Some(w)) => (l, w),
                    _ => match (positive(box_len), positive(box_wid)) {
                        (Some(l), Some(w)) => (l, w),
                        _ => kinds::nominal_box(kind),
                    },
                };
                index.insert(token.clone(), tracks.len());
                tracks.push(Track {
                    token: token.clone(),
                    kind,
                    length,
                    width,
                    samples: Vec::new(),
                });
                tracks.len() - 1
            }
        };
        if last_ts.insert(i, ts) == Some(ts) {
            return Err(ImportError::invalid(
                path,
                format!("table lidar_box row {rowid}"),
                format!("track {token} has two boxes in the same lidar_pc (timestamp {ts})"),
            ));
        }
        tracks[i].samples.push(Sample {
            t,
            state: AgentState {
                pose: Pose::new(x, y, h),
                v,
            },
        });
    }
    for track in &mut tracks {
        fill_speeds(&mut track.samples);
    }
    Ok(Log { t0_us, ego, tracks })
}

/// Replaces missing (NaN) speeds by the finite difference of positions
/// along the heading; a lone sample gets 0.
fn fill_speeds(samples: &mut [Sample]) {
    let n = samples.len();
    for k in 0..n {
        if samples[k].state.v.is_finite() {
            continue;
        }
        let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
        let (pa, pb) = (samples[a], samples[b]);
        let dt = pb.t - pa.t;
        samples[k].state.v = if dt > 0.0 {
            let h = samples[k].state.pose.heading;
            ((pb.state.pose.x - pa.state.pose.x) * h.cos()
                + (pb.state.pose.y - pa.state.pose.y) * h.sin())
                / dt
        } else {
            0.0
        };
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn yaw_of_a_rotation_about_z() {
        let h: f64 = 0.7;
        let y = super::yaw((h / 2.0).cos(), 0.0, 0.0, (h / 2.0).sin());
        assert!((y - h).abs() < 1e-12);
    }
}
