//! Scoring speed: a full evaluation-size submission (1,811 items in the paper's cell counts,
//! about 85% with reference traces of 2–7 states, predictions perturbed, three quarters raw
//! completions), generated deterministically here, scored on one core and across cores.
//! Run with `cargo bench --bench scoring`; docs/benchmarks.md records the figures.

use chronograph_testkit::workload;

use chronograph::domain::*;
use chronograph::metrics::params::MetricParams;
use chronograph::metrics::{BatchEntry, ScoringSet, score_batch, score_serial};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use workload::{Rng, items, prediction};

// The allocator the `chronograph` binary runs with (src/main.rs).
#[global_allocator]
static ALLOCATOR: tikv_jemallocator::Jemalloc = tikv_jemallocator::Jemalloc;

fn bench(c: &mut Criterion) {
    let mut rng = Rng::new(2027);
    let items = items(&mut rng);
    assert_eq!(items.len(), 1811);
    let with_trace = items
        .iter()
        .filter(|b| b.item.reference.as_ref().is_some_and(|r| r.trace.is_some()))
        .count();
    eprintln!("{} items, {with_trace} with a reference trace", items.len());
    let predictions: Vec<PredictionBody> = items
        .iter()
        .map(|b| prediction(&mut rng, &b.item))
        .collect();

    c.bench_function("prepare 1811 items (load)", |b| {
        b.iter(|| black_box(ScoringSet::new(&items, MetricParams::default())))
    });
    let set = ScoringSet::new(&items, MetricParams::default());
    let entries: Vec<BatchEntry<'_>> = predictions
        .iter()
        .enumerate()
        .map(|(i, p)| (i, Some(p)))
        .collect();
    let mut group = c.benchmark_group("score 1811-item submission");
    group.sample_size(30);
    group.bench_function("one core", |b| {
        b.iter(|| black_box(score_serial(&set, &entries, CoordMode::Norm01, None)))
    });
    group.bench_function("all cores", |b| {
        b.iter(|| black_box(score_batch(&set, &entries, CoordMode::Norm01, None)))
    });
    group.finish();
    let rollouts: Vec<BatchEntry<'_>> = entries.iter().take(64).copied().collect();
    c.bench_function("score a group of 64 rollouts (one core)", |b| {
        b.iter(|| black_box(score_serial(&set, &rollouts, CoordMode::Norm01, None)))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
