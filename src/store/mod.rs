//! The store: one SQLite file (WAL, foreign keys on, a busy timeout) or one PostgreSQL
//! database, through sqlx's `Any` driver, so that every query is written once, with `$N`
//! placeholders, which both accept. What differs between the two (how a writer takes its
//! lock, JSON paths, backups, the migrations) is in `Dialect`. The schema only ever changes by
//! `migrations/` (SQLite) and `migrations/postgres/`. Every query of the project is here.
//! Ground truth is kept in `truth` columns that the public queries never select.

mod benchmarks;
mod copy;
pub mod packed;
mod phases;
mod statement;
mod submissions;
mod teams;

pub use benchmarks::{BenchmarkVersion, ItemRow, ListedMedia, SampleFacts, StoredItem, split_item};
pub use packed::Packed;
pub use phases::{NewPhase, Part, Phase};
pub use submissions::{
    ChangedCheck, NewSubmission, QuotaCheck, Rules, Stored, StoredScore, SubmissionRecord, WriteTx,
    key_reused,
};
pub use teams::{Scope, Team};

use crate::error::{Error, Result};
use sqlx::AnyPool;
use sqlx::any::{AnyConnectOptions, AnyPoolOptions};
use sqlx::{Any, Connection, Executor, Transaction};
use std::path::{Path, PathBuf};
use std::str::FromStr;

static SQLITE_MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("./migrations");
static POSTGRES_MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("./migrations/postgres");

/// Which database the store is on, for the few statements that differ.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dialect {
    Sqlite,
    Postgres,
}

/// Where a store is: a SQLite file, or a PostgreSQL database by its URL.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Location {
    Sqlite(std::path::PathBuf),
    Postgres(String),
}

impl Location {
    /// `sqlite://PATH` or a bare path is a SQLite file; `postgres://…` or `postgresql://…` a
    /// PostgreSQL database.
    pub fn parse(url: &str) -> Result<Location> {
        if url.starts_with("postgres://") || url.starts_with("postgresql://") {
            Ok(Location::Postgres(url.to_string()))
        } else if let Some(path) = url.strip_prefix("sqlite://") {
            Ok(Location::Sqlite(path.into()))
        } else if url.contains("://") {
            Err(Error::BadRequest(format!(
                "database `{}`: not a sqlite:// or postgres:// URL",
                redact(url)
            )))
        } else {
            Ok(Location::Sqlite(url.into()))
        }
    }

    /// How the location may be shown in a log or an error: a PostgreSQL URL without its
    /// password.
    pub fn shown(&self) -> String {
        match self {
            Location::Sqlite(path) => path.display().to_string(),
            Location::Postgres(url) => redact(url),
        }
    }

    /// The location as a URL sqlx connects to (`sqlite://PATH` or the PostgreSQL URL as
    /// given, password included: not for logs, see [`Location::shown`]).
    pub fn url(&self) -> String {
        match self {
            Location::Sqlite(path) => format!("sqlite://{}", path.display()),
            Location::Postgres(url) => url.clone(),
        }
    }
}

/// A database URL without the password it may carry, as `user:PASSWORD@` or as a
/// `password=` parameter.
fn redact(url: &str) -> String {
    let (url, query) = match url.split_once('?') {
        Some((url, query)) => (url, Some(query)),
        None => (url, None),
    };
    let mut shown = redact_userinfo(url);
    if let Some(query) = query {
        let params: Vec<String> = query
            .split('&')
            .map(|p| match p.split_once('=') {
                Some((k, _)) if k.eq_ignore_ascii_case("password") => format!("{k}=***"),
                _ => p.to_string(),
            })
            .collect();
        shown.push('?');
        shown.push_str(&params.join("&"));
    }
    shown
}

fn redact_userinfo(url: &str) -> String {
    match (url.find("://"), url.rfind('@')) {
        (Some(scheme), Some(at)) if at > scheme => {
            let userinfo = &url[scheme + 3..at];
            let user = userinfo.split(':').next().unwrap_or("");
            if userinfo.contains(':') {
                format!("{}{user}:***{}", &url[..scheme + 3], &url[at..])
            } else {
                url.to_string()
            }
        }
        _ => url.to_string(),
    }
}

/// How every SQLite connection is set up. FULL: a commit is on disk before the reply that
/// acknowledges it. The busy timeout comes first, so that a connection opened beside a writer
/// waits for it instead of failing. `schema_version` reads the file's header, so a file that is
/// no database fails here rather than at the first query.
const SQLITE_CONNECTION_SETUP: &str = "PRAGMA busy_timeout = 10000; PRAGMA journal_mode = WAL; \
     PRAGMA synchronous = FULL; PRAGMA foreign_keys = ON; PRAGMA schema_version;";

/// Why a SQLite database cannot be opened, in SQLite's words, with what an operator can check
/// where SQLite says only "unable to open database file" (code 14).
fn sqlite_cannot_open(location: &Location, path: &Path, e: sqlx::Error) -> Error {
    let mut text = format!("cannot open the database {}: {e}", location.shown());
    let code = match &e {
        sqlx::Error::Database(d) => d.code().map(|c| c.into_owned()),
        _ => None,
    };
    // SQLITE_FULL, and SQLITE_IOERR_SHMSIZE (4874): the -shm file cannot grow on a full disk.
    if matches!(code.as_deref(), Some("13" | "4874")) {
        text.push_str(" (the disk is full: make room and run it again)");
    }
    if code.as_deref() == Some("14") {
        let folder = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        if !folder.is_dir() {
            text.push_str(&format!(
                " (the folder {} does not exist)",
                folder.display()
            ));
        } else {
            text.push_str(&format!(
                " (check that {} and the database file can be written)",
                folder.display()
            ));
        }
    }
    Error::internal(text)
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
    /// Opens (creating if need be) the SQLite database file and brings its schema up to date.
    pub async fn open(path: &Path) -> Result<Store> {
        Store::connect(&Location::Sqlite(path.to_path_buf())).await
    }

    /// Opens the store at `location` (creating a SQLite file if need be) and brings its schema
    /// up to date.
    pub async fn connect(location: &Location) -> Result<Store> {
        sqlx::any::install_default_drivers();
        let cannot = |e: sqlx::Error| {
            Error::internal(format!(
                "cannot open the database {}: {e}",
                location.shown()
            ))
        };
        match location {
            Location::Sqlite(path) => {
                let options =
                    AnyConnectOptions::from_str(&format!("sqlite://{}?mode=rwc", path.display()))
                        .map_err(cannot)?;
                // One connection first, set up as the pool's are: a file that is no database,
                // a damaged one or a read-only folder is said at once, with SQLite's words,
                // instead of as a pool that timed out after 30 s of retries.
                let cannot_sqlite = |e: sqlx::Error| sqlite_cannot_open(location, path, e);
                let mut first = sqlx::AnyConnection::connect_with(&options)
                    .await
                    .map_err(cannot_sqlite)?;
                first
                    .execute(SQLITE_CONNECTION_SETUP)
                    .await
                    .map_err(cannot_sqlite)?;
                first.close().await.map_err(cannot_sqlite)?;
                let pool = AnyPoolOptions::new()
                    .max_connections(8)
                    .after_connect(|conn, _| {
                        Box::pin(async move {
                            conn.execute(SQLITE_CONNECTION_SETUP).await?;
                            Ok(())
                        })
                    })
                    .connect_with(options)
                    .await
                    .map_err(cannot)?;
                // Two processes opening one new database at once (two imports, a command
                // beside a starting server) would both run the migrations, and the second
                // fail on a table the first created: they take turns by a lock file beside
                // the database. Where it cannot be made (a replica's read-only folder),
                // nothing migrates there anyway.
                let lock = migration_lock(path).await?;
                SQLITE_MIGRATOR
                    .run(&pool)
                    .await
                    .map_err(|e| migration_failed(location, e))?;
                let store = Store {
                    writer: submissions::Writer::spawn(pool.clone(), Dialect::Sqlite),
                    pool,
                    dialect: Dialect::Sqlite,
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
            Location::Postgres(url) => {
                let options = AnyConnectOptions::from_str(url).map_err(cannot)?;
                // One connection first, so that a refused connection or a wrong password is
                // said as it is, not as a pool that timed out.
                sqlx::AnyConnection::connect_with(&options)
                    .await
                    .map_err(cannot)?
                    .close()
                    .await
                    .map_err(cannot)?;
                let pool = AnyPoolOptions::new()
                    .max_connections(8)
                    .connect_with(options)
                    .await
                    .map_err(cannot)?;
                // sqlx's PostgreSQL migrator takes an advisory lock of its own: servers
                // starting together take turns.
                POSTGRES_MIGRATOR
                    .run(&pool)
                    .await
                    .map_err(|e| migration_failed(location, e))?;
                Ok(Store {
                    writer: submissions::Writer::spawn(pool.clone(), Dialect::Postgres),
                    pool,
                    dialect: Dialect::Postgres,
                })
            }
        }
    }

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

    /// Writes a consistent copy of the database to `path` with `VACUUM INTO`, while the server
    /// keeps serving: the copy is one read transaction's view, compacted, with no WAL beside it.
    /// `path` must not exist yet.
    pub async fn backup(&self, path: &Path) -> Result<()> {
        // Any entry counts, a dangling symbolic link too.
        if std::fs::symlink_metadata(path).is_ok() {
            return Err(Error::Conflict(format!(
                "the backup file {} already exists; choose a new path",
                path.display()
            )));
        }
        if path.to_str().is_none() {
            return Err(Error::BadRequest(format!(
                "the backup path {} is not UTF-8",
                path.display()
            )));
        }
        if self.dialect == Dialect::Postgres {
            return Err(Error::BadRequest(
                "backup copies a SQLite database; back up a PostgreSQL database with its own \
                 tools (pg_dump, or continuous archiving)"
                    .into(),
            ));
        }
        // Written beside the target under a name of its own, checked, and only then linked to
        // the target's name: a backup killed with -9 (or cut short by a full disk) leaves no
        // torn file where the backup is expected, only the partial file, which the next backup
        // beside it removes.
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "backup".into());
        let partial = path.with_file_name(format!(".{name}.partial-{}", std::process::id()));
        remove_stale_partials(path, &name);
        let _ = std::fs::remove_file(&partial);
        let target = partial.to_string_lossy().into_owned();
        let journal = PathBuf::from(format!("{target}-journal"));
        let discard = || {
            let _ = std::fs::remove_file(&partial);
            let _ = std::fs::remove_file(&journal);
        };
        let written = sqlx::query("VACUUM INTO $1")
            .bind(&target)
            .execute(&self.pool)
            .await;
        if let Err(e) = written {
            discard();
            // Named by the file asked for, not the partial one beside it.
            let cause = e.to_string().replace(&target, &path.display().to_string());
            return Err(match Error::from(e) {
                Error::StorageFull(_) => Error::StorageFull(format!(
                    "storage full: no space left for the backup {}; nothing was kept",
                    path.display()
                )),
                _ => Error::internal(format!("backup to {} failed: {cause}", path.display())),
            });
        }
        let check = match Self::integrity_check_file(&partial).await {
            Ok(check) => check,
            Err(e) => {
                discard();
                return Err(e);
            }
        };
        if check != "ok" {
            discard();
            return Err(Error::internal(format!(
                "the backup {} failed its integrity check: {check}; nothing was kept",
                path.display()
            )));
        }
        // A hard link fails if the target appeared meanwhile, where a rename would replace it.
        let linked = std::fs::hard_link(&partial, path);
        discard();
        linked.map_err(|e| match e.kind() {
            std::io::ErrorKind::AlreadyExists => Error::Conflict(format!(
                "the backup file {} already exists; choose a new path",
                path.display()
            )),
            _ => Error::internal(format!("cannot name the backup {}: {e}", path.display())),
        })
    }

    /// `PRAGMA integrity_check` of the SQLite file at `path`, opened read-only and alone: no
    /// migration, no lock file or WAL beside it (what `backup` checks its copy with).
    pub async fn integrity_check_file(path: &Path) -> Result<String> {
        sqlx::any::install_default_drivers();
        let options = AnyConnectOptions::from_str(&format!("sqlite://{}?mode=ro", path.display()))
            .map_err(|e| Error::internal(format!("cannot open {}: {e}", path.display())))?;
        let mut conn = sqlx::AnyConnection::connect_with(&options)
            .await
            .map_err(|e| Error::internal(format!("cannot open {}: {e}", path.display())))?;
        let rows: Vec<(String,)> = sqlx::query_as("PRAGMA integrity_check")
            .fetch_all(&mut conn)
            .await
            .map_err(|e| Error::internal(format!("cannot check {}: {e}", path.display())))?;
        let _ = conn.close().await;
        Ok(rows
            .into_iter()
            .map(|(r,)| r)
            .collect::<Vec<_>>()
            .join("; "))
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

    /// `PRAGMA integrity_check`: `ok`, or the problems SQLite found. PostgreSQL checks its
    /// pages itself (with data checksums, where enabled): `ok` when it answers.
    pub async fn integrity_check(&self) -> Result<String> {
        if self.dialect == Dialect::Postgres {
            sqlx::query("SELECT 1").execute(&self.pool).await?;
            return Ok("ok".into());
        }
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

/// Removes what backups to `path` killed before they finished left beside it: partial files
/// (`.NAME.partial-PID`) of processes that are no longer running.
fn remove_stale_partials(path: &Path, name: &str) {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let prefix = format!(".{name}.partial-");
    for entry in std::fs::read_dir(&dir).into_iter().flatten().flatten() {
        let file = entry.file_name().to_string_lossy().into_owned();
        let Some(pid) = file
            .strip_prefix(&prefix)
            .map(|rest| rest.trim_end_matches("-journal"))
            .and_then(|pid| pid.parse::<u32>().ok())
        else {
            continue;
        };
        // Where there is no /proc to tell, nothing is removed.
        let running = pid == std::process::id() || Path::new(&format!("/proc/{pid}")).exists();
        if Path::new("/proc/self").exists() && !running {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// A migration that failed, with its cause (an operator reads it on the terminal) and, on
/// PostgreSQL, what the user usually lacks.
fn migration_failed(location: &Location, e: sqlx::migrate::MigrateError) -> Error {
    let hint = match location {
        Location::Sqlite(_) => "",
        Location::Postgres(_) => {
            " (the user must own the database, or hold CREATE on its schema public: \
             ALTER DATABASE db OWNER TO user)"
        }
    };
    Error::internal(format!(
        "cannot bring the schema of {} up to date: {e}{hint}",
        location.shown()
    ))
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
