//! Fuzzes trace reading: any JSON text offered as a trace (inside a `<graph>` block or as a
//! structured `trace` field) is read leniently, format-checked and scored without a panic.
#![no_main]

#[path = "common.rs"]
mod common;

use chronograph::domain::PredictionBody;
use chronograph::metrics::{completion::read_trace_json, format};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let trace = read_trace_json(text);
    let _ = format::checks(trace.as_ref());
    // The same text as the graph block of a completion.
    common::score_everywhere(&PredictionBody::Output {
        output: format!("<graph>{text}</graph><answer>A</answer>"),
    });
    // And as a structured prediction's trace, when it is JSON at all.
    if let Ok(value) = serde_json::from_str::<serde_json::Value>(text) {
        common::score_everywhere(&PredictionBody::Structured {
            answer: Some(serde_json::Value::String("A".into())),
            trace: Some(value),
            evidence: None,
        });
    }
});
