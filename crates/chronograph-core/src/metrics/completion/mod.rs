//! Reading a completion (docs/metrics.md § Reading a prediction): tag normalization, `<think>`
//! removal, the graph / evidence / answer blocks and the wrapper check, strict JSON, and the
//! lenient reading of a predicted trace (wrong-typed elements dropped, missing strings empty, bad
//! centres absent).

mod lenient;
mod trace;
use regex::Regex;
use std::ops::Range;
use std::sync::LazyLock;
pub use trace::{
    PredAction, PredEdge, PredEvidence, PredNode, PredState, PredTrace, read_evidence,
    read_evidence_json, read_trace, read_trace_json,
};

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

#[cfg(test)]
mod tests;
