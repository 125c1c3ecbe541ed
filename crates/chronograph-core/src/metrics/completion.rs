//! Reading a completion (docs/metrics.md § Reading a prediction): tag normalization, `<think>`
//! removal, the graph / evidence / answer blocks and the wrapper check, strict JSON, and the
//! lenient reading of a predicted trace (wrong-typed elements dropped, missing strings empty, bad
//! centres absent).

use regex::Regex;
use serde::de::{Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};
use serde_json::Value;
use std::borrow::Cow;
use std::fmt;
use std::ops::Range;
use std::sync::LazyLock;

/// `<\s*(/?)\s*(think|graph|evidence|answer)\s*>`, white space Unicode, names ASCII case-insensitive.
static TAG: LazyLock<Regex> = LazyLock::new(|| {
    Regex::new(r"<\s*(/?)\s*((?i-u:think|graph|evidence|answer))\s*>").expect("tag pattern")
});

/// A completion as docs/metrics.md § Reading a prediction reads it: the normalized text and where
/// its blocks are.
#[derive(Clone, Debug, PartialEq)]
pub struct Completion {
    text: String,
    answer: Range<usize>,
    /// Whether `answer` is an `<answer>` block (else it is the rest of the completion).
    answer_block: bool,
    /// The graph block, when the tags of the wrapper are right (its JSON is read by `trace`).
    graph: Option<Range<usize>>,
    evidence: Option<Range<usize>>,
}

/// The longest completion read (docs/metrics.md § Bounds on a prediction): a longer one reads
/// as an empty completion (no answer, no trace). Generation lengths are tens of thousands of
/// tokens, a few hundred KiB; past a MiB a completion is an attack on the reader, not an answer.
pub const MAX_COMPLETION_BYTES: usize = 1 << 20;

/// The longest answer text read: an answer block (or, without one, the whole remaining
/// completion) or a structured answer string that is longer is no answer (unparsed). The
/// answer rules run over the whole text, and 60 MB of `<answer>` tags cost ten seconds.
pub const MAX_ANSWER_BYTES: usize = 64 << 10;

/// `answer`, or the empty text when it is over `MAX_ANSWER_BYTES`.
pub fn bounded_answer(answer: &str) -> &str {
    if answer.len() > MAX_ANSWER_BYTES {
        ""
    } else {
        answer
    }
}

impl Completion {
    /// The answer block, or the whole remaining completion when there is none; the empty text
    /// when that is over `MAX_ANSWER_BYTES`.
    pub fn answer_text(&self) -> &str {
        bounded_answer(&self.text[self.answer.clone()])
    }

    /// Whether the completion has an `<answer>` block.
    pub fn has_answer_block(&self) -> bool {
        self.answer_block
    }

    /// The predicted trace, present exactly when the wrapper holds (check c1): the tags are
    /// right and the graph block is a JSON object whose `states` is an array.
    pub fn trace(&self) -> Option<PredTrace<'_>> {
        read_trace_json(json_block(&self.text[self.graph.clone()?]))
    }

    /// The predicted evidence: the object elements of the evidence block's JSON array.
    pub fn evidence(&self) -> Vec<PredEvidence<'_>> {
        self.evidence
            .clone()
            .map(|r| read_evidence_json(json_block(&self.text[r])))
            .unwrap_or_default()
    }
}

/// The four tag names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum TagName {
    Think,
    Graph,
    Evidence,
    Answer,
}

/// A normalized tag and where it stands in the normalized text.
#[derive(Clone, Copy, Debug)]
struct Tag {
    name: TagName,
    close: bool,
    start: usize,
    end: usize,
}

/// Normalizes the tags in one pass, returning the text and its tags in order. Every `<T>` or
/// `</T>` of the normalized text is one of the returned tags: a replacement starts with `<`,
/// ends with `>` and holds neither in between, so no new tag can form across its edges.
fn normalize_tags(raw: &str) -> (String, Vec<Tag>) {
    let mut text = String::with_capacity(raw.len());
    let mut tags = Vec::new();
    let mut last = 0;
    for m in TAG.find_iter(raw) {
        text.push_str(&raw[last..m.start()]);
        let inner = m.as_str()[1..m.len() - 1].trim();
        let (close, word) = match inner.strip_prefix('/') {
            Some(rest) => (true, rest.trim_start()),
            None => (false, inner),
        };
        let name = match word.to_ascii_lowercase().as_str() {
            "think" => TagName::Think,
            "graph" => TagName::Graph,
            "evidence" => TagName::Evidence,
            _ => TagName::Answer,
        };
        let start = text.len();
        text.push('<');
        if close {
            text.push('/');
        }
        text.push_str(&word.to_ascii_lowercase());
        text.push('>');
        tags.push(Tag {
            name,
            close,
            start,
            end: text.len(),
        });
        last = m.end();
    }
    text.push_str(&raw[last..]);
    (text, tags)
}

/// Reads a raw completion; one over `MAX_COMPLETION_BYTES` reads as the empty completion.
pub fn read_completion(raw: &str) -> Completion {
    let raw = if raw.len() > MAX_COMPLETION_BYTES {
        ""
    } else {
        raw
    };
    let (text, all_tags) = normalize_tags(raw);
    // Everything up to and including the last `</think>` is dropped.
    let cut = all_tags
        .iter()
        .rev()
        .find(|t| t.name == TagName::Think && t.close)
        .map_or(0, |t| t.end);
    let tags: Vec<Tag> = all_tags.into_iter().filter(|t| t.start >= cut).collect();
    let count = |name: TagName, close: bool| {
        tags.iter()
            .filter(|t| t.name == name && t.close == close)
            .count()
    };
    let block = |name: TagName| -> Option<Block> {
        let open = tags.iter().find(|t| t.name == name && !t.close)?;
        let close = tags
            .iter()
            .find(|t| t.name == name && t.close && t.start >= open.end)?;
        Some(Block {
            start: open.start,
            inner_start: open.end,
            inner_end: close.start,
            end: close.end,
        })
    };
    let graph = block(TagName::Graph);
    let answer = block(TagName::Answer);
    let evidence = block(TagName::Evidence);

    let answer_range = match answer {
        Some(b) => b.inner_start..b.inner_end,
        None => cut..text.len(),
    };
    let wrapper = match (graph, answer) {
        (Some(g), Some(a)) => {
            let counts = [TagName::Graph, TagName::Answer]
                .into_iter()
                .all(|n| count(n, false) == 1 && count(n, true) == 1)
                && count(TagName::Evidence, false) <= 1
                && count(TagName::Evidence, true) <= 1;
            let ordered =
                g.end <= a.start && evidence.is_none_or(|e| g.end <= e.start && e.end <= a.start);
            counts && ordered
        }
        _ => false,
    };
    Completion {
        answer: answer_range,
        answer_block: answer.is_some(),
        graph: graph
            .filter(|_| wrapper)
            .map(|g| g.inner_start..g.inner_end),
        evidence: evidence.map(|e| e.inner_start..e.inner_end),
        text,
    }
}

/// Where a block lies: from the start of `<T>` to the end of the first `</T>` after it.
#[derive(Clone, Copy, Debug)]
struct Block {
    start: usize,
    inner_start: usize,
    inner_end: usize,
    end: usize,
}

/// A block's text trimmed, with one surrounding Markdown fence removed: the JSON to read.
fn json_block(inner: &str) -> &str {
    strip_fence(inner.trim())
}

/// Removes one surrounding ``` fence; if a line break follows the opening backticks anywhere,
/// the first line (the info string) goes with them.
fn strip_fence(s: &str) -> &str {
    const FENCE: &str = "```";
    if s.len() >= 2 * FENCE.len() && s.starts_with(FENCE) && s.ends_with(FENCE) {
        let inner = &s[FENCE.len()..s.len() - FENCE.len()];
        match inner.find('\n') {
            Some(nl) => &inner[nl + 1..],
            None => inner,
        }
    } else if s.len() >= FENCE.len()
        && s.len() < 2 * FENCE.len()
        && s.starts_with(FENCE)
        && s.ends_with(FENCE)
    {
        ""
    } else {
        s
    }
}

// ---- The lenient reader of predicted traces and evidence -----------------------------------
//
// Traces are read with serde visitors straight from the JSON text (or from a structured
// prediction's value), borrowing strings where they have no escapes. Every value is walked to
// its end, kept or not (`Checked`), so the document is held to the same strict JSON as
// everywhere else: escapes, number range and nesting depth are checked by serde_json as it
// reads them; an element of the wrong type is dropped, a missing or non-string string is
// empty, a `center` that is not three numbers is absent.

/// Any JSON value, walked to its end and kept nowhere.
struct Checked;

impl<'de> Deserialize<'de> for Checked {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(CheckedVisitor)
    }
}

struct CheckedVisitor;

impl<'de> Visitor<'de> for CheckedVisitor {
    type Value = Checked;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("any JSON value")
    }
    fn visit_bool<E>(self, _: bool) -> Result<Checked, E> {
        Ok(Checked)
    }
    fn visit_i64<E>(self, _: i64) -> Result<Checked, E> {
        Ok(Checked)
    }
    fn visit_u64<E>(self, _: u64) -> Result<Checked, E> {
        Ok(Checked)
    }
    fn visit_f64<E>(self, _: f64) -> Result<Checked, E> {
        Ok(Checked)
    }
    fn visit_str<E>(self, _: &str) -> Result<Checked, E> {
        Ok(Checked)
    }
    fn visit_unit<E>(self) -> Result<Checked, E> {
        Ok(Checked)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Checked, A::Error> {
        while seq.next_element::<Checked>()?.is_some() {}
        Ok(Checked)
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Checked, A::Error> {
        while map.next_key::<Checked>()?.is_some() {
            map.next_value::<Checked>()?;
        }
        Ok(Checked)
    }
}

/// Implements the scalar `visit_*` methods of a lenient visitor: any of them gives `$value`.
macro_rules! scalars_give {
    ($value:expr) => {
        fn visit_bool<E>(self, _: bool) -> Result<Self::Value, E> {
            Ok($value)
        }
        fn visit_i64<E>(self, _: i64) -> Result<Self::Value, E> {
            Ok($value)
        }
        fn visit_u64<E>(self, _: u64) -> Result<Self::Value, E> {
            Ok($value)
        }
        fn visit_f64<E>(self, _: f64) -> Result<Self::Value, E> {
            Ok($value)
        }
        fn visit_str<E>(self, _: &str) -> Result<Self::Value, E> {
            Ok($value)
        }
        fn visit_unit<E>(self) -> Result<Self::Value, E> {
            Ok($value)
        }
    };
}

/// Implements `visit_seq` and `visit_map` of a lenient visitor that wants neither: the value is
/// walked to its end and gives `$value`.
macro_rules! containers_give {
    ($value:expr) => {
        fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Self::Value, A::Error> {
            CheckedVisitor.visit_seq(seq)?;
            Ok($value)
        }
        fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Self::Value, A::Error> {
            CheckedVisitor.visit_map(map)?;
            Ok($value)
        }
    };
}

/// A string field: `Some` only for a JSON string.
struct Str<'de>(Option<Cow<'de, str>>);

impl<'de> Deserialize<'de> for Str<'de> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Str<'de>;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a string")
            }
            fn visit_borrowed_str<E>(self, s: &'de str) -> Result<Str<'de>, E> {
                Ok(Str(Some(Cow::Borrowed(s))))
            }
            fn visit_string<E>(self, s: String) -> Result<Str<'de>, E> {
                Ok(Str(Some(Cow::Owned(s))))
            }
            fn visit_str<E>(self, s: &str) -> Result<Str<'de>, E> {
                Ok(Str(Some(Cow::Owned(s.to_string()))))
            }
            fn visit_bool<E>(self, _: bool) -> Result<Str<'de>, E> {
                Ok(Str(None))
            }
            fn visit_i64<E>(self, _: i64) -> Result<Str<'de>, E> {
                Ok(Str(None))
            }
            fn visit_u64<E>(self, _: u64) -> Result<Str<'de>, E> {
                Ok(Str(None))
            }
            fn visit_f64<E>(self, _: f64) -> Result<Str<'de>, E> {
                Ok(Str(None))
            }
            fn visit_unit<E>(self) -> Result<Str<'de>, E> {
                Ok(Str(None))
            }
            containers_give!(Str(None));
        }
        d.deserialize_any(V)
    }
}

impl<'de> Str<'de> {
    fn or_empty(self) -> Cow<'de, str> {
        self.0.unwrap_or(Cow::Borrowed(""))
    }
}

/// An `index`: whether it is a JSON integer, and its value when it is one that is not negative.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Index(bool, Option<u64>);

impl<'de> Deserialize<'de> for Index {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Index;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("an integer")
            }
            fn visit_u64<E>(self, v: u64) -> Result<Index, E> {
                Ok(Index(true, Some(v)))
            }
            fn visit_i64<E>(self, v: i64) -> Result<Index, E> {
                Ok(Index(true, u64::try_from(v).ok()))
            }
            fn visit_bool<E>(self, _: bool) -> Result<Index, E> {
                Ok(Index(false, None))
            }
            fn visit_f64<E>(self, _: f64) -> Result<Index, E> {
                Ok(Index(false, None))
            }
            fn visit_str<E>(self, _: &str) -> Result<Index, E> {
                Ok(Index(false, None))
            }
            fn visit_unit<E>(self) -> Result<Index, E> {
                Ok(Index(false, None))
            }
            containers_give!(Index(false, None));
        }
        d.deserialize_any(V)
    }
}

/// A number, as `Value::as_f64` reads one; `None` for anything else.
struct Num(Option<f64>);

impl<'de> Deserialize<'de> for Num {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Num;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a number")
            }
            fn visit_u64<E>(self, v: u64) -> Result<Num, E> {
                Ok(Num(Some(v as f64)))
            }
            fn visit_i64<E>(self, v: i64) -> Result<Num, E> {
                Ok(Num(Some(v as f64)))
            }
            fn visit_f64<E>(self, v: f64) -> Result<Num, E> {
                Ok(Num(Some(v)))
            }
            fn visit_bool<E>(self, _: bool) -> Result<Num, E> {
                Ok(Num(None))
            }
            fn visit_str<E>(self, _: &str) -> Result<Num, E> {
                Ok(Num(None))
            }
            fn visit_unit<E>(self) -> Result<Num, E> {
                Ok(Num(None))
            }
            containers_give!(Num(None));
        }
        d.deserialize_any(V)
    }
}

/// A `center`: three finite numbers, else absent.
struct Center(Option<[f64; 3]>);

impl<'de> Deserialize<'de> for Center {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Center;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("[u, v, z]")
            }
            scalars_give!(Center(None));
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Center, A::Error> {
                let mut c = [0.0; 3];
                let mut n = 0;
                let mut all_numbers = true;
                while let Some(Num(x)) = seq.next_element::<Num>()? {
                    match x {
                        Some(x) if n < 3 => c[n] = x,
                        Some(_) => {}
                        None => all_numbers = false,
                    }
                    n += 1;
                }
                let ok = n == 3 && all_numbers && c.iter().all(|x| x.is_finite());
                Ok(Center(ok.then_some(c)))
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Center, A::Error> {
                CheckedVisitor.visit_map(map)?;
                Ok(Center(None))
            }
        }
        d.deserialize_any(V)
    }
}

/// A record read from a JSON object's fields.
trait FromObject<'de>: Sized {
    fn from_object<A: MapAccess<'de>>(map: A) -> Result<Self, A::Error>;
}

/// A value that is kept if it is a JSON object, and dropped (after being checked) otherwise.
struct ObjectOr<T>(Option<T>);

impl<'de, T: FromObject<'de>> Deserialize<'de> for ObjectOr<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<T>(std::marker::PhantomData<T>);
        impl<'de, T: FromObject<'de>> Visitor<'de> for V<T> {
            type Value = ObjectOr<T>;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("an object")
            }
            scalars_give!(ObjectOr(None));
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<ObjectOr<T>, A::Error> {
                CheckedVisitor.visit_seq(seq)?;
                Ok(ObjectOr(None))
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<ObjectOr<T>, A::Error> {
                Ok(ObjectOr(Some(T::from_object(map)?)))
            }
        }
        d.deserialize_any(V(std::marker::PhantomData))
    }
}

/// A list field: `Some` (its object elements) only for a JSON array.
struct ListOf<T>(Option<Vec<T>>);

impl<'de, T: FromObject<'de>> Deserialize<'de> for ListOf<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<T>(std::marker::PhantomData<T>);
        impl<'de, T: FromObject<'de>> Visitor<'de> for V<T> {
            type Value = ListOf<T>;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("an array")
            }
            scalars_give!(ListOf(None));
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<ListOf<T>, A::Error> {
                let mut out = Vec::with_capacity(seq.size_hint().unwrap_or(4));
                while let Some(ObjectOr(x)) = seq.next_element::<ObjectOr<T>>()? {
                    out.extend(x);
                }
                Ok(ListOf(Some(out)))
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<ListOf<T>, A::Error> {
                CheckedVisitor.visit_map(map)?;
                Ok(ListOf(None))
            }
        }
        d.deserialize_any(V(std::marker::PhantomData))
    }
}

impl<T> ListOf<T> {
    fn or_empty(self) -> Vec<T> {
        self.0.unwrap_or_default()
    }
}

/// Reads an object's fields: `$field => |value: Type| action` for the wanted keys; every other
/// value is checked and dropped. Of duplicate keys the last wins, as each one is assigned.
macro_rules! read_fields {
    ($map:ident, { $($key:literal => $ty:ty => |$v:ident| $body:expr),+ $(,)? }) => {
        while let Some(Str(key)) = $map.next_key::<Str<'de>>()? {
            match key.as_deref() {
                $(Some($key) => {
                    let $v: $ty = $map.next_value()?;
                    $body;
                })+
                _ => {
                    $map.next_value::<Checked>()?;
                }
            }
        }
    };
}

/// A predicted trace as read leniently.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PredTrace<'v> {
    pub states: Vec<PredState<'v>>,
    pub actions: Vec<PredAction<'v>>,
}

/// A predicted state; `index` is `Some` only for a JSON integer that is not negative.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PredState<'v> {
    pub index: Option<u64>,
    pub has_integer_index: bool,
    pub description: Cow<'v, str>,
    pub nodes: Vec<PredNode<'v>>,
    pub edges: Vec<PredEdge<'v>>,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct PredNode<'v> {
    pub name: Cow<'v, str>,
    pub state: Cow<'v, str>,
    pub center: Option<[f64; 3]>,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct PredEdge<'v> {
    pub source: Cow<'v, str>,
    pub relation: Cow<'v, str>,
    pub target: Cow<'v, str>,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct PredAction<'v> {
    pub index: Option<u64>,
    pub has_integer_index: bool,
    pub verb: Cow<'v, str>,
    pub target: Cow<'v, str>,
}

/// One predicted evidence object.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PredEvidence<'v> {
    pub label: Cow<'v, str>,
    pub content: Cow<'v, str>,
}

impl<'de> FromObject<'de> for PredNode<'de> {
    fn from_object<A: MapAccess<'de>>(mut map: A) -> Result<Self, A::Error> {
        let mut n = PredNode::default();
        read_fields!(map, {
            "name" => Str<'de> => |v| n.name = v.or_empty(),
            "state" => Str<'de> => |v| n.state = v.or_empty(),
            "center" => Center => |v| n.center = v.0,
        });
        Ok(n)
    }
}

impl<'de> FromObject<'de> for PredEdge<'de> {
    fn from_object<A: MapAccess<'de>>(mut map: A) -> Result<Self, A::Error> {
        let mut e = PredEdge::default();
        read_fields!(map, {
            "source" => Str<'de> => |v| e.source = v.or_empty(),
            "relation" => Str<'de> => |v| e.relation = v.or_empty(),
            "target" => Str<'de> => |v| e.target = v.or_empty(),
        });
        Ok(e)
    }
}

impl<'de> FromObject<'de> for PredState<'de> {
    fn from_object<A: MapAccess<'de>>(mut map: A) -> Result<Self, A::Error> {
        let mut s = PredState::default();
        read_fields!(map, {
            "index" => Index => |v| (s.has_integer_index, s.index) = (v.0, v.1),
            "description" => Str<'de> => |v| s.description = v.or_empty(),
            "nodes" => ListOf<PredNode<'de>> => |v| s.nodes = v.or_empty(),
            "edges" => ListOf<PredEdge<'de>> => |v| s.edges = v.or_empty(),
        });
        Ok(s)
    }
}

impl<'de> FromObject<'de> for PredAction<'de> {
    fn from_object<A: MapAccess<'de>>(mut map: A) -> Result<Self, A::Error> {
        let mut a = PredAction::default();
        read_fields!(map, {
            "index" => Index => |v| (a.has_integer_index, a.index) = (v.0, v.1),
            "verb" => Str<'de> => |v| a.verb = v.or_empty(),
            "target" => Str<'de> => |v| a.target = v.or_empty(),
        });
        Ok(a)
    }
}

impl<'de> FromObject<'de> for PredEvidence<'de> {
    fn from_object<A: MapAccess<'de>>(mut map: A) -> Result<Self, A::Error> {
        let mut e = PredEvidence::default();
        read_fields!(map, {
            "label" => Str<'de> => |v| e.label = v.or_empty(),
            "content" => Str<'de> => |v| e.content = v.or_empty(),
        });
        Ok(e)
    }
}

/// A trace document: `states` is `Some` only when it is an array.
struct TraceFields<'de> {
    states: Option<Vec<PredState<'de>>>,
    actions: Vec<PredAction<'de>>,
}

impl<'de> FromObject<'de> for TraceFields<'de> {
    fn from_object<A: MapAccess<'de>>(mut map: A) -> Result<Self, A::Error> {
        let mut t = TraceFields {
            states: None,
            actions: Vec::new(),
        };
        read_fields!(map, {
            "states" => ListOf<PredState<'de>> => |v| t.states = v.0,
            "actions" => ListOf<PredAction<'de>> => |v| t.actions = v.or_empty(),
        });
        Ok(t)
    }
}

fn trace_of(doc: ObjectOr<TraceFields<'_>>) -> Option<PredTrace<'_>> {
    let t = doc.0?;
    Some(PredTrace {
        states: t.states?,
        actions: t.actions,
    })
}

/// Reads a trace from JSON text; `None` unless it is valid JSON, an object with a `states` array.
pub fn read_trace_json(text: &str) -> Option<PredTrace<'_>> {
    trace_of(serde_json::from_str(text).ok()?)
}

/// Reads a structured prediction's `trace`; `None` unless it is an object with a `states` array.
pub fn read_trace(doc: &Value) -> Option<PredTrace<'_>> {
    trace_of(ObjectOr::deserialize(doc).ok()?)
}

/// The object elements of an evidence array in JSON text; anything else holds no evidence.
pub fn read_evidence_json(text: &str) -> Vec<PredEvidence<'_>> {
    serde_json::from_str::<ListOf<PredEvidence<'_>>>(text)
        .map(ListOf::or_empty)
        .unwrap_or_default()
}

/// The object elements of a structured prediction's `evidence` array.
pub fn read_evidence(doc: Option<&Value>) -> Vec<PredEvidence<'_>> {
    doc.and_then(|d| ListOf::<PredEvidence<'_>>::deserialize(d).ok())
        .map(ListOf::or_empty)
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    const TRACE: &str =
        r#"{"states": [{"index": 0, "description": "d", "nodes": []}], "actions": []}"#;

    fn wrapped(graph: &str) -> String {
        format!("<graph>{graph}</graph><answer>A</answer>")
    }

    #[test]
    fn wrapper_needs_graph_then_answer_once_each() {
        assert!(read_completion(&wrapped(TRACE)).trace().is_some());
        let c = read_completion(&format!("{}<answer>B</answer>", wrapped(TRACE)));
        assert!(c.trace().is_none());
        assert_eq!(c.answer_text(), "A");
        let c = read_completion(&format!("<answer>A</answer><graph>{TRACE}</graph>"));
        assert!(c.trace().is_none());
        assert!(
            read_completion(&format!("<graph>{TRACE}</graph>"))
                .trace()
                .is_none()
        );
    }

    #[test]
    fn evidence_must_lie_between_and_appear_at_most_once() {
        let ev = r#"[{"label": "l", "content": "c"}]"#;
        let ok = format!("<graph>{TRACE}</graph><evidence>{ev}</evidence><answer>A</answer>");
        let c = read_completion(&ok);
        assert!(c.trace().is_some());
        assert_eq!(c.evidence().len(), 1);
        let after = format!("<graph>{TRACE}</graph><answer>A</answer><evidence>{ev}</evidence>");
        assert!(read_completion(&after).trace().is_none());
        let twice =
            format!("<graph>{TRACE}</graph><evidence>{ev}</evidence></evidence><answer>A</answer>");
        assert!(read_completion(&twice).trace().is_none());
        // A lone opening tag is no block: the wrapper still holds, and there is no evidence.
        let lone = format!("<graph>{TRACE}</graph><evidence>{ev}<answer>A</answer>");
        let c = read_completion(&lone);
        assert!(c.trace().is_some());
        assert!(c.evidence().is_empty());
    }

    #[test]
    fn tags_are_normalized_ascii_case_insensitively() {
        let c = read_completion(&format!(
            "< GrApH >{TRACE}</ graph\u{3000}><ANSWER>C</Answer>"
        ));
        assert!(c.trace().is_some());
        assert_eq!(c.answer_text(), "C");
        // The long s folds to `s` only under Unicode case folding: not a tag.
        let c = read_completion(&format!(
            "<graph>{TRACE}</graph><an\u{17f}wer>A</an\u{17f}wer>"
        ));
        assert!(c.trace().is_none());
        // U+001F is not white space.
        let c = read_completion(&format!("<graph>{TRACE}</graph><answer\u{1f}>A</answer>"));
        assert!(c.trace().is_none());
    }

    #[test]
    fn think_is_dropped_up_to_the_last_close() {
        let c = read_completion(&format!("<think>x</think>y</think>{}", wrapped(TRACE)));
        assert!(c.trace().is_some());
        let c = read_completion("<think>The answer is B</think>The answer is C");
        assert_eq!(c.answer_text(), "The answer is C");
        // An unclosed think is kept, and the blocks inside it still count.
        assert!(
            read_completion(&format!("<think>hmm {}", wrapped(TRACE)))
                .trace()
                .is_some()
        );
    }

    #[test]
    fn fences_and_trimming() {
        assert!(
            read_completion(&wrapped(&format!("\n```json\n{TRACE}\n```\n")))
                .trace()
                .is_some()
        );
        assert!(
            read_completion(&wrapped(&format!("```{TRACE}```")))
                .trace()
                .is_some()
        );
        assert!(
            read_completion(&wrapped(&format!("```json {TRACE}\n```")))
                .trace()
                .is_none()
        );
        assert!(
            read_completion(&wrapped(&format!("~~~\n{TRACE}\n~~~")))
                .trace()
                .is_none()
        );
        assert!(
            read_completion(&wrapped(&format!("\u{2003}{TRACE}\u{3000}")))
                .trace()
                .is_some()
        );
        assert!(
            read_completion(&wrapped(&format!("\u{1f}{TRACE}")))
                .trace()
                .is_none()
        );
        assert!(read_completion(&wrapped("```")).trace().is_none());
    }

    #[test]
    fn json_is_strict() {
        for bad in [
            r#"{"states": [NaN]}"#,
            r#"{"states": [1e400]}"#,
            r#"{"states": [], "x": "\ud800"}"#,
            r#"{"states": "\udfff", "states": []}"#,
            "{}",
            r#"{"states": {}}"#,
        ] {
            assert!(read_completion(&wrapped(bad)).trace().is_none(), "{bad}");
        }
        let deep = |n: usize| {
            format!(
                r#"{{"states": [], "x": {}{}}}"#,
                "[".repeat(n),
                "]".repeat(n)
            )
        };
        assert!(read_completion(&wrapped(&deep(126))).trace().is_some());
        assert!(read_completion(&wrapped(&deep(127))).trace().is_none());
        // Of duplicate keys the last wins.
        assert!(
            read_completion(&wrapped(r#"{"states": 1, "states": []}"#))
                .trace()
                .is_some()
        );
    }

    #[test]
    fn traces_are_read_leniently() {
        let doc: Value = serde_json::from_str(
            r#"{"states": ["junk", {"index": 1.0, "nodes": [3, {"name": 5, "state": "open", "center": [0, 1]},
                {"name": "cup", "center": [0.1, 0.2, 0.3]}], "edges": [{"source": "a"}]}],
                "actions": [42, {"index": 0, "verb": "pull"}]}"#,
        )
        .unwrap();
        let t = read_trace(&doc).unwrap();
        // The JSON text reads the same as the value.
        let text = doc.to_string();
        assert_eq!(read_trace_json(&text).unwrap(), t);
        assert_eq!(t.states.len(), 1);
        let s = &t.states[0];
        assert!(!s.has_integer_index);
        assert_eq!(s.description, "");
        assert_eq!(s.nodes.len(), 2);
        assert_eq!(s.nodes[0].name, "");
        assert_eq!(s.nodes[0].center, None);
        assert_eq!(s.nodes[1].center, Some([0.1, 0.2, 0.3]));
        assert_eq!(s.edges[0].relation, "");
        assert_eq!(t.actions.len(), 1);
        assert_eq!(t.actions[0].index, Some(0));
    }

    #[test]
    fn numbers_are_read_correctly_rounded() {
        // serde_json's default float reading is "best effort"; scores must match an independent
        // implementation to the bit, so float_roundtrip is on.
        let t = read_trace_json(r#"{"states": [{"nodes": [{"name": "a", "center": [0.9600000000000001, 1e-170, 2.2250738585072014e-308]}]}]}"#).unwrap();
        let c = t.states[0].nodes[0].center.unwrap();
        assert_eq!(c[0].to_bits(), 0.9600000000000001f64.to_bits());
        assert_ne!(c[0], 0.96);
        assert_eq!(c[2], f64::MIN_POSITIVE);
    }

    #[test]
    fn values_that_are_dropped_are_still_checked() {
        // A lone surrogate, an out-of-range number or 128 levels anywhere void the document.
        for junk in [
            r#""\ud800""#,
            "1e999",
            &format!("{}{}", "[".repeat(127), "]".repeat(127)),
        ] {
            let doc = format!(r#"{{"states": [], "note": {junk}}}"#);
            assert!(read_trace_json(&doc).is_none(), "{doc}");
            let doc = format!(r#"{{"states": [{{"nodes": [{{"name": "a", "x": {junk}}}]}}]}}"#);
            assert!(read_trace_json(&doc).is_none(), "{doc}");
        }
        let doc = format!(
            r#"{{"states": [], "note": {}{}}}"#,
            "[".repeat(126),
            "]".repeat(126)
        );
        assert!(read_trace_json(&doc).is_some());
        // Strings with escapes are read too.
        let t = read_trace_json(r#"{"states": [{"description": "a \"b\" \u00e9"}]}"#).unwrap();
        assert_eq!(t.states[0].description, "a \"b\" \u{e9}");
        // Of duplicate keys the last wins, whatever came first.
        assert!(read_trace_json(r#"{"states": [], "states": 3}"#).is_none());
        assert!(read_trace_json(r#"{"states": 3, "states": []}"#).is_some());
        assert!(read_trace_json(r#"[{"states": []}]"#).is_none());
        assert!(read_trace_json(r#"{"states": []} x"#).is_none());
    }
}
