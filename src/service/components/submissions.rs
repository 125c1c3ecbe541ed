//! Submissions: the quotas a team's submissions are held to (`[quotas]`). Submissions keep no
//! cache: every check reads the store, so that a quota is exact across processes.

use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct QuotaConfig {
    pub eval_per_day: u32,
    pub eval_total: u32,
    /// The fewest answers an eval submission must change from each of the team's earlier ones
    /// (0: no check). Fewer is a 422 before scoring, at no quota: a pair of submissions that
    /// differ in one answer is the cheapest way to read one item's score (docs/security.md).
    pub eval_min_changed: u32,
    /// On the eval split, the fewest items a breakdown figure is shown over (baselines alone
    /// have eval breakdowns): a predictable baseline's figure over a few items tells their
    /// answers (docs/security.md).
    pub eval_min_breakdown_items: u64,
}

impl Default for QuotaConfig {
    fn default() -> Self {
        QuotaConfig {
            eval_per_day: 5,
            eval_total: 100,
            eval_min_changed: 20,
            eval_min_breakdown_items: 20,
        }
    }
}

pub(in crate::service) struct Submissions {
    pub(in crate::service) quotas: QuotaConfig,
}

impl Submissions {
    pub(in crate::service) fn new(quotas: QuotaConfig) -> Submissions {
        Submissions { quotas }
    }
}
