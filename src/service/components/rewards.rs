//! Rewards: how `/get_reward` and the gRPC reward calls read labels and queries
//! (`[rewards]`). Rewards keep no cache of their own: they score against the catalog's sets.

use serde::{Deserialize, Serialize};

/// How `/get_reward` reads labels and queries.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardsConfig {
    /// The benchmark (an id, or `id@version` to pin it) that a bare item id on `/get_reward`
    /// belongs to. Empty: the one benchmark whose current version holds an item of that id.
    pub default_benchmark: String,
    /// The largest query or prompt on `/get_reward`, and the largest completion of a gRPC
    /// `Score` rollout, in KiB.
    pub max_text_kb: usize,
    /// The most rollouts one reward request (a `/get_reward`, a `Score` call, one message of a
    /// `ScoreStream`) may hold.
    pub max_rollouts: usize,
}

impl Default for RewardsConfig {
    fn default() -> Self {
        RewardsConfig {
            default_benchmark: String::new(),
            max_text_kb: 1024,
            max_rollouts: 4096,
        }
    }
}

pub(in crate::service) struct Rewards {
    pub(in crate::service) config: RewardsConfig,
}

impl Rewards {
    pub(in crate::service) fn new(config: RewardsConfig) -> Rewards {
        Rewards { config }
    }
}
