//! Loading benchmarks: importing a validated bundle with its media (the `import` command), and
//! the built-in demo benchmark with its baseline submissions, which `serve` loads on an empty
//! database before it reports ready.

mod claim;
mod demo_load;

use super::Service;
use crate::bundle::{self, Bundle};
use crate::error::{Error, Result};
use crate::store::BenchmarkVersion;
use claim::MediaClaim;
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
            Path::new(&self.inner.media.config.root),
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
                        self.inner.media.config.root
                    ))
                } else {
                    Error::internal_while("copying the media", e)
                }
            });
        let imported = match copied {
            Ok(media) => store.import(bundle, &media).await.map_err(Error::from),
            Err(e) => Err(e),
        };
        // All or nothing: on failure the media this import copied go too, and only they.
        claim.release(imported.is_ok());
        // A new version may be the current one now.
        self.inner.rewards.forget_versions();
        imported
    }

    /// Loads the demo benchmark and its baselines if the database holds no benchmark yet;
    /// returns whether it did. Readiness is withheld while it runs.
    pub async fn load_demo_if_empty(&self) -> Result<bool> {
        if !self.demo_pending().await? {
            return Ok(false);
        }
        self.inner.loading.store(true, Ordering::SeqCst);
        let loaded = self.load_demo(self.inner.demo.seed).await;
        self.inner.loading.store(false, Ordering::SeqCst);
        loaded.map(|()| true)
    }

    /// Whether `load_demo_if_empty` would load the demo: `demo.load` is on, the server writes,
    /// and the database holds no benchmark yet, or a demo load was cut short (a server stopped
    /// while it ran left the benchmark without its baselines, and no later start finished it).
    pub async fn demo_pending(&self) -> Result<bool> {
        Ok(self.inner.demo.load
            && !self.inner.server.read_only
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
}

/// The flag a demo load in progress (or cut short) leaves in the database.
const DEMO_LOADING: &str = "demo-loading";
