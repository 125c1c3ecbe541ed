//! The catalog: what the benchmarks' versions are scored with. It owns the metric parameters
//! (`[metrics]`), the scoring set of each version (built on first use: versions never change)
//! and the benchmarks sealed to their current version (found once per process), and the
//! encoded bodies of what a version serves the same to every caller: pages of items, items and
//! prompts (a version's items never change, and none of these depends on who asks).

use crate::error::Result;
use crate::metrics::ScoringSet;
use crate::metrics::params::MetricParams;
use crate::service::items::BodyKey;
use bytes::Bytes;
use moka::future::Cache;
use std::collections::HashSet;
use std::future::Future;
use std::sync::Arc;

/// Scoring sets kept at once: a deployment serves a few versions, and a set holds every item
/// of its version prepared for scoring, so a few.
const SCORING_SETS: u64 = 8;

/// Bytes of encoded bodies kept at once: a page of 50 demo items is ~40 KiB, an item or a
/// prompt ~1 KiB, so this holds every page, item and prompt of a few versions.
const BODY_BYTES: u64 = 64 << 20;

pub(in crate::service) struct Catalog {
    /// The parameters every scoring set is built with.
    pub(in crate::service) metrics: MetricParams,
    /// Scoring sets by version key: the first load of one version (seconds, for a large one)
    /// makes only the callers of that version wait, and it is loaded once however many ask.
    sets: Cache<i64, Arc<ScoringSet>>,
    /// Benchmarks served their current version only (`versions::sealed`).
    pub(in crate::service) sealed: tokio::sync::OnceCell<HashSet<String>>,
    /// Encoded bodies by what determines them, bounded by their bytes.
    bodies: Cache<BodyKey, Bytes>,
}

impl Catalog {
    pub(in crate::service) fn new(metrics: MetricParams) -> Catalog {
        Catalog {
            metrics,
            sets: Cache::builder().max_capacity(SCORING_SETS).build(),
            sealed: tokio::sync::OnceCell::new(),
            bodies: Cache::builder()
                .max_capacity(BODY_BYTES)
                .weigher(|_, body: &Bytes| u32::try_from(body.len()).unwrap_or(u32::MAX))
                .build(),
        }
    }

    /// The encoded body of `key`: the cached one, or the one `encode` makes (once however many
    /// ask). A failed one is not kept: its error goes to the caller as it would uncached.
    pub(in crate::service) async fn body(
        &self,
        key: BodyKey,
        encode: impl Future<Output = Result<Bytes>>,
    ) -> Result<Bytes> {
        super::cached(&self.bodies, key, encode).await
    }

    /// The scoring set of `version_pk`: the cached one, or the one `load` builds. A load that
    /// fails is not kept: the next caller tries again.
    pub(in crate::service) async fn scoring_set(
        &self,
        version_pk: i64,
        load: impl Future<Output = Result<Arc<ScoringSet>>>,
    ) -> Result<Arc<ScoringSet>> {
        super::cached(&self.sets, version_pk, load).await
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::Error;
    use crate::metrics::ScoringSetBuilder;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A load that counts itself and takes a while, so that the other caller asks meanwhile.
    async fn counted(loads: &AtomicUsize) -> Result<Arc<ScoringSet>> {
        loads.fetch_add(1, Ordering::SeqCst);
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
        Ok(Arc::new(
            ScoringSetBuilder::new(MetricParams::default()).finish(),
        ))
    }

    #[tokio::test]
    async fn concurrent_misses_for_one_version_load_it_once() {
        let catalog = Catalog::new(MetricParams::default());
        let loads = AtomicUsize::new(0);
        let (a, b) = tokio::join!(
            catalog.scoring_set(7, counted(&loads)),
            catalog.scoring_set(7, counted(&loads)),
        );
        assert!(Arc::ptr_eq(&a.unwrap(), &b.unwrap()));
        assert_eq!(loads.load(Ordering::SeqCst), 1);
        // Another version is a load of its own.
        catalog.scoring_set(8, counted(&loads)).await.unwrap();
        assert_eq!(loads.load(Ordering::SeqCst), 2);
    }

    #[tokio::test]
    async fn a_failed_load_keeps_its_kind_and_is_tried_again() {
        let catalog = Catalog::new(MetricParams::default());
        let failed = catalog
            .scoring_set(1, async { Err(Error::NotFound("no such version".into())) })
            .await;
        assert!(matches!(failed, Err(Error::NotFound(_))));
        let loads = AtomicUsize::new(0);
        catalog.scoring_set(1, counted(&loads)).await.unwrap();
        assert_eq!(loads.load(Ordering::SeqCst), 1);
    }
}
