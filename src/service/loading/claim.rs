//! An import's claim on the media folder it copies into, held by a lock file the operating
//! system releases when the importing process dies, and the sweep that removes the folders of
//! imports that were killed before they stored anything.

use crate::bundle;
use crate::error::{Error, Result};
use crate::service::Service;
use std::path::Path;

impl Service {
    /// Removes media folders that an import copied and never stored, because it was killed: a
    /// folder whose lock file no process holds and that no media row refers to. Returns how
    /// many it removed. Imports in progress hold their locks, so they are never touched.
    pub async fn sweep_abandoned_media(&self) -> Result<usize> {
        let root = Path::new(&self.inner.media.config.root);
        let mut removed = 0;
        // Each claim's lock is held from the check to the removal, so the importer cannot be
        // back in between (a lock file, once free, never becomes an importer's again).
        for (lock_path, dir, prefix, _held) in MediaClaim::abandoned(root) {
            let gone = if self.inner.store.media_prefix_used(&prefix).await? {
                true
            } else {
                match std::fs::remove_dir_all(&dir) {
                    Ok(()) => {
                        removed += 1;
                        tracing::warn!(folder = %dir.display(), "removed the media of an import that did not finish");
                        true
                    }
                    Err(e) if e.kind() == std::io::ErrorKind::NotFound => true,
                    Err(e) => {
                        tracing::error!(folder = %dir.display(), error = %e, "cannot remove the media of an import that did not finish");
                        false
                    }
                }
            };
            // The lock file goes only with its folder, so a folder that could not be removed
            // is tried again at the next sweep.
            if gone {
                let _ = std::fs::remove_file(&lock_path);
            }
        }
        Ok(removed)
    }
}

/// An import's claim on the media folder it copies into: `{id}/{version}.{random}`, which no
/// other import uses, and beside it `{id}/.{version}.{random}.importing`, a lock file held while
/// the import runs. The operating system drops the lock when the process dies, however it dies,
/// so a later sweep can tell an abandoned copy from one in progress.
pub(super) struct MediaClaim {
    pub(super) dir: std::path::PathBuf,
    lock_path: std::path::PathBuf,
    _lock: std::fs::File,
    /// `stored_as` of its files starts with this and `/`.
    pub(super) prefix: String,
}

const CLAIM_SUFFIX: &str = ".importing";

impl MediaClaim {
    pub(super) fn new(root: &Path, id: &str, version: &str) -> Result<MediaClaim> {
        // Both are single safe path segments (bundle validation); checked again here because
        // this is where they become paths.
        for segment in [id, version] {
            bundle::validate::check_segment(segment).map_err(|m| {
                Error::BadRequest(format!("`{segment}` cannot name a media folder: {m}"))
            })?;
        }
        let mut bytes = [0u8; 6];
        getrandom::fill(&mut bytes).map_err(Error::internal)?;
        let name = format!("{version}.{}", hex::encode(bytes));
        let parent = root.join(id);
        std::fs::create_dir_all(&parent)
            .map_err(|e| Error::internal(format!("cannot create {}: {e}", parent.display())))?;
        // Locked under a name no sweep reads, then renamed: a sweep never sees the lock file
        // unlocked while its import lives (the lock stays with the file across the rename).
        let staging = parent.join(format!(".{name}.claiming"));
        let lock_path = parent.join(format!(".{name}{CLAIM_SUFFIX}"));
        let lock = std::fs::File::create_new(&staging)
            .map_err(|e| Error::internal(format!("cannot create {}: {e}", staging.display())))?;
        lock.lock()
            .map_err(|e| Error::internal(format!("cannot lock {}: {e}", staging.display())))?;
        std::fs::rename(&staging, &lock_path)
            .map_err(|e| Error::internal(format!("cannot rename {}: {e}", staging.display())))?;
        Ok(MediaClaim {
            dir: parent.join(&name),
            lock_path,
            _lock: lock,
            prefix: format!("{id}/{name}"),
        })
    }

    /// Removes the copy unless it was stored, then the lock file (dropping the lock).
    pub(super) fn release(self, stored: bool) {
        if !stored {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
        let _ = std::fs::remove_file(&self.lock_path);
    }

    /// Claims no process holds any more: (lock file, folder, stored_as prefix, the lock file
    /// now locked by the caller). Only names this module makes count
    /// (`.{version}.{12 hex}.importing`), so no stray file can point a sweep at another folder.
    fn abandoned(
        root: &Path,
    ) -> Vec<(
        std::path::PathBuf,
        std::path::PathBuf,
        String,
        std::fs::File,
    )> {
        let mut out = Vec::new();
        let Ok(benchmarks) = std::fs::read_dir(root) else {
            return out;
        };
        for benchmark in benchmarks.flatten() {
            let Ok(entries) = std::fs::read_dir(benchmark.path()) else {
                continue;
            };
            let id = benchmark.file_name().to_string_lossy().into_owned();
            for entry in entries.flatten() {
                let file = entry.file_name().to_string_lossy().into_owned();
                let Some(name) = file
                    .strip_prefix('.')
                    .and_then(|f| f.strip_suffix(CLAIM_SUFFIX))
                    .filter(|name| is_claim_name(name))
                else {
                    continue;
                };
                if bundle::validate::check_segment(&id).is_err() {
                    continue;
                }
                let Ok(lock) = std::fs::File::open(entry.path()) else {
                    continue;
                };
                if lock.try_lock().is_ok() {
                    out.push((
                        entry.path(),
                        benchmark.path().join(name),
                        format!("{id}/{name}"),
                        lock,
                    ));
                }
            }
        }
        out
    }
}

/// Whether a folder name is one `MediaClaim::new` makes: a version, `.`, 12 hex digits.
fn is_claim_name(name: &str) -> bool {
    name.rsplit_once('.').is_some_and(|(version, random)| {
        bundle::validate::check_segment(version).is_ok()
            && random.len() == 12
            && random.bytes().all(|b| b.is_ascii_hexdigit())
    })
}
