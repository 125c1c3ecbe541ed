//! Benchmarks and their items over HTTP: listings, one item, its prompt, its media.

use super::error::ApiResult;
use super::extract::{Params, Path, Query};
use super::{JsonBody, benchmark, openapi};
use crate::error::Error;
use crate::service::{ItemQuery, PromptQuery, Service};
use axum::Json;
use axum::body::Body;
use axum::extract::State;
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde_json::{Value, json};

#[utoipa::path(get, path = "/api/v1/benchmarks", tag = "benchmarks",
    responses((status = 200, description = "Benchmarks, versions, item counts by split", body = openapi::BenchmarkList),
        (status = 400, description = "A query parameter is malformed or given twice", body = openapi::ErrorBody)))]
pub(super) async fn benchmarks(State(s): State<Service>, params: Params) -> ApiResult<Json<Value>> {
    params.only(&[])?;
    Ok(Json(json!({ "benchmarks": s.benchmarks().await? })))
}

#[utoipa::path(get, path = "/api/v1/benchmarks/{b}/items", tag = "benchmarks",
    params(("b" = String, Path, description = "Benchmark id"), ItemQuery),
    responses((status = 200, description = "A page of items; eval items carry no answer, target or reference", body = crate::service::ItemsPage),
        (status = 400, description = "A bad parameter or cursor", body = openapi::ErrorBody),
        (status = 404, description = "No such benchmark", body = openapi::ErrorBody)))]
pub(super) async fn items(
    State(s): State<Service>,
    Path(b): Path<String>,
    Query(query): Query<ItemQuery>,
) -> ApiResult<JsonBody> {
    Ok(JsonBody(s.items_json(&query.benchmark(&b)?, &query).await?))
}

#[utoipa::path(get, path = "/api/v1/benchmarks/{b}/items/{id}", tag = "benchmarks",
    params(("b" = String, Path), ("id" = String, Path),
        ("version" = Option<String>, Query, description = "The benchmark version; default the current one")),
    responses((status = 200, description = "One item, as in the listing", body = Object),
        (status = 400, description = "A bad parameter", body = openapi::ErrorBody),
        (status = 404, description = "No such item", body = openapi::ErrorBody)))]
pub(super) async fn item(
    State(s): State<Service>,
    Path((b, id)): Path<(String, String)>,
    params: Params,
) -> ApiResult<JsonBody> {
    params.only(&["version"])?;
    Ok(JsonBody(s.item_json(&benchmark(&b, &params)?, &id).await?))
}

#[utoipa::path(get, path = "/api/v1/benchmarks/{b}/items/{id}/prompt", tag = "benchmarks",
    params(("b" = String, Path), ("id" = String, Path), PromptQuery),
    responses((status = 200, description = "The item's prompt and its media, in order", body = crate::protocol::Prompt),
        (status = 400, description = "A bad style or coord_mode", body = openapi::ErrorBody),
        (status = 404, description = "No such benchmark or item", body = openapi::ErrorBody)))]
pub(super) async fn prompt(
    State(s): State<Service>,
    Path((b, id)): Path<(String, String)>,
    Query(query): Query<PromptQuery>,
) -> ApiResult<JsonBody> {
    Ok(JsonBody(
        s.prompt_json(&query.benchmark(&b)?, &id, &query).await?,
    ))
}

#[utoipa::path(get, path = "/api/v1/media/{b}/{path}", tag = "benchmarks",
    params(("b" = String, Path), ("path" = String, Path, description = "The media name a prompt's `media[].url` gives (a hash of the content and its extension)"),
        ("version" = Option<String>, Query, description = "The benchmark version; default the current one")),
    responses((status = 200, description = "The file, with the media type its extension names",
            content(("image/*"), ("video/*"), ("application/octet-stream"))),
        (status = 206, description = "The requested range of the file",
            content(("image/*"), ("video/*"), ("application/octet-stream"), ("multipart/byteranges"))),
        (status = 304, description = "Not modified: If-None-Match names the ETag, which is the media name (a digest of the content)"),
        (status = 412, description = "If-Match names another ETag"),
        (status = 416, description = "A range outside the file", content(("text/plain"))),
        (status = 400, description = "A bad parameter", body = openapi::ErrorBody),
        (status = 404, description = "No file of that name that an item lists", body = openapi::ErrorBody)))]
pub(super) async fn media(
    State(s): State<Service>,
    Path((b, path)): Path<(String, String)>,
    params: Params,
    headers: HeaderMap,
) -> ApiResult<Response> {
    params.only(&["version"])?;
    let file = s.media_file(&benchmark(&b, &params)?, &path).await?;
    // The validator is the served name, a digest of the content: the file's size and mtime
    // (what ServeFile would send as its ETag and Last-Modified, and compare If-Modified-Since
    // against) would sort a split's media back into the order they were imported in.
    let etag =
        axum::http::HeaderValue::from_str(&format!("\"{path}\"")).map_err(Error::internal)?;
    // If-None-Match compares weakly (a `W/` tag matches), If-Match strongly (RFC 9110 13.1).
    let tags = |name: axum::http::HeaderName, weak: bool| {
        headers.get(name).map(|v| {
            v.as_bytes()
                .split(|&c| c == b',')
                .map(|t| t.trim_ascii())
                .map(|t| {
                    if weak {
                        t.strip_prefix(b"W/").unwrap_or(t)
                    } else {
                        t
                    }
                    .to_vec()
                })
                .collect::<Vec<_>>()
        })
    };
    let ours = |list: &Vec<Vec<u8>>| list.iter().any(|t| t == b"*" || t == etag.as_bytes());
    if let Some(list) = tags(header::IF_MATCH, false)
        && !ours(&list)
    {
        return Ok((StatusCode::PRECONDITION_FAILED, [(header::ETAG, etag)]).into_response());
    }
    if let Some(list) = tags(header::IF_NONE_MATCH, true)
        && ours(&list)
    {
        return Ok((StatusCode::NOT_MODIFIED, [(header::ETAG, etag)]).into_response());
    }
    let mut forwarded = headers.clone();
    for dated in [
        header::IF_MATCH,
        header::IF_NONE_MATCH,
        header::IF_MODIFIED_SINCE,
        header::IF_UNMODIFIED_SINCE,
        header::IF_RANGE,
    ] {
        forwarded.remove(dated);
    }
    // If-Range: the range of this content, or the whole file (RFC 9110 13.1.5).
    if let Some(condition) = headers.get(header::IF_RANGE)
        && condition.as_bytes() != etag.as_bytes()
    {
        forwarded.remove(header::RANGE);
    }
    let request = axum::http::Request::builder()
        .uri("/")
        .body(Body::empty())
        .map_err(Error::internal)?;
    let (mut parts, body) = request.into_parts();
    parts.headers = forwarded;
    let mut served = tower::ServiceExt::oneshot(
        tower_http::services::ServeFile::new(file),
        axum::http::Request::from_parts(parts, body),
    )
    .await
    .map_err(Error::internal)?;
    let sent = served.headers_mut();
    sent.remove(header::LAST_MODIFIED);
    sent.insert(header::ETAG, etag);
    Ok(served.into_response())
}
