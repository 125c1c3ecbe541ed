//! The use cases of chronograph, the one place both transports (and the command line) call:
//! listing benchmarks and items, submitting and reading submissions, leaderboards and
//! comparisons, scoring without storing. Every rule that protects the benchmark is enforced
//! here: eval truth is never returned, quotas and ownership are checked, scores are computed
//! only by `metrics`.

use crate::config::Config;
use crate::domain::{
    Cell, CoordMode, Domain, Figure, Horizon, ItemScore, PredictionBody, Row, Split,
};
use crate::error::{Detail, Error, Result};
use crate::metrics::aggregate::{self, Scored};
use crate::metrics::{self, ScoringSet};
use crate::store::{
    BenchmarkVersion, ItemFilter, NewSubmission, Scope, Store, StoredScore, SubmissionRecord, Team,
};
use crate::submission;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use sha2::{Digest, Sha256};
use std::collections::{BTreeMap, HashMap};
use std::sync::Arc;
use tokio::sync::Mutex;

mod loading;
mod media;
mod prompts;
mod rewards;
mod versions;
pub use media::MediaNames;
pub use prompts::media_url;
pub use rewards::{LabelledReply, RewardReply, VersionUsed};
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
    /// Scoring sets by benchmark version, built on first use (versions never change).
    sets: Mutex<HashMap<i64, Arc<ScoringSet>>>,
    /// The served names of each version's media, built on first use.
    media_names: std::sync::RwLock<HashMap<i64, Arc<MediaNames>>>,
    /// Held while a version's media names are built, so that they are built once.
    media_names_building: Mutex<()>,
    /// One lock per team, so that a quota check and the insert it allows are not interleaved.
    team_locks: Mutex<HashMap<i64, Arc<Mutex<()>>>>,
    /// Leaderboards by what they rank, with the board generation (of their version and split)
    /// they were computed at.
    boards: Mutex<HashMap<BoardKey, (i64, Arc<Leaderboard>)>>,
    /// One lock per leaderboard, so that concurrent requests for a stale one compute it once.
    board_locks: Mutex<HashMap<BoardKey, Arc<Mutex<()>>>>,
    telemetry: crate::telemetry::Telemetry,
    /// Set while the demo benchmark is being loaded: not ready yet.
    loading: std::sync::atomic::AtomicBool,
    /// Benchmarks served their current version only (`versions::sealed`).
    sealed: tokio::sync::OnceCell<std::collections::HashSet<String>>,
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

/// A page of items.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct ItemsPage {
    /// Items as in data.md §3 with `split`, `domain`, `horizon`; eval items without
    /// `answer`, `target`, `reference`.
    #[schema(value_type = Vec<Object>)]
    pub items: Vec<Value>,
    pub next_cursor: Option<String>,
}

/// The model a submission is for.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ModelInfo {
    pub name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub params: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kind: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub url: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
}

impl ModelInfo {
    /// The longest text of each field, in characters: every leaderboard read carries them.
    pub const LIMITS: [(&'static str, usize); 5] = [
        ("name", 128),
        ("params", 32),
        ("kind", 32),
        ("url", 512),
        ("description", 2000),
    ];

    /// Refuses an empty name and any field over its limit, naming each (with the limit).
    pub fn check(&self, record: &str) -> Result<()> {
        let ModelInfo {
            name,
            params,
            kind,
            url,
            description,
        } = self;
        let mut details = Vec::new();
        if name.trim().is_empty() {
            details.push(Detail {
                record: record.into(),
                field: "model.name".into(),
                message: "must not be empty".into(),
            });
        }
        let values = [
            Some(name),
            params.as_ref(),
            kind.as_ref(),
            url.as_ref(),
            description.as_ref(),
        ];
        for ((field, max), value) in Self::LIMITS.iter().zip(values) {
            if let Some(v) = value
                && v.chars().count() > *max
            {
                details.push(Detail {
                    record: record.into(),
                    field: format!("model.{field}"),
                    message: format!("is {} characters; at most {max}", v.chars().count()),
                });
            }
        }
        if details.is_empty() {
            Ok(())
        } else {
            Err(Error::invalid("invalid model", details))
        }
    }
}

/// A submission as a client sends it (data.md §6); predictions are raw JSON records.
#[derive(Clone, Debug, PartialEq)]
pub struct SubmitRequest {
    pub split: Split,
    pub model: ModelInfo,
    pub coord_mode: CoordMode,
    pub public: bool,
    pub predictions: Vec<Value>,
}

/// The reply to a stored submission.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct SubmitReply {
    pub id: String,
    pub row: Row,
    pub fingerprint: String,
}

/// What `submit` did: stored a new submission, or found the first one for a retried key.
#[derive(Clone, Debug, PartialEq)]
pub enum Submitted {
    Created(SubmitReply),
    Replayed(SubmitReply),
}

/// A submission as its reader may see it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct SubmissionView {
    pub id: String,
    pub benchmark: String,
    pub version: String,
    pub team: String,
    pub split: Split,
    #[schema(value_type = ModelInfo)]
    pub model: Value,
    pub coord_mode: CoordMode,
    pub public: bool,
    pub baseline: bool,
    pub created_at: String,
    pub metrics: String,
    pub fingerprint: String,
    pub row: Row,
    /// Per-item scores: only for the owner, and never for the eval split.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub items: Option<Vec<ItemScore>>,
}

/// A change to a submission by its owner.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SubmissionPatch {
    #[serde(default)]
    pub public: Option<bool>,
    /// A new model name (the other model fields stay).
    #[serde(default)]
    pub name: Option<String>,
    /// Makes this (public) submission the team's entry for its model name: the leaderboard then
    /// shows it alone for the team and model name. `false` unmarks it.
    #[serde(default)]
    pub entry: Option<bool>,
}

/// Which part of a split a leaderboard ranks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct BoardFilter {
    pub domain: Option<Domain>,
    pub horizon: Option<Horizon>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
struct BoardKey {
    version_pk: i64,
    split: Split,
    filter: BoardFilter,
}

/// One ranked row.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct BoardRow {
    pub rank: u32,
    pub submission: String,
    pub team: String,
    #[schema(value_type = ModelInfo)]
    pub model: Value,
    pub baseline: bool,
    pub row: Row,
    /// 95% intervals (×100) of `overall`, each track and each cell, keyed like the row.
    #[schema(value_type = BTreeMap<String, Vec<f64>>)]
    pub ci: BTreeMap<String, [f64; 2]>,
}

/// A leaderboard (data.md §6).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Leaderboard {
    pub benchmark: String,
    pub version: String,
    pub split: Split,
    pub fingerprint: String,
    pub rows: Vec<BoardRow>,
}

/// One figure compared between two submissions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct FigureDelta {
    pub a: f64,
    pub b: f64,
    /// `a - b`, ×100.
    pub delta: f64,
    /// Paired-bootstrap two-sided p-value.
    pub p_value: f64,
    pub significant: bool,
}

/// Two submissions side by side.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Comparison {
    pub a: String,
    pub b: String,
    pub split: Split,
    pub figures: BTreeMap<String, FigureDelta>,
}

/// Scores of predictions that are not stored (`POST /score`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct ScoreReply {
    pub items: Vec<ItemScore>,
    pub row: Row,
    pub fingerprint: String,
}

/// The cursor of the item after position `pos` of a version.
fn cursor_after(version_pk: i64, pos: i64) -> String {
    format!("v{version_pk}p{pos}")
}

/// The position a cursor continues after, if it is of `version_pk`.
fn parse_cursor(cursor: &str, version_pk: i64) -> Result<i64> {
    let shown: String = cursor.chars().take(64).collect();
    let (version, pos) = cursor
        .strip_prefix('v')
        .and_then(|c| c.split_once('p'))
        .and_then(|(v, p)| Some((v.parse::<i64>().ok()?, p.parse::<i64>().ok()?)))
        .filter(|&(_, p)| p >= 0)
        .ok_or_else(|| {
            Error::BadRequest(format!("`{shown}` is not a cursor this server gave out"))
        })?;
    if version != version_pk {
        return Err(Error::BadRequest(
            "the cursor is of another version of the benchmark (it was promoted since): list \
             again from the start, or pin ?version="
                .into(),
        ));
    }
    Ok(pos)
}

/// The most errors a refused submission lists (the message gives the total).
pub const MAX_DETAILS: usize = 1000;

/// The largest page of items.
pub const MAX_PAGE: u32 = 500;

/// The page size when none is asked for.
pub const DEFAULT_PAGE: u32 = 50;

fn new_submission_id() -> Result<String> {
    let mut bytes = [0u8; 12];
    getrandom::fill(&mut bytes).map_err(Error::internal)?;
    Ok(format!("sub_{}", hex::encode(bytes)))
}

impl Service {
    pub fn new(store: Store, config: Config) -> Service {
        Service {
            inner: Arc::new(Inner {
                store,
                config,
                sets: Mutex::new(HashMap::new()),
                media_names: std::sync::RwLock::new(HashMap::new()),
                media_names_building: Mutex::new(()),
                team_locks: Mutex::new(HashMap::new()),
                boards: Mutex::new(HashMap::new()),
                board_locks: Mutex::new(HashMap::new()),
                telemetry: crate::telemetry::Telemetry::default(),
                loading: std::sync::atomic::AtomicBool::new(false),
                sealed: tokio::sync::OnceCell::new(),
            }),
        }
    }

    pub fn store(&self) -> &Store {
        &self.inner.store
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
        let mut sets = self.inner.sets.lock().await;
        if let Some(set) = sets.get(&version.pk) {
            return Ok(set.clone());
        }
        let items = self.inner.store.bench_items(version.pk).await?;
        let params = self.inner.config.metrics.clone();
        let set = tokio::task::spawn_blocking(move || ScoringSet::new(&items, params))
            .await
            .map_err(Error::internal)?;
        let set = Arc::new(set);
        sets.insert(version.pk, set.clone());
        Ok(set)
    }

    /// Readiness: the database answers, a benchmark is loaded and no demo load is under way.
    pub async fn ready(&self) -> bool {
        !self.inner.loading.load(std::sync::atomic::Ordering::SeqCst)
            && self.inner.store.ping().await
            && self
                .inner
                .store
                .versions()
                .await
                .is_ok_and(|v| !v.is_empty())
    }

    /// Every imported version, newest first, each saying whether it is current.
    pub async fn benchmarks(&self) -> Result<Vec<BenchmarkSummary>> {
        let mut out = Vec::new();
        for v in self.inner.store.versions().await? {
            out.push(self.summary(v).await?);
        }
        Ok(out)
    }

    /// A version with its item counts.
    pub async fn summary(&self, v: BenchmarkVersion) -> Result<BenchmarkSummary> {
        Ok(BenchmarkSummary {
            splits: self.inner.store.split_counts(v.pk).await?,
            id: v.benchmark,
            name: v.name,
            version: v.version,
            description: v.description,
            metrics: v.metrics,
            current: v.current,
        })
    }

    /// A page of items, eval items without their truth.
    pub async fn items(
        &self,
        benchmark: &BenchmarkRef,
        filter: &ItemFilter,
        cursor: Option<&str>,
        limit: Option<u32>,
    ) -> Result<ItemsPage> {
        let limit = limit.unwrap_or(DEFAULT_PAGE);
        if limit == 0 || limit > MAX_PAGE {
            return Err(Error::BadRequest(format!(
                "limit must be 1 to {MAX_PAGE}, not {limit}"
            )));
        }
        let version = self.resolve(benchmark).await?;
        self.items_page(&version, filter, cursor, limit).await
    }

    /// A page of a resolved version's items. A cursor names its version, so that paging
    /// through a promote never mixes two versions' items.
    async fn items_page(
        &self,
        version: &BenchmarkVersion,
        filter: &ItemFilter,
        cursor: Option<&str>,
        limit: u32,
    ) -> Result<ItemsPage> {
        let after = cursor.map(|c| parse_cursor(c, version.pk)).transpose()?;
        // One more than asked tells whether there is a next page.
        let mut rows = self
            .inner
            .store
            .items(version.pk, filter, after, limit + 1, &OPEN_SPLITS)
            .await?;
        let next_cursor = if rows.len() > limit as usize {
            rows.truncate(limit as usize);
            rows.last().map(|r| cursor_after(version.pk, r.pos))
        } else {
            None
        };
        let names = self.media_names(version).await?;
        Ok(ItemsPage {
            items: rows
                .into_iter()
                .map(|r| media::shown_item(r, &names))
                .collect(),
            next_cursor,
        })
    }

    pub async fn item(&self, benchmark: &BenchmarkRef, id: &str) -> Result<Value> {
        let version = self.resolve(benchmark).await?;
        self.item_of(&version, id).await
    }

    /// One item of a resolved version.
    pub async fn item_of(&self, version: &BenchmarkVersion, id: &str) -> Result<Value> {
        let row = self.inner.store.item(version.pk, id, &OPEN_SPLITS).await?;
        Ok(media::shown_item(row, &*self.media_names(version).await?))
    }

    /// The team a bearer token belongs to, for everything but rewards: a reward-scoped token
    /// is refused here, so a route reaches a reward token only by asking for it
    /// (`authenticate_reward`).
    pub async fn authenticate(&self, token: Option<&str>) -> Result<Team> {
        let team = self.authenticate_reward(token).await?;
        match team.scope {
            Scope::Full => Ok(team),
            Scope::Reward => Err(Error::Forbidden(
                "this token is scoped to rewards (RewardService, /get_reward): use the team's \
                 own token"
                    .into(),
            )),
        }
    }

    /// The team of a token of any scope: for the reward routes only.
    pub async fn authenticate_reward(&self, token: Option<&str>) -> Result<Team> {
        let token = token.ok_or(Error::Unauthenticated)?;
        self.inner
            .store
            .team_by_token(token)
            .await?
            .ok_or(Error::Unauthenticated)
    }

    /// Checks the records of a request and matches them to the items of its split.
    fn read_records(
        set: &ScoringSet,
        split: Split,
        values: Vec<Value>,
    ) -> Result<Vec<(usize, PredictionBody)>> {
        let ids: Vec<Option<String>> = values
            .iter()
            .map(|v| v.get("item").and_then(Value::as_str).map(str::to_string))
            .collect();
        let detail = |e: crate::bundle::FieldError| Detail {
            record: ids
                .get(e.line.saturating_sub(1))
                .cloned()
                .flatten()
                .unwrap_or_else(|| format!("predictions[{}]", e.line.saturating_sub(1))),
            field: e.field,
            message: e.message,
        };
        let mut records = Vec::with_capacity(values.len());
        let mut errors = Vec::new();
        for (i, v) in values.into_iter().enumerate() {
            match submission::record_from_value(v, "predictions", i + 1) {
                Ok(prediction) => records.push(submission::Record {
                    line: i + 1,
                    prediction,
                }),
                Err(e) => errors.extend(e),
            }
        }
        // Every error in one reply: the records' shapes, and how the well-formed ones fit the
        // split (unknown ids, duplicates, other splits), in record order.
        let by_item = match submission::match_records("predictions", &records, set, split) {
            Ok(by_item) if errors.is_empty() => by_item,
            Ok(_) => Default::default(),
            Err(e) => {
                errors.extend(e);
                Default::default()
            }
        };
        if !errors.is_empty() {
            errors.sort_by_key(|e| e.line);
            let total = errors.len();
            errors.truncate(MAX_DETAILS);
            let message = if total > MAX_DETAILS {
                format!(
                    "{total} errors in the predictions (the first {MAX_DETAILS} listed); nothing was scored"
                )
            } else {
                format!("{total} errors in the predictions; nothing was scored")
            };
            return Err(Error::invalid(
                message,
                errors.into_iter().map(detail).collect(),
            ));
        }
        let mut bodies: Vec<Option<PredictionBody>> = records
            .into_iter()
            .map(|r| Some(r.prediction.body))
            .collect();
        Ok(by_item
            .into_iter()
            .filter_map(|(pos, r)| bodies[r].take().map(|b| (pos, b)))
            .collect())
    }

    async fn score_blocking(
        &self,
        set: Arc<ScoringSet>,
        split: Split,
        bodies: Vec<(usize, PredictionBody)>,
        coord_mode: CoordMode,
    ) -> Result<metrics::SplitScores> {
        let scores = tokio::task::spawn_blocking(move || {
            let predictions: HashMap<usize, &PredictionBody> =
                bodies.iter().map(|(pos, b)| (*pos, b)).collect();
            metrics::score_split(&set, split, &predictions, coord_mode)
        })
        .await
        .map_err(Error::internal)?;
        self.inner
            .telemetry
            .items_scored
            .inc_by(scores.items.len() as u64);
        Ok(scores)
    }

    /// Scores and stores a submission, in one transaction, before it is acknowledged.
    pub async fn submit(
        &self,
        team: &Team,
        benchmark: &BenchmarkRef,
        request: SubmitRequest,
        idempotency_key: Option<&str>,
    ) -> Result<Submitted> {
        self.writable()?;
        self.store_submission(team, benchmark, request, idempotency_key, false)
            .await
    }

    /// `submit`, or a baseline's submission (no quota, marked as a baseline).
    async fn store_submission(
        &self,
        team: &Team,
        benchmark: &BenchmarkRef,
        request: SubmitRequest,
        idempotency_key: Option<&str>,
        baseline: bool,
    ) -> Result<Submitted> {
        request.model.check("model")?;
        let version = self.resolve(benchmark).await?;
        // Only a request with a key can be replayed, so only it needs the hash.
        let request_hash = idempotency_key.map(|_| request_hash(&request));
        let team_lock = {
            let mut locks = self.inner.team_locks.lock().await;
            locks.entry(team.pk).or_default().clone()
        };
        let _serialized = team_lock.lock().await;

        if let Some(key) = idempotency_key {
            if key.is_empty() || key.len() > 200 {
                return Err(Error::BadRequest(
                    "Idempotency-Key must be 1 to 200 characters".into(),
                ));
            }
            if let Some(first) = self
                .inner
                .store
                .submission_by_key(team.pk, &scoped_key(&version, key))
                .await?
            {
                return if first.request_hash == request_hash {
                    Ok(Submitted::Replayed(SubmitReply {
                        id: first.id,
                        row: first.row,
                        fingerprint: first.fingerprint,
                    }))
                } else {
                    Err(Error::Conflict(format!(
                        "Idempotency-Key `{key}` was used for another request ({})",
                        first.id
                    )))
                };
            }
        }
        // Checked here so that a team over its quota is refused before scoring, and again by
        // the store inside the transaction that stores the submission, so that it holds across
        // processes too.
        let counted = request.split == Split::Eval && !baseline;
        let day_start = time::OffsetDateTime::now_utc().replace_time(time::Time::MIDNIGHT);
        let quota_check = |today: u64, total: u64| self.quota_error(team, today, total);
        if counted {
            let (today, total) = self
                .inner
                .store
                .eval_counts(team.pk, &crate::store::timestamp(day_start))
                .await?;
            quota_check(today, total)?;
        }

        let set = self.scoring_set(&version).await?;
        let records_json = serde_json::to_string(&request.predictions).map_err(Error::internal)?;
        let digests = counted.then(|| answer_digests(&set, &request.predictions));
        let bodies = Self::read_records(&set, request.split, request.predictions)?;
        if let Some(digests) = &digests {
            self.check_changed(team, &version, digests).await?;
        }
        let scores = self
            .score_blocking(set.clone(), request.split, bodies, request.coord_mode)
            .await?;
        let stored = stored_scores(&set, request.split, &scores);
        let record = self
            .inner
            .store
            .insert_submission(
                &NewSubmission {
                    id: new_submission_id()?,
                    version_pk: version.pk,
                    team_pk: team.pk,
                    split: request.split,
                    model: serde_json::to_value(&request.model).map_err(Error::internal)?,
                    coord_mode: request.coord_mode,
                    public: request.public,
                    baseline,
                    metrics: metrics::METRICS_VERSION.into(),
                    fingerprint: set.fingerprint.clone(),
                    row: scores.row,
                    records: records_json,
                    scores: stored,
                    idempotency_key: idempotency_key.map(|k| scoped_key(&version, k)),
                    request_hash,
                    answer_digests: digests,
                },
                counted.then(|| (crate::store::timestamp(day_start), quota_check)),
            )
            .await?;
        self.inner
            .telemetry
            .submissions
            .get_or_create(&crate::telemetry::SplitLabels {
                split: record.split.to_string(),
            })
            .inc();
        tracing::info!(submission = %record.id, team = %team.name, split = %record.split, "submission stored");
        Ok(Submitted::Created(SubmitReply {
            id: record.id,
            row: record.row,
            fingerprint: record.fingerprint,
        }))
    }

    /// Refuses an eval submission that changes fewer than `quotas.eval_min_changed` answers of
    /// one of the team's earlier eval submissions of the version: before scoring, at no quota.
    async fn check_changed(
        &self,
        team: &Team,
        version: &BenchmarkVersion,
        digests: &[u8],
    ) -> Result<()> {
        let min = self.inner.config.quotas.eval_min_changed as usize;
        if min == 0 {
            return Ok(());
        }
        for (id, earlier) in self
            .inner
            .store
            .eval_answer_digests(team.pk, version.pk)
            .await?
        {
            let changed = changed_answers(digests, &earlier);
            if changed < min {
                return Err(Error::invalid(
                    format!(
                        "this evaluation submission changes {changed} answers of your submission \
                         `{id}`; one must change at least {min} (quotas.eval_min_changed), so that \
                         two submissions cannot single out items. Nothing was scored or counted."
                    ),
                    Vec::new(),
                ));
            }
        }
        Ok(())
    }

    /// The refusal of a team's eval submission when it has made `today` of them today (UTC)
    /// and `total` in all.
    fn quota_error(&self, team: &Team, today: u64, total: u64) -> Result<()> {
        let quotas = &self.inner.config.quotas;
        let now = time::OffsetDateTime::now_utc();
        let day_start = now.replace_time(time::Time::MIDNIGHT);
        if total >= u64::from(quotas.eval_total) {
            return Err(Error::QuotaExceeded {
                message: format!(
                    "team `{}` has made all {} evaluation submissions it may make",
                    team.name, quotas.eval_total
                ),
                retry_after: None,
            });
        }
        if today >= u64::from(quotas.eval_per_day) {
            let next_day = day_start + time::Duration::DAY;
            let wait = (next_day - now).whole_seconds().max(1) as u64;
            return Err(Error::QuotaExceeded {
                message: format!(
                    "team `{}` has made its {} evaluation submissions of today (UTC); the next one is allowed at {}",
                    team.name,
                    quotas.eval_per_day,
                    crate::store::timestamp(next_day)
                ),
                retry_after: Some(wait),
            });
        }
        Ok(())
    }

    /// A submission: public ones for anyone, private ones for their team alone (404 to others);
    /// per-item scores only for the owner and never for the eval split.
    pub async fn submission(&self, id: &str, caller: Option<&Team>) -> Result<SubmissionView> {
        let record = self.inner.store.submission(id).await?;
        let owner = caller.is_some_and(|t| t.pk == record.team_pk);
        if !owner && (!record.public || record.hidden) {
            return Err(Error::NotFound(format!("no submission `{id}`")));
        }
        let items = if owner && record.split != Split::Eval {
            Some(
                self.inner
                    .store
                    .item_scores(record.pk)
                    .await?
                    .into_iter()
                    .map(|s| s.score)
                    .collect(),
            )
        } else {
            None
        };
        self.view(record, items).await
    }

    async fn view(
        &self,
        r: SubmissionRecord,
        items: Option<Vec<ItemScore>>,
    ) -> Result<SubmissionView> {
        let version = self.inner.store.version_by_pk(r.version_pk).await?;
        Ok(SubmissionView {
            id: r.id,
            benchmark: version.benchmark,
            version: version.version,
            team: r.team,
            split: r.split,
            model: r.model,
            coord_mode: r.coord_mode,
            public: r.public,
            baseline: r.baseline,
            created_at: r.created_at,
            metrics: r.metrics,
            fingerprint: r.fingerprint,
            row: r.row,
            items,
        })
    }

    /// Changes a submission; only its team may.
    pub async fn patch_submission(
        &self,
        id: &str,
        team: &Team,
        patch: SubmissionPatch,
    ) -> Result<SubmissionView> {
        self.writable()?;
        let record = self.inner.store.submission(id).await?;
        // Another team's private submission does not exist for the caller (as for reading).
        if record.team_pk != team.pk && !record.public {
            return Err(Error::NotFound(format!("no submission `{id}`")));
        }
        if record.team_pk != team.pk {
            return Err(Error::Forbidden(format!(
                "submission `{id}` is not your team's"
            )));
        }
        let model = match &patch.name {
            Some(name) if name.trim().is_empty() => {
                return Err(Error::invalid(
                    "invalid change",
                    vec![Detail {
                        record: id.into(),
                        field: "name".into(),
                        message: "must not be empty".into(),
                    }],
                ));
            }
            Some(name) if name.chars().count() > ModelInfo::LIMITS[0].1 => {
                return Err(Error::invalid(
                    "invalid change",
                    vec![Detail {
                        record: id.into(),
                        field: "name".into(),
                        message: format!(
                            "is {} characters; at most {}",
                            name.chars().count(),
                            ModelInfo::LIMITS[0].1
                        ),
                    }],
                ));
            }
            Some(name) => {
                let mut m = record.model.clone();
                if let Some(o) = m.as_object_mut() {
                    o.insert("name".into(), Value::String(name.clone()));
                }
                Some(m)
            }
            None => None,
        };
        if patch.entry == Some(true) && !(patch.public.unwrap_or(record.public)) {
            return Err(Error::invalid(
                "invalid change",
                vec![Detail {
                    record: id.into(),
                    field: "entry".into(),
                    message: "only a public submission can be an entry".into(),
                }],
            ));
        }
        self.inner
            .store
            .update_submission(record.pk, patch.public, model.as_ref())
            .await?;
        if let Some(entry) = patch.entry {
            let updated = self.inner.store.submission(id).await?;
            self.inner.store.set_entry(&updated, entry).await?;
        }
        self.submission(id, Some(team)).await
    }

    /// Checks an administrator's bearer token against `admin.token` (in constant time).
    pub fn authorize_admin(&self, token: Option<&str>) -> Result<()> {
        use subtle::ConstantTimeEq;
        let expected = self.inner.config.admin.token.as_bytes();
        if expected.is_empty() {
            return Err(Error::Forbidden(
                "administration over HTTP is disabled: set admin.token (the command line always works)".into(),
            ));
        }
        let given = token.ok_or(Error::Unauthenticated)?.as_bytes();
        let expected_hash = Sha256::digest(expected);
        let given_hash = Sha256::digest(given);
        if bool::from(expected_hash.ct_eq(&given_hash)) {
            Ok(())
        } else {
            Err(Error::Unauthenticated)
        }
    }

    /// Creates a team; returns its token, which is not stored.
    pub async fn create_team(&self, name: &str) -> Result<(Team, String)> {
        self.writable()?;
        self.inner.store.create_team(name).await
    }

    pub async fn teams(&self) -> Result<Vec<Team>> {
        self.inner.store.teams().await
    }

    /// Gives a team a new token; the old one stops working at once.
    /// Revokes a team's tokens of a scope and gives it a new one: how many were revoked, and
    /// the new token.
    pub async fn rotate_scoped_tokens(&self, name: &str, scope: Scope) -> Result<(u64, String)> {
        self.writable()?;
        let token = self.inner.store.create_scoped_token(name, scope).await?;
        let revoked = self
            .inner
            .store
            .revoke_scoped_tokens_but(name, scope, &token)
            .await?;
        Ok((revoked, token))
    }

    /// A new scoped token for a team (`token create TEAM --scope reward`).
    pub async fn create_scoped_token(&self, name: &str, scope: Scope) -> Result<String> {
        self.writable()?;
        self.inner.store.create_scoped_token(name, scope).await
    }

    pub async fn rotate_token(&self, name: &str) -> Result<String> {
        self.writable()?;
        self.inner.store.rotate_token(name).await
    }

    /// Administrator flags: a baseline, or hidden from the leaderboard.
    pub async fn set_flags(
        &self,
        id: &str,
        baseline: Option<bool>,
        hidden: Option<bool>,
    ) -> Result<()> {
        self.writable()?;
        let record = self.inner.store.submission(id).await?;
        self.inner
            .store
            .set_flags(record.pk, baseline, hidden)
            .await?;
        Ok(())
    }

    /// The per-item answers and cells of a submission, restricted by a filter.
    async fn board_items(
        &self,
        set: &ScoringSet,
        record: &SubmissionRecord,
        filter: BoardFilter,
    ) -> Result<Vec<(Cell, StoredScore)>> {
        Ok(self
            .inner
            .store
            .item_scores(record.pk)
            .await?
            .into_iter()
            .filter_map(|s| {
                let item = set.items.get(usize::try_from(s.pos).ok()?)?;
                let keep = filter.domain.is_none_or(|d| d == item.domain)
                    && filter.horizon.is_none_or(|h| h == item.horizon);
                keep.then_some((item.cell, s))
            })
            .collect())
    }

    /// The leaderboard: public rows of the parameters in force, ranked by `overall`, with CIs.
    pub async fn leaderboard(
        &self,
        benchmark: &BenchmarkRef,
        split: Split,
        filter: BoardFilter,
    ) -> Result<Arc<Leaderboard>> {
        let version = self.resolve(benchmark).await?;
        let key = BoardKey {
            version_pk: version.pk,
            split,
            filter,
        };
        // The split's generation changes with every change to its submissions, from any process.
        let cached = |generation: i64| async move {
            self.inner
                .boards
                .lock()
                .await
                .get(&key)
                .filter(|(g, _)| *g == generation)
                .map(|(_, board)| board.clone())
        };
        let generation = self.inner.store.board_generation(version.pk, split).await?;
        if let Some(board) = cached(generation).await {
            return Ok(board);
        }
        // One computation per stale board: the others wait for it and take its result.
        let lock = self
            .inner
            .board_locks
            .lock()
            .await
            .entry(key)
            .or_default()
            .clone();
        let _computing = lock.lock().await;
        let generation = self.inner.store.board_generation(version.pk, split).await?;
        if let Some(board) = cached(generation).await {
            return Ok(board);
        }
        let set = self.scoring_set(&version).await?;
        let bootstrap = self.inner.config.leaderboard;
        let mut rows = Vec::new();
        let records = self.inner.store.board(version.pk, split).await?;
        // Where a team marked an entry for a model name, that one stands alone for it.
        let model_name = |r: &SubmissionRecord| {
            r.model
                .get("name")
                .and_then(Value::as_str)
                .unwrap_or("")
                .to_string()
        };
        let entries: std::collections::HashSet<(i64, String)> = records
            .iter()
            .filter(|r| r.entry)
            .map(|r| (r.team_pk, model_name(r)))
            .collect();
        // Eval figures finer than Table 1's cells (a domain or horizon breakdown) are shown for
        // baselines only: any exact figure over part of a cell, from two submissions a team
        // controls, pins the one item they differ in there (docs/security.md, "Scores as an
        // oracle"). Baselines are flagged by the admins, never by a team.
        let breakdown = split == Split::Eval && filter != BoardFilter::default();
        for record in records {
            if record.fingerprint != set.fingerprint
                || (!record.entry && entries.contains(&(record.team_pk, model_name(&record))))
                || (breakdown && !record.baseline)
            {
                continue;
            }
            let items = self.board_items(&set, &record, filter).await?;
            let row = if filter == BoardFilter::default() {
                record.row.clone()
            } else {
                aggregate::row(items.iter().map(|(cell, s)| Scored {
                    cell: *cell,
                    score: &s.score,
                    missing: s.missing,
                }))
            };
            let ci = tokio::task::spawn_blocking(move || {
                let mut ci = BTreeMap::new();
                for figure in Figure::all() {
                    let values: Vec<f64> = items
                        .iter()
                        .filter(|(c, _)| figure.includes(*c))
                        .map(|(_, s)| s.score.answer)
                        .collect();
                    if let Some(interval) = bootstrap.interval(&values) {
                        ci.insert(figure.key(), interval);
                    }
                }
                ci
            })
            .await
            .map_err(Error::internal)?;
            rows.push(BoardRow {
                rank: 0,
                submission: record.id,
                team: record.team,
                model: record.model,
                baseline: record.baseline,
                row,
                ci,
            });
        }
        rows.sort_by(|a, b| {
            let (x, y) = (a.row.overall.unwrap_or(0.0), b.row.overall.unwrap_or(0.0));
            y.total_cmp(&x)
        });
        for (i, r) in rows.iter_mut().enumerate() {
            r.rank = i as u32 + 1;
        }
        let board = Arc::new(Leaderboard {
            benchmark: version.benchmark,
            version: version.version,
            split,
            fingerprint: set.fingerprint.clone(),
            rows,
        });
        self.inner
            .boards
            .lock()
            .await
            .insert(key, (generation, board.clone()));
        Ok(board)
    }

    /// Two public submissions of one benchmark and split, figure by figure.
    pub async fn compare(&self, benchmark: &BenchmarkRef, a: &str, b: &str) -> Result<Comparison> {
        let version = self.resolve(benchmark).await?;
        let set = self.scoring_set(&version).await?;
        let mut sides = Vec::new();
        for id in [a, b] {
            // A private, hidden or other version's submission answers exactly as one that does
            // not exist, so that compare tells nothing of what is not on the board.
            let absent = || {
                Error::NotFound(format!(
                    "no public submission `{}` of `{benchmark}`",
                    id.chars().take(64).collect::<String>()
                ))
            };
            let r = match self.inner.store.submission(id).await {
                Ok(r) => r,
                Err(Error::NotFound(_)) => return Err(absent()),
                Err(e) => return Err(e),
            };
            if !r.public || r.hidden || r.version_pk != version.pk {
                return Err(absent());
            }
            sides.push(r);
        }
        if sides[0].split != sides[1].split {
            return Err(Error::BadRequest(format!(
                "`{a}` is of split `{}` and `{b}` of `{}`: only one split compares",
                sides[0].split, sides[1].split
            )));
        }
        let split = sides[0].split;
        let xa = self
            .board_items(&set, &sides[0], BoardFilter::default())
            .await?;
        let xb = self
            .board_items(&set, &sides[1], BoardFilter::default())
            .await?;
        let bootstrap = self.inner.config.leaderboard;
        let figures = tokio::task::spawn_blocking(move || {
            let mut out = BTreeMap::new();
            for figure in Figure::all() {
                let pick = |xs: &[(Cell, StoredScore)]| -> Vec<f64> {
                    xs.iter()
                        .filter(|(c, _)| figure.includes(*c))
                        .map(|(_, s)| s.score.answer)
                        .collect()
                };
                let (va, vb) = (pick(&xa), pick(&xb));
                if va.is_empty() || va.len() != vb.len() {
                    continue;
                }
                let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64 * 100.0;
                let p_value = bootstrap.paired_p_value(&va, &vb).unwrap_or(1.0);
                out.insert(
                    figure.key(),
                    FigureDelta {
                        a: mean(&va),
                        b: mean(&vb),
                        delta: mean(&va) - mean(&vb),
                        p_value,
                        significant: p_value < 0.05,
                    },
                );
            }
            out
        })
        .await
        .map_err(Error::internal)?;
        Ok(Comparison {
            a: a.into(),
            b: b.into(),
            split,
            figures,
        })
    }

    /// Every item of a resolved version that passes `filter`, in order (eval items without
    /// their truth).
    pub async fn all_items(
        &self,
        version: &BenchmarkVersion,
        filter: &ItemFilter,
    ) -> Result<Vec<Value>> {
        let mut out = Vec::new();
        let mut cursor: Option<String> = None;
        loop {
            let page = self
                .items_page(version, filter, cursor.as_deref(), MAX_PAGE)
                .await?;
            out.extend(page.items);
            match page.next_cursor {
                Some(c) => cursor = Some(c),
                None => return Ok(out),
            }
        }
    }

    /// Recomputes every stored submission from its raw predictions with the parameters in
    /// force; `progress(done, total)` is called after each. Returns how many were rescored.
    pub async fn rescore(&self, mut progress: impl FnMut(usize, usize)) -> Result<usize> {
        self.writable()?;
        let all = self.inner.store.all_predictions().await?;
        let versions = self.inner.store.versions().await?;
        let total = all.len();
        progress(0, total);
        for (done, (pk, version_pk, split, coord_mode, records)) in all.into_iter().enumerate() {
            let version = versions
                .iter()
                .find(|v| v.pk == version_pk)
                .ok_or_else(|| {
                    Error::internal(format!("submission {pk} is of no imported version"))
                })?;
            let set = self.scoring_set(version).await?;
            let values: Vec<Value> = serde_json::from_str(&records).map_err(|e| {
                Error::internal(format!("stored predictions of submission {pk}: {e}"))
            })?;
            let bodies = Self::read_records(&set, split, values)?;
            let scores = self
                .score_blocking(set.clone(), split, bodies, coord_mode)
                .await?;
            let stored = stored_scores(&set, split, &scores);
            self.inner
                .store
                .replace_scores(pk, &set.fingerprint, &scores.row, &stored)
                .await?;
            progress(done + 1, total);
        }
        Ok(total)
    }

    /// Scores predictions for sft or rl items and stores nothing; eval is refused.
    pub async fn score(
        &self,
        _team: &Team,
        benchmark: &BenchmarkRef,
        split: Split,
        coord_mode: CoordMode,
        predictions: Vec<Value>,
    ) -> Result<ScoreReply> {
        if split == Split::Eval {
            return Err(Error::Forbidden(
                "eval predictions are scored only as submissions (they count against the quota)"
                    .into(),
            ));
        }
        let version = self.resolve(benchmark).await?;
        let set = self.scoring_set(&version).await?;
        let bodies = Self::read_records(&set, split, predictions)?;
        let scores = self
            .score_blocking(set.clone(), split, bodies, coord_mode)
            .await?;
        Ok(ScoreReply {
            items: scores.items,
            row: scores.row,
            fingerprint: set.fingerprint.clone(),
        })
    }
}

/// The scores of a split as stored: each with its item's position in the set.
fn stored_scores(
    set: &ScoringSet,
    split: Split,
    scores: &metrics::SplitScores,
) -> Vec<StoredScore> {
    let positions = set
        .items
        .iter()
        .enumerate()
        .filter(move |(_, it)| it.split == split)
        .map(|(pos, _)| pos as i64);
    positions
        .zip(scores.items.iter().zip(&scores.missing))
        .map(|(pos, (score, &missing))| StoredScore {
            pos,
            missing,
            score: score.clone(),
        })
        .collect()
}

/// An item as the API shows it: its public part, with its truth for the open splits.
/// The answer digests of a submission's records: `(item position u32, hash u64)` little-endian,
/// by position; a record's hash covers everything but `item` and `meta` (which scoring
/// ignores), so an answer changes exactly when what is scored changes. Records of unknown
/// items are left out (the submission is refused for them anyway).
fn answer_digests(set: &ScoringSet, records: &[Value]) -> Vec<u8> {
    use std::hash::Hasher;
    /// Feeds what serde_json writes straight into the hasher, with no string in between.
    struct Feed(rustc_hash::FxHasher);
    impl std::io::Write for Feed {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            self.0.write(buf);
            Ok(buf.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    let mut pairs: Vec<(u32, u64)> = records
        .iter()
        .filter_map(|v| {
            let obj = v.as_object()?;
            let pos = set.position(obj.get("item")?.as_str()?)? as u32;
            // Keys in order (serde_json's map is sorted), each with its value, but `item` and
            // `meta`: a fast hash, since a collision can only refuse the team's own submission.
            let mut feed = Feed(rustc_hash::FxHasher::default());
            for (key, value) in obj.iter().filter(|(k, _)| *k != "item" && *k != "meta") {
                feed.0.write(key.as_bytes());
                feed.0.write_u8(0);
                serde_json::to_writer(&mut feed, value).ok()?;
                feed.0.write_u8(0);
            }
            Some((pos, feed.0.finish()))
        })
        .collect();
    pairs.sort_unstable();
    pairs
        .iter()
        .flat_map(|(pos, hash)| pos.to_le_bytes().into_iter().chain(hash.to_le_bytes()))
        .collect()
}

/// How many items two digest lists answer differently: answered in one only, or with other
/// answers (a digest list that cannot be read counts every item of the other as changed).
fn changed_answers(a: &[u8], b: &[u8]) -> usize {
    let read = |d: &[u8]| -> Vec<(u32, u64)> {
        d.chunks_exact(12)
            .map(|c| {
                let (pos, hash) = c.split_at(4);
                (
                    u32::from_le_bytes(pos.try_into().unwrap_or_default()),
                    u64::from_le_bytes(hash.try_into().unwrap_or_default()),
                )
            })
            .collect()
    };
    let (a, b) = (read(a), read(b));
    let (mut i, mut j, mut changed) = (0, 0, 0);
    while i < a.len() && j < b.len() {
        match a[i].0.cmp(&b[j].0) {
            std::cmp::Ordering::Less => {
                changed += 1;
                i += 1;
            }
            std::cmp::Ordering::Greater => {
                changed += 1;
                j += 1;
            }
            std::cmp::Ordering::Equal => {
                changed += usize::from(a[i].1 != b[j].1);
                i += 1;
                j += 1;
            }
        }
    }
    changed + (a.len() - i) + (b.len() - j)
}

/// An idempotency key as stored: scoped to the benchmark version (and, by the table's unique
/// index, the team), so that the same key sent to another benchmark or version is a new
/// request, never a replay of a submission made against another. Keys stored before this
/// scoping replay no more.
fn scoped_key(version: &BenchmarkVersion, key: &str) -> String {
    format!("{}@{}\u{1f}{key}", version.benchmark, version.version)
}

/// The hash an idempotency key is bound to: the whole request, canonically.
fn request_hash(r: &SubmitRequest) -> String {
    let v = serde_json::json!({
        "split": r.split,
        "model": r.model,
        "coord_mode": r.coord_mode,
        "public": r.public,
        "predictions": r.predictions,
    });
    hex::encode(Sha256::digest(
        metrics::fingerprint::canonical_json(&v).as_bytes(),
    ))
}

#[cfg(test)]
mod tests {
    use super::changed_answers;

    fn digests(pairs: &[(u32, u64)]) -> Vec<u8> {
        pairs
            .iter()
            .flat_map(|(p, h)| p.to_le_bytes().into_iter().chain(h.to_le_bytes()))
            .collect()
    }

    #[test]
    fn changed_answers_count_other_answers_and_items_answered_in_one_only() {
        let a = digests(&[(0, 1), (1, 2), (3, 4)]);
        assert_eq!(changed_answers(&a, &a), 0);
        assert_eq!(changed_answers(&a, &digests(&[(0, 1), (1, 9), (3, 4)])), 1);
        assert_eq!(
            changed_answers(&a, &digests(&[(0, 1), (2, 2), (3, 4), (7, 0)])),
            3
        );
        assert_eq!(changed_answers(&a, &[]), 3);
    }
}
