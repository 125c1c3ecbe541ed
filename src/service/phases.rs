//! Challenge phases (docs/server.md § Phases): the windows in which a version's eval split takes
//! submissions, their own quotas, and which part of the eval split a published figure may
//! depend on while one runs. The eval items are split, per Table 1 cell, into a public part
//! and a private part by a key only the deployment holds; while a phase that scores the public
//! part runs, every figure about an eval submission is over the public part alone, and the
//! private part's figures are published for everyone at once when it closes, as the phase's
//! final ranking of each team's selected final submissions. A version without phases is a
//! standing benchmark: every eval figure is over every item, as before phases existed.

use super::{BenchmarkRef, ModelInfo, Service};
use crate::domain::{Row, Split};
use crate::error::{Error, Result};
use crate::metrics::ScoringSet;
use crate::metrics::aggregate::{self, Scored};
use crate::store::{BenchmarkVersion, NewPhase, Part, Phase, SubmissionRecord};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::sync::Arc;
use time::OffsetDateTime;
use time::format_description::well_known::Rfc3339;

/// The private part's share of each cell when a phase names none.
pub const DEFAULT_PRIVATE_FRACTION: f64 = 0.5;
/// The final submissions a team may select in a phase when it names no number.
pub const DEFAULT_FINALS: u32 = 2;

/// A phase to add (`chronograph phase add`, `POST /admin/benchmarks/{b}/phases`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PhaseSpec {
    pub name: String,
    /// RFC 3339; absent: now.
    #[serde(default)]
    pub opens_at: Option<String>,
    /// RFC 3339; absent: the phase never closes (a standing phase).
    #[serde(default)]
    pub closes_at: Option<String>,
    /// Which part of the eval split its figures are over while it runs; absent: `public` for a
    /// phase that closes, `all` for one that never does.
    #[serde(default)]
    pub part: Option<Part>,
    /// The private part's share of each Table 1 cell, above 0 and below 1 (default 0.5).
    #[serde(default)]
    pub private_fraction: Option<f64>,
    /// Whether its board is shown while it runs (default true); a hidden board lists the
    /// baselines only, and each team sees its own figures.
    #[serde(default)]
    pub board_shown: Option<bool>,
    /// Eval submissions per team per UTC day in the phase; absent: `quotas.eval_per_day`.
    #[serde(default)]
    pub eval_per_day: Option<u32>,
    /// Eval submissions per team in the phase; absent: `quotas.eval_total`.
    #[serde(default)]
    pub eval_total: Option<u32>,
    /// The Ladder's step in points (×100): a team's new score is released only when it beats
    /// the team's best by more than the step, rounded to it. Absent: no Ladder.
    #[serde(default)]
    pub ladder_step: Option<f64>,
    /// How many final submissions a team may select (default 2).
    #[serde(default)]
    pub finals: Option<u32>,
}

/// Where a phase is in its life.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum PhaseState {
    Upcoming,
    Open,
    Closed,
}

/// A phase as anyone may see it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct PhaseView {
    pub benchmark: String,
    pub version: String,
    pub name: String,
    pub opens_at: String,
    /// Absent: never closes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub closes_at: Option<String>,
    pub state: PhaseState,
    /// Which part of the eval split its figures are over while it runs.
    pub part: Part,
    pub private_fraction: f64,
    pub board_shown: bool,
    /// Its quotas per team, per UTC day and in all.
    pub eval_per_day: u32,
    pub eval_total: u32,
    /// The Ladder's step, in points; absent: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ladder_step: Option<f64>,
    pub finals: u32,
    /// Whether its private part's figures are published: a `public` phase that has closed.
    pub revealed: bool,
}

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

/// By item position, whether an eval item is in the private part.
pub(super) type PrivateMask = Arc<Vec<bool>>;

/// What the eval figures of a version are over now.
#[derive(Clone, Debug, Default)]
pub(super) struct EvalView {
    /// The running phase, if any.
    pub phase: Option<Phase>,
    /// While a phase that scores the public part runs: by item position, whether the item is
    /// in the private part (left out of every published figure).
    pub private: Option<Arc<Vec<bool>>>,
}

impl EvalView {
    /// Whether an item position may be in a published figure now.
    pub fn shows(&self, pos: usize) -> bool {
        self.private
            .as_ref()
            .is_none_or(|p| !p.get(pos).copied().unwrap_or(false))
    }

    /// What tells two views apart for the board caches.
    pub fn key(&self) -> (Option<i64>, bool, bool) {
        match &self.phase {
            None => (None, true, false),
            Some(p) => (
                Some(p.pk),
                p.board_shown,
                self.private.is_some() || p.ladder_step.is_some(),
            ),
        }
    }

    /// The running phase's Ladder step, if it has one.
    pub fn ladder(&self) -> Option<(i64, f64)> {
        self.phase
            .as_ref()
            .and_then(|p| p.ladder_step.map(|s| (p.pk, s)))
    }

    /// Whether team rows are left off the eval board while the phase runs.
    pub fn board_hidden(&self) -> bool {
        self.phase.as_ref().is_some_and(|p| !p.board_shown)
    }
}

fn parse_time(field: &str, text: &str) -> Result<OffsetDateTime> {
    OffsetDateTime::parse(text.trim(), &Rfc3339).map_err(|e| {
        Error::invalid(
            "invalid phase",
            vec![crate::error::Detail {
                record: "phase".into(),
                field: field.into(),
                message: format!("`{text}` is not an RFC 3339 time ({e})"),
            }],
        )
    })
}

fn bad(field: &str, message: impl Into<String>) -> Error {
    Error::invalid(
        "invalid phase",
        vec![crate::error::Detail {
            record: "phase".into(),
            field: field.into(),
            message: message.into(),
        }],
    )
}

/// Where a phase is at `now` (a stored timestamp: they sort as text).
fn state_at(p: &Phase, now: &str) -> PhaseState {
    if now < p.opens_at.as_str() {
        PhaseState::Upcoming
    } else if p.closes_at.as_deref().is_some_and(|c| now >= c) {
        PhaseState::Closed
    } else {
        PhaseState::Open
    }
}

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

/// A row with every figure rounded to a multiple of `step` (the Ladder's release).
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
    use super::leaderboards::at_display_precision;
    row.graph.format = row.graph.format.map(at_display_precision);
    row.graph.graph = row.graph.graph.map(at_display_precision);
    row.graph.components.clear();
    row
}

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
    fn phase_view(&self, version: &BenchmarkVersion, p: &Phase, now: &str) -> PhaseView {
        let quotas = &self.inner.config.quotas;
        let state = state_at(p, now);
        PhaseView {
            benchmark: version.benchmark.clone(),
            version: version.version.clone(),
            name: p.name.clone(),
            opens_at: p.opens_at.clone(),
            closes_at: p.closes_at.clone(),
            state,
            part: p.part,
            private_fraction: p.private_fraction,
            board_shown: p.board_shown,
            eval_per_day: p.eval_per_day.unwrap_or(quotas.eval_per_day),
            eval_total: p.eval_total.unwrap_or(quotas.eval_total),
            ladder_step: p.ladder_step,
            finals: p.finals,
            revealed: p.part == Part::Public && state == PhaseState::Closed,
        }
    }

    /// The phases of a benchmark version, in the order they open.
    pub async fn phases(&self, benchmark: &BenchmarkRef) -> Result<Vec<PhaseView>> {
        let version = self.resolve(benchmark).await?;
        let now = crate::store::now();
        Ok(self
            .inner
            .store
            .phases(version.pk)
            .await?
            .iter()
            .map(|p| self.phase_view(&version, p, &now))
            .collect())
    }

    /// Adds a phase to a version. Windows of one version may not overlap, so that a submission
    /// belongs to one phase.
    pub async fn add_phase(&self, benchmark: &BenchmarkRef, spec: PhaseSpec) -> Result<PhaseView> {
        self.writable()?;
        let version = self.resolve(benchmark).await?;
        // A phase's name is a path segment of its routes (`…/phases/{name}/final`).
        let name_ok = (1..=64).contains(&spec.name.len())
            && spec
                .name
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'_' | b'-'))
            && spec.name != "."
            && spec.name != "..";
        if !name_ok {
            return Err(bad(
                "name",
                "must be 1 to 64 of A-Z, a-z, 0-9, `.`, `_` and `-` (it is part of URLs), not `.` or `..`",
            ));
        }
        let opens = match &spec.opens_at {
            Some(t) => parse_time("opens_at", t)?,
            None => OffsetDateTime::now_utc(),
        };
        let closes = spec
            .closes_at
            .as_deref()
            .map(|t| parse_time("closes_at", t))
            .transpose()?;
        let (opens_at, closes_at) = (
            crate::store::timestamp(opens),
            closes.map(crate::store::timestamp),
        );
        if closes_at.as_deref().is_some_and(|c| c <= opens_at.as_str()) {
            return Err(bad(
                "closes_at",
                "must be at least a second after opens_at (phase times are kept to the second)",
            ));
        }
        // A window that has closed already would take no submission, and its reveal would
        // publish its private part at once.
        if closes_at
            .as_deref()
            .is_some_and(|c| c <= crate::store::now().as_str())
        {
            return Err(bad(
                "closes_at",
                "is in the past: a phase that has closed takes no submission",
            ));
        }
        for (field, value) in [
            ("eval_per_day", spec.eval_per_day),
            ("eval_total", spec.eval_total),
        ] {
            if value == Some(0) {
                return Err(bad(
                    field,
                    "must be at least 1 (a phase that takes no submission is none)",
                ));
            }
        }
        let part = spec.part.unwrap_or(if closes.is_some() {
            Part::Public
        } else {
            Part::All
        });
        if part == Part::Public && closes.is_none() {
            return Err(bad(
                "part",
                "a phase over the public part must close: its private part is revealed then",
            ));
        }
        let private_fraction = spec.private_fraction.unwrap_or(DEFAULT_PRIVATE_FRACTION);
        if !(0.05..=0.95).contains(&private_fraction) {
            return Err(bad(
                "private_fraction",
                "must be from 0.05 to 0.95 (each part of a cell holds at least one item)",
            ));
        }
        if let Some(step) = spec.ladder_step
            && !(step.is_finite() && step > 0.0 && step <= 100.0)
        {
            return Err(bad(
                "ladder_step",
                "must be above 0 and at most 100 (points)",
            ));
        }
        let finals = spec.finals.unwrap_or(DEFAULT_FINALS);
        if finals == 0 {
            return Err(bad("finals", "must be at least 1"));
        }
        let new = NewPhase {
            version_pk: version.pk,
            name: spec.name.clone(),
            opens_at,
            closes_at,
            part,
            private_fraction,
            board_shown: spec.board_shown.unwrap_or(true),
            eval_per_day: spec.eval_per_day,
            eval_total: spec.eval_total,
            ladder_step: spec.ladder_step,
            finals,
        };
        let mut tx = self.inner.store.begin_write().await?;
        for other in tx.phases(version.pk).await? {
            let ends_after_start = other
                .closes_at
                .as_deref()
                .is_none_or(|c| c > new.opens_at.as_str());
            let starts_before_end = new
                .closes_at
                .as_deref()
                .is_none_or(|c| other.opens_at.as_str() < c);
            if ends_after_start && starts_before_end {
                return Err(Error::Conflict(format!(
                    "phase `{}` ({} to {}) overlaps phase `{}`: a version's phases follow one another",
                    new.name,
                    new.opens_at,
                    new.closes_at.as_deref().unwrap_or("never"),
                    other.name
                )));
            }
        }
        let phase = tx.add_phase(&new).await?;
        tx.commit().await?;
        tracing::info!(benchmark = %version.benchmark, version = %version.version, phase = %phase.name, "phase added");
        Ok(self.phase_view(&version, &phase, &crate::store::now()))
    }

    /// Closes an open phase now (its reveal), or removes one that holds no submission.
    pub async fn change_phase(
        &self,
        benchmark: &BenchmarkRef,
        name: &str,
        change: PhaseChange,
    ) -> Result<Option<PhaseView>> {
        self.writable()?;
        let version = self.resolve(benchmark).await?;
        let mut tx = self.inner.store.begin_write().await?;
        let phase = tx
            .phases(version.pk)
            .await?
            .into_iter()
            .find(|p| p.name == name)
            .ok_or_else(|| {
                Error::NotFound(format!(
                    "`{}` version `{}` has no phase `{name}`",
                    version.benchmark, version.version
                ))
            })?;
        let now = crate::store::now();
        let view = match change {
            PhaseChange::CloseNow => {
                if state_at(&phase, &now) == PhaseState::Closed {
                    return Err(Error::Conflict(format!(
                        "phase `{name}` closed at {}",
                        phase.closes_at.as_deref().unwrap_or_default()
                    )));
                }
                if now < phase.opens_at {
                    return Err(Error::Conflict(format!(
                        "phase `{name}` has not opened (it opens at {}): remove it instead \
                         (`chronograph phase remove`), since closing it would publish its \
                         private part",
                        phase.opens_at
                    )));
                }
                let closes = now.clone();
                tx.set_phase_closes(phase.pk, Some(&closes)).await?;
                let closed = Phase {
                    closes_at: Some(closes),
                    ..phase
                };
                Some(self.phase_view(&version, &closed, &now))
            }
            PhaseChange::Remove => {
                tx.remove_phase(phase.pk, name).await?;
                None
            }
        };
        tx.commit().await?;
        Ok(view)
    }

    /// What the eval figures of `version` are over now.
    pub(super) async fn eval_view(&self, version: &BenchmarkVersion) -> Result<EvalView> {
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
    async fn private_mask(&self, version: &BenchmarkVersion, phase: &Phase) -> Result<PrivateMask> {
        let key = (version.pk, phase.pk);
        let fraction = phase.private_fraction;
        let phase_key = format!("{}\0{}", version.version, phase.name);
        if let Some(mask) = self.inner.private_parts.lock().await.get(&key) {
            return Ok(mask.clone());
        }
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
        self.inner
            .private_parts
            .lock()
            .await
            .insert(key, mask.clone());
        Ok(mask)
    }

    /// The phase an eval submission to `version` is made in now: none on a standing benchmark
    /// (no phases); refused, naming the phases' dates, when the version has phases and none is
    /// open.
    pub(super) async fn submission_phase(
        &self,
        version: &BenchmarkVersion,
    ) -> Result<Option<Phase>> {
        let now = crate::store::now();
        // While a phase over the public part of one version runs, no other version of the
        // benchmark takes eval submissions: it would score the phase's private part exactly.
        for other in self.inner.store.versions().await? {
            if other.benchmark != version.benchmark || other.pk == version.pk {
                continue;
            }
            if let Some(p) = self
                .inner
                .store
                .phases(other.pk)
                .await?
                .into_iter()
                .find(|p| p.part == Part::Public && state_at(p, &now) == PhaseState::Open)
            {
                return Err(Error::Forbidden(format!(
                    "phase `{}` of `{}` version `{}` runs until {}: until it closes, `{}` takes \
                     eval submissions in that version only, since another version would score \
                     its private part",
                    p.name,
                    other.benchmark,
                    other.version,
                    p.closes_at.as_deref().unwrap_or("never"),
                    version.benchmark
                )));
            }
        }
        let phases = self.inner.store.phases(version.pk).await?;
        if phases.is_empty() {
            return Ok(None);
        }
        if let Some(open) = phases
            .iter()
            .find(|p| state_at(p, &now) == PhaseState::Open)
        {
            return Ok(Some(open.clone()));
        }
        let last = phases
            .iter()
            .filter(|p| state_at(p, &now) == PhaseState::Closed)
            .max_by(|a, b| a.closes_at.cmp(&b.closes_at));
        let next = phases
            .iter()
            .find(|p| state_at(p, &now) == PhaseState::Upcoming);
        let mut message = format!(
            "`{}` version `{}` takes eval submissions in its phases only, and none is open now \
             ({now})",
            version.benchmark, version.version
        );
        if let Some(last) = last {
            message.push_str(&format!(
                "; phase `{}` ran from {} and closed at {}",
                last.name,
                last.opens_at,
                last.closes_at.as_deref().unwrap_or_default()
            ));
        }
        match next {
            Some(next) => message.push_str(&format!(
                "; phase `{}` opens at {}{}",
                next.name,
                next.opens_at,
                next.closes_at
                    .as_deref()
                    .map(|c| format!(" and closes at {c}"))
                    .unwrap_or_default()
            )),
            None => message.push_str("; no phase is to come"),
        }
        message.push_str(". Nothing was scored or counted.");
        Err(Error::Forbidden(message))
    }

    /// The row of an eval submission as published now: over the public part while a phase over
    /// it runs, and through the Ladder when the phase has one; the stored row otherwise.
    pub(super) async fn published_row(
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
        let in_final = |pos: usize| match &private {
            Some(mask) => mask.get(pos).copied().unwrap_or(false),
            None => set.items.get(pos).is_some_and(|i| i.split == Split::Eval),
        };
        let in_public = |pos: usize| match &private {
            Some(mask) => !mask.get(pos).copied().unwrap_or(false),
            None => true,
        };
        let items: Vec<String> = set
            .items
            .iter()
            .enumerate()
            .filter(|(pos, i)| i.split == Split::Eval && in_final(*pos))
            .map(|(_, i)| i.id.clone())
            .collect();
        let mut by_team: HashMap<i64, Vec<(SubmissionRecord, Row, Row)>> = HashMap::new();
        for r in self.inner.store.phase_submissions(phase.pk).await? {
            if r.baseline || r.hidden {
                continue;
            }
            let scores = self.inner.store.item_scores(r.pk).await?;
            let public = row_over(&set, &scores, in_public);
            let fin = team_graph_means(row_over(&set, &scores, in_final));
            by_team.entry(r.team_pk).or_default().push((r, public, fin));
        }
        let mut rows = Vec::new();
        for (_, mut subs) in by_team {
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
                subs.into_iter().take(phase.finals as usize).collect()
            } else {
                selected
            };
            let best = finals.into_iter().max_by(|a, b| {
                let (x, y) = (a.2.overall.unwrap_or(0.0), b.2.overall.unwrap_or(0.0));
                x.total_cmp(&y).then(b.0.pk.cmp(&a.0.pk))
            });
            if let Some((r, _, fin)) = best {
                rows.push(FinalRow {
                    rank: None,
                    team: r.team,
                    submission: r.id,
                    model: r.model,
                    baseline: false,
                    selected: r.selected_final,
                    row: fin,
                });
            }
        }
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
                row: row_over(&set, &scores, in_final),
            });
        }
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
        Ok(FinalRanking {
            phase: view,
            items,
            rows,
        })
    }

    /// Selects or unselects a team's eval submission as one of its finals in its phase: only
    /// while the phase is open, and no more than the phase's `finals`.
    pub(super) async fn select_final(
        &self,
        tx: &mut crate::store::WriteTx,
        record: &SubmissionRecord,
        selected: bool,
    ) -> Result<()> {
        let refuse = |message: String| {
            Error::invalid(
                "invalid change",
                vec![crate::error::Detail {
                    record: record.id.clone(),
                    field: "final".into(),
                    message,
                }],
            )
        };
        let Some(phase_pk) = record.phase_pk else {
            return Err(refuse(
                "only an eval submission made in a challenge phase can be a final one".into(),
            ));
        };
        let phase = tx
            .phases(record.version_pk)
            .await?
            .into_iter()
            .find(|p| p.pk == phase_pk)
            .ok_or_else(|| Error::internal("a submission's phase is not stored"))?;
        let now = crate::store::now();
        if state_at(&phase, &now) != PhaseState::Open {
            return Err(Error::Forbidden(format!(
                "phase `{}` closed at {}: final submissions are chosen before the deadline",
                phase.name,
                phase.closes_at.as_deref().unwrap_or_default()
            )));
        }
        if selected && !record.selected_final {
            let n = tx.finals_selected(record.team_pk, phase_pk).await?;
            if n >= u64::from(phase.finals) {
                return Err(refuse(format!(
                    "your team has selected {n} final submissions of phase `{}`, all it may \
                     (unselect one first)",
                    phase.name
                )));
            }
        }
        tx.set_final(record.pk, selected).await
    }

    /// The quota of a team in a phase: what it used today and in all, and what is left.
    pub(super) async fn phase_quota(
        &self,
        team: &crate::store::Team,
        phase: &Phase,
    ) -> Result<super::SplitQuota> {
        let now = OffsetDateTime::now_utc();
        let day_start = now.replace_time(time::Time::MIDNIGHT);
        let (used_today, used_total) = self
            .inner
            .store
            .eval_counts(team.pk, &crate::store::timestamp(day_start), Some(phase.pk))
            .await?;
        let quotas = &self.inner.config.quotas;
        let (per_day, total) = (
            phase.eval_per_day.unwrap_or(quotas.eval_per_day),
            phase.eval_total.unwrap_or(quotas.eval_total),
        );
        let left_total = u64::from(total).saturating_sub(used_total);
        Ok(super::SplitQuota {
            split: Split::Eval,
            used_today,
            used_total,
            per_day: Some(per_day),
            total: Some(total),
            left_today: Some(
                u64::from(per_day)
                    .saturating_sub(used_today)
                    .min(left_total),
            ),
            left_total: Some(left_total),
            resets_at: crate::store::timestamp(day_start + time::Duration::DAY),
        })
    }

    /// The phases of every benchmark's current version that are open or to come, with the
    /// team's quota and finals in each (`teams/me`).
    pub(super) async fn team_phases(&self, team: &crate::store::Team) -> Result<Vec<TeamPhase>> {
        let now = crate::store::now();
        let mut out = Vec::new();
        for version in self.inner.store.versions().await? {
            if !version.current {
                continue;
            }
            for p in self.inner.store.phases(version.pk).await? {
                let view = self.phase_view(&version, &p, &now);
                if view.state == PhaseState::Closed {
                    continue;
                }
                let quota = self.phase_quota(team, &p).await?;
                let finals_selected = self
                    .inner
                    .store
                    .phase_submissions(p.pk)
                    .await?
                    .iter()
                    .filter(|r| r.team_pk == team.pk && r.selected_final)
                    .count() as u64;
                out.push(TeamPhase {
                    phase: view,
                    quota,
                    finals_selected,
                });
            }
        }
        Ok(out)
    }
}

/// A phase of `teams/me`: the phase, the team's quota in it and how many finals it selected.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct TeamPhase {
    pub phase: PhaseView,
    pub quota: super::SplitQuota,
    pub finals_selected: u64,
}

/// A change to a phase by an operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PhaseChange {
    /// Closes it now: its reveal.
    CloseNow,
    /// Removes it (only while it holds no submission).
    Remove,
}
