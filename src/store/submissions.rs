//! Submissions in the store. A submission, its raw predictions and its per-item scores (packed,
//! `store::packed`) are written in one transaction by the writer (`store::writer`), so an
//! acknowledged submission is there whole after a crash and an unacknowledged one leaves nothing
//! behind.

use super::Store;
use super::packed;
use crate::domain::{CoordMode, ItemScore, Row, Split};
use crate::store::error::{Error, Result};

/// One item's stored score.
#[derive(Clone, Debug, PartialEq)]
pub struct StoredScore {
    pub pos: i64,
    pub missing: bool,
    pub score: ItemScore,
}

/// A query of submissions with their team's name: `select!("WHERE ...")`.
macro_rules! select {
    ($rest:literal) => {
        concat!(
            "SELECT s.*, t.name AS team FROM submissions s JOIN teams t ON t.pk = s.team_pk ",
            $rest
        )
    };
}

// After `select!`, which they use.
mod record;
mod rules;
mod write_tx;
mod writer;
pub(super) use record::RecordRow;
pub use record::{NewSubmission, SubmissionRecord};
pub use rules::{ChangedRule, IdempotencyKey, QuotaRule, Refusal, Rules};
pub use write_tx::WriteTx;
pub use writer::{Stored, Writer};

/// The submission a team made with an idempotency key (as stored), on the pool or inside the
/// writer's transaction.
async fn by_key(
    db: impl sqlx::AnyExecutor<'_>,
    team_pk: i64,
    key: &IdempotencyKey,
) -> Result<Option<SubmissionRecord>> {
    sqlx::query_as::<_, RecordRow>(select!("WHERE s.team_pk = $1 AND s.idempotency_key = $2"))
        .bind(team_pk)
        .bind(key.stored())
        .fetch_optional(db)
        .await?
        .map(RecordRow::parse)
        .transpose()
}

/// A team's eval submissions (baselines excluded) since `day_start` and in all: what the quota
/// counts, before scoring and inside the writer's transaction.
/// With a phase, its submissions only: a challenge phase's quotas are its own.
async fn eval_counts(
    db: impl sqlx::AnyExecutor<'_>,
    team_pk: i64,
    day_start: &str,
    phase_pk: Option<i64>,
) -> Result<(u64, u64)> {
    let (today, total): (i64, i64) =
        match phase_pk {
            None => sqlx::query_as(
                "SELECT COALESCE(SUM(CASE WHEN created_at >= $1 THEN 1 ELSE 0 END), 0), COUNT(*) \
                 FROM submissions WHERE team_pk = $2 AND split = 'eval' AND baseline = 0",
            )
            .bind(day_start)
            .bind(team_pk)
            .fetch_one(db)
            .await?,
            Some(phase) => sqlx::query_as(
                "SELECT COALESCE(SUM(CASE WHEN created_at >= $1 THEN 1 ELSE 0 END), 0), COUNT(*) \
                 FROM submissions WHERE team_pk = $2 AND split = 'eval' AND baseline = 0 \
                 AND phase_pk = $3",
            )
            .bind(day_start)
            .bind(team_pk)
            .bind(phase)
            .fetch_one(db)
            .await?,
        };
    Ok((today as u64, total as u64))
}

/// The answer digests of a team's eval submissions (those that have them) to every version of
/// the benchmark that `version_pk` is a version of, by submission id: what the changed-answers
/// rule compares with. Digests are keyed by item id, so a submission to another version
/// compares on the eval items the two share.
async fn eval_answer_digests(
    db: impl sqlx::AnyExecutor<'_>,
    team_pk: i64,
    version_pk: i64,
) -> Result<Vec<(String, Vec<u8>)>> {
    Ok(sqlx::query_as(
        "SELECT s.id, s.answer_digests FROM submissions s \
         JOIN benchmark_versions v ON v.pk = s.version_pk \
         WHERE s.team_pk = $1 AND s.split = 'eval' AND s.answer_digests IS NOT NULL \
         AND v.benchmark = (SELECT benchmark FROM benchmark_versions WHERE pk = $2) ORDER BY s.pk",
    )
    .bind(team_pk)
    .bind(version_pk)
    .fetch_all(db)
    .await?)
}

impl Store {
    /// Stores a submission once `rules` hold, through the writer (`writer`): with others that
    /// queued meanwhile, in one transaction; returns after the commit that stored it.
    pub async fn insert_submission(&self, s: NewSubmission, rules: Rules) -> Result<Stored> {
        self.writer.store(s, rules).await
    }

    /// The submission a team made with an idempotency key, if any.
    pub async fn submission_by_key(
        &self,
        team_pk: i64,
        key: &IdempotencyKey,
    ) -> Result<Option<SubmissionRecord>> {
        by_key(&self.pool, team_pk, key).await
    }

    pub async fn submission(&self, id: &str) -> Result<SubmissionRecord> {
        sqlx::query_as::<_, RecordRow>(select!("WHERE s.id = $1"))
            .bind(id)
            .fetch_optional(&self.pool)
            .await?
            .map(RecordRow::parse)
            .transpose()?
            .ok_or_else(|| Error::NotFound(format!("no submission `{id}`")))
    }

    /// A submission's predictions as submitted: one JSON array.
    pub async fn submission_records(&self, submission_pk: i64) -> Result<String> {
        let blob: Vec<u8> =
            sqlx::query_scalar("SELECT predictions FROM submission_data WHERE submission_pk = $1")
                .bind(submission_pk)
                .fetch_optional(&self.pool)
                .await?
                .ok_or_else(|| {
                    Error::internal(format!("submission {submission_pk} has no predictions"))
                })?;
        tokio::task::spawn_blocking(move || packed::unpack_predictions(&blob))
            .await
            .map_err(Error::internal)?
    }

    /// The per-item scores of a submission, in item order: every item of its split.
    pub async fn item_scores(&self, submission_pk: i64) -> Result<Vec<StoredScore>> {
        let (version_pk, split, blob): (i64, String, Vec<u8>) = sqlx::query_as(
            "SELECT s.version_pk, s.split, d.scores FROM submissions s \
             JOIN submission_data d ON d.submission_pk = s.pk WHERE s.pk = $1",
        )
        .bind(submission_pk)
        .fetch_optional(&self.pool)
        .await?
        .ok_or_else(|| Error::internal(format!("submission {submission_pk} has no scores")))?;
        let items = self.split_items(version_pk, &split).await?;
        packed::unpack_scores(&blob, &items)
            .map_err(|e| Error::internal(format!("submission {submission_pk}: {e}")))
    }

    /// The items of a version's split as `(position, id)`, in order: the order a packed
    /// submission's scores are in.
    pub(super) async fn split_items(
        &self,
        version_pk: i64,
        split: &str,
    ) -> Result<Vec<(i64, String)>> {
        Ok(sqlx::query_as(
            "SELECT pos, id FROM items WHERE version_pk = $1 AND split = $2 ORDER BY pos",
        )
        .bind(version_pk)
        .bind(split)
        .fetch_all(&self.pool)
        .await?)
    }

    /// A team's evaluation submissions: since `day_start` (a stored timestamp), and in all.
    pub async fn eval_counts(
        &self,
        team_pk: i64,
        day_start: &str,
        phase_pk: Option<i64>,
    ) -> Result<(u64, u64)> {
        eval_counts(&self.pool, team_pk, day_start, phase_pk).await
    }

    /// A team's own submissions (baselines excluded) by split: since `day_start` (a stored
    /// timestamp), and in all.
    pub async fn team_split_counts(
        &self,
        team_pk: i64,
        day_start: &str,
    ) -> Result<Vec<(Split, u64, u64)>> {
        let rows: Vec<(String, i64, i64)> = sqlx::query_as(
            "SELECT split, COALESCE(SUM(CASE WHEN created_at >= $1 THEN 1 ELSE 0 END), 0), COUNT(*) FROM submissions \
             WHERE team_pk = $2 AND baseline = 0 GROUP BY split",
        )
        .bind(day_start)
        .bind(team_pk)
        .fetch_all(&self.pool)
        .await?;
        rows.into_iter()
            .map(|(split, today, total)| {
                Ok((
                    split.parse().map_err(Error::internal)?,
                    today as u64,
                    total as u64,
                ))
            })
            .collect()
    }

    /// A page of a team's submissions, newest first: `limit` of them made before the team's
    /// submission `before` (from the newest when `None`); `None` when `before` is not one of
    /// the team's submissions.
    pub async fn team_submissions(
        &self,
        team_pk: i64,
        before: Option<&str>,
        limit: u32,
    ) -> Result<Option<Vec<SubmissionRecord>>> {
        let before_pk = match before {
            None => i64::MAX,
            Some(id) => {
                match sqlx::query_scalar::<_, i64>(
                    "SELECT pk FROM submissions WHERE id = $1 AND team_pk = $2",
                )
                .bind(id)
                .bind(team_pk)
                .fetch_optional(&self.pool)
                .await?
                {
                    Some(pk) => pk,
                    None => return Ok(None),
                }
            }
        };
        let rows: Vec<RecordRow> = sqlx::query_as(select!(
            "WHERE s.team_pk = $1 AND s.pk < $2 ORDER BY s.pk DESC LIMIT $3"
        ))
        .bind(team_pk)
        .bind(before_pk)
        .bind(i64::from(limit))
        .fetch_all(&self.pool)
        .await?;
        rows.into_iter()
            .map(RecordRow::parse)
            .collect::<Result<_>>()
            .map(Some)
    }

    /// The answer digests of a team's earlier eval submissions of a version (those that have
    /// them), by submission id.
    pub async fn eval_answer_digests(
        &self,
        team_pk: i64,
        version_pk: i64,
    ) -> Result<Vec<(String, Vec<u8>)>> {
        eval_answer_digests(&self.pool, team_pk, version_pk).await
    }

    /// The submissions a leaderboard may rank: public, not hidden, of one version and split.
    pub async fn board(&self, version_pk: i64, split: Split) -> Result<Vec<SubmissionRecord>> {
        let rows: Vec<RecordRow> = sqlx::query_as(select!(
            "WHERE s.version_pk = $1 AND s.split = $2 AND s.public = 1 AND s.hidden = 0 ORDER BY s.pk"
        ))
        .bind(version_pk)
        .bind(split.as_str())
        .fetch_all(&self.pool)
        .await?;
        rows.into_iter().map(RecordRow::parse).collect()
    }

    /// Sets the flags only an administrator may set. Here and in `WriteTx`'s updates a column
    /// already holding the value is not written: every written row bumps its board's
    /// generation (migrations, `board_updated`), and a no-op would make the leaderboards and
    /// breakdowns of its split compute again for nothing.
    pub async fn set_flags(
        &self,
        pk: i64,
        baseline: Option<bool>,
        hidden: Option<bool>,
    ) -> Result<()> {
        if let Some(b) = baseline {
            sqlx::query("UPDATE submissions SET baseline = $1 WHERE pk = $2 AND baseline <> $1")
                .bind(i64::from(b))
                .bind(pk)
                .execute(&self.pool)
                .await?;
        }
        if let Some(h) = hidden {
            sqlx::query("UPDATE submissions SET hidden = $1 WHERE pk = $2 AND hidden <> $1")
                .bind(i64::from(h))
                .bind(pk)
                .execute(&self.pool)
                .await?;
        }
        Ok(())
    }

    /// Every submission's pk, version, split, coordinate mode and raw predictions, for rescoring.
    pub async fn all_predictions(&self) -> Result<Vec<(i64, i64, Split, CoordMode, String)>> {
        let rows: Vec<(i64, i64, String, String, Vec<u8>)> = sqlx::query_as(
            "SELECT s.pk, s.version_pk, s.split, s.coord_mode, d.predictions FROM submissions s
             JOIN submission_data d ON d.submission_pk = s.pk ORDER BY s.pk",
        )
        .fetch_all(&self.pool)
        .await?;
        rows.into_iter()
            .map(|(pk, version_pk, split, coord_mode, predictions)| {
                Ok((
                    pk,
                    version_pk,
                    split.parse().map_err(Error::internal)?,
                    coord_mode.parse().map_err(Error::internal)?,
                    packed::unpack_predictions(&predictions)?,
                ))
            })
            .collect()
    }

    /// Replaces a submission's scores (after a parameter change), in one transaction.
    pub async fn replace_scores(
        &self,
        pk: i64,
        fingerprint: &str,
        row: &Row,
        scores: &[StoredScore],
    ) -> Result<()> {
        let blob = packed::pack_scores(scores)?;
        let mut tx = self.pool.begin().await?;
        sqlx::query("UPDATE submission_data SET scores = $1 WHERE submission_pk = $2")
            .bind(blob)
            .bind(pk)
            .execute(&mut *tx)
            .await?;
        sqlx::query(
            "UPDATE submissions SET fingerprint = $1, row = $2, metrics = $3 WHERE pk = $4",
        )
        .bind(fingerprint)
        .bind(serde_json::to_string(row).map_err(Error::internal)?)
        .bind(crate::metrics::METRICS_VERSION)
        .bind(pk)
        .execute(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(())
    }
}
