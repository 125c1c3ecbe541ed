//! Backups and integrity checks: `VACUUM INTO` a file beside the target that is checked and
//! only then linked to the target's name, and SQLite's `PRAGMA integrity_check`.

use super::{Dialect, Store};
use crate::store::error::{Error, Result};
use sqlx::Connection;
use sqlx::any::AnyConnectOptions;
use std::path::{Path, PathBuf};
use std::str::FromStr;

impl Store {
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
            return Err(Error::BadInput(format!(
                "the backup path {} is not UTF-8",
                path.display()
            )));
        }
        if self.dialect == Dialect::Postgres {
            return Err(Error::BadInput(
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
