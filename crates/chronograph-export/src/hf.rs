//! The `hf` form (docs/research.md § Hugging Face datasets): a bundle as a Hugging Face
//! `datasets` folder that `datasets.load_dataset(path)` reads offline, and back.
//!
//! ```text
//! README.md                      the dataset card: YAML `configs` (items, the default, and
//!                                samples, one parquet file per split) and the counts per cell
//! benchmark.json                 the bundle's header, as the bundle has it
//! data/items/{split}.parquet     one row per item, in the bundle's order (`position`)
//! data/samples/{split}.parquet   one row per sample
//! media/...                      the files the rows name (paths relative to the folder)
//! ```
//!
//! Eval rows carry no truth unless the export is the publisher's own copy (`eval_truth`):
//! no `answer`, `target` or `reference`, no sample `graph`, `video` or `frames`, and their
//! media under `media/eval/` by the names the server serves them under (the content's
//! digest), never the bundle's paths, which can tell a frame's sample, order and time.
//! Reading the form back gives the bundle's three files as text, for the validator, so a
//! bundle in this form imports exactly as one in the plain form.

use crate::table::{self, Column, Kind, col};
use crate::{error, media_plan};
use chronograph_core::bundle::{Bundle, BundleError, FieldError, RawBundle, list_media};
use chronograph_core::domain::{
    BenchItem, BenchmarkInfo, Cell, Item, ItemInput, Sample, SampleMedia, Split,
};
use chronograph_core::protocol::{Dims, Style};
use serde_json::{Map, Value, json};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The columns of `data/items/{split}.parquet`.
pub const ITEM_COLUMNS: &[Column] = &[
    col("position", Kind::Int, true),
    col("id", Kind::Str, true),
    col("sample", Kind::Str, true),
    col("split", Kind::Str, true),
    col("setting", Kind::Str, true),
    col("category", Kind::Str, true),
    col("domain", Kind::Str, true),
    col("horizon", Kind::Str, true),
    col("template", Kind::Str, true),
    col("question", Kind::Str, true),
    col("choices", Kind::StrList, false),
    col("answer", Kind::Str, false),
    col("target", Kind::Str, false),
    col("dims", Kind::Int, false),
    col("image", Kind::Str, false),
    col("image_size", Kind::IntList, false),
    col("frames", Kind::StrList, true),
    col("goal", Kind::Str, false),
    col("fps", Kind::Float, false),
    col("reference", Kind::Str, false),
    col("prompt_direct", Kind::Str, true),
    col("prompt_think", Kind::Str, true),
    col("prompt_graph", Kind::Str, true),
    col("prompt_blind", Kind::Str, true),
];

/// The columns of `data/samples/{split}.parquet`.
pub const SAMPLE_COLUMNS: &[Column] = &[
    col("position", Kind::Int, true),
    col("id", Kind::Str, true),
    col("split", Kind::Str, true),
    col("source", Kind::Str, true),
    col("domain", Kind::Str, true),
    col("scene", Kind::Str, true),
    col("goal", Kind::Str, true),
    col("horizon", Kind::Str, true),
    col("has_media", Kind::Int, true),
    col("video", Kind::Str, false),
    col("fps", Kind::Float, false),
    col("frames", Kind::StrList, true),
    col("graph", Kind::Str, false),
];

/// What an export wrote.
#[derive(Debug, Default)]
pub struct Summary {
    pub items: BTreeMap<Split, usize>,
    pub samples: BTreeMap<Split, usize>,
    /// Distinct files written.
    pub media: usize,
    /// Bundle files named by both an eval row and an open row (`MediaPlan::shared_with_eval`).
    pub shared_with_eval: usize,
}

fn to_json<T: serde::Serialize>(value: &T) -> Value {
    serde_json::to_value(value).expect("records serialize")
}

fn text_json<T: serde::Serialize>(value: &T) -> Value {
    Value::String(serde_json::to_string(value).expect("records serialize"))
}

fn item_row(
    position: usize,
    b: &BenchItem,
    fps: Option<f64>,
    open: bool,
    path_of: &dyn Fn(&str) -> String,
) -> Vec<Value> {
    let item = &b.item;
    // Every field named, so that a new one breaks the build until the form carries it.
    let Item {
        id,
        sample,
        setting,
        category,
        template,
        question,
        choices,
        answer,
        target,
        input:
            ItemInput {
                image,
                image_size,
                frames,
                goal,
            },
        reference,
    } = item;
    let dims = target.as_ref().map(Dims::of);
    let prompt = |style| crate::prompt(b, fps, style).text;
    let or_null = |keep: bool, v: Value| if keep { v } else { Value::Null };
    vec![
        json!(position),
        json!(id),
        json!(sample),
        json!(b.split),
        json!(setting),
        json!(category),
        json!(b.domain),
        json!(b.horizon),
        json!(template),
        json!(question),
        choices.as_ref().map_or(Value::Null, to_json),
        or_null(open, answer.map_or(Value::Null, |a| json!(a))),
        or_null(open, target.as_ref().map_or(Value::Null, text_json)),
        dims.map_or(Value::Null, |d| {
            json!(match d {
                Dims::Two => 2,
                Dims::Three => 3,
            })
        }),
        image.as_deref().map_or(Value::Null, |p| json!(path_of(p))),
        image_size.map_or(Value::Null, |s| json!(s)),
        Value::Array(frames.iter().map(|p| json!(path_of(p))).collect()),
        goal.as_ref().map_or(Value::Null, |g| json!(g)),
        fps.map_or(Value::Null, |f| json!(f)),
        or_null(open, reference.as_ref().map_or(Value::Null, text_json)),
        json!(prompt(Style::Direct)),
        json!(prompt(Style::Think)),
        json!(prompt(Style::Graph)),
        json!(prompt(Style::Blind)),
    ]
}

fn sample_row(
    position: usize,
    s: &Sample,
    open: bool,
    path_of: &dyn Fn(&str) -> String,
) -> Vec<Value> {
    let Sample {
        id,
        split,
        source,
        domain,
        scene,
        goal,
        horizon,
        media,
        graph,
    } = s;
    let (video, fps, frames) = match media {
        Some(SampleMedia { video, fps, frames }) => (video.as_deref(), *fps, &frames[..]),
        None => (None, None, &[][..]),
    };
    vec![
        json!(position),
        json!(id),
        json!(split),
        json!(source),
        json!(domain),
        json!(scene),
        // A public eval sample keeps only what the server shows of it: its goal can say what
        // an understanding item asks, its media show what happens next (an item's own `goal`
        // and `fps` columns carry what the protocol shows).
        if open { json!(goal) } else { json!("") },
        json!(horizon),
        json!(i64::from(open && media.is_some())),
        match video {
            Some(v) if open => json!(path_of(v)),
            _ => Value::Null,
        },
        if open {
            fps.map_or(Value::Null, |f| json!(f))
        } else {
            Value::Null
        },
        if open {
            Value::Array(frames.iter().map(|p| json!(path_of(p))).collect())
        } else {
            json!([])
        },
        if open {
            graph.as_ref().map_or(Value::Null, text_json)
        } else {
            Value::Null
        },
    ]
}

/// The dataset card: YAML metadata that `datasets` reads (its configs and their files), and
/// what a person reading it on the Hub needs: the counts per cell and what eval rows hold.
fn card(bundle: &Bundle, summary: &Summary, eval_truth: bool) -> String {
    let info = &bundle.info;
    let mut md = card_yaml(info, summary);
    md.push_str(&format!("# {} {}\n\n", info.name, info.version));
    if !info.description.trim().is_empty() {
        md.push_str(info.description.trim());
        md.push_str("\n\n");
    }
    md.push_str(&format!(
        "Exported by `chronograph export --format hf` from the benchmark `{}` version `{}` \
         (metrics `{}`). `datasets.load_dataset(\"PATH\")` reads the items; \
         `load_dataset(\"PATH\", \"samples\")` the samples. Media paths are relative to this folder. \
         `prompt_direct`, `prompt_think`, `prompt_graph` and `prompt_blind` are the server's \
         prompts (points asked for in norm01; `blind` is shown no media).\n\n",
        info.id, info.version, info.metrics
    ));
    if eval_truth {
        md.push_str(
            "**This copy holds the eval split's ground truth.** It is the publisher's own copy, \
             which `chronograph import` reads; do not publish it.\n\n",
        );
    } else {
        md.push_str(
            "Eval rows hold no ground truth (no `answer`, `target` or `reference`; eval samples \
             no `graph`, `video` or `frames`): score eval predictions with the benchmark's \
             server. Their media are named by their content.\n\n",
        );
    }
    md.push_str(&cell_table(bundle, summary));
    md.push_str(&format!(
        "\n{} samples, {} items, {} media files.\n",
        summary.samples.values().sum::<usize>(),
        summary.items.values().sum::<usize>(),
        summary.media
    ));
    md
}

/// The card's YAML front matter: the pretty name and each config's files per split.
fn card_yaml(info: &BenchmarkInfo, summary: &Summary) -> String {
    let mut yaml = String::new();
    yaml.push_str("---\n");
    yaml.push_str(&format!(
        "pretty_name: {}\n",
        serde_json::to_string(&info.name).expect("a string")
    ));
    yaml.push_str("configs:\n");
    for (config, counts, default) in [
        ("items", &summary.items, true),
        ("samples", &summary.samples, false),
    ] {
        yaml.push_str(&format!("- config_name: {config}\n"));
        if default {
            yaml.push_str("  default: true\n");
        }
        yaml.push_str("  data_files:\n");
        for split in counts.keys() {
            yaml.push_str(&format!(
                "  - split: {split}\n    path: data/{config}/{split}.parquet\n"
            ));
        }
    }
    yaml.push_str("---\n\n");
    yaml
}

/// The card's table of items per cell and split.
fn cell_table(bundle: &Bundle, summary: &Summary) -> String {
    let mut md = String::new();
    md.push_str("## Items per cell\n\n| cell | label |");
    let splits: Vec<Split> = summary.items.keys().copied().collect();
    for s in &splits {
        md.push_str(&format!(" {s} |"));
    }
    md.push_str("\n|---|---|");
    for _ in &splits {
        md.push_str("---:|");
    }
    md.push('\n');
    for cell in Cell::all() {
        md.push_str(&format!("| {cell} | {} |", cell.label()));
        for s in &splits {
            let n = bundle
                .items
                .iter()
                .filter(|b| {
                    b.split == *s
                        && b.item.setting == cell.setting
                        && b.item.category == cell.category
                })
                .count();
            md.push_str(&format!(" {n} |"));
        }
        md.push('\n');
    }
    md
}

/// Writes `bundle` (read from `source`) in the `hf` form into the new folder `out`.
pub fn write(
    source: &Path,
    bundle: &Bundle,
    out: &Path,
    eval_truth: bool,
) -> Result<Summary, BundleError> {
    let staged = crate::begin(source, out)?;
    let summary = write_into(source, bundle, staged.path(), eval_truth)?;
    staged.finish()?;
    Ok(summary)
}

/// `write`, into a folder already made (the staging folder of `write`, or of another form
/// built on this one).
pub(crate) fn write_into(
    source: &Path,
    bundle: &Bundle,
    dir: &Path,
    eval_truth: bool,
) -> Result<Summary, BundleError> {
    let plan = media_plan(source, bundle, eval_truth)?;
    let fps = bundle.frame_rates();
    let mut summary = Summary::default();
    let mut item_rows: BTreeMap<Split, Vec<Vec<Value>>> = BTreeMap::new();
    for (position, b) in bundle.items.iter().enumerate() {
        let open = b.split != Split::Eval || eval_truth;
        let path_of = |p: &str| plan.path_of(b.split, p);
        let row = item_row(
            position,
            b,
            fps.get(b.item.sample.as_str()).copied(),
            open,
            &path_of,
        );
        item_rows.entry(b.split).or_default().push(row);
    }
    let mut sample_rows: BTreeMap<Split, Vec<Vec<Value>>> = BTreeMap::new();
    for (position, s) in bundle.samples.iter().enumerate() {
        let open = s.split != Split::Eval || eval_truth;
        let path_of = |p: &str| plan.path_of(s.split, p);
        sample_rows
            .entry(s.split)
            .or_default()
            .push(sample_row(position, s, open, &path_of));
    }
    for (config, rows, columns, counts) in [
        ("items", &item_rows, ITEM_COLUMNS, &mut summary.items),
        (
            "samples",
            &sample_rows,
            SAMPLE_COLUMNS,
            &mut summary.samples,
        ),
    ] {
        let folder = dir.join("data").join(config);
        std::fs::create_dir_all(&folder).map_err(|e| BundleError::write(&folder, e))?;
        for (split, rows) in rows {
            let path = folder.join(format!("{split}.parquet"));
            table::write(&path, columns, rows)
                .map_err(|e| BundleError::write(&path, std::io::Error::other(e)))?;
            counts.insert(*split, rows.len());
        }
    }
    summary.media = plan.copy(source, bundle, dir)?;
    summary.shared_with_eval = plan.shared_with_eval();
    let header = dir.join("benchmark.json");
    let mut text = serde_json::to_string_pretty(&bundle.info).expect("the header serializes");
    text.push('\n');
    std::fs::write(&header, text).map_err(|e| BundleError::write(&header, e))?;
    let readme = dir.join("README.md");
    std::fs::write(&readme, card(bundle, &summary, eval_truth))
        .map_err(|e| BundleError::write(&readme, e))?;
    Ok(summary)
}

/// Whether `path` is a folder in the `hf` form (rather than a plain bundle).
pub fn is_hf(path: &Path) -> bool {
    path.is_dir() && !path.join("items.jsonl").exists() && path.join("data").join("items").is_dir()
}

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
fn rows(root: &Path, config: &str) -> Result<Vec<Row>, BundleError> {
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
