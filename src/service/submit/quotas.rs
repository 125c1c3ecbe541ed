//! The eval split's quotas and the rule on changed answers: the limits in force (a phase's or
//! the configured ones), the refusals they give, and the check of a new submission's answers
//! against the team's earlier ones.

use crate::error::{Error, Result};
use crate::service::Service;
use crate::store::{BenchmarkVersion, ChangedRule, QuotaRule, Refusal, Team};

/// The refusal of an eval submission that changes only `changed` answers of the team's
/// earlier submission `id`, where it must change `min`.
pub(super) fn unchanged(id: &str, changed: usize, min: usize) -> Error {
    Error::invalid(
        format!(
            "this evaluation submission changes {changed} answers of your submission \
             `{id}`; one must change at least {min} (quotas.eval_min_changed), so that \
             two submissions cannot single out items. Nothing was scored or counted."
        ),
        Vec::new(),
    )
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
        let Some(rule) = self.changed_rule(digests) else {
            return Ok(());
        };
        for (id, earlier) in self
            .inner
            .store
            .eval_answer_digests(team.pk, version.pk)
            .await?
        {
            if let Some(Refusal::Unchanged {
                submission,
                changed,
            }) = rule.check(&id, &earlier)
            {
                return Err(unchanged(&submission, changed, rule.min));
            }
        }
        Ok(())
    }

    /// The rule on changed answers for a new submission's answer `digests`; none when
    /// `quotas.eval_min_changed` is 0.
    pub(super) fn changed_rule(&self, digests: &[u8]) -> Option<ChangedRule> {
        let min = self.inner.submissions.quotas.eval_min_changed as usize;
        (min > 0).then(|| ChangedRule {
            digests: digests.to_vec(),
            min,
        })
    }

    /// The quota rule the writer checks for a counted submission made on `day_start`'s day.
    pub(super) fn quota_rule(day_start: time::OffsetDateTime, limits: &EvalLimits) -> QuotaRule {
        QuotaRule {
            day_start: crate::store::timestamp(day_start),
            per_day: u64::from(limits.per_day),
            total: u64::from(limits.total),
        }
    }

    /// A rule's refusal in words, for `team` under `limits`, of a request sent with the
    /// Idempotency-Key `key`.
    pub(super) fn refusal(
        &self,
        team: &Team,
        limits: &EvalLimits,
        key: Option<&str>,
        refused: Refusal,
    ) -> Error {
        match refused {
            Refusal::KeyReused { first } => key_reused(key.unwrap_or_default(), &first),
            Refusal::Quota { today, total } => self
                .quota_error(team, today, total, limits)
                .err()
                .unwrap_or_else(|| Error::internal("a quota refusal within the quota")),
            Refusal::Unchanged {
                submission,
                changed,
            } => unchanged(
                &submission,
                changed,
                self.inner.submissions.quotas.eval_min_changed as usize,
            ),
        }
    }

    /// The eval quotas in force: a phase's own, or the configured ones.
    pub(in crate::service) fn eval_limits(
        &self,
        phase: Option<&crate::store::Phase>,
    ) -> EvalLimits {
        let quotas = &self.inner.submissions.quotas;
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

/// The refusal of a request that reuses the Idempotency-Key `sent` (as the client sent it) of
/// the stored submission `first`.
pub(super) fn key_reused(sent: &str, first: &str) -> Error {
    Error::Conflict(format!(
        "Idempotency-Key `{sent}` was used for another request ({first})"
    ))
}
