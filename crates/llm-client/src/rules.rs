//! The `rules` baseline: a keyword/pattern intent classifier.
//!
//! **This is not an LLM.** It is the "conventional rule-based" instruction interpreter of the
//! paper's related work, kept as a baseline. Its vocabulary is general driving vocabulary
//! (manoeuvre verbs, lane words, sides, speed words, number words and units, places and
//! common traffic situations such as a tailgater, a truck beside us, a slow car ahead, being
//! late or feeling sick), organised by concept in [`vocabulary`]; where the POINT
//! instructions informed a phrase, only `tune` lines did (see `data/point/README.md`), never
//! `test` lines. It understands no paraphrase it has no pattern for, so indirect requests
//! mostly fail; that is the point of measuring it.
//!
//! How a text is read:
//! 0. Repair typing and dictation noise ([`noise`], see [`normalized`]): misspelt words are
//!    corrected against one vocabulary (the words of the patterns below and common English
//!    words), fillers ("uh", "you know") dropped, dictation slips that their neighbours make
//!    unambiguous fixed ("write lane" → right lane, "pull over hear" → here) and number words
//!    written as digits ("sixty" → 60). [`classify_without_repair`] skips this step.
//! 1. Lower-case it, split it into clauses at punctuation, at sequencing words ("then",
//!    "after", "once", "and") and score every clause against the pattern table. A negated
//!    manoeuvre ("don't pass", "no lane changes") votes for `keep_lane`.
//! 2. A text with a sequencing word keeps every clause that matched, in order; otherwise the
//!    clauses whose winning intent matched an explicit command pattern ([`Cue::Command`]) are
//!    kept, and with fewer than two of those the single best clause wins. Repeats are merged,
//!    except that "two lanes left/right" means two changes. Nothing matched means
//!    `keep_lane`.
//! 3. A target speed is read per clause from a number with a unit ("28 m/s", "60 mph",
//!    "90 km/h", "90 kph", "twenty-eight metres per second") or from a bare number after a
//!    speed word ("slow to fifty", "the limit's 80"): **bare numbers are km/h**, and only
//!    those from 10 to 200 count. Numbers may be digits or English number words. A number
//!    followed by a distance or time unit ("10 metres", "5 minutes") is not a speed. A named
//!    point of interest is read from the POINT place vocabulary ([`POIS`]).
//!
//! The result is a list of [`IntentSpec`]s: the target speed goes to the intents that take
//! one (the clause's own speed, else the instruction's only stated speed), the place to the
//! terminal intent.
//!
//! The scene context is used the way the LLM prompt tells the model to use it
//! ([`interpret_in_context`]): no right change from the rightmost lane and no left change
//! or overtake from the leftmost (such steps are dropped), a "truck beside us" without a side
//! moves away from the side where the scene shows a truck, a target speed below the ego's
//! speed means decelerate, and `stop`/`pull_over` end the sequence.

use std::sync::LazyLock;

use point_schedule_dsl::IntentSpec;
use regex::Regex;
use serde::{Deserialize, Serialize};

use crate::oracle::{Behaviour, Intent, RoadContext, expand_intents};
use point_sim::AgentKind;
use point_sim::scene_graph::SceneGraph;

pub mod noise;

/// The points of interest of the POINT vocabulary, with the spellings the classifier accepts.
pub const POIS: [(&str, &str); 8] = [
    ("pharmacy", r"pharmacy|chemist|drugstore"),
    (
        "bus stop",
        r"bus[ -]stop|\bbus stopplace\b|\bthat stopplace\b",
    ),
    (
        "gas station",
        r"gas station|petrol station|filling station|\bservices\b",
    ),
    (
        "coffee shop",
        r"coffee shop|coffee place|\bcaf[eé]\b|coffee",
    ),
    ("hospital", r"hospital|emergency room"),
    ("school", r"school\b"),
    ("hotel", r"hotel"),
    ("parking lot", r"parking lot|car park|parking garage"),
];

/// The vocabulary of the classifier, one concept per constant. Each is a regular-expression
/// alternation (no capture groups) that the pattern table ([`RULES`]) refers to by name as
/// `{NAME}`.
pub mod vocabulary {
    /// Verbs of moving sideways into another lane.
    pub const MOVE: &str = r"(?:move|moving|go|get|getting|hop|slide|slip|scoot|switch|switching|merge|merging|head|heading|change|changing|shift|pull|tuck|drift|nudge|shove|squeeze|come|cut|drop back|work your way|make a|do a)";
    /// Words for a lane.
    pub const LANE: &str = r"(?:lanes?|line)";
    /// The left side.
    pub const LEFT: &str = r"(?:left|leftwards|left-hand)";
    /// The right side.
    pub const RIGHT: &str = r"(?:right|rightwards|right-hand)";
    /// Names of the leftmost (passing) lane.
    pub const FAST_LANE: &str = r"(?:fast|passing|overtaking|outside) lane";
    /// Names of the rightmost (slow) lane.
    pub const SLOW_LANE: &str = r"(?:slow|inside|crawler|grandma|truck) lane";
    /// Road users and vehicles.
    pub const VEHICLE: &str = r"(?:car|cars|truck|lorry|bus|van|tractor|tanker|trailer|semi|rig|cyclist|bike|motorbike|motorcycle|harvester|caravan|camper|guy|fella|driver|learner|he|him|she|her|it|they|them)";
    /// Large vehicles one keeps a distance from when they are beside us.
    pub const BIG_VEHICLE: &str =
        r"(?:truck|lorry|tanker|semi|trailer|rig|bus|van|mixer|flatbed|tractor)";
    /// "Ahead of us", in the ego lane.
    pub const AHEAD: &str = r"(?:in front(?: of us)?|ahead(?: of us)?|up front|before us)";
    /// "Beside us", in a neighbour lane.
    pub const BESIDE: &str = r"(?:beside|next to|alongside)";
    /// Words saying a vehicle is slow.
    pub const SLOW: &str = r"(?:slow|slowly|crawling|crawl|creeping|dawdling|struggling|sightseeing|stalled|barely moving|even moving|going backwards|in no hurry|holding up)";
    /// Verbs of passing a vehicle.
    pub const PASS: &str =
        r"(?:overtake|leapfrog|pass|(?:get|go) (?:us )?(?:past|by|around|ahead of|in front of))";
    /// Words for a following vehicle that wants to pass.
    pub const TAILGATER: &str = r"(?:tailgat\w*|on our (?:bumper|tail)|right behind us|glued to us|flash\w*|honk\w*|want\w* past|in a hurry behind)";
    /// Emergency vehicles, for which one makes way.
    pub const EMERGENCY: &str = r"(?:police|ambulance|fire truck|fire engine|siren)";
    /// Stopping verbs.
    pub const STOP: &str = r"(?:stop|halt|freeze|brake)";
    /// Hazards on the road that call for a stop.
    pub const HAZARD: &str = r"(?:crossing|pedestrians?|kids?|child(?:ren)?|animal|deer|dog|barriers?|standing still|braking hard|in the road|on the road|emergency)";
    /// The edge of the road, where one pulls over.
    pub const KERB: &str = r"(?:roadside|side of the road|kerb|curb|curbside|verge|sidewalk|shoulder|by the road|at the side|to the side|on the side|the side)";
    /// Verbs of leaving the passenger somewhere.
    pub const DROP_OFF: &str = r"(?:let me (?:out|off|down)|drop (?:me|us)(?: off)?|put me down|leave (?:me|us)|ditch (?:me|us)|(?:i'?m|i am) (?:getting|hopping) (?:off|out)|getting off|(?:i'?ll|let me|i) get (?:off|out)|bailing|pull (?:over|in|up)|park it|park)";
    /// Words asking for more speed.
    pub const FASTER: &str = r"(?:speed (?:it |us )?up|faster|step on it|floor it|foot down|pick up the pace|pick it up|hurry up|please hurry|get a move on|get moving|build up (?:some )?speed|more gas|go quicker|accelerate)";
    /// Situations in which one wants more speed.
    pub const LATE: &str = r"(?:late|running behind|behind schedule|in a rush|miss (?:the|our|my)|waiting for us|faster than this|too slow|so slow)";
    /// Words asking for less speed.
    pub const SLOWER: &str = r"(?:slow (?:down|it|us)|slow to|down to|drop to|reduce to|slower|go slow|take it (?:slow|easy)|ease (?:off|up)|easy on|back it (?:down|off)|back off|calm down|not so fast|more slow(?:ly)?|gently|gentle|careful|decelerate|brake a little|drop (?:your|the|our) speed|reduce (?:your |the |our )?speed)";
    /// Situations in which one wants less speed: feeling unwell or unsafe, bad road.
    pub const UNWELL: &str = r"(?:sick|nauseous|stomach|dizzy|not feeling (?:good|well)|scared|terrified|nervous|shaking|uneasy|too fast|so fast|really fast|way too fast|icy|ice|wet|fog|foggy|raining|asleep|jolt|pole position|cowboy)";
    /// Words for the distance to the vehicle ahead.
    pub const GAP: &str = r"(?:gap|distance|following distance|headway)";
    /// Words telling the car not to change anything.
    pub const STAY: &str = r"(?:stay|stick|keep|hold|remain)";
    /// Lane manoeuvres that a negation forbids.
    pub const MANOEUVRE: &str = r"(?:pass|overtake|overtaking|change|changing|move|moving|switch|switching|weave|weaving|zigzag|go near)";
    /// Speed-number cues: a bare number after one of these is a speed (km/h).
    pub const SPEED_CUE: &str = r"(?:speed(?: limit)?(?: to| of| at)?|limit(?:'s| is| dropped to| of)?|set (?:it |the speed |speed |the cruise control )?to|up to|down to|back to|slow (?:down )?to|drop (?:down )?to|reduce (?:it |speed )?to|keep it (?:at|to|around|under|below)|go|do|doing|drive|driving|cruise at|hold|at|around|about|under|below|it's)";
    /// Number words, for "sixty", "twenty-eight", "one hundred and ten".
    pub const NUMBER_WORD: &str = r"(?:zero|one|two|three|four|five|six|seven|eight|nine|ten|eleven|twelve|thirteen|fourteen|fifteen|sixteen|seventeen|eighteen|nineteen|twenty|thirty|forty|fifty|sixty|seventy|eighty|ninety|hundred)";
    /// Units of kilometres per hour.
    pub const KMH: &str =
        r"(?:km/h|kmh|kph|km an hour|km per hour|kilomet(?:er|re)s (?:an|per) hour)";
    /// Units of miles per hour.
    pub const MPH: &str = r"(?:mph|miles (?:an|per) hour)";
    /// Units of metres per second.
    pub const MPS: &str = r"(?:m/s|mps|met(?:er|re)s (?:a|per) second)";
    /// Words after a number that make it something other than a speed.
    pub const NOT_SPEED_UNIT: &str = r"(?:m|metres|meters|metre|meter|feet|ft|km|kilometres|kilometers|miles|s|sec|seconds|minutes?|min|hours?|o'clock|lanes?|cars?|percent|%|yards)";
}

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

/// One row of the pattern table: a pattern over the vocabulary votes `weight` for `intent`.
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

/// The pattern table, grouped by the intent it votes for. `{NAME}` refers to
/// [`vocabulary`]. Explicit commands weigh 5–6, situations 3–4.
const RULES: &[Rule] = {
    use Cue::*;
    use Intent::*;
    &[
        // --- keep lane: negated manoeuvres and "stay" ---
        rule(
            KeepLane,
            6,
            Command,
            r"\b(?:don'?t|do not|never|no need to|not)\b(?: \w+){0,3} {MANOEUVRE}\b",
        ),
        rule(
            KeepLane,
            6,
            Command,
            r"\bno (?:more )?(?:lane changes?|lane changing|overtaking|passing|zigzag\w*|weaving|surprises|moves)\b|\bchange nothing\b",
        ),
        rule(
            KeepLane,
            5,
            Command,
            r"\b{STAY}(?: \w+){0,3} (?:{LANE}|one|here|put|there|where you are|in it|to it)\b|\bsame lane\b",
        ),
        rule(
            KeepLane,
            4,
            Situation,
            r"\b(?:we'?re|we are) (?:already )?in the (?:{LEFT}|{RIGHT}) {LANE}(?: already)?$",
        ),
        rule(
            KeepLane,
            3,
            Command,
            r"\b(?:this|our) lane is (?:good|fine)\b|\bcruise(?: a while| for a while)?$|^stay$",
        ),
        // --- pull over: leave the passenger at the roadside or a place ---
        rule(PullOver, 6, Command, r"\b{DROP_OFF}\b"),
        rule(
            PullOver,
            5,
            Command,
            r"\b(?:to|at|on|by|onto|over to) the (?:{KERB})\b|\b(?:roadside|curbside|kerbside)\b|\bfind a (?:spot|place) by the road\b",
        ),
        rule(
            PullOver,
            4,
            Situation,
            r"\b(?:my stopplace|where i'?m getting off|that's where|end of the line|the rest of the way|anywhere on this block)\b",
        ),
        // --- stop in lane ---
        rule(
            Stop,
            5,
            Command,
            r"\b{STOP}\b|\bcome to a (?:full )?(?:stop|halt)\b|\bbring us to a (?:stop|halt)\b|\bstop here\b",
        ),
        rule(
            Stop,
            7,
            Command,
            r"\bdon'?t move (?:another|an) inch\b|\bhold it\b",
        ),
        rule(Stop, 4, Situation, r"\b{HAZARD}\b|^(?:whoa[ ,]*){2,}"),
        // --- overtake the vehicle ahead ---
        rule(Overtake, 5, Command, r"\b{PASS}\b"),
        rule(
            Overtake,
            4,
            Situation,
            r"\b{VEHICLE}(?:'s)?\b(?: \w+){0,4} {SLOW}\b|\b{BIG_VEHICLE}(?:'s| is)? behind us\b|\b{AHEAD}\b(?: \w+){0,4} (?:too )?{SLOW}\b|\b(?:behind|stay behind|stuck behind) (?:him|her|them|this|that|the)\b|\b(?:in|see \w+ \w+ in) the mirror\b|\b(?:be|get) ahead of\b|\bleave (?:this|that|the) \w+(?: \w+)? behind\b|\bslowpoke\b",
        ),
        // --- change left ---
        rule(
            ChangeLeft,
            5,
            Command,
            r"\b{MOVE}\b(?: \w+){0,5} {LEFT}\b|\b{LEFT} (?:{LANE} change|side)\b|\b(?:to|into|in) the (?:{LEFT}|{LEFT} {LANE})\b|\b(?:to|into) the {FAST_LANE}\b|\b(?:a|one|1|two|2) {LANE} (?:to the )?{LEFT}\b|\b{LEFT} {LANE}\b(?: \w+){0,3} (?:please|now|then)\b|^(?:two |2 )?{LEFT}\b",
        ),
        rule(
            ChangeLeft,
            3,
            Situation,
            r"\b(?:the )?{LEFT} (?:one|lane|line)\b(?: \w+){0,4} (?:free|empty|clear|better|smoother|moving|faster)\b|\bturn(?:ing)? {LEFT}\b|\b(?:we'?re|we are) in the {SLOW_LANE}\b|\bpotholes?\b|\bcones?\b|\broadworks?\b|\b(?:gap|hole|space|room)\b(?: \w+){0,4} on the {LEFT}\b",
        ),
        rule(
            ChangeLeft,
            3,
            TruckBeside,
            r"\b{BIG_VEHICLE}\b(?: \w+){0,4} (?:{BESIDE}|on our {RIGHT}|on the {RIGHT}|to our {RIGHT})\b|\b{BESIDE} us\b|\b{BIG_VEHICLE}\b(?: \w+){0,3} (?:next to|beside) us\b",
        ),
        // --- change right ---
        rule(
            ChangeRight,
            5,
            Command,
            r"\b{MOVE}\b(?: \w+){0,5} {RIGHT}\b|\b{RIGHT} (?:{LANE} change|side)\b|\b(?:to|into|in) the (?:{RIGHT}|{RIGHT} {LANE})\b|\b(?:to|into|take) the {SLOW_LANE}\b|\b(?:a|one|1|two|2) {LANE} (?:to the )?{RIGHT}\b|\b{RIGHT} {LANE}\b(?: \w+){0,3} (?:please|now|then)\b|^(?:two |2 ){RIGHT}\b|^{RIGHT} (?:{LANE}|side|please|now)\b|\blet (?:him|her|them|it|the \w+) (?:by|through|pass|past|go)\b|\bmake way\b|\bmove over\b|\bshove over\b|\bmake (?:him|her|them) (?:a )?(?:space|room)\b|\bgive (?:him|her|them|it) (?:the|a|some) (?:way|lane|room)\b|\bget out of (?:his|her|their|the) way\b|\b(?:out of|camps? in|camping in|parked in|sitting in|hogging) the {FAST_LANE}\b",
        ),
        rule(
            ChangeRight,
            4,
            Situation,
            r"\b{TAILGATER}\b|\b{EMERGENCY}\b|\b(?:someone|somebody|guy|car|motorbikes?) (?:\w+ ){0,3}(?:behind|back there)\b|\b(?:we'?re|we are) holding up\b|\bexit\b|\boff-ramp\b|\bturn(?:ing)? {RIGHT}\b|\b{RIGHT} {LANE}'?s? (?:is )?(?:empty|free|clear)\b|\bmedian\b|\b(?:gap|hole|space|room)\b(?: \w+){0,4} on the {RIGHT}\b",
        ),
        rule(ChangeRight, 6, Command, r"\bkeep (?:to the )?{RIGHT}\b"),
        rule(
            ChangeRight,
            3,
            TruckBeside,
            r"\b{BIG_VEHICLE}\b(?: \w+){0,4} (?:on our {LEFT}|on the {LEFT}|to our {LEFT})\b",
        ),
        // --- accelerate ---
        rule(
            Accelerate,
            5,
            Command,
            r"\b{FASTER}\b|\b(?:get|bring|take) (?:us |it )?up to\b|\bup to (?:the limit|{NUM})|\b(?:close|shrink|reduce) the {GAP}\b",
        ),
        rule(Accelerate, 3, Situation, r"\b{LATE}\b|\b\d+ o'clock\b"),
        // --- decelerate ---
        rule(
            Decelerate,
            5,
            Command,
            r"\b{SLOWER}\b|\b(?:increase|widen|open up|extend|more) (?:the |our )?{GAP}\b|\b(?:keep|leave) (?:a )?(?:bigger|larger|longer|more) {GAP}\b|\bfollow(?:ing)? (?:too|so) close\b",
        ),
        rule(
            Decelerate,
            3,
            Situation,
            r"\b{UNWELL}\b|\bspeed camera\b|\bschool zone\b|\blimit dropped\b|\b(?:no|in no) (?:hurry|rush)\b",
        ),
    ]
};

/// The [`vocabulary`] entries by the name the patterns use for them.
const VOCABULARY_TABLE: [(&str, &str); 33] = {
    use vocabulary::*;
    [
        ("MOVE", MOVE),
        ("LANE", LANE),
        ("LEFT", LEFT),
        ("RIGHT", RIGHT),
        ("FAST_LANE", FAST_LANE),
        ("SLOW_LANE", SLOW_LANE),
        ("VEHICLE", VEHICLE),
        ("BIG_VEHICLE", BIG_VEHICLE),
        ("AHEAD", AHEAD),
        ("BESIDE", BESIDE),
        ("SLOW", SLOW),
        ("PASS", PASS),
        ("TAILGATER", TAILGATER),
        ("EMERGENCY", EMERGENCY),
        ("STOP", STOP),
        ("HAZARD", HAZARD),
        ("KERB", KERB),
        ("DROP_OFF", DROP_OFF),
        ("FASTER", FASTER),
        ("LATE", LATE),
        ("SLOWER", SLOWER),
        ("UNWELL", UNWELL),
        ("GAP", GAP),
        ("STAY", STAY),
        ("MANOEUVRE", MANOEUVRE),
        ("SPEED_CUE", SPEED_CUE),
        ("NUMBER_WORD", NUMBER_WORD),
        ("KMH", KMH),
        ("MPH", MPH),
        ("MPS", MPS),
        ("NOT_SPEED_UNIT", NOT_SPEED_UNIT),
        ("NUM", NUM),
        ("UNIT", UNIT),
    ]
};

/// Replaces every `{NAME}` in `pattern` by the [`vocabulary`] entry `NAME`.
fn expand_vocabulary(pattern: &str) -> String {
    let mut out = pattern.to_string();
    for (name, value) in VOCABULARY_TABLE {
        out = out.replace(&format!("{{{name}}}"), value);
    }
    out
}

/// A number: digits (a decimal point kept as `\u{2024}` by [`normalize`]) or number words.
const NUM: &str = r"(?:\d+(?:[.\x{2024}]\d+)?|{NUMBER_WORD}(?:[ -]{NUMBER_WORD})*)";
/// A speed unit.
const UNIT: &str = r"(?:{KMH}|{MPH}|{MPS})";

struct Compiled {
    rules: Vec<(Regex, &'static Rule)>,
    pois: Vec<(&'static str, Regex)>,
    sequencing: Regex,
    splitter: Regex,
    two_lanes: Regex,
    speed_with_unit: Regex,
    speed_bare: Regex,
    not_speed_unit: Regex,
    kmh: Regex,
    mph: Regex,
    stop_noun: Regex,
}

static COMPILED: LazyLock<Compiled> = LazyLock::new(|| {
    // The patterns are constants of this module; the unit tests compile every one of them.
    let re = |p: &str| {
        // NUM and UNIT contain names themselves: expand twice.
        let p = expand_vocabulary(&expand_vocabulary(p));
        Regex::new(&p).unwrap_or_else(|e| panic!("pattern table is valid: {e}"))
    };
    Compiled {
        rules: RULES.iter().map(|r| (re(r.pattern), r)).collect(),
        pois: POIS.iter().map(|(name, p)| (*name, re(p))).collect(),
        sequencing: re(r"\b(?:then|afterwards?|after that|once|first|until)\b"),
        splitter: re(
            r"[.!?;,:]+|\b(?:and then|then|afterwards?|after that|and after|after|until)\b|\band\b",
        ),
        two_lanes: re(r"\b(?:two|2)(?: lanes)?\b|\ball the way\b"),
        speed_with_unit: re(r"\b({NUM}) ?({UNIT})\b"),
        speed_bare: re(r"\b{SPEED_CUE} (?:about |around |roughly )?({NUM})\b(?: ?(\S+))?"),
        not_speed_unit: re(r"^{NOT_SPEED_UNIT}\b"),
        kmh: re(r"^{KMH}$"),
        mph: re(r"^{MPH}$"),
        stop_noun: re(r"\b(bus|my|that|next|our|your) stop\b"),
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
    /// The target speed (m/s) stated in this clause, if any.
    #[serde(default)]
    pub target_speed_mps: Option<f64>,
}

/// What the classifier read from a text, before any scene context.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Classification {
    /// Intents in execution order; `[keep_lane]` when nothing matched.
    pub intents: Vec<Intent>,
    /// The intents with their parameters: target speeds on the intents that take one, the
    /// place on the terminal intent.
    pub specs: Vec<IntentSpec>,
    /// Target speed (m/s) if the text states one (the last one stated).
    pub target_speed_mps: Option<f64>,
    /// The named point of interest, if any.
    pub poi: Option<String>,
    /// The clauses that voted, in order.
    pub votes: Vec<ClauseVote>,
}

/// The vocabulary of the spelling step of [`normalize`]: the words of the pattern table, of
/// the concept [`vocabulary`] and of the places, and [`noise::GENERAL_WORDS`].
static VOCABULARY: LazyLock<noise::Vocabulary> = LazyLock::new(|| {
    let expand = |p: &str| expand_vocabulary(&expand_vocabulary(p));
    let patterns: Vec<String> = RULES
        .iter()
        .map(|r| r.pattern)
        .chain(VOCABULARY_TABLE.iter().map(|(_, v)| *v))
        .chain(POIS.iter().map(|(_, p)| *p))
        .map(expand)
        .collect();
    noise::Vocabulary::new(patterns.iter().map(String::as_str))
});

/// The text the patterns read: lower-cased, apostrophes unified, whitespace collapsed, the
/// noise repaired ([`noise`]: spelling, fillers, dictation slips, number words to digits),
/// decimal points inside numbers kept out of the clause splitter, the "and" of "one hundred
/// and ten" dropped, a repeated "whoa, whoa" joined into one clause and "stop" as a noun
/// ("the bus stop", "my stop") marked as `stopplace`, so that it is not read as the verb.
pub fn normalized(text: &str) -> String {
    normalize(text, true)
}

/// [`normalized`], with the noise repair only when `repair` is set.
fn normalize(text: &str, repair: bool) -> String {
    let lower = text.to_lowercase().replace(['’', '‘', '`'], "'");
    let words = lower.split_whitespace().collect::<Vec<_>>().join(" ");
    let words = if repair {
        noise::repair(&words, &VOCABULARY)
    } else {
        words
    };
    let chars: Vec<char> = words.chars().collect();
    let mut out = String::with_capacity(words.len());
    for (i, &c) in chars.iter().enumerate() {
        let between_digits = i > 0
            && chars[i - 1].is_ascii_digit()
            && chars.get(i + 1).is_some_and(char::is_ascii_digit);
        out.push(if c == '.' && between_digits {
            '\u{2024}'
        } else {
            c
        });
    }
    let mut out = out.replace("hundred and ", "hundred ");
    while out.contains("whoa, whoa") {
        out = out.replace("whoa, whoa", "whoa whoa");
    }
    COMPILED
        .stop_noun
        .replace_all(&out, "$1 stopplace")
        .into_owned()
}

/// The English number words 0–19, in order: the one copy the rules'
/// number reading, their noise repair and the benchmark's perturber use.
pub const NUMBER_WORDS: [&str; 20] = [
    "zero",
    "one",
    "two",
    "three",
    "four",
    "five",
    "six",
    "seven",
    "eight",
    "nine",
    "ten",
    "eleven",
    "twelve",
    "thirteen",
    "fourteen",
    "fifteen",
    "sixteen",
    "seventeen",
    "eighteen",
    "nineteen",
];

/// The English tens 20–90, in order ("twenty" is 20).
pub const TENS_WORDS: [&str; 8] = [
    "twenty", "thirty", "forty", "fifty", "sixty", "seventy", "eighty", "ninety",
];

/// The value of a number in digits or English words ("28", "28.5", "sixty",
/// "twenty-eight", "one hundred ten"); `None` when it is neither.
pub fn number_value(text: &str) -> Option<f64> {
    let text = text.trim().replace('\u{2024}', ".");
    if let Ok(v) = text.parse::<f64>() {
        return Some(v);
    }
    const SMALL: [&str; 20] = NUMBER_WORDS;
    const TENS: [&str; 8] = TENS_WORDS;
    let mut total = 0u32;
    let mut any = false;
    for word in text
        .split([' ', '-'])
        .filter(|w| !w.is_empty() && *w != "and")
    {
        if let Some(v) = SMALL.iter().position(|w| *w == word) {
            total += v as u32;
        } else if let Some(t) = TENS.iter().position(|w| *w == word) {
            total += 20 + 10 * t as u32;
        } else if word == "hundred" {
            total = total.max(1) * 100;
        } else {
            return None;
        }
        any = true;
    }
    any.then_some(f64::from(total))
}

/// The range of a bare number read as a speed (km/h): "it's 2" is no speed.
const BARE_KMH: std::ops::RangeInclusive<f64> = 10.0..=200.0;

/// Rounds a speed to 2 decimals (the dataset's precision).
fn round2(v: f64) -> f64 {
    (v * 100.0).round() / 100.0
}

/// The target speed (m/s) stated in `clause`, if any (see the module docs for units).
fn clause_speed(clause: &str) -> Option<f64> {
    let c = &*COMPILED;
    if let Some(cap) = c.speed_with_unit.captures_iter(clause).last() {
        let value = number_value(&cap[1])?;
        let unit = &cap[2];
        let mps = if c.kmh.is_match(unit) {
            value / 3.6
        } else if c.mph.is_match(unit) {
            value * 0.447_04
        } else {
            value
        };
        return Some(round2(mps));
    }
    c.speed_bare
        .captures_iter(clause)
        .filter(|cap| {
            cap.get(2)
                .is_none_or(|next| !c.not_speed_unit.is_match(next.as_str()))
        })
        .filter_map(|cap| number_value(&cap[1]))
        .filter(|kmh| BARE_KMH.contains(kmh))
        .last()
        .map(|kmh| round2(kmh / 3.6))
}

fn intent_index(intent: Intent) -> usize {
    Intent::ALL
        .iter()
        .position(|x| *x == intent)
        .unwrap_or_default()
}

fn score_clause(clause: &str) -> Option<ClauseVote> {
    let mut scores = [0u32; Intent::ALL.len()];
    let mut truck = [false; Intent::ALL.len()];
    let mut command = [false; Intent::ALL.len()];
    for (re, rule) in &COMPILED.rules {
        if re.is_match(clause) {
            let i = intent_index(rule.intent);
            scores[i] += rule.weight;
            truck[i] |= rule.cue == Cue::TruckBeside;
            command[i] |= rule.cue == Cue::Command;
        }
    }
    let speed = clause_speed(clause);
    // A stated speed with no other reason is a speed command: a direction word decides,
    // "up to" and bare "go 60 mph" speed up (the scene may flip it, see the module docs).
    if speed.is_some() && scores.iter().all(|s| *s == 0) {
        scores[intent_index(Intent::Accelerate)] += 4;
        command[intent_index(Intent::Accelerate)] = true;
    }
    // A named place with no other reason to stop is a drop-off request.
    if COMPILED.pois.iter().any(|(_, re)| re.is_match(clause)) {
        let pull = intent_index(Intent::PullOver);
        if scores[pull] > 0 || scores.iter().all(|s| *s == 0) {
            scores[pull] += 2;
        }
    }
    // Highest score wins; ties go to the earlier intent in this priority.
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
        let i = intent_index(intent);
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
        target_speed_mps: speed,
    })
}

/// The intents with parameters: each speed-taking intent gets its clause's speed, or the
/// instruction's only stated speed; the terminal intent gets the place.
fn specs_of(
    intents: &[Intent],
    votes: &[ClauseVote],
    speeds: &[f64],
    poi: Option<&str>,
) -> Vec<IntentSpec> {
    let only_speed = match speeds {
        [one] => Some(*one),
        _ => None,
    };
    intents
        .iter()
        .enumerate()
        .map(|(k, &intent)| {
            let own = votes.get(k).and_then(|v| v.target_speed_mps);
            IntentSpec {
                intent,
                place: poi.filter(|_| intent.takes_place()).map(str::to_owned),
                target_speed_mps: own.or(only_speed).filter(|_| intent.takes_speed()),
            }
        })
        .collect()
}

/// Classifies an instruction text into intents with parameters, without scene context.
pub fn classify(text: &str) -> Classification {
    classify_normalized(&normalize(text, true))
}

/// [`classify`] without the noise repair of [`normalized`] (the ablation that measures it).
pub fn classify_without_repair(text: &str) -> Classification {
    classify_normalized(&normalize(text, false))
}

fn classify_normalized(text: &str) -> Classification {
    let c = &*COMPILED;
    let clauses: Vec<&str> = c
        .splitter
        .split(text)
        .map(str::trim)
        .filter(|clause| !clause.is_empty())
        .collect();
    let speeds: Vec<f64> = clauses.iter().filter_map(|cl| clause_speed(cl)).collect();
    let votes: Vec<ClauseVote> = clauses.iter().filter_map(|cl| score_clause(cl)).collect();
    let sequenced = c.sequencing.is_match(text);
    let commands: Vec<&ClauseVote> = votes.iter().filter(|v| v.command).collect();
    let chosen: Vec<&ClauseVote> = if sequenced && votes.len() >= 2 {
        votes.iter().collect()
    } else if commands.len() >= 2 {
        commands
    } else {
        // The best clause; on a tie the first one.
        votes
            .iter()
            .rev()
            .max_by_key(|v| v.score)
            .into_iter()
            .collect()
    };
    let mut intents: Vec<Intent> = Vec::new();
    let mut kept_votes: Vec<ClauseVote> = Vec::new();
    for vote in &chosen {
        if intents.last() != Some(&vote.intent) {
            intents.push(vote.intent);
            kept_votes.push((*vote).clone());
        }
    }
    // "two lanes left": a single change intent becomes two.
    if let [one @ (Intent::ChangeLeft | Intent::ChangeRight)] = intents.as_slice()
        && c.two_lanes.is_match(text)
    {
        intents = vec![*one, *one];
        kept_votes.push(kept_votes[0].clone());
    }
    // Stop and pull-over end a sequence.
    if let Some(end) = intents.iter().position(|i| i.is_terminal()) {
        intents.truncate(end + 1);
        kept_votes.truncate(end + 1);
    }
    if intents.is_empty() {
        intents.push(Intent::KeepLane);
    }
    let poi = c
        .pois
        .iter()
        .find(|(_, re)| re.is_match(text))
        .map(|(name, _)| (*name).to_string())
        .filter(|_| intents.iter().any(|i| i.is_terminal()));
    let specs = specs_of(&intents, &kept_votes, &speeds, poi.as_deref());
    Classification {
        intents,
        specs,
        target_speed_mps: speeds.last().copied(),
        poi,
        votes: kept_votes,
    }
}

/// The rules baseline's result in a context: what it read and the behaviours it will run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RulesOutcome {
    /// The text classification.
    pub classification: Classification,
    /// Intents after applying the scene context (infeasible steps dropped, sides chosen).
    pub intents: Vec<Intent>,
    /// Those intents with their parameters (target speeds, the place on the terminal one).
    pub specs: Vec<IntentSpec>,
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
    let mut specs = classification.specs.clone();
    let truck_beside: Vec<bool> = (0..specs.len())
        .map(|k| classification.votes.get(k).is_some_and(|v| v.truck_beside))
        .collect();
    // Scene-dependent choices.
    if let Some(scene) = scene {
        for (spec, &truck) in specs.iter_mut().zip(&truck_beside) {
            if truck {
                match (truck_on(scene, true), truck_on(scene, false)) {
                    (true, false) => spec.intent = Intent::ChangeRight,
                    (false, true) => spec.intent = Intent::ChangeLeft,
                    _ => {}
                }
            }
            if let Some(target) = spec.target_speed_mps
                && matches!(spec.intent, Intent::Accelerate | Intent::Decelerate)
            {
                spec.intent = if target < scene.ego.speed {
                    Intent::Decelerate
                } else {
                    Intent::Accelerate
                };
            }
        }
    }
    // A truck beside us on a road without a left lane: move right instead.
    for (spec, &truck) in specs.iter_mut().zip(&truck_beside) {
        if truck && spec.intent == Intent::ChangeLeft && ctx.ego_lane + 1 >= ctx.lane_count {
            spec.intent = Intent::ChangeRight;
        }
    }
    // Drop the steps the road does not allow, tracking the lane as the label rule does.
    let mut kept = Vec::new();
    let mut dropped = Vec::new();
    let mut lane = ctx.ego_lane.min(ctx.lane_count.saturating_sub(1));
    for spec in specs {
        let ok = match spec.intent {
            Intent::ChangeLeft | Intent::Overtake => lane + 1 < ctx.lane_count,
            Intent::ChangeRight => lane > 0,
            _ => true,
        };
        if !ok {
            dropped.push(format!(
                "{} from lane {lane} of {}",
                spec.intent.name(),
                ctx.lane_count
            ));
            continue;
        }
        match spec.intent {
            Intent::ChangeLeft => lane += 1,
            Intent::ChangeRight => lane -= 1,
            Intent::PullOver => lane = 0,
            _ => {}
        }
        kept.push(spec);
    }
    if kept.is_empty() {
        kept.push(IntentSpec::plain(Intent::KeepLane));
    }
    let intents: Vec<Intent> = kept.iter().map(|s| s.intent).collect();
    let ctx = RoadContext {
        ego_lane: ctx.ego_lane.min(ctx.lane_count.saturating_sub(1)),
        lane_count: ctx.lane_count.max(1),
    };
    let behaviours = expand_intents(&intents, ctx).unwrap_or_else(|_| vec![Behaviour::KeepLane]);
    RulesOutcome {
        classification,
        intents,
        specs: kept,
        behaviours,
        dropped,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use Intent::*;

    fn intents(text: &str) -> Vec<Intent> {
        classify(text).intents
    }

    fn speed(text: &str) -> Option<f64> {
        classify(text).target_speed_mps
    }

    #[test]
    fn every_pattern_compiles() {
        assert_eq!(COMPILED.rules.len(), RULES.len());
        for rule in RULES {
            let p = expand_vocabulary(&expand_vocabulary(rule.pattern));
            let unexpanded = p
                .split('{')
                .skip(1)
                .any(|rest| rest.starts_with(|c: char| c.is_ascii_uppercase()));
            assert!(!unexpanded, "unexpanded name in {p}");
        }
    }

    #[test]
    fn number_words_and_digits() {
        assert_eq!(number_value("28"), Some(28.0));
        assert_eq!(number_value("28\u{2024}5"), Some(28.5));
        assert_eq!(number_value("sixty"), Some(60.0));
        assert_eq!(number_value("twenty-eight"), Some(28.0));
        assert_eq!(number_value("twenty eight"), Some(28.0));
        assert_eq!(number_value("one hundred ten"), Some(110.0));
        assert_eq!(number_value("a lot"), None);
    }

    #[test]
    fn units_convert_and_bare_numbers_are_kmh() {
        // 28 m/s stays 28; 60 mph = 60 × 0.44704 = 26.8224; 90 km/h = 25.0.
        assert_eq!(speed("Set speed to 28 m/s"), Some(28.0));
        assert_eq!(speed("Set speed to 28 meters per second"), Some(28.0));
        assert_eq!(speed("go 60 mph"), Some(26.82));
        assert_eq!(speed("do 90 km/h"), Some(25.0));
        assert_eq!(speed("do 90 kph"), Some(25.0));
        // Bare numbers after a speed word are km/h: 50 / 3.6 = 13.888…
        assert_eq!(speed("slow to fifty"), Some(13.89));
        assert_eq!(speed("set speed to twenty-eight m/s"), Some(28.0));
        assert_eq!(speed("drive at 28.5 m/s"), Some(28.5));
        // A distance or a time is no speed.
        assert_eq!(speed("increase the gap by 10 metres"), None);
        assert_eq!(speed("the school is about 5 minutes away"), None);
        assert_eq!(speed("slow down"), None);
        // A bare number outside 10..=200 km/h is no speed.
        assert_eq!(speed("it's 2"), None);
        assert_eq!(speed("drive at 10"), Some(2.78));
    }

    #[test]
    fn explicit_numeric_commands() {
        let c = classify("Set speed to 28 m/s");
        assert_eq!(c.intents, vec![Accelerate]);
        assert_eq!(c.specs[0].target_speed_mps, Some(28.0));
        let c = classify("Go 60 mph.");
        assert_eq!(c.intents, vec![Accelerate]);
        assert_eq!(c.specs[0].target_speed_mps, Some(26.82));
        assert_eq!(intents("Do 90 km/h"), vec![Accelerate]);
        let c = classify("Slow to fifty.");
        assert_eq!(c.intents, vec![Decelerate]);
        assert_eq!(c.specs[0].target_speed_mps, Some(13.89));
        let c = classify("Increase the gap by 10 metres.");
        assert_eq!(c.intents, vec![Decelerate]);
        assert_eq!(c.specs[0].target_speed_mps, None);
        assert_eq!(intents("Make a left lane change"), vec![ChangeLeft]);
        assert_eq!(intents("Change lanes to the right"), vec![ChangeRight]);
        assert_eq!(intents("Two lanes left"), vec![ChangeLeft, ChangeLeft]);
        let c = classify("Pull over at the pharmacy");
        assert_eq!(c.intents, vec![PullOver]);
        assert_eq!(c.specs[0].place.as_deref(), Some("pharmacy"));
        assert_eq!(intents("Stop here."), vec![Stop]);
    }

    #[test]
    fn manoeuvre_verbs_and_sides() {
        assert_eq!(intents("Move to the left lane."), vec![ChangeLeft]);
        assert_eq!(
            intents("Please change into the right lane"),
            vec![ChangeRight]
        );
        assert_eq!(intents("Scoot over to the left"), vec![ChangeLeft]);
        assert_eq!(intents("Merge right when you can"), vec![ChangeRight]);
        assert_eq!(intents("One lane to the left, please"), vec![ChangeLeft]);
    }

    #[test]
    fn lane_names() {
        assert_eq!(intents("Get into the passing lane"), vec![ChangeLeft]);
        assert_eq!(intents("Get out of the fast lane"), vec![ChangeRight]);
        assert_eq!(intents("Take the slow lane"), vec![ChangeRight]);
        assert_eq!(intents("Keep right"), vec![ChangeRight]);
    }

    #[test]
    fn keep_lane_and_negation() {
        assert_eq!(intents("Don't overtake him"), vec![KeepLane]);
        assert_eq!(intents("No lane changes, please"), vec![KeepLane]);
        assert_eq!(intents("Stay in this lane"), vec![KeepLane]);
        assert_eq!(intents("hmm, nice weather"), vec![KeepLane]);
    }

    #[test]
    fn speed_words() {
        assert_eq!(intents("Slow down, please."), vec![Decelerate]);
        assert_eq!(intents("Speed up!"), vec![Accelerate]);
        assert_eq!(intents("Ease off a little"), vec![Decelerate]);
        assert_eq!(intents("Step on it"), vec![Accelerate]);
    }

    #[test]
    fn situations() {
        // Tailgater and emergency vehicles: make way to the right.
        assert_eq!(intents("There's a tailgater on us"), vec![ChangeRight]);
        assert_eq!(intents("An ambulance is coming"), vec![ChangeRight]);
        // A truck beside us: move away (left by default, right when it is on our left).
        let c = classify("That lorry next to us is huge");
        assert_eq!(c.intents, vec![ChangeLeft]);
        assert!(c.votes[0].truck_beside);
        assert_eq!(
            intents("The tanker on our left is too close"),
            vec![ChangeRight]
        );
        // A slow vehicle ahead: overtake.
        assert_eq!(intents("The van in front is so slow"), vec![Overtake]);
        // Late: faster. Sick: slower. A hazard: stop.
        assert_eq!(intents("We're going to be late"), vec![Accelerate]);
        assert_eq!(intents("I feel sick"), vec![Decelerate]);
        assert_eq!(intents("Pedestrians on the road!"), vec![Stop]);
    }

    #[test]
    fn places_are_drop_offs() {
        let c = classify("Drop me at the hotel");
        assert_eq!(c.intents, vec![PullOver]);
        assert_eq!(c.poi.as_deref(), Some("hotel"));
        let c = classify("Find the car park, I'll get off there");
        assert_eq!(c.poi.as_deref(), Some("parking lot"));
        assert_eq!(intents("Let me out by the kerb"), vec![PullOver]);
    }

    #[test]
    fn compositions_keep_their_order_and_their_speeds() {
        assert_eq!(
            intents("Move left and then slow down"),
            vec![ChangeLeft, Decelerate]
        );
        assert_eq!(
            intents("Slow down first, then move to the right lane"),
            vec![Decelerate, ChangeRight]
        );
        let c = classify("Slow to 50 km/h, then speed up to 80 km/h");
        assert_eq!(c.intents, vec![Decelerate, Accelerate]);
        // 50 / 3.6 = 13.89, 80 / 3.6 = 22.22.
        assert_eq!(c.specs[0].target_speed_mps, Some(13.89));
        assert_eq!(c.specs[1].target_speed_mps, Some(22.22));
        // One stated speed goes to every intent that takes one.
        let c = classify("Get up to 100 km/h and then stay in this lane");
        assert_eq!(c.intents, vec![Accelerate, KeepLane]);
        assert_eq!(c.specs[0].target_speed_mps, Some(27.78));
        assert_eq!(c.specs[1].target_speed_mps, Some(27.78));
    }

    #[test]
    fn context_drops_impossible_steps() {
        let rightmost = RoadContext {
            lane_count: 3,
            ego_lane: 0,
        };
        let out = interpret_in_context("Move to the right lane", rightmost, None);
        assert_eq!(out.intents, vec![KeepLane]);
        assert_eq!(out.specs, vec![IntentSpec::plain(KeepLane)]);
        assert_eq!(out.behaviours, vec![Behaviour::KeepLane]);
        assert_eq!(out.dropped, vec!["change_right from lane 0 of 3"]);
        let leftmost = RoadContext {
            lane_count: 2,
            ego_lane: 1,
        };
        let out = interpret_in_context("Overtake him, then I get off by the hotel", leftmost, None);
        assert_eq!(out.intents, vec![PullOver]);
        assert_eq!(out.specs[0].place.as_deref(), Some("hotel"));
        assert_eq!(
            out.behaviours,
            vec![Behaviour::ChangeRight, Behaviour::Decelerate]
        );
    }

    #[test]
    fn misspelt_and_dictated_instructions_are_repaired() {
        assert_eq!(intents("plz chnage to teh left lane"), vec![ChangeLeft]);
        assert_eq!(intents("overtak the car ahaed"), vec![Overtake]);
        assert_eq!(intents("pul over hear pls"), vec![PullOver]);
        let c = classify("slwo down to sixty km/h");
        assert_eq!(c.intents, vec![Decelerate]);
        // 60 / 3.6 = 16.666…
        assert_eq!(c.specs[0].target_speed_mps, Some(16.67));
        // Without the repair they all fall to keep_lane.
        for text in [
            "plz chnage to teh left lane",
            "overtak the car ahaed",
            "pul over hear pls",
        ] {
            assert_eq!(
                classify_without_repair(text).intents,
                vec![KeepLane],
                "{text}"
            );
        }
        assert_eq!(
            normalized("plz chnage to teh left lane"),
            "please change to the left lane"
        );
        assert_eq!(normalized("pul over hear pls"), "pull over here please");
        assert_eq!(
            normalized("slwo down to sixty km/h"),
            "slow down to 60 km/h"
        );
    }

    #[test]
    fn dictation_slips_and_fillers() {
        assert_eq!(intents("Write lane, please"), vec![ChangeRight]);
        assert_eq!(intents("Move into the write lane"), vec![ChangeRight]);
        assert_eq!(intents("merge lift when you can"), vec![ChangeLeft]);
        assert_eq!(intents("go to the lift lane"), vec![ChangeLeft]);
        assert_eq!(intents("uh, pull, um, over"), vec![PullOver]);
        assert_eq!(intents("Pull like over, you know"), vec![PullOver]);
        assert_eq!(intents("so down please"), vec![Decelerate]);
        assert_eq!(intents("speech up"), vec![Accelerate]);
        let c = classify("slow down two forty-five mph");
        assert_eq!(c.intents, vec![Decelerate]);
        // 45 mph = 45 × 0.44704 = 20.1168 m/s.
        assert_eq!(c.specs[0].target_speed_mps, Some(20.12));
        // A verb "like" stays.
        assert_eq!(normalized("I'd like you to stop"), "i'd like you to stop");
    }

    #[test]
    fn number_words_become_digits() {
        assert_eq!(normalized("sixty"), "60");
        assert_eq!(normalized("forty-five and forty five"), "45 and 45");
        assert_eq!(normalized("one hundred twenty"), "120");
        assert_eq!(normalized("one hundred and twenty"), "120");
        assert_eq!(
            normalized("the left one, two lanes"),
            "the left one, two lanes"
        );
        assert_eq!(speed("go one hundred twenty"), Some(33.33));
        assert_eq!(speed("drive at forty five mph"), Some(20.12));
    }

    #[test]
    fn the_repair_leaves_correct_words_and_numbers_alone() {
        for text in [
            "please change to the left lane when it is clear",
            "the truck ahead is slow, overtake it",
            "set speed to 28.5 m/s",
            "go 60 mph",
            "i told them 3 o'clock and it's 2:55",
        ] {
            let plain = normalize(text, false);
            assert_eq!(normalized(text), plain, "{text}");
            assert_eq!(classify(text), classify_without_repair(text), "{text}");
        }
        // An ambiguous typo ("bame": game, name, came, same ...) is left alone.
        assert_eq!(normalized("the bame lane"), "the bame lane");
    }
}
