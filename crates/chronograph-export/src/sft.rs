//! The `sft` form (docs/research.md § Training on the SFT targets): the sft split as
//! chat-format JSON Lines, one conversation per item, in the layout TRL's `SFTTrainer` and
//! Hugging Face chat templates take for vision models:
//!
//! ```json
//! {"id": "…", "images": ["media/…", …],
//!  "messages": [{"role": "user", "content": [{"type": "image"}, …, {"type": "text", "text": PROMPT}]},
//!               {"role": "assistant", "content": [{"type": "text", "text": TARGET}]}]}
//! ```
//!
//! PROMPT is the `graph` prompt (Graph-as-Chain-of-Thought, points in norm01) and the images
//! are the protocol's media in its order; TARGET is the reply that prompt asks for, filled from
//! the item's truth: `<graph>` its reference trace, `<evidence>` its reference evidence,
//! `<answer>` its letter, or the centre of its target box for a grounding item. Scored as a
//! prediction, every target gets 1 for its answer and for its format. Items without a
//! reference trace have no graph to teach and are left out (and counted).

use chronograph_core::bundle::{self, Bundle, BundleError};
use chronograph_core::domain::{BenchItem, Split, Target};
use chronograph_core::protocol::{self, Style};
use serde_json::json;
use std::collections::BTreeSet;
use std::io::Write;
use std::path::Path;

/// What an export wrote.
#[derive(Debug, Default)]
pub struct Summary {
    pub conversations: usize,
    /// sft items left out because they have no reference trace.
    pub without_trace: usize,
    pub media: usize,
}

fn centre<const N: usize>(min: &[f64; N], max: &[f64; N]) -> [f64; N] {
    std::array::from_fn(|i| (min[i] + max[i]) / 2.0)
}

/// The completion the `graph` prompt asks for, from the item's truth; `None` without a
/// reference trace, or without an answer or target.
pub fn target_completion(b: &BenchItem) -> Option<String> {
    let item = &b.item;
    let reference = item.reference.as_ref()?;
    let trace = reference.trace.as_ref()?;
    let answer = match (&item.answer, &item.target) {
        (Some(letter), _) => letter.as_char().to_string(),
        (None, Some(Target::Box2d { min, max })) => {
            serde_json::to_string(&centre(min, max)).ok()?
        }
        (None, Some(Target::Box3d { min, max })) => {
            serde_json::to_string(&centre(min, max)).ok()?
        }
        (None, None) => return None,
    };
    Some(format!(
        "<graph>{}</graph>\n<evidence>{}</evidence>\n<answer>{answer}</answer>",
        serde_json::to_string(trace).ok()?,
        serde_json::to_string(&reference.evidence).ok()?,
    ))
}

/// Writes the sft split of `bundle` (read from `source`) as SFT conversations into the new
/// folder `out`: `sft.jsonl`, the media it names, and a dataset card for `datasets`.
pub fn write(source: &Path, bundle: &Bundle, out: &Path) -> Result<Summary, BundleError> {
    let staged = crate::begin(source, out)?;
    let dir = staged.path();
    let mut summary = Summary::default();
    let path = dir.join("sft.jsonl");
    let file = std::fs::File::create(&path).map_err(|e| BundleError::write(&path, e))?;
    let mut lines = std::io::BufWriter::new(file);
    let mut wanted = BTreeSet::new();
    let fps = bundle.frame_rates();
    for b in bundle.items.iter().filter(|b| b.split == Split::Sft) {
        let Some(target) = target_completion(b) else {
            summary.without_trace += 1;
            continue;
        };
        let prompt = crate::prompt(b, fps.get(b.item.sample.as_str()).copied(), Style::Graph);
        let images: Vec<&str> = prompt.media.iter().map(|m| m.path.as_str()).collect();
        wanted.extend(images.iter().map(|p| p.to_string()));
        let mut user: Vec<serde_json::Value> =
            images.iter().map(|_| json!({"type": "image"})).collect();
        user.push(json!({"type": "text", "text": prompt.text}));
        let line = json!({
            "id": b.item.id,
            "images": images,
            "messages": [
                {"role": "user", "content": user},
                {"role": "assistant", "content": [{"type": "text", "text": target}]},
            ],
        });
        writeln!(lines, "{line}").map_err(|e| BundleError::write(&path, e))?;
        summary.conversations += 1;
    }
    lines.flush().map_err(|e| BundleError::write(&path, e))?;
    wanted.retain(|p| bundle.media.contains(p));
    bundle::for_each_media(source, bundle, &wanted, |rel, reader| {
        let target = dir.join(rel);
        if let Some(parent) = target.parent() {
            std::fs::create_dir_all(parent).map_err(|e| BundleError::write(parent, e))?;
        }
        let mut file =
            std::fs::File::create(&target).map_err(|e| BundleError::write(&target, e))?;
        std::io::copy(reader, &mut file).map_err(|e| BundleError::copy(&target, e))?;
        summary.media += 1;
        Ok(())
    })?;
    let info = &bundle.info;
    let card = format!(
        "---\npretty_name: {name}\nconfigs:\n- config_name: default\n  data_files:\n  - split: train\n    path: sft.jsonl\n---\n\n\
         # {title} {version}: SFT targets\n\n\
         Exported by `chronograph export --format sft` from the benchmark `{id}` version `{version}`: \
         {n} conversations, one per sft item with a reference trace, in TRL's vision chat layout \
         (`images` beside `messages`, `{{\"type\": \"image\"}}` placeholders in the user turn). The \
         user turn is the `graph` prompt (prompts {prompts}), the assistant turn the reply it \
         asks for: `<graph>`, `<evidence>` and `<answer>` from the item's truth. \
         `datasets.load_dataset(\"PATH\")` reads it; image paths are relative to this folder.\n",
        name = serde_json::to_string(&format!("{} SFT", info.name)).expect("a string"),
        title = info.name,
        version = info.version,
        id = info.id,
        n = summary.conversations,
        prompts = *protocol::PROMPTS_VERSION,
    );
    let readme = dir.join("README.md");
    std::fs::write(&readme, card).map_err(|e| BundleError::write(&readme, e))?;
    staged.finish()?;
    Ok(summary)
}
