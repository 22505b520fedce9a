//! Cooperative cancellation of a benchmark invocation: the one mechanism
//! behind Ctrl-C in the CLI (a SIGINT/SIGTERM handler sets the token) and
//! in the Python wheel (the caller's thread polls for signals and sets it).
//!
//! The runner looks at the token before it starts each run: runs already
//! under way finish and are written, no new run starts, and the runner
//! returns [`crate::runner::BenchError::Cancelled`] with every finished
//! record kept in `results.jsonl`, so the next invocation resumes.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// A shared cancellation flag. Clones observe the same flag.
#[derive(Debug, Clone, Default)]
pub struct Cancel(Arc<AtomicBool>);

impl Cancel {
    /// A token that is not cancelled.
    pub fn new() -> Self {
        Self::default()
    }

    /// Asks every holder to stop; idempotent.
    pub fn cancel(&self) {
        self.0.store(true, Ordering::SeqCst);
    }

    /// Whether [`Cancel::cancel`] has been called on any clone.
    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::SeqCst)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clones_share_the_flag() {
        let a = Cancel::new();
        let b = a.clone();
        assert!(!b.is_cancelled());
        a.cancel();
        assert!(b.is_cancelled());
        a.cancel();
        assert!(a.is_cancelled());
    }
}
