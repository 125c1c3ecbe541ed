//! Strict JSON as every record file and request body of the benchmark is read: one document
//! at a time (RFC 8259, 127 levels, no lone surrogates) with where a syntax error is, and the
//! lines of a JSON Lines text. Bundles, predictions files and both transports read through it,
//! so that a record is accepted or refused alike wherever it arrives.

use serde_json::Value;

/// The field named by errors about a whole record (its JSON syntax, its type).
pub const RECORD: &str = "record";

/// The non-blank lines of a JSON Lines text with their 1-based numbers; a line of Unicode white
/// space alone is blank.
pub fn json_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.split('\n')
        .enumerate()
        .map(|(i, l)| (i + 1, l))
        .filter(|(_, l)| !l.trim().is_empty())
}

/// A JSON syntax error: where it is, relative to the parsed text, and what it is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct JsonError {
    pub line: usize,
    pub column: usize,
    pub message: String,
}

/// Parses one JSON document strictly (RFC 8259, 127 levels, no lone surrogates).
pub fn parse_json(text: &str) -> Result<Value, JsonError> {
    serde_json::from_str(text).map_err(|e| {
        let full = e.to_string();
        let message = match full.rfind(" at line ") {
            Some(at) => full[..at].to_string(),
            None => full,
        };
        JsonError {
            line: e.line(),
            column: e.column(),
            message,
        }
    })
}
