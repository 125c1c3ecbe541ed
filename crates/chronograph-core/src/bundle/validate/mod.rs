//! The rules of docs/data.md § A benchmark bundle for bundle records: strict JSON lines, unique
//! ids, existing samples, the vocabularies, four choices and a letter or a well-formed target,
//! media paths inside the bundle, and reference traces well-formed down to every string's `key`.

mod fields;
mod records;
mod rules;
use super::{Bundle, RawBundle};
use crate::domain::{BenchItem, BenchmarkInfo, Item, Sample};
use crate::json::{JsonError, RECORD, parse_json};
use records::{KeyedMemo, records};
use std::collections::{HashMap, HashSet};
use std::fmt;

/// One invalid field: `file:line: field: what is wrong`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FieldError {
    pub file: String,
    pub line: usize,
    pub field: String,
    pub message: String,
}

impl FieldError {
    pub fn new(
        file: impl Into<String>,
        line: usize,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        FieldError {
            file: file.into(),
            line,
            field: field.into(),
            message: message.into(),
        }
    }
}

impl fmt::Display for FieldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // Line 0: a record named by its id rather than a line of a file.
        if self.line == 0 {
            return write!(f, "{}: {}: {}", self.file, self.field, self.message);
        }
        write!(
            f,
            "{}:{}: {}: {}",
            self.file, self.line, self.field, self.message
        )
    }
}

impl JsonError {
    /// The error of a one-line record on line `line` of its file.
    pub fn on_line(&self, file: &str, line: usize) -> FieldError {
        FieldError::new(
            file,
            line + self.line.saturating_sub(1),
            RECORD,
            format!("not valid JSON: {} (column {})", self.message, self.column),
        )
    }
}

/// Collects the errors of one record.
struct Check<'e> {
    file: &'static str,
    line: usize,
    errors: &'e mut Vec<FieldError>,
    /// The strings of this run already found to have a scoring key: a sample's questions
    /// repeat its trace, and tokenizing is most of what checking a trace costs.
    keyed: &'e mut KeyedMemo,
}

fn join(path: &str, name: &str) -> String {
    if path.is_empty() {
        name.to_string()
    } else {
        format!("{path}.{name}")
    }
}

impl Check<'_> {}

/// The longest benchmark id or version.
pub const MAX_SEGMENT: usize = 64;

/// A benchmark id or version: 1 to 64 of `A-Z a-z 0-9 . _ -`, not `.` or `..`, so that it is
/// one path segment under `media.root`, one URL segment, and never holds the `@` and `/` that
/// `id@version/item` labels are split at.
pub fn check_segment(text: &str) -> Result<(), String> {
    let ok = (1..=MAX_SEGMENT).contains(&text.len())
        && text
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'_' | b'-'))
        && text != "."
        && text != "..";
    if ok {
        Ok(())
    } else {
        Err(format!(
            "must be 1 to {MAX_SEGMENT} of `A-Z a-z 0-9 . _ -`, not `.` or `..` (it names a \
             folder and is part of URLs)"
        ))
    }
}

/// Why a media path is not inside the bundle, if it is not.
pub fn check_media_path(p: &str) -> Result<(), String> {
    if p.is_empty() {
        return Err("must not be empty".into());
    }
    if p.starts_with('/') || p.contains('\\') || p.contains(':') || p.contains('\0') {
        return Err(format!("`{p}` must be a relative path with `/` separators"));
    }
    if p.split('/')
        .any(|part| part.is_empty() || part == "." || part == "..")
    {
        return Err(format!(
            "`{p}` must stay inside the bundle (no empty, `.` or `..` parts)"
        ));
    }
    Ok(())
}

/// Validates a whole bundle: every error of every file, or the typed bundle.
pub fn validate(raw: RawBundle) -> Result<Bundle, Vec<FieldError>> {
    let mut errors = Vec::new();
    let info = benchmark_info(&raw.benchmark, &mut errors);
    let (samples, refused_samples): (Vec<(usize, Sample)>, _) =
        records("samples.jsonl", &raw.samples, &mut errors, |c, v| {
            c.sample(v)
        });
    let sample_lines = sample_lines(&samples, &mut errors);
    let (items, _): (Vec<(usize, Item)>, _) =
        records("items.jsonl", &raw.items, &mut errors, |c, v| c.item(v));
    let no_items = items.is_empty();
    let bench_items = bench_items(items, &sample_lines, &refused_samples, &mut errors);
    if no_items && errors.is_empty() {
        errors.push(FieldError::new(
            "items.jsonl",
            1,
            RECORD,
            "the bundle holds no items",
        ));
    }

    errors.sort_by_key(|e| {
        let order = ["benchmark.json", "samples.jsonl", "items.jsonl"]
            .iter()
            .position(|f| *f == e.file)
            .unwrap_or(3);
        (order, e.line)
    });
    match info {
        Some(info) if errors.is_empty() => Ok(Bundle {
            info,
            samples: samples.into_iter().map(|(_, s)| s).collect(),
            items: bench_items,
            media: raw.media,
            root: raw.root,
        }),
        _ => Err(errors),
    }
}

/// benchmark.json, checked field by field and then typed; `None` when it has errors.
fn benchmark_info(text: &str, errors: &mut Vec<FieldError>) -> Option<BenchmarkInfo> {
    let v = match parse_json(text) {
        Err(e) => {
            errors.push(e.on_line("benchmark.json", 1));
            return None;
        }
        Ok(v) => v,
    };
    let before = errors.len();
    Check {
        file: "benchmark.json",
        line: 1,
        errors: &mut *errors,
        keyed: &mut KeyedMemo::default(),
    }
    .benchmark(&v);
    if errors.len() != before {
        return None;
    }
    serde_json::from_value::<BenchmarkInfo>(v)
        .map_err(|e| errors.push(FieldError::new("benchmark.json", 1, RECORD, e.to_string())))
        .ok()
}

/// The line of each sample id, with the sample; a repeated id is an error.
fn sample_lines<'s>(
    samples: &'s [(usize, Sample)],
    errors: &mut Vec<FieldError>,
) -> HashMap<&'s str, (usize, &'s Sample)> {
    let mut sample_lines: HashMap<&str, (usize, &Sample)> = HashMap::new();
    for (line, s) in samples {
        if let Some((first, _)) = sample_lines.get(s.id.as_str()) {
            errors.push(FieldError::new(
                "samples.jsonl",
                *line,
                "id",
                format!("`{}` was already used on line {first}", s.id),
            ));
        } else {
            sample_lines.insert(&s.id, (*line, s));
        }
    }
    sample_lines
}

/// The items with their sample's split, domain and horizon; a repeated id or an unknown
/// sample is an error (unless that sample was refused: its own errors are listed).
fn bench_items(
    items: Vec<(usize, Item)>,
    sample_lines: &HashMap<&str, (usize, &Sample)>,
    refused_samples: &HashSet<String>,
    errors: &mut Vec<FieldError>,
) -> Vec<BenchItem> {
    // Decided on borrowed ids first, so that the items are then moved, not cloned.
    let mut item_lines: HashMap<&str, usize> = HashMap::with_capacity(items.len());
    let mut kept = Vec::with_capacity(items.len());
    for (line, item) in &items {
        if let Some(first) = item_lines.get(item.id.as_str()) {
            errors.push(FieldError::new(
                "items.jsonl",
                *line,
                "id",
                format!("`{}` was already used on line {first}", item.id),
            ));
            kept.push(None);
            continue;
        }
        item_lines.insert(&item.id, *line);
        match sample_lines.get(item.sample.as_str()) {
            // The sample's own errors are already listed.
            None if refused_samples.contains(&item.sample) => kept.push(None),
            None => {
                errors.push(FieldError::new(
                    "items.jsonl",
                    *line,
                    "sample",
                    format!("`{}` is not a sample of samples.jsonl", item.sample),
                ));
                kept.push(None);
            }
            Some((_, s)) => kept.push(Some((s.split, s.domain, s.horizon))),
        }
    }
    drop(item_lines);
    items
        .into_iter()
        .zip(kept)
        .filter_map(|((_, item), sample)| {
            let (split, domain, horizon) = sample?;
            Some(BenchItem {
                item,
                split,
                domain,
                horizon,
            })
        })
        .collect()
}
