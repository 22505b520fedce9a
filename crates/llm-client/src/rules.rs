//! The `rules` baseline: a keyword/pattern intent classifier.
//!
//! **This is not an LLM.** It is the "conventional rule-based" instruction interpreter of the
//! paper's related work, kept as a baseline: a fixed table of regular expressions over
//! driving vocabulary ("slow down", "left lane", "let me out", "tailgater", "km/h", ...)
//! votes for one of the eight POINT intents per clause. It understands no paraphrase it has
//! no pattern for, so indirect requests ("is this a funeral procession?") mostly fail; that
//! is the point of measuring it.
//!
//! How a text is read:
//! 1. Lower-case it, split it into clauses at punctuation, at sequencing words ("then",
//!    "after", "once", "first", "and") and score every clause against the pattern table.
//!    A negated manoeuvre ("don't pass", "no lane changes") votes for `keep_lane`.
//! 2. A text with a sequencing word keeps every clause that matched, in order; otherwise
//!    the clauses whose winning intent matched an explicit command pattern ([`Cue::Command`])
//!    are kept, and with fewer than two of those the single best clause wins. Repeats are merged, except that
//!    "two lanes left/right" means two changes. Nothing matched means `keep_lane`.
//! 3. A target speed is read from "50 km/h", "65 mph", "the limit's 80" (km/h), and a
//!    named point of interest from the POINT vocabulary.
//!
//! The scene context is used the way the LLM prompt tells the model to use it
//! ([`interpret_in_context`]): no right change from the rightmost lane and no left change
//! or overtake from the leftmost (such steps are dropped), a "truck beside us" without a side
//! moves away from the side where the scene shows a truck, a target speed below the ego's
//! speed means decelerate, and `stop`/`pull_over` end the sequence.

use std::sync::LazyLock;

use regex::Regex;
use serde::{Deserialize, Serialize};

use crate::oracle::{Behaviour, Intent, RoadContext, expand_intents};
use point_sim::AgentKind;
use point_sim::scene_graph::SceneGraph;

/// The points of interest of the POINT vocabulary, with the spellings the classifier accepts.
pub const POIS: [(&str, &str); 8] = [
    ("pharmacy", r"pharmacy|chemist|drugstore"),
    ("bus stop", r"bus[ -]stop|next stop|\bthat stop"),
    ("gas station", r"gas station|petrol station|filling station"),
    (
        "coffee shop",
        r"coffee shop|coffee place|\bcaf[eé]\b|coffee",
    ),
    ("hospital", r"hospital|\ber\b|emergency room"),
    ("school", r"school"),
    ("hotel", r"hotel"),
    ("parking lot", r"parking lot|car park|parking"),
];

/// Which kind of cue a pattern is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Cue {
    /// An explicit command ("slow down", "move left").
    Command,
    /// A situation that implies the intent ("tailgater", "we're late").
    Situation,
    /// A truck beside the ego without a stated side: move away, left by default.
    TruckBeside,
}

/// One row of the pattern table.
#[derive(Debug)]
struct Rule {
    intent: Intent,
    weight: u32,
    cue: Cue,
    pattern: &'static str,
}

const fn rule(intent: Intent, weight: u32, cue: Cue, pattern: &'static str) -> Rule {
    Rule {
        intent,
        weight,
        cue,
        pattern,
    }
}

/// The pattern table. Generic driving vocabulary, not sentences of any dataset.
const RULES: &[Rule] = {
    use Cue::*;
    use Intent::*;
    &[
        // Negated manoeuvres: stay in lane.
        rule(
            KeepLane,
            5,
            Command,
            r"\b(?:don'?t|do not|never|no need to|not)\b(?: \w+){0,3} (?:pass|overtake|overtaking|change|changing|move|moving|switch|weave|weaving|zigzag|try)",
        ),
        rule(
            KeepLane,
            5,
            Command,
            r"\bno (?:more )?(?:lane|overtaking|passing|zigzag|weaving|moves|lane[- ]hopping|lane changes)",
        ),
        rule(
            KeepLane,
            4,
            Command,
            r"\b(?:stay|stick|keep|hold|remain)(?: \w+){0,2} (?:lane|line|here|put|there|where)",
        ),
        rule(
            KeepLane,
            3,
            Command,
            r"\b(?:stay|stick to|hold (?:your|the|this|that) (?:lane|line)|settle|chill|cruise(?: a while)?$|fine here|good here|lane is (?:good|fine))",
        ),
        // Pull over: leave the car somewhere.
        rule(
            PullOver,
            5,
            Command,
            r"\b(?:let|drop|put|ditch) (?:me|us)\b(?: \w+){0,2} (?:out|off|down|there|here|at|by|near|on)|\b(?:drop|ditch) (?:me|us)\b|\bpull (?:over|in|up)\b|\bhop (?:out|off)\b|\b(?:i'?ll|i|let me) get (?:out|off)\b|\bgetting (?:out|off)\b|\bout of the car\b|\bleave me\b|\bpark\b|\bfind (?:a|us a) (?:spot|place)|\bthis is me\b|\bmy stop\b|\banywhere (?:here|along here|on the side)\b",
        ),
        rule(
            PullOver,
            5,
            Command,
            r"\b(?:roadside|side of the road|(?:to|on|at) the (?:side|edge)|shoulder|kerb|curb|curbside|verge|sidewalk|off the road|somewhere to (?:stop|pull))\b",
        ),
        // Stop in lane.
        rule(
            Stop,
            4,
            Command,
            r"\b(?:stop|halt|freeze|brake|brakes)\b|\bcome to a (?:full )?stop\b",
        ),
        rule(
            Stop,
            6,
            Command,
            r"\bdon'?t move (?:another|an) inch\b|\bhold it\b",
        ),
        rule(
            Stop,
            3,
            Situation,
            r"\b(?:dog|deer|cat|ducks?|animal|kids?|child(?:ren)?|pedestrians?|people crossing|crossing|fell|crash|accident)\b|\bred light\b|\bgone red\b|\bstanding still\b|\bwhoa\b|\blook out\b|\bwatch out\b",
        ),
        // Overtake: pass the slow leader.
        rule(
            Overtake,
            5,
            Command,
            r"\b(?:overtake|leapfrog|pass (?:him|her|it|them|this|that|the)|(?:get|go) (?:us )?(?:around|round|past|by|ahead of|in front of|out from behind)|(?:blow|nip|nipping|zip) past|once (?:we're|we are) past|around the)\b",
        ),
        rule(
            Overtake,
            4,
            Situation,
            r"\b(?:car|truck|bus|van|lorry|tractor|guy|he|dude|driver|tanker)\b(?: \w+){0,4} (?:slow|slowly|crawling|in no hurry|even moving|stopping)\b|\b(?:ahead|in front|before us)\b(?: \w+){0,4} (?:slow|slowly)\b",
        ),
        rule(
            Overtake,
            3,
            Situation,
            r"\b(?:stuck behind|crawling|back of (?:this|that)|slowpoke|sunday drivers?|behind (?:this|that|a|the) (?:\w+ )?(?:truck|car|bus|van|lorry|tractor)|tractor)\b",
        ),
        // Left change.
        rule(
            ChangeLeft,
            5,
            Command,
            r"\b(?:move|go|get|hop|slide|slip|scoot|drift|pull|switch|merge|head|change|shift|dodge|nudge)\b(?: \w+){0,4} (?:left|leftwards)\b|\b(?:to|into|in) the (?:left|fast|passing|outside) lane\b|\b(?:a|one) lane (?:\w+ )?(?:to the )?left\b|\bleft lane\b(?: \w+){0,3} (?:please|now|then)|^left (?:lane|side)\b|\bleftwards\b|\btwo lanes left\b|\ball the way (?:over )?to the left\b",
        ),
        rule(
            ChangeLeft,
            3,
            Situation,
            r"\b(?:lane|one|room|space|traffic) (?:to|on) (?:the|our) left\b|\bthe left one\b|\bfast lane\b|\bturn(?:ing)? left\b|\bleft (?:exit|fork|split)\b|\bfar left\b|\bslow side\b|\bon the left\b(?: \w+){0,4} (?:free|empty|moving|smoother|better|faster)\b",
        ),
        rule(
            ChangeLeft,
            3,
            TruckBeside,
            r"\b(?:truck|lorry|tanker|bus|semi|trailer|rig|van|mixer|flatbed)\b(?: \w+){0,4} (?:beside|next to|alongside|on our right|on the right|on my right)|\b(?:beside|next to|alongside) (?:us|the)\b(?: \w+){0,2} (?:truck|lorry|tanker|semi|flatbed)|\b(?:on|to) (?:our|my) right\b(?: \w+){0,3} (?:drifting|close|signalling|swerving)",
        ),
        // Right change.
        rule(
            ChangeRight,
            5,
            Command,
            r"\b(?:move|go|get|hop|slide|slip|scoot|drift|pull|switch|merge|head|tuck|come|drop back|keep|work your way|drop|shift|nudge|drifting)\b(?: \w+){0,4} (?:right|right-hand)\b|\b(?:to|into|in) the (?:right|slow|right-hand|inside) lane\b|\b(?:a|one) lane (?:\w+ )?(?:to the )?right\b|^right (?:lane|side)\b|^one right\b|\bright lane\b(?: \w+){0,3} (?:please|now|then)|\btwo (?:lanes )?right\b|\blet (?:him|her|them|it|the \w+) (?:by|through|pass|past|go)\b|\bmake way\b|\bmove over\b|\bmake (?:him|her|them) (?:a )?(?:space|room)\b|\bgive (?:him|her|them|it) (?:the|a|some) (?:way|lane|room)\b|\bget out of (?:his|her|their|the) way\b|\bout of the (?:fast|passing|overtaking) lane\b",
        ),
        rule(
            ChangeRight,
            3,
            Situation,
            r"\b(?:tailgat\w*|on our (?:bumper|tail)|glued to our|flashing|flash|honking|right behind|in (?:more of )?a hurry|holding up|ambulance|siren|police|exit|off-ramp|slow lane|calm lane|keep right|lane to our right|turn right|want(?:s)? past)\b|\b(?:guy|car|van|truck|someone|somebody|driver|bmw|tesla|motorbike)\b(?: \w+){0,2} (?:behind|back there)\b",
        ),
        rule(
            ChangeRight,
            3,
            TruckBeside,
            r"\b(?:truck|lorry|tanker|bus|semi|trailer)\b(?: \w+){0,4} (?:on our left|on the left|to our left)\b",
        ),
        // Accelerate.
        rule(
            Accelerate,
            5,
            Command,
            r"\b(?:speed (?:it )?up|faster|step on it|floor it|foot down|pick(?:ing)? up the pace|pick it up|more gas|give it (?:some )?(?:more )?gas|open (?:her|it) up|hurry up|please hurry|get (?:us )?up to|get us to \d+|bring it up|up to (?:\d+|the limit)|go quicker|more (?:fast|quick)|get moving|build up (?:some )?speed|get some speed)\b",
        ),
        rule(
            Accelerate,
            3,
            Situation,
            r"\b(?:late|hurry|miss (?:the|our|my)|meeting|flight|train|passing us|parked|snail|limit's|limit is|we go only|we are slow|so slow|too slow|dawdl\w*|behind schedule|road is (?:empty|clear|free)|totally clear)\b",
        ),
        // Decelerate.
        rule(
            Decelerate,
            5,
            Command,
            r"\b(?:slow (?:down|it|us)|slower|go slow|take it (?:slow|easy|down)|ease (?:off|up)|easy on|back (?:it|off)|calm down|not so fast|less fast|more slow|more slowly|brake a little|drop (?:your|the|our) speed|keep it (?:to|around|under|below)|gently|gentle|careful|more soft|softer|softly)\b",
        ),
        rule(
            Decelerate,
            3,
            Situation,
            r"\b(?:too fast|so fast|really fast|very fast|easy|sick|nauseous|stomach|dizzy|icy|ice|wet|fog|foggy|speed camera|school zone|limit dropped|too close|no (?:need to )?rush|terrified|scared|jolt)\b",
        ),
    ]
};

struct Compiled {
    rules: Vec<(Regex, &'static Rule)>,
    pois: Vec<(&'static str, Regex)>,
    sequencing: Regex,
    splitter: Regex,
    two_lanes: Regex,
    speed_kmh: Regex,
    speed_mph: Regex,
    speed_bare: Regex,
}

static COMPILED: LazyLock<Compiled> = LazyLock::new(|| {
    let re = |p: &str| Regex::new(p).expect("pattern table is valid");
    Compiled {
        rules: RULES.iter().map(|r| (re(r.pattern), r)).collect(),
        pois: POIS.iter().map(|(name, p)| (*name, re(p))).collect(),
        sequencing: re(r"\b(?:then|afterwards?|after that|once|first)\b"),
        splitter: re(
            r"[.!?;,:]+|\b(?:and then|then|afterwards?|after that|and after|after)\b|\band\b",
        ),
        two_lanes: re(r"\btwo(?: lanes)?\b|\ball the way\b"),
        speed_kmh: re(r"(\d+(?:\.\d+)?)\s*(?:km/h|kmh|kph|km an hour|kilomet(?:er|re)s? an hour)"),
        speed_mph: re(r"(\d+(?:\.\d+)?)\s*mph"),
        speed_bare: re(
            r"\b(?:limit(?:'s| is| dropped to)?|get us to|up to|down to|drive|go around|keep it (?:at|to|around)|hold)\s+(?:about\s+)?(\d+(?:\.\d+)?)\b",
        ),
    }
});

/// One clause that voted, for explaining a decision.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClauseVote {
    /// The clause text (lower-cased).
    pub clause: String,
    /// The winning intent of the clause.
    pub intent: Intent,
    /// Its score (sum of the weights of the matching patterns).
    pub score: u32,
    /// Whether a "truck beside us" pattern voted for it (its side may be flipped by the scene).
    pub truck_beside: bool,
    /// Whether an explicit command pattern voted for it.
    pub command: bool,
}

/// What the classifier read from a text, before any scene context.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Classification {
    /// Intents in execution order; `[keep_lane]` when nothing matched.
    pub intents: Vec<Intent>,
    /// Target speed (m/s) if the text states one.
    pub target_speed_mps: Option<f64>,
    /// The named point of interest, if any.
    pub poi: Option<String>,
    /// The clauses that voted, in order.
    pub votes: Vec<ClauseVote>,
}

fn normalize(text: &str) -> String {
    let lower = text.to_lowercase().replace(['’', '‘', '`'], "'");
    lower.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn score_clause(clause: &str) -> Option<ClauseVote> {
    let mut scores = [0u32; Intent::ALL.len()];
    let mut truck = [false; Intent::ALL.len()];
    let mut command = [false; Intent::ALL.len()];
    for (re, rule) in &COMPILED.rules {
        if re.is_match(clause) {
            let i = Intent::ALL
                .iter()
                .position(|x| *x == rule.intent)
                .expect("every intent is in ALL");
            scores[i] += rule.weight;
            truck[i] |= rule.cue == Cue::TruckBeside;
            command[i] |= rule.cue == Cue::Command;
        }
    }
    // A named place with no other reason to stop is a drop-off request.
    if COMPILED.pois.iter().any(|(_, re)| re.is_match(clause)) {
        let i = Intent::ALL
            .iter()
            .position(|x| *x == Intent::PullOver)
            .expect("pull_over is in ALL");
        if scores[i] > 0 || scores.iter().all(|s| *s == 0) {
            scores[i] += 2;
        }
        let stop = Intent::ALL
            .iter()
            .position(|x| *x == Intent::Stop)
            .expect("stop is in ALL");
        // "stop at the pharmacy" is a pull-over in POINT's labels.
        if scores[stop] > 0 {
            scores[i] += scores[stop] + 1;
        }
    }
    // Highest score wins; ties go to the earlier intent in table priority.
    let priority = [
        Intent::KeepLane,
        Intent::PullOver,
        Intent::Stop,
        Intent::Overtake,
        Intent::ChangeLeft,
        Intent::ChangeRight,
        Intent::Decelerate,
        Intent::Accelerate,
    ];
    let mut best: Option<(Intent, u32, usize)> = None;
    for intent in priority {
        let i = Intent::ALL
            .iter()
            .position(|x| *x == intent)
            .expect("every intent is in ALL");
        if scores[i] > 0 && best.is_none_or(|(_, s, _)| scores[i] > s) {
            best = Some((intent, scores[i], i));
        }
    }
    best.map(|(intent, score, i)| ClauseVote {
        clause: clause.to_string(),
        intent,
        score,
        truck_beside: truck[i],
        command: command[i],
    })
}

fn target_speed(text: &str) -> Option<f64> {
    let c = &*COMPILED;
    let number = |re: &Regex| -> Option<f64> {
        re.captures_iter(text)
            .filter_map(|cap| cap[1].parse::<f64>().ok())
            .last()
    };
    let mps = if let Some(kmh) = number(&c.speed_kmh) {
        kmh / 3.6
    } else if let Some(mph) = number(&c.speed_mph) {
        mph * 0.447_04
    } else {
        number(&c.speed_bare)? / 3.6
    };
    Some((mps * 100.0).round() / 100.0)
}

/// Classifies an instruction text into intents, without scene context.
pub fn classify(text: &str) -> Classification {
    let text = normalize(text);
    let c = &*COMPILED;
    let votes: Vec<ClauseVote> = c
        .splitter
        .split(&text)
        .map(str::trim)
        .filter(|clause| !clause.is_empty())
        .filter_map(score_clause)
        .collect();
    let sequenced = c.sequencing.is_match(&text);
    let commands: Vec<&ClauseVote> = votes.iter().filter(|v| v.command).collect();
    let chosen: Vec<&ClauseVote> = if sequenced && votes.len() >= 2 {
        votes.iter().collect()
    } else if commands.len() >= 2 {
        commands
    } else {
        votes
            .iter()
            .max_by_key(|v| v.score)
            .into_iter()
            .collect::<Vec<_>>()
    };
    let mut intents: Vec<Intent> = Vec::new();
    for vote in &chosen {
        if intents.last() != Some(&vote.intent) {
            intents.push(vote.intent);
        }
    }
    // "two lanes left": a single change intent becomes two.
    if let [one @ (Intent::ChangeLeft | Intent::ChangeRight)] = intents.as_slice()
        && c.two_lanes.is_match(&text)
    {
        intents = vec![*one, *one];
    }
    // Stop and pull-over end a sequence.
    if let Some(end) = intents.iter().position(|i| i.is_terminal()) {
        intents.truncate(end + 1);
    }
    if intents.is_empty() {
        intents.push(Intent::KeepLane);
    }
    let poi = c
        .pois
        .iter()
        .find(|(_, re)| re.is_match(&text))
        .map(|(name, _)| (*name).to_string())
        .filter(|_| intents.iter().any(|i| i.is_terminal()));
    let votes = chosen.into_iter().cloned().collect();
    Classification {
        intents,
        target_speed_mps: target_speed(&text),
        poi,
        votes,
    }
}

/// The rules baseline's result in a context: what it read and the behaviours it will run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RulesOutcome {
    /// The text classification.
    pub classification: Classification,
    /// Intents after applying the scene context (infeasible steps dropped, sides chosen).
    pub intents: Vec<Intent>,
    /// The behaviours, by the label rule, of those intents.
    pub behaviours: Vec<Behaviour>,
    /// Intents dropped because the road does not allow them, with the reason.
    pub dropped: Vec<String>,
}

/// Whether a truck is beside the ego in the lane on `left` (true) or right (false) side.
fn truck_on(scene: &SceneGraph, left: bool) -> bool {
    let lane = if left { &scene.left } else { &scene.right };
    lane.as_ref().is_some_and(|l| {
        [l.lead.as_ref(), l.rear.as_ref()]
            .into_iter()
            .flatten()
            .any(|v| v.kind == AgentKind::Truck && v.gap < 15.0)
    })
}

/// Classifies `text` and fits the result to the road (see the module docs).
/// `scene`, when given, also decides truck sides and the direction of a target speed.
pub fn interpret_in_context(
    text: &str,
    ctx: RoadContext,
    scene: Option<&SceneGraph>,
) -> RulesOutcome {
    let classification = classify(text);
    let mut intents = classification.intents.clone();
    // Scene-dependent choices.
    if let Some(scene) = scene {
        for (intent, vote) in intents.iter_mut().zip(&classification.votes) {
            if vote.truck_beside {
                match (truck_on(scene, true), truck_on(scene, false)) {
                    (true, false) => *intent = Intent::ChangeRight,
                    (false, true) => *intent = Intent::ChangeLeft,
                    _ => {}
                }
            }
        }
        if let Some(target) = classification.target_speed_mps {
            for intent in &mut intents {
                if matches!(intent, Intent::Accelerate | Intent::Decelerate) {
                    *intent = if target < scene.ego.speed {
                        Intent::Decelerate
                    } else {
                        Intent::Accelerate
                    };
                }
            }
        }
    }
    // A truck beside us on a road without a left lane: move right instead.
    for (intent, vote) in intents.iter_mut().zip(&classification.votes) {
        if vote.truck_beside && *intent == Intent::ChangeLeft && ctx.ego_lane + 1 >= ctx.lane_count
        {
            *intent = Intent::ChangeRight;
        }
    }
    // Drop the steps the road does not allow, tracking the lane as the label rule does.
    let mut kept = Vec::new();
    let mut dropped = Vec::new();
    let mut lane = ctx.ego_lane.min(ctx.lane_count.saturating_sub(1));
    for intent in intents {
        let ok = match intent {
            Intent::ChangeLeft | Intent::Overtake => lane + 1 < ctx.lane_count,
            Intent::ChangeRight => lane > 0,
            _ => true,
        };
        if !ok {
            dropped.push(format!(
                "{} from lane {lane} of {}",
                intent.name(),
                ctx.lane_count
            ));
            continue;
        }
        match intent {
            Intent::ChangeLeft => lane += 1,
            Intent::ChangeRight => lane -= 1,
            Intent::PullOver => lane = 0,
            _ => {}
        }
        kept.push(intent);
    }
    if kept.is_empty() {
        kept.push(Intent::KeepLane);
    }
    let ctx = RoadContext {
        ego_lane: ctx.ego_lane.min(ctx.lane_count.saturating_sub(1)),
        lane_count: ctx.lane_count.max(1),
    };
    let behaviours = expand_intents(&kept, ctx).unwrap_or_else(|_| vec![Behaviour::KeepLane]);
    RulesOutcome {
        classification,
        intents: kept,
        behaviours,
        dropped,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use Intent::*;

    #[test]
    fn explicit_commands() {
        assert_eq!(classify("Slow down, please.").intents, vec![Decelerate]);
        assert_eq!(classify("Speed up!").intents, vec![Accelerate]);
        assert_eq!(classify("Move to the left lane.").intents, vec![ChangeLeft]);
        assert_eq!(
            classify("Please change into the right lane").intents,
            vec![ChangeRight]
        );
        assert_eq!(classify("Overtake the van").intents, vec![Overtake]);
        assert_eq!(classify("Stop the car.").intents, vec![Stop]);
        assert_eq!(classify("Don't overtake him").intents, vec![KeepLane]);
        assert_eq!(classify("hmm, nice weather").intents, vec![KeepLane]);
    }

    #[test]
    fn compositions_keep_their_order() {
        assert_eq!(
            classify("Move left and then slow down").intents,
            vec![ChangeLeft, Decelerate]
        );
        assert_eq!(
            classify("Slow down first, then move to the right lane").intents,
            vec![Decelerate, ChangeRight]
        );
        assert_eq!(
            classify("Two lanes left, please").intents,
            vec![ChangeLeft, ChangeLeft]
        );
    }

    #[test]
    fn named_places_are_drop_offs_and_speeds_are_converted() {
        let c = classify("Drop me at the pharmacy");
        assert_eq!(c.intents, vec![PullOver]);
        assert_eq!(c.poi.as_deref(), Some("pharmacy"));
        // "stop at <place>" is labelled pull_over.
        assert_eq!(classify("Stop at the hotel").intents, vec![PullOver]);
        // 50 km/h = 13.888... m/s, 65 mph = 29.0576 m/s.
        assert_eq!(classify("Keep it to 50 km/h").target_speed_mps, Some(13.89));
        assert_eq!(classify("Go 65 mph").target_speed_mps, Some(29.06));
        assert_eq!(classify("Slow down").target_speed_mps, None);
    }

    #[test]
    fn context_drops_impossible_steps() {
        let rightmost = RoadContext {
            lane_count: 3,
            ego_lane: 0,
        };
        let out = interpret_in_context("Move to the right lane", rightmost, None);
        assert_eq!(out.intents, vec![KeepLane]);
        assert_eq!(out.behaviours, vec![Behaviour::KeepLane]);
        assert_eq!(out.dropped, vec!["change_right from lane 0 of 3"]);
        let leftmost = RoadContext {
            lane_count: 2,
            ego_lane: 1,
        };
        let out = interpret_in_context("Overtake him, then drop me at the hotel", leftmost, None);
        assert_eq!(out.intents, vec![PullOver]);
        assert_eq!(
            out.behaviours,
            vec![Behaviour::ChangeRight, Behaviour::Decelerate]
        );
    }
}
