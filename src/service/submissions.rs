//! Reading and changing a stored submission: who sees what, and the owner's changes in one
//! transaction.

use super::auth::{owns, visible_to};
use super::{ModelInfo, Service};
use crate::domain::{CoordMode, ItemScore, Row, Split};
use crate::error::{Detail, Error, Result};
use crate::store::{SubmissionRecord, Team};
use serde::{Deserialize, Serialize};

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
    pub row: Row,
    /// Per-item scores: only for the owner, and never for the eval split.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub items: Option<Vec<ItemScore>>,
}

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
        let items = if owner && record.split != Split::Eval {
            Some(
                self.inner
                    .store
                    .item_scores(record.pk)
                    .await?
                    .into_iter()
                    .map(|s| s.score)
                    .collect(),
            )
        } else {
            None
        };
        self.view(record, items).await
    }

    pub(super) async fn view(
        &self,
        r: SubmissionRecord,
        items: Option<Vec<ItemScore>>,
    ) -> Result<SubmissionView> {
        let version = self.inner.store.version_by_pk(r.version_pk).await?;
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
            row: r.row,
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
        if let Some(entry) = patch.entry {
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
