//! The methods the benchmark compares, selectable by name.
//!
//! | name | category | what drives the ego |
//! |---|---|---|
//! | `ours` | Mode III (scheduling) | one interpreter call → checked schedule → interpreter over the five planners |
//! | `ours:no-context` | Mode III, ablation | the same without the scene description in the prompt |
//! | `single:<planner>` | ablation | one of the five planners for the whole scenario |
//! | `idm`, `pdm-closed`, `log-replay` | specialized | nuPlan-style baselines, instruction-free |
//! | `dilu+` | Mode II (behaviour selection) | a behaviour chosen at 1 Hz over the five planners, instruction-free, following the expert route ([`crate::mode2`]) |
//! | `dilu++` | Mode II (behaviour selection) | the same with the instruction and the history of completed behaviours ([`crate::mode2`]) |
//! | `mode1` | Mode I (configuration) | planner parameters set once at the start: target lane, speed, headway, stop ([`crate::mode1`]) |
//! | `diffusion-es-style` | Mode I (reward shaping) | reward terms set once, applied to PDM-Closed's proposals and scorer ([`crate::reward_pdm`]) |
//!
//! LLM-based methods (`ours`, `dilu+`, `dilu++`, `mode1`,
//! `diffusion-es-style`) take a backend (`--llm`): `oracle` (the labelled
//! behaviours: the upper bound of each paradigm), `rules` (the keyword
//! baseline), or an LLM backend. Every method runs with the same LQR
//! tracker. **Safety layer:** the methods built on our planners (`ours`,
//! `ours:no-context`, `single:*`, `dilu+`, `dilu++`, `mode1`) run above our
//! safety layer, which belongs to those planners; `idm`, `pdm-closed`,
//! `log-replay` and `diffusion-es-style` run without it, as their authors
//! define them, and with it as `<name>+safety` ([`Method::safety_layer`]).
//!
//! `diffusion-es-style` follows Diffusion-ES (Yang et al., CVPR 2024) in
//! letting the LLM shape the reward that ranks sampled trajectories, but
//! the trajectories are PDM-Closed's proposals (IDM speed profiles along
//! lateral offsets, plus one per preferred lane): **PDM proposals replace
//! the diffusion sampler**, so no learned trajectory model is involved.

pub use crate::llm_spec::LlmSpec;
use point_planners::Behaviour;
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
    Single(Behaviour),
    /// nuPlan's IDM planner.
    Idm {
        /// Whether it runs above our safety layer (`idm+safety`).
        safety: bool,
    },
    /// PDM-Closed.
    PdmClosed {
        /// Whether it runs above our safety layer (`pdm-closed+safety`).
        safety: bool,
    },
    /// The expert trajectory.
    LogReplay {
        /// Whether it runs above our safety layer (`log-replay+safety`).
        safety: bool,
    },
    /// Mode II, instruction-free, following the expert route (`dilu+`).
    DiluPlus,
    /// Mode II with the instruction and the history (`dilu++`).
    DiluPlusPlus,
    /// Mode I: planner parameters set once (`mode1`).
    Mode1,
    /// LLM reward terms on PDM-Closed's proposals (`diffusion-es-style`).
    DiffusionEs {
        /// Whether it runs above our safety layer
        /// (`diffusion-es-style+safety`).
        safety: bool,
    },
}

impl Method {
    /// Parses a method name.
    pub fn parse(name: &str) -> Result<Method, String> {
        let name = name.trim();
        let (base, safety) = match name.strip_suffix("+safety") {
            Some(b) => (b, true),
            None => (name, false),
        };
        let baseline = match base {
            "idm" => Some(Method::Idm { safety }),
            "pdm-closed" | "pdm_closed" => Some(Method::PdmClosed { safety }),
            "log-replay" | "log_replay" => Some(Method::LogReplay { safety }),
            "diffusion-es-style" | "diffusion-es" => Some(Method::DiffusionEs { safety }),
            _ => None,
        };
        if let Some(m) = baseline {
            return Ok(m);
        }
        if safety {
            return Err(format!(
                "`{name}`: only the baselines idm, pdm-closed, log-replay and diffusion-es-style take `+safety` (the other methods always run above the safety layer)"
            ));
        }
        Ok(match name {
            "ours" => Method::Ours { context: true },
            "ours:no-context" | "ours-no-context" => Method::Ours { context: false },
            "dilu+" => Method::DiluPlus,
            "dilu++" => Method::DiluPlusPlus,
            "mode1" | "mode-1" => Method::Mode1,
            _ => {
                if let Some(p) = name.strip_prefix("single:") {
                    let kind = Behaviour::from_name(p)
                        .ok_or_else(|| {
                            format!(
                                "unknown planner `{p}` in `{name}`; expected one of keep_lane, change_left, change_right, accelerate, decelerate"
                            )
                        })?;
                    Method::Single(kind)
                } else {
                    return Err(format!(
                        "unknown method `{name}`; expected ours, ours:no-context, single:<planner>, idm, pdm-closed, log-replay, dilu+, dilu++, mode1 or diffusion-es-style (the four baselines also as <name>+safety)"
                    ));
                }
            }
        })
    }

    /// Whether the method runs above our safety layer. The methods built on
    /// our planners (`ours`, `dilu+`, `dilu++`, `mode1`, `single:*`) always
    /// do: the layer belongs to those planners. The specialized baselines
    /// and `diffusion-es-style` run as their authors define them, without
    /// it, unless chosen as `<name>+safety`.
    pub fn safety_layer(self) -> bool {
        match self {
            Method::Idm { safety }
            | Method::PdmClosed { safety }
            | Method::LogReplay { safety }
            | Method::DiffusionEs { safety } => safety,
            Method::Ours { .. }
            | Method::Single(_)
            | Method::DiluPlus
            | Method::DiluPlusPlus
            | Method::Mode1 => true,
        }
    }

    /// One method of each kind, as it runs by default.
    pub const KINDS: [Method; 10] = [
        Method::Ours { context: true },
        Method::Single(Behaviour::KeepLane),
        Method::DiluPlus,
        Method::DiluPlusPlus,
        Method::Mode1,
        Method::Idm { safety: false },
        Method::PdmClosed { safety: false },
        Method::LogReplay { safety: false },
        Method::DiffusionEs { safety: false },
        Method::Ours { context: false },
    ];

    /// Which methods run above the safety layer and which without it, as
    /// the tables' legend says it (from [`Method::safety_layer`]).
    pub fn safety_legend() -> String {
        let family = |m: Method| match m {
            Method::Single(_) => "single:*".to_string(),
            m => format!("{m}"),
        };
        let mut with: Vec<String> = Vec::new();
        let mut without: Vec<String> = Vec::new();
        for m in Self::KINDS {
            let list = if m.safety_layer() {
                &mut with
            } else {
                &mut without
            };
            let name = family(m);
            if !list.contains(&name) {
                list.push(name);
            }
        }
        let quote = |v: &[String]| {
            v.iter()
                .map(|n| format!("`{n}`"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        format!(
            "Safety layer: {} run above it (it belongs to their planners); {} run without it, as their authors define them, and with it only as `<name>+safety`.",
            quote(&with),
            quote(&without)
        )
    }

    /// Parses a comma-separated list; `single:*` expands to all five.
    pub fn parse_list(list: &str) -> Result<Vec<Method>, String> {
        let mut out = Vec::new();
        for item in list.split(',').filter(|s| !s.trim().is_empty()) {
            if item.trim() == "single:*" {
                out.extend(Behaviour::ALL.into_iter().map(Method::Single));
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
            Method::Idm { safety: false },
            Method::PdmClosed { safety: false },
            Method::LogReplay { safety: false },
        ];
        v.extend(Behaviour::ALL.into_iter().map(Method::Single));
        v
    }

    /// Whether the method shows the interpreter the scene description
    /// (`false` only for the "w.o. Context" ablation).
    pub fn context(self) -> bool {
        !matches!(self, Method::Ours { context: false })
    }

    /// Whether the method calls an interpreter backend.
    pub fn uses_llm(self) -> bool {
        matches!(
            self,
            Method::Ours { .. }
                | Method::DiluPlus
                | Method::DiluPlusPlus
                | Method::Mode1
                | Method::DiffusionEs { .. }
        )
    }

    /// The category shown in Table 1.
    pub fn category(self) -> &'static str {
        match self {
            Method::Ours { .. } => "Mode III (scheduling)",
            Method::Single(_) => "single planner (ablation)",
            Method::Idm { .. } | Method::PdmClosed { .. } | Method::LogReplay { .. } => {
                "specialized"
            }
            Method::DiluPlus | Method::DiluPlusPlus => "Mode II (behaviour selection)",
            Method::Mode1 => "Mode I (configuration)",
            Method::DiffusionEs { .. } => "Mode I (reward shaping)",
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = match self {
            Method::Ours { context: true } => "ours",
            Method::Ours { context: false } => "ours:no-context",
            Method::Single(k) => return write!(f, "single:{}", k.name()),
            Method::Idm { .. } => "idm",
            Method::PdmClosed { .. } => "pdm-closed",
            Method::LogReplay { .. } => "log-replay",
            Method::DiluPlus => "dilu+",
            Method::DiluPlusPlus => "dilu++",
            Method::Mode1 => "mode1",
            Method::DiffusionEs { .. } => "diffusion-es-style",
        };
        f.write_str(name)?;
        let optional = matches!(
            self,
            Method::Idm { .. }
                | Method::PdmClosed { .. }
                | Method::LogReplay { .. }
                | Method::DiffusionEs { .. }
        );
        if optional && self.safety_layer() {
            f.write_str("+safety")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        let paradigms = [
            Method::DiluPlus,
            Method::DiluPlusPlus,
            Method::Mode1,
            Method::DiffusionEs { safety: false },
        ];
        for m in Method::defaults()
            .into_iter()
            .chain([Method::Ours { context: false }])
            .chain(paradigms)
        {
            assert_eq!(Method::parse(&m.to_string()).unwrap(), m);
        }
        let names: Vec<String> = paradigms.iter().map(|m| m.to_string()).collect();
        assert_eq!(names, ["dilu+", "dilu++", "mode1", "diffusion-es-style"]);
        assert!(paradigms.iter().all(|m| m.uses_llm() && m.context()));
        assert_eq!(Method::DiluPlus.category(), "Mode II (behaviour selection)");
        assert_eq!(Method::Mode1.category(), "Mode I (configuration)");
        assert_eq!(
            Method::DiffusionEs { safety: false }.category(),
            "Mode I (reward shaping)"
        );
        // Baselines run without the safety layer unless asked; ours always
        // has it.
        let with = Method::parse("pdm-closed+safety").unwrap();
        assert_eq!(with, Method::PdmClosed { safety: true });
        assert_eq!(with.to_string(), "pdm-closed+safety");
        assert!(with.safety_layer());
        assert!(!Method::parse("log-replay").unwrap().safety_layer());
        assert!(Method::parse("ours").unwrap().safety_layer());
        assert!(Method::parse("single:decelerate").unwrap().safety_layer());
        let err = Method::parse("ours+safety").unwrap_err();
        assert!(err.contains("only the baselines"), "{err}");
        assert_eq!(
            Method::parse_list("dilu+,dilu++,mode1,diffusion-es-style").unwrap(),
            paradigms
        );
        assert!(!Method::defaults().iter().any(|m| paradigms.contains(m)));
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

    #[test]
    fn the_safety_legend_sorts_every_kind_by_safety_layer() {
        let legend = Method::safety_legend();
        let (with, without) = legend.split_once(" run above it").unwrap();
        for m in [
            "`ours`",
            "`single:*`",
            "`dilu+`",
            "`dilu++`",
            "`mode1`",
            "`ours:no-context`",
        ] {
            assert!(with.contains(m), "{m} not above the layer: {legend}");
        }
        for m in [
            "`idm`",
            "`pdm-closed`",
            "`log-replay`",
            "`diffusion-es-style`",
        ] {
            assert!(without.contains(m) && !with.contains(m), "{m}: {legend}");
        }
    }
}
