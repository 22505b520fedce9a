//! Retry policy for transient failures: exponential backoff with jitter, honouring `Retry-After`.

use std::time::Duration;

use rand::Rng;

/// When and how long to wait before retrying a transient failure
/// (see [`crate::LlmError::is_transient`]).
#[derive(Debug, Clone, PartialEq)]
pub struct RetryPolicy {
    /// Total tries per request, the first one included (at least 1).
    pub max_attempts: u32,
    /// Backoff before the first retry; doubled for every further retry.
    pub base_delay: Duration,
    /// Upper bound of every wait, a server's `Retry-After` included: a server asking for
    /// longer waits this long, so no server can hold a call beyond
    /// [`RetryPolicy::max_total_delay`] plus the request timeouts.
    pub max_delay: Duration,
}

impl Default for RetryPolicy {
    /// 4 attempts, backoff 0.5 s, 1 s, 2 s (each jittered), capped at 30 s.
    fn default() -> Self {
        Self {
            max_attempts: 4,
            base_delay: Duration::from_millis(500),
            max_delay: Duration::from_secs(30),
        }
    }
}

impl RetryPolicy {
    /// A policy that never retries.
    pub fn none() -> Self {
        Self {
            max_attempts: 1,
            ..Self::default()
        }
    }

    /// The wait before retry number `retry` (1 = first retry). A server-given `Retry-After`
    /// wins, capped at `max_delay`; otherwise `base_delay * 2^(retry-1)`, capped at
    /// `max_delay`, with "equal jitter": uniformly drawn from the upper half of that value.
    pub fn delay(&self, retry: u32, retry_after: Option<Duration>) -> Duration {
        if let Some(after) = retry_after {
            return after.min(self.max_delay);
        }
        let exp = self
            .base_delay
            .saturating_mul(1u32 << retry.saturating_sub(1).min(30));
        let cap = exp.min(self.max_delay);
        cap / 2 + cap.mul_f64(rand::rng().random_range(0.0..=0.5))
    }

    /// The longest a call can spend waiting between its tries: `max_attempts - 1` waits of
    /// at most `max_delay` each. A call's worst case is this plus `max_attempts` request
    /// timeouts.
    pub fn max_total_delay(&self) -> Duration {
        self.max_delay
            .saturating_mul(self.max_attempts.saturating_sub(1))
    }
}

/// Parses a `Retry-After` header given in (possibly fractional) seconds; HTTP dates, negative
/// and non-finite values are ignored, and values too large for a [`Duration`] (a hostile
/// `1e300`) are ignored too rather than panicking.
pub fn parse_retry_after(value: &str) -> Option<Duration> {
    value
        .trim()
        .parse::<f64>()
        .ok()
        .filter(|s| s.is_finite() && *s >= 0.0)
        .and_then(|s| Duration::try_from_secs_f64(s).ok())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn backoff_doubles_within_jitter_bounds_and_respects_cap() {
        let p = RetryPolicy {
            max_attempts: 5,
            base_delay: Duration::from_millis(100),
            max_delay: Duration::from_millis(300),
        };
        for _ in 0..50 {
            let d1 = p.delay(1, None);
            assert!(
                d1 >= Duration::from_millis(50) && d1 <= Duration::from_millis(100),
                "{d1:?}"
            );
            let d2 = p.delay(2, None);
            assert!(
                d2 >= Duration::from_millis(100) && d2 <= Duration::from_millis(200),
                "{d2:?}"
            );
            let d4 = p.delay(4, None); // 800 ms capped to 300 ms
            assert!(
                d4 >= Duration::from_millis(150) && d4 <= Duration::from_millis(300),
                "{d4:?}"
            );
        }
        // A server's Retry-After wins, up to max_delay.
        assert_eq!(
            p.delay(1, Some(Duration::from_millis(70))),
            Duration::from_millis(70)
        );
        assert_eq!(
            p.delay(1, Some(Duration::from_secs(7))),
            Duration::from_millis(300)
        );
        assert_eq!(p.max_total_delay(), Duration::from_millis(1200));
        assert_eq!(RetryPolicy::none().max_total_delay(), Duration::ZERO);
    }

    #[test]
    fn retry_after_parses_seconds_only() {
        assert_eq!(parse_retry_after(" 2 "), Some(Duration::from_secs(2)));
        assert_eq!(parse_retry_after("0.25"), Some(Duration::from_millis(250)));
        assert_eq!(parse_retry_after("Wed, 21 Oct 2015 07:28:00 GMT"), None);
        assert_eq!(parse_retry_after("-1"), None);
        assert_eq!(parse_retry_after("NaN"), None);
        // Too large for a Duration: ignored, not a panic.
        assert_eq!(parse_retry_after("1e300"), None);
        assert_eq!(
            parse_retry_after("1e9"),
            Some(Duration::from_secs(1_000_000_000))
        );
    }
}
