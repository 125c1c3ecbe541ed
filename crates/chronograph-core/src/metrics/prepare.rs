//! A whole benchmark's items prepared for scoring at once (`ScoringSet::new`), on every core:
//! the digests of their reference traces and the reference graphs of the distinct traces are
//! made in parallel, and only the interning of their strings, whose ids follow the order
//! strings are first seen, runs in item order, exactly as `ScoringSetBuilder::push` would.

use super::{
    BenchItem, MetricParams, RefGraph, ScoringSet, ScoringSetBuilder, prepare_trace, trace_digest,
    trace_of,
};
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::Arc;

/// What `ScoringSetBuilder::push` on every item, then `finish`, gives.
pub(super) fn prepare(items: &[&BenchItem], params: MetricParams) -> ScoringSet {
    let motion_min = params.motion_min;
    let digests: Vec<Option<[u8; 32]>> = items
        .par_iter()
        .map(|b| trace_of(b).map(trace_digest))
        .collect();
    let mut builder = ScoringSetBuilder::new(params);
    // The distinct traces in order of first sight, and each item's one among them.
    let mut distinct: HashMap<[u8; 32], usize> = HashMap::new();
    let mut traces = Vec::new();
    let mut slots = Vec::with_capacity(items.len());
    for (b, digest) in items.iter().zip(&digests) {
        let slot = trace_of(b).zip(*digest).map(|(t, d)| {
            *distinct.entry(d).or_insert_with(|| {
                traces.push(prepare_trace(t, &mut builder.lexicon));
                traces.len() - 1
            })
        });
        slots.push(slot);
        // The graph is set below, once made; the evidence is interned now, after the trace.
        builder.push_with(b, None);
    }
    let graphs: Vec<Arc<RefGraph>> = traces
        .into_par_iter()
        .map(|t| Arc::new(RefGraph::new(t, motion_min)))
        .collect();
    for (item, slot) in builder.items.iter_mut().zip(slots) {
        item.reference = slot.map(|s| graphs[s].clone());
    }
    builder.finish()
}
