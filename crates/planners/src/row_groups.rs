//! Optional row groups: leave out the rows that rarely bind, and add them
//! back only when the solution needs them.
//!
//! Some groups of inequality rows — the lane corridor and the |d̈| bound
//! while lane keeping, the ḋ bound away from standstill, v ≥ 0 away from a
//! stop — are inactive on almost every tick, yet each row costs time in
//! every interior-point iteration. A QP is therefore first solved without
//! the optional groups that were not needed recently. If its solution
//! satisfies the omitted rows it is also the optimum of the full problem
//! (the relaxed feasible set contains the full one, and its optimum lies in
//! the full one); otherwise the violated groups are added and the QP is
//! solved again. A group that was needed stays in for the next
//! [`ActiveGroups::HOLD`] calls, so a maneuver that keeps a row active does
//! not pay for two solves on every tick.
//!
//! Each combination of groups is a different sparsity pattern, hence its
//! own Clarabel solver, built on first use and reused after that. The
//! choice depends only on the previous calls, so runs stay deterministic.

/// Which optional groups to include next, with a hold counter per group.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ActiveGroups {
    hold: Vec<u32>,
}

impl ActiveGroups {
    /// Calls a needed group stays included.
    pub const HOLD: u32 = 20;

    /// Tracking for `groups` optional groups (bit i = group i).
    pub fn new(groups: usize) -> Self {
        Self {
            hold: vec![0; groups],
        }
    }

    /// The groups to start the next solve with: those still held, plus
    /// `forced`.
    pub fn start_mask(&self, forced: u32) -> u32 {
        self.hold
            .iter()
            .enumerate()
            .filter(|(_, h)| **h > 0)
            .fold(forced, |m, (i, _)| m | (1 << i))
    }

    /// Records that the groups in `mask` were needed: hold them.
    pub fn needed(&mut self, mask: u32) {
        for (i, h) in self.hold.iter_mut().enumerate() {
            if mask & (1 << i) != 0 {
                *h = Self::HOLD;
            }
        }
    }

    /// Ends a call: every hold counts down by one.
    pub fn end_call(&mut self) {
        for h in &mut self.hold {
            *h = h.saturating_sub(1);
        }
    }
}

/// Solver figures summed over the solves of one call.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CallStats {
    /// QPs solved (1, or more when omitted groups had to be added).
    pub solves: u32,
    /// Interior-point iterations over those solves.
    pub iterations: u32,
    /// Wall time inside Clarabel's `solve()` (s); benchmarks only.
    pub seconds: f64,
    /// Objective of the final solve.
    pub objective: f64,
}

impl CallStats {
    /// Adds one solve's figures.
    pub fn add(&mut self, st: &crate::qp::QpStats) {
        self.solves += 1;
        self.iterations += st.iterations;
        self.seconds += st.solve_time;
        self.objective = st.objective;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn needed_groups_are_held_then_released() {
        let mut g = ActiveGroups::new(3);
        assert_eq!(g.start_mask(0b100), 0b100);
        g.needed(0b001);
        g.end_call();
        assert_eq!(g.start_mask(0), 0b001);
        for _ in 0..ActiveGroups::HOLD - 1 {
            g.end_call();
        }
        assert_eq!(g.start_mask(0), 0);
    }
}
