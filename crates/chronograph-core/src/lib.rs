//! The core of chronograph: what ChronoGraphBench is and how it is scored, with no I/O beyond
//! reading a bundle or a predictions file it is handed. The server, the command line and the
//! demo generator all stand on it; it knows nothing of an async runtime, a database or a
//! transport, and the workspace makes that a rule (`cargo tree -p chronograph-core` names none).
//!
//! Arrows run one way, each module importing only those below it:
//! `submission` → `bundle` → `protocol`, `metrics`, `json` → `domain`.

// No function of the product over 80 lines (clippy.toml; issue 30): `-D warnings` in CI makes
// this an error. Tests are exempt: a test reads best as one story.
#![cfg_attr(not(test), warn(clippy::too_many_lines))]

/// Benchmark bundles: reading folders and archives, validating every record.
pub mod bundle;
/// The benchmark's own types: vocabularies, traces, items, predictions, scores.
pub mod domain;
/// Strict JSON and JSON Lines, as every record is read.
pub mod json;
/// The metric suite `chronograph-v1`, pure functions, one module per section of the spec.
pub mod metrics;
/// The evaluation protocol: prompt templates in three styles, the media of each item, and
/// finding a completion inside a trainer's query.
pub mod protocol;
/// Predictions files read into records and checked against a split.
pub mod submission;
