//! The `lmms-eval` form (docs/research.md § lmms-eval): the public `hf` folder with a task
//! folder inside it, `lmms_eval_tasks/`, that `lmms-eval --include_path` loads: one task per
//! split (`chronograph_sft`, `chronograph_rl`, `chronograph_eval`) over the folder's items, and
//! `utils.py`, whose `doc_to_visual` gives the protocol's media, `doc_to_text` the server's
//! prompt, and whose aggregations score the completions with chronograph (`score` for open
//! splits, `submit` to the server for eval, once per run), one metric per Table 1 cell.

use crate::bad_out;
use crate::hf::{self, Summary};
use chronograph_core::bundle::{Bundle, BundleError};
use chronograph_core::domain::Cell;
use chronograph_core::protocol::Style;
use std::path::{Path, PathBuf};

const UTILS: &str = include_str!("lmms_utils.py");

/// The folder of the task YAMLs and `utils.py`, inside the export.
pub const TASKS: &str = "lmms_eval_tasks";

/// `out` as an absolute path, for the tasks' `dataset_path` (lmms-eval resolves a relative
/// one against its working folder, not the YAML's).
fn absolute(out: &Path) -> Result<PathBuf, BundleError> {
    let out = if out.is_absolute() {
        out.to_path_buf()
    } else {
        std::env::current_dir()
            .map_err(|e| BundleError::write(out, e))?
            .join(out)
    };
    let parent = out
        .parent()
        .ok_or_else(|| bad_out(&out, "names no folder"))?;
    let name = out
        .file_name()
        .ok_or_else(|| bad_out(&out, "names no folder"))?;
    Ok(parent
        .canonicalize()
        .map_err(|e| BundleError::write(parent, e))?
        .join(name))
}

fn task_yaml(split: &str, dataset_path: &Path) -> String {
    let metrics = std::iter::once("overall".to_string())
        .chain(["understanding", "history", "static"].map(|t| format!("track.{t}")))
        .chain(Cell::all().map(|c| c.to_string()));
    let mut yaml = format!(
        "# ChronoGraphBench, the {split} split, for lmms-eval: written by\n\
         # `chronograph export --format lmms-eval` (docs/research.md § lmms-eval).\n\
         # dataset_path is where the export was written; edit it if the folder moves.\n\
         task: chronograph_{split}\n\
         dataset_path: {path}\n\
         dataset_name: items\n\
         test_split: {split}\n\
         output_type: generate_until\n\
         doc_to_visual: !function utils.doc_to_visual\n\
         doc_to_text: !function utils.doc_to_text\n\
         doc_to_target: !function utils.doc_to_target\n\
         generation_kwargs:\n  until: []\n  max_new_tokens: 4096\n  temperature: 0\n  do_sample: false\n\
         process_results: !function utils.process_results\n\
         metric_list:\n",
        path = serde_json::to_string(&dataset_path.to_string_lossy()).expect("a string"),
    );
    for metric in metrics {
        yaml.push_str(&format!(
            "  - metric: {metric}\n    aggregation: !function utils.aggregate_{}\n    higher_is_better: true\n",
            metric.replace('.', "_")
        ));
    }
    yaml.push_str("metadata:\n  version: 1\n");
    yaml
}

/// Writes `bundle` (read from `source`) in the `lmms-eval` form into the new folder `out`,
/// the prompts of `style` asked for by default.
pub fn write(
    source: &Path,
    bundle: &Bundle,
    out: &Path,
    style: Style,
) -> Result<Summary, BundleError> {
    let staged = crate::begin(source, out)?;
    let summary = hf::write_into(source, bundle, staged.path(), false)?;
    let dataset_path = absolute(out)?;
    let tasks = staged.path().join(TASKS);
    std::fs::create_dir_all(&tasks).map_err(|e| BundleError::write(&tasks, e))?;
    for split in summary.items.keys() {
        let path = tasks.join(format!("chronograph_{split}.yaml"));
        std::fs::write(&path, task_yaml(split.as_str(), &dataset_path))
            .map_err(|e| BundleError::write(&path, e))?;
    }
    let cells: Vec<String> = Cell::all().map(|c| format!("\"{c}\"")).collect();
    let utils = UTILS
        .replace("@STYLE@", style.as_str())
        .replace("@CELLS@", &cells.join(", "));
    let path = tasks.join("utils.py");
    std::fs::write(&path, utils).map_err(|e| BundleError::write(&path, e))?;
    staged.finish()?;
    Ok(summary)
}
