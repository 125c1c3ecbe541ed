//! The records of a submission: read where they arrived (`submission::Records`), checked and
//! matched to the items of the split with every error in one reply, then scored on the
//! blocking pool with a stop flag.

use super::SubmitRequest;
use crate::domain::{CoordMode, PredictionBody, Split};
use crate::error::{Detail, Error, Result};
use crate::metrics::{self, ScoringSet};
use crate::service::Service;
use crate::store::StoredScore;
use crate::submission;
use std::collections::HashMap;
use std::sync::Arc;

/// The most errors a refused submission lists (the message gives the total).
pub const MAX_DETAILS: usize = 1000;

/// Refuses a submission without one prediction: it would score 0 on every figure, and on the
/// eval split spend a slot of the day's quota (a loop whose model answered nothing).
pub(super) fn check_not_empty(request: &SubmitRequest) -> Result<()> {
    if request.predictions.is_empty() {
        return Err(Error::invalid(
            "the submission has no predictions: it would score 0 on every figure; nothing was \
             stored and no quota was spent",
            vec![Detail {
                record: "submission".into(),
                field: "predictions".into(),
                message: "must hold at least one record".into(),
            }],
        ));
    }
    Ok(())
}

/// The scores of a split as stored: each with its item's position in the set.
pub(in crate::service) fn stored_scores(
    set: &ScoringSet,
    split: Split,
    scores: &metrics::SplitScores,
) -> Vec<StoredScore> {
    let positions = set
        .items
        .iter()
        .enumerate()
        .filter(move |(_, it)| it.split == split)
        .map(|(pos, _)| pos as i64);
    positions
        .zip(scores.items.iter().zip(&scores.missing))
        .map(|(pos, (score, &missing))| StoredScore {
            pos,
            missing,
            score: score.clone(),
        })
        .collect()
}

impl Service {
    /// Checks the records of a request and matches them to the items of its split.
    pub(in crate::service) fn read_records(
        set: &ScoringSet,
        split: Split,
        read: Vec<submission::RecordRead>,
    ) -> Result<Vec<(usize, PredictionBody)>> {
        let ids: Vec<Option<String>> = read.iter().map(|(id, _)| id.clone()).collect();
        let detail = |e: crate::bundle::FieldError| Detail {
            record: ids
                .get(e.line.saturating_sub(1))
                .cloned()
                .flatten()
                .unwrap_or_else(|| format!("predictions[{}]", e.line.saturating_sub(1))),
            field: e.field,
            message: e.message,
        };
        let mut records = Vec::with_capacity(read.len());
        let mut errors = Vec::new();
        for (i, (_, r)) in read.into_iter().enumerate() {
            match r {
                Ok(prediction) => records.push(submission::Record {
                    line: i + 1,
                    prediction,
                }),
                Err(e) => errors.extend(e),
            }
        }
        // Every error in one reply: the records' shapes, and how the well-formed ones fit the
        // split (unknown ids, duplicates, other splits), in record order.
        let by_item = match submission::match_records("predictions", &records, set, split) {
            Ok(by_item) if errors.is_empty() => by_item,
            Ok(_) => Default::default(),
            Err(e) => {
                errors.extend(e);
                Default::default()
            }
        };
        if !errors.is_empty() {
            errors.sort_by_key(|e| e.line);
            let total = errors.len();
            errors.truncate(MAX_DETAILS);
            let message = if total > MAX_DETAILS {
                format!(
                    "{total} errors in the predictions (the first {MAX_DETAILS} listed); nothing was scored"
                )
            } else {
                format!(
                    "{total} error{} in the predictions; nothing was scored",
                    if total == 1 { "" } else { "s" }
                )
            };
            return Err(Error::invalid(
                message,
                errors.into_iter().map(detail).collect(),
            ));
        }
        let mut bodies: Vec<Option<PredictionBody>> = records
            .into_iter()
            .map(|r| Some(r.prediction.body))
            .collect();
        Ok(by_item
            .into_iter()
            .filter_map(|(pos, r)| bodies[r].take().map(|b| (pos, b)))
            .collect())
    }

    pub(in crate::service) async fn score_blocking(
        &self,
        set: Arc<ScoringSet>,
        split: Split,
        bodies: Vec<(usize, PredictionBody)>,
        coord_mode: CoordMode,
    ) -> Result<metrics::SplitScores> {
        let (_guard, stop) = self.stop_when_dropped("submission");
        let scores = tokio::task::spawn_blocking(move || {
            let predictions: HashMap<usize, &PredictionBody> =
                bodies.iter().map(|(pos, b)| (*pos, b)).collect();
            metrics::score_split_until(&set, split, &predictions, coord_mode, &stop.flag)
                .ok_or_else(|| stop.stopped())
        })
        .await
        .map_err(Error::internal)??;
        self.inner
            .telemetry
            .items_scored
            .inc_by(scores.items.len() as u64);
        Ok(scores)
    }
}
