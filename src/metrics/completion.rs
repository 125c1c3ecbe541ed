//! metrics.md §2, reading a completion: tag normalization, `<think>` removal, the graph /
//! evidence / answer blocks and the wrapper check, strict JSON, and the lenient reading of a
//! predicted trace (wrong-typed elements dropped, missing strings empty, bad centres absent).

use regex::Regex;
use serde_json::Value;
use std::sync::LazyLock;

/// `<\s*(/?)\s*(think|graph|evidence|answer)\s*>`, white space Unicode, names ASCII case-insensitive.
static TAG: LazyLock<Regex> = LazyLock::new(|| {
    Regex::new(r"<\s*(/?)\s*((?i-u:think|graph|evidence|answer))\s*>").expect("tag pattern")
});

/// A completion as §2 reads it.
#[derive(Clone, Debug, PartialEq)]
pub struct Completion {
    /// The answer block, or the whole remaining completion when there is none.
    pub answer_text: String,
    /// The graph document, present exactly when the wrapper holds (check c1).
    pub graph: Option<Value>,
    /// The evidence block's JSON document, when it parsed.
    pub evidence: Option<Value>,
}

/// Reads a raw completion.
pub fn read_completion(raw: &str) -> Completion {
    let normalized = TAG.replace_all(raw, |caps: &regex::Captures<'_>| {
        format!("<{}{}>", &caps[1], caps[2].to_ascii_lowercase())
    });
    let text: &str = match normalized.rfind("</think>") {
        Some(at) => &normalized[at + "</think>".len()..],
        None => &normalized,
    };
    let graph = block(text, "graph");
    let answer = block(text, "answer");
    let evidence = block(text, "evidence");

    let answer_text = match answer {
        Some(b) => b.inner(text).to_string(),
        None => text.to_string(),
    };
    let evidence_doc = evidence.and_then(|b| read_json_block(b.inner(text)));

    let wrapper = match (graph, answer) {
        (Some(g), Some(a)) => {
            let once = |tag: &str| text.matches(tag).count() == 1;
            let at_most_once = |tag: &str| text.matches(tag).count() <= 1;
            let counts = once("<graph>")
                && once("</graph>")
                && once("<answer>")
                && once("</answer>")
                && at_most_once("<evidence>")
                && at_most_once("</evidence>");
            let ordered =
                g.end <= a.start && evidence.is_none_or(|e| g.end <= e.start && e.end <= a.start);
            counts && ordered
        }
        _ => false,
    };
    let graph_doc = if wrapper {
        graph
            .and_then(|g| read_json_block(g.inner(text)))
            .filter(has_states_array)
    } else {
        None
    };
    Completion {
        answer_text,
        graph: graph_doc,
        evidence: evidence_doc,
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

impl Block {
    fn inner(self, text: &str) -> &str {
        &text[self.inner_start..self.inner_end]
    }
}

fn block(text: &str, name: &str) -> Option<Block> {
    let open = format!("<{name}>");
    let close = format!("</{name}>");
    let start = text.find(&open)?;
    let inner_start = start + open.len();
    let inner_end = inner_start + text[inner_start..].find(&close)?;
    Some(Block {
        start,
        inner_start,
        inner_end,
        end: inner_end + close.len(),
    })
}

/// A block's text trimmed, with one surrounding Markdown fence removed, parsed as strict JSON.
fn read_json_block(inner: &str) -> Option<Value> {
    serde_json::from_str(strip_fence(inner.trim())).ok()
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

/// The wrapper's last condition: a JSON object whose `states` is an array.
pub fn has_states_array(doc: &Value) -> bool {
    doc.get("states").is_some_and(Value::is_array)
}

/// A predicted trace as read leniently; strings borrow from the JSON document.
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
    pub description: &'v str,
    pub nodes: Vec<PredNode<'v>>,
    pub edges: Vec<PredEdge<'v>>,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct PredNode<'v> {
    pub name: &'v str,
    pub state: &'v str,
    pub center: Option<[f64; 3]>,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct PredEdge<'v> {
    pub source: &'v str,
    pub relation: &'v str,
    pub target: &'v str,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct PredAction<'v> {
    pub index: Option<u64>,
    pub has_integer_index: bool,
    pub verb: &'v str,
    pub target: &'v str,
}

/// One predicted evidence object.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PredEvidence<'v> {
    pub label: &'v str,
    pub content: &'v str,
}

fn string_field<'v>(obj: &'v serde_json::Map<String, Value>, name: &str) -> &'v str {
    obj.get(name).and_then(Value::as_str).unwrap_or("")
}

fn array_field<'v>(obj: &'v serde_json::Map<String, Value>, name: &str) -> &'v [Value] {
    obj.get(name)
        .and_then(Value::as_array)
        .map(Vec::as_slice)
        .unwrap_or(&[])
}

/// `(is a JSON integer, its value when it is one that is not negative)`.
fn index_field(obj: &serde_json::Map<String, Value>) -> (bool, Option<u64>) {
    match obj.get("index") {
        Some(Value::Number(n)) if n.is_u64() => (true, n.as_u64()),
        Some(Value::Number(n)) if n.is_i64() => (true, None),
        _ => (false, None),
    }
}

fn center_field(obj: &serde_json::Map<String, Value>) -> Option<[f64; 3]> {
    match obj.get("center")?.as_array()?.as_slice() {
        [u, v, z] => {
            let c = [u.as_f64()?, v.as_f64()?, z.as_f64()?];
            c.iter().all(|x| x.is_finite()).then_some(c)
        }
        _ => None,
    }
}

/// Reads a trace document leniently. `None` when it is not an object with a `states` array.
pub fn read_trace(doc: &Value) -> Option<PredTrace<'_>> {
    let obj = doc.as_object()?;
    let states = obj.get("states")?.as_array()?;
    let states = states
        .iter()
        .filter_map(Value::as_object)
        .map(|s| {
            let (has_integer_index, index) = index_field(s);
            PredState {
                index,
                has_integer_index,
                description: string_field(s, "description"),
                nodes: array_field(s, "nodes")
                    .iter()
                    .filter_map(Value::as_object)
                    .map(|n| PredNode {
                        name: string_field(n, "name"),
                        state: string_field(n, "state"),
                        center: center_field(n),
                    })
                    .collect(),
                edges: array_field(s, "edges")
                    .iter()
                    .filter_map(Value::as_object)
                    .map(|e| PredEdge {
                        source: string_field(e, "source"),
                        relation: string_field(e, "relation"),
                        target: string_field(e, "target"),
                    })
                    .collect(),
            }
        })
        .collect();
    let actions = array_field(obj, "actions")
        .iter()
        .filter_map(Value::as_object)
        .map(|a| {
            let (has_integer_index, index) = index_field(a);
            PredAction {
                index,
                has_integer_index,
                verb: string_field(a, "verb"),
                target: string_field(a, "target"),
            }
        })
        .collect();
    Some(PredTrace { states, actions })
}

/// The object elements of an evidence array; anything else holds no evidence.
pub fn read_evidence(doc: Option<&Value>) -> Vec<PredEvidence<'_>> {
    doc.and_then(Value::as_array)
        .map(|items| {
            items
                .iter()
                .filter_map(Value::as_object)
                .map(|e| PredEvidence {
                    label: string_field(e, "label"),
                    content: string_field(e, "content"),
                })
                .collect()
        })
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
        assert!(read_completion(&wrapped(TRACE)).graph.is_some());
        let c = read_completion(&format!("{}<answer>B</answer>", wrapped(TRACE)));
        assert!(c.graph.is_none());
        assert_eq!(c.answer_text, "A");
        let c = read_completion(&format!("<answer>A</answer><graph>{TRACE}</graph>"));
        assert!(c.graph.is_none());
        assert!(
            read_completion(&format!("<graph>{TRACE}</graph>"))
                .graph
                .is_none()
        );
    }

    #[test]
    fn evidence_must_lie_between_and_appear_at_most_once() {
        let ev = r#"[{"label": "l", "content": "c"}]"#;
        let ok = format!("<graph>{TRACE}</graph><evidence>{ev}</evidence><answer>A</answer>");
        let c = read_completion(&ok);
        assert!(c.graph.is_some());
        assert_eq!(read_evidence(c.evidence.as_ref()).len(), 1);
        let after = format!("<graph>{TRACE}</graph><answer>A</answer><evidence>{ev}</evidence>");
        assert!(read_completion(&after).graph.is_none());
        let twice =
            format!("<graph>{TRACE}</graph><evidence>{ev}</evidence></evidence><answer>A</answer>");
        assert!(read_completion(&twice).graph.is_none());
        // A lone opening tag is no block: the wrapper still holds, and there is no evidence.
        let lone = format!("<graph>{TRACE}</graph><evidence>{ev}<answer>A</answer>");
        let c = read_completion(&lone);
        assert!(c.graph.is_some());
        assert!(c.evidence.is_none());
    }

    #[test]
    fn tags_are_normalized_ascii_case_insensitively() {
        let c = read_completion(&format!(
            "< GrApH >{TRACE}</ graph\u{3000}><ANSWER>C</Answer>"
        ));
        assert!(c.graph.is_some());
        assert_eq!(c.answer_text, "C");
        // The long s folds to `s` only under Unicode case folding: not a tag.
        let c = read_completion(&format!(
            "<graph>{TRACE}</graph><an\u{17f}wer>A</an\u{17f}wer>"
        ));
        assert!(c.graph.is_none());
        // U+001F is not white space.
        let c = read_completion(&format!("<graph>{TRACE}</graph><answer\u{1f}>A</answer>"));
        assert!(c.graph.is_none());
    }

    #[test]
    fn think_is_dropped_up_to_the_last_close() {
        let c = read_completion(&format!("<think>x</think>y</think>{}", wrapped(TRACE)));
        assert!(c.graph.is_some());
        let c = read_completion("<think>The answer is B</think>The answer is C");
        assert_eq!(c.answer_text, "The answer is C");
        // An unclosed think is kept, and the blocks inside it still count.
        assert!(
            read_completion(&format!("<think>hmm {}", wrapped(TRACE)))
                .graph
                .is_some()
        );
    }

    #[test]
    fn fences_and_trimming() {
        assert!(
            read_completion(&wrapped(&format!("\n```json\n{TRACE}\n```\n")))
                .graph
                .is_some()
        );
        assert!(
            read_completion(&wrapped(&format!("```{TRACE}```")))
                .graph
                .is_some()
        );
        assert!(
            read_completion(&wrapped(&format!("```json {TRACE}\n```")))
                .graph
                .is_none()
        );
        assert!(
            read_completion(&wrapped(&format!("~~~\n{TRACE}\n~~~")))
                .graph
                .is_none()
        );
        assert!(
            read_completion(&wrapped(&format!("\u{2003}{TRACE}\u{3000}")))
                .graph
                .is_some()
        );
        assert!(
            read_completion(&wrapped(&format!("\u{1f}{TRACE}")))
                .graph
                .is_none()
        );
        assert!(read_completion(&wrapped("```")).graph.is_none());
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
            assert!(read_completion(&wrapped(bad)).graph.is_none(), "{bad}");
        }
        let deep = |n: usize| {
            format!(
                r#"{{"states": [], "x": {}{}}}"#,
                "[".repeat(n),
                "]".repeat(n)
            )
        };
        assert!(read_completion(&wrapped(&deep(126))).graph.is_some());
        assert!(read_completion(&wrapped(&deep(127))).graph.is_none());
        // Of duplicate keys the last wins.
        assert!(
            read_completion(&wrapped(r#"{"states": 1, "states": []}"#))
                .graph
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
}
