//! OpenRLHF's remote reward model protocol (`--reward.remote_url` in OpenRLHF 0.11,
//! `--remote_rm_url` before): `POST /get_reward` with the decoded queries, their prompts and a
//! label per query. This module owns that protocol: where the completion is in a query
//! (`protocol::query`), what a label names, and the reply OpenRLHF parses (`rewards`, `scores`,
//! `extra_logs` lists of numbers) plus the `versions` that scored it.

use super::error::ApiResult;
use super::extract::{Bearer, Params};
use crate::error::{Detail, Error};
use crate::protocol::query::{locate_completion, strip_end_of_turn};
use crate::service::Service;
use axum::Json;
use axum::body::Body;
use axum::extract::State;
use axum::http::HeaderMap;
use serde::Deserialize;
use serde_json::{Value, json};
use std::collections::BTreeMap;

/// OpenRLHF's remote reward model request.
#[derive(Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RewardModelRequest {
    /// The full texts decoded from the token ids: prompt (image placeholders expanded, maybe
    /// cut from the left) followed by the completion and its end-of-turn token.
    query: Vec<String>,
    /// The prompts as the dataset has them: the server finds the completion after each.
    /// Without them, each query is taken as the completion.
    #[serde(default)]
    prompts: Vec<String>,
    /// One per query: an item id, `benchmark/item` or `benchmark@version/item`.
    labels: Vec<String>,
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
fn check_sizes(texts: &[String], field: &str, max_kb: usize) -> Result<(), Error> {
    match texts
        .iter()
        .position(|t| t.len() > max_kb.saturating_mul(1024))
    {
        None => Ok(()),
        Some(i) => Err(Error::TooLarge(format!(
            "`{field}[{i}]` is {} KiB; each query and prompt may be at most {max_kb} KiB \
             (rewards.max_text_kb)",
            texts[i].len() / 1024
        ))),
    }
}

#[utoipa::path(post, path = "/get_reward", tag = "rewards",
    params(("token" = Option<String>, Query, description = "A token, for clients that send no headers: use a reward-scoped one (`token create TEAM --scope reward`); query strings are never logged")),
    request_body = RewardModelRequest,
    responses((status = 200, description = "`rewards` and `scores` per query, `extra_logs` per component (and `unlocated`), `versions` by benchmark", body = Object),
        (status = 400, description = "The body is not JSON", body = super::openapi::ErrorBody),
        (status = 400, description = "A bad label or parameter", body = super::openapi::ErrorBody),
        (status = 401, body = super::openapi::ErrorBody), (status = 403, description = "an eval item", body = super::openapi::ErrorBody),
        (status = 404, description = "an unknown item", body = super::openapi::ErrorBody),
        (status = 413, description = "The body, or a query or prompt (rewards.max_text_kb), is too large", body = super::openapi::ErrorBody),
        (status = 422, description = "Lists of unequal length, an item two benchmarks hold, or two versions of one benchmark", body = super::openapi::ErrorBody)),
    security((), ("bearer" = [])))]
/// OpenRLHF's remote reward model: each completion is found in its query after its prompt;
/// each label names the item. The token may come as a bearer header or as `?token=`
/// (OpenRLHF sends no headers); a reward-scoped token is enough.
pub async fn get_reward(
    State(s): State<Service>,
    Bearer(header_token): Bearer,
    params: Params,
    headers: HeaderMap,
    body: Body,
) -> ApiResult<Json<Value>> {
    params.only(&["token"])?;
    let token = header_token.or_else(|| params.get("token").map(str::to_string));
    let team = s.authenticate_reward(token.as_deref()).await?;
    let request: RewardModelRequest =
        super::extract::typed_body(&s, &headers, body, "reward request").await?;
    let RewardModelRequest {
        query,
        prompts,
        labels,
    } = request;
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
        )
        .into());
    }
    let max_rollouts = s.config().rewards.max_rollouts;
    if query.len() > max_rollouts {
        return Err(Error::TooLarge(format!(
            "{} queries in one request; at most {max_rollouts} (rewards.max_rollouts)",
            query.len()
        ))
        .into());
    }
    let max_kb = s.config().rewards.max_text_kb;
    check_sizes(&query, "query", max_kb)?;
    check_sizes(&prompts, "prompts", max_kb)?;
    let n = query.len();
    // Locating is CPU work: on the blocking pool, never on the async workers.
    let (labelled, unlocated) = tokio::task::spawn_blocking(move || {
        let mut unlocated = Vec::with_capacity(query.len());
        let labelled: Vec<(String, String)> = query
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
    })
    .await
    .map_err(Error::internal)?;
    let missed = unlocated.iter().filter(|&&u| u > 0.0).count();
    if missed > 0 {
        tracing::warn!(
            unlocated = missed,
            queries = n,
            "get_reward: no rule found the completion in some queries (they score 0); do the \
             prompts match the queries' text?"
        );
    }
    let reply = s.labelled_rewards(&team, labelled).await?;
    let rewards: Vec<f64> = reply.scores.iter().map(|x| x.reward).collect();
    let mut logs: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
    for x in &reply.scores {
        logs.entry("answer").or_default().push(x.answer);
        logs.entry("parsed")
            .or_default()
            .push(if x.parsed { 1.0 } else { 0.0 });
        logs.entry("format")
            .or_default()
            .push(x.format.unwrap_or(0.0));
        logs.entry("graph")
            .or_default()
            .push(x.graph.unwrap_or(0.0));
        // Lists must stay numeric for the trainer: a component that does not apply logs 0.
        let values = x.components.map(|c| c.values()).unwrap_or_default();
        for (name, v) in crate::domain::COMPONENT_NAMES.iter().zip(values) {
            logs.entry(name).or_default().push(v.unwrap_or(0.0));
        }
    }
    logs.insert("unlocated", unlocated);
    let versions: BTreeMap<&str, Value> = reply
        .versions
        .iter()
        .map(|(id, v)| {
            (
                id.as_str(),
                json!({"version": v.version, "fingerprint": v.fingerprint}),
            )
        })
        .collect();
    Ok(Json(json!({
        "rewards": rewards,
        "scores": rewards,
        "extra_logs": logs,
        "versions": versions,
    })))
}
