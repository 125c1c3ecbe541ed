//! A team's own view: the quota it has used and has left on each split, with the next reset,
//! and its submissions page by page, newest first (`GET /teams/me`, `GET /submissions?team=me`,
//! `SubmissionService.GetTeam` and `ListSubmissions`).

use super::Service;
use super::submissions::SubmissionView;
use crate::domain::Split;
use crate::error::{Error, Result};
use crate::store::Team;
use serde::{Deserialize, Serialize};

/// One split's submissions by a team, and what its quota leaves (docs/server.md § Quotas).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct SplitQuota {
    pub split: Split,
    /// Submissions made since the start of the UTC day.
    pub used_today: u64,
    /// Submissions made in all, on every version.
    pub used_total: u64,
    /// The split's limit per UTC day (`quotas.eval_per_day`); none: no limit.
    pub per_day: Option<u32>,
    /// The split's limit in all (`quotas.eval_total`); none: no limit.
    pub total: Option<u32>,
    /// Submissions still allowed today: the lesser of what the day's and the total limit
    /// leave. None: no limit.
    pub left_today: Option<u64>,
    /// Submissions still allowed in all. None: no limit.
    pub left_total: Option<u64>,
    /// When `used_today` counts from zero again: the next UTC midnight.
    pub resets_at: String,
}

/// `GET /teams/me`: the calling team and its quotas.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct TeamView {
    pub team: String,
    pub created_at: String,
    /// One entry per split, in the order sft, rl, eval (eval: on a standing benchmark).
    pub quotas: Vec<SplitQuota>,
    /// The challenge phases open or to come of every benchmark's current version, each with
    /// the team's own eval quota in it and the final submissions it selected; absent when none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub phases: Vec<super::TeamPhase>,
}

/// `GET /submissions?team=me`: a page of the team's submissions, newest first, without
/// per-item scores (`GET /submissions/{id}` has them).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct SubmissionsPage {
    pub submissions: Vec<SubmissionView>,
    /// Pass as `cursor` for the next page; absent on the last page.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub next_cursor: Option<String>,
}

/// The most submissions one page lists, and the default.
pub const MAX_SUBMISSIONS_PAGE: u32 = 200;
pub const DEFAULT_SUBMISSIONS_PAGE: u32 = 20;

impl Service {
    /// The calling team and its quotas on every split.
    pub async fn team_view(&self, team: &Team) -> Result<TeamView> {
        let quotas = self.quotas(team).await?;
        let phases = self.team_phases(team).await?;
        Ok(TeamView {
            team: team.name.clone(),
            created_at: team.created_at.clone(),
            quotas,
            phases,
        })
    }

    /// What the team has used and has left on each split, as the quota rule counts.
    pub async fn quotas(&self, team: &Team) -> Result<Vec<SplitQuota>> {
        let now = time::OffsetDateTime::now_utc();
        let day_start = now.replace_time(time::Time::MIDNIGHT);
        let counts = self
            .inner
            .store
            .team_split_counts(team.pk, &crate::store::timestamp(day_start))
            .await?;
        let resets_at = crate::store::timestamp(day_start + time::Duration::DAY);
        let quotas = &self.inner.submissions.quotas;
        Ok(Split::ALL
            .iter()
            .map(|&split| {
                let (used_today, used_total) = counts
                    .iter()
                    .find(|(s, _, _)| *s == split)
                    .map_or((0, 0), |&(_, today, total)| (today, total));
                let limited = split == Split::Eval;
                let left_total =
                    limited.then(|| u64::from(quotas.eval_total).saturating_sub(used_total));
                let left_today = limited.then(|| {
                    u64::from(quotas.eval_per_day)
                        .saturating_sub(used_today)
                        .min(left_total.unwrap_or(u64::MAX))
                });
                SplitQuota {
                    split,
                    used_today,
                    used_total,
                    per_day: limited.then_some(quotas.eval_per_day),
                    total: limited.then_some(quotas.eval_total),
                    left_today,
                    left_total,
                    resets_at: resets_at.clone(),
                }
            })
            .collect())
    }

    /// A page of the team's submissions, newest first.
    pub async fn team_submissions(
        &self,
        team: &Team,
        cursor: Option<&str>,
        limit: Option<u32>,
    ) -> Result<SubmissionsPage> {
        let limit = limit.unwrap_or(DEFAULT_SUBMISSIONS_PAGE);
        if limit == 0 || limit > MAX_SUBMISSIONS_PAGE {
            return Err(Error::BadRequest(format!(
                "query parameter `limit`: must be 1 to {MAX_SUBMISSIONS_PAGE}, not {limit}"
            )));
        }
        let mut records = self
            .inner
            .store
            .team_submissions(team.pk, cursor, limit + 1)
            .await?
            .ok_or_else(|| {
                Error::BadRequest(format!(
                    "query parameter `cursor`: `{}` is not a cursor this listing gave",
                    cursor.unwrap_or_default()
                ))
            })?;
        let more = records.len() > limit as usize;
        records.truncate(limit as usize);
        let next_cursor = more.then(|| records.last().map(|r| r.id.clone())).flatten();
        let mut submissions = Vec::with_capacity(records.len());
        for record in records {
            submissions.push(self.view(record, None).await?);
        }
        Ok(SubmissionsPage {
            submissions,
            next_cursor,
        })
    }
}
