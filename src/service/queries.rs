//! Rewards of decoded queries (OpenRLHF's remote reward model, `POST /get_reward`): the rules
//! of that use case, whichever transport carries it. Each completion is found in its query
//! after its prompt (`protocol::query`), each label names its item, and the sizes are bounded
//! (`rewards.max_rollouts`, `rewards.max_text_kb`) before any work. The HTTP module writes
//! the reply in the shape OpenRLHF parses.

use super::{LabelledReply, Service};
use crate::error::{Detail, Error, Result};
use crate::protocol::query::{locate_completion, strip_end_of_turn};
use crate::store::Team;

/// Decoded queries, their prompts (optional) and a label per query.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct QueryBatch {
    /// The full texts decoded from the token ids: prompt, completion, end-of-turn token.
    pub query: Vec<String>,
    /// The prompts as the dataset has them; empty: each query is the completion.
    pub prompts: Vec<String>,
    /// One per query: an item id, `benchmark/item` or `benchmark@version/item`.
    pub labels: Vec<String>,
}

/// The rewards of a query batch, and which queries had no completion found in them.
#[derive(Clone, Debug, PartialEq)]
pub struct QueryRewards {
    pub reply: LabelledReply,
    /// 1 for each query in which no rule found the completion (it scored 0), else 0.
    pub unlocated: Vec<f64>,
}

/// The completion of one query, or `None` when no rule finds it in the query: it then scores
/// 0, never the query (whose prompt holds the reply skeleton). A request without prompts sends
/// completions as its queries; a prompt that is there but empty gives the whole query, as
/// OpenRLHF's own `query[len(prompt):]` does.
fn completion(prompt: Option<&str>, query: &str) -> Option<String> {
    match prompt {
        Some(p) => locate_completion(p, query).map(|(c, _rule)| c.to_string()),
        None => Some(strip_end_of_turn(query).to_string()),
    }
}

/// Refuses a query or prompt over `rewards.max_text_kb`: locating is linear, but a few huge
/// texts would still hold a core and memory for seconds.
fn check_sizes(texts: &[String], field: &str, max_kb: usize) -> Result<()> {
    match texts
        .iter()
        .position(|t| t.len() > max_kb.saturating_mul(1024))
    {
        None => Ok(()),
        Some(i) => Err(Error::LimitExceeded(format!(
            "`{field}[{i}]` is {} KiB; each query and prompt may be at most {max_kb} KiB \
             (rewards.max_text_kb)",
            texts[i].len() / 1024
        ))),
    }
}

impl QueryBatch {
    /// Refuses lists of unequal length and a batch over the configured bounds.
    fn check(&self, max_rollouts: usize, max_kb: usize) -> Result<()> {
        let (query, prompts, labels) = (&self.query, &self.prompts, &self.labels);
        if labels.len() != query.len() || (!prompts.is_empty() && prompts.len() != query.len()) {
            return Err(Error::invalid(
                "`query`, `prompts` and `labels` must be as long as each other",
                vec![Detail {
                    record: "request".into(),
                    field: "labels".into(),
                    message: format!(
                        "{} queries, {} prompts, {} labels",
                        query.len(),
                        prompts.len(),
                        labels.len()
                    ),
                }],
            ));
        }
        if query.len() > max_rollouts {
            return Err(Error::LimitExceeded(format!(
                "{} queries in one request; at most {max_rollouts} (rewards.max_rollouts)",
                query.len()
            )));
        }
        check_sizes(query, "query", max_kb)?;
        check_sizes(prompts, "prompts", max_kb)
    }

    /// Each label with its completion, and which queries had none found.
    fn locate(self) -> (Vec<(String, String)>, Vec<f64>) {
        let QueryBatch {
            query,
            prompts,
            labels,
        } = self;
        let mut unlocated = Vec::with_capacity(query.len());
        let labelled = query
            .iter()
            .zip(labels)
            .enumerate()
            .map(|(i, (q, label))| {
                let found = completion(prompts.get(i).map(String::as_str), q);
                unlocated.push(if found.is_some() { 0.0 } else { 1.0 });
                // An empty completion scores 0 on every term and is not parsed.
                (label, found.unwrap_or_default())
            })
            .collect();
        (labelled, unlocated)
    }
}

impl Service {
    /// Rewards of decoded queries: checked, their completions located (CPU work, on the
    /// blocking pool), then scored as labelled rollouts.
    pub async fn query_rewards(&self, team: &Team, batch: QueryBatch) -> Result<QueryRewards> {
        let rewards = &self.inner.rewards.config;
        batch.check(rewards.max_rollouts, rewards.max_text_kb)?;
        let n = batch.query.len();
        let (labelled, unlocated) = tokio::task::spawn_blocking(move || batch.locate())
            .await
            .map_err(Error::internal)?;
        let missed = unlocated.iter().filter(|&&u| u > 0.0).count();
        if missed > 0 {
            tracing::warn!(
                unlocated = missed,
                queries = n,
                "get_reward: no rule found the completion in some queries (they score 0); do \
                 the prompts match the queries' text?"
            );
        }
        let reply = self.labelled_rewards(team, labelled).await?;
        Ok(QueryRewards { reply, unlocated })
    }
}
