//! The noise perturber: seeded, deterministic damage to an instruction's
//! text, of the kinds a typed or dictated instruction suffers.
//!
//! [`perturb`] reads the text as words and separators and, with a
//! ChaCha8 stream seeded by the caller, applies in one left-to-right pass:
//!
//! - **speech-recognition confusions** ([`CONFUSIONS`]): a word with a
//!   near-homophone is replaced by it with probability `severity` ("right"
//!   → "write", "left" → "lift", "sixty" ↔ "sixteen"); before that, a
//!   number of up to three digits is spelt out with probability
//!   `severity` ("60" → "sixty"), as dictation writes it;
//! - **typos**, on any other word of at least three letters, with
//!   probability `severity`: two adjacent letters swapped, a letter
//!   dropped, a letter replaced by a QWERTY neighbour
//!   ([`keyboard_neighbours`]) or a letter doubled, one of the four chosen
//!   uniformly;
//! - **fillers** ([`FILLERS`]: "uh", "um", "like", "you know") inserted
//!   before a word with probability `severity / 3`;
//! - **punctuation**: each punctuation mark dropped with probability
//!   `severity`;
//! - **casing**: the whole text lower-cased with probability `severity`,
//!   else upper-cased with probability `severity / 4`.
//!
//! A pass that changed nothing (short texts at low severity) is repeated
//! with the stream continuing, so a perturbed text always differs from its
//! source when `severity > 0`. `severity = 0` returns the text unchanged.
//! The benchmark's two levels are [`SEVERITY_LOW`] and [`SEVERITY_HIGH`].
//!
//! The same text, seed and severity give the same output on every machine
//! (no hashing of pointers, no floating-point beyond comparisons of
//! uniform draws).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The lower of the report's two severities: about one word in ten edited.
pub const SEVERITY_LOW: f64 = 0.1;
/// The higher of the report's two severities: about one word in four.
pub const SEVERITY_HIGH: f64 = 0.25;

/// Near-homophones a speech recogniser confuses, both ways where both are
/// words a passenger says. Lower case; matched case-insensitively on whole
/// words.
pub const CONFUSIONS: &[(&str, &str)] = &[
    ("right", "write"),
    ("left", "lift"),
    ("lane", "line"),
    ("lanes", "lines"),
    ("brake", "break"),
    ("here", "hear"),
    ("there", "their"),
    ("to", "two"),
    ("for", "four"),
    ("pass", "past"),
    ("slow", "so"),
    ("speed", "speech"),
    ("merge", "merch"),
    ("pull", "pool"),
    ("stop", "stuff"),
    ("ahead", "a head"),
    ("truck", "track"),
    ("bus", "buzz"),
    ("way", "weigh"),
    ("thirty", "thirteen"),
    ("forty", "fourteen"),
    ("fifty", "fifteen"),
    ("sixty", "sixteen"),
    ("seventy", "seventeen"),
    ("eighty", "eighteen"),
    ("ninety", "nineteen"),
];

/// Fillers of spoken language.
pub const FILLERS: &[&str] = &["uh", "um", "like", "you know"];

/// The letters next to `c` on a QWERTY keyboard (lower case), empty for a
/// character off the letter block.
pub fn keyboard_neighbours(c: char) -> &'static str {
    match c.to_ascii_lowercase() {
        'q' => "wa",
        'w' => "qeas",
        'e' => "wrsd",
        'r' => "etdf",
        't' => "ryfg",
        'y' => "tugh",
        'u' => "yihj",
        'i' => "uojk",
        'o' => "ipkl",
        'p' => "ol",
        'a' => "qwsz",
        's' => "awedxz",
        'd' => "serfcx",
        'f' => "drtgvc",
        'g' => "ftyhbv",
        'h' => "gyujnb",
        'j' => "huikmn",
        'k' => "jiolm",
        'l' => "kop",
        'z' => "asx",
        'x' => "zsdc",
        'c' => "xdfv",
        'v' => "cfgb",
        'b' => "vghn",
        'n' => "bhjm",
        'm' => "njk",
        _ => "",
    }
}

/// One piece of the text: a word (letters, digits and inner apostrophes)
/// or the characters between words.
#[derive(Debug, Clone, PartialEq)]
enum Piece {
    Word(String),
    Gap(String),
}

fn pieces(text: &str) -> Vec<Piece> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut in_word = false;
    let chars: Vec<char> = text.chars().collect();
    for (i, &c) in chars.iter().enumerate() {
        let wordish = c.is_alphanumeric()
            || (matches!(c, '\'' | '’')
                && in_word
                && chars.get(i + 1).is_some_and(|n| n.is_alphanumeric()));
        if wordish != in_word && !cur.is_empty() {
            let s = std::mem::take(&mut cur);
            out.push(if in_word {
                Piece::Word(s)
            } else {
                Piece::Gap(s)
            });
        }
        in_word = wordish;
        cur.push(c);
    }
    if !cur.is_empty() {
        out.push(if in_word {
            Piece::Word(cur)
        } else {
            Piece::Gap(cur)
        });
    }
    out
}

/// A whole number of up to three digits, spelt out ("60" → "sixty",
/// "120" → "one hundred twenty").
pub fn number_words(n: u32) -> Option<String> {
    use point_llm_client::rules::{NUMBER_WORDS as ONES, TENS_WORDS};
    let tens = |k: u32| TENS_WORDS[(k / 10 - 2) as usize];
    let below_100 = |k: u32| -> String {
        match k {
            0..=19 => ONES[k as usize].to_string(),
            _ if k.is_multiple_of(10) => tens(k).to_string(),
            _ => format!("{}-{}", tens(k), ONES[(k % 10) as usize]),
        }
    };
    match n {
        0..=99 => Some(below_100(n)),
        100..=999 => {
            let h = format!("{} hundred", ONES[(n / 100) as usize]);
            Some(if n.is_multiple_of(100) {
                h
            } else {
                format!("{h} {}", below_100(n % 100))
            })
        }
        _ => None,
    }
}

/// The confusion partner of `word` (case-insensitive), in the word's case
/// shape (all caps or capitalised are kept).
fn confusion(word: &str) -> Option<String> {
    let lower = word.to_lowercase();
    let other = CONFUSIONS.iter().find_map(|&(a, b)| {
        if lower == a {
            Some(b)
        } else if lower == b && !b.contains(' ') {
            Some(a)
        } else {
            None
        }
    })?;
    Some(match_case(word, other))
}

fn match_case(model: &str, word: &str) -> String {
    let letters: Vec<char> = model.chars().filter(|c| c.is_alphabetic()).collect();
    if letters.len() > 1 && letters.iter().all(|c| c.is_uppercase()) {
        word.to_uppercase()
    } else if letters.first().is_some_and(|c| c.is_uppercase()) {
        let mut cs = word.chars();
        cs.next()
            .map(|f| f.to_uppercase().chain(cs).collect())
            .unwrap_or_default()
    } else {
        word.to_string()
    }
}

/// One typo in `word`: a swap, a drop, a neighbour key or a doubled
/// letter, at a position drawn from `rng`. Words of fewer than three
/// letters are left alone.
fn typo(word: &str, rng: &mut ChaCha8Rng) -> String {
    let mut cs: Vec<char> = word.chars().collect();
    if cs.iter().filter(|c| c.is_alphabetic()).count() < 3 {
        return word.to_string();
    }
    let kind = rng.random_range(0..4u8);
    let n = cs.len();
    match kind {
        0 => {
            let i = rng.random_range(0..n - 1);
            cs.swap(i, i + 1);
        }
        1 => {
            let i = rng.random_range(0..n);
            cs.remove(i);
        }
        2 => {
            let i = rng.random_range(0..n);
            let near: Vec<char> = keyboard_neighbours(cs[i]).chars().collect();
            if !near.is_empty() {
                let k = near[rng.random_range(0..near.len())];
                cs[i] = if cs[i].is_uppercase() {
                    k.to_ascii_uppercase()
                } else {
                    k
                };
            }
        }
        _ => {
            let i = rng.random_range(0..n);
            cs.insert(i, cs[i]);
        }
    }
    cs.into_iter().collect()
}

/// One pass over `parts` (see the module docs); returns the new text.
fn pass(parts: &[Piece], severity: f64, rng: &mut ChaCha8Rng) -> String {
    let mut out = String::new();
    let filler_p = severity / 3.0;
    for (k, p) in parts.iter().enumerate() {
        match p {
            Piece::Gap(g) => {
                for c in g.chars() {
                    if c.is_ascii_punctuation() && rng.random_bool(severity) {
                        // A dropped mark leaves the space it sat beside.
                        if !out.ends_with(' ') && !g.contains(' ') {
                            out.push(' ');
                        }
                        continue;
                    }
                    out.push(c);
                }
            }
            Piece::Word(w) => {
                if k > 0 && rng.random_bool(filler_p) {
                    let f = FILLERS[rng.random_range(0..FILLERS.len())];
                    if !out.is_empty() && !out.ends_with(' ') {
                        out.push(' ');
                    }
                    out.push_str(f);
                    out.push(' ');
                }
                let mut word = w.clone();
                if let Ok(n) = word.parse::<u32>()
                    && rng.random_bool(severity)
                    && let Some(spelt) = number_words(n)
                {
                    word = spelt;
                }
                let heard = confusion(&word);
                word = match heard {
                    Some(h) if rng.random_bool(severity) => h,
                    Some(_) => word,
                    None if rng.random_bool(severity) => typo(&word, rng),
                    None => word,
                };
                out.push_str(&word);
            }
        }
    }
    if rng.random_bool(severity) {
        out = out.to_lowercase();
    } else if rng.random_bool(severity / 4.0) {
        out = out.to_uppercase();
    }
    // Dropped marks may leave doubled or trailing spaces.
    let collapsed: Vec<&str> = out.split_whitespace().collect();
    collapsed.join(" ")
}

/// `text` perturbed at `severity` (the per-word edit probability, clamped
/// to [0, 1]) from `seed`. See the module docs.
pub fn perturb(text: &str, seed: u64, severity: f64) -> String {
    let severity = if severity.is_finite() {
        severity.clamp(0.0, 1.0)
    } else {
        0.0
    };
    if severity == 0.0 {
        return text.to_string();
    }
    let parts = pieces(text);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let normal: String = text.split_whitespace().collect::<Vec<_>>().join(" ");
    // Bounded: each pass changes the text with probability well above
    // 1 − (1 − severity)^words.
    for _ in 0..64 {
        let out = pass(&parts, severity, &mut rng);
        if out != normal && out != text {
            return out;
        }
    }
    // A text with nothing to perturb (no word of three letters, no
    // punctuation, no confusable word) stays as it is.
    text.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    const LINE: &str = "Please change to the right lane, the truck on our left is too close.";

    #[test]
    fn the_same_seed_gives_the_same_text_and_another_seed_another() {
        let a = perturb(LINE, 7, SEVERITY_HIGH);
        assert_eq!(a, perturb(LINE, 7, SEVERITY_HIGH));
        let others: Vec<String> = (8..16).map(|s| perturb(LINE, s, SEVERITY_HIGH)).collect();
        assert!(others.iter().any(|o| *o != a), "{a:?} vs {others:?}");
    }

    #[test]
    fn severity_zero_is_the_identity_and_any_other_severity_changes_the_text() {
        assert_eq!(perturb(LINE, 1, 0.0), LINE);
        assert_eq!(perturb(LINE, 1, f64::NAN), LINE);
        for seed in 0..50 {
            assert_ne!(perturb(LINE, seed, SEVERITY_LOW), LINE, "seed {seed}");
            assert_ne!(perturb("Stop.", seed, SEVERITY_LOW), "Stop.", "seed {seed}");
        }
    }

    /// Word-level edit distance between two texts' word lists.
    fn changed_words(a: &str, b: &str) -> usize {
        let x: Vec<String> = a.split_whitespace().map(str::to_lowercase).collect();
        let y: Vec<String> = b.split_whitespace().map(str::to_lowercase).collect();
        let mut d: Vec<Vec<usize>> = vec![vec![0; y.len() + 1]; x.len() + 1];
        for (i, row) in d.iter_mut().enumerate() {
            row[0] = i;
        }
        for (j, cell) in d[0].iter_mut().enumerate() {
            *cell = j;
        }
        for i in 1..=x.len() {
            for j in 1..=y.len() {
                let sub = d[i - 1][j - 1] + usize::from(x[i - 1] != y[j - 1]);
                d[i][j] = sub.min(d[i - 1][j] + 1).min(d[i][j - 1] + 1);
            }
        }
        d[x.len()][y.len()]
    }

    #[test]
    fn the_higher_severity_edits_about_as_many_more_words_as_it_says() {
        // 14 words; over 400 seeds the mean share of words touched
        // (punctuation and case aside) follows the severity: about 10 %
        // and 25 %, plus the fillers (a third of that again).
        let words = LINE.split_whitespace().count() as f64;
        let share = |sev: f64| {
            let total: usize = (0..400)
                .map(|s| {
                    let strip = |t: &str| {
                        t.chars()
                            .filter(|c| c.is_alphanumeric() || c.is_whitespace() || *c == '-')
                            .collect::<String>()
                    };
                    changed_words(&strip(LINE), &strip(&perturb(LINE, s, sev)))
                })
                .sum();
            total as f64 / 400.0 / words
        };
        let (lo, hi) = (share(SEVERITY_LOW), share(SEVERITY_HIGH));
        assert!((0.07..0.2).contains(&lo), "low {lo}");
        assert!((0.2..0.45).contains(&hi), "high {hi}");
        assert!(hi > 2.0 * lo, "{lo} {hi}");
    }

    #[test]
    fn confusions_keep_the_case_and_go_both_ways() {
        assert_eq!(confusion("Right").as_deref(), Some("Write"));
        assert_eq!(confusion("LEFT").as_deref(), Some("LIFT"));
        assert_eq!(confusion("sixteen").as_deref(), Some("sixty"));
        assert_eq!(confusion("sixty").as_deref(), Some("sixteen"));
        // "a head" is heard for "ahead", never the way back.
        assert_eq!(confusion("ahead").as_deref(), Some("a head"));
        assert_eq!(confusion("truckload"), None);
    }

    #[test]
    fn numbers_are_spelt_as_dictation_writes_them() {
        assert_eq!(number_words(60).as_deref(), Some("sixty"));
        assert_eq!(number_words(45).as_deref(), Some("forty-five"));
        assert_eq!(number_words(13).as_deref(), Some("thirteen"));
        assert_eq!(number_words(100).as_deref(), Some("one hundred"));
        assert_eq!(number_words(120).as_deref(), Some("one hundred twenty"));
        assert_eq!(number_words(1000), None);
        // At severity 1 every number is spelt and then misheard where it can be.
        let t = perturb("Slow down to 60 now", 3, 1.0).to_lowercase();
        assert!(t.contains("sixteen"), "{t}");
    }

    #[test]
    fn typos_are_one_edit_of_one_of_four_kinds() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut kinds = [0usize; 4];
        for _ in 0..400 {
            let t = typo("overtake", &mut rng);
            let n = t.chars().count();
            let same_letters = {
                let (mut a, mut b): (Vec<char>, Vec<char>) =
                    (t.chars().collect(), "overtake".chars().collect());
                a.sort_unstable();
                b.sort_unstable();
                a == b
            };
            let k = match n {
                7 => 1,
                9 => 3,
                8 if same_letters => 0,
                8 => 2,
                _ => panic!("{t}"),
            };
            kinds[k] += 1;
        }
        // Each kind near 100 of 400 (a swap of two equal letters or a
        // neighbour-key miss on the same letter cannot happen here).
        assert!(kinds.iter().all(|&k| (60..140).contains(&k)), "{kinds:?}");
        // Two-letter words are left alone.
        assert_eq!(typo("to", &mut rng), "to");
    }

    #[test]
    fn neighbours_are_symmetric() {
        for a in 'a'..='z' {
            for b in keyboard_neighbours(a).chars() {
                assert!(keyboard_neighbours(b).contains(a), "{a} {b}");
            }
        }
    }
}
