//! Submissions over HTTP: the body (JSON or NDJSON, gzip), submitting with an Idempotency-Key,
//! reading and changing one, and scoring without storing.

use super::error::ApiResult;
use super::extract::{self, Bearer, Params, Path, body_limit, typed_body};
use super::{benchmark, openapi};
use crate::domain::{CoordMode, Split};
use crate::error::Error;
use crate::service::{ModelInfo, Service, SubmissionPatch, SubmitRequest, Submitted};
use crate::submission::Records;
use axum::Json;
use axum::body::Body;
use axum::extract::State;
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Deserialize;
use serde_json::Value;

/// The metadata of a submission (all but its predictions).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SubmissionMeta {
    split: Split,
    /// Required for submissions (the service refuses an empty name); `score` needs none.
    #[serde(default)]
    model: ModelInfo,
    #[serde(default = "norm01")]
    coord_mode: CoordMode,
    #[serde(default)]
    public: bool,
}

/// A submission's convention when it names none: the service's default.
pub(super) fn norm01() -> CoordMode {
    crate::service::DEFAULT_COORD_MODE
}

pub(super) fn is_ndjson(headers: &HeaderMap) -> bool {
    headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| {
            v.starts_with("application/x-ndjson") || v.starts_with("application/jsonl")
        })
}

/// The metadata and records of a submission body: JSON `{..., "predictions": [...]}`, or NDJSON
/// whose first line is the metadata and every other line a record.
pub(super) async fn submission_body(
    headers: &HeaderMap,
    bytes: Vec<u8>,
) -> Result<(SubmissionMeta, Records), Error> {
    let ndjson = is_ndjson(headers);
    extract::parse_off_worker(bytes.len(), move || parse_submission(ndjson, &bytes)).await
}

/// Reads the body and its records where they arrive, on the worker that parsed them.
fn parse_submission(ndjson: bool, bytes: &[u8]) -> Result<(SubmissionMeta, Records), Error> {
    let (meta, values) = submission_values(ndjson, bytes)?;
    Ok((meta, Records::from_values(values, "predictions")))
}

fn submission_values(ndjson: bool, bytes: &[u8]) -> Result<(SubmissionMeta, Vec<Value>), Error> {
    if ndjson {
        let mut lines = extract::ndjson_body(bytes)?.into_iter();
        let meta = lines.next().ok_or_else(|| {
            Error::BadRequest(
                "the NDJSON body is empty: its first line is the submission's metadata".into(),
            )
        })?;
        Ok((extract::typed(meta, "metadata line")?, lines.collect()))
    } else {
        let mut body = extract::json_body(bytes)?;
        let predictions = match body.as_object_mut().map(|o| o.remove("predictions")) {
            Some(Some(Value::Array(p))) => p,
            Some(Some(_)) => return Err(Error::invalid("`predictions` must be an array", vec![])),
            Some(None) => {
                return Err(Error::invalid(
                    "the submission has no `predictions`",
                    vec![],
                ));
            }
            None => return Err(Error::BadRequest("the body must be a JSON object".into())),
        };
        Ok((extract::typed(body, "submission")?, predictions))
    }
}

#[utoipa::path(post, path = "/api/v1/benchmarks/{b}/submissions", tag = "submissions",
    params(("b" = String, Path), ("Idempotency-Key" = Option<String>, Header, description = "A retry with the same key returns the first result"),
        ("Content-Encoding" = Option<String>, Header, description = "`gzip`: the body is gzip-compressed"),
        ("version" = Option<String>, Query, description = "The benchmark version; default the current one"),
        ("dry_run" = Option<bool>, Query, description = "`true`: read and check the submission (records, model, quota) without scoring or storing it; no quota is spent, the reply is a DryRunReply")),
    request_body(description = "JSON; or NDJSON whose first line is the metadata (a submission without `predictions`) and each further line one prediction record; either may be gzip-compressed (`Content-Encoding: gzip`)",
        content((openapi::SubmitBody = "application/json"), (String = "application/x-ndjson"))),
    responses((status = 201, description = "Scored and stored", body = crate::service::SubmitReply),
        (status = 202, description = "`dry_run=true`: the submission would be accepted; nothing was scored or stored", body = crate::service::DryRunReply),
        (status = 200, description = "A retried Idempotency-Key: the first result", body = crate::service::SubmitReply),
        (status = 400, body = openapi::ErrorBody), (status = 401, body = openapi::ErrorBody),
        (status = 403, description = "A read-only replica, or a reward-scoped token", body = openapi::ErrorBody),
        (status = 404, body = openapi::ErrorBody), (status = 409, body = openapi::ErrorBody),
        (status = 413, body = openapi::ErrorBody), (status = 422, description = "Invalid records, each named", body = openapi::ErrorBody),
        (status = 429, description = "Quota used up (Retry-After)", body = openapi::ErrorBody)),
    security(("bearer" = [])))]
pub(super) async fn submit(
    State(s): State<Service>,
    Path(b): Path<String>,
    Bearer(token): Bearer,
    params: Params,
    headers: HeaderMap,
    body: Body,
) -> ApiResult<Response> {
    params.only(&["version", "dry_run"])?;
    let benchmark = benchmark(&b, &params)?;
    let dry_run: bool = params.parse("dry_run")?.unwrap_or(false);
    let team = s.authenticate(token.as_deref()).await?;
    let bytes = extract::read_body(&headers, body, body_limit(&s)).await?;
    let (meta, predictions) = submission_body(&headers, bytes).await?;
    if headers.get_all("idempotency-key").iter().count() > 1 {
        return Err(
            Error::BadRequest("send one Idempotency-Key header, not several".into()).into(),
        );
    }
    let key = headers
        .get("idempotency-key")
        .map(|v| {
            v.to_str()
                .map_err(|_| Error::BadRequest("Idempotency-Key must be ASCII".into()))
        })
        .transpose()?;
    let request = SubmitRequest {
        split: meta.split,
        model: meta.model,
        coord_mode: meta.coord_mode,
        public: meta.public,
        predictions,
    };
    if dry_run {
        let reply = s.dry_run(&team, &benchmark, request).await?;
        return Ok((StatusCode::ACCEPTED, Json(reply)).into_response());
    }
    Ok(match s.submit(&team, &benchmark, request, key).await? {
        Submitted::Created(reply) => (StatusCode::CREATED, Json(reply)).into_response(),
        Submitted::Replayed(reply) => (
            StatusCode::OK,
            [("idempotent-replayed", "true")],
            Json(reply),
        )
            .into_response(),
    })
}

#[utoipa::path(get, path = "/api/v1/submissions/{id}", tag = "submissions",
    params(("id" = String, Path)),
    responses((status = 200, description = "The row; per-item scores for the owner of a non-eval submission", body = crate::service::SubmissionView),
        (status = 400, description = "A query parameter is malformed or given twice", body = openapi::ErrorBody),
        (status = 401, description = "A token no team has", body = openapi::ErrorBody),
        (status = 403, description = "A reward-scoped token", body = openapi::ErrorBody),
        (status = 404, description = "No such submission, or another team's private one", body = openapi::ErrorBody)),
    security((), ("bearer" = [])))]
pub(super) async fn submission(
    State(s): State<Service>,
    params: Params,
    Path(id): Path<String>,
    Bearer(token): Bearer,
) -> ApiResult<Json<crate::service::SubmissionView>> {
    params.only(&[])?;
    let caller = match token {
        Some(t) => Some(s.authenticate(Some(&t)).await?),
        None => None,
    };
    Ok(Json(s.submission(&id, caller.as_ref()).await?))
}

#[utoipa::path(patch, path = "/api/v1/submissions/{id}", tag = "submissions",
    params(("id" = String, Path)), request_body = crate::service::SubmissionPatch,
    responses((status = 200, body = crate::service::SubmissionView),
        (status = 400, description = "The body is not JSON", body = openapi::ErrorBody), (status = 401, body = openapi::ErrorBody),
        (status = 403, description = "Not your team's, a read-only replica, or a reward-scoped token", body = openapi::ErrorBody), (status = 404, body = openapi::ErrorBody),
        (status = 413, body = openapi::ErrorBody), (status = 422, body = openapi::ErrorBody)),
    security(("bearer" = [])))]
pub(super) async fn patch_submission(
    State(s): State<Service>,
    params: Params,
    Path(id): Path<String>,
    Bearer(token): Bearer,
    headers: HeaderMap,
    body: Body,
) -> ApiResult<Json<crate::service::SubmissionView>> {
    params.only(&[])?;
    let team = s.authenticate(token.as_deref()).await?;
    let patch: SubmissionPatch = typed_body(&s, &headers, body, "change").await?;
    Ok(Json(s.patch_submission(&id, &team, patch).await?))
}

#[utoipa::path(post, path = "/api/v1/benchmarks/{b}/score", tag = "submissions",
    params(("b" = String, Path),
        ("version" = Option<String>, Query, description = "The benchmark version; default the current one")),
    request_body = openapi::SubmitBody,
    responses((status = 200, description = "Per-item scores and the row; nothing is stored", body = crate::service::ScoreReply),
        (status = 400, description = "The body is not JSON", body = openapi::ErrorBody),
        (status = 401, body = openapi::ErrorBody), (status = 403, description = "eval is refused, or a reward-scoped token", body = openapi::ErrorBody),
        (status = 404, description = "No such benchmark", body = openapi::ErrorBody),
        (status = 413, body = openapi::ErrorBody), (status = 422, body = openapi::ErrorBody)),
    security(("bearer" = [])))]
pub(super) async fn score(
    State(s): State<Service>,
    Path(b): Path<String>,
    Bearer(token): Bearer,
    params: Params,
    headers: HeaderMap,
    body: Body,
) -> ApiResult<Json<crate::service::ScoreReply>> {
    params.only(&["version"])?;
    let benchmark = benchmark(&b, &params)?;
    let team = s.authenticate(token.as_deref()).await?;
    let bytes = extract::read_body(&headers, body, body_limit(&s)).await?;
    let (meta, predictions) = submission_body(&headers, bytes).await?;
    let reply = s
        .score(&team, &benchmark, meta.split, meta.coord_mode, predictions)
        .await?;
    Ok(Json(reply))
}

#[utoipa::path(get, path = "/api/v1/teams/me", tag = "submissions",
    responses((status = 200, description = "The calling team and, per split, the submissions it has made and has left today and in all, with the next reset", body = crate::service::TeamView),
        (status = 400, description = "A query parameter is malformed or given twice", body = openapi::ErrorBody),
        (status = 401, body = openapi::ErrorBody), (status = 403, description = "A reward-scoped token", body = openapi::ErrorBody)),
    security(("bearer" = [])))]
pub(super) async fn team_me(
    State(s): State<Service>,
    params: Params,
    Bearer(token): Bearer,
) -> ApiResult<Json<crate::service::TeamView>> {
    params.only(&[])?;
    let team = s.authenticate(token.as_deref()).await?;
    Ok(Json(s.team_view(&team).await?))
}

#[utoipa::path(get, path = "/api/v1/submissions", tag = "submissions",
    params(("team" = String, Query, description = "`me`: the calling team's submissions (the only listing there is)"),
        ("cursor" = Option<String>, Query, description = "`next_cursor` of the previous page"),
        ("limit" = Option<u32>, Query, minimum = 1, maximum = 200, description = "1 to 200, default 20")),
    responses((status = 200, description = "A page of the team's submissions, newest first, private ones included, without per-item scores", body = crate::service::SubmissionsPage),
        (status = 400, body = openapi::ErrorBody), (status = 401, body = openapi::ErrorBody),
        (status = 403, description = "A reward-scoped token", body = openapi::ErrorBody)),
    security(("bearer" = [])))]
pub(super) async fn list_submissions(
    State(s): State<Service>,
    params: Params,
    Bearer(token): Bearer,
) -> ApiResult<Json<crate::service::SubmissionsPage>> {
    params.only(&["team", "cursor", "limit"])?;
    match params.get("team") {
        Some("me") => {}
        Some(other) => {
            return Err(Error::BadRequest(format!(
                "query parameter `team`: `{}` is not `me`; a team lists its own submissions only (the leaderboard lists public ones)",
                other.chars().take(64).collect::<String>()
            ))
            .into());
        }
        None => {
            return Err(Error::BadRequest(
                "query parameter `team` is required: `?team=me` lists your own submissions".into(),
            )
            .into());
        }
    }
    let team = s.authenticate(token.as_deref()).await?;
    let page = s
        .team_submissions(&team, params.get("cursor"), params.parse("limit")?)
        .await?;
    Ok(Json(page))
}

#[utoipa::path(get, path = "/api/v1/submissions/{id}/items/{item}", tag = "submissions",
    params(("id" = String, Path), ("item" = String, Path)),
    responses((status = 200, description = "The item's record, the prediction as submitted, and the predicted trace as the graph score read it with what it matched in the reference", body = crate::service::SubmissionItem),
        (status = 400, description = "A query parameter is malformed or given twice", body = openapi::ErrorBody),
        (status = 401, body = openapi::ErrorBody), (status = 403, description = "A reward-scoped token", body = openapi::ErrorBody),
        (status = 404, description = "Not your submission, an eval submission (aggregate only), or no such item in its split", body = openapi::ErrorBody)),
    security(("bearer" = [])))]
pub(super) async fn submission_item(
    State(s): State<Service>,
    params: Params,
    Path((id, item)): Path<(String, String)>,
    Bearer(token): Bearer,
) -> ApiResult<Json<crate::service::SubmissionItem>> {
    params.only(&[])?;
    let team = s.authenticate(token.as_deref()).await?;
    Ok(Json(s.submission_item(&id, &item, &team).await?))
}
