//! Administration over HTTP: teams, tokens, flags and promotion, behind `admin.token`.

use super::error::ApiResult;
use super::extract::{Bearer, Params, Path, typed_body};
use super::openapi;
use crate::error::Error;
use crate::service::Service;
use axum::Json;
use axum::body::Body;
use axum::extract::State;
use axum::http::{HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use serde::Deserialize;
use serde_json::{Value, json};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct NewTeam {
    name: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Flags {
    #[serde(default)]
    baseline: Option<bool>,
    #[serde(default)]
    hidden: Option<bool>,
}

#[utoipa::path(get, path = "/api/v1/admin/teams", tag = "admin",
    responses((status = 200, body = Object),
        (status = 400, description = "A query parameter is malformed or given twice", body = openapi::ErrorBody), (status = 401, body = openapi::ErrorBody), (status = 403, body = openapi::ErrorBody)),
    security(("admin" = [])))]
pub(super) async fn admin_teams(
    State(s): State<Service>,
    params: Params,
    Bearer(token): Bearer,
) -> ApiResult<Json<Value>> {
    params.only(&[])?;
    s.authorize_admin(token.as_deref())?;
    let teams: Vec<Value> = s
        .teams()
        .await?
        .into_iter()
        .map(|t| json!({"name": t.name, "created_at": t.created_at}))
        .collect();
    Ok(Json(json!({ "teams": teams })))
}

#[utoipa::path(post, path = "/api/v1/admin/teams", tag = "admin", request_body = openapi::NewTeamBody,
    responses((status = 201, description = "The team and its token (shown once)", body = Object),
        (status = 400, description = "The body is not JSON", body = openapi::ErrorBody), (status = 401, body = openapi::ErrorBody),
        (status = 403, body = openapi::ErrorBody), (status = 409, body = openapi::ErrorBody),
        (status = 413, body = openapi::ErrorBody), (status = 422, body = openapi::ErrorBody)),
    security(("admin" = [])))]
pub(super) async fn admin_create_team(
    State(s): State<Service>,
    params: Params,
    Bearer(token): Bearer,
    headers: HeaderMap,
    body: Body,
) -> ApiResult<Response> {
    params.only(&[])?;
    s.authorize_admin(token.as_deref())?;
    let new: NewTeam = typed_body(&s, &headers, body, "team").await?;
    let (team, token) = s.create_team(&new.name).await?;
    Ok((
        StatusCode::CREATED,
        Json(json!({"name": team.name, "token": token})),
    )
        .into_response())
}

#[utoipa::path(post, path = "/api/v1/admin/teams/{name}/token", tag = "admin", params(("name" = String, Path)),
    responses((status = 200, body = Object),
        (status = 400, description = "A query parameter is malformed or given twice", body = openapi::ErrorBody), (status = 401, body = openapi::ErrorBody),
        (status = 403, description = "Administration over HTTP is disabled, or a read-only replica", body = openapi::ErrorBody),
        (status = 404, body = openapi::ErrorBody)),
    security(("admin" = [])))]
pub(super) async fn admin_rotate_token(
    State(s): State<Service>,
    params: Params,
    Path(name): Path<String>,
    Bearer(token): Bearer,
) -> ApiResult<Json<Value>> {
    params.only(&[])?;
    s.authorize_admin(token.as_deref())?;
    Ok(Json(
        json!({"name": name, "token": s.rotate_token(&name).await?}),
    ))
}

#[utoipa::path(post, path = "/api/v1/admin/submissions/{id}", tag = "admin", params(("id" = String, Path)),
    request_body = openapi::FlagsBody,
    responses((status = 200, body = Object),
        (status = 400, description = "The body is not JSON", body = openapi::ErrorBody), (status = 401, body = openapi::ErrorBody),
        (status = 403, description = "Administration over HTTP is disabled, or a read-only replica", body = openapi::ErrorBody),
        (status = 404, body = openapi::ErrorBody), (status = 413, body = openapi::ErrorBody), (status = 422, body = openapi::ErrorBody)),
    security(("admin" = [])))]
pub(super) async fn admin_flags(
    State(s): State<Service>,
    params: Params,
    Path(id): Path<String>,
    Bearer(token): Bearer,
    headers: HeaderMap,
    body: Body,
) -> ApiResult<Json<Value>> {
    params.only(&[])?;
    s.authorize_admin(token.as_deref())?;
    let flags: Flags = typed_body(&s, &headers, body, "flags").await?;
    s.set_flags(&id, flags.baseline, flags.hidden).await?;
    Ok(Json(
        json!({"id": id, "baseline": flags.baseline, "hidden": flags.hidden}),
    ))
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct NewToken {
    scope: String,
}

#[utoipa::path(post, path = "/api/v1/admin/teams/{name}/tokens", tag = "admin", params(("name" = String, Path)),
    request_body = openapi::NewTokenBody,
    responses((status = 201, description = "The new scoped token (shown once); the team's other tokens keep working", body = Object),
        (status = 400, description = "The body is not JSON, or not a scope", body = openapi::ErrorBody), (status = 401, body = openapi::ErrorBody),
        (status = 403, description = "Administration over HTTP is disabled, or a read-only replica", body = openapi::ErrorBody),
        (status = 404, body = openapi::ErrorBody), (status = 413, body = openapi::ErrorBody), (status = 422, body = openapi::ErrorBody)),
    security(("admin" = [])))]
pub(super) async fn admin_create_token(
    State(s): State<Service>,
    params: Params,
    Path(name): Path<String>,
    Bearer(token): Bearer,
    headers: HeaderMap,
    body: Body,
) -> ApiResult<Response> {
    params.only(&[])?;
    s.authorize_admin(token.as_deref())?;
    let new: NewToken = typed_body(&s, &headers, body, "token").await?;
    let scope: crate::service::Scope = new
        .scope
        .parse()
        .map_err(|m| Error::BadRequest(format!("scope: {m}")))?;
    let token = s.create_scoped_token(&name, scope).await?;
    Ok((
        StatusCode::CREATED,
        Json(json!({"name": name, "scope": scope.as_str(), "token": token})),
    )
        .into_response())
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Promotion {
    version: String,
}

#[utoipa::path(post, path = "/api/v1/admin/benchmarks/{b}/promote", tag = "admin", params(("b" = String, Path)),
    request_body = openapi::PromoteBody,
    responses((status = 200, description = "The version now current", body = crate::service::BenchmarkSummary),
        (status = 400, description = "The body is not JSON", body = openapi::ErrorBody), (status = 401, body = openapi::ErrorBody),
        (status = 403, description = "Administration over HTTP is disabled, or a read-only replica", body = openapi::ErrorBody),
        (status = 404, description = "No such benchmark or version", body = openapi::ErrorBody),
        (status = 413, body = openapi::ErrorBody), (status = 422, body = openapi::ErrorBody)),
    security(("admin" = [])))]
pub(super) async fn admin_promote(
    State(s): State<Service>,
    Path(b): Path<String>,
    Bearer(token): Bearer,
    params: Params,
    headers: HeaderMap,
    body: Body,
) -> ApiResult<Json<crate::service::BenchmarkSummary>> {
    s.authorize_admin(token.as_deref())?;
    params.only(&[])?;
    if b.contains('@') {
        return Err(Error::BadRequest(
            "promote takes the benchmark id alone; the version goes in the body".into(),
        )
        .into());
    }
    let promotion: Promotion = typed_body(&s, &headers, body, "promotion").await?;
    let version = s.promote(&b, &promotion.version).await?;
    Ok(Json(s.summary(version).await?))
}
