//! The eval split's quotas and the rule on changed answers: the limits in force (a phase's or
//! the configured ones), the refusals they give, and the check of a new submission's answers
//! against the team's earlier ones.

use super::super::digests::changed_answers;
use crate::error::{Error, Result};
use crate::service::Service;
use crate::store::{BenchmarkVersion, Team};

/// Refuses an eval submission (its answer `digests`) that changes fewer than `min` answers of
/// the team's earlier submission `id` (its digests `earlier`).
pub(super) fn changed_enough(digests: &[u8], id: &str, earlier: &[u8], min: usize) -> Result<()> {
    let changed = changed_answers(digests, earlier);
    if changed < min {
        return Err(Error::invalid(
            format!(
                "this evaluation submission changes {changed} answers of your submission \
                 `{id}`; one must change at least {min} (quotas.eval_min_changed), so that \
                 two submissions cannot single out items. Nothing was scored or counted."
            ),
            Vec::new(),
        ));
    }
    Ok(())
}

/// The eval quotas a submission is counted against: a phase's, or the configured ones.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(in crate::service) struct EvalLimits {
    pub per_day: u32,
    pub total: u32,
    /// The phase's name, for the refusal.
    pub phase: Option<String>,
}

impl Service {
    /// Refuses an eval submission that changes fewer than `quotas.eval_min_changed` answers of
    /// one of the team's earlier eval submissions to any version of the benchmark (compared on
    /// the items they share): before scoring, at no quota.
    pub(in crate::service) async fn check_changed(
        &self,
        team: &Team,
        version: &BenchmarkVersion,
        digests: &[u8],
    ) -> Result<()> {
        let min = self.inner.config.quotas.eval_min_changed as usize;
        if min == 0 {
            return Ok(());
        }
        for (id, earlier) in self
            .inner
            .store
            .eval_answer_digests(team.pk, version.pk)
            .await?
        {
            changed_enough(digests, &id, &earlier, min)?;
        }
        Ok(())
    }

    /// The eval quotas in force: a phase's own, or the configured ones.
    pub(in crate::service) fn eval_limits(
        &self,
        phase: Option<&crate::store::Phase>,
    ) -> EvalLimits {
        let quotas = &self.inner.config.quotas;
        EvalLimits {
            per_day: phase
                .and_then(|p| p.eval_per_day)
                .unwrap_or(quotas.eval_per_day),
            total: phase
                .and_then(|p| p.eval_total)
                .unwrap_or(quotas.eval_total),
            phase: phase.map(|p| p.name.clone()),
        }
    }

    /// The refusal of a team's eval submission when it has made `today` of them today (UTC)
    /// and `total` in all (in the phase, when there is one).
    pub(in crate::service) fn quota_error(
        &self,
        team: &Team,
        today: u64,
        total: u64,
        limits: &EvalLimits,
    ) -> Result<()> {
        let now = time::OffsetDateTime::now_utc();
        let day_start = now.replace_time(time::Time::MIDNIGHT);
        let within = limits
            .phase
            .as_ref()
            .map(|p| format!(" in phase `{p}`"))
            .unwrap_or_default();
        if total >= u64::from(limits.total) {
            return Err(Error::QuotaExceeded {
                message: format!(
                    "team `{}` has made all {} evaluation submissions it may make{within}",
                    team.name, limits.total
                ),
                retry_after: None,
            });
        }
        if today >= u64::from(limits.per_day) {
            let next_day = day_start + time::Duration::DAY;
            let wait = (next_day - now).whole_seconds().max(1) as u64;
            return Err(Error::QuotaExceeded {
                message: format!(
                    "team `{}` has made its {} evaluation submissions of today (UTC){within}; the next one is allowed at {}",
                    team.name,
                    limits.per_day,
                    crate::store::timestamp(next_day)
                ),
                retry_after: Some(wait),
            });
        }
        Ok(())
    }
}
