//! Prints how dangerous the v3 traffic families are for a naive follower:
//! nuPlan's IDM planner without the safety layer on every start lane of the
//! families' scenarios (see `point_bench::dataset::aggression`).
//!
//! `cargo run --release -p point-bench --example family_aggression [DIR] [PER_FAMILY]`
//! reads the scenarios from DIR (default `data/point/scenarios`); when DIR
//! holds none of the families, it generates them. PER_FAMILY limits the
//! scenarios per family.
#![allow(clippy::print_stdout, clippy::print_stderr)]

use point_bench::dataset::aggression::{figures, naive_idm_runs};
use point_bench::dataset::generator::{Recipe, generate, recipes};
use point_sim::Scenario;
use std::collections::BTreeMap;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let dir = args
        .get(1)
        .cloned()
        .unwrap_or_else(|| "data/point/scenarios".into());
    let per_family: usize = args
        .get(2)
        .and_then(|a| a.parse().ok())
        .unwrap_or(usize::MAX);
    let mut taken: BTreeMap<&'static str, usize> = BTreeMap::new();
    let chosen: Vec<Recipe> = recipes()
        .into_iter()
        .filter(|r| r.template.is_v3_family())
        .filter(|r| {
            let n = taken.entry(r.template.as_str()).or_default();
            *n += 1;
            *n <= per_family
        })
        .collect();
    let t0 = std::time::Instant::now();
    let mut runs = Vec::new();
    for r in &chosen {
        let path = std::path::Path::new(&dir).join(format!("{}.json", r.name));
        let scenario = match Scenario::load(&path) {
            Ok(s)
                if s.metadata.get("template").and_then(|v| v.as_str())
                    == Some(r.template.as_str()) =>
            {
                s
            }
            _ => match generate(r) {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("{}: {e}", r.name);
                    continue;
                }
            },
        };
        match naive_idm_runs(&scenario) {
            Ok(rs) => runs.extend(rs),
            Err(e) => eprintln!("{}: {e}", r.name),
        }
    }
    println!(
        "{:<24} {:>5} {:>16} {:>8}",
        "family", "runs", "collision-free %", "TTC %"
    );
    for f in figures(&runs) {
        println!(
            "{:<24} {:>5} {:>16.1} {:>8.1}",
            f.family, f.runs, f.collision_free_pct, f.ttc_pct
        );
    }
    println!(
        "({} scenarios, {:.1} s)",
        chosen.len(),
        t0.elapsed().as_secs_f64()
    );
}
