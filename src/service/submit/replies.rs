//! The answers of a submission other than a new one: the first copy of a retried
//! Idempotency-Key (found before scoring, or after a rule refused a retry that raced), and the
//! reply for a stored submission (its rank as of now, its page, the quota left).

use super::{SubmitReply, Submitted, scoped_key};
use crate::domain::Split;
use crate::error::{Error, Result};
use crate::service::{BenchmarkRef, Service};
use crate::store::{BenchmarkVersion, Team};

impl Service {
    /// The first copy of a request sent with this Idempotency-Key, answered as a replay before
    /// any scoring (the writer checks the key again inside the transaction, for retries that
    /// race); a key used for another request is refused.
    pub(super) async fn earlier_copy(
        &self,
        team: &Team,
        version: &BenchmarkVersion,
        key: &str,
        request_hash: &Option<String>,
    ) -> Result<Option<Submitted>> {
        // No control characters: a key is text a client chose, and PostgreSQL's text holds
        // no NUL.
        if key.is_empty() || key.len() > 200 || key.chars().any(char::is_control) {
            return Err(Error::BadRequest(
                "Idempotency-Key must be 1 to 200 characters, none of them a control character"
                    .into(),
            ));
        }
        match self
            .inner
            .store
            .submission_by_key(team.pk, &scoped_key(version, key))
            .await?
        {
            Some(first) if first.request_hash == *request_hash => Ok(Some(Submitted::Replayed(
                self.reply(team, version, first).await?,
            ))),
            Some(first) => Err(super::quotas::key_reused(key, &first.id)),
            None => Ok(None),
        }
    }

    /// A refusal by a rule checked before scoring, unless the request is a retry whose first
    /// copy was stored meanwhile: twelve parallel copies of one request with one key gave one
    /// 201, seven replays and four 422s (the changed-answers rule read the first copy's answers
    /// before its key was seen). A retry is a replay, never a refusal.
    pub(super) async fn replay_or(
        &self,
        team: &Team,
        version: &BenchmarkVersion,
        key: Option<&str>,
        request_hash: &Option<String>,
        refused: Error,
    ) -> Result<Submitted> {
        let Some(key) = key else {
            return Err(refused);
        };
        match self
            .inner
            .store
            .submission_by_key(team.pk, &scoped_key(version, key))
            .await?
        {
            Some(first) if first.request_hash == *request_hash => {
                Ok(Submitted::Replayed(self.reply(team, version, first).await?))
            }
            Some(first) => Err(super::quotas::key_reused(key, &first.id)),
            None => Err(refused),
        }
    }

    /// The reply for a stored submission: its rank as of now, its page and the quota left.
    pub(super) async fn reply(
        &self,
        team: &Team,
        version: &BenchmarkVersion,
        record: crate::store::SubmissionRecord,
    ) -> Result<SubmitReply> {
        // An eval figure is as published now: over the public part while a phase over it
        // runs, through its Ladder when it has one.
        let view = match record.split {
            Split::Eval => self.eval_view(version).await?,
            Split::Sft | Split::Rl => Default::default(),
        };
        let set = self.scoring_set(version).await?;
        let row = self.published_row(&set, &view, &record).await?;
        let rank = if !record.public || record.hidden || view.board_hidden() {
            None
        } else if view.key() == crate::service::phases::EvalView::default().key() {
            self.rank_of(version, &record.id, record.split).await?
        } else {
            let board = self
                .leaderboard(
                    &BenchmarkRef {
                        id: version.benchmark.clone(),
                        version: Some(version.version.clone()),
                    },
                    record.split,
                    crate::service::BoardFilter::default(),
                )
                .await?;
            board
                .rows
                .iter()
                .find(|r| r.submission == record.id)
                .and_then(|r| r.rank)
        };
        let phase = match (&view.phase, record.phase_pk) {
            (Some(p), Some(pk)) if p.pk == pk => Some(p.clone()),
            _ => None,
        };
        let quota = match &phase {
            Some(p) => self.phase_quota(team, p).await?,
            None => self
                .quotas(team)
                .await?
                .into_iter()
                .find(|q| q.split == record.split)
                .ok_or_else(|| Error::internal("no quota entry for the split"))?,
        };
        Ok(SubmitReply {
            page: format!("/#/submission/{}", record.id),
            id: record.id,
            row,
            fingerprint: record.fingerprint,
            rank,
            quota,
        })
    }
}
