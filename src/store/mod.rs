//! The store: one SQLite file (WAL, foreign keys on, a busy timeout) or one PostgreSQL
//! database, through sqlx's `Any` driver, so that every query is written once, with `$N`
//! placeholders, which both accept. What differs between the two (how a writer takes its
//! lock, JSON paths, backups, the migrations) is in `Dialect`. The schema only ever changes by
//! `migrations/` (SQLite) and `migrations/postgres/`. Every query of the project is here.
//! Ground truth is kept in `truth` columns that the public queries never select.

mod backup;
mod benchmarks;
mod copy;
pub mod error;
mod location;
pub mod migration;
mod open;
pub mod packed;
mod phases;
mod secrets;
mod statement;
mod submissions;
mod teams;

pub use benchmarks::{BenchmarkVersion, ItemRow, ListedMedia, SampleFacts, StoredItem, split_item};
pub use error::Error as StoreError;
pub use location::Location;
pub use packed::Packed;
pub use phases::{NewPhase, Part, Phase};
pub use submissions::{
    ChangedRule, IdempotencyKey, NewSubmission, QuotaRule, Refusal, Rules, Stored, StoredScore,
    SubmissionRecord, WriteTx,
};
pub use teams::{Scope, Team};

use crate::store::error::Result;
use sqlx::AnyPool;
use sqlx::{Any, Transaction};

/// Which database the store is on, for the few statements that differ.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dialect {
    Sqlite,
    Postgres,
}

/// The PostgreSQL advisory lock key that serializes imports across servers (team keys, taken
/// by the submission writer, are team pks, all positive).
const IMPORT_LOCK: i64 = -1;

/// The database, shared by every request and command.
#[derive(Clone, Debug)]
pub struct Store {
    pool: AnyPool,
    dialect: Dialect,
    /// The one task that writes submissions, in groups (`submissions::Writer`).
    writer: submissions::Writer,
}

impl Store {
    /// Which database the store is on.
    pub fn dialect(&self) -> Dialect {
        self.dialect
    }

    /// Begins a transaction that writes: on SQLite with `BEGIN IMMEDIATE`, so that it holds
    /// the write lock from its first read (no read-then-write upgrade that a concurrent writer
    /// could make fail); on PostgreSQL with `BEGIN`, the callers taking the row or advisory
    /// locks their rule needs (`lock_teams`, `IMPORT_LOCK`).
    async fn begin_immediate(&self) -> Result<Transaction<'static, Any>> {
        begin_immediate(&self.pool, self.dialect).await
    }

    /// Whether the database answers and the submission writer runs.
    pub async fn ping(&self) -> bool {
        self.writer.is_running() && sqlx::query("SELECT 1").execute(&self.pool).await.is_ok()
    }

    /// The generation of a version's leaderboards for a split: it changes with every change to
    /// that split's submissions, from any process (migration 0004).
    pub async fn board_generation(
        &self,
        version_pk: i64,
        split: crate::domain::Split,
    ) -> Result<i64> {
        let value: Option<(i64,)> = sqlx::query_as(
            "SELECT value FROM board_generations WHERE version_pk = $1 AND split = $2",
        )
        .bind(version_pk)
        .bind(split.as_str())
        .fetch_optional(&self.pool)
        .await?;
        Ok(value.map_or(0, |(v,)| v))
    }

    pub async fn close(&self) {
        self.pool.close().await;
    }
}

/// Begins a writing transaction on `pool` (`Store::begin_immediate`).
async fn begin_immediate(pool: &AnyPool, dialect: Dialect) -> Result<Transaction<'static, Any>> {
    Ok(match dialect {
        Dialect::Sqlite => pool.begin_with("BEGIN IMMEDIATE").await?,
        Dialect::Postgres => pool.begin().await?,
    })
}

/// On PostgreSQL, takes the transaction-scoped advisory lock of each key, in ascending order
/// (so that two servers' transactions never wait on each other in a cycle); on SQLite, where
/// `BEGIN IMMEDIATE` holds the one write lock already, nothing.
async fn advisory_locks(
    tx: &mut sqlx::AnyConnection,
    dialect: Dialect,
    keys: impl IntoIterator<Item = i64>,
) -> Result<()> {
    if dialect == Dialect::Sqlite {
        return Ok(());
    }
    let keys: std::collections::BTreeSet<i64> = keys.into_iter().collect();
    for key in keys {
        // The function returns void, which sqlx's Any driver does not decode: select a number.
        sqlx::query("SELECT 1 FROM (SELECT pg_advisory_xact_lock($1)) AS l")
            .bind(key)
            .execute(&mut *tx)
            .await?;
    }
    Ok(())
}

/// A time as stored: RFC 3339 in UTC, whole seconds (`2026-12-12T21:55:00Z`), so that stored
/// times sort as text.
pub fn timestamp(t: time::OffsetDateTime) -> String {
    let t = t
        .to_offset(time::UtcOffset::UTC)
        .replace_nanosecond(0)
        .unwrap_or(t);
    t.format(&time::format_description::well_known::Rfc3339)
        .unwrap_or_else(|_| t.unix_timestamp().to_string())
}

/// The time now, as stored.
pub fn now() -> String {
    timestamp(time::OffsetDateTime::now_utc())
}
