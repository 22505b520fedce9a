//! The noise repair of the `rules` baseline: the step of [`super::normalized`] that undoes
//! the damage typing and dictation do to an instruction before the patterns read it. It
//! works on lower-cased text, word by word (a word is letters, digits and inner apostrophes;
//! hyphens and punctuation separate words and are kept), in this order:
//!
//! 1. **Spelling** ([`Vocabulary::correct`]): a word that the vocabulary does not know (nor
//!    a regular inflection of a vocabulary word, [`inflection_of`]) is replaced by the
//!    vocabulary word at Damerau–Levenshtein distance 1 (distance 2 for words of 7 letters
//!    or more) when there is one best such word, and left alone when there are several.
//!    Best is the smallest distance, then the cheapest typing slip ([`typing_cost`]: a swap,
//!    a dropped or doubled letter or a neighbouring key before any other edit), then the
//!    more common word: the rules' own words first, then the general words by SCOWL size.
//!    A misspelt inflection is corrected through its stem ("sotps" → "stops"), a word before
//!    a clitic on its own ("trukc's" → "truck's"). Words of up to 3 letters are only
//!    expanded from the chat abbreviations ([`ABBREVIATIONS`]), or completed to the rule
//!    word they are with one letter dropped when no other common word fits as well ("pul" →
//!    "pull"). A word with a digit is never changed.
//! 2. **Fillers** ("uh", "um", "you know", and "like" between two words where no verb or
//!    "I'd", "don't", "looks" governs it) are dropped.
//! 3. **Dictation slips** that their neighbours make unambiguous (`slip`): "write lane",
//!    "the write" → right; "lift lane", "merge lift", "to the lift" → left; "over hear",
//!    "stop hear" → here; "stay their." → there; "two the", "two be", "two 60" → to;
//!    "so down" → slow down; "speech up" → speed up; "pool over" → pull over; "a dead
//!    stuff" → stop; "the track" → truck; "a head of" → ahead of; "the left line" → lane.
//! 4. **Number words** become digits ("sixty" → 60, "forty-five" → 45, "one hundred
//!    twenty" → 120); a lone "zero" to "nine" stays a word ("the left one", "two lanes").
//!
//! The vocabulary ([`Vocabulary`]) is one set: every word that the patterns of the rule
//! table, its concept vocabulary and the places spell out (read from the parsed patterns,
//! so no keyword is listed twice), and [`GENERAL_WORDS`], common English words.

use std::collections::{BTreeSet, HashSet};

use regex_syntax::hir::{Class, Hir, HirKind};

/// Chat abbreviations of up to 3 letters and what they stand for.
pub const ABBREVIATIONS: &[(&str, &str)] = &[
    ("plz", "please"),
    ("pls", "please"),
    ("teh", "the"),
    ("thx", "thanks"),
    ("u", "you"),
];

/// Fillers of spoken language that carry no instruction.
const FILLERS: &[&str] = &["uh", "uhh", "uhm", "um", "umm", "erm"];

/// Words after which "like" is a verb or a comparison, not a filler ("I'd like", "don't
/// like", "looks like").
const LIKERS: &[&str] = &[
    "be",
    "did",
    "didn't",
    "do",
    "does",
    "doesn't",
    "don't",
    "dont",
    "feel",
    "feels",
    "felt",
    "he",
    "he'd",
    "i",
    "i'd",
    "is",
    "it's",
    "just",
    "look",
    "looked",
    "looks",
    "more",
    "much",
    "not",
    "really",
    "seem",
    "seems",
    "she",
    "she'd",
    "something",
    "sound",
    "sounds",
    "that's",
    "they",
    "they'd",
    "we",
    "we'd",
    "would",
    "you",
    "you'd",
];

/// Common English words (SCOWL sizes 10 to 50) and a few driving and chat words, one a line
/// in sections `## SIZE`, after the `#` lines of the file's header and SCOWL's notice: the
/// general half of the vocabulary of the spelling step.
pub const GENERAL_WORDS: &str = include_str!("english_words.txt");

/// The words of [`GENERAL_WORDS`] with their commonness rank: the SCOWL size of their
/// section (`## 10`: the most common words, `## 20`, `## 35`).
fn general_words() -> impl Iterator<Item = (&'static str, u8)> {
    let mut rank = 35u8;
    GENERAL_WORDS.lines().filter_map(move |line| {
        let line = line.trim();
        if let Some(size) = line.strip_prefix("## ") {
            rank = size.trim().parse().unwrap_or(35);
            return None;
        }
        (!line.is_empty() && !line.starts_with('#')).then_some((line, rank))
    })
}

/// A marker for "any word characters" (`\w+`, `\d`, `.`) while reading words out of a
/// pattern.
const WILD: char = '\u{1}';

/// The words a pattern can match, as the four sets of a word-level summary: `whole` are the
/// matches without a word break, and for matches with a break, `left` / `right` are the
/// partial words before the first / after the last break and `inner` the complete words in
/// between.
#[derive(Default, Clone)]
struct Summary {
    whole: BTreeSet<String>,
    left: BTreeSet<String>,
    right: BTreeSet<String>,
    inner: BTreeSet<String>,
}

/// The largest set a summary may hold: the patterns are small, a blow-up is a bug.
const SUMMARY_LIMIT: usize = 20_000;

fn cross(a: &BTreeSet<String>, b: &BTreeSet<String>) -> BTreeSet<String> {
    let out: BTreeSet<String> = a
        .iter()
        .flat_map(|x| b.iter().map(move |y| format!("{x}{y}")))
        .collect();
    assert!(out.len() <= SUMMARY_LIMIT, "pattern word sets blow up");
    out
}

fn is_word_char(c: char) -> bool {
    c.is_alphanumeric() || c == '\'' || c == WILD
}

impl Summary {
    fn text(s: &str) -> Summary {
        let pieces: Vec<&str> = s.split(|c: char| !is_word_char(c)).collect();
        let mut out = Summary::default();
        if let [one] = pieces.as_slice() {
            out.whole.insert((*one).to_string());
        } else {
            out.left.insert(pieces[0].to_string());
            out.right.insert(pieces[pieces.len() - 1].to_string());
            for p in &pieces[1..pieces.len() - 1] {
                out.inner.insert((*p).to_string());
            }
        }
        out
    }

    fn empty() -> Summary {
        Summary::text("")
    }

    fn boundary() -> Summary {
        Summary::text(" ")
    }

    fn concat(&self, b: &Summary) -> Summary {
        let mut inner = &self.inner | &b.inner;
        inner.extend(cross(&self.right, &b.left));
        Summary {
            whole: cross(&self.whole, &b.whole),
            left: &self.left | &cross(&self.whole, &b.left),
            right: &b.right | &cross(&self.right, &b.whole),
            inner,
        }
    }

    fn union(&self, b: &Summary) -> Summary {
        Summary {
            whole: &self.whole | &b.whole,
            left: &self.left | &b.left,
            right: &self.right | &b.right,
            inner: &self.inner | &b.inner,
        }
    }

    fn of(hir: &Hir) -> Summary {
        match hir.kind() {
            HirKind::Empty => Summary::empty(),
            HirKind::Literal(lit) => Summary::text(&String::from_utf8_lossy(&lit.0)),
            HirKind::Class(class) => Summary::class(class),
            HirKind::Look(_) => Summary::boundary(),
            HirKind::Capture(cap) => Summary::of(&cap.sub),
            HirKind::Concat(subs) => subs
                .iter()
                .fold(Summary::empty(), |acc, sub| acc.concat(&Summary::of(sub))),
            HirKind::Alternation(subs) => subs
                .iter()
                .map(Summary::of)
                .reduce(|a, b| a.union(&b))
                .unwrap_or_default(),
            HirKind::Repetition(rep) => {
                let sub = Summary::of(&rep.sub);
                let wild = sub.whole.iter().any(|w| w.contains(WILD));
                let mut out = if wild && sub.left.is_empty() {
                    Summary::text(&WILD.to_string())
                } else if rep.max == Some(1) {
                    sub
                } else {
                    // Two copies side by side show every word a repetition can form.
                    sub.union(&sub.concat(&sub))
                };
                if rep.min == 0 {
                    out.whole.insert(String::new());
                }
                out
            }
        }
    }

    /// A few letters (`[eé]`) stand for themselves, punctuation (`[ -]`) is a break, any
    /// larger class (`\w`, `\d`, `.`) is [`WILD`].
    fn class(class: &Class) -> Summary {
        let chars: Vec<char> = match class {
            Class::Unicode(c) => c
                .ranges()
                .iter()
                .flat_map(|r| r.start()..=r.end())
                .take(65)
                .collect(),
            Class::Bytes(c) => c
                .ranges()
                .iter()
                .flat_map(|r| r.start()..=r.end())
                .take(65)
                .map(char::from)
                .collect(),
        };
        if chars.len() <= 64 && !chars.iter().any(|c| is_word_char(*c)) {
            Summary::boundary()
        } else if chars.len() <= 8 && chars.iter().all(|c| c.is_alphabetic()) {
            Summary {
                whole: chars.iter().map(char::to_string).collect(),
                ..Summary::default()
            }
        } else {
            Summary::text(&WILD.to_string())
        }
    }

    /// Every word, and the stems of words that end in "any word characters".
    fn words(self) -> (BTreeSet<String>, BTreeSet<String>) {
        let mut words = BTreeSet::new();
        let mut stems = BTreeSet::new();
        for w in self
            .whole
            .into_iter()
            .chain(self.left)
            .chain(self.right)
            .chain(self.inner)
        {
            if !w.starts_with(char::is_alphabetic) {
                continue;
            }
            match w.find(WILD) {
                None => {
                    words.insert(w);
                }
                Some(i) if w[i..].chars().all(|c| c == WILD) && i >= 3 => {
                    stems.insert(w[..i].to_string());
                }
                Some(_) => {}
            }
        }
        (words, stems)
    }
}

/// The words `pattern` (a regular expression) spells out, and the stems of its `stem\w*`
/// words.
pub fn pattern_words(pattern: &str) -> (BTreeSet<String>, BTreeSet<String>) {
    let hir =
        regex_syntax::parse(pattern).unwrap_or_else(|e| panic!("pattern table is valid: {e}"));
    Summary::of(&hir).words()
}

/// The vocabulary of the spelling step (see the module docs).
pub struct Vocabulary {
    words: HashSet<String>,
    /// The words of the rule patterns, to which a short word may be completed.
    rule_words: HashSet<String>,
    stems: Vec<String>,
    /// The words by length in characters, each with its commonness rank (0 for the rule
    /// words, else the SCOWL size of [`GENERAL_WORDS`]), for the candidate search.
    by_len: Vec<Vec<(Vec<char>, u8)>>,
    /// The letter counts of the words of `by_len`, in the same order, for a quick bound.
    letters: Vec<Vec<Letters>>,
}

/// How often each letter a–z occurs in a word, and how many other characters it has.
type Letters = [u8; 27];

fn letters(cs: &[char]) -> Letters {
    let mut out = [0u8; 27];
    for c in cs {
        let k = if c.is_ascii_lowercase() {
            (*c as u8 - b'a') as usize
        } else {
            26
        };
        out[k] = out[k].saturating_add(1);
    }
    out
}

/// A lower bound of the edit distance: an edit changes at most two letter counts by one.
fn letters_bound(a: &Letters, b: &Letters) -> usize {
    let diff: usize = a.iter().zip(b).map(|(x, y)| x.abs_diff(*y) as usize).sum();
    diff.div_ceil(2)
}

/// The largest commonness rank of the common words: SCOWL size 20.
const COMMON_RANK: u8 = 20;

/// The letter count from which a misspelt word may be 2 edits away from its correction.
const LONG_WORD: usize = 7;

impl Vocabulary {
    /// The vocabulary of `patterns` (regular expressions) and [`GENERAL_WORDS`].
    pub fn new<'a>(patterns: impl IntoIterator<Item = &'a str>) -> Vocabulary {
        let mut rule_words = HashSet::new();
        let mut stems = BTreeSet::new();
        for p in patterns {
            let (w, s) = pattern_words(p);
            rule_words.extend(w);
            stems.extend(s);
        }
        let general: std::collections::BTreeMap<&str, u8> = general_words().collect();
        let mut ranks: std::collections::BTreeMap<String, u8> =
            rule_words.iter().map(|w| (w.clone(), 0)).collect();
        for (w, &rank) in &general {
            ranks.entry((*w).to_string()).or_insert(rank);
        }
        // A pattern also matches strings that are no words: a repeated optional part
        // ("lanes" + "s" of `lanes?s?`, "whoawhoa" of `(?:whoa ?)+`). Outside the general
        // words such a string is known but never a correction, nor is a word with a clitic
        // (the word before the clitic is corrected instead).
        let artifact = |w: &str| {
            let n = w.len();
            let repeated =
                n.is_multiple_of(2) && w.is_char_boundary(n / 2) && w[..n / 2] == w[n / 2..];
            let doubled_suffix = w.ends_with("ss") && rule_words.contains(&w[..n - 1]);
            !general.contains_key(w) && (repeated || doubled_suffix)
        };
        let mut by_len: Vec<Vec<(Vec<char>, u8)>> = Vec::new();
        for (w, &rank) in ranks
            .iter()
            .filter(|(w, _)| !w.contains('\'') && !artifact(w))
        {
            let cs: Vec<char> = w.chars().collect();
            if by_len.len() <= cs.len() {
                by_len.resize(cs.len() + 1, Vec::new());
            }
            by_len[cs.len()].push((cs, rank));
        }
        let letters = by_len
            .iter()
            .map(|ws| ws.iter().map(|(w, _)| letters(w)).collect())
            .collect();
        Vocabulary {
            words: ranks.into_keys().collect(),
            rule_words,
            stems: stems.into_iter().collect(),
            by_len,
            letters,
        }
    }

    /// Whether `word` is in the vocabulary.
    pub fn contains(&self, word: &str) -> bool {
        self.words.contains(word)
    }

    /// Whether `word` is a vocabulary word, a regular inflection of one ([`inflection_of`]:
    /// "trucks", "stopped", "merging", "easier") or a word of a `stem\w*` pattern
    /// ("tailgating").
    pub fn knows(&self, word: &str) -> bool {
        self.words.contains(word)
            || self.stems.iter().any(|s| word.starts_with(s.as_str()))
            || inflection_of(word, |w| self.words.contains(w))
    }

    /// The correction of one word (see the module docs); the word itself when it is known,
    /// a number, or has no unique nearest vocabulary word.
    pub fn correct(&self, word: &str) -> String {
        if let Some((_, full)) = ABBREVIATIONS.iter().find(|(short, _)| *short == word) {
            return (*full).to_string();
        }
        if word.is_empty() || word.chars().any(|c| c.is_ascii_digit()) || self.knows(word) {
            return word.to_string();
        }
        // "truck's", "doon't": correct the word before the clitic.
        if let Some((stem, clitic)) = word.split_once('\'') {
            if ["s", "re", "ll", "d", "ve", "m", "t"].contains(&clitic) && !stem.is_empty() {
                let fixed = format!("{}'{clitic}", self.correct(stem));
                if clitic != "t" || self.knows(&fixed) {
                    return fixed;
                }
            }
            return word.to_string();
        }
        let cs: Vec<char> = word.chars().collect();
        if !cs.iter().all(|c| c.is_alphabetic()) {
            return word.to_string();
        }
        if cs.len() <= 3 {
            return self.complete_short(&cs).unwrap_or_else(|| word.to_string());
        }
        let max = if cs.len() >= LONG_WORD { 2 } else { 1 };
        match self.nearest(&cs, max) {
            Nearest::One(fixed) => fixed,
            Nearest::Ambiguous => word.to_string(),
            // "sotps": an inflection of a misspelt word ("stop" + "s").
            Nearest::None => ["s", "ed", "ing"]
                .iter()
                .filter_map(|suffix| {
                    let stem = word.strip_suffix(suffix)?;
                    let stem_cs: Vec<char> = stem.chars().collect();
                    if stem_cs.len() < 4 {
                        return None;
                    }
                    let max = if stem_cs.len() >= LONG_WORD { 2 } else { 1 };
                    let Nearest::One(base) = self.nearest(&stem_cs, max) else {
                        return None;
                    };
                    let plain = base.strip_suffix('e').filter(|_| *suffix != "s");
                    let fixed = format!("{}{suffix}", plain.unwrap_or(&base));
                    self.knows(&fixed).then_some(fixed)
                })
                .next()
                .unwrap_or_else(|| word.to_string()),
        }
    }

    /// The vocabulary words within `max` edits of `cs` that are best by (distance, typing
    /// cost, commonness rank).
    fn nearest(&self, cs: &[char], max: usize) -> Nearest {
        let mut best: Best<'_, (usize, u32, u8)> = None;
        let lo = cs.len().saturating_sub(max);
        let own = letters(cs);
        for len in lo..=cs.len() + max {
            let (Some(words), Some(counts)) = (self.by_len.get(len), self.letters.get(len)) else {
                continue;
            };
            for ((cand, rank), count) in words.iter().zip(counts) {
                if letters_bound(&own, count) > max {
                    continue;
                }
                let Some(d) = osa_within(cand, cs, max) else {
                    continue;
                };
                let key = (d, typing_cost(cand, cs), *rank);
                match &mut best {
                    Some((k, list)) if key == *k => list.push(cand),
                    Some((k, _)) if key > *k => {}
                    _ => best = Some((key, vec![cand])),
                }
            }
        }
        match best {
            None => Nearest::None,
            Some((_, list)) if list.len() == 1 => Nearest::One(list[0].iter().collect()),
            Some(_) => Nearest::Ambiguous,
        }
    }

    /// A 3-letter word completed to the rule word it is with one letter dropped ("pul" →
    /// "pull"), when that is the one best 4-letter vocabulary word it can be.
    fn complete_short(&self, cs: &[char]) -> Option<String> {
        if cs.len() != 3 {
            return None;
        }
        let mut best: Best<'_, (u32, bool)> = None;
        for (cand, rank) in self.by_len.get(4).into_iter().flatten() {
            if osa_within(cand, cs, 1) != Some(1) {
                continue;
            }
            // Rule words and common words (SCOWL size up to 20) compete as equals here.
            let key = (typing_cost(cand, cs), *rank > COMMON_RANK);
            match &mut best {
                Some((k, list)) if key == *k => list.push(cand),
                Some((k, _)) if key > *k => {}
                _ => best = Some((key, vec![cand])),
            }
        }
        match best {
            Some((_, list)) if list.len() == 1 => {
                let one: String = list[0].iter().collect();
                self.rule_words.contains(&one).then_some(one)
            }
            _ => None,
        }
    }
}

/// The best key of a candidate search so far and the words that have it.
type Best<'a, K> = Option<(K, Vec<&'a [char]>)>;

/// The outcome of a candidate search.
enum Nearest {
    None,
    One(String),
    Ambiguous,
}

/// Whether `word` is a regular inflection of a word that `known` accepts: a plural or third
/// person in -s ("lanes") or -es after s, x, z, ch, sh ("buses"); -ed, -ing, -er, -ers, -est
/// or -ly on a word ending in a consonant ("walked", "slowly"), on a word ending in e that
/// drops it ("moving", "later") or on a consonant–vowel–consonant word that doubles its last
/// letter ("stopped"); -ies, -ied, -ier, -iest, -ily for a final y ("easier"). The list
/// of general words leaves out the words this derives.
pub fn inflection_of(word: &str, known: impl Fn(&str) -> bool) -> bool {
    let vowel = |c: char| "aeiou".contains(c);
    let sibilant = |s: &str| ["s", "x", "z", "ch", "sh"].iter().any(|e| s.ends_with(e));
    if let Some(stem) = word.strip_suffix("es")
        && sibilant(stem)
        && known(stem)
    {
        return true;
    }
    if let Some(stem) = word.strip_suffix('s')
        && stem.chars().count() >= 3
        && !sibilant(stem)
        && !stem.ends_with('s')
        && known(stem)
    {
        return true;
    }
    for suffix in ["ies", "ied", "ier", "iest", "ily"] {
        if let Some(stem) = word.strip_suffix(suffix)
            && stem.chars().count() >= 2
            && known(&format!("{stem}y"))
        {
            return true;
        }
    }
    ["ed", "ing", "er", "ers", "est", "ly"]
        .iter()
        .any(|suffix| {
            let Some(stem) = word.strip_suffix(suffix) else {
                return false;
            };
            let cs: Vec<char> = stem.chars().collect();
            let Some(&last) = cs.last() else {
                return false;
            };
            let plain = cs.len() >= 3 && !vowel(last) && known(stem);
            let dropped_e = cs.len() >= 2 && !vowel(last) && known(&format!("{stem}e"));
            let doubled = cs.len() >= 4 && cs[cs.len() - 2] == last && !"wxy".contains(last) && {
                let base = &cs[..cs.len() - 1];
                let n = base.len();
                vowel(base[n - 2]) && !vowel(base[n - 3]) && !vowel(last) && {
                    let base: String = base.iter().collect();
                    known(&base)
                }
            };
            plain || dropped_e || doubled
        })
}

/// The Damerau–Levenshtein distance (optimal string alignment: insertions, deletions,
/// substitutions and swaps of two adjacent letters).
pub fn osa_distance(a: &[char], b: &[char]) -> usize {
    osa_within(a, b, usize::MAX).unwrap_or(usize::MAX)
}

/// [`osa_distance`] when it is at most `max`, else `None` (found early: a path through the
/// table crosses every row or, by a swap, two rows in a row).
fn osa_within(a: &[char], b: &[char], max: usize) -> Option<usize> {
    let (n, m) = (a.len(), b.len());
    if n.abs_diff(m) > max {
        return None;
    }
    let mut d = vec![vec![0usize; m + 1]; n + 1];
    for (i, row) in d.iter_mut().enumerate() {
        row[0] = i;
    }
    for (j, cell) in d[0].iter_mut().enumerate() {
        *cell = j;
    }
    let mut prev_min = 0;
    for i in 1..=n {
        let mut row_min = usize::MAX;
        for j in 1..=m {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut v = (d[i - 1][j] + 1)
                .min(d[i][j - 1] + 1)
                .min(d[i - 1][j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                v = v.min(d[i - 2][j - 2] + 1);
            }
            d[i][j] = v;
            row_min = row_min.min(v);
        }
        row_min = row_min.min(d[i][0]);
        if row_min > max && prev_min > max {
            return None;
        }
        prev_min = row_min;
    }
    (d[n][m] <= max).then_some(d[n][m])
}

/// Whether `a` and `b` are next to each other on a QWERTY keyboard.
fn keyboard_neighbours(a: char, b: char) -> bool {
    const ROWS: [&str; 3] = ["qwertyuiop", "asdfghjkl", "zxcvbnm"];
    let at = |c: char| {
        ROWS.iter()
            .enumerate()
            .find_map(|(r, row)| row.find(c).map(|col| (r as i32, col as i32)))
    };
    let (Some((ra, ca)), Some((rb, cb))) = (at(a), at(b)) else {
        return false;
    };
    // The rows are staggered: a key touches two keys of the row above and two below.
    match rb - ra {
        0 => (ca - cb).abs() == 1,
        -1 => cb == ca || cb == ca + 1,
        1 => cb == ca || cb == ca - 1,
        _ => false,
    }
}

/// The cost of typing `typed` for `word`, in half edits: one letter of a double dropped
/// costs 1, a swap of two adjacent letters, another dropped letter, a doubled letter or a
/// neighbouring key 2, any other insertion or substitution 3. It orders the candidates at
/// the same Damerau–Levenshtein distance by how likely a typist makes the edits.
pub fn typing_cost(word: &[char], typed: &[char]) -> u32 {
    let (n, m) = (word.len(), typed.len());
    let mut d = vec![vec![0u32; m + 1]; n + 1];
    let insertion = |j: usize| {
        // Inserting typed[j - 1]: a doubled letter when it repeats a neighbour.
        let c = typed[j - 1];
        let doubled = (j >= 2 && typed[j - 2] == c) || typed.get(j) == Some(&c);
        if doubled { 2 } else { 3 }
    };
    for (i, row) in d.iter_mut().enumerate() {
        row[0] = 2 * i as u32;
    }
    for j in 1..=m {
        d[0][j] = d[0][j - 1] + insertion(j);
    }
    for i in 1..=n {
        for j in 1..=m {
            let (a, b) = (word[i - 1], typed[j - 1]);
            let sub = if a == b {
                0
            } else if keyboard_neighbours(a, b) {
                2
            } else {
                3
            };
            // Dropping one letter of a double ("pul" for "pull") is the likeliest slip.
            let dropped_double =
                (i >= 2 && word[i - 2] == a) || word.get(i).is_some_and(|&n| n == a);
            let deletion = if dropped_double { 1 } else { 2 };
            let mut v = (d[i - 1][j] + deletion)
                .min(d[i][j - 1] + insertion(j))
                .min(d[i - 1][j - 1] + sub);
            if i > 1 && j > 1 && a == typed[j - 2] && word[i - 2] == b {
                v = v.min(d[i - 2][j - 2] + 2);
            }
            d[i][j] = v;
        }
    }
    d[n][m]
}

/// One word and the separator text before it.
#[derive(Debug, Clone)]
struct Token {
    gap: String,
    word: String,
}

/// The words of `text` with their separators, and the separator after the last word.
fn tokens(text: &str) -> (Vec<Token>, String) {
    let chars: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut gap = String::new();
    let mut word = String::new();
    for (i, &c) in chars.iter().enumerate() {
        let inner_apostrophe =
            c == '\'' && !word.is_empty() && chars.get(i + 1).is_some_and(|n| n.is_alphanumeric());
        if c.is_alphanumeric() || inner_apostrophe {
            word.push(c);
        } else {
            if !word.is_empty() {
                out.push(Token {
                    gap: std::mem::take(&mut gap),
                    word: std::mem::take(&mut word),
                });
            }
            gap.push(c);
        }
    }
    if !word.is_empty() {
        out.push(Token { gap, word });
        gap = String::new();
    }
    (out, gap)
}

fn untokens(toks: &[Token], tail: &str) -> String {
    let mut out = String::new();
    for t in toks {
        out.push_str(&t.gap);
        out.push_str(&t.word);
    }
    out.push_str(tail);
    out.trim().to_string()
}

/// Whether the separator `gap` joins two words of one clause (spaces only).
fn joins(gap: &str) -> bool {
    gap.chars().all(char::is_whitespace)
}

/// Removes words `i..i + n`, keeping the punctuation around them.
fn remove(toks: &mut Vec<Token>, tail: &mut String, i: usize, n: usize) {
    let next_gap = toks.get(i + n).map_or(tail.as_str(), |t| t.gap.as_str());
    let gaps: String = toks[i..i + n]
        .iter()
        .map(|t| t.gap.as_str())
        .chain([next_gap])
        .collect();
    let mut punct: Vec<char> = gaps.chars().filter(|c| !c.is_whitespace()).collect();
    punct.dedup();
    let punct: String = punct.into_iter().collect();
    let at_end = i + n == toks.len();
    // Commas around a filler go with it ("pull, um, over").
    let set_off = toks[i].gap.trim() == "," && next_gap.trim() == ",";
    // At the start the words' punctuation goes with them, at the end the text's stays.
    let gap = if i == 0 {
        String::new()
    } else if at_end {
        tail.trim().to_string()
    } else if punct.is_empty() || set_off {
        " ".to_string()
    } else {
        format!("{punct} ")
    };
    toks.drain(i..i + n);
    match toks.get_mut(i) {
        Some(t) => t.gap = gap,
        None => *tail = gap,
    }
}

/// The part of a word before its apostrophe ("lane's" → "lane").
fn base(word: &str) -> &str {
    word.split('\'').next().unwrap_or(word)
}

/// The neighbours of word `i` in its clause: the word before and the two after, `None`
/// across punctuation.
fn neighbours(toks: &[Token], i: usize) -> (Option<&str>, Option<&str>, Option<&str>) {
    let prev = (i > 0 && joins(&toks[i].gap)).then(|| base(&toks[i - 1].word));
    let next = toks
        .get(i + 1)
        .filter(|t| joins(&t.gap))
        .map(|t| base(&t.word));
    let next2 = next.and(
        toks.get(i + 2)
            .filter(|t| joins(&t.gap))
            .map(|t| base(&t.word)),
    );
    (prev, next, next2)
}

/// Word after which a side word is "right" or "left": verbs of moving, "the", "to", "two".
const SIDE_BEFORE: &[&str] = &[
    "bear", "change", "get", "go", "hard", "head", "hop", "keep", "merge", "move", "one", "over",
    "pull", "shift", "slide", "stay", "switch", "the", "to", "turn", "two", "veer",
];
/// Words after which a side word is "right" or "left".
const SIDE_AFTER: &[&str] = &[
    "hand", "lane", "lanes", "line", "lines", "one", "side", "turn",
];
/// Words that begin a noun phrase or an object: "two the" is "to the", "four a" "for a".
const OBJECT_START: &[&str] = &[
    "a", "an", "it", "me", "him", "her", "his", "them", "their", "us", "our", "my", "your", "the",
    "this", "that", "these", "those",
];

/// Verbs after which "two" is "to" ("need two be", "two take").
const TO_VERBS: &[&str] = &[
    "be", "change", "drop", "find", "get", "go", "keep", "let", "make", "merge", "move",
    "overtake", "park", "pass", "pull", "see", "slow", "speed", "stay", "stop", "switch", "take",
    "turn",
];

/// The number words of `word` ("sixty" → 60): units (0–9), teens (10–19) or tens (20–90).
fn number_word(word: &str) -> Option<(u32, NumberKind)> {
    let units = &super::NUMBER_WORDS[..10];
    let teens = &super::NUMBER_WORDS[10..];
    let tens = &super::TENS_WORDS;
    if let Some(i) = units.iter().position(|w| *w == word) {
        return Some((i as u32, NumberKind::Unit));
    }
    if let Some(i) = teens.iter().position(|w| *w == word) {
        return Some((10 + i as u32, NumberKind::Teen));
    }
    tens.iter()
        .position(|w| *w == word)
        .map(|i| (20 + 10 * i as u32, NumberKind::Tens))
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum NumberKind {
    Unit,
    Teen,
    Tens,
}

/// The slip correction of word `i` in its clause, if its neighbours make it unambiguous.
fn slip(toks: &[Token], i: usize) -> Option<&'static str> {
    let word = toks[i].word.as_str();
    let (prev, next, next2) = neighbours(toks, i);
    let prev_in = |list: &[&str]| prev.is_some_and(|p| list.contains(&p));
    let next_in = |list: &[&str]| next.is_some_and(|n| list.contains(&n));
    let clause_end = next.is_none();
    let is_number = |w: Option<&str>| {
        w.is_some_and(|w| {
            w.chars().all(|c| c.is_ascii_digit())
                || number_word(w).is_some_and(|(_, k)| k != NumberKind::Unit)
        })
    };
    match word {
        "write" if prev_in(SIDE_BEFORE) || next_in(SIDE_AFTER) => Some("right"),
        "lift" if next_in(SIDE_AFTER) || (prev_in(SIDE_BEFORE) && prev != Some("the")) => {
            Some("left")
        }
        // "over to the lift", "into the lift".
        "lift"
            if prev == Some("the")
                && i >= 2
                && joins(&toks[i - 1].gap)
                && ["to", "into", "onto"].contains(&base(&toks[i - 2].word))
                && !(i >= 3 && base(&toks[i - 3].word) == "next") =>
        {
            Some("left")
        }
        "hear"
            if prev_in(&[
                "around", "from", "in", "just", "off", "out", "over", "park", "right", "stay",
                "stop", "up", "wait",
            ]) =>
        {
            Some("here")
        }
        // Possessive "their" is always followed by its noun.
        "their" if clause_end || next_in(&["and", "is", "then", "until", "for", "too"]) => {
            Some("there")
        }
        "two"
            if next_in(OBJECT_START)
                || next_in(TO_VERBS)
                || (is_number(next) && next != Some("hundred")) =>
        {
            Some("to")
        }
        // "move to lanes to the left".
        "to" if next == Some("lanes")
            && matches!(next2, Some("left" | "right" | "to" | "over")) =>
        {
            Some("two")
        }
        // "past him" as a command, "let's past him".
        "past"
            if (prev.is_none() && next_in(&["him", "her", "them", "it", "this", "that"]))
                || prev_in(&[
                    "let's", "lets", "please", "can", "could", "to", "must", "should",
                ]) =>
        {
            Some("pass")
        }
        // "slow close" is "so close".
        "slow" if next_in(&["close", "fast", "far", "much", "many"]) => Some("so"),
        "four" if next_in(OBJECT_START) || next_in(&["now", "a", "while"]) => Some("for"),
        "so" if next == Some("down")
            || (next_in(&["it", "us"]) && next2 == Some("down"))
            || (next_in(&["to", "two"]) && is_number(next2))
            || (clause_end && prev_in(&["too", "go", "more", "it", "drive", "take"])) =>
        {
            Some("slow")
        }
        "speech"
            if next_in(&["up", "limit", "camera", "to", "down"])
                || prev_in(&[
                    "the", "this", "our", "your", "same", "more", "some", "my", "at", "drop",
                    "reduce", "increase", "full", "top", "up", "of", "a",
                ]) =>
        {
            Some("speed")
        }
        "merch" if prev.is_none() || next_in(&["left", "right", "into", "in", "onto", "over"]) => {
            Some("merge")
        }
        "pool" if next_in(&["over", "in", "up", "into", "off", "out"]) => Some("pull"),
        "stuff"
            if !prev_in(&[
                "my", "this", "that", "our", "your", "all", "the", "some", "his", "her", "their",
                "of", "any", "much", "other", "more",
            ]) && (prev_in(&[
                "a",
                "full",
                "dead",
                "just",
                "please",
                "to",
                "and",
                "then",
                "can",
                "we",
                "you",
                "must",
                "emergency",
                "bus",
            ]) || prev.is_none()
                || next_in(&["here", "now", "please", "right", "the", "at", "when"])) =>
        {
            Some("stop")
        }
        "track" if prev_in(&["the", "that", "this", "a", "slow", "big", "moving", "fire"]) => {
            Some("truck")
        }
        "buzz" if prev_in(&["the", "that", "this", "a", "school"]) || next_in(&["stop"]) => {
            Some("bus")
        }
        "weigh"
            if prev_in(&[
                "the", "make", "other", "this", "that", "my", "our", "no", "a",
            ]) && !next_in(&["station"]) =>
        {
            Some("way")
        }
        "break"
            if !prev_in(&[
                "a", "coffee", "lunch", "toilet", "bathroom", "quick", "short", "little",
            ]) && !next_in(&["down", "up", "free", "the", "into"]) =>
        {
            Some("brake")
        }
        "line" | "lines"
            if prev_in(&[
                "the",
                "this",
                "that",
                "our",
                "my",
                "your",
                "same",
                "other",
                "left",
                "right",
                "fast",
                "slow",
                "inside",
                "outside",
                "middle",
                "passing",
                "overtaking",
                "no",
                "two",
            ]) && !(i >= 3
                && base(&toks[i - 2].word) == "of"
                && base(&toks[i - 3].word) == "end") =>
        {
            Some(if word == "line" { "lane" } else { "lanes" })
        }
        _ => None,
    }
}

/// Steps 2–3 of the module docs on `toks`.
fn drop_fillers_and_slips(toks: &mut Vec<Token>, tail: &mut String) {
    let mut i = 0;
    while i < toks.len() {
        let word = toks[i].word.as_str();
        let (prev, next, _) = neighbours(toks, i);
        let has_next = i + 1 < toks.len();
        if FILLERS.contains(&word) {
            remove(toks, tail, i, 1);
            continue;
        }
        // "like" is a filler between two words unless a liker governs it, and always
        // between commas.
        let comma_after = toks.get(i + 1).is_some_and(|t| t.gap.contains(','));
        if word == "like"
            && has_next
            && (comma_after
                || (i > 0 && !(joins(&toks[i].gap) && prev.is_some_and(|p| LIKERS.contains(&p)))))
        {
            remove(toks, tail, i, 1);
            continue;
        }
        if word == "you"
            && next == Some("know")
            && !prev.is_some_and(|p| ["do", "did", "don't", "didn't", "if", "would"].contains(&p))
        {
            remove(toks, tail, i, 2);
            continue;
        }
        // "a head of him" is "ahead of him".
        if word == "a"
            && next == Some("head")
            && !toks
                .get(i + 2)
                .is_some_and(|t| t.gap == "-" || t.word == "start")
        {
            toks[i].word = "ahead".to_string();
            toks.remove(i + 1);
            continue;
        }
        i += 1;
    }
    let fixes: Vec<Option<&str>> = (0..toks.len()).map(|i| slip(toks, i)).collect();
    for (t, fix) in toks.iter_mut().zip(fixes) {
        if let Some(fix) = fix {
            t.word = fix.to_string();
        }
    }
}

/// Step 4 of the module docs: runs of number words become digits.
fn number_words_to_digits(toks: &mut Vec<Token>) {
    let mut i = 0;
    while i < toks.len() {
        let Some((value, end)) = read_number(toks, i) else {
            i += 1;
            continue;
        };
        toks[i].word = value;
        toks.drain(i + 1..end);
        i += 1;
    }
}

/// The number written in words from word `i` ("one hundred and twenty", "forty-five",
/// "twenty eight point five") and the index after it; `None` for a lone unit word.
fn read_number(toks: &[Token], i: usize) -> Option<(String, usize)> {
    let word = |k: usize| -> Option<&str> {
        let t = toks.get(k)?;
        (k == i || joins(&t.gap) || t.gap == "-").then_some(t.word.as_str())
    };
    let mut j = i;
    let mut total = 0u32;
    let mut hundreds = false;
    let unit_of = |w: Option<&str>| match w.and_then(number_word) {
        Some((v, NumberKind::Unit)) => Some(v),
        _ => None,
    };
    if word(j) == Some("hundred") {
        total = 100;
        hundreds = true;
        j += 1;
    } else if word(j + 1) == Some("hundred")
        && let Some(u) = unit_of(word(j)).or((word(j) == Some("a")).then_some(1))
        && u > 0
    {
        total = 100 * u;
        hundreds = true;
        j += 2;
    }
    if hundreds && word(j) == Some("and") && word(j + 1).and_then(number_word).is_some() {
        j += 1;
    }
    match word(j).and_then(number_word) {
        Some((t, NumberKind::Tens)) => {
            total += t;
            j += 1;
            if let Some(u) = unit_of(word(j))
                && u > 0
            {
                total += u;
                j += 1;
            }
        }
        Some((v, NumberKind::Teen)) => {
            total += v;
            j += 1;
        }
        Some((u, NumberKind::Unit)) if hundreds => {
            total += u;
            j += 1;
        }
        _ => {}
    }
    if j == i || (!hundreds && total < 10) {
        return None;
    }
    let mut text = total.to_string();
    if word(j) == Some("point")
        && let Some(u) = unit_of(word(j + 1))
    {
        text = format!("{total}.{u}");
        j += 2;
    }
    Some((text, j))
}

/// The whole repair (see the module docs) of lower-cased `text`.
pub fn repair(text: &str, vocabulary: &Vocabulary) -> String {
    let (mut toks, mut tail) = tokens(text);
    for t in &mut toks {
        if !FILLERS.contains(&t.word.as_str()) {
            t.word = vocabulary.correct(&t.word);
        }
    }
    drop_fillers_and_slips(&mut toks, &mut tail);
    number_words_to_digits(&mut toks);
    untokens(&toks, &tail)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chars(s: &str) -> Vec<char> {
        s.chars().collect()
    }

    /// A vocabulary of a few patterns and the general words.
    fn vocabulary() -> Vocabulary {
        Vocabulary::new([
            r"\b(?:lanes?|line)\b",
            r"\b(?:move|change|pull) (?:over|left|right)\b",
            r"\b(?:overtake|pass|slow down|ahead|please)\b",
            r"\btailgat\w*\b",
        ])
    }

    fn set(words: &[&str]) -> BTreeSet<String> {
        words.iter().map(|w| (*w).to_string()).collect()
    }

    #[test]
    fn pattern_words_are_read_from_the_parsed_pattern() {
        let (words, stems) = pattern_words(r"\b(?:lanes?|line)\b");
        assert_eq!(words, set(&["lane", "lanes", "line"]));
        assert!(stems.is_empty());
        let (words, _) = pattern_words(r"kilomet(?:er|re)s (?:an|per) hour");
        assert_eq!(
            words,
            set(&["an", "hour", "kilometers", "kilometres", "per"])
        );
        let (words, _) = pattern_words(r"\bdon'?t\b(?: \w+){0,3} caf[eé]");
        assert_eq!(words, set(&["cafe", "café", "don't", "dont"]));
        let (_, stems) = pattern_words(r"\b(?:tailgat\w*|honk\w*)");
        assert_eq!(stems, set(&["honk", "tailgat"]));
    }

    #[test]
    fn distances_and_typing_costs() {
        assert_eq!(osa_distance(&chars("lane"), &chars("lnae")), 1);
        assert_eq!(osa_distance(&chars("lane"), &chars("lan")), 1);
        assert_eq!(osa_distance(&chars("overtake"), &chars("ovretak")), 2);
        assert_eq!(osa_distance(&chars("left"), &chars("left")), 0);
        // A doubled letter is a cheaper slip than another inserted letter.
        assert!(
            typing_cost(&chars("the"), &chars("thhe"))
                < typing_cost(&chars("thee"), &chars("thhe"))
        );
        // A neighbouring key is a cheaper slip than a far one.
        assert!(
            typing_cost(&chars("fast"), &chars("fsst"))
                < typing_cost(&chars("fist"), &chars("fsst"))
        );
        assert!(keyboard_neighbours('a', 's') && keyboard_neighbours('s', 'a'));
        assert!(keyboard_neighbours('g', 'b') && !keyboard_neighbours('a', 'l'));
    }

    #[test]
    fn inflections_of_known_words_are_known() {
        let v = vocabulary();
        for w in [
            "lanes",
            "stopped",
            "moving",
            "buses",
            "easier",
            "slowly",
            "tailgating",
        ] {
            assert!(v.knows(w), "{w}");
        }
        // Typos that look like inflections are not.
        for w in ["ahaed", "parkking", "lanee"] {
            assert!(!v.knows(w), "{w}");
        }
    }

    #[test]
    fn misspelt_words_are_corrected_to_the_one_best_word() {
        let v = vocabulary();
        assert_eq!(v.correct("lnae"), "lane");
        assert_eq!(v.correct("chnage"), "change");
        assert_eq!(v.correct("overtak"), "overtake");
        assert_eq!(v.correct("ovretak"), "overtake");
        assert_eq!(v.correct("ahaed"), "ahead");
        assert_eq!(v.correct("sotps"), "stops");
        assert_eq!(v.correct("trukc's"), "truck's");
        // Short words: the chat abbreviations, and a rule word with a letter dropped.
        assert_eq!(v.correct("plz"), "please");
        assert_eq!(v.correct("teh"), "the");
        assert_eq!(v.correct("u"), "you");
        assert_eq!(v.correct("pul"), "pull");
        assert_eq!(v.correct("lft"), "lft");
    }

    #[test]
    fn correct_words_numbers_and_ambiguous_typos_stay() {
        let v = vocabulary();
        // Every vocabulary word but the chat abbreviations ("u") stays.
        for (word, _) in general_words() {
            if ABBREVIATIONS.iter().all(|(short, _)| *short != word) {
                assert_eq!(v.correct(word), word);
            }
        }
        for word in ["lane", "lanes", "overtake", "kilometres", "latte", "berth"] {
            assert_eq!(v.correct(word), word);
        }
        for number in ["60", "28", "2", "100km", "3rd"] {
            assert_eq!(v.correct(number), number);
        }
        // "bame" is as near to game, name, came and same: left alone.
        assert_eq!(v.correct("bame"), "bame");
    }

    #[test]
    fn repair_of_whole_texts() {
        let v = vocabulary();
        assert_eq!(
            repair("plz chnage to teh left lane", &v),
            "please change to the left lane"
        );
        assert_eq!(repair("pul over hear pls", &v), "pull over here please");
        assert_eq!(repair("uh, move um left, you know", &v), "move left");
        assert_eq!(
            repair("it's like, you know, slow like down", &v),
            "it's slow down"
        );
        assert_eq!(
            repair("keep write, merge lift", &v),
            "keep right, merge left"
        );
        assert_eq!(repair("stay their.", &v), "stay there.");
        assert_eq!(
            repair("get two the curb four a minute", &v),
            "get to the curb for a minute"
        );
        assert_eq!(
            repair("the car a head is so slow", &v),
            "the car ahead is so slow"
        );
        assert_eq!(
            repair("go to sixty-five then one hundred and ten", &v),
            "go to 65 then 110"
        );
        assert_eq!(repair("twenty-eight point five", &v), "28.5");
        // Correct text passes unchanged.
        let text = "please move over to the right lane when the tailgater is close, thanks";
        assert_eq!(repair(text, &v), text);
    }
}
