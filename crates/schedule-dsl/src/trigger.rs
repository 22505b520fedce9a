//! Triggers: a predicate with an optional `for` debounce, observed once
//! per tick on the simulation clock.

use crate::ast::Predicate;
use crate::eval::{AtomValue, Env};

/// Tolerance for comparing simulation times (s), so that 0.1 s ticks add
/// up to whole durations despite floating-point rounding.
pub const TIME_EPS: f64 = 1e-6;

/// A firing: the tick's atom values and since when the predicate held.
#[derive(Debug, Clone, PartialEq)]
pub struct Firing {
    /// Atom values at the firing tick.
    pub values: Vec<AtomValue>,
    /// Time at which the predicate began to hold continuously (s).
    pub since: f64,
}

/// A predicate that must hold continuously for `debounce` seconds.
#[derive(Debug, Clone, PartialEq)]
pub struct Trigger {
    pred: Predicate,
    debounce: f64,
    since: Option<f64>,
}

impl Trigger {
    /// A trigger on `pred`, debounced by `debounce` seconds (none: fires on
    /// the first tick it holds).
    pub fn new(pred: Predicate, debounce: Option<f64>) -> Trigger {
        Trigger {
            pred,
            debounce: debounce.unwrap_or(0.0),
            since: None,
        }
    }

    /// Observes one tick at `time`; fires when the predicate has held from
    /// some tick at `since` to this one with `time - since >= debounce`.
    pub fn observe(&mut self, env: &Env<'_>, time: f64) -> Option<Firing> {
        if !env.holds(&self.pred) {
            self.since = None;
            return None;
        }
        let since = *self.since.get_or_insert(time);
        (time - since >= self.debounce - TIME_EPS).then(|| Firing {
            values: env.explain(&self.pred),
            since,
        })
    }
}

/// Whether a timeout of `after` seconds from `entered` has expired at
/// `time`.
pub fn timed_out(entered: f64, time: f64, after: f64) -> bool {
    time - entered >= after - TIME_EPS
}
