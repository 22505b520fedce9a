//! What `point-bench inspect` prints of a scenario, from any format: the
//! lanes, the agents by kind, the duration, and where the ego and the speed
//! limits came from.

use point_sim::lane_graph::LaneKind;
use point_sim::{AgentKind, Scenario};
use serde::Serialize;
use std::collections::BTreeMap;

/// A scenario in brief.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// The scenario's name.
    pub name: String,
    /// Where it came from (`metadata.source`; `native` when unstated).
    pub source: String,
    /// Lanes, connectors included.
    pub lanes: usize,
    /// Of which connectors.
    pub connectors: usize,
    /// Lanes with an opposite-direction neighbour on the left.
    pub with_opposite: usize,
    /// Lanes that end by merging into a neighbour.
    pub lane_drops: usize,
    /// Intersection areas.
    pub intersections: usize,
    /// Lowest and highest speed limit (m/s).
    pub speed_limits: [f64; 2],
    /// Where the speed limits came from.
    pub speed_limit_source: String,
    /// Agents per kind (snake-case kind names).
    pub agents: BTreeMap<String, usize>,
    /// The scenario's duration (s).
    pub duration: f64,
    /// The recorded window (s), where the source states it.
    pub recorded_duration: Option<f64>,
    /// Where the ego came from.
    pub ego_source: String,
    /// Whether an expert trajectory is present, and its length (s).
    pub expert_s: Option<f64>,
    /// Traffic lights and stop lines.
    pub traffic_lights: usize,
    /// Stop lines.
    pub stop_lines: usize,
    /// Points of interest.
    pub pois: usize,
}

fn kind_name(k: AgentKind) -> String {
    serde_json::to_value(k)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

/// Summarizes `s`.
pub fn summarize(s: &Scenario) -> Summary {
    let meta = |k: &str| {
        s.metadata
            .get(k)
            .and_then(|v| v.as_str())
            .map(str::to_string)
    };
    let mut agents = BTreeMap::new();
    for a in &s.agents {
        *agents.entry(kind_name(a.kind)).or_insert(0) += 1;
    }
    let limits = s.map.lanes.iter().map(|l| l.speed_limit);
    let lo = limits.clone().fold(f64::INFINITY, f64::min);
    let hi = limits.fold(f64::NEG_INFINITY, f64::max);
    Summary {
        name: s.name.clone(),
        source: meta(crate::META_SOURCE).unwrap_or_else(|| "native".into()),
        lanes: s.map.lanes.len(),
        connectors: s
            .map
            .lanes
            .iter()
            .filter(|l| l.kind == LaneKind::Connector)
            .count(),
        with_opposite: s
            .map
            .lanes
            .iter()
            .filter(|l| l.left_opposite.is_some())
            .count(),
        lane_drops: s
            .map
            .lanes
            .iter()
            .filter(|l| l.merges_into.is_some())
            .count(),
        intersections: s.map.intersections.len(),
        speed_limits: if s.map.lanes.is_empty() {
            [0.0, 0.0]
        } else {
            [lo, hi]
        },
        speed_limit_source: meta(crate::META_SPEED_LIMIT_SOURCE).unwrap_or_else(|| "file".into()),
        agents,
        duration: s.duration,
        recorded_duration: s
            .metadata
            .get(crate::META_RECORDED_DURATION)
            .and_then(|v| v.as_f64()),
        ego_source: meta(crate::META_EGO_SOURCE).unwrap_or_else(|| "file".into()),
        expert_s: s
            .expert
            .as_ref()
            .map(|e| e.len().saturating_sub(1) as f64 * point_sim::DT),
        traffic_lights: s.traffic_lights.len(),
        stop_lines: s.stop_lines.len(),
        pois: s.pois.len(),
    }
}

impl std::fmt::Display for Summary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "{} ({})", self.name, self.source)?;
        writeln!(
            f,
            "  lanes: {} ({} connectors, {} with an opposite neighbour, {} lane drops), {} intersection areas",
            self.lanes, self.connectors, self.with_opposite, self.lane_drops, self.intersections
        )?;
        writeln!(
            f,
            "  speed limits: {:.2}-{:.2} m/s ({})",
            self.speed_limits[0], self.speed_limits[1], self.speed_limit_source
        )?;
        let agents: Vec<String> = self
            .agents
            .iter()
            .map(|(k, n)| format!("{n} {k}"))
            .collect();
        let total: usize = self.agents.values().sum();
        writeln!(f, "  agents: {total} ({})", agents.join(", "))?;
        match self.recorded_duration {
            Some(r) => writeln!(
                f,
                "  duration: {:.1} s (recorded {:.1} s)",
                self.duration, r
            )?,
            None => writeln!(f, "  duration: {:.1} s", self.duration)?,
        }
        match self.expert_s {
            Some(e) => writeln!(f, "  ego: {} (expert {:.1} s)", self.ego_source, e)?,
            None => writeln!(f, "  ego: {} (no expert)", self.ego_source)?,
        }
        write!(
            f,
            "  traffic lights: {}, stop lines: {}, points of interest: {}",
            self.traffic_lights, self.stop_lines, self.pois
        )
    }
}
