//! Reading and changing a stored submission: who sees what, and the owner's changes in one
//! transaction.

use super::auth::{owns, visible_to};
use super::{ModelInfo, Service};
use crate::domain::{CoordMode, ItemRecord, PredictionBody, Row, Split};
use crate::error::{Detail, Error, Result};
use crate::metrics::explain::{self, TraceMatching};
use crate::store::{SubmissionRecord, Team};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// A submission as its reader may see it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct SubmissionView {
    pub id: String,
    pub benchmark: String,
    pub version: String,
    pub team: String,
    pub split: Split,
    pub model: ModelInfo,
    pub coord_mode: CoordMode,
    pub public: bool,
    pub baseline: bool,
    pub created_at: String,
    pub metrics: String,
    pub fingerprint: String,
    /// Its row as published now: on eval, over the public part while a phase over it runs
    /// (through the phase's Ladder, if it has one).
    pub row: Row,
    /// The challenge phase an eval submission was made in; absent on a standing benchmark.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phase: Option<String>,
    /// Whether its team selected it as one of its final submissions of the phase; absent when
    /// not (so a standing benchmark's submissions read as before phases).
    #[serde(rename = "final", default, skip_serializing_if = "std::ops::Not::not")]
    pub selected_final: bool,
    /// Per-item records (docs/data.md § Per-item records): only for the owner, and never for
    /// the eval split.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub items: Option<Vec<ItemRecord>>,
}

/// One item of a submission as its owner sees it (`GET /submissions/{id}/items/{item}`):
/// its record, the prediction as submitted, and the predicted trace as the graph score read it
/// with what it matched in the reference (the item itself, with its reference trace, is
/// `GET /benchmarks/{b}/items/{item}`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct SubmissionItem {
    pub submission: String,
    pub benchmark: String,
    pub version: String,
    pub record: ItemRecord,
    /// The record as submitted; absent for a missing item.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Object>)]
    pub prediction: Option<SubmittedRecord>,
    /// Absent when the item has no reference trace or the prediction no trace.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trace: Option<TraceMatching>,
}

/// A prediction record as its team submitted it, shown back to the team as the JSON object it
/// sent (its keys in byte order).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct SubmittedRecord(serde_json::Value);

/// A change to a submission by its owner.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SubmissionPatch {
    #[serde(default)]
    pub public: Option<bool>,
    /// A new model name (the other model fields stay).
    #[serde(default)]
    pub name: Option<String>,
    /// Makes this (public) submission the team's entry for its model name: the leaderboard then
    /// shows it alone for the team and model name. `false` unmarks it.
    #[serde(default)]
    pub entry: Option<bool>,
    /// Selects this eval submission as one of the team's final submissions of its phase (up
    /// to the phase's `finals`, before it closes); `false` unselects it.
    #[serde(rename = "final", default)]
    pub selected_final: Option<bool>,
}

impl Service {
    /// A submission: public ones for anyone, private ones for their team alone (404 to others);
    /// per-item scores only for the owner and never for the eval split.
    pub async fn submission(&self, id: &str, caller: Option<&Team>) -> Result<SubmissionView> {
        let record = self.inner.store.submission(id).await?;
        if !visible_to(&record, caller) {
            return Err(Error::NotFound(format!("no submission `{id}`")));
        }
        let owner = owns(&record, caller);
        // While a phase whose board is hidden runs, a team's eval submission is its own: to
        // anyone else it is as a private one (found by a probe: the id alone showed the row).
        if !owner && !record.baseline && record.split == Split::Eval && record.phase_pk.is_some() {
            let version = self.inner.store.version_by_pk(record.version_pk).await?;
            let view = self.eval_view(&version).await?;
            if view.board_hidden() && view.phase.as_ref().map(|p| p.pk) == record.phase_pk {
                return Err(Error::NotFound(format!("no submission `{id}`")));
            }
        }
        let items = if owner && record.split != Split::Eval {
            Some(self.item_records(&record).await?.0)
        } else {
            None
        };
        self.view(record, items).await
    }

    /// The per-item records of a stored submission, in item order, with its predictions by
    /// item position (the raw records as submitted and as read).
    async fn item_records(
        &self,
        record: &SubmissionRecord,
    ) -> Result<(
        Vec<ItemRecord>,
        HashMap<usize, (serde_json::Value, PredictionBody)>,
    )> {
        let version = self.inner.store.version_by_pk(record.version_pk).await?;
        let set = self.scoring_set(&version).await?;
        let raw: Vec<serde_json::Value> =
            serde_json::from_str(&self.inner.store.submission_records(record.pk).await?)
                .map_err(|e| Error::internal(format!("stored predictions: {e}")))?;
        let ids: HashMap<String, serde_json::Value> = raw
            .iter()
            .filter_map(|v| Some((v.get("item")?.as_str()?.to_string(), v.clone())))
            .collect();
        let read = crate::submission::Records::from_values(raw, "predictions");
        let bodies = Self::read_records(&set, record.split, read.into_parts().1)
            .map_err(|e| Error::internal(format!("stored predictions no longer read: {e}")))?;
        let predictions: HashMap<usize, (serde_json::Value, PredictionBody)> = bodies
            .into_iter()
            .filter_map(|(pos, body)| {
                let raw = ids.get(&set.items[pos].id)?.clone();
                Some((pos, (raw, body)))
            })
            .collect();
        let by_pos: HashMap<usize, &PredictionBody> =
            predictions.iter().map(|(&pos, (_, b))| (pos, b)).collect();
        let records = self
            .inner
            .store
            .item_scores(record.pk)
            .await?
            .into_iter()
            .filter_map(|s| {
                let pos = usize::try_from(s.pos).ok()?;
                let item = set.items.get(pos)?;
                Some(explain::item_record(
                    item,
                    by_pos.get(&pos).copied(),
                    record.coord_mode,
                    s.score,
                ))
            })
            .collect();
        Ok((records, predictions))
    }

    /// One item of a submission, for its owner: its record, the prediction as submitted, and
    /// the predicted trace against the reference. Eval submissions have none (404 as for any
    /// item the caller may not see).
    pub async fn submission_item(
        &self,
        id: &str,
        item: &str,
        caller: &Team,
    ) -> Result<SubmissionItem> {
        let record = self.inner.store.submission(id).await?;
        if !owns(&record, Some(caller)) {
            // The message of a submission that does not exist: a private one of another team
            // is not revealed by its id.
            return Err(Error::NotFound(format!("no submission `{id}`")));
        }
        if record.split == Split::Eval {
            return Err(Error::NotFound(
                "eval submissions are shown in aggregate only: they have no per-item view".into(),
            ));
        }
        let version = self.inner.store.version_by_pk(record.version_pk).await?;
        let set = self.scoring_set(&version).await?;
        let not_found = || Error::NotFound(format!("no item `{item}` in the submission's split"));
        let pos = set.position(item).ok_or_else(not_found)?;
        if set.items[pos].split != record.split {
            return Err(not_found());
        }
        let (records, predictions) = self.item_records(&record).await?;
        let record_of_item = records
            .into_iter()
            .find(|r| r.score.item == item)
            .ok_or_else(not_found)?;
        let prediction = predictions.get(&pos);
        let trace =
            prediction.and_then(|(_, body)| set.scorer().trace_matching(&set.items[pos], body));
        Ok(SubmissionItem {
            submission: record.id,
            benchmark: version.benchmark,
            version: version.version,
            record: record_of_item,
            prediction: prediction.map(|(raw, _)| SubmittedRecord(raw.clone())),
            trace,
        })
    }

    pub(super) async fn view(
        &self,
        r: SubmissionRecord,
        items: Option<Vec<ItemRecord>>,
    ) -> Result<SubmissionView> {
        let version = self.inner.store.version_by_pk(r.version_pk).await?;
        let (row, phase) = match r.split {
            Split::Eval => {
                let view = self.eval_view(&version).await?;
                let set = self.scoring_set(&version).await?;
                let row = self.published_row(&set, &view, &r).await?;
                let phase = match r.phase_pk {
                    Some(pk) => self
                        .inner
                        .store
                        .phases(version.pk)
                        .await?
                        .into_iter()
                        .find(|p| p.pk == pk)
                        .map(|p| p.name),
                    None => None,
                };
                (row, phase)
            }
            Split::Sft | Split::Rl => (r.row.clone(), None),
        };
        Ok(SubmissionView {
            id: r.id,
            benchmark: version.benchmark,
            version: version.version,
            team: r.team,
            split: r.split,
            model: r.model,
            coord_mode: r.coord_mode,
            public: r.public,
            baseline: r.baseline,
            created_at: r.created_at,
            metrics: r.metrics,
            fingerprint: r.fingerprint,
            row,
            phase,
            selected_final: r.selected_final,
            items,
        })
    }

    /// Changes a submission; only its team may.
    pub async fn patch_submission(
        &self,
        id: &str,
        team: &Team,
        patch: SubmissionPatch,
    ) -> Result<SubmissionView> {
        self.writable()?;
        // One transaction from the read to the last write: the change lands whole or not at
        // all, and no concurrent change comes between its checks and its writes.
        let mut tx = self.inner.store.begin_write().await?;
        // Changes to one team's submissions take turns across servers (two marking entries at
        // once left both marked); only the caller's own submissions can change.
        tx.lock_team(team.pk).await?;
        let record = tx.submission(id).await?;
        // The one visibility rule: what the caller cannot read does not exist for changing.
        if !visible_to(&record, Some(team)) {
            return Err(Error::NotFound(format!("no submission `{id}`")));
        }
        if !owns(&record, Some(team)) {
            return Err(Error::Forbidden(format!(
                "submission `{id}` is not your team's"
            )));
        }
        let model = match &patch.name {
            Some(name) => {
                if let Some(problem) = ModelInfo::name_problem(name) {
                    return Err(Error::invalid(
                        "invalid change",
                        vec![Detail {
                            record: id.into(),
                            field: "name".into(),
                            message: problem,
                        }],
                    ));
                }
                Some(ModelInfo {
                    name: name.clone(),
                    ..record.model.clone()
                })
            }
            None => None,
        };
        if patch.entry == Some(true) && !(patch.public.unwrap_or(record.public)) {
            return Err(Error::invalid(
                "invalid change",
                vec![Detail {
                    record: id.into(),
                    field: "entry".into(),
                    message: "only a public submission can be an entry".into(),
                }],
            ));
        }
        tx.update_submission(record.pk, patch.public, model.as_ref())
            .await?;
        if let Some(selected) = patch.selected_final {
            self.select_final(&mut tx, &record, selected).await?;
        }
        // A renamed entry stays its team's entry, for its new name: the mark moves to it from
        // any other submission of that name, as marking it would.
        let entry = patch
            .entry
            .or((record.entry && patch.name.is_some()).then_some(true));
        if let Some(entry) = entry {
            let updated = SubmissionRecord {
                model: model.unwrap_or_else(|| record.model.clone()),
                ..record
            };
            tx.set_entry(&updated, entry).await?;
        }
        tx.commit().await?;
        self.submission(id, Some(team)).await
    }
}
