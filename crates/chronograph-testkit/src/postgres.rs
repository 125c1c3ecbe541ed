//! The PostgreSQL server the tests may run on: a new database per test when
//! `CHRONOGRAPH_TEST_POSTGRES` is set, the store location and pool of a test, and the skip
//! notice when a PostgreSQL-only test has none.

use chronograph::store::Location;
use std::path::Path;

/// The PostgreSQL server the tests run on instead of SQLite files, when set:
/// `CHRONOGRAPH_TEST_POSTGRES=postgres://USER@HOST:PORT` (`.ci/test` starts one and sets it).
pub const POSTGRES_ENV: &str = "CHRONOGRAPH_TEST_POSTGRES";

/// The PostgreSQL server of `POSTGRES_ENV`, if the tests run on one.
pub fn test_postgres() -> Option<String> {
    std::env::var(POSTGRES_ENV)
        .ok()
        .filter(|s| !s.is_empty())
        .map(|s| s.trim_end_matches('/').to_string())
}

/// A new, empty database on the PostgreSQL server `server` (`postgres://USER@HOST:PORT`);
/// returns its URL.
pub async fn new_postgres_database(server: &str) -> String {
    use sqlx::Connection;
    let mut bytes = [0u8; 8];
    rand::fill(&mut bytes);
    let name = format!(
        "t_{}",
        bytes.iter().map(|b| format!("{b:02x}")).collect::<String>()
    );
    let mut admin = sqlx::PgConnection::connect(&format!("{server}/postgres"))
        .await
        .unwrap_or_else(|e| panic!("cannot reach the test PostgreSQL at {server}: {e}"));
    sqlx::raw_sql(sqlx::AssertSqlSafe(format!("CREATE DATABASE {name}")))
        .execute(&mut admin)
        .await
        .unwrap();
    admin.close().await.unwrap();
    format!("{server}/{name}")
}

/// Where a test's store is: a SQLite file in `dir`, or a new PostgreSQL database when the
/// tests run on one (`POSTGRES_ENV`).
pub async fn test_location(dir: &Path) -> Location {
    match test_postgres() {
        Some(server) => Location::Postgres(new_postgres_database(&server).await),
        None => Location::Sqlite(dir.join("chronograph.db")),
    }
}

/// A pool on a store's database beside the server's own (what an operator or a second
/// process would use).
pub async fn connect_pool(location: &Location) -> sqlx::AnyPool {
    sqlx::any::install_default_drivers();
    sqlx::AnyPool::connect(&location.url()).await.unwrap()
}

/// The test PostgreSQL server, or `None` (with a note naming `test`) when the tests run
/// without one; with `CHRONOGRAPH_REQUIRE_POSTGRES` set (as `.ci/test` sets it) a missing
/// server fails the test instead of skipping it.
pub fn postgres_or_skip(test: &str) -> Option<String> {
    let server = test_postgres();
    if server.is_none() {
        assert!(
            std::env::var_os("CHRONOGRAPH_REQUIRE_POSTGRES").is_none(),
            "CHRONOGRAPH_REQUIRE_POSTGRES is set but CHRONOGRAPH_TEST_POSTGRES is not"
        );
        eprintln!("{test}: skipped, CHRONOGRAPH_TEST_POSTGRES is not set (bash .ci/test sets it)");
    }
    server
}
