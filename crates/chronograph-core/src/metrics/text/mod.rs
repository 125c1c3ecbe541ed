//! Text (docs/metrics.md § Text comparison): `tokens`, `key`, `choice_tokens`, `text_sim`,
//! `soft_f1`, and the memo that lets every string be tokenized once (Snowball stemming is the
//! costly part of scoring).

mod memo;
pub use memo::{Lexicon, TextMemo};
use rust_stemmers::{Algorithm, Stemmer};
use rustc_hash::FxHashMap;
use std::sync::{Arc, LazyLock, Mutex};
use unicode_general_category::{GeneralCategory, get_general_category};
use unicode_normalization::UnicodeNormalization;

static STEMMER: LazyLock<Stemmer> = LazyLock::new(|| Stemmer::create(Algorithm::English));

/// Stop words, compared after the digit steps and before stemming.
const STOP_WORDS: [&str; 9] = ["a", "an", "the", "of", "its", "this", "that", "their", "to"];

fn is_letter_or_number(c: char) -> bool {
    use GeneralCategory::*;
    matches!(
        get_general_category(c),
        UppercaseLetter
            | LowercaseLetter
            | TitlecaseLetter
            | ModifierLetter
            | OtherLetter
            | DecimalNumber
            | LetterNumber
            | OtherNumber
    )
}

/// The words of `s` after NFKC, lower case and non-letters/numbers to spaces, joined by
/// spaces. ASCII text, which NFKC leaves as it is, skips normalization.
fn spaced(s: &str) -> String {
    if s.is_ascii() {
        return s
            .bytes()
            .map(|b| {
                if b.is_ascii_alphanumeric() {
                    char::from(b.to_ascii_lowercase())
                } else {
                    ' '
                }
            })
            .collect();
    }
    spaced_unicode(s)
}

/// `spaced` for any text: NFKC, then Unicode's lower case and categories.
fn spaced_unicode(s: &str) -> String {
    let normalized: String = s.nfkc().collect();
    normalized
        .to_lowercase()
        .chars()
        .map(|c| if is_letter_or_number(c) { c } else { ' ' })
        .collect()
}

/// Words stemmed so far on this thread, so that a word is stemmed once however many strings
/// hold it (Snowball is the costly part of tokenizing). Cleared when full, so that a client
/// sending endless new words costs at most `STEMS_HELD` entries a thread.
const STEMS_HELD: usize = 4_096;

thread_local! {
    static STEMS: std::cell::RefCell<FxHashMap<Box<str>, Box<str>>> =
        std::cell::RefCell::new(FxHashMap::default());
}

fn stem(word: &str) -> String {
    STEMS.with_borrow_mut(|stems| {
        if let Some(s) = stems.get(word) {
            return s.to_string();
        }
        let stemmed = STEMMER.stem(word).into_owned();
        if stems.len() >= STEMS_HELD {
            stems.clear();
        }
        stems.insert(word.into(), stemmed.as_str().into());
        stemmed
    })
}

fn tokenize(s: &str, digit_steps: bool) -> Vec<String> {
    spaced(s)
        .split_whitespace()
        .filter_map(|token| {
            let token = if digit_steps {
                if token.bytes().all(|b| b.is_ascii_digit()) {
                    return None;
                }
                token.trim_end_matches(|c: char| c.is_ascii_digit())
            } else {
                token
            };
            if STOP_WORDS.contains(&token) {
                return None;
            }
            Some(stem(token))
        })
        .collect()
}

/// `tokens(s)`: NFKC, lower case, non-letters/numbers to spaces, split, digit steps, stop words, stems.
pub fn tokens(s: &str) -> Vec<String> {
    tokenize(s, true)
}

/// `key(s)`: `tokens(s)` joined by one space.
pub fn key(s: &str) -> String {
    tokens(s).join(" ")
}

/// `choice_tokens(s)`: `tokens` without the two digit steps (`at 2.5 s` keeps `2` and `5`).
pub fn choice_tokens(s: &str) -> Vec<String> {
    tokenize(s, false)
}

/// `choice_key(s)`: `choice_tokens(s)` joined by one space.
pub fn choice_key(s: &str) -> String {
    choice_tokens(s).join(" ")
}

/// The id of a token the reference vocabulary does not hold: it never matches anything.
const UNKNOWN: u32 = u32::MAX;

/// The id of the empty key, in every vocabulary of keys.
const EMPTY_KEY: u32 = 0;

/// Ids of strings (tokens, or keys): every one of a benchmark's reference strings gets one at load.
#[derive(Debug, Default)]
pub struct Vocabulary {
    ids: FxHashMap<Box<str>, u32>,
}

impl Vocabulary {
    /// A vocabulary of keys, where the empty key is `EMPTY_KEY`.
    fn of_keys() -> Vocabulary {
        let mut keys = Vocabulary::default();
        let empty = keys.intern("");
        debug_assert_eq!(empty, EMPTY_KEY);
        keys
    }

    fn intern(&mut self, s: &str) -> u32 {
        if let Some(&id) = self.ids.get(s) {
            return id;
        }
        let id = u32::try_from(self.ids.len()).expect("fewer than 2^32 distinct strings");
        assert!(id != UNKNOWN, "fewer than 2^32 - 1 distinct strings");
        self.ids.insert(s.into(), id);
        id
    }

    fn lookup(&self, s: &str) -> Option<u32> {
        self.ids.get(s).copied()
    }

    fn len(&self) -> usize {
        self.ids.len()
    }
}

/// A string as the scorer sees it: its `key`, and its tokens as a sorted multiset of ids.
///
/// Texts compare by `text_sim` within one vocabulary: reference texts are interned into it,
/// prediction texts are looked up in it (`TextMemo`), and a token it does not hold matches
/// nothing. Every similarity the metrics take is between a prediction and a reference, so
/// that loses nothing; keys (`key`, `verb_match`) compare as strings.
///
/// Keys have ids too, so that `key(a) == key(b)` is one integer comparison: the lexicon's
/// for reference keys, and ids past them, per memo, for keys only predictions use.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Text {
    key: Box<str>,
    key_id: u32,
    sorted: Box<[u32]>,
}

impl Text {
    fn build(
        s: &str,
        mut token_id: impl FnMut(&str) -> u32,
        key_id: impl FnOnce(&str) -> u32,
    ) -> Text {
        let toks = tokens(s);
        let mut sorted: Vec<u32> = toks.iter().map(|t| token_id(t)).collect();
        sorted.sort_unstable();
        let key = toks.join(" ");
        Text {
            key_id: key_id(&key),
            key: key.into_boxed_str(),
            sorted: sorted.into_boxed_slice(),
        }
    }

    /// A text in the process-wide vocabularies, for tests and one-off comparisons; scoring uses
    /// the vocabularies of its `ScoringSet` instead.
    pub fn new(s: &str) -> Text {
        static SHARED: LazyLock<Mutex<(Vocabulary, Vocabulary)>> =
            LazyLock::new(|| Mutex::new((Vocabulary::default(), Vocabulary::of_keys())));
        let mut shared = SHARED.lock().unwrap_or_else(|e| e.into_inner());
        let (tokens, keys) = &mut *shared;
        Text::build(s, |t| tokens.intern(t), |k| keys.intern(k))
    }

    /// `key(s)`.
    pub fn key(&self) -> &str {
        &self.key
    }

    /// `key(self) == key(other)`, for texts of one lexicon (and its memos).
    pub fn same_key(&self, other: &Text) -> bool {
        self.key_id == other.key_id
    }

    /// The id of `key(s)`: equal ids are equal keys, within one lexicon and its memos.
    pub fn key_id(&self) -> u32 {
        self.key_id
    }

    /// Whether `tokens(s)` is empty (and so `key(s)` too).
    pub fn is_empty(&self) -> bool {
        self.sorted.is_empty()
    }

    /// The number of tokens.
    pub fn len(&self) -> usize {
        self.sorted.len()
    }
}

/// The text of the empty string, shared.
pub fn empty_text() -> Arc<Text> {
    static EMPTY: LazyLock<Arc<Text>> = LazyLock::new(|| {
        Arc::new(Text {
            key: "".into(),
            key_id: EMPTY_KEY,
            sorted: Box::new([]),
        })
    });
    EMPTY.clone()
}

/// `text_sim(a, b)`: SQuAD token F1 over the token multisets; 0 when either is empty.
pub fn text_sim(a: &Text, b: &Text) -> f64 {
    if a.is_empty() || b.is_empty() {
        return 0.0;
    }
    let (x, y) = (&a.sorted, &b.sorted);
    let (mut i, mut j, mut common) = (0, 0, 0usize);
    while i < x.len() && j < y.len() {
        match x[i].cmp(&y[j]) {
            std::cmp::Ordering::Less => i += 1,
            std::cmp::Ordering::Greater => j += 1,
            std::cmp::Ordering::Equal => {
                if x[i] != UNKNOWN {
                    common += 1;
                }
                i += 1;
                j += 1;
            }
        }
    }
    2.0 * common as f64 / (x.len() + y.len()) as f64
}

/// `verb_match(a, b)` (and `rel_match`): 1 if the keys are equal and non-empty, else 0.
pub fn key_match(a: &Text, b: &Text) -> f64 {
    if !a.is_empty() && a.same_key(b) {
        1.0
    } else {
        0.0
    }
}

/// `soft_f1(X, Y, sim)`: both empty 1, one empty 0, else the harmonic mean of soft precision
/// and soft recall; sums run in list order.
pub fn soft_f1<X, Y>(xs: &[X], ys: &[Y], sim: impl Fn(&X, &Y) -> f64) -> f64 {
    match (xs.is_empty(), ys.is_empty()) {
        (true, true) => return 1.0,
        (true, false) | (false, true) => return 0.0,
        (false, false) => {}
    }
    // One pass over the matrix gives both the row maxima (precision) and column maxima (recall).
    let mut stack = [f64::NEG_INFINITY; 32];
    let mut heap = Vec::new();
    let col_max: &mut [f64] = if ys.len() <= stack.len() {
        &mut stack[..ys.len()]
    } else {
        heap.resize(ys.len(), f64::NEG_INFINITY);
        &mut heap
    };
    let mut sp = 0.0;
    for x in xs {
        let mut row_max = f64::NEG_INFINITY;
        for (y, best) in ys.iter().zip(col_max.iter_mut()) {
            let s = sim(x, y);
            if s > row_max {
                row_max = s;
            }
            if s > *best {
                *best = s;
            }
        }
        sp += row_max;
    }
    let sp = sp / xs.len() as f64;
    let sr = col_max.iter().fold(0.0, |acc, v| acc + v) / ys.len() as f64;
    if sp + sr == 0.0 {
        0.0
    } else {
        2.0 * sp * sr / (sp + sr)
    }
}

#[cfg(test)]
mod tests;
