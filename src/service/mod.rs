//! The use cases of chronograph, the one place both transports (and the command line) call:
//! listing benchmarks and items, submitting and reading submissions, leaderboards and
//! comparisons, scoring without storing. Every rule that protects the benchmark is enforced
//! here: eval truth is never returned, quotas and ownership are checked, scores are computed
//! only by `metrics`.

use crate::config::Config;
use crate::domain::Split;
use crate::error::{Error, Result};
use crate::metrics::{ScoringSet, ScoringSetBuilder};
use crate::store::Store;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::sync::Arc;
use tokio::sync::Mutex;

mod admin;
mod auth;
mod breakdowns;
mod cache;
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
mod submissions;
mod submit;
mod teams;
mod versions;
pub use auth::bearer_token;
// Who calls, as the store keeps teams: the transports name them through the service.
pub use crate::domain::ModelInfo;
pub use crate::store::{BenchmarkVersion, Scope, Team};
pub use breakdowns::{Breakdown, BreakdownRow};
pub use items::{DEFAULT_PAGE, ItemView, ItemsPage, MAX_PAGE};
use leaderboards::BoardKey;
pub use leaderboards::{BoardFilter, BoardRow, Comparison, FigureDelta, Leaderboard, RunFilter};
pub use loading::SceneRule;
pub use media::MediaNames;
pub use phases::{
    FinalRanking, FinalRow, PhaseChange, PhaseSpec, PhaseState, PhaseView, TeamPhase,
};
pub use prompts::media_url;
pub use queries::{QueryBatch, QueryRewards};
pub use requests::{
    BoardQuery, BreakdownQuery, DEFAULT_COORD_MODE, ItemQuery, PromptQuery, from_text,
};
pub use rewards::{LabelledReply, RewardReply, VersionUsed};
pub use score::ScoreReply;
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

struct Inner {
    store: Store,
    config: Config,
    /// Scoring sets by benchmark version, built on first use (versions never change): one
    /// cell per version, so that the first load of one version (seconds, for a large one)
    /// makes only the callers of that version wait, and it is loaded once however many ask.
    sets: std::sync::Mutex<HashMap<i64, Arc<tokio::sync::OnceCell<Arc<ScoringSet>>>>>,
    /// The served names of each version's media, built on first use.
    media_names: std::sync::RwLock<HashMap<i64, Arc<MediaNames>>>,
    /// Held while a version's media names are built, so that they are built once.
    media_names_building: Mutex<()>,
    /// Leaderboards by what they rank, at the board generation of their version and split.
    boards: cache::GenerationCache<BoardKey, Leaderboard>,
    /// Breakdowns (`breakdown`), likewise.
    breakdowns: cache::GenerationCache<breakdowns::BreakdownKey, Breakdown>,
    /// The output lengths of each submission read so far, by its key: its predictions never
    /// change, so they are read once.
    output_lengths: Mutex<HashMap<i64, Arc<crate::metrics::breakdown::OutputLengths>>>,
    telemetry: crate::telemetry::Telemetry,
    /// Set while the demo benchmark is being loaded: not ready yet.
    loading: std::sync::atomic::AtomicBool,
    /// Benchmarks served their current version only (`versions::sealed`).
    sealed: tokio::sync::OnceCell<std::collections::HashSet<String>>,
    /// The key of the eval split's bootstrap resamples (`leaderboards::eval_bootstrap`).
    eval_secret: tokio::sync::OnceCell<String>,
    /// The private part of each phase's eval items, by version and phase (`phases`).
    private_parts: Mutex<HashMap<(i64, i64), phases::PrivateMask>>,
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
    pub fn new(store: Store, config: Config) -> Service {
        Service {
            inner: Arc::new(Inner {
                store,
                config,
                sets: std::sync::Mutex::new(HashMap::new()),
                media_names: std::sync::RwLock::new(HashMap::new()),
                media_names_building: Mutex::new(()),
                boards: cache::GenerationCache::new(),
                breakdowns: cache::GenerationCache::new(),
                output_lengths: Mutex::new(HashMap::new()),
                telemetry: crate::telemetry::Telemetry::default(),
                loading: std::sync::atomic::AtomicBool::new(false),
                sealed: tokio::sync::OnceCell::new(),
                eval_secret: tokio::sync::OnceCell::new(),
                private_parts: Mutex::new(HashMap::new()),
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
        self.inner.store.backup(path).await
    }

    /// Closes the store's connections, so that the process exits with its database whole.
    pub async fn close(&self) {
        self.inner.store.close().await
    }

    pub fn config(&self) -> &Config {
        &self.inner.config
    }

    /// The metrics the transports record into and `/metrics` renders.
    /// Refuses a change on a read-only replica (`server.read_only`).
    pub fn writable(&self) -> Result<()> {
        if self.inner.config.server.read_only {
            Err(Error::Forbidden(
                "this server is a read-only replica (server.read_only): send submissions and \
                 other changes to the writer"
                    .into(),
            ))
        } else {
            Ok(())
        }
    }

    pub fn telemetry(&self) -> &crate::telemetry::Telemetry {
        &self.inner.telemetry
    }

    /// The scoring set of a version, built on first use.
    pub async fn scoring_set(&self, version: &BenchmarkVersion) -> Result<Arc<ScoringSet>> {
        let cell = self
            .inner
            .sets
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .entry(version.pk)
            .or_default()
            .clone();
        // A load that fails leaves the cell empty: the next caller tries again.
        cell.get_or_try_init(|| self.load_scoring_set(version.pk))
            .await
            .cloned()
    }

    async fn load_scoring_set(&self, version_pk: i64) -> Result<Arc<ScoringSet>> {
        // A page of rows at a time is parsed and prepared on a blocking thread, so that
        // neither every row nor every parsed item is ever held, only the set being built.
        const PAGE: i64 = 512;
        let mut builder = ScoringSetBuilder::new(self.inner.config.metrics.clone());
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
        let demo_may_load = self.inner.config.demo.load && !self.inner.config.server.read_only;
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
