//! The store: one SQLite file through sqlx (WAL, foreign keys on, a busy timeout), its schema
//! only ever changed by `migrations/`. Every query of the project is here. Ground truth is kept
//! in `truth` columns that the public queries never select.

mod benchmarks;
pub mod packed;
mod submissions;
mod teams;

pub use benchmarks::{BenchmarkVersion, ItemRow, ListedMedia, StoredItem, split_item};
pub use packed::Packed;
pub use submissions::{
    ChangedCheck, NewSubmission, QuotaCheck, Rules, Stored, StoredScore, SubmissionRecord, WriteTx,
    key_reused,
};
pub use teams::{Scope, Team};

use crate::error::{Error, Result};
use sqlx::sqlite::{
    SqliteConnectOptions, SqliteJournalMode, SqlitePool, SqlitePoolOptions, SqliteSynchronous,
};
use std::path::Path;
use std::str::FromStr;
use std::time::Duration;

static MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("./migrations");

/// The database, shared by every request and command.
#[derive(Clone, Debug)]
pub struct Store {
    pool: SqlitePool,
    /// The one task that writes submissions, in groups (`submissions::Writer`).
    writer: submissions::Writer,
}

impl Store {
    /// Opens (creating if need be) the database file and brings its schema up to date.
    pub async fn open(path: &Path) -> Result<Store> {
        let options = SqliteConnectOptions::from_str(&format!("sqlite://{}", path.display()))
            .map_err(Error::internal)?
            .create_if_missing(true)
            .journal_mode(SqliteJournalMode::Wal)
            // FULL: a commit is on disk before the reply that acknowledges it.
            .synchronous(SqliteSynchronous::Full)
            .foreign_keys(true)
            .busy_timeout(Duration::from_secs(10));
        let pool = SqlitePoolOptions::new()
            .max_connections(8)
            .connect_with(options)
            .await
            .map_err(|e| {
                Error::internal(format!("cannot open the database {}: {e}", path.display()))
            })?;
        // Two processes opening one new database at once (two imports, a command beside a
        // starting server) would both run the migrations, and the second fail on a table the
        // first created: they take turns by a lock file beside the database. Where it cannot
        // be made (a replica's read-only folder), nothing migrates there anyway.
        let lock = migration_lock(path).await?;
        MIGRATOR.run(&pool).await?;
        let store = Store {
            writer: submissions::Writer::spawn(pool.clone()),
            pool,
        };
        let converted = store.convert_legacy().await?;
        if converted > 0 {
            tracing::info!(
                converted,
                "stored submissions converted to the packed form (migration 0008)"
            );
        }
        drop(lock);
        Ok(store)
    }

    /// Whether the database answers.
    /// Whether the database answers and the submission writer runs.
    pub async fn ping(&self) -> bool {
        self.writer.is_running() && sqlx::query("SELECT 1").execute(&self.pool).await.is_ok()
    }

    /// Writes a consistent copy of the database to `path` with `VACUUM INTO`, while the server
    /// keeps serving: the copy is one read transaction's view, compacted, with no WAL beside it.
    /// `path` must not exist yet.
    pub async fn backup(&self, path: &Path) -> Result<()> {
        if path.exists() {
            return Err(Error::Conflict(format!(
                "the backup file {} already exists; choose a new path",
                path.display()
            )));
        }
        let target = path.to_str().ok_or_else(|| {
            Error::BadRequest(format!("the backup path {} is not UTF-8", path.display()))
        })?;
        sqlx::query("VACUUM INTO ?")
            .bind(target)
            .execute(&self.pool)
            .await
            .map_err(|e| Error::internal(format!("backup to {target} failed: {e}")))?;
        Ok(())
    }

    /// The generation of a version's leaderboards for a split: it changes with every change to
    /// that split's submissions, from any process (migration 0004).
    pub async fn board_generation(
        &self,
        version_pk: i64,
        split: crate::domain::Split,
    ) -> Result<i64> {
        let value: Option<(i64,)> = sqlx::query_as(
            "SELECT value FROM board_generations WHERE version_pk = ? AND split = ?",
        )
        .bind(version_pk)
        .bind(split.as_str())
        .fetch_optional(&self.pool)
        .await?;
        Ok(value.map_or(0, |(v,)| v))
    }

    /// `PRAGMA integrity_check`: `ok`, or the problems SQLite found.
    pub async fn integrity_check(&self) -> Result<String> {
        let rows: Vec<(String,)> = sqlx::query_as("PRAGMA integrity_check")
            .fetch_all(&self.pool)
            .await?;
        Ok(rows
            .into_iter()
            .map(|(r,)| r)
            .collect::<Vec<_>>()
            .join("; "))
    }

    pub async fn close(&self) {
        self.pool.close().await;
    }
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

/// The lock that serializes migrations of the database at `path` across processes: the file
/// `DATABASE.migrate-lock`, locked until the returned handle is dropped; `None` where the file
/// cannot be created.
async fn migration_lock(path: &Path) -> Result<Option<std::fs::File>> {
    let lock_path = format!("{}.migrate-lock", path.display());
    let Ok(file) = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&lock_path)
    else {
        return Ok(None);
    };
    tokio::task::spawn_blocking(move || file.lock().map(|()| Some(file)))
        .await
        .map_err(Error::internal)?
        .map_err(|e| Error::internal(format!("cannot lock {lock_path}: {e}")))
}
