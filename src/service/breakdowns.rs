//! Breakdowns of a split's board (docs/server.md § Breakdowns): every ranked row's figures per
//! group of items (source, template, domain, horizon, or grounding by 2D and 3D target) and the
//! length of its completions, cached by the board generation like the leaderboards. On the
//! eval split a team's figures per group are withheld, as on a filtered board: only the
//! baselines' are shown, and of theirs only what one plan per baseline, shared by every
//! breakdown and filtered board, lets out: nothing that, combined with anything else
//! published, gives a figure over fewer than `quotas.eval_min_breakdown_items` items
//! (`breakdown::plan`; docs/security.md, "Breakdowns: withheld jointly"). Output lengths are shown for every row: they are
//! the submission's own text, and say nothing of the truth.

use super::{BenchmarkRef, BoardFilter, BreakdownQuery, ModelInfo, Service};
use crate::domain::{Row, Split};
use crate::error::{Error, Result};
use crate::metrics::ScoringSet;
use crate::metrics::aggregate::Scored;
use crate::metrics::breakdown::{self, Facet, OutputLengths, Partition, Plan};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::sync::Arc;

/// One row of a breakdown: a leaderboard row's submission, its figures per group, and the
/// length of its completions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct BreakdownRow {
    /// The rank on the split's leaderboard; none for a baseline.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rank: Option<u32>,
    pub submission: String,
    pub team: String,
    pub model: ModelInfo,
    pub baseline: bool,
    /// The row of each group the submission has items in; absent for a team's row on the eval
    /// split (withheld: docs/security.md).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub groups: Option<BTreeMap<String, Row>>,
    pub output: OutputLengths,
}

/// A split's board, broken down by one facet.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Breakdown {
    pub benchmark: String,
    pub version: String,
    pub split: Split,
    pub by: Facet,
    pub fingerprint: String,
    /// Every group of the split's items, with how many items it has.
    pub groups: BTreeMap<String, u64>,
    /// In leaderboard order.
    pub rows: Vec<BreakdownRow>,
}

/// What a breakdown is of.
pub(super) type BreakdownKey = (i64, Split, Facet, (Option<i64>, bool, bool));

impl Service {
    /// The breakdown of a split's leaderboard by the facet asked for.
    pub async fn breakdown(
        &self,
        benchmark: &BenchmarkRef,
        query: &BreakdownQuery,
    ) -> Result<Arc<Breakdown>> {
        let (by, split) = (query.by()?, query.split());
        let version = self.resolve(benchmark).await?;
        let view = match split {
            Split::Eval => self.eval_view(&version).await?,
            Split::Sft | Split::Rl => Default::default(),
        };
        let key: BreakdownKey = (version.pk, split, by, view.key());
        let generation =
            || async { Ok(self.inner.store.board_generation(version.pk, split).await?) };
        self.inner
            .boards
            .breakdowns
            .get_or_compute(key, generation, || {
                self.compute_breakdown(benchmark, &version, split, by, &view)
            })
            .await
    }

    /// `breakdown`, computed.
    async fn compute_breakdown(
        &self,
        benchmark: &BenchmarkRef,
        version: &crate::store::BenchmarkVersion,
        split: Split,
        by: Facet,
        view: &super::phases::EvalView,
    ) -> Result<Breakdown> {
        let board = self
            .leaderboard(benchmark, split, BoardFilter::default())
            .await?;
        let set = self.scoring_set(version).await?;
        let facts = self.inner.store.sample_facts(version.pk).await?;
        let source_of = |sample: &str| facts.get(sample).map_or("", |f| f.source.as_str());
        let mut groups: BTreeMap<String, u64> = BTreeMap::new();
        for item in set.items.iter().filter(|i| i.split == split) {
            if let Some(g) = by.group(item, source_of(&item.sample)) {
                *groups.entry(g).or_default() += 1;
            }
        }
        let records: HashMap<String, crate::store::SubmissionRecord> = self
            .inner
            .store
            .board(version.pk, split)
            .await?
            .into_iter()
            .map(|r| (r.id.clone(), r))
            .collect();
        let mut rows = Vec::with_capacity(board.rows.len());
        for row in &board.rows {
            let record = records.get(&row.submission).ok_or_else(|| {
                Error::internal(format!("board row {} has no record", row.submission))
            })?;
            let shown = split != Split::Eval || record.baseline;
            let groups = if shown {
                let items = self
                    .board_items(&set, record, BoardFilter::default(), view)
                    .await?;
                let plan = match split {
                    Split::Eval => Some(self.eval_plan(&set, &facts, &items)),
                    Split::Sft | Split::Rl => None,
                };
                let rows = breakdown::rows(items.iter().filter_map(|(cell, s)| {
                    let item = set.items.get(usize::try_from(s.pos).ok()?)?;
                    let scored = Scored {
                        cell: *cell,
                        score: &s.score,
                        missing: s.missing,
                    };
                    Some((by.group(item, source_of(&item.sample)), scored))
                }));
                Some(match plan {
                    Some(plan) => plan.apply(Partition::By(by), rows),
                    None => rows,
                })
            } else {
                None
            };
            let output = (*self.output_lengths(record.pk).await?).clone();
            rows.push(BreakdownRow {
                rank: row.rank,
                submission: row.submission.clone(),
                team: row.team.clone(),
                model: row.model.clone(),
                baseline: row.baseline,
                groups,
                output,
            });
        }
        Ok(Breakdown {
            benchmark: board.benchmark.clone(),
            version: board.version.clone(),
            split,
            by,
            fingerprint: board.fingerprint.clone(),
            groups,
            rows,
        })
    }

    /// The plan of a baseline's eval figures finer than the board's (`breakdown::plan`), over
    /// the items the board shows of it (`items`, from `board_items`), with the samples' sources
    /// (`facts`, read once by the caller): the same for every
    /// breakdown and every filtered board, so that what they publish together is bounded,
    /// whatever an attacker combines (docs/security.md, "Breakdowns: withheld jointly").
    pub(super) fn eval_plan(
        &self,
        set: &ScoringSet,
        facts: &HashMap<String, crate::store::SampleFacts>,
        items: &[(crate::domain::Cell, crate::store::StoredScore)],
    ) -> Plan {
        let min = self.inner.boards.min_breakdown_items;
        let source_of = |sample: &str| facts.get(sample).map_or("", |f| f.source.as_str());
        breakdown::plan(
            items.iter().filter_map(|(cell, s)| {
                let item = set.items.get(usize::try_from(s.pos).ok()?)?;
                let scored = Scored {
                    cell: *cell,
                    score: &s.score,
                    missing: s.missing,
                };
                Some((item, source_of(&item.sample), scored))
            }),
            min,
        )
    }

    /// The length of a submission's completions, read from its stored predictions once.
    async fn output_lengths(&self, submission_pk: i64) -> Result<Arc<OutputLengths>> {
        let read = self.read_output_lengths(submission_pk);
        self.inner.boards.output_lengths(submission_pk, read).await
    }

    /// `output_lengths`, read.
    async fn read_output_lengths(&self, submission_pk: i64) -> Result<Arc<OutputLengths>> {
        let text = self.inner.store.submission_records(submission_pk).await?;
        let lengths = tokio::task::spawn_blocking(move || {
            let records =
                crate::submission::read_predictions("predictions", &text).map_err(|e| {
                    Error::internal(format!("stored predictions of {submission_pk}: {e:?}"))
                })?;
            Ok::<_, Error>(breakdown::output_lengths(
                records.iter().map(|r| &r.prediction.body),
            ))
        })
        .await
        .map_err(Error::internal)??;
        Ok(Arc::new(lengths))
    }
}
