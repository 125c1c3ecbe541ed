//! Loading benchmarks: importing a validated bundle with its media (the `import` command), and
//! the built-in demo benchmark with its baseline submissions, which `serve` loads on an empty
//! database before it reports ready.

use super::{ModelInfo, Service, SubmitRequest, Submitted};
use crate::bundle::{self, Bundle};
use crate::demo::{self, Baseline};
use crate::domain::{CoordMode, Split};
use crate::error::{Error, Result};
use crate::store::BenchmarkVersion;
use std::path::Path;
use std::sync::atomic::Ordering;

/// Whether an import checks the split rule against the benchmark's stored versions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SceneRule {
    /// Refuse a bundle whose scenes a stored version has in another split; `file` names where
    /// the bundle's samples were read in the errors.
    Checked { file: &'static str },
    /// `import --allow-shared-scenes`: the conformance bundles break the rule on purpose.
    Allowed,
}

/// The team that owns the demo's baseline submissions.
pub const BASELINE_TEAM: &str = "baselines";

impl Service {
    /// Imports a bundle read from `source`: refuses an id and version that exist, copies the
    /// media into a folder of its own under `media.root/{id}/` (calling `progress` per file),
    /// then stores every record in one transaction. On failure it removes what it copied and
    /// nothing else; a copy left by an import that was killed is removed by the next import or
    /// start (`sweep_abandoned_media`).
    pub async fn import_bundle(
        &self,
        source: &Path,
        bundle: &Bundle,
        scenes: SceneRule,
        progress: impl FnMut(u64),
    ) -> Result<BenchmarkVersion> {
        self.writable()?;
        let store = &self.inner.store;
        if store
            .version(&bundle.info.id, Some(&bundle.info.version))
            .await
            .is_ok()
        {
            return Err(Error::Conflict(format!(
                "benchmark `{}` version `{}` is imported already; give the bundle a new version",
                bundle.info.id, bundle.info.version
            )));
        }
        if let SceneRule::Checked { file } = scenes {
            let stored = store.stored_scenes(&bundle.info.id).await?;
            let shared = bundle::shared_scenes_across(&bundle.samples, &stored, file);
            if !shared.is_empty() {
                let (n, are) = match shared.len() {
                    1 => ("1 scene".to_string(), "is"),
                    n => (format!("{n} scenes"), "are"),
                };
                return Err(Error::invalid(
                    format!(
                        "{n} of the bundle {are} in another split in a stored version of `{}`; \
                         nothing was imported",
                        bundle.info.id
                    ),
                    shared
                        .into_iter()
                        .map(|e| crate::error::Detail {
                            record: e.file,
                            field: e.field,
                            message: e.message,
                        })
                        .collect(),
                ));
            }
        }
        self.sweep_abandoned_media().await?;
        let claim = MediaClaim::new(
            Path::new(&self.inner.config.media.root),
            &bundle.info.id,
            &bundle.info.version,
        )?;
        let copied = bundle::copy_media(source, bundle, &claim.dir, &claim.prefix, progress)
            .map_err(|e| {
                if e.is_out_of_space() {
                    // Only an operator imports (the command, or the demo at start), so the
                    // message names the folder to make room in.
                    tracing::error!(cause = %e, "the media root's disk is full");
                    Error::StorageFull(format!(
                        "storage full: no space left under the media root {} to copy the \
                         bundle's media; nothing was imported",
                        self.inner.config.media.root
                    ))
                } else {
                    Error::internal_while("copying the media", e)
                }
            });
        let imported = match copied {
            Ok(media) => store.import(bundle, &media).await,
            Err(e) => Err(e),
        };
        // All or nothing: on failure the media this import copied go too, and only they.
        claim.release(imported.is_ok());
        imported
    }

    /// Removes media folders that an import copied and never stored, because it was killed: a
    /// folder whose lock file no process holds and that no media row refers to. Returns how
    /// many it removed. Imports in progress hold their locks, so they are never touched.
    pub async fn sweep_abandoned_media(&self) -> Result<usize> {
        let root = Path::new(&self.inner.config.media.root);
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

    /// Loads the demo benchmark and its baselines if the database holds no benchmark yet;
    /// returns whether it did. Readiness is withheld while it runs.
    pub async fn load_demo_if_empty(&self) -> Result<bool> {
        if !self.demo_pending().await? {
            return Ok(false);
        }
        self.inner.loading.store(true, Ordering::SeqCst);
        let loaded = self.load_demo(self.inner.config.demo.seed).await;
        self.inner.loading.store(false, Ordering::SeqCst);
        loaded.map(|()| true)
    }

    /// Whether `load_demo_if_empty` would load the demo: `demo.load` is on, the server writes,
    /// and the database holds no benchmark yet, or a demo load was cut short (a server stopped
    /// while it ran left the benchmark without its baselines, and no later start finished it).
    pub async fn demo_pending(&self) -> Result<bool> {
        Ok(self.inner.config.demo.load
            && !self.inner.config.server.read_only
            && (self.inner.store.versions().await?.is_empty()
                || self
                    .inner
                    .store
                    .deployment_secret(DEMO_LOADING)
                    .await?
                    .is_some()))
    }

    /// Whether no demo load is marked as under way or cut short.
    pub(super) async fn demo_flag_clear(&self) -> bool {
        self.inner
            .store
            .deployment_secret(DEMO_LOADING)
            .await
            .is_ok_and(|flag| flag.is_none())
    }

    async fn load_demo(&self, seed: u64) -> Result<()> {
        let started = std::time::Instant::now();
        // Marked before the first write and cleared after the last: a load cut short (the
        // server stopped, or was killed) is finished by the next start. Every step can run
        // again: the import is skipped when its version is stored, and each baseline has an
        // idempotency key, so a second run replays it.
        self.inner.store.set_flag(DEMO_LOADING).await?;
        let staging = Staging(
            Path::new(&self.inner.config.media.root)
                .join(format!(".demo-staging-{}", std::process::id())),
        );
        let dir = staging.0.clone();
        let (generated, loaded) = tokio::task::spawn_blocking(move || {
            let generated = demo::generate(seed);
            demo::write(&generated, &dir).map_err(Error::internal)?;
            let loaded = bundle::load(&dir)
                .map_err(|e| Error::internal_while("loading the demo bundle", e))?;
            Ok::<_, Error>((generated, loaded))
        })
        .await
        .map_err(Error::internal)??;
        let stored = self
            .inner
            .store
            .version(&loaded.info.id, Some(&loaded.info.version))
            .await
            .ok();
        let version = match stored {
            Some(version) => version,
            None => {
                let imported = self
                    .import_bundle(
                        &staging.0,
                        &loaded,
                        SceneRule::Checked {
                            file: "samples.jsonl",
                        },
                        |_| {},
                    )
                    .await;
                match imported {
                    Ok(version) => version,
                    // Another server on the same PostgreSQL database started at the same
                    // moment and imported the demo first: the baselines are replays for it.
                    Err(e) => match self
                        .inner
                        .store
                        .version(&loaded.info.id, Some(&loaded.info.version))
                        .await
                    {
                        Ok(version) => {
                            tracing::info!(cause = %e, "another server imported the demo benchmark first");
                            version
                        }
                        Err(_) => return Err(e),
                    },
                }
            }
        };
        drop(staging);
        let team = match self.inner.store.create_team(BASELINE_TEAM).await {
            Ok((team, _token)) => team,
            Err(Error::Conflict(_)) => self
                .inner
                .store
                .teams()
                .await?
                .into_iter()
                .find(|t| t.name == BASELINE_TEAM)
                .ok_or_else(|| Error::Internal("the baselines team vanished".into()))?,
            Err(e) => return Err(e),
        };
        for (baseline, predictions) in generated.baselines {
            let request = SubmitRequest {
                split: Split::Eval,
                model: baseline_model(baseline),
                coord_mode: CoordMode::Norm01,
                public: true,
                predictions,
            };
            let key = format!("demo-baseline-{}", baseline.model_name());
            match self
                .store_submission(
                    &team,
                    &super::BenchmarkRef {
                        id: version.benchmark.clone(),
                        version: Some(version.version.clone()),
                    },
                    request,
                    Some(&key),
                    true,
                )
                .await?
            {
                Submitted::Created(reply) | Submitted::Replayed(reply) => {
                    tracing::info!(submission = %reply.id, model = baseline.model_name(), overall = reply.row.overall, "baseline stored");
                }
            }
        }
        self.inner.store.clear_flag(DEMO_LOADING).await?;
        tracing::info!(
            benchmark = %version.benchmark,
            version = %version.version,
            seconds = started.elapsed().as_secs_f64(),
            "demo benchmark loaded"
        );
        Ok(())
    }
}

/// The flag a demo load in progress (or cut short) leaves in the database.
const DEMO_LOADING: &str = "demo-loading";

/// The folder the demo bundle is written to, removed when the load is done with it, however it
/// ends (a load cancelled at shutdown too).
struct Staging(std::path::PathBuf);

impl Drop for Staging {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn baseline_model(b: Baseline) -> ModelInfo {
    ModelInfo {
        name: b.model_name().into(),
        params: None,
        kind: Some("baseline".into()),
        url: None,
        description: Some(b.description().into()),
        ..ModelInfo::default()
    }
}

/// An import's claim on the media folder it copies into: `{id}/{version}.{random}`, which no
/// other import uses, and beside it `{id}/.{version}.{random}.importing`, a lock file held while
/// the import runs. The operating system drops the lock when the process dies, however it dies,
/// so a later sweep can tell an abandoned copy from one in progress.
struct MediaClaim {
    dir: std::path::PathBuf,
    lock_path: std::path::PathBuf,
    _lock: std::fs::File,
    /// `stored_as` of its files starts with this and `/`.
    prefix: String,
}

const CLAIM_SUFFIX: &str = ".importing";

impl MediaClaim {
    fn new(root: &Path, id: &str, version: &str) -> Result<MediaClaim> {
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
    fn release(self, stored: bool) {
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
