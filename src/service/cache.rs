//! What leaderboards and breakdowns share: a value per key computed once per board
//! generation (which changes with every change to a split's submissions, from any process),
//! with one computation per stale key while the other requests for it wait and take its result.
//! The values are kept in a bounded moka cache; its key-level lock makes the computations of
//! one key run one after the other, so a waiter finds the value its predecessor just made.

use crate::error::{Error, Result};
use moka::future::Cache;
use moka::ops::compute::{CompResult, Op};
use std::future::Future;
use std::hash::Hash;
use std::sync::Arc;

/// Values by key, each with the generation it was computed at.
pub(super) struct GenerationCache<K, V> {
    values: Cache<K, (i64, Arc<V>)>,
}

impl<K, V> GenerationCache<K, V>
where
    K: Clone + Eq + Hash + Send + Sync + 'static,
    V: Send + Sync + 'static,
{
    /// A cache of at most `capacity` keys, the least recently used dropped first (every new
    /// generation's value is admitted: a frequency-based policy could turn away the fresh one).
    pub(super) fn new(capacity: u64) -> Self {
        GenerationCache {
            values: Cache::builder()
                .max_capacity(capacity)
                .eviction_policy(moka::policy::EvictionPolicy::lru())
                .build(),
        }
    }

    /// The value of `key` at the generation `generation` reads now: the cached one, or the one
    /// `compute` makes (read again under the key's lock, after a computation that just ended).
    pub(super) async fn get_or_compute<G, C>(
        &self,
        key: K,
        generation: impl Fn() -> G,
        compute: impl FnOnce() -> C,
    ) -> Result<Arc<V>>
    where
        G: Future<Output = Result<i64>>,
        C: Future<Output = Result<V>>,
    {
        let now = generation().await?;
        if let Some((g, v)) = self.values.get(&key).await
            && g == now
        {
            return Ok(v);
        }
        let computed = self
            .values
            .entry(key)
            .and_try_compute_with(|cached| async move {
                let now = generation().await?;
                let op = match cached {
                    Some(entry) if entry.value().0 == now => Op::Nop,
                    _ => Op::Put((now, Arc::new(compute().await?))),
                };
                Ok::<_, Error>(op)
            })
            .await?;
        match computed {
            CompResult::Inserted(entry)
            | CompResult::ReplacedWith(entry)
            | CompResult::Unchanged(entry) => Ok(entry.into_value().1),
            CompResult::StillNone(_) | CompResult::Removed(_) => Err(Error::internal(
                "a cached value was neither kept nor computed",
            )),
        }
    }
}
