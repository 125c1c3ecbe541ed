//! The reference texts of a benchmark tokenized once at load (`Lexicon`), and the memo of the
//! predicted strings a scorer has tokenized (`TextMemo`).

use super::{Text, UNKNOWN, Vocabulary, empty_text};
use rustc_hash::FxHashMap;
use std::sync::Arc;

/// The reference texts of a benchmark, tokenized once at load, and their vocabulary.
#[derive(Debug)]
pub struct Lexicon {
    tokens: Vocabulary,
    keys: Vocabulary,
    texts: FxHashMap<Box<str>, Arc<Text>>,
}

impl Default for Lexicon {
    fn default() -> Self {
        Lexicon {
            tokens: Vocabulary::default(),
            keys: Vocabulary::of_keys(),
            texts: FxHashMap::default(),
        }
    }
}

impl Lexicon {
    /// The text of a reference string, tokenizing it (and growing the vocabularies) on first sight.
    pub fn intern(&mut self, s: &str) -> Arc<Text> {
        if let Some(t) = self.texts.get(s) {
            return t.clone();
        }
        let (tokens, keys) = (&mut self.tokens, &mut self.keys);
        let t = Arc::new(Text::build(s, |tok| tokens.intern(tok), |k| keys.intern(k)));
        self.texts.insert(s.into(), t.clone());
        t
    }

    pub fn get(&self, s: &str) -> Option<&Arc<Text>> {
        self.texts.get(s)
    }

    /// How many distinct reference strings it holds.
    pub fn len(&self) -> usize {
        self.texts.len()
    }

    pub fn is_empty(&self) -> bool {
        self.texts.is_empty()
    }
}

/// A scorer's memo of prediction strings: a string the reference lexicon holds is taken from
/// it; any other is tokenized the first time this memo sees it, its tokens looked up in the
/// lexicon's vocabulary.
#[derive(Debug)]
pub struct TextMemo<'a> {
    shared: &'a Lexicon,
    own: FxHashMap<Box<str>, Arc<Text>>,
    /// Keys the lexicon does not hold, with ids past the lexicon's.
    own_keys: FxHashMap<Box<str>, u32>,
}

impl<'a> TextMemo<'a> {
    pub fn new(shared: &'a Lexicon) -> Self {
        TextMemo {
            shared,
            own: FxHashMap::default(),
            own_keys: FxHashMap::default(),
        }
    }

    pub fn text(&mut self, s: &str) -> Arc<Text> {
        if s.is_empty() {
            return empty_text();
        }
        if let Some(t) = self.shared.get(s) {
            return t.clone();
        }
        if let Some(t) = self.own.get(s) {
            return t.clone();
        }
        let (tokens, keys, own_keys) = (&self.shared.tokens, &self.shared.keys, &mut self.own_keys);
        let t = Arc::new(Text::build(
            s,
            |tok| tokens.lookup(tok).unwrap_or(UNKNOWN),
            |k| {
                keys.lookup(k).unwrap_or_else(|| {
                    let next =
                        u32::try_from(keys.len() + own_keys.len()).expect("fewer than 2^32 keys");
                    *own_keys.entry(k.into()).or_insert(next)
                })
            },
        ));
        self.own.insert(s.into(), t.clone());
        t
    }
}
