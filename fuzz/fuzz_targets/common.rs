//! What the fuzz targets share: a few scoring items taken from the conformance bundle case-101
//! (one of each kind: multiple choice and grounding, with and without a reference trace and
//! evidence), and the check that every score a prediction earns is a number in [0, 1].

use chronograph::bundle::{RawBundle, validate};
use chronograph::domain::{CoordMode, PredictionBody};
use chronograph::metrics::{ScoringSet, params::MetricParams};
use std::sync::LazyLock;

pub static SET: LazyLock<ScoringSet> = LazyLock::new(|| {
    let raw = RawBundle {
        benchmark: include_str!("../../tests/conformance/case-101/bundle/benchmark.json").into(),
        samples: include_str!("../../tests/conformance/case-101/bundle/samples.jsonl").into(),
        items: include_str!("../../tests/conformance/case-101/bundle/items.jsonl").into(),
        ..RawBundle::default()
    };
    let bundle = validate(raw).expect("case-101 is a valid bundle");
    let full = ScoringSet::new(&bundle.items, MetricParams::default());
    // One item of each kind keeps an execution short.
    let mut kinds = Vec::new();
    let mut picked = Vec::new();
    for (b, it) in bundle.items.iter().zip(&full.items) {
        let kind = (
            it.is_grounding(),
            it.reference.is_some(),
            !it.evidence.is_empty(),
        );
        if !kinds.contains(&kind) {
            kinds.push(kind);
            picked.push(b.clone());
        }
    }
    ScoringSet::new(&picked, MetricParams::default())
});

/// Scores `prediction` on every picked item (grounding ones in every coordinate convention); every figure
/// must be a finite number in [0, 1].
pub fn score_everywhere(prediction: &PredictionBody) {
    let set = &*SET;
    let mut scorer = set.scorer();
    for item in &set.items {
        // The coordinate convention only changes how a grounding answer is read.
        let modes: &[CoordMode] = if item.is_grounding() {
            &[CoordMode::Norm01, CoordMode::Rel1000, CoordMode::Pixels]
        } else {
            &[CoordMode::Norm01]
        };
        for &mode in modes {
            let s = scorer.score(item, Some(prediction), mode, None);
            let unit = |x: f64| x.is_finite() && (0.0..=1.0).contains(&x);
            assert!(unit(s.answer), "answer {}", s.answer);
            assert!(s.format.is_none_or(unit), "format {:?}", s.format);
            assert!(s.graph.is_none_or(unit), "graph {:?}", s.graph);
            assert!(s.reward.is_finite(), "reward {}", s.reward);
        }
    }
}
