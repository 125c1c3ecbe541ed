//! Writes the scoring workload (crates/chronograph-testkit/src/workload.rs) as files for load tests: a bundle
//! (`bundle/`) with its 1,811 evaluation items, the predictions (`predictions.jsonl`), and a
//! ready submission body (`submission.json`).
//!
//!     cargo run --release --example workload -- /tmp/workload        # eval items (submissions)
//!     cargo run --release --example workload -- /tmp/rl-workload rl  # rl items (rewards)

use chronograph_testkit::workload;

use serde_json::json;
use std::io::Write;

fn main() -> std::io::Result<()> {
    let out =
        std::path::PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "workload".into()));
    let split = std::env::args().nth(2).unwrap_or_else(|| "eval".into());
    let bundle = out.join("bundle");
    std::fs::create_dir_all(&bundle)?;
    let mut rng = workload::Rng::new(2027);
    let items = workload::items(&mut rng);
    let predictions: Vec<_> = items
        .iter()
        .map(|b| workload::prediction(&mut rng, &b.item))
        .collect();

    std::fs::write(
        bundle.join("benchmark.json"),
        json!({"id": "workload", "name": "Scoring workload", "version": "1.0",
               "description": "1,811 synthetic evaluation items in the paper's cell counts", "metrics": "chronograph-v1"})
        .to_string(),
    )?;
    let mut samples = std::fs::File::create(bundle.join("samples.jsonl"))?;
    writeln!(
        samples,
        "{}",
        json!({"id": "s", "split": split, "domain": "human", "horizon": "short"})
    )?;
    let mut file = std::fs::File::create(bundle.join("items.jsonl"))?;
    for b in &items {
        writeln!(file, "{}", serde_json::to_string(&b.item)?)?;
    }
    let mut lines = std::fs::File::create(out.join("predictions.jsonl"))?;
    let mut records = Vec::new();
    for (b, p) in items.iter().zip(&predictions) {
        let record = json!({"item": b.item.id, "body": p});
        let mut flat = serde_json::to_value(p)?;
        flat.as_object_mut()
            .expect("a body is an object")
            .insert("item".into(), record["item"].clone());
        writeln!(lines, "{flat}")?;
        records.push(flat);
    }
    std::fs::write(
        out.join("submission.json"),
        json!({"split": split, "model": {"name": "workload"}, "public": false, "predictions": records}).to_string(),
    )?;
    eprintln!(
        "wrote {} items and predictions to {}",
        items.len(),
        out.display()
    );
    Ok(())
}
