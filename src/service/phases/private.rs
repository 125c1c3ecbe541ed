//! What a published eval figure is over while a phase runs: the private part of the eval items
//! (a keyed draw per Table 1 cell), the view of a version's eval split now, and a submission's
//! row as published through it: over the public part, through the Ladder when the phase has
//! one, and with a team's graph means at display precision.

use super::PhaseState;
use super::{EvalView, PrivateMask, state::state_at};
use crate::domain::{Row, Split};
use crate::error::{Error, Result};
use crate::metrics::ScoringSet;
use crate::metrics::aggregate::{self, Scored};
use crate::service::Service;
use crate::store::{BenchmarkVersion, Part, Phase, SubmissionRecord};
use std::collections::BTreeMap;
use std::sync::Arc;

/// The private part of a phase's eval items, by position: within each Table 1 cell, the items
/// ordered by a keyed hash of the benchmark id, the phase (its version and name) and the item
/// id, the first `round(fraction × n)` private, and at least one item in each part of a cell
/// of two or more. No team can compute it without the deployment's key, and each phase has its
/// own: a closed phase's published list says nothing of another phase's part.
pub(super) fn private_part(
    set: &ScoringSet,
    secret: &str,
    benchmark: &str,
    phase: &str,
    fraction: f64,
) -> Vec<bool> {
    use sha2::Digest as _;
    let mut by_cell: BTreeMap<crate::domain::Cell, Vec<([u8; 32], usize)>> = BTreeMap::new();
    for (pos, item) in set.items.iter().enumerate() {
        if item.split != Split::Eval {
            continue;
        }
        let mut h = sha2::Sha256::new();
        h.update(b"chronograph private part\0");
        h.update(secret.as_bytes());
        h.update(b"\0");
        h.update(benchmark.as_bytes());
        h.update(b"\0");
        h.update(phase.as_bytes());
        h.update(b"\0");
        h.update(item.id.as_bytes());
        by_cell
            .entry(item.cell)
            .or_default()
            .push((h.finalize().into(), pos));
    }
    let mut private = vec![false; set.items.len()];
    for items in by_cell.values_mut() {
        items.sort_unstable();
        let n = match items.len() {
            0 | 1 => (fraction * items.len() as f64).round() as usize,
            len => ((fraction * len as f64).round() as usize).clamp(1, len - 1),
        };
        for (_, pos) in items.iter().take(n) {
            private[*pos] = true;
        }
    }
    private
}

/// The row of a submission over the items `keep` lets through.
pub(super) fn row_over(
    set: &ScoringSet,
    scores: &[crate::store::StoredScore],
    keep: impl Fn(usize) -> bool,
) -> Row {
    aggregate::row(scores.iter().filter_map(|s| {
        let pos = usize::try_from(s.pos).ok()?;
        let item = set.items.get(pos)?;
        keep(pos).then_some(Scored {
            cell: item.cell,
            score: &s.score,
            missing: s.missing,
        })
    }))
}

/// A team's eval row with its graph means as the eval split publishes them: the format and
/// graph means at display precision (0.1), the nine component means withheld. Each is a mean
/// over every eval item with a reference trace, of a quantity the team's trace sets per item:
/// exact, one figure encodes a score per item (a trace of a distinct prime number of states
/// per item made `state_count` give back 7 reference state counts, the answers of
/// `understanding.action.count` items, from one submission). Rounded, each changes by a step
/// over about 1,800 items' worth of the quantity, so it tells no more than a cell does
/// (docs/security.md, "What a published figure may tell"). Baselines, which the admins
/// flag, and the open splits keep them exact.
pub(super) fn team_graph_means(mut row: Row) -> Row {
    use crate::service::leaderboards::at_display_precision;
    row.graph.format = row.graph.format.map(at_display_precision);
    row.graph.graph = row.graph.graph.map(at_display_precision);
    row.graph.components.clear();
    row
}

/// A row with every figure rounded to a multiple of `step` (the Ladder's release).
fn rounded(row: &Row, step: f64) -> Row {
    let r = |x: f64| (x / step).round() * step;
    let mut out = row.clone();
    out.overall = row.overall.map(r);
    for v in out.cells.values_mut() {
        *v = r(*v);
    }
    for v in out.tracks.values_mut() {
        *v = r(*v);
    }
    out.graph = Default::default();
    out
}

impl Service {
    /// What the eval figures of `version` are over now.
    pub(in crate::service) async fn eval_view(
        &self,
        version: &BenchmarkVersion,
    ) -> Result<EvalView> {
        let now = crate::store::now();
        let running = self
            .inner
            .store
            .phases(version.pk)
            .await?
            .into_iter()
            .find(|p| state_at(p, &now) == PhaseState::Open);
        let Some(phase) = running else {
            return Ok(EvalView::default());
        };
        let private = match phase.part {
            Part::All => None,
            Part::Public => Some(self.private_mask(version, &phase).await?),
        };
        Ok(EvalView {
            phase: Some(phase),
            private,
        })
    }

    /// `private_part` of a version, kept once built.
    pub(super) async fn private_mask(
        &self,
        version: &BenchmarkVersion,
        phase: &Phase,
    ) -> Result<PrivateMask> {
        let build = self.build_private_mask(version, phase);
        self.inner
            .boards
            .private_part(version.pk, phase.pk, build)
            .await
    }

    /// `private_mask`, built.
    async fn build_private_mask(
        &self,
        version: &BenchmarkVersion,
        phase: &Phase,
    ) -> Result<PrivateMask> {
        let fraction = phase.private_fraction;
        let phase_key = format!("{}\0{}", version.version, phase.name);
        let secret = self.eval_secret().await?.ok_or_else(|| {
            Error::Forbidden(
                "this read-only replica's copy of the database has no key for the eval split's \
                 private part (it was taken before the writer made one): ask the writer, or \
                 refresh the replica from a newer backup"
                    .into(),
            )
        })?;
        let set = self.scoring_set(version).await?;
        let benchmark = version.benchmark.clone();
        let mask = tokio::task::spawn_blocking(move || {
            Arc::new(private_part(
                &set, &secret, &benchmark, &phase_key, fraction,
            ))
        })
        .await
        .map_err(Error::internal)?;
        Ok(mask)
    }

    /// The row of an eval submission as published now: over the public part while a phase over
    /// it runs, and through the Ladder when the phase has one; the stored row otherwise.
    pub(in crate::service) async fn published_row(
        &self,
        set: &ScoringSet,
        view: &EvalView,
        record: &SubmissionRecord,
    ) -> Result<Row> {
        if record.split != Split::Eval {
            return Ok(record.row.clone());
        }
        let row = if view.private.is_none() && view.ladder().is_none() {
            record.row.clone()
        } else if let Some((phase_pk, step)) = view.ladder()
            && record.phase_pk == Some(phase_pk)
            && !record.baseline
        {
            self.ladder_row(set, view, record, phase_pk, step).await?
        } else {
            let scores = self.inner.store.item_scores(record.pk).await?;
            row_over(set, &scores, |pos| view.shows(pos))
        };
        Ok(if record.baseline {
            row
        } else {
            team_graph_means(row)
        })
    }

    /// The Ladder (Blum & Hardt, ICML 2015) over a team's submissions of a phase, oldest first:
    /// a submission's public-part row is released, rounded to the step, only when its overall
    /// figure beats the best released so far by more than the step; otherwise the best
    /// released row is published again.
    async fn ladder_row(
        &self,
        set: &ScoringSet,
        view: &EvalView,
        record: &SubmissionRecord,
        phase_pk: i64,
        step: f64,
    ) -> Result<Row> {
        let mine: Vec<SubmissionRecord> = self
            .inner
            .store
            .phase_submissions(phase_pk)
            .await?
            .into_iter()
            .filter(|r| r.team_pk == record.team_pk && r.pk <= record.pk)
            .collect();
        let mut best: Option<Row> = None;
        for r in &mine {
            let scores = self.inner.store.item_scores(r.pk).await?;
            let row = row_over(set, &scores, |pos| view.shows(pos));
            let overall = row.overall.unwrap_or(0.0);
            let bar = best
                .as_ref()
                .map_or(f64::NEG_INFINITY, |b| b.overall.unwrap_or(0.0) + step);
            if overall > bar {
                best = Some(rounded(&row, step));
            }
        }
        Ok(best.unwrap_or_default())
    }
}
