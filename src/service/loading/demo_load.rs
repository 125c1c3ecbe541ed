//! Loading the built-in demo benchmark: generating its bundle into a staging folder, importing
//! it (or finding it imported, by this server's earlier start or another server), and storing
//! its baselines' submissions under the baselines team, each step safe to run again.

use super::{BASELINE_TEAM, DEMO_LOADING, SceneRule};
use crate::bundle::{self, Bundle};
use crate::demo::{self, Baseline, DemoBundle};
use crate::domain::{CoordMode, Split};
use crate::error::{Error, Result};
use crate::service::{BenchmarkRef, ModelInfo, Service, SubmitRequest, Submitted, Team};
use crate::store::BenchmarkVersion;
use serde_json::Value;
use std::path::Path;

impl Service {
    pub(super) async fn load_demo(&self, seed: u64) -> Result<()> {
        let started = std::time::Instant::now();
        // Marked before the first write and cleared after the last: a load cut short (the
        // server stopped, or was killed) is finished by the next start. Every step can run
        // again: the import is skipped when its version is stored, and each baseline has an
        // idempotency key, so a second run replays it.
        self.inner.store.set_flag(DEMO_LOADING).await?;
        let staging = Staging(
            Path::new(&self.inner.media.config.root)
                .join(format!(".demo-staging-{}", std::process::id())),
        );
        let (generated, loaded) = generate_demo(seed, staging.0.clone()).await?;
        let version = self.demo_version(&staging.0, &loaded).await?;
        drop(staging);
        let team = self.baseline_team().await?;
        for (baseline, predictions) in generated.baselines {
            self.store_baseline(&team, &version, baseline, predictions)
                .await?;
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

    /// The demo's stored version: imported from `dir` unless a start before this one imported
    /// it already.
    async fn demo_version(&self, dir: &Path, loaded: &Bundle) -> Result<BenchmarkVersion> {
        let stored = self
            .inner
            .store
            .version(&loaded.info.id, Some(&loaded.info.version))
            .await
            .ok();
        if let Some(version) = stored {
            return Ok(version);
        }
        let imported = self
            .import_bundle(
                dir,
                loaded,
                SceneRule::Checked {
                    file: "samples.jsonl",
                },
                |_| {},
            )
            .await;
        match imported {
            Ok(version) => Ok(version),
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
                    Ok(version)
                }
                Err(_) => Err(e),
            },
        }
    }

    /// The team that owns the baselines, made on the first load.
    async fn baseline_team(&self) -> Result<Team> {
        match self.inner.store.create_team(BASELINE_TEAM).await {
            Ok((team, _token)) => Ok(team),
            Err(crate::store::StoreError::Conflict(_)) => self
                .inner
                .store
                .teams()
                .await?
                .into_iter()
                .find(|t| t.name == BASELINE_TEAM)
                .ok_or_else(|| Error::Internal("the baselines team vanished".into())),
            Err(e) => Err(e.into()),
        }
    }

    /// Stores one baseline's eval submission, public and flagged a baseline, under an
    /// idempotency key of its model name, so that a second load replays it.
    async fn store_baseline(
        &self,
        team: &Team,
        version: &BenchmarkVersion,
        baseline: Baseline,
        predictions: Vec<Value>,
    ) -> Result<()> {
        let request = SubmitRequest {
            split: Split::Eval,
            model: baseline_model(baseline),
            coord_mode: CoordMode::Norm01,
            public: true,
            predictions: crate::submission::Records::from_values(predictions, "predictions"),
        };
        let key = format!("demo-baseline-{}", baseline.model_name());
        match self
            .store_submission(
                team,
                &BenchmarkRef {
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
        Ok(())
    }
}

/// Generates the demo bundle into `dir` and reads it back as a bundle, on the blocking pool.
async fn generate_demo(seed: u64, dir: std::path::PathBuf) -> Result<(DemoBundle, Bundle)> {
    tokio::task::spawn_blocking(move || {
        let generated = demo::generate(seed);
        demo::write(&generated, &dir).map_err(Error::internal)?;
        let loaded =
            bundle::load(&dir).map_err(|e| Error::internal_while("loading the demo bundle", e))?;
        Ok::<_, Error>((generated, loaded))
    })
    .await
    .map_err(Error::internal)?
}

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
