//! Submissions in the store. A submission, its raw predictions and its per-item scores (packed,
//! `store::packed`) are written in one transaction by the writer (`store::writer`), so an
//! acknowledged submission is there whole after a crash and an unacknowledged one leaves nothing
//! behind.

use super::packed::{self, Packed};
use super::{Store, now};
use crate::domain::{CoordMode, ItemScore, ModelInfo, Row, Split};
use crate::error::{Error, Result};
use serde_json::Value;

/// One item's stored score.
#[derive(Clone, Debug, PartialEq)]
pub struct StoredScore {
    pub pos: i64,
    pub missing: bool,
    pub score: ItemScore,
}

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
    pub idempotency_key: Option<String>,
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

/// A query of submissions with their team's name: `select!("WHERE ...")`.
macro_rules! select {
    ($rest:literal) => {
        concat!(
            "SELECT s.*, t.name AS team FROM submissions s JOIN teams t ON t.pk = s.team_pk ",
            $rest
        )
    };
}

/// A submission's row as `select!` reads it: by `try_get`, so that a missing column or a value
/// of another type is an error, not a panic.
#[derive(sqlx::FromRow)]
pub(super) struct RecordRow {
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
    pub(super) fn parse(self) -> Result<SubmissionRecord> {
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

/// The submission a team made with an idempotency key (as stored), on the pool or inside the
/// writer's transaction.
async fn by_key(
    db: impl sqlx::AnyExecutor<'_>,
    team_pk: i64,
    key: &str,
) -> Result<Option<SubmissionRecord>> {
    sqlx::query_as::<_, RecordRow>(select!("WHERE s.team_pk = $1 AND s.idempotency_key = $2"))
        .bind(team_pk)
        .bind(key)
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

/// The refusal of a request that reuses the Idempotency-Key `sent` (as the client sent it) of
/// the stored submission `first`.
pub fn key_reused(sent: &str, first: &str) -> Error {
    Error::Conflict(format!(
        "Idempotency-Key `{sent}` was used for another request ({first})"
    ))
}

/// Submissions a transaction of the conversion of migration 0008 converts.
const CONVERT_BATCH: usize = 64;

mod writer;
pub use writer::{ChangedCheck, QuotaCheck, Rules, Stored, Writer};

impl Store {
    /// Stores a submission once `rules` hold, through the writer (`writer`): with others that
    /// queued meanwhile, in one transaction; returns after the commit that stored it.
    pub async fn insert_submission(&self, s: NewSubmission, rules: Rules) -> Result<Stored> {
        self.writer.store(s, rules).await
    }

    /// Converts the submissions stored before migration 0008 (an `item_scores` row per item and
    /// their `submission_predictions` record) into the packed form, one transaction per
    /// submission, deleting the old rows; returns how many it converted. A conversion cut short
    /// resumes at the next call: a submission is converted or not at all.
    pub(super) async fn convert_legacy(&self) -> Result<usize> {
        let pks: Vec<i64> = sqlx::query_scalar(
            "SELECT s.pk FROM submissions s WHERE NOT EXISTS \
             (SELECT 1 FROM submission_data d WHERE d.submission_pk = s.pk) ORDER BY s.pk",
        )
        .fetch_all(&self.pool)
        .await?;
        if pks.is_empty() {
            return Ok(0);
        }
        // Said before it starts: a large database takes a while, and nothing listens meanwhile.
        say!(
            "converting {} stored submissions to the packed form (migration 0008) ...",
            pks.len()
        );
        let mut splits = std::collections::HashMap::new();
        // CONVERT_BATCH submissions a transaction: one fsync per batch, not per submission.
        for (done, batch) in pks.chunks(CONVERT_BATCH).enumerate() {
            let mut tx = self.begin_immediate().await?;
            for &pk in batch {
                self.convert_one(&mut tx, pk, &mut splits).await?;
            }
            tx.commit().await?;
            let converted = ((done + 1) * CONVERT_BATCH).min(pks.len());
            if converted.is_multiple_of(CONVERT_BATCH * 16) || converted == pks.len() {
                say!("  {converted} of {} converted", pks.len());
            }
        }
        Ok(pks.len())
    }

    /// Converts one submission stored before migration 0008, inside `tx`.
    async fn convert_one(
        &self,
        tx: &mut sqlx::Transaction<'static, sqlx::Any>,
        pk: i64,
        splits: &mut std::collections::HashMap<(i64, String), Vec<(i64, String)>>,
    ) -> Result<()> {
        let (id, version_pk, split): (String, i64, String) =
            sqlx::query_as("SELECT id, version_pk, split FROM submissions WHERE pk = $1")
                .bind(pk)
                .fetch_one(&mut **tx)
                .await?;
        let fail = |what: String| {
            Error::internal(format!(
                "cannot convert the stored submission `{id}` (migration 0008): {what}"
            ))
        };
        let records: String = sqlx::query_scalar(
            "SELECT records FROM submission_predictions WHERE submission_pk = $1",
        )
        .bind(pk)
        .fetch_optional(&mut **tx)
        .await?
        .ok_or_else(|| fail("it has no predictions".into()))?;
        let rows: Vec<(i64, i64, String)> = sqlx::query_as(
            "SELECT pos, missing, score FROM item_scores WHERE submission_pk = $1 ORDER BY pos",
        )
        .bind(pk)
        .fetch_all(&mut **tx)
        .await?;
        let key = (version_pk, split);
        if !splits.contains_key(&key) {
            let items = self.split_items(version_pk, &key.1).await?;
            splits.insert(key.clone(), items);
        }
        let items = &splits[&key];
        if rows.len() != items.len()
            || rows
                .iter()
                .zip(items)
                .any(|((stored, _, _), (pos, _))| stored != pos)
        {
            return Err(fail(format!(
                "{} item scores for the {} items of its split",
                rows.len(),
                items.len()
            )));
        }
        let scores = rows
            .into_iter()
            .map(|(pos, missing, score)| {
                Ok(StoredScore {
                    pos,
                    missing: missing != 0,
                    score: serde_json::from_str(&score)
                        .map_err(|e| fail(format!("a stored score: {e}")))?,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let packed = tokio::task::spawn_blocking(move || Packed::new(&records, &scores))
            .await
            .map_err(Error::internal)??;
        sqlx::query(
            "INSERT INTO submission_data (submission_pk, predictions, scores) VALUES ($1, $2, $3)",
        )
        .bind(pk)
        .bind(&packed.predictions)
        .bind(&packed.scores)
        .execute(&mut **tx)
        .await?;
        sqlx::query("DELETE FROM item_scores WHERE submission_pk = $1")
            .bind(pk)
            .execute(&mut **tx)
            .await?;
        sqlx::query("DELETE FROM submission_predictions WHERE submission_pk = $1")
            .bind(pk)
            .execute(&mut **tx)
            .await?;
        Ok(())
    }

    /// The submission a team made with an idempotency key, if any.
    pub async fn submission_by_key(
        &self,
        team_pk: i64,
        key: &str,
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
    /// submission `before` (from the newest when `None`). An id that is not the team's is a
    /// bad cursor.
    pub async fn team_submissions(
        &self,
        team_pk: i64,
        before: Option<&str>,
        limit: u32,
    ) -> Result<Vec<SubmissionRecord>> {
        let before_pk = match before {
            None => i64::MAX,
            Some(id) => sqlx::query_scalar::<_, i64>(
                "SELECT pk FROM submissions WHERE id = $1 AND team_pk = $2",
            )
            .bind(id)
            .bind(team_pk)
            .fetch_optional(&self.pool)
            .await?
            .ok_or_else(|| {
                Error::BadRequest(format!(
                    "query parameter `cursor`: `{id}` is not a cursor this listing gave"
                ))
            })?,
        };
        let rows: Vec<RecordRow> = sqlx::query_as(select!(
            "WHERE s.team_pk = $1 AND s.pk < $2 ORDER BY s.pk DESC LIMIT $3"
        ))
        .bind(team_pk)
        .bind(before_pk)
        .bind(i64::from(limit))
        .fetch_all(&self.pool)
        .await?;
        rows.into_iter().map(RecordRow::parse).collect()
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

/// One use case's reads and writes in one transaction (`Store::begin_write`): a submission's
/// changes by its owner (PATCH) are read, checked and written under one write lock, so that
/// they land together or not at all and no other writer comes between the check and the write.
pub struct WriteTx {
    pub(super) tx: sqlx::Transaction<'static, sqlx::Any>,
    dialect: super::Dialect,
}

impl Store {
    /// Begins a write transaction (`Store::begin_immediate`): on SQLite it holds the write
    /// lock from its first read; on PostgreSQL `WriteTx::submission` locks the row it reads.
    pub async fn begin_write(&self) -> Result<WriteTx> {
        Ok(WriteTx {
            tx: self.begin_immediate().await?,
            dialect: self.dialect,
        })
    }
}

impl WriteTx {
    /// Commits every change made through this transaction.
    pub async fn commit(self) -> Result<()> {
        self.tx.commit().await?;
        Ok(())
    }

    /// A submission by id, read inside the transaction; on PostgreSQL its row stays locked
    /// until the transaction ends, so that two servers' changes to it take turns.
    pub async fn submission(&mut self, id: &str) -> Result<SubmissionRecord> {
        let sql = match self.dialect {
            super::Dialect::Sqlite => select!("WHERE s.id = $1"),
            super::Dialect::Postgres => select!("WHERE s.id = $1 FOR UPDATE OF s"),
        };
        sqlx::query_as::<_, RecordRow>(sql)
            .bind(id)
            .fetch_optional(&mut *self.tx)
            .await?
            .map(RecordRow::parse)
            .transpose()?
            .ok_or_else(|| Error::NotFound(format!("no submission `{id}`")))
    }

    /// Sets a submission's visibility and model info (those given).
    pub async fn update_submission(
        &mut self,
        pk: i64,
        public: Option<bool>,
        model: Option<&ModelInfo>,
    ) -> Result<()> {
        if let Some(p) = public {
            sqlx::query("UPDATE submissions SET public = $1 WHERE pk = $2 AND public <> $1")
                .bind(i64::from(p))
                .bind(pk)
                .execute(&mut *self.tx)
                .await?;
        }
        if let Some(m) = model {
            sqlx::query("UPDATE submissions SET model = $1 WHERE pk = $2 AND model <> $1")
                .bind(serde_json::to_string(m).map_err(Error::internal)?)
                .bind(pk)
                .execute(&mut *self.tx)
                .await?;
        }
        Ok(())
    }

    /// Takes the team's lock for the rest of the transaction (PostgreSQL; SQLite's write lock
    /// is held already): the same lock the submission writer takes, so that two servers'
    /// changes to one team's submissions take turns. Taken first, before any row is read or
    /// written, so that it is always taken in the same order as the writer's.
    pub async fn lock_team(&mut self, team_pk: i64) -> Result<()> {
        super::advisory_locks(&mut self.tx, self.dialect, [team_pk]).await
    }

    /// Makes a submission its team's entry for its model name (as `record.model` names it), and
    /// no other of the team's submissions of that model name, version and split; or stops it
    /// being the entry. The unique index `submissions_one_entry` (migration 0012) holds the
    /// rule in the database: at most one marked row per team, version, split and name.
    pub async fn set_entry(&mut self, record: &SubmissionRecord, entry: bool) -> Result<()> {
        if entry {
            sqlx::query(
                "UPDATE submissions SET entry = 0, entry_key = NULL WHERE team_pk = $1 \
                 AND version_pk = $2 AND split = $3 AND entry_key = $4 AND pk <> $5",
            )
            .bind(record.team_pk)
            .bind(record.version_pk)
            .bind(record.split.as_str())
            .bind(&record.model.name)
            .bind(record.pk)
            .execute(&mut *self.tx)
            .await?;
            // Only a change is written: a no-op PATCH must not move the board's generation.
            sqlx::query(
                "UPDATE submissions SET entry = 1, entry_key = $1 WHERE pk = $2 \
                 AND (entry <> 1 OR entry_key IS NULL OR entry_key <> $1)",
            )
            .bind(&record.model.name)
            .bind(record.pk)
            .execute(&mut *self.tx)
            .await?;
        } else {
            sqlx::query(
                "UPDATE submissions SET entry = 0, entry_key = NULL WHERE pk = $1 AND entry <> 0",
            )
            .bind(record.pk)
            .execute(&mut *self.tx)
            .await?;
        }
        Ok(())
    }
}
