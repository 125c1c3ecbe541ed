//! Submitting: records read and matched to the split (`records`), scored off the async
//! threads, and stored under the team's quota (`quotas`) with idempotent retries; a dry run
//! checks all of that without scoring or storing (`dry_run`).

mod dry_run;
mod quotas;
mod records;
mod replies;
#[cfg(test)]
mod tests;

use super::{BenchmarkRef, ModelInfo, Service};
use crate::domain::{CoordMode, Row, Split};
use crate::error::{Error, Result};
use crate::metrics;
use crate::store::{BenchmarkVersion, IdempotencyKey, NewSubmission, Packed, Rules, Stored, Team};
use crate::submission::Records;
use crate::submission::answer_digests;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

pub use records::MAX_DETAILS;
use records::check_not_empty;
pub(super) use records::stored_scores;

/// (`submission::Records`: from the JSON body, or from gRPC's typed messages).
#[derive(Clone, Debug, PartialEq)]
pub struct SubmitRequest {
    pub split: Split,
    pub model: ModelInfo,
    pub coord_mode: CoordMode,
    pub public: bool,
    pub predictions: Records,
}

/// The reply to a stored submission.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct SubmitReply {
    pub id: String,
    pub row: Row,
    pub fingerprint: String,
    /// Its rank on the split's leaderboard as of this reply (ties share a rank); none while it
    /// is private, hidden, or not the team's entry for its model name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rank: Option<u32>,
    /// Its page: a path on this server (`/#/submission/{id}`).
    pub page: String,
    /// The quota of its split after it.
    pub quota: super::SplitQuota,
}

/// The reply to a dry run (`?dry_run=true`, `chronograph submit --dry-run`): the submission
/// was read and checked as it would be, but not scored nor stored, and cost no quota.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct DryRunReply {
    /// The records read, each matched to an item of the split.
    pub predictions: u64,
    /// The items of the split; those without a record score 0.
    pub items: u64,
    /// Items without a record.
    pub missing: u64,
    /// The quota of the split now (a real submission would take one of `left_today`).
    pub quota: super::SplitQuota,
}

/// What `submit` did: stored a new submission, or found the first one for a retried key.
#[derive(Clone, Debug, PartialEq)]
pub enum Submitted {
    Created(SubmitReply),
    Replayed(SubmitReply),
}

pub(super) fn new_submission_id() -> Result<String> {
    let mut bytes = [0u8; 12];
    getrandom::fill(&mut bytes).map_err(Error::internal)?;
    Ok(format!("sub_{}", hex::encode(bytes)))
}

/// An idempotency key as stored: scoped to the benchmark version (and, by the table's unique
/// index, the team), so that the same key sent to another benchmark or version is a new
/// request, never a replay of a submission made against another. Keys stored before this
/// scoping replay no more.
pub(super) fn scoped_key(version: &BenchmarkVersion, key: &str) -> IdempotencyKey {
    IdempotencyKey::new(format!("{}@{}", version.benchmark, version.version), key)
}

/// The hash an idempotency key is bound to: the whole request, canonically. The object's keys
/// are written in byte order, as `canonical_json` writes them, with the records' JSON (canonical
/// already) in its place, so that the records are never turned into JSON values again.
pub(super) fn request_hash(r: &SubmitRequest) -> String {
    let canonical = |v: serde_json::Value| metrics::fingerprint::canonical_json(&v);
    let text = format!(
        "{{\"coord_mode\":{},\"model\":{},\"predictions\":{},\"public\":{},\"split\":{}}}",
        canonical(serde_json::json!(r.coord_mode)),
        canonical(serde_json::json!(r.model)),
        r.predictions.json(),
        r.public,
        canonical(serde_json::json!(r.split)),
    );
    hex::encode(Sha256::digest(text.as_bytes()))
}

/// `read_records` on the blocking pool: matching 10,000 records is milliseconds of CPU.
async fn read_blocking(
    set: &std::sync::Arc<metrics::ScoringSet>,
    split: Split,
    read: Vec<crate::submission::RecordRead>,
) -> Result<Vec<(usize, crate::domain::PredictionBody)>> {
    let set = set.clone();
    tokio::task::spawn_blocking(move || Service::read_records(&set, split, read))
        .await
        .map_err(Error::internal)?
}

impl Service {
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
    pub(super) async fn store_submission(
        &self,
        team: &Team,
        benchmark: &BenchmarkRef,
        request: SubmitRequest,
        idempotency_key: Option<&str>,
        baseline: bool,
    ) -> Result<Submitted> {
        super::model::check_model(&request.model, "model")?;
        let version = self.resolve(benchmark).await?;
        if !baseline {
            check_not_empty(&request)?;
        }
        // Only a request with a key can be replayed, so only it needs the hash.
        let request_hash = idempotency_key.map(|_| request_hash(&request));
        if let Some(key) = idempotency_key
            && let Some(replayed) = self
                .earlier_copy(team, &version, key, &request_hash)
                .await?
        {
            return Ok(replayed);
        }
        // Checked here so that a team over its quota is refused before scoring, and again by
        // the writer inside the transaction that stores the submission, so that it holds for
        // concurrent requests and across processes too.
        let counted = request.split == Split::Eval && !baseline;
        let day_start = time::OffsetDateTime::now_utc().replace_time(time::Time::MIDNIGHT);
        // On a version with challenge phases, an eval submission is made in the open one, under
        // its quotas; outside every window it is refused, naming the phases' dates.
        let phase = match counted {
            true => self.submission_phase(&version).await?,
            false => None,
        };
        let limits = self.eval_limits(phase.as_ref());
        if counted
            && let Some(refused) = self
                .quota_refusal(team, day_start, phase.as_ref(), &limits)
                .await?
        {
            return self
                .replay_or(team, &version, idempotency_key, &request_hash, refused)
                .await;
        }

        let set = self.scoring_set(&version).await?;
        let (records_json, read) = request.predictions.into_parts();
        let bodies = read_blocking(&set, request.split, read).await?;
        let digests = counted.then(|| answer_digests(&set, &bodies, request.coord_mode));
        if let Some(digests) = &digests
            && let Err(refused) = self.check_changed(team, &version, digests).await
        {
            return self
                .replay_or(team, &version, idempotency_key, &request_hash, refused)
                .await;
        }
        let (packed, row) = self
            .score_and_pack(
                &set,
                request.split,
                bodies,
                request.coord_mode,
                records_json,
            )
            .await?;
        let rules = self.rules(counted, day_start, &limits, &digests);
        let stored = self
            .inner
            .store
            .insert_submission(
                NewSubmission {
                    id: new_submission_id()?,
                    version_pk: version.pk,
                    team_pk: team.pk,
                    split: request.split,
                    model: request.model,
                    coord_mode: request.coord_mode,
                    public: request.public,
                    baseline,
                    metrics: metrics::METRICS_VERSION.into(),
                    fingerprint: set.fingerprint.clone(),
                    row,
                    packed,
                    idempotency_key: idempotency_key.map(|k| scoped_key(&version, k)),
                    request_hash,
                    answer_digests: digests,
                    phase_pk: phase.as_ref().map(|p| p.pk),
                },
                rules,
            )
            .await?;
        self.answer_stored(team, &version, stored, idempotency_key, &limits)
            .await
    }

    /// The answer to what the writer did: a new submission counted and logged, or the first
    /// copy of a retried key.
    async fn answer_stored(
        &self,
        team: &Team,
        version: &BenchmarkVersion,
        stored: Stored,
        key: Option<&str>,
        limits: &quotas::EvalLimits,
    ) -> Result<Submitted> {
        let record = match stored {
            Stored::Created(record) => record,
            Stored::Replayed(first) => {
                return Ok(Submitted::Replayed(self.reply(team, version, first).await?));
            }
            Stored::Refused(refused) => return Err(self.refusal(team, limits, key, refused)),
        };
        self.inner
            .telemetry
            .submissions
            .get_or_create(&crate::telemetry::SplitLabels {
                split: record.split.to_string(),
            })
            .inc();
        tracing::info!(submission = %record.id, team = %team.name, split = %record.split, "submission stored");
        Ok(Submitted::Created(self.reply(team, version, record).await?))
    }

    /// Scores a submission's records (stopped if the client goes away) and packs them with
    /// their scores for the store.
    async fn score_and_pack(
        &self,
        set: &std::sync::Arc<metrics::ScoringSet>,
        split: Split,
        bodies: Vec<(usize, crate::domain::PredictionBody)>,
        coord_mode: CoordMode,
        records_json: String,
    ) -> Result<(Packed, Row)> {
        let scores = self
            .score_blocking(set.clone(), split, bodies, coord_mode)
            .await?;
        let set = set.clone();
        // Packing is CPU work too (zstd): on the blocking pool.
        tokio::task::spawn_blocking(move || {
            let stored = stored_scores(&set, split, &scores);
            Packed::new(&records_json, &stored)
                .map(|p| (p, scores.row))
                .map_err(Error::from)
        })
        .await
        .map_err(Error::internal)?
    }

    /// The refusal of a counted submission by the quota as it stands now (before scoring).
    pub(super) async fn quota_refusal(
        &self,
        team: &Team,
        day_start: time::OffsetDateTime,
        phase: Option<&crate::store::Phase>,
        limits: &quotas::EvalLimits,
    ) -> Result<Option<Error>> {
        let (today, total) = self
            .inner
            .store
            .eval_counts(
                team.pk,
                &crate::store::timestamp(day_start),
                phase.map(|p| p.pk),
            )
            .await?;
        Ok(self.quota_error(team, today, total, limits).err())
    }

    /// What the writer checks inside the transaction that stores a submission: the quota of
    /// a counted one, and the rule on changed answers of an eval one.
    fn rules(
        &self,
        counted: bool,
        day_start: time::OffsetDateTime,
        limits: &quotas::EvalLimits,
        digests: &Option<Vec<u8>>,
    ) -> Rules {
        Rules {
            quota: counted.then(|| Service::quota_rule(day_start, limits)),
            changed: digests.as_deref().and_then(|d| self.changed_rule(d)),
        }
    }
}
