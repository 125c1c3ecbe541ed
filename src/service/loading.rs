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

/// The team that owns the demo's baseline submissions.
pub const BASELINE_TEAM: &str = "baselines";

impl Service {
    /// Imports a bundle read from `source`: refuses an id and version that exist, copies the
    /// media under `media.root/{id}/{version}/` (calling `progress` per file), then stores every
    /// record in one transaction. On failure the copied media are removed again.
    pub async fn import_bundle(
        &self,
        source: &Path,
        bundle: &Bundle,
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
        let prefix = format!("{}/{}", bundle.info.id, bundle.info.version);
        let dest = Path::new(&self.inner.config.media.root).join(&prefix);
        let media = bundle::copy_media(source, bundle, &dest, &prefix, progress)
            .map_err(|e| Error::Internal(e.to_string()))?;
        match store.import(bundle, &media).await {
            Ok(v) => Ok(v),
            Err(e) => {
                // All or nothing: the copied media go too.
                let _ = std::fs::remove_dir_all(&dest);
                Err(e)
            }
        }
    }

    /// Loads the demo benchmark and its baselines if the database holds no benchmark yet;
    /// returns whether it did. Readiness is withheld while it runs.
    pub async fn load_demo_if_empty(&self) -> Result<bool> {
        let config = &self.inner.config.demo;
        if !config.load
            || self.inner.config.server.read_only
            || !self.inner.store.versions().await?.is_empty()
        {
            return Ok(false);
        }
        self.inner.loading.store(true, Ordering::SeqCst);
        let loaded = self.load_demo(config.seed).await;
        self.inner.loading.store(false, Ordering::SeqCst);
        loaded.map(|()| true)
    }

    async fn load_demo(&self, seed: u64) -> Result<()> {
        let started = std::time::Instant::now();
        let staging = Path::new(&self.inner.config.media.root)
            .join(format!(".demo-staging-{}", std::process::id()));
        let dir = staging.clone();
        let (generated, loaded) = tokio::task::spawn_blocking(move || {
            let generated = demo::generate(seed);
            demo::write(&generated, &dir).map_err(Error::internal)?;
            let loaded = bundle::load(&dir).map_err(|e| Error::Internal(e.to_string()))?;
            Ok::<_, Error>((generated, loaded))
        })
        .await
        .map_err(Error::internal)??;
        let imported = self.import_bundle(&staging, &loaded, |_| {}).await;
        let _ = std::fs::remove_dir_all(&staging);
        let version = imported?;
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
            match self
                .store_submission(
                    &team,
                    &super::BenchmarkRef {
                        id: version.benchmark.clone(),
                        version: Some(version.version.clone()),
                    },
                    request,
                    None,
                    true,
                )
                .await?
            {
                Submitted::Created(reply) | Submitted::Replayed(reply) => {
                    tracing::info!(submission = %reply.id, model = baseline.model_name(), overall = reply.row.overall, "baseline stored");
                }
            }
        }
        tracing::info!(
            benchmark = %version.benchmark,
            version = %version.version,
            seconds = started.elapsed().as_secs_f64(),
            "demo benchmark loaded"
        );
        Ok(())
    }
}

fn baseline_model(b: Baseline) -> ModelInfo {
    ModelInfo {
        name: b.model_name().into(),
        params: None,
        kind: Some("baseline".into()),
        url: None,
        description: Some(b.description().into()),
    }
}
