//! Fuzzes completion reading (docs/metrics.md § Reading a prediction): any text a model writes is
//! read into its answer, graph and evidence blocks without a panic, and scores as numbers in [0,
//! 1].
#![no_main]

#[path = "common.rs"]
mod common;

use chronograph::domain::PredictionBody;
use chronograph::metrics::completion::read_completion;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let raw = String::from_utf8_lossy(data);
    let completion = read_completion(&raw);
    let _ = completion.answer_text();
    let _ = completion.trace();
    let _ = completion.evidence();
    common::score_everywhere(&PredictionBody::Output {
        output: raw.into_owned(),
    });
});
