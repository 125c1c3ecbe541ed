//! Reading an `hf` folder back: the parquet files of each table, their rows turned into bundle
//! records again, and where each record came from.

use crate::{error, table};
use chronograph_core::bundle::{BundleError, FieldError, RawBundle, list_media};
use serde_json::{Map, Value, json};
use std::path::{Path, PathBuf};

/// The parquet files of one table, by name; hidden files (`.old.parquet`) are not read.
fn table_files(root: &Path, config: &str) -> Result<Vec<PathBuf>, BundleError> {
    let folder = root.join("data").join(config);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&folder)
        .map_err(|e| error(&folder, e))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "parquet"))
        .filter(|p| {
            !p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with('.'))
        })
        .collect();
    files.sort();
    Ok(files)
}

/// A row of a table read back, with where it came from (`data/items/rl.parquet row 7`).
type Row = (String, Map<String, Value>);

/// The rows of a table, ordered by `position`, which must number them 0 to N − 1, each once.
pub(super) fn rows(root: &Path, config: &str) -> Result<Vec<Row>, BundleError> {
    let mut all = Vec::new();
    for file in table_files(root, config)? {
        let shown = file
            .strip_prefix(root)
            .unwrap_or(&file)
            .display()
            .to_string();
        let rows = table::read(&file).map_err(|e| error(&file, e))?;
        for (i, row) in rows.into_iter().enumerate() {
            all.push((format!("{shown} row {i}"), row));
        }
    }
    let n = all.len();
    let mut seen: Vec<Option<&str>> = vec![None; n];
    for (at, row) in &all {
        let refused = |message: String| BundleError::Read {
            path: PathBuf::from(at),
            message,
        };
        let p = row
            .get("position")
            .and_then(Value::as_u64)
            .ok_or_else(|| refused("column `position`: missing or not an integer from 0".into()))?;
        let slot = usize::try_from(p).ok().filter(|&p| p < n).ok_or_else(|| {
            refused(format!(
                "column `position`: {p} is not below the {n} rows of `{config}`"
            ))
        })?;
        if let Some(other) = seen[slot] {
            return Err(refused(format!(
                "column `position`: {p} is also the position of {other}"
            )));
        }
        seen[slot] = Some(at);
    }
    let position = |row: &Map<String, Value>| row.get("position").and_then(Value::as_u64);
    all.sort_by_key(|(_, row)| position(row));
    Ok(all)
}

/// A column that holds JSON text (`target`, `reference`, `graph`), parsed.
fn take_json(row: &Map<String, Value>, key: &str, at: &str) -> Result<Option<Value>, BundleError> {
    match row.get(key) {
        None | Some(Value::Null) => Ok(None),
        Some(Value::String(text)) => {
            serde_json::from_str(text)
                .map(Some)
                .map_err(|e| BundleError::Read {
                    path: PathBuf::from(at),
                    message: format!("column `{key}` is not JSON: {e}"),
                })
        }
        Some(other) => Ok(Some(other.clone())),
    }
}

fn put(obj: &mut Map<String, Value>, key: &str, value: Option<Value>) {
    if let Some(v) = value.filter(|v| !v.is_null()) {
        obj.insert(key.to_string(), v);
    }
}

fn item_record(row: &Map<String, Value>, at: &str) -> Result<Value, BundleError> {
    let mut obj = Map::new();
    for key in [
        "id", "sample", "setting", "category", "template", "question",
    ] {
        put(&mut obj, key, row.get(key).cloned());
    }
    put(&mut obj, "choices", row.get("choices").cloned());
    put(&mut obj, "answer", row.get("answer").cloned());
    put(&mut obj, "target", take_json(row, "target", at)?);
    let mut input = Map::new();
    put(&mut input, "image", row.get("image").cloned());
    put(&mut input, "image_size", row.get("image_size").cloned());
    input.insert(
        "frames".into(),
        row.get("frames").cloned().unwrap_or_else(|| json!([])),
    );
    put(&mut input, "goal", row.get("goal").cloned());
    obj.insert("input".into(), Value::Object(input));
    put(&mut obj, "reference", take_json(row, "reference", at)?);
    Ok(Value::Object(obj))
}

fn sample_record(row: &Map<String, Value>, at: &str) -> Result<Value, BundleError> {
    let mut obj = Map::new();
    for key in [
        "id", "split", "source", "domain", "scene", "goal", "horizon",
    ] {
        put(&mut obj, key, row.get(key).cloned());
    }
    let has_media = match row.get("has_media") {
        None | Some(Value::Null) => false,
        Some(v) => match v.as_i64() {
            Some(0) => false,
            Some(1) => true,
            _ => {
                return Err(BundleError::Read {
                    path: PathBuf::from(at),
                    message: format!("column `has_media`: {v} is neither 0 nor 1"),
                });
            }
        },
    };
    if has_media {
        let mut media = Map::new();
        put(&mut media, "video", row.get("video").cloned());
        put(&mut media, "fps", row.get("fps").cloned());
        media.insert(
            "frames".into(),
            row.get("frames").cloned().unwrap_or_else(|| json!([])),
        );
        obj.insert("media".into(), Value::Object(media));
    }
    put(&mut obj, "graph", take_json(row, "graph", at)?);
    Ok(Value::Object(obj))
}

/// Where each line of the bundle files rebuilt by `read_mapped` came from, so that an error
/// names the parquet file and row instead of a file that is not there.
#[derive(Debug, Default)]
pub struct Origins {
    pub samples: Vec<String>,
    pub items: Vec<String>,
    /// Eval items with neither an answer nor a target: a public export's.
    pub eval_without_truth: usize,
    /// The row of the first of them.
    pub first_without_truth: Option<String>,
    /// Eval items in all.
    pub eval_items: usize,
}

impl Origins {
    /// `error` with its `items.jsonl:N` or `samples.jsonl:N` named as the row it came from.
    pub fn locate(&self, mut e: FieldError) -> FieldError {
        let lines = match e.file.as_str() {
            "items.jsonl" => &self.items,
            "samples.jsonl" => &self.samples,
            _ => return e,
        };
        if let Some(at) = e.line.checked_sub(1).and_then(|i| lines.get(i)) {
            e.file = at.clone();
            e.line = 0;
        }
        e
    }
}

/// `read`, with where each rebuilt line came from. A folder whose eval rows carry no truth
/// (the public form) is refused at once, with what to import instead.
pub fn read_mapped(root: &Path) -> Result<(RawBundle, Origins), BundleError> {
    let (raw, origins) = read_records(root)?;
    // Refused, not unreadable (exit status 2, as any invalid bundle): the folder is read, and
    // what it lacks is a field of its eval rows. Only a folder none of whose eval rows has
    // its truth is the public form; one with some rows missing theirs (a damaged or edited
    // copy) is validated as any bundle, which names every such row and every other error.
    if let Some(at) = origins
        .first_without_truth
        .as_ref()
        .filter(|_| origins.eval_without_truth == origins.eval_items)
    {
        return Err(BundleError::Invalid(vec![FieldError::new(
            at.clone(),
            0,
            "answer",
            format!(
                "{} is a public hf export: {}, so it is no benchmark to import or score; use \
                 the publisher's copy (`chronograph export --format hf --eval-truth`)",
                root.display(),
                match origins.eval_without_truth {
                    1 => "its eval row carries no truth (no answer or target)".to_string(),
                    n => format!("none of its {n} eval rows carries truth (no answer or target)"),
                }
            ),
        )]));
    }
    Ok((raw, origins))
}

/// The records of a folder in the `hf` form, public or not, as the bundle's files (for a
/// reader that inspects them; `read_mapped` is what imports).
pub fn read_records(root: &Path) -> Result<(RawBundle, Origins), BundleError> {
    let header = root.join("benchmark.json");
    let benchmark = std::fs::read_to_string(&header).map_err(|e| error(&header, e))?;
    let mut origins = Origins::default();
    let mut samples = String::new();
    for (at, row) in rows(root, "samples")? {
        samples.push_str(&sample_record(&row, &at)?.to_string());
        samples.push('\n');
        origins.samples.push(at);
    }
    let mut items = String::new();
    for (at, row) in rows(root, "items")? {
        let record = item_record(&row, &at)?;
        let eval = row.get("split").and_then(Value::as_str) == Some("eval");
        origins.eval_items += usize::from(eval);
        if eval && record.get("answer").is_none() && record.get("target").is_none() {
            origins.eval_without_truth += 1;
            origins
                .first_without_truth
                .get_or_insert_with(|| at.clone());
        }
        items.push_str(&record.to_string());
        items.push('\n');
        origins.items.push(at);
    }
    let raw = RawBundle {
        benchmark,
        samples,
        items,
        media: list_media(root)?,
        root: Some(root.to_path_buf()),
    };
    Ok((raw, origins))
}
