//! Leaderboards and comparisons: rows ranked per split (and filter), cached by the board
//! generation they were computed at, with bootstrap intervals and paired tests.

use super::phases::EvalView;
use super::{BenchmarkRef, ModelInfo, Service};
use crate::domain::{Cell, Domain, Figure, Horizon, Row, Split};
use crate::error::{Error, Result};
use crate::metrics::ScoringSet;
use crate::metrics::aggregate::{self, Scored};
use crate::metrics::bootstrap::Bootstrap;
use crate::store::{BenchmarkVersion, StoredScore, SubmissionRecord};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::sync::Arc;

/// Which part of a split a leaderboard ranks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct BoardFilter {
    pub domain: Option<Domain>,
    pub horizon: Option<Horizon>,
}

/// Run conditions a leaderboard may be narrowed to, matched exactly against the submissions'
/// model info (docs/server.md § Leaderboards). Baselines are kept: they are the reference
/// points of every view.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RunFilter {
    pub prompt_style: Option<String>,
    pub frames_protocol: Option<String>,
    pub reasoning_effort: Option<String>,
    pub base_model: Option<String>,
}

impl RunFilter {
    pub fn is_empty(&self) -> bool {
        *self == RunFilter::default()
    }

    fn keeps(&self, row: &BoardRow) -> bool {
        let RunFilter {
            prompt_style,
            frames_protocol,
            reasoning_effort,
            base_model,
        } = self;
        let m = &row.model;
        let matches = |want: &Option<String>, have: &Option<String>| {
            want.as_ref().is_none_or(|w| have.as_ref() == Some(w))
        };
        row.baseline
            || (matches(prompt_style, &m.prompt_style)
                && matches(frames_protocol, &m.frames_protocol)
                && matches(reasoning_effort, &m.reasoning_effort)
                && matches(base_model, &m.base_model))
    }
}

impl Leaderboard {
    /// The rows a run filter keeps, ranked again among themselves (ties share a rank).
    pub fn narrowed(&self, runs: &RunFilter) -> Leaderboard {
        let mut board = self.clone();
        board.rows.retain(|r| runs.keeps(r));
        rank_rows(&mut board.rows);
        board
    }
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

/// One figure compared between two submissions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct FigureDelta {
    pub a: f64,
    pub b: f64,
    /// `a - b`, ×100.
    pub delta: f64,
    /// Paired-bootstrap two-sided p-value; absent on eval, where only `significant` is
    /// published (docs/security.md, "Intervals and p-values on eval").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_value: Option<f64>,
    /// p < 0.05.
    pub significant: bool,
}

/// Two submissions side by side.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Comparison {
    pub a: String,
    pub b: String,
    pub split: Split,
    pub figures: BTreeMap<String, FigureDelta>,
}

impl Service {
    /// The per-item answers and cells of a submission, restricted by a filter and, on eval, to
    /// the items `view` lets a published figure depend on (the public part while a phase over
    /// it runs): every eval figure derived from these (intervals, comparisons, breakdowns,
    /// filtered boards) is over them alone.
    pub(super) async fn board_items(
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

    /// The leaderboard: public rows of the parameters in force, ranked by `overall`, with CIs.
    pub async fn leaderboard(
        &self,
        benchmark: &BenchmarkRef,
        split: Split,
        filter: BoardFilter,
    ) -> Result<Arc<Leaderboard>> {
        let version = self.resolve(benchmark).await?;
        let (keyed, view) = match split {
            Split::Eval => (
                self.eval_secret().await?.is_some(),
                self.eval_view(&version).await?,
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
        let generation = || self.inner.store.board_generation(version.pk, split);
        self.inner
            .boards
            .get_or_compute(key, generation, || {
                self.compute_board(&version, split, filter, &view)
            })
            .await
    }

    /// `leaderboard`, computed.
    async fn compute_board(
        &self,
        version: &BenchmarkVersion,
        split: Split,
        filter: BoardFilter,
        view: &EvalView,
    ) -> Result<Leaderboard> {
        let set = self.scoring_set(version).await?;
        let bootstrap = self.inner.config.leaderboard;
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
        for record in records {
            if !on_board(&record, &entries, &set.fingerprint)
                || ((breakdown || hidden) && !record.baseline)
            {
                continue;
            }
            let items = self.board_items(&set, &record, filter, view).await?;
            // A row released by the Ladder has no interval: it would tell what the rounding
            // keeps back.
            let laddered = split == Split::Eval
                && !record.baseline
                && view
                    .ladder()
                    .is_some_and(|(pk, _)| record.phase_pk == Some(pk));
            let row = if filter == BoardFilter::default() {
                self.published_row(&set, view, &record).await?
            } else if breakdown {
                // A baseline's slice of eval, without what tells less than the breakdowns'
                // minimum of items, its sibling slices considered (`breakdown::withhold`).
                match self.eval_slice(&set, &facts, &record, filter, view).await? {
                    Some(row) => row,
                    None => continue,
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
            let (secret, version_key, id) = (secret.clone(), version.pk, record.id.clone());
            let slice = slice.clone();
            let ci = tokio::task::spawn_blocking(move || {
                let mut ci = BTreeMap::new();
                for figure in shown {
                    let values: Vec<f64> = items
                        .iter()
                        .filter(|(c, _)| figure.includes(*c))
                        .map(|(_, s)| s.score.answer)
                        .collect();
                    let interval = match &secret {
                        None => bootstrap.interval(&values),
                        // A replica whose copy has no key: no eval intervals.
                        Some(None) => None,
                        Some(Some(secret)) => {
                            let keys = [id.as_str(), slice.as_str()];
                            let keyed =
                                eval_bootstrap(bootstrap, secret, version_key, &keys, figure);
                            keyed.interval(&values).map(|b| b.map(at_display_precision))
                        }
                    };
                    if let Some(interval) = interval {
                        ci.insert(figure.key(), interval);
                    }
                }
                ci
            })
            .await
            .map_err(Error::internal)?;
            rows.push(BoardRow {
                rank: None,
                submission: record.id,
                team: record.team,
                model: record.model,
                baseline: record.baseline,
                row,
                ci,
            });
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

    /// Two public submissions of one benchmark and split, figure by figure.
    pub async fn compare(&self, benchmark: &BenchmarkRef, a: &str, b: &str) -> Result<Comparison> {
        let version = self.resolve(benchmark).await?;
        let set = self.scoring_set(&version).await?;
        let mut sides = Vec::new();
        for id in [a, b] {
            // A private, hidden or other version's submission answers exactly as one that does
            // not exist, so that compare tells nothing of what is not on the board.
            let absent = || {
                Error::NotFound(format!(
                    "no public submission `{}` of `{benchmark}`",
                    id.chars().take(64).collect::<String>()
                ))
            };
            let r = match self.inner.store.submission(id).await {
                Ok(r) => r,
                Err(Error::NotFound(_)) => return Err(absent()),
                Err(e) => return Err(e),
            };
            if !r.public || r.hidden || r.version_pk != version.pk {
                return Err(absent());
            }
            sides.push(r);
        }
        if sides[0].split != sides[1].split {
            return Err(Error::BadRequest(format!(
                "`{a}` is of split `{}` and `{b}` of `{}`: only one split compares",
                sides[0].split, sides[1].split
            )));
        }
        let split = sides[0].split;
        let view = match split {
            Split::Eval => self.eval_view(&version).await?,
            Split::Sft | Split::Rl => EvalView::default(),
        };
        if let Some(phase) = &view.phase
            && (view.board_hidden() || view.ladder().is_some())
        {
            return Err(Error::Forbidden(format!(
                "eval comparisons are off while phase `{}` runs{}: its figures are released \
                 {}",
                phase.name,
                phase
                    .closes_at
                    .as_deref()
                    .map(|c| format!(" (it closes at {c})"))
                    .unwrap_or_default(),
                if view.board_hidden() {
                    "to each team alone"
                } else {
                    "through the Ladder, which a comparison would get round"
                }
            )));
        }
        let xa = self
            .board_items(&set, &sides[0], BoardFilter::default(), &view)
            .await?;
        let xb = self
            .board_items(&set, &sides[1], BoardFilter::default(), &view)
            .await?;
        let bootstrap = self.inner.config.leaderboard;
        let secret = match split {
            Split::Eval => Some(self.eval_secret().await?.ok_or_else(|| {
                Error::Forbidden(
                    "this read-only replica's copy of the database has no key for eval \
                     comparisons (it was taken before the writer made one): ask the writer, \
                     or refresh the replica from a newer backup"
                        .into(),
                )
            })?),
            Split::Sft | Split::Rl => None,
        };
        let (version_key, mut pair) = (version.pk, [sides[0].id.clone(), sides[1].id.clone()]);
        pair.sort();
        let figures = tokio::task::spawn_blocking(move || {
            let mut out = BTreeMap::new();
            for figure in Figure::all() {
                let pick = |xs: &[(Cell, StoredScore)]| -> Vec<f64> {
                    xs.iter()
                        .filter(|(c, _)| figure.includes(*c))
                        .map(|(_, s)| s.score.answer)
                        .collect()
                };
                let (va, vb) = (pick(&xa), pick(&xb));
                if va.is_empty() || va.len() != vb.len() {
                    continue;
                }
                let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64 * 100.0;
                // On eval the resamples are keyed by the deployment's secret and the pair (the
                // same for a, b as for b, a), and only the mark is published.
                let (p_value, published) = match &secret {
                    None => {
                        let p = bootstrap.paired_p_value(&va, &vb).unwrap_or(1.0);
                        (p, Some(p))
                    }
                    Some(secret) => {
                        let ids = [pair[0].as_str(), pair[1].as_str()];
                        let keyed = eval_bootstrap(bootstrap, secret, version_key, &ids, figure);
                        (keyed.paired_p_value(&va, &vb).unwrap_or(1.0), None)
                    }
                };
                out.insert(
                    figure.key(),
                    FigureDelta {
                        a: mean(&va),
                        b: mean(&vb),
                        delta: mean(&va) - mean(&vb),
                        p_value: published,
                        significant: p_value < 0.05,
                    },
                );
            }
            out
        })
        .await
        .map_err(Error::internal)?;
        Ok(Comparison {
            a: a.into(),
            b: b.into(),
            split,
            figures,
        })
    }
}

/// The name of the eval resamples' key in `deployment_secrets`.
const EVAL_SECRET: &str = "eval_bootstrap";

impl Service {
    /// The deployment's key of eval resamples, kept in the database: made by a writing server
    /// at its start (`prepare`) or first need, read by a replica from its copy. `None` on a
    /// replica whose copy was taken before the writer made one: it never writes, and serves no
    /// eval intervals rather than resamples of its own.
    pub(super) async fn eval_secret(&self) -> Result<Option<String>> {
        if let Some(secret) = self.inner.eval_secret.get() {
            return Ok(Some(secret.clone()));
        }
        let store = &self.inner.store;
        let secret = if self.inner.config.server.read_only {
            store.deployment_secret(EVAL_SECRET).await?
        } else {
            Some(store.make_deployment_secret(EVAL_SECRET).await?)
        };
        if let Some(secret) = &secret {
            let _ = self.inner.eval_secret.set(secret.clone());
        }
        Ok(secret)
    }

    /// What a writing server makes before it serves: the eval resamples' key, so that a backup
    /// taken from then on carries it to the replicas.
    pub async fn prepare(&self) -> Result<()> {
        if !self.inner.config.server.read_only {
            self.eval_secret().await?;
        }
        Ok(())
    }
}

/// The bootstrap of an eval figure: `leaderboard.resamples` resamples whose seed is derived from
/// the deployment's secret, the version, `keys` (an interval's submission and board slice, or
/// a comparison's pair) and the figure, so that no client can replicate them (the configured seed, which
/// is public, would let a team solve an interval or a p-value for the items behind it) and no
/// two figures share them.
fn eval_bootstrap(
    bootstrap: Bootstrap,
    secret: &str,
    version: i64,
    keys: &[&str],
    figure: Figure,
) -> Bootstrap {
    use sha2::Digest as _;
    let mut hash = sha2::Sha256::new();
    hash.update(b"chronograph eval bootstrap\0");
    hash.update(secret.as_bytes());
    hash.update(version.to_le_bytes());
    for key in keys {
        hash.update(b"\0");
        hash.update(key.as_bytes());
    }
    hash.update(b"\0");
    hash.update(figure.key().as_bytes());
    let digest = hash.finalize();
    let mut seed = [0u8; 8];
    seed.copy_from_slice(&digest[..8]);
    Bootstrap {
        resamples: bootstrap.resamples,
        seed: u64::from_le_bytes(seed),
    }
}

/// An eval figure beyond the cells (an interval's bound, a team's graph mean) as the page
/// shows it (one decimal): finer digits would be a figure of their own.
pub(super) fn at_display_precision(bound: f64) -> f64 {
    (bound * 10.0).round() / 10.0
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
    pub(super) async fn rank_of(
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
