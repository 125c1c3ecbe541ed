//! Scoring without storing (`POST /score`, `chronograph score` against a server).

use super::{BenchmarkRef, Service};
use crate::domain::{CoordMode, ItemRecord, PredictionBody, Row, Split};
use crate::error::{Error, Result};
use crate::store::Team;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// Scores of predictions that are not stored (`POST /score`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct ScoreReply {
    /// Per-item records (docs/data.md § Per-item records), in item order.
    pub items: Vec<ItemRecord>,
    pub row: Row,
    pub fingerprint: String,
}

impl Service {
    /// Scores predictions for sft or rl items and stores nothing; eval is refused.
    pub async fn score(
        &self,
        _team: &Team,
        benchmark: &BenchmarkRef,
        split: Split,
        coord_mode: CoordMode,
        predictions: crate::submission::Records,
    ) -> Result<ScoreReply> {
        if split == Split::Eval {
            return Err(Error::Forbidden(
                "eval predictions are scored only as submissions (they count against the quota)"
                    .into(),
            ));
        }
        let version = self.resolve(benchmark).await?;
        let set = self.scoring_set(&version).await?;
        // Read, scored and explained on the blocking pool (a 64 MiB body is seconds of work),
        // and stopped when the client goes away.
        let (_guard, stop) = self.stop_when_dropped("score");
        let (reply, scored) = tokio::task::spawn_blocking(move || {
            let bodies = Self::read_records(&set, split, predictions.into_parts().1)?;
            let by_pos: HashMap<usize, &PredictionBody> =
                bodies.iter().map(|(p, b)| (*p, b)).collect();
            let scores =
                crate::metrics::score_split_until(&set, split, &by_pos, coord_mode, &stop.flag)
                    .ok_or_else(|| stop.stopped())?;
            let scored = scores.items.len();
            let items = crate::metrics::explain::item_records(
                &set,
                split,
                &by_pos,
                coord_mode,
                scores.items,
            );
            Ok::<_, Error>((
                ScoreReply {
                    items,
                    row: scores.row,
                    fingerprint: set.fingerprint.clone(),
                },
                scored,
            ))
        })
        .await
        .map_err(Error::internal)??;
        self.inner.telemetry.items_scored.inc_by(scored as u64);
        Ok(reply)
    }
}
