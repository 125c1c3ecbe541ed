//! OpenRLHF's remote reward model protocol (`--reward.remote_url` in OpenRLHF 0.11,
//! `--remote_rm_url` before) over HTTP: `POST /get_reward` with the decoded queries, their
//! prompts and a label per query, and the reply OpenRLHF parses (`rewards`, `scores`,
//! `extra_logs` lists of numbers) plus the `versions` that scored it. The rules (bounds, where
//! the completion is in a query, what a label names) are the service's (`service::queries`).

use super::error::ApiResult;
use super::extract::{Bearer, Params};
use crate::service::{QueryBatch, QueryRewards, Service};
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
    let QueryRewards { reply, unlocated } = s
        .query_rewards(
            &team,
            QueryBatch {
                query,
                prompts,
                labels,
            },
        )
        .await?;
    Ok(Json(reply_json(reply, unlocated)))
}

/// The reply OpenRLHF parses: `rewards` and `scores` per query, `extra_logs` per component
/// (numeric lists: a component that does not apply logs 0), and the `versions` that scored it.
fn reply_json(reply: crate::service::LabelledReply, unlocated: Vec<f64>) -> Value {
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
    json!({
        "rewards": rewards,
        "scores": rewards,
        "extra_logs": logs,
        "versions": versions,
    })
}
