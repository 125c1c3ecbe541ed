//! Submissions (docs/data.md § Predictions): reading a predictions file (a JSON array or JSON
//! Lines) into records that remember their line, and checking them against the items of one split.
//! Every error of a submission is reported at once, with the record's line and field; a submission
//! with any error is not scored.

use crate::bundle::FieldError;
use crate::domain::{Prediction, PredictionBody, Split};
use crate::json::{RECORD, json_lines, parse_json};
use crate::metrics::ScoringSet;
use serde_json::{Map, Value};
use std::collections::HashMap;

mod digests;
mod records;
pub use digests::{answer_digests, changed_answers};
pub use records::{RecordRead, Records};

/// A prediction and the line its record starts on.
#[derive(Clone, Debug, PartialEq)]
pub struct Record {
    pub line: usize,
    pub prediction: Prediction,
}

/// The 1-based line of every byte offset's line start, for array files.
fn newlines(bytes: &[u8]) -> usize {
    bytes.iter().filter(|&&b| b == b'\n').count()
}

/// The line of each of `offsets` (increasing), counted in one pass over `text`: counting from
/// the start for each made reading a one-line array of n records take n passes over it.
fn lines_of(text: &str, offsets: &[usize]) -> Vec<usize> {
    let bytes = text.as_bytes();
    let (mut at, mut line) = (0, 1);
    offsets
        .iter()
        .map(|&o| {
            let o = o.clamp(at, bytes.len());
            line += newlines(&bytes[at..o]);
            at = o;
            line
        })
        .collect()
}

/// Byte offsets where each element of a top-level JSON array starts (the text must already be
/// known to be a valid JSON array).
fn array_element_offsets(text: &str) -> Vec<usize> {
    let bytes = text.as_bytes();
    let mut offsets = Vec::new();
    let (mut depth, mut in_string, mut escaped, mut expecting) = (0usize, false, false, false);
    for (i, &b) in bytes.iter().enumerate() {
        if in_string {
            match (escaped, b) {
                (true, _) => escaped = false,
                (false, b'\\') => escaped = true,
                (false, b'"') => in_string = false,
                _ => {}
            }
            continue;
        }
        if expecting && !matches!(b, b' ' | b'\t' | b'\n' | b'\r') {
            expecting = false;
            if b != b']' {
                offsets.push(i);
            }
        }
        match b {
            b'"' => in_string = true,
            b'[' | b'{' => {
                depth += 1;
                if depth == 1 {
                    expecting = true;
                }
            }
            b']' | b'}' => depth = depth.saturating_sub(1),
            b',' if depth == 1 => expecting = true,
            _ => {}
        }
    }
    offsets
}

/// Checks one record's shape and turns it into a prediction.
pub fn record_from_value(v: Value, file: &str, line: usize) -> Result<Prediction, Vec<FieldError>> {
    let err = |field: &str, msg: &str| FieldError::new(file, line, field, msg);
    let Value::Object(mut obj) = v else {
        return Err(vec![err(RECORD, "a prediction must be a JSON object")]);
    };
    let mut errors = Vec::new();
    let item = match obj.remove("item") {
        Some(Value::String(s)) if !s.is_empty() => Some(s),
        Some(_) => {
            errors.push(err("item", "must be a non-empty string (an item id)"));
            None
        }
        None => {
            errors.push(err("item", "is missing"));
            None
        }
    };
    let body = body_from_map(&mut obj).map_err(|(field, msg)| err(field, &msg));
    // `meta` is the team's own and ignored; any other key is a mistake that must not be scored
    // as an empty prediction (docs/data.md § Predictions): `anwser`, `completion`, ...
    for known in RECORD_KEYS {
        obj.remove(known);
    }
    let mut unknown: Vec<&String> = obj.keys().collect();
    unknown.sort();
    for key in unknown {
        let hint = closest_key(key)
            .map(|k| format!(" (did you mean `{k}`?)"))
            .unwrap_or_default();
        errors.push(FieldError::new(
            file,
            line,
            key.as_str(),
            format!(
                "is not a key of a prediction{hint}; a record has `item`, `output` or `answer`, \
                 `trace`, `evidence`, and an optional `meta`"
            ),
        ));
    }
    match (item, body) {
        (Some(item), Ok(body)) if errors.is_empty() => Ok(Prediction { item, body }),
        (_, body) => {
            if let Err(e) = body {
                errors.push(e);
            }
            Err(errors)
        }
    }
}

/// The keys of a prediction record (docs/data.md § Predictions).
const RECORD_KEYS: [&str; 6] = ["item", "output", "answer", "trace", "evidence", "meta"];

/// The record key an unknown one was probably meant to be: a common other name for it, or one
/// a single edit or swap away (`anwser`, `Answer`, `items`).
fn closest_key(key: &str) -> Option<&'static str> {
    let lower = key.to_lowercase();
    let synonyms = [
        ("completion", "output"),
        ("response", "output"),
        ("text", "output"),
        ("prediction", "output"),
        ("id", "item"),
        ("item_id", "item"),
        ("graph", "trace"),
    ];
    if let Some((_, k)) = synonyms.iter().find(|(s, _)| *s == lower) {
        return Some(k);
    }
    RECORD_KEYS
        .into_iter()
        .find(|k| *k == lower || strsim::osa_distance(&lower, k) <= 2.min(k.len() / 3 + 1))
}

/// The body of a prediction: `output`, or the structured fields, never both.
pub fn body_from_map(
    obj: &mut Map<String, Value>,
) -> Result<PredictionBody, (&'static str, String)> {
    let structured: Vec<&str> = ["answer", "trace", "evidence"]
        .into_iter()
        .filter(|k| obj.contains_key(*k))
        .collect();
    match obj.remove("output") {
        Some(Value::String(output)) => {
            if structured.is_empty() {
                Ok(PredictionBody::Output { output })
            } else {
                Err((
                    "output",
                    format!(
                        "a record has `output` or the structured fields, never both (it also has `{}`)",
                        structured.join("`, `")
                    ),
                ))
            }
        }
        Some(other) => Err((
            "output",
            format!(
                "must be a string (the raw completion), not {}",
                json_type(&other)
            ),
        )),
        None => Ok(PredictionBody::Structured {
            answer: obj.remove("answer"),
            trace: obj.remove("trace"),
            evidence: obj.remove("evidence"),
        }),
    }
}

/// The JSON type of a value, for messages.
pub fn json_type(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

/// Reads a predictions file: a JSON array (its first non-blank character is `[`) or JSON Lines.
pub fn read_predictions(file: &str, text: &str) -> Result<Vec<Record>, Vec<FieldError>> {
    let mut errors = Vec::new();
    let mut records = Vec::new();
    let mut take = |v: Value, line: usize, errors: &mut Vec<FieldError>| match record_from_value(
        v, file, line,
    ) {
        Ok(prediction) => records.push(Record { line, prediction }),
        Err(e) => errors.extend(e),
    };
    if text.trim_start().starts_with('[') {
        match parse_json(text) {
            Err(e) => return Err(vec![e.on_line(file, 1)]),
            Ok(Value::Array(values)) => {
                let lines = lines_of(text, &array_element_offsets(text));
                for (i, v) in values.into_iter().enumerate() {
                    let line = lines.get(i).copied().unwrap_or(1);
                    take(v, line, &mut errors);
                }
            }
            Ok(_) => {
                return Err(vec![FieldError::new(
                    file,
                    1,
                    RECORD,
                    "must be a JSON array",
                )]);
            }
        }
    } else {
        for (line, raw) in json_lines(text) {
            match parse_json(raw) {
                Ok(v) => take(v, line, &mut errors),
                Err(e) => errors.push(e.on_line(file, line)),
            }
        }
    }
    if errors.is_empty() {
        Ok(records)
    } else {
        Err(errors)
    }
}

/// Checks the records against the split: every item known, of this split, and predicted once.
/// Returns, for every item of the set, the position of its record (if any).
pub fn match_records(
    file: &str,
    records: &[Record],
    set: &ScoringSet,
    split: Split,
) -> Result<HashMap<usize, usize>, Vec<FieldError>> {
    let mut errors = Vec::new();
    let mut by_item: HashMap<usize, usize> = HashMap::new();
    for (r, rec) in records.iter().enumerate() {
        let id = &rec.prediction.item;
        let err = |msg: String| FieldError::new(file, rec.line, "item", msg);
        match set.position(id) {
            None => errors.push(err(format!("`{id}` is not an item of this benchmark"))),
            Some(pos) if set.items[pos].split != split => errors.push(err(format!(
                "`{id}` is an item of split `{}`, not of `{split}`",
                set.items[pos].split
            ))),
            Some(pos) => {
                if let Some(&first) = by_item.get(&pos) {
                    errors.push(err(format!(
                        "`{id}` was already predicted on line {}",
                        records[first].line
                    )));
                } else {
                    by_item.insert(pos, r);
                }
            }
        }
    }
    if errors.is_empty() {
        Ok(by_item)
    } else {
        Err(errors)
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn array_records_are_given_their_lines_in_one_pass() {
        let text = "[\n{\"item\": \"a\"},\n\n  {\"item\": \"b\"}, {\"item\": \"c\"}\n]";
        let lines: Vec<usize> = read_predictions("p.json", text)
            .unwrap()
            .iter()
            .map(|r| r.line)
            .collect();
        assert_eq!(lines, [2, 4, 4]);
        assert_eq!(super::lines_of("a\nb\nc", &[0, 2, 4, 99]), [1, 2, 3, 3]);
    }

    use super::*;

    #[test]
    fn array_files_name_the_line_of_each_record() {
        let text = "[\n {\"item\": \"a\", \"output\": \"[x, {y}]\"},\n\n {\"item\": \"b\", \"output\": 3}\n]";
        let errors = read_predictions("p.json", text).unwrap_err();
        assert_eq!(errors.len(), 1);
        assert_eq!(
            errors[0].to_string(),
            "p.json:4: output: must be a string (the raw completion), not a number"
        );
    }

    #[test]
    fn output_and_structured_fields_never_together() {
        let errors = read_predictions(
            "p.jsonl",
            "{\"item\": \"a\", \"output\": \"A\", \"answer\": \"A\"}\n",
        )
        .unwrap_err();
        assert_eq!(errors[0].field, "output");
        let ok = read_predictions("p.jsonl", "\u{a0}\n{\"item\": \"a\"}\n").unwrap();
        assert_eq!(ok[0].line, 2);
        assert_eq!(ok[0].prediction.body, PredictionBody::empty());
    }
    #[test]
    fn unknown_keys_are_errors_with_a_hint() {
        let v = serde_json::json!({"item": "x", "anwser": "A", "meta": {"run": 3}});
        let errors = record_from_value(v, "p.jsonl", 4).unwrap_err();
        assert_eq!(errors.len(), 1);
        assert_eq!(errors[0].field, "anwser");
        assert!(
            errors[0].message.contains("did you mean `answer`"),
            "{}",
            errors[0].message
        );
        let v = serde_json::json!({"item": "x", "completion": "<answer>A</answer>"});
        let errors = record_from_value(v, "p.jsonl", 1).unwrap_err();
        assert!(errors[0].message.contains("`output`"));
        let v = serde_json::json!({"item": "x", "output": "A", "meta": [1, 2]});
        assert!(
            record_from_value(v, "p.jsonl", 1).is_ok(),
            "meta is kept and ignored"
        );
        assert_eq!(closest_key("zzz"), None);
        assert_eq!(closest_key("Items"), Some("item"));
    }

    #[test]
    fn strict_json_in_lines() {
        let errors = read_predictions("p.jsonl", "{\"item\": \"a\", \"answer\": NaN}\n\u{1c}\n")
            .unwrap_err();
        assert_eq!(errors.len(), 2);
        assert_eq!(errors[1].line, 2);
    }
}
