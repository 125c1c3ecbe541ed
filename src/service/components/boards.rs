//! Boards: leaderboards, their breakdowns, the output lengths of the submissions ranked, and
//! the phases' private parts of the eval split. It owns the leaderboard's confidence intervals
//! (`[leaderboard]`), the fewest items an eval breakdown figure is shown over
//! (`quotas.eval_min_breakdown_items`), the eval resamples' key, and the caches: boards and
//! breakdowns by the board generation they were computed at, output lengths and private parts
//! once (a submission's predictions and a phase's private part never change).

use crate::error::Result;
use crate::metrics::bootstrap::Bootstrap;
use crate::metrics::breakdown::OutputLengths;
use crate::service::breakdowns::BreakdownKey;
use crate::service::cache::GenerationCache;
use crate::service::leaderboards::{BoardBodyKey, BoardKey};
use crate::service::phases::PrivateMask;
use crate::service::{Breakdown, Leaderboard};
use bytes::Bytes;
use moka::future::Cache;
use std::future::Future;
use std::sync::Arc;

/// Leaderboards kept at once: a key is a version, a split, a filter and the phase's view, and
/// a deployment's page and clients ask for a few hundred of them.
const LEADERBOARDS: u64 = 512;
/// Leaderboard bodies kept at once: a board in each of its forms (JSON and three texts) and
/// run conditions; a body is a few KiB to a few hundred.
const BOARD_BODIES: u64 = 1024;
/// Breakdowns kept at once: a key is a version, a split, a facet and the view, fewer than the
/// leaderboards' filters.
const BREAKDOWNS: u64 = 256;
/// Submissions whose output lengths are kept: a breakdown by length reads those of each
/// board's rows, a few thousand across a deployment's boards; each is a few counters.
const OUTPUT_LENGTHS: u64 = 4096;
/// Private parts kept, by version and phase: a deployment holds a few phases per version.
const PRIVATE_PARTS: u64 = 64;

pub(in crate::service) struct Boards {
    /// The leaderboard's confidence intervals (docs/metrics.md § Aggregation).
    pub(in crate::service) bootstrap: Bootstrap,
    /// `quotas.eval_min_breakdown_items`: a figure of the eval split over fewer items is not
    /// shown.
    pub(in crate::service) min_breakdown_items: u64,
    /// Leaderboards by what they rank, at the board generation of their version and split.
    pub(in crate::service) leaderboards: GenerationCache<BoardKey, Leaderboard>,
    /// Leaderboards' encoded bodies (`board_body`), likewise: a request for a board that did
    /// not change is its bytes, neither ranked again nor written again.
    pub(in crate::service) bodies: GenerationCache<BoardBodyKey, Bytes>,
    /// Breakdowns (`breakdown`), likewise.
    pub(in crate::service) breakdowns: GenerationCache<BreakdownKey, Breakdown>,
    /// The output lengths of each submission read so far, by its key.
    output_lengths: Cache<i64, Arc<OutputLengths>>,
    /// The private part of each phase's eval items, by version and phase (`phases`).
    private_parts: Cache<(i64, i64), PrivateMask>,
    /// The key of the eval split's bootstrap resamples (`leaderboards::eval_secret`).
    pub(in crate::service) eval_secret: tokio::sync::OnceCell<String>,
}

impl Boards {
    pub(in crate::service) fn new(bootstrap: Bootstrap, min_breakdown_items: u64) -> Boards {
        Boards {
            bootstrap,
            min_breakdown_items,
            leaderboards: GenerationCache::new(LEADERBOARDS),
            bodies: GenerationCache::new(BOARD_BODIES),
            breakdowns: GenerationCache::new(BREAKDOWNS),
            output_lengths: Cache::builder().max_capacity(OUTPUT_LENGTHS).build(),
            private_parts: Cache::builder().max_capacity(PRIVATE_PARTS).build(),
            eval_secret: tokio::sync::OnceCell::new(),
        }
    }

    /// The output lengths of a submission: the cached ones, or the ones `read` makes.
    pub(in crate::service) async fn output_lengths(
        &self,
        submission_pk: i64,
        read: impl Future<Output = Result<Arc<OutputLengths>>>,
    ) -> Result<Arc<OutputLengths>> {
        super::cached(&self.output_lengths, submission_pk, read).await
    }

    /// The private part of a phase of a version: the cached one, or the one `build` makes.
    pub(in crate::service) async fn private_part(
        &self,
        version_pk: i64,
        phase_pk: i64,
        build: impl Future<Output = Result<PrivateMask>>,
    ) -> Result<PrivateMask> {
        super::cached(&self.private_parts, (version_pk, phase_pk), build).await
    }
}
