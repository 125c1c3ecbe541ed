//! A phase's life: where it is at a moment (upcoming, open, closed), the phases a version
//! lists, an operator closing or removing one, the phase an eval submission is made in (or
//! why none takes it now), and what a team holds in an open phase: its quota and its selected
//! final submissions.

use super::{PhaseChange, PhaseState, PhaseView, TeamPhase};
use crate::domain::Split;
use crate::error::{Error, Result};
use crate::service::{BenchmarkRef, Service, SplitQuota};
use crate::store::{BenchmarkVersion, Part, Phase, SubmissionRecord};
use time::OffsetDateTime;

/// Where a phase is at `now` (a stored timestamp: they sort as text).
pub(super) fn state_at(p: &Phase, now: &str) -> PhaseState {
    if now < p.opens_at.as_str() {
        PhaseState::Upcoming
    } else if p.closes_at.as_deref().is_some_and(|c| now >= c) {
        PhaseState::Closed
    } else {
        PhaseState::Open
    }
}

impl Service {
    /// A stored phase as anyone may see it at `now`, with the quotas it falls back to.
    pub(super) fn phase_view(&self, version: &BenchmarkVersion, p: &Phase, now: &str) -> PhaseView {
        let quotas = &self.inner.submissions.quotas;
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

    /// The phase an eval submission to `version` is made in now: none on a standing benchmark
    /// (no phases); refused, naming the phases' dates, when the version has phases and none is
    /// open.
    pub(in crate::service) async fn submission_phase(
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

    /// Selects or unselects a team's eval submission as one of its finals in its phase: only
    /// while the phase is open, and no more than the phase's `finals`.
    pub(in crate::service) async fn select_final(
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
        Ok(tx.set_final(record.pk, selected).await?)
    }

    /// The quota of a team in a phase: what it used today and in all, and what is left.
    pub(in crate::service) async fn phase_quota(
        &self,
        team: &crate::store::Team,
        phase: &Phase,
    ) -> Result<SplitQuota> {
        let now = OffsetDateTime::now_utc();
        let day_start = now.replace_time(time::Time::MIDNIGHT);
        let (used_today, used_total) = self
            .inner
            .store
            .eval_counts(team.pk, &crate::store::timestamp(day_start), Some(phase.pk))
            .await?;
        let quotas = &self.inner.submissions.quotas;
        let (per_day, total) = (
            phase.eval_per_day.unwrap_or(quotas.eval_per_day),
            phase.eval_total.unwrap_or(quotas.eval_total),
        );
        let left_total = u64::from(total).saturating_sub(used_total);
        Ok(SplitQuota {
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
    pub(in crate::service) async fn team_phases(
        &self,
        team: &crate::store::Team,
    ) -> Result<Vec<TeamPhase>> {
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
