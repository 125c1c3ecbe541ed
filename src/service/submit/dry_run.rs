//! A dry run (`?dry_run=true`, `chronograph submit --dry-run`): a submission read and checked
//! as `submit` would (model, records, quota, the eval rule on changed answers), without
//! scoring or storing it, at no quota.

use super::{DryRunReply, SubmitRequest, check_not_empty};
use crate::domain::Split;
use crate::error::{Error, Result};
use crate::service::{BenchmarkRef, Service};
use crate::store::Team;
use crate::submission::answer_digests;

impl Service {
    /// Reads and checks a submission as `submit` would (model, records, quota, the eval rule
    /// on changed answers), without scoring or storing it: no quota is spent.
    pub async fn dry_run(
        &self,
        team: &Team,
        benchmark: &BenchmarkRef,
        request: SubmitRequest,
    ) -> Result<DryRunReply> {
        crate::service::model::check_model(&request.model, "model")?;
        let version = self.resolve(benchmark).await?;
        check_not_empty(&request)?;
        let set = self.scoring_set(&version).await?;
        let quota = self
            .quotas(team)
            .await?
            .into_iter()
            .find(|q| q.split == request.split)
            .ok_or_else(|| Error::internal("no quota entry for the split"))?;
        let quota = if request.split == Split::Eval {
            let phase = self.submission_phase(&version).await?;
            let day_start = time::OffsetDateTime::now_utc().replace_time(time::Time::MIDNIGHT);
            let limits = self.eval_limits(phase.as_ref());
            if let Some(refused) = self
                .quota_refusal(team, day_start, phase.as_ref(), &limits)
                .await?
            {
                return Err(refused);
            }
            match &phase {
                Some(p) => self.phase_quota(team, p).await?,
                None => quota,
            }
        } else {
            quota
        };
        let items = set
            .items
            .iter()
            .filter(|i| i.split == request.split)
            .count() as u64;
        let (_, read) = request.predictions.into_parts();
        let bodies = Self::read_records(&set, request.split, read)?;
        if request.split == Split::Eval {
            let digests = answer_digests(&set, &bodies, request.coord_mode);
            self.check_changed(team, &version, &digests).await?;
        }
        let predictions = bodies.len() as u64;
        Ok(DryRunReply {
            predictions,
            items,
            missing: items.saturating_sub(predictions),
            quota,
        })
    }
}
