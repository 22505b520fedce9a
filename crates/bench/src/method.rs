//! The methods the benchmark compares, selectable by name.
//!
//! | name | category | what drives the ego |
//! |---|---|---|
//! | `ours` | Mode III (scheduling) | one interpreter call → checked schedule → interpreter over the five planners |
//! | `ours:no-context` | Mode III, ablation | the same without the scene description in the prompt |
//! | `single:<planner>` | ablation | one of the five planners for the whole scenario |
//! | `idm`, `pdm-closed`, `log-replay` | specialized | nuPlan-style baselines, instruction-free |
//!
//! LLM-based methods take an interpreter backend (`--llm`): `oracle` (the
//! labelled behaviours, compiled), `rules` (the keyword baseline), or an LLM
//! backend. Every method runs above the same safety layer and tracker.

pub use crate::llm_spec::LlmSpec;
use point_planners::PlannerKind;
use serde::{Deserialize, Serialize};
use std::fmt;

/// A method of the benchmark.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Method {
    /// Mode III: schedule interpretation (with or without scene context).
    Ours {
        /// Whether the prompt includes the scene description.
        context: bool,
    },
    /// One planner for the whole scenario.
    Single(PlannerKind),
    /// nuPlan's IDM planner.
    Idm,
    /// PDM-Closed.
    PdmClosed,
    /// The expert trajectory.
    LogReplay,
}

impl Method {
    /// Parses a method name.
    pub fn parse(name: &str) -> Result<Method, String> {
        let name = name.trim();
        Ok(match name {
            "ours" => Method::Ours { context: true },
            "ours:no-context" | "ours-no-context" => Method::Ours { context: false },
            "idm" => Method::Idm,
            "pdm-closed" | "pdm_closed" => Method::PdmClosed,
            "log-replay" | "log_replay" => Method::LogReplay,
            _ => {
                if let Some(p) = name.strip_prefix("single:") {
                    let kind = PlannerKind::ALL
                        .into_iter()
                        .find(|k| k.name() == p || (p == "lane_keep" && *k == PlannerKind::LaneKeep))
                        .ok_or_else(|| {
                            format!(
                                "unknown planner `{p}` in `{name}`; expected one of keep_lane, change_left, change_right, accelerate, decelerate"
                            )
                        })?;
                    Method::Single(kind)
                } else {
                    return Err(format!(
                        "unknown method `{name}`; expected ours, ours:no-context, single:<planner>, idm, pdm-closed or log-replay"
                    ));
                }
            }
        })
    }

    /// Parses a comma-separated list; `single:*` expands to all five.
    pub fn parse_list(list: &str) -> Result<Vec<Method>, String> {
        let mut out = Vec::new();
        for item in list.split(',').filter(|s| !s.trim().is_empty()) {
            if item.trim() == "single:*" {
                out.extend(PlannerKind::ALL.into_iter().map(Method::Single));
            } else {
                out.push(Method::parse(item)?);
            }
        }
        if out.is_empty() {
            return Err("no methods selected".into());
        }
        Ok(out)
    }

    /// The default selection: ours, the three specialized baselines and the
    /// five single-planner ablations.
    pub fn defaults() -> Vec<Method> {
        let mut v = vec![
            Method::Ours { context: true },
            Method::Idm,
            Method::PdmClosed,
            Method::LogReplay,
        ];
        v.extend(PlannerKind::ALL.into_iter().map(Method::Single));
        v
    }

    /// Whether the method shows the interpreter the scene description
    /// (`false` only for the "w.o. Context" ablation).
    pub fn context(self) -> bool {
        !matches!(self, Method::Ours { context: false })
    }

    /// Whether the method calls an interpreter backend.
    pub fn uses_llm(self) -> bool {
        matches!(self, Method::Ours { .. })
    }

    /// The category shown in Table 1.
    pub fn category(self) -> &'static str {
        match self {
            Method::Ours { .. } => "Mode III (scheduling)",
            Method::Single(_) => "single planner (ablation)",
            Method::Idm | Method::PdmClosed | Method::LogReplay => "specialized",
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Method::Ours { context: true } => f.write_str("ours"),
            Method::Ours { context: false } => f.write_str("ours:no-context"),
            Method::Single(k) => write!(f, "single:{}", k.name()),
            Method::Idm => f.write_str("idm"),
            Method::PdmClosed => f.write_str("pdm-closed"),
            Method::LogReplay => f.write_str("log-replay"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for m in Method::defaults()
            .into_iter()
            .chain([Method::Ours { context: false }])
        {
            assert_eq!(Method::parse(&m.to_string()).unwrap(), m);
        }
        assert_eq!(Method::parse_list("single:*").unwrap().len(), 5);
        let err = Method::parse("single:fly").unwrap_err();
        assert!(err.contains("unknown planner `fly`"), "{err}");
        assert!(Method::parse("magic").is_err());
        assert!(
            LlmSpec::parse("gpt")
                .unwrap_err()
                .contains("unsupported --llm backend")
        );
    }
}
