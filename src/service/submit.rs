//! Submitting: records read and matched to the split, scored off the async threads, and
//! stored under the team's quota with idempotent retries.

use super::digests::{answer_digests, changed_answers};
use super::{BenchmarkRef, ModelInfo, Service};
use crate::domain::{CoordMode, PredictionBody, Row, Split};
use crate::error::{Detail, Error, Result};
use crate::metrics::{self, ScoringSet};
use crate::store::{BenchmarkVersion, NewSubmission, Packed, Rules, Stored, StoredScore, Team};
use crate::submission::{self, Records};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::HashMap;
use std::sync::Arc;

/// A submission as a client sends it (docs/server.md): its records read where they arrived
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

/// Refuses an eval submission (its answer `digests`) that changes fewer than `min` answers of
/// the team's earlier submission `id` (its digests `earlier`).
fn changed_enough(digests: &[u8], id: &str, earlier: &[u8], min: usize) -> Result<()> {
    let changed = changed_answers(digests, earlier);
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
    Ok(())
}

/// The eval quotas a submission is counted against: a phase's, or the configured ones.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(super) struct EvalLimits {
    pub per_day: u32,
    pub total: u32,
    /// The phase's name, for the refusal.
    pub phase: Option<String>,
}

/// The most errors a refused submission lists (the message gives the total).
pub const MAX_DETAILS: usize = 1000;

/// Refuses a submission without one prediction: it would score 0 on every figure, and on the
/// eval split spend a slot of the day's quota (a loop whose model answered nothing).
fn check_not_empty(request: &SubmitRequest) -> Result<()> {
    if request.predictions.is_empty() {
        return Err(Error::invalid(
            "the submission has no predictions: it would score 0 on every figure; nothing was \
             stored and no quota was spent",
            vec![Detail {
                record: "submission".into(),
                field: "predictions".into(),
                message: "must hold at least one record".into(),
            }],
        ));
    }
    Ok(())
}

pub(super) fn new_submission_id() -> Result<String> {
    let mut bytes = [0u8; 12];
    getrandom::fill(&mut bytes).map_err(Error::internal)?;
    Ok(format!("sub_{}", hex::encode(bytes)))
}

/// The scores of a split as stored: each with its item's position in the set.
pub(super) fn stored_scores(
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

/// An idempotency key as stored: scoped to the benchmark version (and, by the table's unique
/// index, the team), so that the same key sent to another benchmark or version is a new
/// request, never a replay of a submission made against another. Keys stored before this
/// scoping replay no more.
pub(super) fn scoped_key(version: &BenchmarkVersion, key: &str) -> String {
    format!("{}@{}\u{1f}{key}", version.benchmark, version.version)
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

impl Service {
    /// Checks the records of a request and matches them to the items of its split.
    pub(super) fn read_records(
        set: &ScoringSet,
        split: Split,
        read: Vec<submission::RecordRead>,
    ) -> Result<Vec<(usize, PredictionBody)>> {
        let ids: Vec<Option<String>> = read.iter().map(|(id, _)| id.clone()).collect();
        let detail = |e: crate::bundle::FieldError| Detail {
            record: ids
                .get(e.line.saturating_sub(1))
                .cloned()
                .flatten()
                .unwrap_or_else(|| format!("predictions[{}]", e.line.saturating_sub(1))),
            field: e.field,
            message: e.message,
        };
        let mut records = Vec::with_capacity(read.len());
        let mut errors = Vec::new();
        for (i, (_, r)) in read.into_iter().enumerate() {
            match r {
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
                format!(
                    "{total} error{} in the predictions; nothing was scored",
                    if total == 1 { "" } else { "s" }
                )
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

    pub(super) async fn score_blocking(
        &self,
        set: Arc<ScoringSet>,
        split: Split,
        bodies: Vec<(usize, PredictionBody)>,
        coord_mode: CoordMode,
    ) -> Result<metrics::SplitScores> {
        let (_guard, stop) = self.stop_when_dropped("submission");
        let scores = tokio::task::spawn_blocking(move || {
            let predictions: HashMap<usize, &PredictionBody> =
                bodies.iter().map(|(pos, b)| (*pos, b)).collect();
            metrics::score_split_until(&set, split, &predictions, coord_mode, &stop.flag)
                .ok_or_else(|| stop.stopped())
        })
        .await
        .map_err(Error::internal)??;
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
        if let Some(key) = idempotency_key {
            // No control characters: a key is text a client chose, and PostgreSQL's text holds
            // no NUL.
            if key.is_empty() || key.len() > 200 || key.chars().any(char::is_control) {
                return Err(Error::BadRequest(
                    "Idempotency-Key must be 1 to 200 characters, none of them a control character"
                        .into(),
                ));
            }
            // A retry of a stored request is answered before scoring; the writer checks the key
            // again inside the transaction, for retries that race.
            if let Some(first) = self
                .inner
                .store
                .submission_by_key(team.pk, &scoped_key(&version, key))
                .await?
            {
                return if first.request_hash == request_hash {
                    let reply = self.reply(team, &version, first).await?;
                    Ok(Submitted::Replayed(reply))
                } else {
                    Err(crate::store::key_reused(key, &first.id))
                };
            }
        }
        // Checked here so that a team over its quota is refused before scoring, and again by
        // the writer inside the transaction that stores the submission, so that it holds for
        // concurrent requests and across processes too.
        let counted = request.split == Split::Eval && !baseline;
        let day_start = time::OffsetDateTime::now_utc().replace_time(time::Time::MIDNIGHT);
        // On a version with challenge phases, an eval submission is made in the open one, under
        // its quotas; outside every window it is refused, naming the phases' dates.
        let phase = if counted {
            self.submission_phase(&version).await?
        } else {
            None
        };
        let limits = self.eval_limits(phase.as_ref());
        if counted {
            let (today, total) = self
                .inner
                .store
                .eval_counts(
                    team.pk,
                    &crate::store::timestamp(day_start),
                    phase.as_ref().map(|p| p.pk),
                )
                .await?;
            if let Err(refused) = self.quota_error(team, today, total, &limits) {
                return self
                    .replay_or(team, &version, idempotency_key, &request_hash, refused)
                    .await;
            }
        }

        let set = self.scoring_set(&version).await?;
        let (records_json, read) = request.predictions.into_parts();
        let bodies = {
            let (set, split) = (set.clone(), request.split);
            tokio::task::spawn_blocking(move || Self::read_records(&set, split, read))
                .await
                .map_err(Error::internal)??
        };
        let digests = counted.then(|| answer_digests(&set, &bodies, request.coord_mode));
        if let Some(digests) = &digests
            && let Err(refused) = self.check_changed(team, &version, digests).await
        {
            return self
                .replay_or(team, &version, idempotency_key, &request_hash, refused)
                .await;
        }
        let scores = self
            .score_blocking(set.clone(), request.split, bodies, request.coord_mode)
            .await?;
        let (packed, row) = {
            let set = set.clone();
            let split = request.split;
            tokio::task::spawn_blocking(move || {
                let stored = stored_scores(&set, split, &scores);
                Packed::new(&records_json, &stored).map(|p| (p, scores.row))
            })
            .await
            .map_err(Error::internal)??
        };
        let rules = Rules {
            quota: counted.then(|| {
                let (service, team, limits) = (self.clone(), team.clone(), limits.clone());
                let check: crate::store::QuotaCheck =
                    Box::new(move |today, total| service.quota_error(&team, today, total, &limits));
                (crate::store::timestamp(day_start), check)
            }),
            changed: match (&digests, self.inner.config.quotas.eval_min_changed as usize) {
                (Some(digests), min) if min > 0 => {
                    let digests = digests.clone();
                    let check: crate::store::ChangedCheck =
                        Box::new(move |id, earlier| changed_enough(&digests, id, earlier, min));
                    Some(check)
                }
                _ => None,
            },
        };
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
        let record = match stored {
            Stored::Created(record) => record,
            Stored::Replayed(first) => {
                return Ok(Submitted::Replayed(
                    self.reply(team, &version, first).await?,
                ));
            }
        };
        self.inner
            .telemetry
            .submissions
            .get_or_create(&crate::telemetry::SplitLabels {
                split: record.split.to_string(),
            })
            .inc();
        tracing::info!(submission = %record.id, team = %team.name, split = %record.split, "submission stored");
        Ok(Submitted::Created(
            self.reply(team, &version, record).await?,
        ))
    }

    /// A refusal by a rule checked before scoring, unless the request is a retry whose first
    /// copy was stored meanwhile: twelve parallel copies of one request with one key gave one
    /// 201, seven replays and four 422s (the changed-answers rule read the first copy's answers
    /// before its key was seen). A retry is a replay, never a refusal.
    async fn replay_or(
        &self,
        team: &Team,
        version: &BenchmarkVersion,
        key: Option<&str>,
        request_hash: &Option<String>,
        refused: Error,
    ) -> Result<Submitted> {
        let Some(key) = key else {
            return Err(refused);
        };
        match self
            .inner
            .store
            .submission_by_key(team.pk, &scoped_key(version, key))
            .await?
        {
            Some(first) if first.request_hash == *request_hash => {
                Ok(Submitted::Replayed(self.reply(team, version, first).await?))
            }
            Some(first) => Err(crate::store::key_reused(key, &first.id)),
            None => Err(refused),
        }
    }

    /// The reply for a stored submission: its rank as of now, its page and the quota left.
    async fn reply(
        &self,
        team: &Team,
        version: &BenchmarkVersion,
        record: crate::store::SubmissionRecord,
    ) -> Result<SubmitReply> {
        // An eval figure is as published now: over the public part while a phase over it
        // runs, through its Ladder when it has one.
        let view = match record.split {
            Split::Eval => self.eval_view(version).await?,
            Split::Sft | Split::Rl => Default::default(),
        };
        let set = self.scoring_set(version).await?;
        let row = self.published_row(&set, &view, &record).await?;
        let rank = if !record.public || record.hidden || view.board_hidden() {
            None
        } else if view.key() == super::phases::EvalView::default().key() {
            self.rank_of(version, &record.id, record.split).await?
        } else {
            let board = self
                .leaderboard(
                    &BenchmarkRef {
                        id: version.benchmark.clone(),
                        version: Some(version.version.clone()),
                    },
                    record.split,
                    super::BoardFilter::default(),
                )
                .await?;
            board
                .rows
                .iter()
                .find(|r| r.submission == record.id)
                .and_then(|r| r.rank)
        };
        let phase = match (&view.phase, record.phase_pk) {
            (Some(p), Some(pk)) if p.pk == pk => Some(p.clone()),
            _ => None,
        };
        let quota = match &phase {
            Some(p) => self.phase_quota(team, p).await?,
            None => self
                .quotas(team)
                .await?
                .into_iter()
                .find(|q| q.split == record.split)
                .ok_or_else(|| Error::internal("no quota entry for the split"))?,
        };
        Ok(SubmitReply {
            page: format!("/#/submission/{}", record.id),
            id: record.id,
            row,
            fingerprint: record.fingerprint,
            rank,
            quota,
        })
    }

    /// Reads and checks a submission as `submit` would (model, records, quota, the eval rule
    /// on changed answers), without scoring or storing it: no quota is spent.
    pub async fn dry_run(
        &self,
        team: &Team,
        benchmark: &BenchmarkRef,
        request: SubmitRequest,
    ) -> Result<DryRunReply> {
        super::model::check_model(&request.model, "model")?;
        let version = self.resolve(benchmark).await?;
        check_not_empty(&request)?;
        let set = self.scoring_set(&version).await?;
        let quota = self
            .quotas(team)
            .await?
            .into_iter()
            .find(|q| q.split == request.split)
            .ok_or_else(|| Error::internal("no quota entry for the split"))?;
        let quota = if request.split == Split::Eval {
            let phase = self.submission_phase(&version).await?;
            let day_start = time::OffsetDateTime::now_utc().replace_time(time::Time::MIDNIGHT);
            let (today, total) = self
                .inner
                .store
                .eval_counts(
                    team.pk,
                    &crate::store::timestamp(day_start),
                    phase.as_ref().map(|p| p.pk),
                )
                .await?;
            self.quota_error(team, today, total, &self.eval_limits(phase.as_ref()))?;
            match &phase {
                Some(p) => self.phase_quota(team, p).await?,
                None => quota,
            }
        } else {
            quota
        };
        let items = set
            .items
            .iter()
            .filter(|i| i.split == request.split)
            .count() as u64;
        let (_, read) = request.predictions.into_parts();
        let bodies = Self::read_records(&set, request.split, read)?;
        if request.split == Split::Eval {
            let digests = answer_digests(&set, &bodies, request.coord_mode);
            self.check_changed(team, &version, &digests).await?;
        }
        let predictions = bodies.len() as u64;
        Ok(DryRunReply {
            predictions,
            items,
            missing: items.saturating_sub(predictions),
            quota,
        })
    }

    /// Refuses an eval submission that changes fewer than `quotas.eval_min_changed` answers of
    /// one of the team's earlier eval submissions to any version of the benchmark (compared on
    /// the items they share): before scoring, at no quota.
    pub(super) async fn check_changed(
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
            changed_enough(digests, &id, &earlier, min)?;
        }
        Ok(())
    }

    /// The eval quotas in force: a phase's own, or the configured ones.
    pub(super) fn eval_limits(&self, phase: Option<&crate::store::Phase>) -> EvalLimits {
        let quotas = &self.inner.config.quotas;
        EvalLimits {
            per_day: phase
                .and_then(|p| p.eval_per_day)
                .unwrap_or(quotas.eval_per_day),
            total: phase
                .and_then(|p| p.eval_total)
                .unwrap_or(quotas.eval_total),
            phase: phase.map(|p| p.name.clone()),
        }
    }

    /// The refusal of a team's eval submission when it has made `today` of them today (UTC)
    /// and `total` in all (in the phase, when there is one).
    pub(super) fn quota_error(
        &self,
        team: &Team,
        today: u64,
        total: u64,
        limits: &EvalLimits,
    ) -> Result<()> {
        let now = time::OffsetDateTime::now_utc();
        let day_start = now.replace_time(time::Time::MIDNIGHT);
        let within = limits
            .phase
            .as_ref()
            .map(|p| format!(" in phase `{p}`"))
            .unwrap_or_default();
        if total >= u64::from(limits.total) {
            return Err(Error::QuotaExceeded {
                message: format!(
                    "team `{}` has made all {} evaluation submissions it may make{within}",
                    team.name, limits.total
                ),
                retry_after: None,
            });
        }
        if today >= u64::from(limits.per_day) {
            let next_day = day_start + time::Duration::DAY;
            let wait = (next_day - now).whole_seconds().max(1) as u64;
            return Err(Error::QuotaExceeded {
                message: format!(
                    "team `{}` has made its {} evaluation submissions of today (UTC){within}; the next one is allowed at {}",
                    team.name,
                    limits.per_day,
                    crate::store::timestamp(next_day)
                ),
                retry_after: Some(wait),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    /// The hash an Idempotency-Key is bound to is the hash of the request's canonical JSON as it
    /// was computed from JSON values before the records were typed: a retry sent to a newer
    /// build (the demo's baselines, replayed at every start) is still a replay.
    #[test]
    fn the_request_hash_is_the_canonical_json_of_the_request() {
        let records = vec![
            json!({"item": "a", "output": "<answer>B</answer>", "meta": {"z": 1, "a": [1.5, "é\n"]}}),
            json!({"item": "b", "answer": {"box": [0.1, 0.2, 0.3, 0.4]}, "trace": null}),
        ];
        let request = SubmitRequest {
            split: Split::Sft,
            model: ModelInfo {
                name: "m".into(),
                ..ModelInfo::default()
            },
            coord_mode: CoordMode::Rel1000,
            public: true,
            predictions: Records::from_values(records.clone(), "predictions"),
        };
        let before = serde_json::json!({
            "split": request.split,
            "model": request.model,
            "coord_mode": request.coord_mode,
            "public": request.public,
            "predictions": records,
        });
        let before = hex::encode(Sha256::digest(
            metrics::fingerprint::canonical_json(&before).as_bytes(),
        ));
        assert_eq!(request_hash(&request), before);
    }
}
