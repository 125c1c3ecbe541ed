//! Leaderboards and comparisons: rows ranked per split (and filter), cached by the board
//! generation they were computed at, with bootstrap intervals and paired tests. A board is
//! also served as its encoded body (JSON or a text form), kept by the same generation: every
//! caller gets the same bytes, since a board holds public rows only (`Store::board`).

mod board;
mod compare;
mod resamples;
mod runs;

pub use compare::{Comparison, FigureDelta};
pub(super) use resamples::at_display_precision;
pub use runs::RunFilter;

use super::phases::EvalView;
use super::{BenchmarkRef, BoardQuery, ModelInfo, Service};
use crate::domain::{Cell, Domain, Horizon, Row, Split};
use crate::error::Result;
use crate::metrics::ScoringSet;
use crate::store::{BenchmarkVersion, StoredScore, SubmissionRecord};
use bytes::Bytes;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::Arc;

/// Which part of a split a leaderboard ranks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct BoardFilter {
    pub domain: Option<Domain>,
    pub horizon: Option<Horizon>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(super) struct BoardKey {
    version_pk: i64,
    split: Split,
    filter: BoardFilter,
    /// Whether eval intervals could be drawn (a replica without the writer's key has none,
    /// until a copy brings it): a board without them is not served once the key is there.
    keyed: bool,
    /// What the eval figures are over (`EvalView::key`): a phase opening or closing makes
    /// another board without a new submission.
    view: (Option<i64>, bool, bool),
}

/// What a board's encoded body is determined by, besides its generation: the board, the run
/// conditions it is narrowed to and the form it is written in (`?format=`'s words).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub(super) struct BoardBodyKey {
    board: BoardKey,
    runs: RunFilter,
    form: &'static str,
}

/// One ranked row.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct BoardRow {
    /// The rank among the submitted models; none for a baseline (listed after them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rank: Option<u32>,
    pub submission: String,
    pub team: String,
    pub model: ModelInfo,
    pub baseline: bool,
    pub row: Row,
    /// 95% intervals (×100) of `overall`, each track and each cell, keyed like the row.
    #[schema(value_type = BTreeMap<String, Vec<f64>>)]
    pub ci: BTreeMap<String, [f64; 2]>,
}

/// A leaderboard (docs/server.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Leaderboard {
    pub benchmark: String,
    pub version: String,
    pub split: Split,
    pub fingerprint: String,
    pub rows: Vec<BoardRow>,
}

impl Service {
    /// The per-item answers and cells of a submission, restricted by a filter and, on eval, to
    /// the items `view` lets a published figure depend on (the public part while a phase over
    /// it runs): every eval figure derived from these (intervals, comparisons, breakdowns,
    /// filtered boards) is over them alone.
    pub(in crate::service) async fn board_items(
        &self,
        set: &ScoringSet,
        record: &SubmissionRecord,
        filter: BoardFilter,
        view: &EvalView,
    ) -> Result<Vec<(Cell, StoredScore)>> {
        let eval = record.split == Split::Eval;
        Ok(self
            .inner
            .store
            .item_scores(record.pk)
            .await?
            .into_iter()
            .filter_map(|s| {
                let pos = usize::try_from(s.pos).ok()?;
                let item = set.items.get(pos)?;
                let keep = filter.domain.is_none_or(|d| d == item.domain)
                    && filter.horizon.is_none_or(|h| h == item.horizon)
                    && (!eval || view.shows(pos));
                keep.then_some((item.cell, s))
            })
            .collect())
    }

    /// The leaderboard a query asks for: its split's board, of its filter, narrowed to its run
    /// conditions (if any) and ranked again among the rows kept.
    pub async fn board(
        &self,
        benchmark: &BenchmarkRef,
        query: &BoardQuery,
    ) -> Result<Arc<Leaderboard>> {
        let runs = query.runs()?;
        let board = self
            .leaderboard(benchmark, query.split(), query.filter())
            .await?;
        // The unnarrowed board is the cached one itself, not a copy.
        Ok(if runs.is_empty() {
            board
        } else {
            Arc::new(board.narrowed(&runs))
        })
    }

    /// The leaderboard: public rows of the parameters in force, ranked by `overall`, with CIs.
    pub async fn leaderboard(
        &self,
        benchmark: &BenchmarkRef,
        split: Split,
        filter: BoardFilter,
    ) -> Result<Arc<Leaderboard>> {
        let version = self.resolve(benchmark).await?;
        let (key, view) = self.board_key(&version, split, filter).await?;
        self.cached_board(&version, key, &view).await
    }

    /// `board` written in `form` by `render`, as the HTTP API serves it: written once per
    /// board generation, run conditions and form, and the same bytes until the generation
    /// changes. The reads and checks run in `board`'s order, so an error is the same.
    pub async fn board_body(
        &self,
        benchmark: &BenchmarkRef,
        query: &BoardQuery,
        form: &'static str,
        render: impl FnOnce(&Leaderboard) -> Result<Bytes>,
    ) -> Result<Bytes> {
        let runs = query.runs()?;
        let version = self.resolve(benchmark).await?;
        let (board, view) = self
            .board_key(&version, query.split(), query.filter())
            .await?;
        let key = BoardBodyKey {
            board,
            runs: runs.clone(),
            form,
        };
        let (version, view, runs) = (&version, &view, &runs);
        let generation = || self.board_generation(version, board.split);
        // The board is read at a generation no older than the one the body is kept under (it
        // reads the generation after this did), so a body is never older than its generation.
        let write = move || async move {
            let board = self.cached_board(version, board, view).await?;
            if runs.is_empty() {
                render(&board)
            } else {
                render(&board.narrowed(runs))
            }
        };
        let body = self
            .inner
            .boards
            .bodies
            .get_or_compute(key, generation, write)
            .await?;
        Ok(Bytes::clone(&body))
    }

    /// The generation of a version's boards of `split` now (any process's change moves it).
    async fn board_generation(&self, version: &BenchmarkVersion, split: Split) -> Result<i64> {
        Ok(self.inner.store.board_generation(version.pk, split).await?)
    }

    /// The cache key of a version's board of `split` and `filter`, with the eval view it is
    /// computed under.
    async fn board_key(
        &self,
        version: &BenchmarkVersion,
        split: Split,
        filter: BoardFilter,
    ) -> Result<(BoardKey, EvalView)> {
        let (keyed, view) = match split {
            Split::Eval => (
                self.eval_secret().await?.is_some(),
                self.eval_view(version).await?,
            ),
            Split::Sft | Split::Rl => (true, EvalView::default()),
        };
        let key = BoardKey {
            version_pk: version.pk,
            split,
            filter,
            keyed,
            view: view.key(),
        };
        Ok((key, view))
    }

    /// The board of `key` at its split's board generation now: the cached one, or computed.
    async fn cached_board(
        &self,
        version: &BenchmarkVersion,
        key: BoardKey,
        view: &EvalView,
    ) -> Result<Arc<Leaderboard>> {
        let generation = || self.board_generation(version, key.split);
        self.inner
            .boards
            .leaderboards
            .get_or_compute(key, generation, || {
                self.compute_board(version, key.split, key.filter, view)
            })
            .await
    }
}

/// The team and model names for which a team marked an entry: that one stands alone for it.
fn entries(records: &[SubmissionRecord]) -> std::collections::HashSet<(i64, String)> {
    records
        .iter()
        .filter(|r| r.entry)
        .map(|r| (r.team_pk, r.model.name.clone()))
        .collect()
}

/// Whether a public, visible record is a row of its board: scored under the parameters in
/// force, and not set aside by its team's entry for the model name.
fn on_board(
    record: &SubmissionRecord,
    entries: &std::collections::HashSet<(i64, String)>,
    fingerprint: &str,
) -> bool {
    record.fingerprint == fingerprint
        && (record.entry || !entries.contains(&(record.team_pk, record.model.name.clone())))
}

impl Service {
    /// The rank a submission has on its split's unfiltered board now, as `leaderboard` ranks
    /// it (models only, ties sharing a rank), from the stored rows alone: a submission's reply
    /// does not pay for recomputing the board's intervals. None when it is not a ranked row.
    pub(in crate::service) async fn rank_of(
        &self,
        version: &crate::store::BenchmarkVersion,
        id: &str,
        split: Split,
    ) -> Result<Option<u32>> {
        let set = self.scoring_set(version).await?;
        let records = self.inner.store.board(version.pk, split).await?;
        let entries = entries(&records);
        let ranked: Vec<&SubmissionRecord> = records
            .iter()
            .filter(|r| !r.baseline && on_board(r, &entries, &set.fingerprint))
            .collect();
        let Some(mine) = ranked.iter().find(|r| r.id == id) else {
            return Ok(None);
        };
        let overall = mine.row.overall.unwrap_or(0.0);
        let better = ranked
            .iter()
            .filter(|r| r.row.overall.unwrap_or(0.0) > overall)
            .count();
        Ok(Some(better as u32 + 1))
    }
}

/// Orders rows as every view shows them: the submitted models by overall, best first, ranked
/// among themselves (ties share a rank), then the baselines by overall, unranked. A baseline
/// is a reference point: an oracle would otherwise take every first place (docs/server.md §
/// Leaderboards).
fn rank_rows(rows: &mut [BoardRow]) {
    rows.sort_by(|a, b| {
        let (x, y) = (a.row.overall.unwrap_or(0.0), b.row.overall.unwrap_or(0.0));
        a.baseline.cmp(&b.baseline).then(y.total_cmp(&x))
    });
    let overall: Vec<f64> = rows
        .iter()
        .filter(|r| !r.baseline)
        .map(|r| r.row.overall.unwrap_or(0.0))
        .collect();
    let ranks = competition_ranks(&overall);
    for (i, r) in rows.iter_mut().enumerate() {
        r.rank = ranks.get(i).copied().filter(|_| !r.baseline);
    }
}

/// Ranks of figures sorted best first, ties sharing a rank and the next rank skipping as many
/// ("1224" ranking): two submissions with the same overall figure are neither above the other.
fn competition_ranks(sorted: &[f64]) -> Vec<u32> {
    let mut ranks = Vec::with_capacity(sorted.len());
    for (i, x) in sorted.iter().enumerate() {
        let rank = match (i.checked_sub(1), ranks.last()) {
            (Some(prev), Some(&r)) if sorted[prev] == *x => r,
            _ => i as u32 + 1,
        };
        ranks.push(rank);
    }
    ranks
}

#[cfg(test)]
mod rank_tests {
    use super::competition_ranks;

    #[test]
    fn ties_share_a_rank_and_the_next_skips() {
        assert_eq!(competition_ranks(&[0.9, 0.8, 0.8, 0.7]), [1, 2, 2, 4]);
        assert_eq!(competition_ranks(&[0.5, 0.5, 0.5]), [1, 1, 1]);
        assert_eq!(competition_ranks(&[]), Vec::<u32>::new());
    }
}
