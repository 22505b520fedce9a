//! `point-bench` is the POINT-style benchmark of point: it owns the
//! instruction–scenario dataset (the procedural scenario generator with its
//! logged traffic, the label rule, the pairs and the splits), and, built on
//! it, the methods, the parallel runner and the paper-style reports. The
//! `point-bench` binary is the command-line front end.

pub mod backends;
pub mod cancel;
pub mod dataset;
mod drive;
pub mod external;
pub mod interpretation;
pub mod latency;
pub mod llm_spec;
pub mod method;
pub mod mode1;
pub mod mode2;
pub mod perturb;
pub mod provenance;
pub mod realization;
pub mod recognition;
pub mod record;
pub mod report;
pub mod reward_pdm;
pub mod robustness;
pub mod runner;
pub mod safety_suite;
pub mod scheduled;
