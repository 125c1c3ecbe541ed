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

#[cfg(test)]
mod tests {
    use super::*;
    use bytes::Bytes;
    use std::sync::atomic::{AtomicI64, AtomicUsize, Ordering};

    /// A body kept at one generation is served while the generation stays, and written again,
    /// never served stale, once it moves.
    #[tokio::test]
    async fn a_new_generation_is_not_served_the_old_bytes() {
        let cache: GenerationCache<&'static str, Bytes> = GenerationCache::new(8);
        let (generation, writes) = (AtomicI64::new(1), AtomicUsize::new(0));
        let body = || async {
            let g = generation.load(Ordering::SeqCst);
            cache
                .get_or_compute(
                    "board",
                    || async { Ok(generation.load(Ordering::SeqCst)) },
                    || async {
                        writes.fetch_add(1, Ordering::SeqCst);
                        Ok(Bytes::from(format!("rows at {g}")))
                    },
                )
                .await
                .unwrap()
        };
        assert_eq!(*body().await, "rows at 1");
        assert_eq!(*body().await, "rows at 1");
        assert_eq!(
            writes.load(Ordering::SeqCst),
            1,
            "kept while the generation stays"
        );
        generation.store(2, Ordering::SeqCst);
        assert_eq!(*body().await, "rows at 2");
        assert_eq!(writes.load(Ordering::SeqCst), 2);
    }

    /// Keys that differ (another form, other run conditions) are bodies of their own, and a
    /// failed write is not kept.
    #[tokio::test]
    async fn keys_are_apart_and_a_failure_is_not_kept() {
        let cache: GenerationCache<(i64, &'static str), Bytes> = GenerationCache::new(8);
        let at_one = || async { Ok(1) };
        let json = cache
            .get_or_compute((1, "json"), at_one, || async { Ok(Bytes::from("{}")) })
            .await
            .unwrap();
        let csv = cache
            .get_or_compute((1, "csv"), at_one, || async { Ok(Bytes::from("a,b")) })
            .await
            .unwrap();
        assert_eq!((&json[..], &csv[..]), (&b"{}"[..], &b"a,b"[..]));
        let failed = cache
            .get_or_compute((2, "json"), at_one, || async {
                Err::<Bytes, _>(Error::NotFound("no board".into()))
            })
            .await;
        assert!(matches!(failed, Err(Error::NotFound(_))));
        let again = cache
            .get_or_compute((2, "json"), at_one, || async { Ok(Bytes::from("[]")) })
            .await
            .unwrap();
        assert_eq!(&again[..], b"[]");
    }
}
