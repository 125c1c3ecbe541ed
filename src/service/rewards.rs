//! Rewards for RL trainers: a batch of rollouts scored from the items held in memory, and
//! OpenRLHF's labelled rollouts (`/get_reward`), whose labels name an item, `benchmark/item` or
//! `benchmark@version/item`. Every reply names the version and metric fingerprint that scored
//! it, so a trainer's logs say what its rewards mean.

use super::{BenchmarkRef, Service};
use crate::domain::{CoordMode, ItemScore, PredictionBody, Split};
use crate::error::{Detail, Error, Result};
use crate::metrics;
use crate::store::Team;
use serde::Serialize;
use std::collections::BTreeMap;

/// What scored a group of rewards.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct VersionUsed {
    pub benchmark: String,
    pub version: String,
    /// The metric fingerprint (docs/metrics.md § Versioning) of the parameters the rewards were
    /// computed with.
    pub fingerprint: String,
}

/// Rewards in request order, and what scored them.
#[derive(Clone, Debug, PartialEq)]
pub struct RewardReply {
    pub scores: Vec<ItemScore>,
    pub used: VersionUsed,
}

/// Rewards of labelled rollouts in label order, and the version of every benchmark used.
#[derive(Clone, Debug, PartialEq)]
pub struct LabelledReply {
    pub scores: Vec<ItemScore>,
    /// By benchmark id.
    pub versions: BTreeMap<String, VersionUsed>,
}

/// A label or item id as an error message shows it: at most 100 characters, since a client
/// may send megabytes.
fn shown(text: &str) -> String {
    match text.char_indices().nth(100) {
        Some((end, _)) => format!("{}…", &text[..end]),
        None => text.to_string(),
    }
}

/// A rollout of a labelled request: its position, its item, its completion.
type LabelledRollout = (usize, String, String);

impl Service {
    /// Rewards for a batch of rollouts `(item, completion)`, in request order, from the items
    /// held in memory: no database work per rollout (one lookup of the version per request).
    /// Only sft and rl items; an eval item is refused, an unknown one is not found, naming it.
    /// `weights` override the configured reward weights.
    pub async fn rewards(
        &self,
        _team: &Team,
        benchmark: &BenchmarkRef,
        rollouts: Vec<(String, String)>,
        weights: Option<crate::metrics::params::RewardWeights>,
        coord_mode: CoordMode,
    ) -> Result<RewardReply> {
        if let Some(w) = &weights {
            w.validate().map_err(|m| {
                Error::invalid(
                    "invalid reward weights",
                    vec![Detail {
                        record: "weights".into(),
                        field: "weights".into(),
                        message: m,
                    }],
                )
            })?;
        }
        let limits = &self.inner.rewards.config;
        if rollouts.len() > limits.max_rollouts {
            return Err(Error::LimitExceeded(format!(
                "{} rollouts in one request; at most {} (rewards.max_rollouts)",
                rollouts.len(),
                limits.max_rollouts
            )));
        }
        let max_bytes = limits.max_text_kb.saturating_mul(1024);
        if let Some(i) = rollouts.iter().position(|(_, c)| c.len() > max_bytes) {
            return Err(Error::LimitExceeded(format!(
                "rollout {i}'s completion is {} KiB; each may be at most {} KiB \
                 (rewards.max_text_kb)",
                rollouts[i].1.len() / 1024,
                limits.max_text_kb
            )));
        }
        let version = self
            .inner
            .rewards
            .version(benchmark, self.resolve(benchmark))
            .await?;
        let set = self.scoring_set(&version).await?;
        let mut positions = Vec::with_capacity(rollouts.len());
        for (item, _) in &rollouts {
            let pos = set.position(item).ok_or_else(|| {
                Error::NotFound(format!("no item `{}` in `{benchmark}`", shown(item)))
            })?;
            if set.items[pos].split == Split::Eval {
                return Err(Error::Forbidden(format!(
                    "`{item}` is an eval item: rewards are given for sft and rl items only"
                )));
            }
            positions.push(pos);
        }
        let used = VersionUsed {
            benchmark: version.benchmark.clone(),
            version: version.version.clone(),
            fingerprint: set.fingerprint.clone(),
        };
        let n = rollouts.len();
        let (_guard, stop) = self.stop_when_dropped("reward");
        let scores = tokio::task::spawn_blocking(move || {
            let bodies: Vec<PredictionBody> = rollouts
                .into_iter()
                .map(|(_, c)| PredictionBody::output(c))
                .collect();
            let entries: Vec<metrics::BatchEntry<'_>> = positions
                .iter()
                .zip(&bodies)
                .map(|(&pos, b)| (pos, Some(b)))
                .collect();
            metrics::score_batch_until(&set, &entries, coord_mode, weights.as_ref(), &stop.flag)
                .ok_or_else(|| stop.stopped())
        })
        .await
        .map_err(Error::internal)??;
        self.inner.telemetry.items_scored.inc_by(n as u64);
        Ok(RewardReply { scores, used })
    }

    /// Rewards for rollouts labelled `item`, `benchmark/item` or `benchmark@version/item`
    /// (OpenRLHF's remote reward model), in label order. A bare item id belongs to
    /// `rewards.default_benchmark` when it is set, else to the one benchmark whose current
    /// version holds an item of that id: importing an unrelated benchmark never changes what a
    /// label means, and an id that two benchmarks hold is refused, naming both. One request
    /// scores against one version of each benchmark.
    pub async fn labelled_rewards(
        &self,
        team: &Team,
        labelled: Vec<(String, String)>,
    ) -> Result<LabelledReply> {
        let versions = self
            .inner
            .rewards
            .all_versions(async { Ok(self.inner.store.versions().await?) })
            .await?;
        if versions.is_empty() {
            return Err(Error::NotFound("no benchmark is imported".into()));
        }
        let default = match self.inner.rewards.config.default_benchmark.as_str() {
            "" => None,
            text => Some(BenchmarkRef::parse(text, None)?),
        };
        // Rollouts by benchmark, each with its position in the request.
        let mut groups: Vec<(BenchmarkRef, Vec<LabelledRollout>)> = Vec::new();
        for (i, (label, completion)) in labelled.into_iter().enumerate() {
            let named = label.split_once('/').and_then(|(prefix, item)| {
                let b = BenchmarkRef::parse(prefix, None).ok()?;
                versions
                    .iter()
                    .any(|v| v.benchmark == b.id)
                    .then(|| (b, item.to_string()))
            });
            let (benchmark, item) = match (named, &default) {
                (Some(named), _) => named,
                (None, Some(d)) => (d.clone(), label),
                (None, None) => (self.holder(&versions, &label).await?, label),
            };
            match groups.iter_mut().find(|(b, _)| *b == benchmark) {
                Some((_, g)) => g.push((i, item, completion)),
                None => groups.push((benchmark, vec![(i, item, completion)])),
            }
        }
        let total: usize = groups.iter().map(|(_, g)| g.len()).sum();
        let mut out: Vec<Option<ItemScore>> = vec![None; total];
        let mut used: BTreeMap<String, VersionUsed> = BTreeMap::new();
        for (benchmark, group) in groups {
            let order: Vec<usize> = group.iter().map(|(i, _, _)| *i).collect();
            let rollouts = group.into_iter().map(|(_, item, c)| (item, c)).collect();
            let reply = self
                .rewards(team, &benchmark, rollouts, None, super::DEFAULT_COORD_MODE)
                .await?;
            if let Some(other) = used.get(&reply.used.benchmark)
                && other.version != reply.used.version
            {
                return Err(Error::invalid(
                    "the labels name two versions of one benchmark",
                    vec![Detail {
                        record: "request".into(),
                        field: "labels".into(),
                        message: format!(
                            "`{}` versions `{}` and `{}`: one request scores against one \
                             version of a benchmark",
                            other.benchmark, other.version, reply.used.version
                        ),
                    }],
                ));
            }
            used.insert(reply.used.benchmark.clone(), reply.used);
            for (i, score) in order.into_iter().zip(reply.scores) {
                out[i] = Some(score);
            }
        }
        Ok(LabelledReply {
            scores: out.into_iter().flatten().collect(),
            versions: used,
        })
    }

    /// The one benchmark whose current version holds an item of this id.
    async fn holder(
        &self,
        versions: &[crate::store::BenchmarkVersion],
        item: &str,
    ) -> Result<BenchmarkRef> {
        let mut holders = Vec::new();
        for v in versions.iter().filter(|v| v.current) {
            if self.scoring_set(v).await?.position(item).is_some() {
                holders.push(v.benchmark.clone());
            }
        }
        match holders.as_slice() {
            [one] => Ok(BenchmarkRef::current(one.clone())),
            [] => Err(Error::NotFound(format!(
                "no benchmark holds an item `{}` (label it `benchmark/item`)",
                shown(item)
            ))),
            many => Err(Error::invalid(
                format!("item `{item}` is in more than one benchmark"),
                vec![Detail {
                    record: item.to_string(),
                    field: "labels".into(),
                    message: format!(
                        "held by {}: label it `benchmark/{item}`, or set rewards.default_benchmark",
                        many.iter()
                            .map(|b| format!("`{b}`"))
                            .collect::<Vec<_>>()
                            .join(" and ")
                    ),
                }],
            )),
        }
    }
}
