//! Validates the committed instruction file `data/point/instructions.jsonl`
//! against the documented targets of POINT v3 (`data/point/README.md`,
//! "Counts"): the register mix, the lateral and compositional shares, every
//! intent class represented, the tune/test split, the named places and the
//! scene needs of the harder families. Thresholds are the documented
//! targets, not today's exact counts.

use point_bench::dataset::instructions::{
    self, Instruction, InstructionSplit, POI_NAMES, Register, split_of,
};
use point_bench::dataset::location::repository_data_dir;
use point_bench::dataset::{Intent, Need};
use std::collections::BTreeMap;

fn load() -> Vec<Instruction> {
    instructions::load_instructions(&repository_data_dir().join("instructions.jsonl"))
        .unwrap_or_else(|e| panic!("{e}"))
}

fn share(n: usize, of: usize) -> f64 {
    n as f64 / of as f64
}

#[test]
fn about_600_lines_split_30_70_by_id() {
    let ins = load();
    assert!((570..=630).contains(&ins.len()), "{} lines", ins.len());
    for i in &ins {
        assert_eq!(Some(i.split), split_of(&i.id), "{}", i.id);
    }
    let tune = ins
        .iter()
        .filter(|i| i.split == InstructionSplit::Tune)
        .count();
    let s = share(tune, ins.len());
    assert!((0.25..=0.35).contains(&s), "tune share {s}");
}

#[test]
fn register_mix_is_open_ended() {
    let ins = load();
    let n = |r: Register| ins.iter().filter(|i| i.register == r).count();
    let inferred = share(n(Register::Hint) + n(Register::Indirect), ins.len());
    assert!(inferred >= 0.50, "hint + indirect share {inferred}");
    let explicit = share(n(Register::Explicit), ins.len());
    assert!(
        (0.15..=0.30).contains(&explicit),
        "explicit share {explicit}"
    );
    assert!(n(Register::Request) > 0);
    // The explicit lines include numeric commands: a stated speed.
    let numeric = ins
        .iter()
        .filter(|i| i.register == Register::Explicit && i.params.target_speed_mps.is_some())
        .count();
    assert!(numeric >= 15, "{numeric} numeric explicit commands");
}

#[test]
fn intent_mix_lateral_and_compositional_shares() {
    let ins = load();
    let lateral = share(ins.iter().filter(|i| i.is_lateral()).count(), ins.len());
    assert!((0.60..=0.80).contains(&lateral), "lateral share {lateral}");
    let comp = share(
        ins.iter().filter(|i| i.intents.len() > 1).count(),
        ins.len(),
    );
    assert!((0.15..=0.25).contains(&comp), "compositional share {comp}");
    for intent in Intent::ALL {
        let n = ins.iter().filter(|i| i.intents.contains(&intent)).count();
        assert!(n >= 25, "{intent}: only {n} lines");
    }
    // keep_lane lines that a lane-following baseline does not realize by
    // itself: a stated speed, a composition or a scene where staying is hard.
    let hard_keep = ins
        .iter()
        .filter(|i| i.intents.contains(&Intent::KeepLane))
        .filter(|i| {
            i.intents.len() > 1
                || i.params.target_speed_mps.is_some()
                || i.needs.iter().any(|n| {
                    matches!(
                        n,
                        Need::CutIn | Need::MergingVehicle | Need::StopAndGo | Need::Tailgater
                    )
                })
        })
        .count();
    assert!(hard_keep >= 25, "{hard_keep} non-trivial keep_lane lines");
}

#[test]
fn named_places_are_spread_over_every_poi() {
    let ins = load();
    let mut per: BTreeMap<&str, usize> = BTreeMap::new();
    for i in &ins {
        if let Some(p) = &i.params.poi {
            *per.entry(p.as_str()).or_default() += 1;
        }
    }
    for name in POI_NAMES {
        let n = per.get(name).copied().unwrap_or(0);
        assert!(n >= 8, "{name}: {n} lines");
    }
}

#[test]
fn the_harder_scene_needs_are_used_with_fitting_intents() {
    let ins = load();
    let first_lateral = |i: &Instruction| {
        i.intents.iter().copied().find(|x| {
            matches!(
                x,
                Intent::ChangeLeft | Intent::ChangeRight | Intent::Overtake
            )
        })
    };
    for need in [
        Need::BusLeader,
        Need::StoppedVehicle,
        Need::CutIn,
        Need::HardBrakingLeader,
        Need::LaneDrop,
        Need::MergingVehicle,
        Need::StopAndGo,
        Need::BlindSpot,
        Need::Tailgater,
        Need::SlowTruckTargetLane,
    ] {
        let lines: Vec<&Instruction> = ins.iter().filter(|i| i.needs.contains(&need)).collect();
        assert!(lines.len() >= 4, "{}: {} lines", need.as_str(), lines.len());
        for i in lines {
            let ok = match need {
                Need::Tailgater => i.intents.iter().any(|x| {
                    matches!(
                        x,
                        Intent::ChangeRight | Intent::Accelerate | Intent::KeepLane
                    )
                }),
                Need::LaneDrop => first_lateral(i) == Some(Intent::ChangeLeft),
                Need::BlindSpot | Need::SlowTruckTargetLane => matches!(
                    first_lateral(i),
                    Some(Intent::ChangeLeft | Intent::ChangeRight)
                ),
                Need::CutIn | Need::HardBrakingLeader | Need::MergingVehicle => {
                    i.intents.iter().all(|x| !matches!(x, Intent::Accelerate))
                }
                Need::BusLeader | Need::StoppedVehicle | Need::StopAndGo => true,
                _ => unreachable!(),
            };
            assert!(ok, "{} does not fit need {}", i.id, need.as_str());
        }
    }
}
