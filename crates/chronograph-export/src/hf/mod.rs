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

mod card;
mod read;
mod row;
use crate::media_plan;
use crate::table::{self, Column, Kind, col};
use card::card;
use chronograph_core::bundle::{Bundle, BundleError};
use chronograph_core::domain::Split;
pub use read::{Origins, read_mapped, read_records};
use row::{item_row, sample_row};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;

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
