//! A closed phase's final ranking: each team's final submissions (selected, or chosen by the
//! default rule) over the private part, the team ranked by its best, the baselines after them
//! over the same items, and the items themselves so that anyone can score the ranking again.

use super::private::{row_over, team_graph_means};
use super::{PhaseState, PhaseView};
use crate::domain::{Row, Split};
use crate::error::{Error, Result};
use crate::metrics::ScoringSet;
use crate::service::{BenchmarkRef, ModelInfo, Service};
use crate::store::{BenchmarkVersion, Part, Phase, SubmissionRecord};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// One team's row of a phase's final ranking: its best final submission over the private part.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct FinalRow {
    /// None for a baseline (listed after the teams, as on every board).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rank: Option<u32>,
    pub team: String,
    pub submission: String,
    pub model: ModelInfo,
    pub baseline: bool,
    /// Whether the team selected it (false: chosen by the default rule).
    pub selected: bool,
    /// The submission's row over the private part.
    pub row: Row,
}

/// A closed phase's final ranking (docs/server.md § Phases).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct FinalRanking {
    pub phase: PhaseView,
    /// The eval items every row is over: the private part (every eval item for a phase over
    /// all of them), by id, published with the ranking so that anyone can score it again
    /// offline (`chronograph score` on these items).
    pub items: Vec<String>,
    pub rows: Vec<FinalRow>,
}

impl Service {
    /// A closed phase's final ranking: each team's final submissions (those it selected, or
    /// by default its `finals` best by the public part's overall figure, the later first on a
    /// tie), each over the private part; the team ranked by its best of them. The version's
    /// baselines follow, over the same items, unranked. Refused before the phase closes.
    pub async fn final_ranking(
        &self,
        benchmark: &BenchmarkRef,
        name: &str,
    ) -> Result<FinalRanking> {
        let version = self.resolve(benchmark).await?;
        let phases = self.inner.store.phases(version.pk).await?;
        let phase = phases.iter().find(|p| p.name == name).ok_or_else(|| {
            Error::NotFound(format!(
                "`{}` version `{}` has no phase `{name}`",
                version.benchmark, version.version
            ))
        })?;
        let now = crate::store::now();
        let view = self.phase_view(&version, phase, &now);
        if view.state != PhaseState::Closed {
            return Err(Error::Forbidden(format!(
                "phase `{name}` has not closed: its final ranking is published when it closes{}",
                phase
                    .closes_at
                    .as_deref()
                    .map(|c| format!(", at {c}"))
                    .unwrap_or_default()
            )));
        }
        let set = self.scoring_set(&version).await?;
        let private = match phase.part {
            Part::Public => Some(self.private_mask(&version, phase).await?),
            Part::All => None,
        };
        let parts = Parts {
            set: &set,
            private: private.as_deref().map(Vec::as_slice),
        };
        let items: Vec<String> = set
            .items
            .iter()
            .enumerate()
            .filter(|(pos, i)| i.split == Split::Eval && parts.in_final(*pos))
            .map(|(_, i)| i.id.clone())
            .collect();
        let mut rows: Vec<FinalRow> = self
            .team_candidates(&parts, phase)
            .await?
            .into_values()
            .filter_map(|subs| team_final(subs, phase.finals))
            .collect();
        rows.extend(self.baseline_finals(&parts, &version).await?);
        rank_finals(&mut rows);
        Ok(FinalRanking {
            phase: view,
            items,
            rows,
        })
    }

    /// The teams' submissions of a phase (hidden ones and baselines left out), by team, each
    /// with its rows over the public part and over the final items.
    async fn team_candidates(
        &self,
        parts: &Parts<'_>,
        phase: &Phase,
    ) -> Result<HashMap<i64, Vec<Candidate>>> {
        let mut by_team: HashMap<i64, Vec<Candidate>> = HashMap::new();
        for r in self.inner.store.phase_submissions(phase.pk).await? {
            if r.baseline || r.hidden {
                continue;
            }
            let scores = self.inner.store.item_scores(r.pk).await?;
            let public = row_over(parts.set, &scores, |pos| parts.in_public(pos));
            let fin = team_graph_means(row_over(parts.set, &scores, |pos| parts.in_final(pos)));
            by_team.entry(r.team_pk).or_default().push((r, public, fin));
        }
        Ok(by_team)
    }

    /// The version's baselines on the eval board, over the final items, unranked.
    async fn baseline_finals(
        &self,
        parts: &Parts<'_>,
        version: &BenchmarkVersion,
    ) -> Result<Vec<FinalRow>> {
        let mut rows = Vec::new();
        for r in self.inner.store.board(version.pk, Split::Eval).await? {
            if !r.baseline {
                continue;
            }
            let scores = self.inner.store.item_scores(r.pk).await?;
            rows.push(FinalRow {
                rank: None,
                team: r.team,
                submission: r.id,
                model: r.model,
                baseline: true,
                selected: false,
                row: row_over(parts.set, &scores, |pos| parts.in_final(pos)),
            });
        }
        Ok(rows)
    }
}

/// A team's submission of a phase with its row over the public part and its row over the final
/// items (its graph means as a team's are published).
type Candidate = (SubmissionRecord, Row, Row);

/// Which eval items a final ranking's rows are over, and which the public part was.
struct Parts<'a> {
    set: &'a ScoringSet,
    /// The phase's private part by item position; none for a phase over every eval item.
    private: Option<&'a [bool]>,
}

impl Parts<'_> {
    /// Whether a final row is over the item: the private part, or every eval item.
    fn in_final(&self, pos: usize) -> bool {
        match self.private {
            Some(mask) => mask.get(pos).copied().unwrap_or(false),
            None => self
                .set
                .items
                .get(pos)
                .is_some_and(|i| i.split == Split::Eval),
        }
    }

    /// Whether the item was in the public part while the phase ran.
    fn in_public(&self, pos: usize) -> bool {
        match self.private {
            Some(mask) => !mask.get(pos).copied().unwrap_or(false),
            None => true,
        }
    }
}

/// A team's row of the final ranking: its best final submission over the final items. Its
/// finals are those it selected, or else its `finals` best by the public part's overall
/// figure (the later first on a tie).
fn team_final(mut subs: Vec<Candidate>, finals: u32) -> Option<FinalRow> {
    let selected: Vec<_> = subs
        .iter()
        .filter(|(r, _, _)| r.selected_final)
        .cloned()
        .collect();
    let finals = if selected.is_empty() {
        subs.sort_by(|a, b| {
            let (x, y) = (a.1.overall.unwrap_or(0.0), b.1.overall.unwrap_or(0.0));
            y.total_cmp(&x).then(b.0.pk.cmp(&a.0.pk))
        });
        subs.into_iter().take(finals as usize).collect()
    } else {
        selected
    };
    let best = finals.into_iter().max_by(|a, b| {
        let (x, y) = (a.2.overall.unwrap_or(0.0), b.2.overall.unwrap_or(0.0));
        x.total_cmp(&y).then(b.0.pk.cmp(&a.0.pk))
    });
    best.map(|(r, _, fin)| FinalRow {
        rank: None,
        team: r.team,
        submission: r.id,
        model: r.model,
        baseline: false,
        selected: r.selected_final,
        row: fin,
    })
}

/// Orders the rows as the board does (teams by overall, best first, then the baselines) and
/// ranks the teams, ties sharing a rank.
fn rank_finals(rows: &mut [FinalRow]) {
    rows.sort_by(|a, b| {
        let (x, y) = (a.row.overall.unwrap_or(0.0), b.row.overall.unwrap_or(0.0));
        a.baseline
            .cmp(&b.baseline)
            .then(y.total_cmp(&x))
            .then(a.team.cmp(&b.team))
    });
    let mut rank = 0u32;
    let mut previous: Option<f64> = None;
    for (i, row) in rows.iter_mut().enumerate().filter(|(_, r)| !r.baseline) {
        let overall = row.row.overall.unwrap_or(0.0);
        if previous != Some(overall) {
            rank = i as u32 + 1;
        }
        previous = Some(overall);
        row.rank = Some(rank);
    }
}
