//! Write transactions of the use cases (`Store::begin_write`): a submission's changes by its
//! owner, and the phases' changes (`store::phases`), read, checked and written under one lock.

use super::super::{Dialect, Store};
use super::{RecordRow, SubmissionRecord};
use crate::domain::ModelInfo;
use crate::store::error::{Error, Result};

/// One use case's reads and writes in one transaction (`Store::begin_write`): a submission's
/// changes by its owner (PATCH) are read, checked and written under one write lock, so that
/// they land together or not at all and no other writer comes between the check and the write.
pub struct WriteTx {
    pub(in crate::store) tx: sqlx::Transaction<'static, sqlx::Any>,
    dialect: Dialect,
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
            Dialect::Sqlite => select!("WHERE s.id = $1"),
            Dialect::Postgres => select!("WHERE s.id = $1 FOR UPDATE OF s"),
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
        super::super::advisory_locks(&mut self.tx, self.dialect, [team_pk]).await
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
