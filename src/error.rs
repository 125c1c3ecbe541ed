//! The one error type of the use cases. Each transport maps it with an exhaustive match (HTTP
//! status and the error body in `http`, `tonic::Status` in `grpc`); an internal error's cause is
//! logged where it is mapped and never shown to the client.

use crate::bundle::FieldError;
use std::fmt;

/// One invalid field of a request: the record (an item id, or a line), the field, the problem.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, utoipa::ToSchema)]
pub struct Detail {
    /// The record the problem is in: an item id, or `line N` of a predictions file.
    pub record: String,
    pub field: String,
    pub message: String,
}

impl From<FieldError> for Detail {
    fn from(e: FieldError) -> Self {
        Detail {
            record: format!("{}:{}", e.file, e.line),
            field: e.field,
            message: e.message,
        }
    }
}

/// What went wrong, in the terms of the use cases.
#[derive(Debug)]
pub enum Error {
    /// The request is malformed: not JSON, a bad parameter, a bad cursor (400).
    BadRequest(String),
    /// No or an unknown token (401).
    Unauthenticated,
    /// The caller may not do this (403).
    Forbidden(String),
    /// No such benchmark, item, submission or team (404).
    NotFound(String),
    /// The request conflicts with what is stored: a second import of one version, a reused
    /// idempotency key with another request, a team name taken (409).
    Conflict(String),
    /// The body is larger than `server.body_limit_mb` (413).
    TooLarge(String),
    /// A route asked with a method it does not take (HTTP 405).
    MethodNotAllowed(String),
    /// Records of the request are invalid, each named (422).
    Invalid {
        message: String,
        details: Vec<Detail>,
    },
    /// A quota is used up; the next attempt is allowed after `retry_after` seconds, or never
    /// when the total is used up (429).
    QuotaExceeded {
        message: String,
        retry_after: Option<u64>,
    },
    /// A client did not send its request body within `server.body_timeout_s` (408).
    Timeout(String),
    /// The database or the media root has no space left: nothing was stored, and the same
    /// request succeeds once an operator has made room (503).
    StorageFull(String),
    /// Anything else (500). The cause is for the log only.
    Internal(String),
}

impl Error {
    pub fn internal(cause: impl fmt::Display) -> Error {
        Error::Internal(cause.to_string())
    }

    pub fn invalid(message: impl Into<String>, details: Vec<Detail>) -> Error {
        Error::Invalid {
            message: message.into(),
            details,
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::BadRequest(m)
            | Error::Forbidden(m)
            | Error::NotFound(m)
            | Error::Conflict(m)
            | Error::TooLarge(m)
            | Error::MethodNotAllowed(m)
            | Error::Timeout(m)
            | Error::StorageFull(m)
            | Error::Internal(m) => f.write_str(m),
            Error::Unauthenticated => f.write_str("a valid bearer token is required"),
            Error::Invalid { message, details } => {
                write!(f, "{message}")?;
                for d in details {
                    write!(f, "\n  {}: {}: {}", d.record, d.field, d.message)?;
                }
                Ok(())
            }
            Error::QuotaExceeded { message, .. } => f.write_str(message),
        }
    }
}

impl std::error::Error for Error {}

impl From<sqlx::Error> for Error {
    fn from(e: sqlx::Error) -> Self {
        // SQLITE_FULL (13) is the disk, not a bug: say so instead of `internal`.
        let full = match &e {
            sqlx::Error::Database(d) => d.code().as_deref() == Some("13"),
            sqlx::Error::Io(io) => io.kind() == std::io::ErrorKind::StorageFull,
            _ => false,
        };
        if full {
            tracing::error!(cause = %e, "the database's disk is full");
            return Error::StorageFull(STORAGE_FULL.into());
        }
        Error::Internal(format!("database: {e}"))
    }
}

/// What a client is told when the disk is full (the path stays in the log).
pub const STORAGE_FULL: &str =
    "storage full: the server has no space left to store this; nothing was stored, try again later";

impl From<sqlx::migrate::MigrateError> for Error {
    fn from(e: sqlx::migrate::MigrateError) -> Self {
        Error::Internal(format!("database migration: {e}"))
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::Error;
    use sqlx::Connection;

    /// A real SQLite database that runs out of room (`max_page_count`, as a full disk does)
    /// is `storage full`, not `internal`.
    #[tokio::test]
    async fn a_full_database_is_storage_full() {
        let mut db = sqlx::SqliteConnection::connect("sqlite::memory:")
            .await
            .unwrap();
        sqlx::query("CREATE TABLE t (b BLOB)")
            .execute(&mut db)
            .await
            .unwrap();
        sqlx::query("PRAGMA max_page_count = 8")
            .execute(&mut db)
            .await
            .unwrap();
        let full = sqlx::query("INSERT INTO t VALUES (zeroblob(1000000))")
            .execute(&mut db)
            .await
            .unwrap_err();
        let e = Error::from(full);
        assert!(matches!(e, Error::StorageFull(_)), "{e:?}");
        assert!(e.to_string().starts_with("storage full"));
    }
}
