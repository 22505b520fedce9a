//! Abstract evaluation of predicates for the checker: a three-valued
//! value at the moment a predicate starts being checked, and whether it
//! can be true (or false) at some tick while a given planner runs.

use crate::ast::*;
use crate::syntax::printer;

/// Kleene three-valued truth.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Tri {
    True,
    False,
    Unknown,
}

impl Tri {
    fn of(b: bool) -> Tri {
        if b { Tri::True } else { Tri::False }
    }
    fn and(self, o: Tri) -> Tri {
        match (self, o) {
            (Tri::False, _) | (_, Tri::False) => Tri::False,
            (Tri::True, Tri::True) => Tri::True,
            _ => Tri::Unknown,
        }
    }
    fn or(self, o: Tri) -> Tri {
        match (self, o) {
            (Tri::True, _) | (_, Tri::True) => Tri::True,
            (Tri::False, Tri::False) => Tri::False,
            _ => Tri::Unknown,
        }
    }
    fn not(self) -> Tri {
        match self {
            Tri::True => Tri::False,
            Tri::False => Tri::True,
            Tri::Unknown => Tri::Unknown,
        }
    }
}

/// Whether a predicate can be true / false during a phase, and why not.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Reach {
    pub may_true: bool,
    pub may_false: bool,
    pub why_never: Option<String>,
}

/// What is known when a predicate starts being checked.
pub(crate) struct Facts<'a> {
    /// Possible ego lanes at the start; `None` = unknown.
    pub lanes: Option<Vec<usize>>,
    /// Lanes across the road.
    pub lane_count: Option<usize>,
    /// Speed limit.
    pub speed_limit: Option<f64>,
    /// Ego speed at the start, when known.
    pub speed: Option<f64>,
    /// The planner that runs meanwhile (`None` for guards: any).
    pub planner: Option<&'a PlannerCall>,
    /// The longest `elapsed` can get (the timeout).
    pub max_elapsed: f64,
}

#[derive(Debug, Clone, Copy)]
struct Interval {
    lo: f64,
    hi: f64,
}

const ANY: Interval = Interval {
    lo: f64::NEG_INFINITY,
    hi: f64::INFINITY,
};

impl Facts<'_> {
    fn delta(&self) -> i64 {
        self.planner.map_or(0, |p| p.behaviour().lane_delta())
    }

    fn planner_name(&self) -> &'static str {
        self.planner.map_or("any planner", |p| p.behaviour().name())
    }

    /// The value when checking begins.
    pub fn at_start(&self, p: &Predicate) -> Tri {
        match &self.lanes {
            Some(lanes) if !lanes.is_empty() => {
                let mut vals = lanes.iter().map(|&l| self.eval_at(p, Some(l)));
                let first = vals.next().unwrap_or(Tri::Unknown);
                vals.fold(first, |acc, v| if acc == v { acc } else { Tri::Unknown })
            }
            _ => self.eval_at(p, None),
        }
    }

    /// The value at the start with the ego in `lane`.
    pub fn eval_at(&self, p: &Predicate, lane: Option<usize>) -> Tri {
        let n = self.lane_count;
        match p {
            Predicate::All { args } => args
                .iter()
                .fold(Tri::True, |acc, a| acc.and(self.eval_at(a, lane))),
            Predicate::Any { args } => args
                .iter()
                .fold(Tri::False, |acc, a| acc.or(self.eval_at(a, lane))),
            Predicate::Not { arg } => self.eval_at(arg, lane).not(),
            Predicate::Compare { cmp, lhs, rhs } => {
                match (self.start_value(lhs, lane), self.start_value(rhs, lane)) {
                    (Some(a), Some(b)) => Tri::of(cmp.apply(a, b)),
                    _ => Tri::Unknown,
                }
            }
            Predicate::LaneExists { side } => match (side, lane, n) {
                (Neighbour::Left, Some(l), Some(n)) => Tri::of(l + 1 < n),
                (Neighbour::Right, Some(l), _) => Tri::of(l > 0),
                _ => Tri::Unknown,
            },
            Predicate::IsRightmost => lane.map_or(Tri::Unknown, |l| Tri::of(l == 0)),
            Predicate::IsLeftmost => match (lane, n) {
                (Some(l), Some(n)) => Tri::of(l + 1 == n),
                _ => Tri::Unknown,
            },
            Predicate::InLane { lane: r } => match r {
                LaneRef::Target => Tri::of(self.delta() == 0),
                LaneRef::Start => Tri::True,
                LaneRef::Index { index } => {
                    lane.map_or(Tri::Unknown, |l| Tri::of(l == *index as usize))
                }
            },
            Predicate::PlannerIs { .. } => Tri::False,
        }
    }

    fn start_value(&self, q: &Quantity, lane: Option<usize>) -> Option<f64> {
        match q {
            Quantity::Const { value, .. } => Some(*value),
            Quantity::Elapsed | Quantity::Traveled => Some(0.0),
            Quantity::LaneCount => self.lane_count.map(|n| n as f64),
            Quantity::SpeedLimit => self.speed_limit,
            Quantity::Speed => self.speed,
            Quantity::LaneIndex => lane.map(|l| l as f64),
            _ => None,
        }
    }

    /// Lanes reachable from start lane `l` while the planner runs.
    fn reach_from(&self, l: usize) -> Vec<usize> {
        let t = l as i64 + self.delta();
        let mut out = vec![l];
        let legal = t >= 0 && self.lane_count.is_none_or(|n| (t as usize) < n);
        if t != l as i64 && legal {
            out.push(t as usize);
        }
        out
    }

    fn speed_interval(&self) -> Interval {
        let lim = self.speed_limit.unwrap_or(70.0);
        let (s_lo, s_hi) = self.speed.map_or((0.0, lim), |v| (v, v));
        match self.planner {
            Some(PlannerCall::Accelerate { target_speed, .. }) => Interval {
                lo: s_lo.min(*target_speed),
                hi: s_hi.max(target_speed.min(lim)),
            },
            Some(PlannerCall::Decelerate { target_speed, .. }) => Interval {
                lo: s_lo.min(*target_speed),
                hi: s_hi.max(*target_speed),
            },
            Some(other) => Interval {
                lo: 0.0,
                hi: s_hi.max(other.target_speed().unwrap_or(lim).min(lim)),
            },
            None => Interval {
                lo: 0.0,
                hi: s_hi.max(lim),
            },
        }
    }

    fn interval(&self, q: &Quantity) -> Interval {
        let point = |v: f64| Interval { lo: v, hi: v };
        match q {
            Quantity::Const { value, .. } => point(*value),
            Quantity::Elapsed => Interval {
                lo: 0.0,
                hi: self.max_elapsed,
            },
            Quantity::Traveled => Interval {
                lo: 0.0,
                hi: f64::INFINITY,
            },
            Quantity::LaneCount => self.lane_count.map_or(ANY, |n| point(n as f64)),
            Quantity::SpeedLimit => self.speed_limit.map_or(ANY, point),
            Quantity::Speed => self.speed_interval(),
            Quantity::LaneIndex => match &self.lanes {
                Some(ls) if !ls.is_empty() => {
                    let all: Vec<usize> = ls.iter().flat_map(|&l| self.reach_from(l)).collect();
                    Interval {
                        lo: all.iter().copied().min().unwrap_or(0) as f64,
                        hi: all.iter().copied().max().unwrap_or(0) as f64,
                    }
                }
                _ => ANY,
            },
            _ => ANY,
        }
    }

    /// Whether `p` can be true / false at some tick while the planner runs.
    pub fn during(&self, p: &Predicate) -> Reach {
        match p {
            Predicate::All { args } | Predicate::Any { args } => {
                let all = matches!(p, Predicate::All { .. });
                let rs: Vec<Reach> = args.iter().map(|a| self.during(a)).collect();
                let why = rs.iter().find_map(|r| r.why_never.clone());
                if all {
                    let may_true = rs.iter().all(|r| r.may_true);
                    Reach {
                        may_true,
                        may_false: rs.iter().any(|r| r.may_false),
                        why_never: if may_true { None } else { why },
                    }
                } else {
                    let may_true = rs.iter().any(|r| r.may_true);
                    Reach {
                        may_true,
                        may_false: rs.iter().all(|r| r.may_false),
                        why_never: if may_true {
                            None
                        } else {
                            Some(
                                rs.iter()
                                    .filter_map(|r| r.why_never.clone())
                                    .collect::<Vec<_>>()
                                    .join("; "),
                            )
                        },
                    }
                }
            }
            Predicate::Not { arg } => {
                let r = self.during(arg);
                Reach {
                    may_true: r.may_false,
                    may_false: r.may_true,
                    why_never: (!r.may_false).then(|| {
                        format!(
                            "`{}` always holds while `{}` runs",
                            printer::predicate(arg),
                            self.planner_name()
                        )
                    }),
                }
            }
            Predicate::Compare { cmp, lhs, rhs } => self.compare_during(p, *cmp, lhs, rhs),
            Predicate::PlannerIs { .. } => Reach {
                may_true: true,
                may_false: true,
                why_never: None,
            },
            _ => self.lane_fact_during(p),
        }
    }

    fn compare_during(&self, p: &Predicate, cmp: CmpOp, lhs: &Quantity, rhs: &Quantity) -> Reach {
        let text = printer::predicate(p);
        // Monotone speed: it does not rise while decelerating, nor fall
        // while accelerating, so a comparison in the other direction can
        // only hold if it holds at the start.
        let speed_cmp = match (lhs, rhs) {
            (Quantity::Speed, Quantity::Const { .. }) => Some(cmp),
            (Quantity::Const { .. }, Quantity::Speed) => Some(cmp.flipped()),
            _ => None,
        };
        if let (Some(op), Some(planner)) = (speed_cmp, self.planner) {
            let rising = matches!(op, CmpOp::Gt | CmpOp::Ge);
            let blocked = match planner {
                PlannerCall::Decelerate { .. } if rising => {
                    Some("the speed does not rise while decelerating")
                }
                PlannerCall::Accelerate { .. } if !rising => {
                    Some("the speed does not fall while accelerating")
                }
                _ => None,
            };
            if let Some(reason) = blocked
                && self.eval_at(p, None) != Tri::True
            {
                return Reach {
                    may_true: false,
                    may_false: true,
                    why_never: Some(format!(
                        "{reason}, so `{text}` can hold only if it already holds at the start"
                    )),
                };
            }
        }
        let (a, b) = (self.interval(lhs), self.interval(rhs));
        let (may_true, may_false) = match cmp {
            CmpOp::Lt => (a.lo < b.hi, a.hi >= b.lo),
            CmpOp::Le => (a.lo <= b.hi, a.hi > b.lo),
            CmpOp::Gt => (a.hi > b.lo, a.lo <= b.hi),
            CmpOp::Ge => (a.hi >= b.lo, a.lo < b.hi),
        };
        let why_never = (!may_true).then(|| {
            let q = if matches!(lhs, Quantity::Const { .. }) {
                rhs
            } else {
                lhs
            };
            let iv = self.interval(q);
            format!(
                "`{}` stays within {} to {} while `{}` runs, so `{text}` never holds",
                printer::quantity(q),
                iv.lo,
                iv.hi,
                self.planner_name()
            )
        });
        Reach {
            may_true,
            may_false,
            why_never,
        }
    }

    fn lane_fact_during(&self, p: &Predicate) -> Reach {
        let Some(lanes) = self.lanes.as_ref().filter(|l| !l.is_empty()) else {
            return Reach {
                may_true: true,
                may_false: true,
                why_never: None,
            };
        };
        let n = self.lane_count;
        let delta = self.delta();
        let (mut may_true, mut may_false) = (false, false);
        let mut seen: Vec<usize> = Vec::new();
        for &s in lanes {
            for x in self.reach_from(s) {
                seen.push(x);
                let v = match p {
                    Predicate::LaneExists {
                        side: Neighbour::Left,
                    } => n.map_or(Tri::Unknown, |n| Tri::of(x + 1 < n)),
                    Predicate::LaneExists {
                        side: Neighbour::Right,
                    } => Tri::of(x > 0),
                    Predicate::IsRightmost => Tri::of(x == 0),
                    Predicate::IsLeftmost => n.map_or(Tri::Unknown, |n| Tri::of(x + 1 == n)),
                    Predicate::InLane { lane } => match lane {
                        LaneRef::Target => Tri::of(x as i64 == s as i64 + delta),
                        LaneRef::Start => Tri::of(x == s),
                        LaneRef::Index { index } => Tri::of(x == *index as usize),
                    },
                    _ => Tri::Unknown,
                };
                may_true |= v != Tri::False;
                may_false |= v != Tri::True;
            }
        }
        seen.sort();
        seen.dedup();
        let why_never = (!may_true).then(|| {
            format!(
                "the ego can only be in lane(s) {seen:?} while `{}` runs, so `{}` never holds",
                self.planner_name(),
                printer::predicate(p)
            )
        });
        Reach {
            may_true,
            may_false,
            why_never,
        }
    }
}
