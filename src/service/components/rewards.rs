//! Rewards: how `/get_reward` and the gRPC reward calls read labels and queries
//! (`[rewards]`), and what the reward path remembers so that a batch of rollouts costs no
//! database round trip: the team of each reward token and the version each benchmark reference
//! resolves to, each kept for at most `rewards.refresh_ms`. The service forgets both at once
//! when it changes a token or a version itself; a change made by another process (the command
//! line, another server on the same PostgreSQL) reaches this server's rewards within
//! `refresh_ms`. A token or a benchmark that is not found is never remembered, so a new team's
//! token works at once everywhere.

use crate::error::Result;
use crate::service::BenchmarkRef;
use crate::store::{BenchmarkVersion, Team};
use moka::future::Cache;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::future::Future;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

/// How `/get_reward` reads labels and queries.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardsConfig {
    /// The benchmark (an id, or `id@version` to pin it) that a bare item id on `/get_reward`
    /// belongs to. Empty: the one benchmark whose current version holds an item of that id.
    pub default_benchmark: String,
    /// The largest query or prompt on `/get_reward`, and the largest completion of a gRPC
    /// `Score` rollout, in KiB.
    pub max_text_kb: usize,
    /// The most rollouts one reward request (a `/get_reward`, a `Score` call, one message of a
    /// `ScoreStream`) may hold.
    pub max_rollouts: usize,
    /// How long, in milliseconds, the reward path remembers a token's team and a benchmark's
    /// version: a token revoked or a version promoted by another process reaches this
    /// server's rewards within this bound (at once when this server made the change).
    /// 0: both are read from the database for every request.
    pub refresh_ms: u64,
}

impl Default for RewardsConfig {
    fn default() -> Self {
        RewardsConfig {
            default_benchmark: String::new(),
            max_text_kb: 1024,
            max_rollouts: 4096,
            refresh_ms: 2000,
        }
    }
}

/// Reward tokens remembered at once: one or a few per training team.
const TOKENS: u64 = 10_000;
/// Benchmark references remembered at once (`id`, `id@version`).
const VERSIONS: u64 = 256;

pub(in crate::service) struct Rewards {
    pub(in crate::service) config: RewardsConfig,
    /// Teams by the SHA-256 of their token (the token itself is not kept in memory).
    tokens: Remembered<[u8; 32], Team>,
    /// What a benchmark reference resolves to.
    versions: Remembered<BenchmarkRef, BenchmarkVersion>,
    /// Every version (for `/get_reward`'s labels).
    all: Remembered<(), Arc<Vec<BenchmarkVersion>>>,
}

impl Rewards {
    pub(in crate::service) fn new(config: RewardsConfig) -> Rewards {
        let ttl = config.refresh_ms;
        Rewards {
            tokens: Remembered::new(TOKENS, ttl),
            versions: Remembered::new(VERSIONS, ttl),
            all: Remembered::new(1, ttl),
            config,
        }
    }

    /// The team of `token`: the remembered one, or the one `load` finds (not remembered when
    /// there is none).
    pub(in crate::service) async fn team(
        &self,
        token: &str,
        load: impl Future<Output = Result<Option<Team>>>,
    ) -> Result<Option<Team>> {
        let key: [u8; 32] = Sha256::digest(token.as_bytes()).into();
        self.tokens.get(key, load).await
    }

    /// The version `benchmark` resolves to: the remembered one, or the one `load` finds.
    pub(in crate::service) async fn version(
        &self,
        benchmark: &BenchmarkRef,
        load: impl Future<Output = Result<BenchmarkVersion>>,
    ) -> Result<BenchmarkVersion> {
        self.versions.get_found(benchmark.clone(), load).await
    }

    /// Every version: the remembered list, or the one `load` reads.
    pub(in crate::service) async fn all_versions(
        &self,
        load: impl Future<Output = Result<Vec<BenchmarkVersion>>>,
    ) -> Result<Arc<Vec<BenchmarkVersion>>> {
        self.all
            .get_found((), async { Ok(Arc::new(load.await?)) })
            .await
    }

    /// Forgets every remembered token: this server changed one.
    pub(in crate::service) fn forget_tokens(&self) {
        self.tokens.forget();
    }

    /// Forgets every remembered version: this server imported or promoted one.
    pub(in crate::service) fn forget_versions(&self) {
        self.versions.forget();
        self.all.forget();
    }
}

/// Values kept for at most a time to live, each stamped with the epoch at which its load
/// began: `forget` moves the epoch on, so a load that read the database before a change and
/// finished after it is never served (a plain `invalidate_all` would let its stale value in).
/// Loads are not shared: a miss is one query per caller, once per time to live.
struct Remembered<K, V> {
    values: Option<Cache<K, (u64, V)>>,
    epoch: AtomicU64,
}

impl<K, V> Remembered<K, V>
where
    K: std::hash::Hash + Eq + Send + Sync + 'static,
    V: Clone + Send + Sync + 'static,
{
    /// At most `capacity` values for `ttl_ms` each; 0 ms keeps nothing.
    fn new(capacity: u64, ttl_ms: u64) -> Self {
        let values = (ttl_ms > 0).then(|| {
            Cache::builder()
                .max_capacity(capacity)
                .time_to_live(Duration::from_millis(ttl_ms))
                .build()
        });
        Remembered {
            values,
            epoch: AtomicU64::new(0),
        }
    }

    /// The value of `key`: the one remembered since the last `forget`, or the one `load`
    /// finds, remembered unless it is `None` or an error.
    async fn get(
        &self,
        key: K,
        load: impl Future<Output = Result<Option<V>>>,
    ) -> Result<Option<V>> {
        let epoch = self.epoch.load(Ordering::Acquire);
        if let Some(value) = self.lookup(&key, epoch).await {
            return Ok(Some(value));
        }
        let found = load.await?;
        if let Some(value) = &found {
            self.keep(key, epoch, value.clone()).await;
        }
        Ok(found)
    }

    /// `get` of a load that always finds a value (or fails).
    async fn get_found(&self, key: K, load: impl Future<Output = Result<V>>) -> Result<V> {
        let epoch = self.epoch.load(Ordering::Acquire);
        if let Some(value) = self.lookup(&key, epoch).await {
            return Ok(value);
        }
        let value = load.await?;
        self.keep(key, epoch, value.clone()).await;
        Ok(value)
    }

    async fn lookup(&self, key: &K, epoch: u64) -> Option<V> {
        match self.values.as_ref()?.get(key).await {
            Some((at, value)) if at == epoch => Some(value),
            _ => None,
        }
    }

    async fn keep(&self, key: K, epoch: u64, value: V) {
        if let Some(values) = &self.values {
            values.insert(key, (epoch, value)).await;
        }
    }

    fn forget(&self) {
        self.epoch.fetch_add(1, Ordering::AcqRel);
        if let Some(values) = &self.values {
            values.invalidate_all();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn a_value_loaded_before_a_forget_is_not_served_after_it() {
        let r: Remembered<u8, &str> = Remembered::new(8, 60_000);
        assert_eq!(r.get(1, async { Ok(Some("a")) }).await.unwrap(), Some("a"));
        // Remembered: the load is not called again.
        let again = r.get(1, async { panic!("loaded again") }).await.unwrap();
        assert_eq!(again, Some("a"));
        // A load that began before a forget and ends after it.
        let slow = r.get(2, async {
            r.forget();
            Ok(Some("stale"))
        });
        assert_eq!(slow.await.unwrap(), Some("stale"));
        assert_eq!(
            r.get(2, async { Ok(Some("fresh")) }).await.unwrap(),
            Some("fresh")
        );
        assert_eq!(r.get(1, async { Ok(None) }).await.unwrap(), None);
    }

    #[tokio::test]
    async fn nothing_is_remembered_of_a_miss_or_with_no_time_to_live() {
        let r: Remembered<u8, &str> = Remembered::new(8, 60_000);
        assert_eq!(r.get(1, async { Ok(None) }).await.unwrap(), None);
        assert_eq!(r.get(1, async { Ok(Some("b")) }).await.unwrap(), Some("b"));
        let off: Remembered<u8, &str> = Remembered::new(8, 0);
        off.get(1, async { Ok(Some("c")) }).await.unwrap();
        assert_eq!(off.get(1, async { Ok(None) }).await.unwrap(), None);
    }
}
