//! Scoring many items: batches in order (spread over the rayon pool when large), serially, and
//! whole splits with their cells and leaderboard row, each stoppable by a flag.

use super::{ScoringSet, aggregate};
use crate::domain::{Cell, CoordMode, ItemScore, PredictionBody, Split};
use crate::metrics::params::RewardWeights;
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};

/// One item to score in a batch: its position in the set and its prediction (`None`: missing).
pub type BatchEntry<'p> = (usize, Option<&'p PredictionBody>);

/// Batches at least this large are spread across cores by `score_batch`. 32: a GRPO group of
/// 64 rollouts is split over two cores (p50 2.4 -> 1.6 ms over gRPC, docs/benchmarks.md).
pub const PARALLEL_BATCH: usize = 32;

/// Scores a batch in order. Batches of `PARALLEL_BATCH` items or more run on the rayon pool
/// (one memo per worker); smaller ones on the calling thread.
pub fn score_batch(
    set: &ScoringSet,
    entries: &[BatchEntry<'_>],
    coord_mode: CoordMode,
    weights: Option<&RewardWeights>,
) -> Vec<ItemScore> {
    score_batch_until(set, entries, coord_mode, weights, &NEVER)
        .expect("a batch nobody stops is scored whole")
}

/// Never set: the `stop` of work that runs to its end.
static NEVER: AtomicBool = AtomicBool::new(false);

/// `score_batch`, unless `stop` is set before it is done: then `None`, within one item's work
/// of the moment it was set (a request whose client has gone away stops its scoring).
pub fn score_batch_until(
    set: &ScoringSet,
    entries: &[BatchEntry<'_>],
    coord_mode: CoordMode,
    weights: Option<&RewardWeights>,
    stop: &AtomicBool,
) -> Option<Vec<ItemScore>> {
    if entries.len() >= PARALLEL_BATCH && rayon::current_num_threads() > 1 {
        use rayon::prelude::*;
        let chunk = entries
            .len()
            .div_ceil(rayon::current_num_threads() * 4)
            .max(32);
        entries
            .par_chunks(chunk)
            .map(|part| score_serial_until(set, part, coord_mode, weights, stop))
            .collect::<Option<Vec<_>>>()
            .map(|parts| parts.into_iter().flatten().collect())
    } else {
        score_serial_until(set, entries, coord_mode, weights, stop)
    }
}

/// Scores a batch on the calling thread, in order.
pub fn score_serial(
    set: &ScoringSet,
    entries: &[BatchEntry<'_>],
    coord_mode: CoordMode,
    weights: Option<&RewardWeights>,
) -> Vec<ItemScore> {
    score_serial_until(set, entries, coord_mode, weights, &NEVER)
        .expect("a batch nobody stops is scored whole")
}

fn score_serial_until(
    set: &ScoringSet,
    entries: &[BatchEntry<'_>],
    coord_mode: CoordMode,
    weights: Option<&RewardWeights>,
    stop: &AtomicBool,
) -> Option<Vec<ItemScore>> {
    let mut scorer = set.scorer();
    let mut out = Vec::with_capacity(entries.len());
    for &(pos, pred) in entries {
        if stop.load(Ordering::Relaxed) {
            return None;
        }
        out.push(scorer.score(&set.items[pos], pred, coord_mode, weights));
    }
    Some(out)
}

/// The scores of a whole split: per item in set order, and the leaderboard row.
#[derive(Clone, Debug, PartialEq)]
pub struct SplitScores {
    pub items: Vec<ItemScore>,
    pub missing: Vec<bool>,
    pub cells: Vec<Cell>,
    pub row: crate::domain::Row,
}

/// Scores every item of `split`; `predictions` maps set positions to their predictions.
pub fn score_split(
    set: &ScoringSet,
    split: Split,
    predictions: &HashMap<usize, &PredictionBody>,
    coord_mode: CoordMode,
) -> SplitScores {
    score_split_until(set, split, predictions, coord_mode, &NEVER)
        .expect("a split nobody stops is scored whole")
}

/// `score_split`, unless `stop` is set before it is done (see `score_batch_until`).
pub fn score_split_until(
    set: &ScoringSet,
    split: Split,
    predictions: &HashMap<usize, &PredictionBody>,
    coord_mode: CoordMode,
    stop: &AtomicBool,
) -> Option<SplitScores> {
    let entries: Vec<BatchEntry<'_>> = set
        .items
        .iter()
        .enumerate()
        .filter(|(_, it)| it.split == split)
        .map(|(pos, _)| (pos, predictions.get(&pos).copied()))
        .collect();
    let items = score_batch_until(set, &entries, coord_mode, None, stop)?;
    let missing: Vec<bool> = entries.iter().map(|(_, p)| p.is_none()).collect();
    let cells: Vec<Cell> = entries
        .iter()
        .map(|&(pos, _)| set.items[pos].cell)
        .collect();
    let row = aggregate::row(items.iter().zip(&missing).zip(&cells).map(
        |((score, &missing), &cell)| aggregate::Scored {
            cell,
            score,
            missing,
        },
    ));
    Some(SplitScores {
        items,
        missing,
        cells,
        row,
    })
}
