//! Building a leaderboard: the rows of a split's board (or of one domain or horizon of it) as
//! they are published, each with its bootstrap intervals, and the baselines' eval slices
//! without what their breakdown plan withholds. The caching and ranking around it are the
//! parent module's.

use super::resamples::{at_display_precision, eval_bootstrap};
use super::{BoardFilter, BoardRow, Leaderboard, entries, on_board, rank_rows};
use crate::domain::{Cell, Figure, Row, Split};
use crate::error::{Error, Result};
use crate::metrics::ScoringSet;
use crate::metrics::aggregate::{self, Scored};
use crate::metrics::bootstrap::Bootstrap;
use crate::service::Service;
use crate::service::phases::EvalView;
use crate::store::{BenchmarkVersion, StoredScore, SubmissionRecord};
use std::collections::{BTreeMap, HashMap};

/// What every row of one board is computed with.
struct Board<'a> {
    split: Split,
    filter: BoardFilter,
    view: &'a EvalView,
    set: &'a ScoringSet,
    /// The samples' sources, for the baselines' plans (`eval_plan`); empty unless `breakdown`.
    facts: &'a HashMap<String, crate::store::SampleFacts>,
    /// Whether the board is an eval breakdown (a domain or horizon of eval): baselines only.
    breakdown: bool,
    intervals: Intervals,
}

impl Service {
    /// `leaderboard`, computed.
    pub(super) async fn compute_board(
        &self,
        version: &BenchmarkVersion,
        split: Split,
        filter: BoardFilter,
        view: &EvalView,
    ) -> Result<Leaderboard> {
        let set = self.scoring_set(version).await?;
        let bootstrap = self.inner.boards.bootstrap;
        let secret = match split {
            Split::Eval => Some(self.eval_secret().await?),
            Split::Sft | Split::Rl => None,
        };
        // Each slice of a board its own resamples (two slices of one figure may hold as many
        // items).
        let slice = format!("{filter:?}");
        let mut rows = Vec::new();
        let records = self.inner.store.board(version.pk, split).await?;
        let entries = entries(&records);
        // Eval figures finer than Table 1's cells (a domain or horizon breakdown) are shown for
        // baselines only: any exact figure over part of a cell, from two submissions a team
        // controls, pins the one item they differ in there (docs/security.md, "Scores as an
        // oracle"). Baselines are flagged by the admins, never by a team.
        let breakdown = split == Split::Eval && filter != BoardFilter::default();
        // The samples' sources, for the baselines' plans (`eval_plan`): read once per board.
        let facts = if breakdown {
            self.inner.store.sample_facts(version.pk).await?
        } else {
            HashMap::new()
        };
        // A phase whose board is not shown while it runs: the baselines only.
        let hidden = split == Split::Eval && view.board_hidden();
        let board = Board {
            split,
            filter,
            view,
            set: &set,
            facts: &facts,
            breakdown,
            intervals: Intervals {
                bootstrap,
                secret,
                version_key: version.pk,
                slice,
            },
        };
        for record in records {
            if !on_board(&record, &entries, &set.fingerprint)
                || ((breakdown || hidden) && !record.baseline)
            {
                continue;
            }
            if let Some(row) = self.board_row(&board, record).await? {
                rows.push(row);
            }
        }
        rank_rows(&mut rows);
        Ok(Leaderboard {
            benchmark: version.benchmark.clone(),
            version: version.version.clone(),
            split,
            fingerprint: set.fingerprint.clone(),
            rows,
        })
    }

    /// One record's row of the board, unranked, with its intervals; none when a baseline's
    /// eval slice leaves nothing to show.
    async fn board_row(
        &self,
        board: &Board<'_>,
        record: SubmissionRecord,
    ) -> Result<Option<BoardRow>> {
        let (set, view, filter) = (board.set, board.view, board.filter);
        let items = self.board_items(set, &record, filter, view).await?;
        // A row released by the Ladder has no interval: it would tell what the rounding
        // keeps back.
        let laddered = board.split == Split::Eval
            && !record.baseline
            && view
                .ladder()
                .is_some_and(|(pk, _)| record.phase_pk == Some(pk));
        let row = if filter == BoardFilter::default() {
            self.published_row(set, view, &record).await?
        } else if board.breakdown {
            // A baseline's slice of eval, without what tells less than the breakdowns'
            // minimum of items, its sibling slices considered (`breakdown::withhold`).
            match self
                .eval_slice(set, board.facts, &record, filter, view)
                .await?
            {
                Some(row) => row,
                None => return Ok(None),
            }
        } else {
            aggregate::row(items.iter().map(|(cell, s)| Scored {
                cell: *cell,
                score: &s.score,
                missing: s.missing,
            }))
        };
        let shown: Vec<Figure> = if laddered {
            Vec::new()
        } else {
            Figure::all().filter(|f| row.figure(*f).is_some()).collect()
        };
        let ci = board.intervals.of(items, shown, record.id.clone()).await?;
        Ok(Some(BoardRow {
            rank: None,
            submission: record.id,
            team: record.team,
            model: record.model,
            baseline: record.baseline,
            row,
            ci,
        }))
    }

    /// A baseline's row over the eval slice `filter` selects, as the domain or horizon
    /// breakdown (or the joint slices by both) shows its group, without what the baseline's
    /// one plan withholds (`Service::eval_plan`). None when nothing is left.
    async fn eval_slice(
        &self,
        set: &ScoringSet,
        facts: &HashMap<String, crate::store::SampleFacts>,
        record: &SubmissionRecord,
        filter: BoardFilter,
        view: &EvalView,
    ) -> Result<Option<Row>> {
        use crate::metrics::breakdown::{self, Facet, Partition};
        let (partition, wanted) = match (filter.domain, filter.horizon) {
            (Some(d), None) => (Partition::By(Facet::Domain), d.as_str().to_owned()),
            (None, Some(h)) => (Partition::By(Facet::Horizon), h.as_str().to_owned()),
            (Some(d), Some(h)) => (
                Partition::DomainHorizon,
                format!("{}/{}", d.as_str(), h.as_str()),
            ),
            (None, None) => return Err(Error::internal("an eval slice with no filter")),
        };
        let items = self
            .board_items(set, record, BoardFilter::default(), view)
            .await?;
        let plan = self.eval_plan(set, facts, &items);
        let groups = breakdown::rows(items.iter().filter_map(|(cell, s)| {
            let item = set.items.get(usize::try_from(s.pos).ok()?)?;
            let scored = Scored {
                cell: *cell,
                score: &s.score,
                missing: s.missing,
            };
            Some((partition.group(item, ""), scored))
        }));
        Ok(plan.apply(partition, groups).remove(&wanted))
    }
}

/// How a board's intervals are drawn: the configured bootstrap on the open splits, and on eval
/// resamples keyed by the deployment's secret (none on a replica whose copy has no key).
#[derive(Clone)]
struct Intervals {
    bootstrap: Bootstrap,
    /// None on the open splits; on eval, the deployment's key if this copy has one.
    secret: Option<Option<String>>,
    version_key: i64,
    /// The board's slice (its filter), which keys the eval resamples.
    slice: String,
}

impl Intervals {
    /// The intervals of the `shown` figures of a row over `items`, drawn on the blocking pool.
    async fn of(
        &self,
        items: Vec<(Cell, StoredScore)>,
        shown: Vec<Figure>,
        id: String,
    ) -> Result<BTreeMap<String, [f64; 2]>> {
        let this = self.clone();
        tokio::task::spawn_blocking(move || this.draw(&items, shown, &id))
            .await
            .map_err(Error::internal)
    }

    fn draw(
        &self,
        items: &[(Cell, StoredScore)],
        shown: Vec<Figure>,
        id: &str,
    ) -> BTreeMap<String, [f64; 2]> {
        let mut ci = BTreeMap::new();
        for figure in shown {
            let values: Vec<f64> = items
                .iter()
                .filter(|(c, _)| figure.includes(*c))
                .map(|(_, s)| s.score.answer)
                .collect();
            let interval = match &self.secret {
                None => self.bootstrap.interval(&values),
                // A replica whose copy has no key: no eval intervals.
                Some(None) => None,
                Some(Some(secret)) => {
                    let keys = [id, self.slice.as_str()];
                    let keyed =
                        eval_bootstrap(self.bootstrap, secret, self.version_key, &keys, figure);
                    keyed.interval(&values).map(|b| b.map(at_display_precision))
                }
            };
            if let Some(interval) = interval {
                ci.insert(figure.key(), interval);
            }
        }
        ci
    }
}
