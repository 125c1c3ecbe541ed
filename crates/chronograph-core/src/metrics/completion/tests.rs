//! The tests of the completion reader: tags, answers, JSON blocks, and lenient traces and evidence.

use super::*;
use serde_json::Value;

const TRACE: &str = r#"{"states": [{"index": 0, "description": "d", "nodes": []}], "actions": []}"#;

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
