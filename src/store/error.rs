//! The store's own errors: what reading or writing the database came to, in the store's
//! terms (a row not there, a row that conflicts, input the database cannot hold, a full disk,
//! a fault), with no word of a transport. The service turns each into its own error by one
//! exhaustive conversion (`From<store::Error> for crate::error::Error`); a fault's cause stays
//! its source, so the log gets the whole chain.

pub use crate::error::{Cause, Detail};

/// What went wrong in the store.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// No such row: a benchmark, a version, a team, a submission.
    #[error("{0}")]
    NotFound(String),
    /// A write conflicts with what is stored: a version imported twice, a team name taken, a
    /// file in the way.
    #[error("{0}")]
    Conflict(String),
    /// Input the store does not take: a text with NUL on PostgreSQL, a path it cannot use,
    /// a request it cannot carry out as asked.
    #[error("{0}")]
    BadInput(String),
    /// Records of an import or a write are invalid, each named (in `Display` too, as the
    /// service's error shows them).
    #[error("{}", crate::error::invalid_text(message, details))]
    Invalid {
        message: String,
        details: Vec<Detail>,
    },
    /// The database or the media root has no space left; nothing was stored.
    #[error("{0}")]
    StorageFull(String),
    /// Anything else: a fault, with its cause as the source.
    #[error("{0}")]
    Internal(#[source] Cause),
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// A fault with its cause (an error, or a text saying what broke).
    pub fn internal(cause: impl Into<Cause>) -> Error {
        Error::Internal(cause.into())
    }

    /// A fault with what was being done, keeping the cause as its source.
    pub fn internal_while(doing: &'static str, cause: impl Into<Cause>) -> Error {
        Error::Internal(crate::error::while_doing(doing, cause))
    }

    pub fn invalid(message: impl Into<String>, details: Vec<Detail>) -> Error {
        Error::Invalid {
            message: message.into(),
            details,
        }
    }
}

impl From<Error> for crate::error::Error {
    fn from(e: Error) -> Self {
        use crate::error::Error as Service;
        match e {
            Error::NotFound(m) => Service::NotFound(m),
            Error::Conflict(m) => Service::Conflict(m),
            Error::BadInput(m) => Service::BadRequest(m),
            Error::Invalid { message, details } => Service::Invalid { message, details },
            Error::StorageFull(m) => Service::StorageFull(m),
            Error::Internal(cause) => Service::Internal(cause),
        }
    }
}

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
            return Error::StorageFull(crate::error::STORAGE_FULL.into());
        }
        // PostgreSQL's text holds no NUL (SQLSTATE 22021, character_not_in_repertoire): a
        // lookup or a record with one is the client's text, not a fault of the server.
        if let sqlx::Error::Database(d) = &e
            && d.code().as_deref() == Some("22021")
        {
            return Error::BadInput(
                "the request holds a NUL character (U+0000) in a name or id, which is not accepted"
                    .into(),
            );
        }
        Error::internal_while("database", e)
    }
}

impl From<sqlx::migrate::MigrateError> for Error {
    fn from(e: sqlx::migrate::MigrateError) -> Self {
        Error::internal_while("database migration", e)
    }
}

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
        let served = crate::error::Error::from(e);
        assert!(matches!(served, crate::error::Error::StorageFull(_)));
    }
}
