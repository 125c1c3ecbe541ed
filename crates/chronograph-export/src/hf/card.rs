//! The dataset card: its YAML metadata (the configs and their files) and the table of item
//! counts per cell.

use super::Summary;
use chronograph_core::bundle::Bundle;
use chronograph_core::domain::{BenchmarkInfo, Cell, Split};

/// The dataset card: YAML metadata that `datasets` reads (its configs and their files), and
/// what a person reading it on the Hub needs: the counts per cell and what eval rows hold.
pub(super) fn card(bundle: &Bundle, summary: &Summary, eval_truth: bool) -> String {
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
