//! The modelled LLM latency (`--latency`): how many simulated seconds after
//! the instruction the LLM's answer arrives. The ego keeps its lane while it
//! waits; nothing sleeps.
//!
//! | form | latency applied to a run |
//! |---|---|
//! | `T` (e.g. `0`, `0.5`, `8`) | `T` s, fixed |
//! | `measured` | the interpreter's measured latency: the sum of [`CallRecord::latency_ms`] over the calls that got an answer, / 1000 |
//! | `lognormal:MU:SIGMA` | `exp(MU + SIGMA·z)` s with `z ~ N(0, 1)`: `ln t` is normal, the median is `e^MU` s |
//! | `normal:MEAN:SD` | `max(0, MEAN + SD·z)` s |
//!
//! **Determinism.** `measured` is deterministic under `replay:` because the
//! replay cache returns each reply with its recorded latency; calls that got
//! no answer at all (transport failures such as a replay cache miss or a
//! refused connection) are left out, since their duration is the wall clock
//! of this machine, not the model's. Sampled latencies draw `z` from a
//! ChaCha8 stream seeded by `--seed` and the pair id (FNV-1a), so every
//! method sees the same delay on the same pair and the draw does not depend
//! on thread count or run order.
//!
//! The [`Display`](fmt::Display) form is the parse form and goes into the run
//! key, so `0.5` keys stay those of earlier runs.

use point_llm_client::pipeline::{CallRecord, Stage};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::fmt;

/// A modelled LLM latency. See the module docs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum Latency {
    /// A fixed delay (s).
    Fixed(f64),
    /// The interpreter's measured (or, under replay, recorded) latency.
    Measured,
    /// `ln t ~ N(mu, sigma²)`, t in seconds.
    LogNormal {
        /// Mean of `ln t`.
        mu: f64,
        /// Standard deviation of `ln t`.
        sigma: f64,
    },
    /// `t = max(0, x)` with `x ~ N(mean, sd²)`, in seconds.
    Normal {
        /// Mean (s).
        mean: f64,
        /// Standard deviation (s).
        sd: f64,
    },
}

/// Why a `--latency` item does not parse.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("`{item}`: {why}")]
pub struct LatencyError {
    /// The item as given.
    pub item: String,
    /// What is wrong with it.
    pub why: String,
}

impl Latency {
    /// No delay.
    pub const ZERO: Latency = Latency::Fixed(0.0);

    /// Parses one item: a non-negative number of seconds, `measured`,
    /// `lognormal:MU:SIGMA` or `normal:MEAN:SD`.
    pub fn parse(s: &str) -> Result<Latency, LatencyError> {
        let item = s.trim();
        let err = |why: &str| LatencyError {
            item: item.to_string(),
            why: why.to_string(),
        };
        let number = |text: &str, what: &str| -> Result<f64, LatencyError> {
            text.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| err(&format!("{what} `{text}` is not a finite number")))
        };
        if item == "measured" {
            return Ok(Latency::Measured);
        }
        if let Some(rest) = item.strip_prefix("lognormal:") {
            let (mu, sigma) = rest
                .split_once(':')
                .ok_or_else(|| err("expected lognormal:MU:SIGMA"))?;
            let (mu, sigma) = (number(mu, "MU")?, number(sigma, "SIGMA")?);
            if sigma < 0.0 {
                return Err(err("SIGMA must be non-negative"));
            }
            return Ok(Latency::LogNormal { mu, sigma });
        }
        if let Some(rest) = item.strip_prefix("normal:") {
            let (mean, sd) = rest
                .split_once(':')
                .ok_or_else(|| err("expected normal:MEAN:SD"))?;
            let (mean, sd) = (number(mean, "MEAN")?, number(sd, "SD")?);
            if sd < 0.0 {
                return Err(err("SD must be non-negative"));
            }
            return Ok(Latency::Normal { mean, sd });
        }
        match item.parse::<f64>() {
            Ok(v) if v.is_finite() && v >= 0.0 => Ok(Latency::Fixed(v)),
            _ => Err(err(
                "expected a non-negative number of seconds, `measured`, `lognormal:MU:SIGMA` or `normal:MEAN:SD`",
            )),
        }
    }

    /// Parses a comma-separated list (empty items are skipped).
    pub fn parse_list(list: &str) -> Result<Vec<Latency>, LatencyError> {
        list.split(',')
            .filter(|s| !s.trim().is_empty())
            .map(Latency::parse)
            .collect()
    }

    /// The delay known before any LLM call: the fixed value, or the sampled
    /// one for `pair_id` under `seed`; `None` for [`Latency::Measured`].
    pub fn presampled(&self, seed: u64, pair_id: &str) -> Option<f64> {
        match *self {
            Latency::Fixed(t) => Some(t),
            Latency::Measured => None,
            Latency::LogNormal { mu, sigma } => {
                Some((mu + sigma * std_normal(seed, pair_id)).exp())
            }
            Latency::Normal { mean, sd } => Some((mean + sd * std_normal(seed, pair_id)).max(0.0)),
        }
    }

    /// The delay applied to a run on `pair_id` whose LLM made `calls`.
    pub fn applied(&self, seed: u64, pair_id: &str, calls: &[CallRecord]) -> f64 {
        self.presampled(seed, pair_id)
            .unwrap_or_else(|| measured_ms(calls) as f64 / 1000.0)
    }
}

/// Milliseconds the model took over the calls that got an answer (see the
/// module docs for why transport failures are left out).
pub fn measured_ms(calls: &[CallRecord]) -> u64 {
    calls
        .iter()
        .filter(|c| {
            c.reply.is_some()
                || c.failure
                    .as_ref()
                    .is_none_or(|f| f.stage != Stage::Transport)
        })
        .map(|c| c.latency_ms)
        .sum()
}

/// FNV-1a (64 bit): a hash that is stable across platforms and Rust versions.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// One standard normal draw (Box–Muller) from the stream of `(seed, pair_id)`.
fn std_normal(seed: u64, pair_id: &str) -> f64 {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ fnv1a(pair_id.as_bytes()));
    // u1 in (0, 1] keeps ln(u1) finite.
    let u1 = 1.0 - rng.random::<f64>();
    let u2 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

impl fmt::Display for Latency {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Latency::Fixed(t) => write!(f, "{t}"),
            Latency::Measured => f.write_str("measured"),
            Latency::LogNormal { mu, sigma } => write!(f, "lognormal:{mu}:{sigma}"),
            Latency::Normal { mean, sd } => write!(f, "normal:{mean}:{sd}"),
        }
    }
}

impl From<Latency> for String {
    fn from(l: Latency) -> String {
        l.to_string()
    }
}

impl TryFrom<String> for Latency {
    type Error = LatencyError;
    fn try_from(s: String) -> Result<Latency, LatencyError> {
        Latency::parse(&s)
    }
}

impl From<f64> for Latency {
    fn from(t: f64) -> Latency {
        Latency::Fixed(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use point_llm_client::Usage;
    use point_llm_client::pipeline::{CallKind, StageFailure};

    #[test]
    fn forms_round_trip_and_fixed_keys_are_unchanged() {
        for s in [
            "0",
            "0.5",
            "8",
            "measured",
            "lognormal:0:0.5",
            "normal:1.5:0.25",
        ] {
            let l = Latency::parse(s).unwrap();
            assert_eq!(l.to_string(), s);
            assert_eq!(Latency::parse(&l.to_string()).unwrap(), l);
            let json = serde_json::to_string(&l).unwrap();
            assert_eq!(json, format!("\"{s}\""));
            assert_eq!(serde_json::from_str::<Latency>(&json).unwrap(), l);
        }
        // The key form of a fixed latency is f64's Display, as before.
        assert_eq!(Latency::Fixed(2.0).to_string(), format!("{}", 2.0_f64));
        assert_eq!(
            Latency::parse_list("0,0.5,1,2,4,8").unwrap(),
            [0.0, 0.5, 1.0, 2.0, 4.0, 8.0].map(Latency::Fixed)
        );
    }

    #[test]
    fn bad_items_say_what_is_wrong() {
        for (s, why) in [
            ("-1", "non-negative number"),
            ("soon", "non-negative number"),
            ("lognormal:0", "lognormal:MU:SIGMA"),
            ("lognormal:x:1", "MU `x`"),
            ("normal:1:-2", "SD must be non-negative"),
            ("inf", "non-negative number"),
        ] {
            let e = Latency::parse(s).unwrap_err();
            assert!(e.to_string().contains(why), "{s}: {e}");
            assert!(e.to_string().contains(&format!("`{s}`")), "{e}");
        }
    }

    #[test]
    fn sampled_latency_is_deterministic_per_seed_and_pair() {
        let l = Latency::LogNormal {
            mu: 0.0,
            sigma: 0.5,
        };
        let a = l.presampled(7, "p0001").unwrap();
        assert_eq!(a.to_bits(), l.presampled(7, "p0001").unwrap().to_bits());
        assert_ne!(a, l.presampled(7, "p0002").unwrap());
        assert_ne!(a, l.presampled(8, "p0001").unwrap());
        // sigma = 0 is the median e^mu exactly; sd = 0 the mean exactly.
        let fixed = Latency::LogNormal {
            mu: 2.0_f64.ln(),
            sigma: 0.0,
        };
        assert!((fixed.presampled(1, "x").unwrap() - 2.0).abs() < 1e-12);
        let normal = Latency::Normal { mean: 1.5, sd: 0.0 };
        assert_eq!(normal.presampled(3, "y"), Some(1.5));
        // Heavily negative normals clip at 0.
        let clipped = Latency::Normal {
            mean: -100.0,
            sd: 1.0,
        };
        assert_eq!(clipped.presampled(3, "y"), Some(0.0));
    }

    #[test]
    fn sampled_moments_match_the_distribution() {
        // Over 4000 pairs, ln t of lognormal(0.3, 0.5) has mean 0.3 and sd 0.5
        // (standard error of the mean 0.5/sqrt(4000) = 0.008).
        let l = Latency::LogNormal {
            mu: 0.3,
            sigma: 0.5,
        };
        let logs: Vec<f64> = (0..4000)
            .map(|i| l.presampled(42, &format!("p{i:05}")).unwrap().ln())
            .collect();
        let n = logs.len() as f64;
        let mean = logs.iter().sum::<f64>() / n;
        let var = logs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
        assert!((mean - 0.3).abs() < 0.04, "mean {mean}");
        assert!((var.sqrt() - 0.5).abs() < 0.03, "sd {}", var.sqrt());
    }

    fn call(latency_ms: u64, reply: Option<&str>, failure: Option<Stage>) -> CallRecord {
        CallRecord {
            kind: CallKind::Initial,
            request_key: String::new(),
            user_message: String::new(),
            reply: reply.map(str::to_string),
            finish_reason: None,
            usage: Usage::default(),
            latency_ms,
            http_attempts: 1,
            structured: None,
            from_cache: true,
            failure: failure.map(|stage| StageFailure {
                stage,
                message: String::new(),
                findings: vec![],
            }),
            warnings: vec![],
        }
    }

    #[test]
    fn measured_latency_sums_answered_calls_only() {
        let calls = [
            call(640, Some("{}"), Some(Stage::Schema)),
            call(710, Some("{...}"), None),
            call(3, None, Some(Stage::Transport)),
        ];
        assert_eq!(measured_ms(&calls), 1350);
        assert_eq!(Latency::Measured.applied(0, "p", &calls), 1.35);
        assert_eq!(Latency::Fixed(2.0).applied(0, "p", &calls), 2.0);
        assert_eq!(Latency::Measured.presampled(0, "p"), None);
    }
}
