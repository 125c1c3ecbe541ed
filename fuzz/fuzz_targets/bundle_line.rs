//! Fuzzes the readers of bundle and predictions lines (docs/data.md § A benchmark bundle,
//! docs/metrics.md § The reward): any text as a line of `items.jsonl`, of `samples.jsonl`, as
//! `benchmark.json`, or as a predictions file is accepted or refused with field errors, never a
//! panic.
#![no_main]

use chronograph::bundle::{RawBundle, validate};
use chronograph::submission::read_predictions;
use libfuzzer_sys::fuzz_target;

const BENCHMARK: &str =
    include_str!("../../tests/conformance/accept/C2-3-keys-fine/bundle/benchmark.json");
const SAMPLES: &str =
    include_str!("../../tests/conformance/accept/C2-3-keys-fine/bundle/samples.jsonl");
const ITEMS: &str =
    include_str!("../../tests/conformance/accept/C2-3-keys-fine/bundle/items.jsonl");

fn check(raw: RawBundle) {
    if let Err(errors) = validate(raw) {
        assert!(!errors.is_empty(), "a refusal names at least one error");
        for e in &errors {
            let _ = e.to_string();
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = read_predictions("predictions.jsonl", text);
    check(RawBundle {
        benchmark: BENCHMARK.into(),
        samples: SAMPLES.into(),
        items: format!("{ITEMS}\n{text}"),
        ..RawBundle::default()
    });
    check(RawBundle {
        benchmark: BENCHMARK.into(),
        samples: format!("{SAMPLES}\n{text}"),
        items: ITEMS.into(),
        ..RawBundle::default()
    });
    check(RawBundle {
        benchmark: text.into(),
        samples: SAMPLES.into(),
        items: ITEMS.into(),
        ..RawBundle::default()
    });
});
