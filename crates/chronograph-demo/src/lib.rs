//! The built-in demo benchmark: procedurally generated ChronoGraphs of household interactions,
//! VQA items derived from them by the template engine, a rendered frame per graph state, and
//! baseline predictions (docs/server.md).
//!
//! `generate(seed)` is pure and deterministic: the same seed gives the same bundle, byte for byte.
//! Its `eval` split has the paper's item count in every (setting, category) cell and its 202
//! samples (129 human, 73 robot); `sft` and `rl` hold 20% and 68% of all items, `eval` 12%. Splits
//! are disjoint by household. `write` lays the bundle out as docs/data.md § A benchmark bundle
//! describes, with the baselines' predictions beside it in `baselines/`.

// No function of the product over 80 lines (clippy.toml; issue 30): `-D warnings` in CI makes
// this an error. Tests are exempt: a test reads best as one story.
#![cfg_attr(not(test), warn(clippy::too_many_lines))]

pub mod camera;
pub mod render;
pub mod templates;
pub mod world;

mod baselines;
mod items;
mod samples;
pub use baselines::baseline_predictions;
use chronograph_core::domain::{
    BenchmarkInfo, Category, Domain, Horizon, Item, Sample, Setting, Split,
};
use items::draw_items;
pub use items::{choices, quotas, view_trace};
use samples::generate_split;
use serde_json::Value;
use std::path::Path;
use world::Episode;

/// The seed of the demo that `serve` loads.
pub const DEFAULT_SEED: u64 = 2026;

/// The benchmark id of the demo.
pub const BENCHMARK_ID: &str = "chronograph-demo";

/// The paper's evaluation set, item counts per (setting, category).
pub const EVAL_CELLS: [(Setting, Category, usize); 13] = [
    (Setting::Understanding, Category::Action, 258),
    (Setting::Understanding, Category::Affordance, 62),
    (Setting::Understanding, Category::Spatial, 184),
    (Setting::Understanding, Category::StateChange, 194),
    (Setting::History, Category::Action, 41),
    (Setting::History, Category::Affordance, 37),
    (Setting::History, Category::Spatial, 96),
    (Setting::History, Category::StateChange, 34),
    (Setting::Static, Category::Action, 144),
    (Setting::Static, Category::Affordance, 93),
    (Setting::Static, Category::Spatial, 211),
    (Setting::Static, Category::StateChange, 58),
    (Setting::Static, Category::Grounding, 399),
];

/// Items and samples (human, robot) per split: eval as in the paper; sft and rl in the
/// paper's proportions (20% / 68% / 12% of 15,092 items), at the eval split's items per sample.
pub const SPLITS: [(Split, usize, usize, usize); 3] = [
    (Split::Eval, 1811, 129, 73),
    (Split::Sft, 3018, 216, 121),
    (Split::Rl, 10263, 733, 412),
];

/// Samples per household, about.
const SAMPLES_PER_HOUSEHOLD: usize = 9;

/// A baseline model of the demo leaderboard.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Baseline {
    Oracle,
    Random,
    AlwaysA,
    Noisy,
}

impl Baseline {
    pub const ALL: [Baseline; 4] = [
        Baseline::Oracle,
        Baseline::Random,
        Baseline::AlwaysA,
        Baseline::Noisy,
    ];

    /// The file stem in `baselines/` and the model name on the leaderboard.
    pub fn file(self) -> &'static str {
        match self {
            Baseline::Oracle => "oracle",
            Baseline::Random => "random",
            Baseline::AlwaysA => "always-a",
            Baseline::Noisy => "noisy",
        }
    }

    pub fn model_name(self) -> &'static str {
        match self {
            Baseline::Oracle => "Oracle (reference)",
            Baseline::Random => "Random choice",
            Baseline::AlwaysA => "Always A",
            Baseline::Noisy => "Noisy oracle (p=0.6)",
        }
    }

    pub fn description(self) -> &'static str {
        match self {
            Baseline::Oracle => {
                "answers with the reference answer, trace and evidence: the ceiling of every figure"
            }
            Baseline::Random => {
                "a uniformly random letter, a random point for grounding, no graph (seeded)"
            }
            Baseline::AlwaysA => "always answers A, and the image centre for grounding, no graph",
            Baseline::Noisy => {
                "right with probability 0.6 (else a random wrong letter), the reference trace perturbed: centres jittered, edges dropped, states swapped, the last state sometimes cut"
            }
        }
    }
}

/// The generated bundle, in memory.
#[derive(Clone, Debug)]
pub struct DemoBundle {
    pub seed: u64,
    pub info: BenchmarkInfo,
    pub samples: Vec<Sample>,
    pub items: Vec<Item>,
    /// Media files: bundle-relative path and PNG bytes, in path order.
    pub media: Vec<(String, Vec<u8>)>,
    /// Where each item came from, in item order.
    pub provenance: Vec<Provenance>,
    /// The baselines' eval-split predictions, one JSON record per eval item.
    pub baselines: Vec<(Baseline, Vec<Value>)>,
}

/// How an item was made: template, subject and view, for re-deriving its truth.
#[derive(Clone, Debug, PartialEq)]
pub struct Provenance {
    pub template: &'static str,
    pub subject: String,
    /// "Now" in the sample's graph: the clip end (understanding) or the current state.
    pub t: usize,
    pub split: Split,
    pub horizon: Horizon,
    pub domain: Domain,
}

/// One sample as generated, before items are drawn from it.
struct Generated {
    sample: Sample,
    episode: Episode,
    frames: Vec<String>,
    media: Vec<(String, Vec<u8>)>,
}

/// The demo bundle of a seed.
pub fn generate(seed: u64) -> DemoBundle {
    let mut first_household = [0usize; 2];
    let mut samples = Vec::new();
    let mut items = Vec::new();
    let mut provenance = Vec::new();
    let mut media = Vec::new();
    for (split, total, human, robot) in SPLITS {
        let generated = generate_split(seed, split, human, robot, &mut first_household);
        let drawn = draw_items(seed, split, &generated, total);
        for d in drawn {
            let mut item = d.item;
            item.id = format!("cgd-{:05}", items.len() + 1);
            items.push(item);
            provenance.push(d.provenance);
        }
        for g in generated {
            media.extend(g.media);
            samples.push(g.sample);
        }
    }
    media.sort_by(|a, b| a.0.cmp(&b.0));
    let version = if seed == DEFAULT_SEED {
        "1.0".to_string()
    } else {
        format!("1.0-seed.{seed}")
    };
    let info = BenchmarkInfo {
        id: BENCHMARK_ID.into(),
        name: "ChronoGraphBench demo".into(),
        version,
        description: format!(
            "Synthetic household interactions generated by `chronograph demo --seed {seed}`: \
             the paper's evaluation-set shape (1,811 items in 13 cells, 202 samples), sft and rl \
             splits in its proportions, one rendered frame per graph state."
        ),
        metrics: chronograph_core::metrics::METRICS_VERSION.into(),
    };
    let mut bundle = DemoBundle {
        seed,
        info,
        samples,
        items,
        media,
        provenance,
        baselines: Vec::new(),
    };
    bundle.baselines = Baseline::ALL
        .iter()
        .map(|&b| (b, baseline_predictions(&bundle, b)))
        .collect();
    bundle
}

fn jsonl<T: serde::Serialize>(rows: &[T]) -> std::io::Result<Vec<u8>> {
    let mut out = Vec::new();
    for r in rows {
        serde_json::to_writer(&mut out, r)?;
        out.push(b'\n');
    }
    Ok(out)
}

/// Writes the bundle into `dir` (created if needed): benchmark.json, samples.jsonl,
/// items.jsonl, media/ and baselines/{oracle,random,always-a,noisy}.jsonl.
pub fn write(bundle: &DemoBundle, dir: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let mut info = serde_json::to_vec_pretty(&bundle.info)?;
    info.push(b'\n');
    std::fs::write(dir.join("benchmark.json"), info)?;
    std::fs::write(dir.join("samples.jsonl"), jsonl(&bundle.samples)?)?;
    std::fs::write(dir.join("items.jsonl"), jsonl(&bundle.items)?)?;
    for (path, bytes) in &bundle.media {
        let file = dir.join(path);
        if let Some(parent) = file.parent() {
            std::fs::create_dir_all(parent)?;
        }
        std::fs::write(file, bytes)?;
    }
    let baselines = dir.join("baselines");
    std::fs::create_dir_all(&baselines)?;
    for (b, records) in &bundle.baselines {
        std::fs::write(
            baselines.join(format!("{}.jsonl", b.file())),
            jsonl(records)?,
        )?;
    }
    Ok(())
}
