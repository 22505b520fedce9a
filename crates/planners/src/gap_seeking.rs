//! Lining up with a gap while a lane change waits.
//!
//! While the change is Blocked the ego keeps its lane, but rather than
//! cruising at the normal speed (and so never meeting a gap in a target lane
//! that moves with it) it aims its speed at the nearest *workable* gap:
//!
//! 1. The target lane's vehicles, sorted along the lane, split it into gaps:
//!    between consecutive vehicles, behind the last one and ahead of the
//!    first one (open gaps). A closed gap is workable when its free length
//!    holds the ego plus the front and rear clearances
//!    `max(g_acc, g_min + τ_c v_g) + margin` at the gap's speed v_g.
//! 2. Each workable gap has an aim point for the ego's box centre: midway
//!    in a closed gap, one clearance (plus margin) past the last vehicle's
//!    bumper for an open gap. Lining up at Δs = s_aim − s_ego takes about
//!    |Δs| / Δv, where Δv is the relative speed the ego may use: up to the
//!    speed cap (target, lane limits) minus v_g when the gap is ahead, down
//!    to `max_slowdown` below v_g when behind. A gap ahead beyond the room
//!    the own-lane leader leaves (at the own headway) is out of reach when
//!    that leader is no faster than the gap.
//! 3. The quickest gap wins (ties: the nearer, then the one behind), and the
//!    speed target is `v_g + clamp(k Δs, −max_slowdown, max_speedup)`, within
//!    `[0, cap]`. The planner's ramp and QP limits keep the approach
//!    comfortable and the own-lane leader rows keep it safe; once the gap is
//!    alongside at matching speed, gap acceptance passes and the change
//!    starts.

/// Tuning of gap seeking.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeekConfig {
    /// Extra clearance beyond the acceptance thresholds on each side (m).
    pub margin: f64,
    /// Position gain k of the speed target (1/s).
    pub gain: f64,
    /// Largest speed above the gap's speed used to catch up (m/s).
    pub max_speedup: f64,
    /// Largest speed below the gap's speed used to drop back (m/s).
    pub max_slowdown: f64,
    /// Lined up: within `margin` of the aim at a relative speed below
    /// this (m/s).
    pub min_rel_speed: f64,
    /// Rate at which the ego's speed is assumed to change when judging how
    /// quickly a gap is lined up (m/s², the keep-lane ramp rate).
    pub accel: f64,
}

/// Which side(s) a gap is bounded on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum GapKind {
    /// Between two vehicles.
    Closed,
    /// Ahead of the first vehicle (no vehicle in front).
    Ahead,
    /// Behind the last vehicle (no vehicle behind).
    Behind,
}

impl GapKind {
    /// Whether the ego `x` behind the aim at relative speed `u` is lined
    /// up: a closed gap needs the aim within `margin` at a relative speed
    /// under `tol`; an open gap only needs the aim passed (within `margin`)
    /// and the bounding vehicle not being closed on faster than `tol`.
    fn lined_up(self, x: f64, u: f64, margin: f64, tol: f64) -> bool {
        match self {
            GapKind::Closed => x.abs() <= margin && u.abs() <= tol,
            GapKind::Ahead => x <= margin && u >= -tol,
            GapKind::Behind => x >= -margin && u <= tol,
        }
    }
}

/// Step of the line-up forecast (s).
const SIM_DT: f64 = 0.2;
/// Gaps not lined up within this time are out of reach (s).
const SIM_HORIZON: f64 = 40.0;

impl Default for SeekConfig {
    fn default() -> Self {
        Self {
            margin: 1.0,
            gain: 0.3,
            max_speedup: 8.0,
            max_slowdown: 5.0,
            min_rel_speed: 1.0,
            accel: 1.0,
        }
    }
}

/// A target-lane vehicle along the ego's lane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaneCar {
    /// Box-centre arc length (m).
    pub s: f64,
    /// Half its box length (m).
    pub half_length: f64,
    /// Speed along the lane (m/s).
    pub speed: f64,
}

/// What gap seeking needs besides the target lane's vehicles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeekInput {
    /// The ego's box-centre arc length (m).
    pub ego_s: f64,
    /// The ego's speed along the lane (m/s).
    pub ego_speed: f64,
    /// Half the ego's box length (m).
    pub ego_half_length: f64,
    /// Speed cap: the command's target and both lanes' limits (m/s).
    pub cap: f64,
    /// Acceptance minimum front and rear gaps (m).
    pub min_gap: f64,
    /// Gap-row minimum gap g_min (m).
    pub row_gap: f64,
    /// Gap-row headway τ_c (s).
    pub change_headway: f64,
    /// The own-lane leader: (bumper gap (m), speed (m/s)).
    pub lead: Option<(f64, f64)>,
    /// The own-lane headway τ (s).
    pub headway: f64,
}

/// The chosen gap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Seek {
    /// Aim point minus the ego's position (m); positive: gap ahead.
    pub ds: f64,
    /// The gap's speed (m/s).
    pub gap_speed: f64,
    /// The speed target (m/s).
    pub speed: f64,
}

impl SeekConfig {
    /// The band of ego speed minus gap speed the ego may use (m/s): down to
    /// `max_slowdown` below the gap (not below standstill), up to
    /// `max_speedup` above it (not above the cap).
    fn rel_band(&self, vg: f64, cap: f64) -> (f64, f64) {
        let lo = -self.max_slowdown.min(vg.max(0.0));
        let hi = self.max_speedup.min(cap - vg).max(lo);
        (lo, hi)
    }

    /// The relative speed command at `x` from the aim: the P-law `k x` for
    /// a closed gap; for an open gap ahead the most the band allows (there
    /// is nothing in front to match); for an open gap behind the least
    /// until the aim is passed, then the gap's speed (nothing behind to
    /// match).
    fn rel_command(&self, kind: GapKind, x: f64, lo: f64, hi: f64) -> f64 {
        match kind {
            GapKind::Closed => (self.gain * x).clamp(lo, hi),
            GapKind::Ahead => hi,
            GapKind::Behind if x < 0.0 => lo,
            GapKind::Behind => 0.0_f64.clamp(lo, hi),
        }
    }

    /// Time to line up with an aim point `ds` ahead at relative speed `u0`,
    /// following the seeking law (relative speed command `k x` within
    /// `[lo, hi]`, approached at `accel`), in steps of `SIM_DT`: lined up
    /// once within `margin` at a relative speed under `min_rel_speed`.
    /// `None` when not lined up within `SIM_HORIZON`.
    fn line_up_time(&self, kind: GapKind, ds: f64, u0: f64, lo: f64, hi: f64) -> Option<f64> {
        let (mut x, mut u) = (ds, u0);
        let dv = self.accel * SIM_DT;
        for k in 0..=(SIM_HORIZON / SIM_DT).round() as usize {
            if kind.lined_up(x, u, self.margin, self.min_rel_speed) {
                return Some(k as f64 * SIM_DT);
            }
            let cmd = self.rel_command(kind, x, lo, hi);
            u += (cmd - u).clamp(-dv, dv);
            x -= u * SIM_DT;
        }
        None
    }

    /// The speed target towards the quickest workable gap, or `None` when
    /// no gap can be reached. `cars` may come in any order.
    pub fn seek(&self, input: &SeekInput, cars: &[LaneCar]) -> Option<Seek> {
        let mut cars: Vec<LaneCar> = cars
            .iter()
            .copied()
            .filter(|c| c.s.is_finite() && c.speed.is_finite())
            .collect();
        cars.sort_by(|a, b| a.s.total_cmp(&b.s));
        let clearance = |v: f64| {
            input
                .min_gap
                .max(input.row_gap + input.change_headway * v.max(0.0))
                + self.margin
        };
        let eh = input.ego_half_length;
        // (aim point, gap speed) of every workable gap, rear to front.
        let mut gaps: Vec<(f64, f64, GapKind)> = Vec::with_capacity(cars.len() + 1);
        match (cars.first(), cars.last()) {
            (Some(first), Some(last)) => {
                let v = first.speed;
                gaps.push((
                    first.s - first.half_length - clearance(v) - eh,
                    v,
                    GapKind::Behind,
                ));
                for w in cars.windows(2) {
                    let (r, f) = (w[0], w[1]);
                    let v = 0.5 * (r.speed + f.speed);
                    let lo = r.s + r.half_length + clearance(v) + eh;
                    let hi = f.s - f.half_length - clearance(v) - eh;
                    if lo <= hi {
                        gaps.push((0.5 * (lo + hi), v, GapKind::Closed));
                    }
                }
                let v = last.speed;
                gaps.push((
                    last.s + last.half_length + clearance(v) + eh,
                    v,
                    GapKind::Ahead,
                ));
            }
            _ => return None,
        }
        let mut best: Option<(f64, f64, Seek)> = None;
        for (aim, vg, kind) in gaps {
            let ds = aim - input.ego_s;
            if ds >= 0.0
                && let Some((gap, v_lead)) = input.lead
            {
                let room = gap - input.row_gap - input.headway * vg;
                if v_lead < vg + self.min_rel_speed && ds > room.max(0.0) + self.margin {
                    continue;
                }
            }
            let (lo, hi) = self.rel_band(vg, input.cap);
            let Some(time) = self.line_up_time(kind, ds, input.ego_speed - vg, lo, hi) else {
                continue;
            };
            let speed = (vg + self.rel_command(kind, ds, lo, hi)).clamp(0.0, input.cap.max(0.0));
            let seek = Seek {
                ds,
                gap_speed: vg,
                speed,
            };
            // Strictly quicker wins; equal times keep the earlier (rear) gap
            // unless this one is nearer.
            let better = match best {
                None => true,
                Some((t, d, _)) => time < t || (time == t && ds.abs() < d),
            };
            if better {
                best = Some((time, ds.abs(), seek));
            }
        }
        best.map(|(_, _, s)| s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(ego_s: f64, cap: f64, ego_speed: f64) -> SeekInput {
        SeekInput {
            ego_s,
            ego_speed,
            ego_half_length: 2.5,
            cap,
            min_gap: 3.0,
            row_gap: 2.0,
            change_headway: 0.6,
            lead: None,
            headway: 1.5,
        }
    }

    fn car(s: f64, speed: f64) -> LaneCar {
        LaneCar {
            s,
            half_length: 2.0,
            speed,
        }
    }

    #[test]
    fn no_cars_no_seek() {
        assert_eq!(
            SeekConfig::default().seek(&input(0.0, 20.0, 0.0), &[]),
            None
        );
    }

    #[test]
    fn line_up_forecast_follows_the_seeking_law() {
        let cfg = SeekConfig::default();
        // Already there.
        let c = GapKind::Closed;
        assert_eq!(cfg.line_up_time(c, 0.0, 0.0, -5.0, 8.0), Some(0.0));
        // On the law's curve (u = k x = 3 m/s at 10 m, the 0.2 m/s step
        // limit never binds): x shrinks by 1 - k dt = 0.94 a step, and is
        // under 1 m (u = 0.3 m/s) after ceil(ln 0.1 / ln 0.94) = 38 steps.
        let t = cfg.line_up_time(c, 10.0, 3.0, -5.0, 8.0).unwrap();
        assert!((t - 7.6).abs() < 1e-9, "{t}");
        // A band that allows no approach never lines up.
        assert_eq!(cfg.line_up_time(c, 10.0, 0.0, -5.0, 0.0), None);
        // An open gap ahead at full speedup: u ramps 0 → 2 m/s in 10 steps
        // covering 0.04·(1 + … + 10) = 2.2 m, then 0.4 m a step: the
        // remaining 10.1 - 1 - 2.2 = 6.9 m take 18 steps; 28 steps = 5.6 s.
        let t = cfg
            .line_up_time(GapKind::Ahead, 10.1, 0.0, -5.0, 2.0)
            .unwrap();
        assert!((t - 5.6).abs() < 1e-9, "{t}");
    }

    #[test]
    fn platoon_alongside_at_the_limit_drops_back_behind_it() {
        // Cars every 12 m at 20 m/s (= the cap, and the ego's speed) from
        // s = -6 to 30: no closed gap is workable (clearance 2 + 0.6·20 + 1
        // = 15 m a side), the open gap ahead cannot be caught at the cap,
        // so the one behind wins.
        let cars: Vec<_> = (0..4).map(|i| car(-6.0 + 12.0 * i as f64, 20.0)).collect();
        let s = SeekConfig::default()
            .seek(&input(0.0, 20.0, 20.0), &cars)
            .unwrap();
        // Aim: -6 - 2 - 15 - 2.5 = -25.5.
        assert!((s.ds + 25.5).abs() < 1e-12, "{s:?}");
        assert_eq!(s.gap_speed, 20.0);
        // 20 + clamp(0.3·(-25.5), -5, 0) = 15.
        assert!((s.speed - 15.0).abs() < 1e-12, "{s:?}");
    }

    #[test]
    fn passing_a_slow_car_goes_on_to_the_gap_ahead_of_it() {
        // Ego at 25 m/s, a 15 m/s car 15 m ahead in the target lane
        // (clearance 2 + 9 + 1 = 12 m): the aim behind it (15 - 2 - 12 - 2.5
        // = -1.5 m) is near but needs 10 m/s shed first; the one ahead of
        // it (15 + 16.5 = 31.5 m) is on the way. Speed 15 + min(9.45, 8) = 23.
        let s = SeekConfig::default()
            .seek(&input(0.0, 25.0, 25.0), &[car(15.0, 15.0)])
            .unwrap();
        assert!((s.ds - 31.5).abs() < 1e-12, "{s:?}");
        assert!((s.speed - 23.0).abs() < 1e-12, "{s:?}");
    }

    #[test]
    fn slow_platoon_is_overtaken_within_the_cap() {
        // The same platoon at 12 m/s with the ego at 12 m/s, cap 20
        // (clearance 2 + 7.2 + 1 = 10.2 m): from s = 0 the gap behind
        // (-6 - 2 - 10.2 - 2.5 = -20.7 m: 5 s ramping to -5 m/s cover 13 m,
        // 7 steps more, 6.4 s) is quicker than the one ahead (30 + 2 + 10.2
        // + 2.5 = 44.7 m: 8 s ramping to 8 m/s cover 32.8 m, 7 steps more,
        // 9.4 s): speed 12 - 5 = 7.
        let cars: Vec<_> = (0..4).map(|i| car(-6.0 + 12.0 * i as f64, 12.0)).collect();
        let cfg = SeekConfig::default();
        let s = cfg.seek(&input(0.0, 20.0, 12.0), &cars).unwrap();
        assert!((s.ds + 20.7).abs() < 1e-9, "{s:?}");
        assert!((s.speed - 7.0).abs() < 1e-9, "{s:?}");
        // From s = 20 the gap ahead (24.7 m: 34 ramp steps, 6.8 s) beats
        // the one behind (40.7 m: 25 + 27 steps, 10.4 s): speed
        // 12 + min(8, 20 - 12) = 20, the cap.
        let s = cfg.seek(&input(20.0, 20.0, 12.0), &cars).unwrap();
        assert!((s.ds - 24.7).abs() < 1e-9, "{s:?}");
        assert!((s.speed - 20.0).abs() < 1e-9, "{s:?}");
        // A cap of 12.5 allows 0.5 m/s of catch-up: 24.7 m take over 40 s,
        // out of reach, so the ego drops back instead.
        let s = cfg.seek(&input(20.0, 12.5, 12.0), &cars).unwrap();
        assert!((s.ds + 40.7).abs() < 1e-9, "{s:?}");
        assert!((s.speed - 7.0).abs() < 1e-9, "{s:?}");
    }

    #[test]
    fn closed_gap_is_aimed_at_its_middle() {
        // Rear at -20, front at 30, both 10 m/s like the ego: clearance
        // 2 + 6 + 1 = 9, free for the centre from -20 + 2 + 9 + 2.5 = -6.5
        // to 30 - 2 - 9 - 2.5 = 16.5, middle 5; speed 10 + 0.3·5 = 11.5.
        let cars = [car(30.0, 10.0), car(-20.0, 10.0)];
        let s = SeekConfig::default()
            .seek(&input(0.0, 20.0, 10.0), &cars)
            .unwrap();
        assert!((s.ds - 5.0).abs() < 1e-12, "{s:?}");
        assert!((s.speed - 11.5).abs() < 1e-12, "{s:?}");
    }

    #[test]
    fn own_leader_blocks_a_gap_ahead() {
        // Gap ahead 24.7 m away, but a 10 m/s leader 15 m ahead leaves
        // 15 - 2 - 1.5·12 < 0 m of room: the gap behind is taken instead.
        let cars: Vec<_> = (0..4).map(|i| car(-6.0 + 12.0 * i as f64, 12.0)).collect();
        let mut inp = input(20.0, 20.0, 12.0);
        inp.lead = Some((15.0, 10.0));
        let s = SeekConfig::default().seek(&inp, &cars).unwrap();
        assert!((s.ds + 40.7).abs() < 1e-9, "{s:?}");
    }
}
