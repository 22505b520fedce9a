//! nuPlan closed-loop metrics (in progress).
