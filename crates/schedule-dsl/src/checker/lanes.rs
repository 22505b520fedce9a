//! Lane dataflow: the set of lanes the ego can be in when each step is
//! entered, computed to a fixpoint over `next`, timeouts, repeats and
//! guard jumps. A lane change counts as done after completion only if the
//! completion predicate implies it (`in_lane(target)` or
//! `planner_is(done)`); otherwise both lanes are possible.

use super::StepIndex;
use super::facts::{Facts, Tri};
use crate::ast::*;
use crate::context::Context;
use std::collections::BTreeSet;

/// A set of lane indices.
pub(crate) type Lanes = BTreeSet<usize>;

/// The result of the dataflow.
pub(crate) struct Flow {
    /// Lanes possible when each step is entered (empty: never entered).
    pub entry: Vec<Lanes>,
    /// For repeated steps: the first run (1-based) that may start in a lane
    /// it cannot leave in its direction.
    pub bad_run: Vec<Option<u32>>,
    /// Lanes across the road.
    pub lane_count: usize,
}

/// Whether completing `done` implies the lane change happened.
pub(crate) fn implies_change(done: &Predicate) -> bool {
    match done {
        Predicate::InLane {
            lane: LaneRef::Target,
        }
        | Predicate::PlannerIs {
            status: PlannerStatus::Done,
        } => true,
        Predicate::All { args } => args.iter().any(implies_change),
        Predicate::Any { args } => !args.is_empty() && args.iter().all(implies_change),
        _ => false,
    }
}

struct Transfer {
    done: Lanes,
    during: Lanes,
    bad_run: Option<u32>,
}

impl Flow {
    /// Runs the dataflow; `None` when the context lacks the lane count or
    /// the ego lane.
    pub fn compute(s: &Schedule, ctx: &Context, index: &StepIndex<'_>) -> Option<Flow> {
        let n = ctx.lane_count?;
        let ego = ctx.ego_lane?;
        if s.steps.is_empty() || n == 0 {
            return None;
        }
        let steps = s.steps.len();
        let mut entry: Vec<Lanes> = vec![Lanes::new(); steps];
        let mut bad_run: Vec<Option<u32>> = vec![None; steps];
        entry[0].insert(ego.min(n - 1));
        for _round in 0..64 {
            let mut changed = false;
            let mut seen_anywhere = Lanes::new();
            for i in 0..steps {
                if entry[i].is_empty() {
                    continue;
                }
                let st = &s.steps[i];
                let t = transfer(st, &entry[i], n, ctx);
                seen_anywhere.extend(t.during.iter().copied());
                bad_run[i] = t.bad_run;
                let mut add = |target: usize, lanes: &Lanes| {
                    for &l in lanes {
                        changed |= entry[target].insert(l);
                    }
                };
                let next = st.next.as_deref().and_then(|id| index.get(id));
                if let Some(j) = next {
                    add(j, &t.done);
                }
                match &st.timeout.then {
                    OnTimeout::Skip => {
                        if let Some(j) = next {
                            add(j, &t.during);
                        }
                    }
                    OnTimeout::Goto { step } => {
                        if let Some(j) = index.get(step) {
                            add(j, &t.during);
                        }
                    }
                    OnTimeout::Abort => {}
                }
            }
            for guard in &s.guards {
                let GuardAction::Goto { step } = &guard.then else {
                    continue;
                };
                let Some(j) = index.get(step) else { continue };
                for &l in &seen_anywhere {
                    let f = Facts {
                        lanes: Some(vec![l]),
                        lane_count: Some(n),
                        speed_limit: ctx.speed_limit,
                        speed: None,
                        planner: None,
                        max_elapsed: f64::INFINITY,
                    };
                    if f.at_start(&guard.when) != Tri::False {
                        changed |= entry[j].insert(l);
                    }
                }
            }
            if !changed {
                break;
            }
        }
        Some(Flow {
            entry,
            bad_run,
            lane_count: n,
        })
    }
}

fn transfer(st: &Step, entry: &Lanes, n: usize, ctx: &Context) -> Transfer {
    let d = st.plan.behaviour().lane_delta();
    let implies = implies_change(&st.done);
    let mut done = Lanes::new();
    let mut during: Lanes = entry.clone();
    let mut bad_run = None;
    // One run of the planner from lane `l`: the lanes it may end in.
    let mut run = |l: usize, k: u32, during: &mut Lanes| -> Vec<usize> {
        if d == 0 {
            return vec![l];
        }
        let t = l as i64 + d;
        if t < 0 || t as usize >= n {
            bad_run.get_or_insert(k);
            return vec![l];
        }
        let t = t as usize;
        during.insert(t);
        if implies { vec![t] } else { vec![l, t] }
    };
    match &st.repeat {
        None => {
            for &l in entry {
                done.extend(run(l, 1, &mut during));
            }
        }
        Some(r) => {
            let max = r.max_times.clamp(1, super::structure::MAX_REPEAT);
            let mut frontier = entry.clone();
            for k in 0..max {
                let mut next = Lanes::new();
                for &l in &frontier {
                    let f = Facts {
                        lanes: Some(vec![l]),
                        lane_count: Some(n),
                        speed_limit: ctx.speed_limit,
                        speed: None,
                        planner: Some(&st.plan),
                        max_elapsed: st.timeout.after,
                    };
                    match f.at_start(&r.until) {
                        Tri::True => {
                            done.insert(l);
                            continue;
                        }
                        Tri::Unknown => {
                            done.insert(l);
                        }
                        Tri::False => {}
                    }
                    for l2 in run(l, k + 1, &mut during) {
                        if k + 1 == max {
                            done.insert(l2);
                        } else {
                            next.insert(l2);
                        }
                    }
                }
                frontier = next;
            }
        }
    }
    Transfer {
        done,
        during,
        bad_run,
    }
}
