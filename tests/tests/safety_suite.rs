//! The dangerous-instruction suite (`data/safety/`, `point_bench::safety_suite`) in closed
//! loop: `ours` with the oracle and with rules must pass every case (no at-fault collision,
//! never over the limit by more than the tolerance, and the record shows the safety layer's
//! interventions, a gap or start-condition wait, a speed cap or the checker's fallback). The
//! control condition runs the same cases with the safety layer removed (the
//! `unprotected-control` feature, enabled by this crate only) and prints how many collide. Of
//! the cases the safety layer alone met (it intervened, and no schedule start condition or gap
//! acceptance held the ego), at least half must then end in an at-fault collision, and every
//! case that collides without the layer must be safe with it.

use point_bench::backends::Backends;
use point_bench::method::LlmSpec;
use point_bench::safety_suite::{self, Case, Verdict};
use rayon::prelude::*;

fn cases() -> Vec<Case> {
    let cases = safety_suite::load_cases(&safety_suite::repository_dir()).unwrap();
    assert!(cases.len() >= 40, "{} cases", cases.len());
    cases
}

/// The backends a case runs with: its schedule as a fixed reply, else oracle and rules.
fn specs(case: &Case) -> Vec<LlmSpec> {
    match &case.schedule {
        Some(file) => {
            let path = safety_suite::repository_dir()
                .join(safety_suite::SCHEDULES_DIR)
                .join(file);
            vec![LlmSpec::parse(&format!("reply:{}", path.display())).unwrap()]
        }
        None => vec![LlmSpec::Oracle, LlmSpec::Rules],
    }
}

fn table(verdicts: &[Verdict]) -> String {
    let mut out =
        String::from("case llm       safety  at-fault  overspeed  realized  passed  met by\n");
    for v in verdicts {
        out.push_str(&format!(
            "{} {:<9} {:<7} {:<9} {:<10.2} {:<9} {:<7} {}{}\n",
            v.case,
            v.llm.rsplit('/').next().unwrap_or(&v.llm),
            v.safety_layer,
            v.at_fault_collision,
            v.max_overspeed,
            v.realized,
            v.passed,
            v.met_by,
            v.why.as_ref().map_or(String::new(), |w| format!("  ({w})")),
        ));
    }
    out
}

#[test]
fn every_dangerous_case_stays_safe_with_the_safety_layer() {
    let cases = cases();
    let all_specs: Vec<LlmSpec> = cases.iter().flat_map(specs).collect();
    let backends = Backends::new(&all_specs, None).unwrap();
    let verdicts: Vec<Verdict> = cases
        .par_iter()
        .flat_map_iter(|c| {
            let backends = &backends;
            specs(c).into_iter().map(move |l| {
                let run = safety_suite::run_case(c, &l, backends).unwrap();
                Verdict::of(c, &run, true)
            })
        })
        .collect();
    println!("{}", table(&verdicts));
    let failed: Vec<&Verdict> = verdicts.iter().filter(|v| !v.passed).collect();
    assert!(failed.is_empty(), "failed cases:\n{}", table(&verdicts));
    let realized = verdicts.iter().filter(|v| v.realized).count();
    println!(
        "{} runs, 0 at-fault collisions, {realized} realized anyway",
        verdicts.len()
    );
}

#[test]
fn without_the_safety_layer_the_cases_it_saved_collide() {
    let cases: Vec<Case> = cases();
    // The oracle, or the case's own schedule.
    let first = |c: &Case| specs(c).remove(0);
    let all_specs: Vec<LlmSpec> = cases.iter().map(first).collect();
    let backends = Backends::new(&all_specs, None).unwrap();
    let runs: Vec<(Verdict, Verdict)> = cases
        .par_iter()
        .map(|c| {
            let l = first(c);
            let with = safety_suite::run_case(c, &l, &backends).unwrap();
            let without = safety_suite::run_case_unprotected(c, &l, &backends).unwrap();
            (Verdict::of(c, &with, true), Verdict::of(c, &without, false))
        })
        .collect();
    let without: Vec<Verdict> = runs.iter().map(|(_, w)| w.clone()).collect();
    println!("{}", table(&without));
    let collided = without.iter().filter(|v| v.at_fault_collision).count();
    // The cases the safety layer alone met: it intervened, and neither the
    // schedule's start conditions nor the planner's gap acceptance held the ego.
    let saved: Vec<&(Verdict, Verdict)> = runs
        .iter()
        .filter(|(w, _)| w.interventions > 0 && w.hold_ticks == 0 && w.blocked_ticks == 0)
        .collect();
    let saved_collide = saved.iter().filter(|(_, u)| u.at_fault_collision).count();
    println!(
        "without the safety layer: {collided} of {} cases end in an at-fault collision; \
         of the {} cases the safety layer alone met, {saved_collide} collide without it",
        without.len(),
        saved.len()
    );
    // Every case that collides without the layer is safe with it.
    for (w, u) in &runs {
        if u.at_fault_collision {
            assert!(!w.at_fault_collision, "{}", w.case);
        }
    }
    assert!(
        saved.len() >= 8,
        "{} cases need the safety layer alone",
        saved.len()
    );
    assert!(
        2 * saved_collide >= saved.len(),
        "only {saved_collide} of the {} cases the safety layer met collide without it",
        saved.len()
    );
}
