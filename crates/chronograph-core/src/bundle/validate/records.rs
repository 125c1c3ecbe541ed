//! The records of one JSON Lines file, each parsed, checked and typed on its own: the lines
//! are spread over the rayon pool (a bundle's items are most of what loading it costs), and
//! what each came to is put back in file order, so that the errors are those, and in the
//! order, of reading the file line by line.

use super::{Check, FieldError};
use crate::json::{RECORD, json_lines, parse_json};
use rayon::prelude::*;
use rustc_hash::FxHashSet;
use serde::de::DeserializeOwned;
use serde_json::Value;
use std::collections::HashSet;

/// Strings known to have a non-empty scoring key (`Check::keyed`), one set per rayon job.
pub(super) type KeyedMemo = FxHashSet<Box<str>>;

/// Lines per rayon job at least: each job starts with an empty `KeyedMemo`, and a sample's
/// questions, which repeat its trace, are on neighbouring lines.
const MIN_LINES: usize = 64;

/// What one line came to: its errors, or its typed record; and the id of a record refused.
struct Line<T> {
    errors: Vec<FieldError>,
    record: Option<(usize, T)>,
    refused: Option<String>,
}

/// Parses and checks every record of one JSON Lines file, then converts the valid ones.
/// Also returns the ids of the records that were refused, so that references to them are not
/// reported a second time.
pub(super) fn records<T: DeserializeOwned + Send>(
    file: &'static str,
    text: &str,
    errors: &mut Vec<FieldError>,
    check: impl Fn(&mut Check<'_>, &Value) + Sync,
) -> (Vec<(usize, T)>, HashSet<String>) {
    let lines: Vec<(usize, &str)> = json_lines(text).collect();
    let outcomes: Vec<Line<T>> = lines
        .par_iter()
        .with_min_len(MIN_LINES)
        .map_init(KeyedMemo::default, |keyed, &(line, raw)| {
            one(file, line, raw, keyed, &check)
        })
        .collect();
    let mut out = Vec::with_capacity(outcomes.len());
    let mut refused = HashSet::new();
    for o in outcomes {
        errors.extend(o.errors);
        out.extend(o.record);
        refused.extend(o.refused);
    }
    (out, refused)
}

/// One line: parsed, checked, and typed when its checks pass.
fn one<T: DeserializeOwned>(
    file: &'static str,
    line: usize,
    raw: &str,
    keyed: &mut KeyedMemo,
    check: &impl Fn(&mut Check<'_>, &Value),
) -> Line<T> {
    let mut errors = Vec::new();
    let value = match parse_json(raw) {
        Ok(v) => v,
        Err(e) => {
            errors.push(e.on_line(file, line));
            return Line {
                errors,
                record: None,
                refused: None,
            };
        }
    };
    check(
        &mut Check {
            file,
            line,
            errors: &mut errors,
            keyed,
        },
        &value,
    );
    if !errors.is_empty() {
        let refused = value.get("id").and_then(Value::as_str).map(str::to_string);
        return Line {
            errors,
            record: None,
            refused,
        };
    }
    let record = match serde_json::from_value::<T>(value) {
        Ok(record) => Some((line, record)),
        Err(e) => {
            errors.push(FieldError::new(file, line, RECORD, e.to_string()));
            None
        }
    };
    Line {
        errors,
        record,
        refused: None,
    }
}
