//! What leaderboards and breakdowns share: a value per key computed once per board
//! generation (which changes with every change to a split's submissions, from any process),
//! with one computation per stale key while the other requests for it wait and take its result.

use crate::error::Result;
use std::collections::HashMap;
use std::future::Future;
use std::hash::Hash;
use std::sync::Arc;
use tokio::sync::Mutex;

/// Values by key, each with the generation it was computed at.
pub(super) struct GenerationCache<K, V> {
    values: Mutex<HashMap<K, (i64, Arc<V>)>>,
    /// One lock per key, so that concurrent requests for a stale value compute it once.
    locks: Mutex<HashMap<K, Arc<Mutex<()>>>>,
}

impl<K: Copy + Eq + Hash, V> GenerationCache<K, V> {
    pub(super) fn new() -> Self {
        GenerationCache {
            values: Mutex::new(HashMap::new()),
            locks: Mutex::new(HashMap::new()),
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
        let cached = |generation: i64| async move {
            self.values
                .lock()
                .await
                .get(&key)
                .filter(|(g, _)| *g == generation)
                .map(|(_, v)| v.clone())
        };
        if let Some(v) = cached(generation().await?).await {
            return Ok(v);
        }
        let lock = self.locks.lock().await.entry(key).or_default().clone();
        let _computing = lock.lock().await;
        let now = generation().await?;
        if let Some(v) = cached(now).await {
            return Ok(v);
        }
        let value = Arc::new(compute().await?);
        self.values.lock().await.insert(key, (now, value.clone()));
        Ok(value)
    }
}
