//! Opening a store: connecting (SQLite set up the same on every connection, a PostgreSQL URL
//! tried once before a pool is made), bringing the schema up to date by the migrations, and
//! converting what a store of an older schema holds.

use super::migration::OnProgress;
use super::{Dialect, Location, Store, submissions};
use crate::store::error::{Error, Result};
use sqlx::any::{AnyConnectOptions, AnyPoolOptions};
use sqlx::{Connection, Executor};
use std::path::Path;
use std::str::FromStr;

static SQLITE_MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("./migrations");
static POSTGRES_MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("./migrations/postgres");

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
    // That is the disk, not a fault: worded and kinded as every other full disk is.
    if matches!(code.as_deref(), Some("13" | "4874")) {
        tracing::error!(cause = %e, "the database's disk is full");
        return Error::StorageFull(format!(
            "storage full: no space left on the disk of the database {} to open it; nothing \
             was stored, make room and run it again",
            location.shown()
        ));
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

impl Store {
    /// Opens (creating if need be) the SQLite database file and brings its schema up to date.
    pub async fn open(path: &Path) -> Result<Store> {
        Store::connect(&Location::Sqlite(path.to_path_buf())).await
    }

    /// Opens the store at `location` (creating a SQLite file if need be) and brings its schema
    /// up to date.
    pub async fn connect(location: &Location) -> Result<Store> {
        Store::connect_with_progress(location, &super::migration::log_progress).await
    }

    /// `connect`, telling `progress` how a conversion of older stored data goes (a large
    /// database takes a while to convert, and a person at a terminal wants to know).
    pub async fn connect_with_progress(
        location: &Location,
        progress: OnProgress<'_>,
    ) -> Result<Store> {
        sqlx::any::install_default_drivers();
        match location {
            Location::Sqlite(path) => connect_sqlite(location, path, progress).await,
            Location::Postgres(url) => connect_postgres(location, url).await,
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

/// Opens the SQLite file at `path` (`location`), migrates it and converts what an older schema
/// left (migration 0008).
async fn connect_sqlite(
    location: &Location,
    path: &Path,
    progress: OnProgress<'_>,
) -> Result<Store> {
    let cannot = |e: sqlx::Error| {
        Error::internal(format!(
            "cannot open the database {}: {e}",
            location.shown()
        ))
    };
    let options = AnyConnectOptions::from_str(&format!("sqlite://{}?mode=rwc", path.display()))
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
    let converted = store.convert_legacy(progress).await?;
    if converted > 0 {
        tracing::info!(
            converted,
            "stored submissions converted to the packed form (migration 0008)"
        );
    }
    drop(lock);
    Ok(store)
}

/// Connects to the PostgreSQL database at `url` (`location`) and migrates it.
async fn connect_postgres(location: &Location, url: &str) -> Result<Store> {
    let cannot = |e: sqlx::Error| {
        Error::internal(format!(
            "cannot open the database {}: {e}",
            location.shown()
        ))
    };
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
