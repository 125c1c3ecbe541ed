//! A submission as the store takes it (`NewSubmission`) and gives it back (`SubmissionRecord`),
//! and the row it is read from.

use super::super::packed::Packed;
use crate::domain::{CoordMode, ModelInfo, Row, Split};
use crate::store::error::{Error, Result};
use serde_json::Value;

/// A submission to store.
#[derive(Clone, Debug)]
pub struct NewSubmission {
    pub id: String,
    pub version_pk: i64,
    pub team_pk: i64,
    pub split: Split,
    pub model: ModelInfo,
    pub coord_mode: CoordMode,
    pub public: bool,
    pub baseline: bool,
    pub metrics: String,
    pub fingerprint: String,
    pub row: Row,
    /// The predictions as submitted and every item's score of the split, packed.
    pub packed: Packed,
    pub idempotency_key: Option<super::IdempotencyKey>,
    pub request_hash: Option<String>,
    /// For an eval submission: its answers by item id, hashed (`service::answer_digests`).
    pub answer_digests: Option<Vec<u8>>,
    /// The challenge phase an eval submission was made in; none on a standing benchmark.
    pub phase_pk: Option<i64>,
}

/// A stored submission, without its predictions and scores.
#[derive(Clone, Debug, PartialEq)]
pub struct SubmissionRecord {
    pub pk: i64,
    pub id: String,
    pub version_pk: i64,
    pub team_pk: i64,
    pub team: String,
    pub split: Split,
    pub model: ModelInfo,
    pub coord_mode: CoordMode,
    pub public: bool,
    pub baseline: bool,
    pub hidden: bool,
    /// The team's entry for this model name.
    pub entry: bool,
    pub created_at: String,
    pub metrics: String,
    pub fingerprint: String,
    pub row: Row,
    pub request_hash: Option<String>,
    /// The challenge phase it was made in (eval only; none on a standing benchmark).
    pub phase_pk: Option<i64>,
    /// Whether its team selected it as one of its final submissions of the phase.
    pub selected_final: bool,
}

/// A submission's row as `select!` reads it: by `try_get`, so that a missing column or a value
/// of another type is an error, not a panic.
#[derive(sqlx::FromRow)]
pub(in crate::store) struct RecordRow {
    pk: i64,
    id: String,
    version_pk: i64,
    team_pk: i64,
    team: String,
    split: String,
    model: String,
    coord_mode: String,
    public: i64,
    baseline: i64,
    hidden: i64,
    entry: i64,
    created_at: String,
    metrics: String,
    fingerprint: String,
    row: String,
    request_hash: Option<String>,
    phase_pk: Option<i64>,
    #[sqlx(rename = "final")]
    selected_final: i64,
}

impl RecordRow {
    /// The record the row holds, its JSON and vocabulary columns parsed.
    pub(in crate::store) fn parse(self) -> Result<SubmissionRecord> {
        let json = |col: &str, text: &str| -> Result<Value> {
            serde_json::from_str(text).map_err(|e| Error::internal(format!("stored {col}: {e}")))
        };
        Ok(SubmissionRecord {
            pk: self.pk,
            id: self.id,
            version_pk: self.version_pk,
            team_pk: self.team_pk,
            team: self.team,
            split: self.split.parse().map_err(Error::internal)?,
            model: serde_json::from_value(json("model", &self.model)?).map_err(Error::internal)?,
            coord_mode: self.coord_mode.parse().map_err(Error::internal)?,
            public: self.public != 0,
            baseline: self.baseline != 0,
            hidden: self.hidden != 0,
            entry: self.entry != 0,
            created_at: self.created_at,
            metrics: self.metrics,
            fingerprint: self.fingerprint,
            row: serde_json::from_value(json("row", &self.row)?).map_err(Error::internal)?,
            request_hash: self.request_hash,
            phase_pk: self.phase_pk,
            selected_final: self.selected_final != 0,
        })
    }
}
