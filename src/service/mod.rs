//! The use cases of chronograph, the one place both transports (and the command line) call:
//! listing benchmarks and items, submitting and reading submissions, leaderboards and
//! comparisons, scoring without storing. Every rule that protects the benchmark is enforced
//! here: eval truth is never returned, quotas and ownership are checked, scores are computed
//! only by `metrics`.

use crate::domain::Split;
use crate::error::{Error, Result};
use crate::metrics::{ScoringSet, ScoringSetBuilder};
use crate::store::Store;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::Arc;

mod admin;
mod auth;
mod breakdowns;
mod cache;
mod components;
mod items;
mod leaderboards;
mod loading;
mod media;
mod model;
mod phases;
mod prompts;
mod queries;
mod requests;
mod rewards;
mod score;
mod settings;
mod submissions;
mod submit;
mod teams;
mod versions;
pub use auth::bearer_token;
// Who calls, as the store keeps teams: the transports name them through the service.
pub use crate::domain::ModelInfo;
pub use crate::store::{BenchmarkVersion, Scope, Team};
pub use breakdowns::{Breakdown, BreakdownRow};
pub use components::{MediaConfig, QuotaConfig, RewardsConfig};
pub use items::{DEFAULT_PAGE, ItemView, ItemsPage, MAX_PAGE};
pub use leaderboards::{BoardFilter, BoardRow, Comparison, FigureDelta, Leaderboard, RunFilter};
pub use loading::SceneRule;
pub use media::MediaNames;
pub use phases::{
    FinalRanking, FinalRow, PhaseChange, PhaseSpec, PhaseState, PhaseView, TeamPhase,
};
pub use prompts::{media_url, render_item};
pub use queries::{QueryBatch, QueryRewards};
pub use requests::{
    BoardQuery, BreakdownQuery, DEFAULT_COORD_MODE, ItemQuery, PromptQuery, from_text,
};
pub use rewards::{LabelledReply, RewardReply, VersionUsed};
pub use score::ScoreReply;
pub use settings::{AdminConfig, DemoConfig, ServerConfig, ServiceConfig};
pub use submissions::{SubmissionItem, SubmissionPatch, SubmissionView, SubmittedRecord};
pub use submit::{DryRunReply, MAX_DETAILS, SubmitReply, SubmitRequest, Submitted};
pub use teams::{
    DEFAULT_SUBMISSIONS_PAGE, MAX_SUBMISSIONS_PAGE, SplitQuota, SubmissionsPage, TeamView,
};
pub use versions::BenchmarkRef;

/// The splits whose items may be shown with their ground truth.
pub const OPEN_SPLITS: [Split; 2] = [Split::Sft, Split::Rl];

/// The state every request shares: cloned into the HTTP router and the gRPC services.
#[derive(Clone)]
pub struct Service {
    inner: Arc<Inner>,
}

/// The façade's state: the store, the sections the façade reads itself, and the components,
/// each with its own section and caches (`components`).
struct Inner {
    store: Store,
    /// The transports' section, which they read through `Service::server`; the service reads
    /// `read_only` of it.
    server: ServerConfig,
    admin: AdminConfig,
    demo: DemoConfig,
    /// Versions, their resolution and their scoring sets.
    catalog: components::Catalog,
    /// The media root and the served names of each version's media.
    media: components::Media,
    /// Leaderboards, breakdowns, output lengths and the phases' private parts.
    boards: components::Boards,
    /// The quotas.
    submissions: components::Submissions,
    /// The reward limits.
    rewards: components::Rewards,
    telemetry: crate::telemetry::Telemetry,
    /// Set while the demo benchmark is being loaded: not ready yet.
    loading: std::sync::atomic::AtomicBool,
}

/// A benchmark version and its item counts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct BenchmarkSummary {
    pub id: String,
    pub name: String,
    pub version: String,
    pub description: String,
    pub metrics: String,
    /// Whether requests that name no version are served this one (`benchmark promote`).
    pub current: bool,
    /// Item counts by split.
    #[schema(value_type = BTreeMap<String, u64>)]
    pub splits: BTreeMap<Split, u64>,
}

impl Service {
    /// The service over `store`, configured by `config` (the entry point's `Config` converts
    /// into a `ServiceConfig`).
    pub fn new(store: Store, config: impl Into<ServiceConfig>) -> Service {
        let config = config.into();
        Service {
            inner: Arc::new(Inner {
                store,
                catalog: components::Catalog::new(config.metrics),
                media: components::Media::new(config.media),
                boards: components::Boards::new(
                    config.leaderboard,
                    config.quotas.eval_min_breakdown_items,
                ),
                submissions: components::Submissions::new(config.quotas),
                rewards: components::Rewards::new(config.rewards),
                server: config.server,
                admin: config.admin,
                demo: config.demo,
                telemetry: crate::telemetry::Telemetry::default(),
                loading: std::sync::atomic::AtomicBool::new(false),
            }),
        }
    }

    /// The store, for the tests' own set-up (importing a crafted bundle, reading a row). The
    /// entry point never reaches around the use cases with it: it calls `backup` and `close`.
    #[doc(hidden)]
    pub fn store(&self) -> &Store {
        &self.inner.store
    }

    /// Writes a consistent copy of the database to `path` (`chronograph backup`).
    pub async fn backup(&self, path: &std::path::Path) -> Result<()> {
        Ok(self.inner.store.backup(path).await?)
    }

    /// Closes the store's connections, so that the process exits with its database whole.
    pub async fn close(&self) {
        self.inner.store.close().await
    }

    /// The `[server]` section, which the transports and the accept loop are bounded by.
    pub fn server(&self) -> &ServerConfig {
        &self.inner.server
    }

    /// Where imported bundles' media are kept (`media.root`).
    pub fn media_root(&self) -> &str {
        &self.inner.media.config.root
    }

    /// Refuses a change on a read-only replica (`server.read_only`).
    pub fn writable(&self) -> Result<()> {
        if self.inner.server.read_only {
            Err(Error::Forbidden(
                "this server is a read-only replica (server.read_only): send submissions and \
                 other changes to the writer"
                    .into(),
            ))
        } else {
            Ok(())
        }
    }

    /// The metrics the transports record into and `/metrics` renders.
    pub fn telemetry(&self) -> &crate::telemetry::Telemetry {
        &self.inner.telemetry
    }

    /// The scoring set of a version, built on first use.
    pub async fn scoring_set(&self, version: &BenchmarkVersion) -> Result<Arc<ScoringSet>> {
        self.inner
            .catalog
            .scoring_set(version.pk, self.load_scoring_set(version.pk))
            .await
    }

    async fn load_scoring_set(&self, version_pk: i64) -> Result<Arc<ScoringSet>> {
        // A page of rows at a time is parsed and prepared on a blocking thread, so that
        // neither every row nor every parsed item is ever held, only the set being built.
        const PAGE: i64 = 512;
        let mut builder = ScoringSetBuilder::new(self.inner.catalog.metrics.clone());
        let mut after = -1;
        loop {
            let page = self
                .inner
                .store
                .bench_item_page(version_pk, after, PAGE)
                .await?;
            let Some(&(last, _)) = page.last() else { break };
            after = last;
            builder = tokio::task::spawn_blocking(move || -> Result<ScoringSetBuilder> {
                for (_, row) in page {
                    builder.push(&row.parse()?);
                }
                Ok(builder)
            })
            .await
            .map_err(Error::internal)??;
        }
        Ok(Arc::new(builder.finish()))
    }

    /// A stop flag for blocking work done for a request, and the guard that sets it when the
    /// request's future is dropped (its client disconnected, or its gRPC call was cancelled):
    /// the work checks the flag between items and ends within one item's work.
    pub(super) fn stop_when_dropped(&self, kind: &'static str) -> (StopOnDrop, Stop) {
        let flag = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let cancelled = self
            .inner
            .telemetry
            .work_cancelled
            .get_or_create(&crate::telemetry::WorkLabels { kind: kind.into() })
            .clone();
        (StopOnDrop(flag.clone()), Stop { flag, cancelled })
    }

    /// Readiness: the database answers, a benchmark is loaded and no demo load is under way
    /// or left to finish (a server stopped mid-load left the benchmark without its baselines:
    /// the next start is ready once it has stored them).
    pub async fn ready(&self) -> bool {
        if self.inner.loading.load(std::sync::atomic::Ordering::SeqCst)
            || !self.inner.store.ping().await
            || !self
                .inner
                .store
                .versions()
                .await
                .is_ok_and(|v| !v.is_empty())
        {
            return false;
        }
        // With a benchmark stored, the demo is pending only while its flag is set: read the
        // flag alone rather than `demo_pending`, which would list the versions again.
        let demo_may_load = self.inner.demo.load && !self.inner.server.read_only;
        !demo_may_load || self.demo_flag_clear().await
    }
}

/// Sets its flag when dropped: held by the request's future while its blocking work runs.
pub(super) struct StopOnDrop(Arc<std::sync::atomic::AtomicBool>);

impl Drop for StopOnDrop {
    fn drop(&mut self) {
        self.0.store(true, std::sync::atomic::Ordering::Relaxed);
    }
}

/// What blocking work checks: the flag, and the counter it bumps when it stops early.
pub(super) struct Stop {
    pub(super) flag: Arc<std::sync::atomic::AtomicBool>,
    cancelled: prometheus_client::metrics::counter::Counter,
}

impl Stop {
    /// `work` stopped early: counted, and the error its (gone) caller would have got.
    pub(super) fn stopped(&self) -> Error {
        self.cancelled.inc();
        Error::internal("the work was cancelled: its client went away")
    }
}
