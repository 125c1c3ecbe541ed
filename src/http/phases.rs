//! Challenge phases over HTTP (docs/server.md § Phases): the phases of a version and a closed
//! phase's final ranking for anyone; adding, closing and removing phases behind `admin.token`.

use super::benchmark;
use super::error::ApiResult;
use super::extract::{Bearer, Params, Path, typed_body};
use super::openapi;
use crate::service::{FinalRanking, PhaseChange, PhaseSpec, PhaseView, Service};
use axum::Json;
use axum::body::Body;
use axum::extract::State;
use axum::http::{HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use serde_json::{Value, json};

#[utoipa::path(get, path = "/api/v1/benchmarks/{b}/phases", tag = "leaderboard",
    params(("b" = String, Path),
        ("version" = Option<String>, Query, description = "The benchmark version; default the current one")),
    responses((status = 200, description = "The version's challenge phases in the order they open (none: a standing benchmark)", body = Object),
        (status = 400, body = openapi::ErrorBody), (status = 404, body = openapi::ErrorBody)))]
pub(super) async fn phases(
    State(s): State<Service>,
    Path(b): Path<String>,
    params: Params,
) -> ApiResult<Json<Value>> {
    params.only(&["version"])?;
    let phases = s.phases(&benchmark(&b, &params)?).await?;
    Ok(Json(json!({ "phases": phases })))
}

#[utoipa::path(get, path = "/api/v1/benchmarks/{b}/phases/{name}/final", tag = "leaderboard",
    params(("b" = String, Path), ("name" = String, Path),
        ("version" = Option<String>, Query, description = "The benchmark version; default the current one")),
    responses((status = 200, description = "The closed phase's final ranking: each team's best final submission over the private part", body = FinalRanking),
        (status = 400, body = openapi::ErrorBody),
        (status = 403, description = "The phase has not closed: its final ranking is published then", body = openapi::ErrorBody),
        (status = 404, body = openapi::ErrorBody)))]
pub(super) async fn final_ranking(
    State(s): State<Service>,
    Path((b, name)): Path<(String, String)>,
    params: Params,
) -> ApiResult<Json<FinalRanking>> {
    params.only(&["version"])?;
    Ok(Json(
        s.final_ranking(&benchmark(&b, &params)?, &name).await?,
    ))
}

#[utoipa::path(post, path = "/api/v1/admin/benchmarks/{b}/phases", tag = "admin",
    params(("b" = String, Path),
        ("version" = Option<String>, Query, description = "The benchmark version; default the current one")),
    request_body = PhaseSpec,
    responses((status = 201, description = "The phase added", body = PhaseView),
        (status = 400, description = "The body is not JSON", body = openapi::ErrorBody), (status = 401, body = openapi::ErrorBody),
        (status = 403, description = "Administration over HTTP is disabled, or a read-only replica", body = openapi::ErrorBody),
        (status = 404, body = openapi::ErrorBody),
        (status = 409, description = "A phase of that name, or one whose window overlaps", body = openapi::ErrorBody),
        (status = 413, body = openapi::ErrorBody), (status = 422, body = openapi::ErrorBody)),
    security(("admin" = [])))]
pub(super) async fn admin_add_phase(
    State(s): State<Service>,
    Path(b): Path<String>,
    Bearer(token): Bearer,
    params: Params,
    headers: HeaderMap,
    body: Body,
) -> ApiResult<Response> {
    s.authorize_admin(token.as_deref())?;
    params.only(&["version"])?;
    let spec: PhaseSpec = typed_body(&s, &headers, body, "phase").await?;
    let phase = s.add_phase(&benchmark(&b, &params)?, spec).await?;
    Ok((StatusCode::CREATED, Json(phase)).into_response())
}

#[utoipa::path(post, path = "/api/v1/admin/benchmarks/{b}/phases/{name}/close", tag = "admin",
    params(("b" = String, Path), ("name" = String, Path),
        ("version" = Option<String>, Query, description = "The benchmark version; default the current one")),
    responses((status = 200, description = "The phase, closed now: its private part is revealed", body = PhaseView),
        (status = 400, description = "A query parameter is malformed or given twice", body = openapi::ErrorBody),
        (status = 401, body = openapi::ErrorBody),
        (status = 403, description = "Administration over HTTP is disabled, or a read-only replica", body = openapi::ErrorBody),
        (status = 404, body = openapi::ErrorBody), (status = 409, description = "The phase has closed already", body = openapi::ErrorBody)),
    security(("admin" = [])))]
pub(super) async fn admin_close_phase(
    State(s): State<Service>,
    Path((b, name)): Path<(String, String)>,
    Bearer(token): Bearer,
    params: Params,
) -> ApiResult<Json<Option<PhaseView>>> {
    s.authorize_admin(token.as_deref())?;
    params.only(&["version"])?;
    let view = s
        .change_phase(&benchmark(&b, &params)?, &name, PhaseChange::CloseNow)
        .await?;
    Ok(Json(view))
}

#[utoipa::path(delete, path = "/api/v1/admin/benchmarks/{b}/phases/{name}", tag = "admin",
    params(("b" = String, Path), ("name" = String, Path),
        ("version" = Option<String>, Query, description = "The benchmark version; default the current one")),
    responses((status = 204, description = "Removed"),
        (status = 400, description = "A query parameter is malformed or given twice", body = openapi::ErrorBody),
        (status = 401, body = openapi::ErrorBody),
        (status = 403, description = "Administration over HTTP is disabled, or a read-only replica", body = openapi::ErrorBody),
        (status = 404, body = openapi::ErrorBody), (status = 409, description = "The phase holds submissions", body = openapi::ErrorBody)),
    security(("admin" = [])))]
pub(super) async fn admin_remove_phase(
    State(s): State<Service>,
    Path((b, name)): Path<(String, String)>,
    Bearer(token): Bearer,
    params: Params,
) -> ApiResult<StatusCode> {
    s.authorize_admin(token.as_deref())?;
    params.only(&["version"])?;
    s.change_phase(&benchmark(&b, &params)?, &name, PhaseChange::Remove)
        .await?;
    Ok(StatusCode::NO_CONTENT)
}
