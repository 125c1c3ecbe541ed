//! The HTTP transport (axum): routes under `/api/v1`, health, media. Handlers only translate
//! between HTTP and `service`; every rule lives there.

pub mod error;
pub mod extract;
pub mod openapi;
mod openrlhf;
pub mod page;

use crate::domain::ItemFilter;
use crate::domain::{CoordMode, Split};
use crate::error::Error;
use crate::service::{
    BenchmarkRef, BoardFilter, ModelInfo, Service, SubmissionPatch, SubmitRequest, Submitted,
};
use axum::Json;
use axum::Router;
use axum::body::Body;
use axum::extract::{Request, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use error::{ApiError, ApiResult};
use extract::{Bearer, Params, Path};
use serde::Deserialize;
use serde_json::{Value, json};
use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::trace::TraceLayer;

/// The whole HTTP surface over one shared service.
pub fn router(service: Service) -> Router {
    let api = Router::new()
        .route("/benchmarks", get(benchmarks))
        .route("/benchmarks/{b}/items", get(items))
        .route("/benchmarks/{b}/items/{id}", get(item))
        .route("/benchmarks/{b}/items/{id}/prompt", get(prompt))
        .route("/benchmarks/{b}/submissions", axum::routing::post(submit))
        .route("/benchmarks/{b}/leaderboard", get(leaderboard))
        .route("/benchmarks/{b}/compare", get(compare))
        .route("/benchmarks/{b}/score", axum::routing::post(score))
        .route("/submissions/{id}", get(submission).patch(patch_submission))
        .route("/media/{b}/{*path}", get(media))
        .route("/admin/teams", get(admin_teams).post(admin_create_team))
        .route(
            "/admin/teams/{name}/token",
            axum::routing::post(admin_rotate_token),
        )
        .route("/admin/submissions/{id}", axum::routing::post(admin_flags))
        .route(
            "/admin/teams/{name}/tokens",
            axum::routing::post(admin_create_token),
        )
        .route(
            "/admin/benchmarks/{b}/promote",
            axum::routing::post(admin_promote),
        )
        .fallback(not_found)
        .method_not_allowed_fallback(method_not_allowed);
    let request_id = axum::http::HeaderName::from_static("x-request-id");
    Router::new()
        .nest("/api/v1", api)
        .route("/", get(page::index))
        .route("/static/app.js", get(page::script))
        .route("/static/style.css", get(page::style))
        .route("/healthz", get(|| async { "ok" }))
        .route("/readyz", get(readyz))
        .route("/metrics", get(metrics_text))
        .route("/openapi.json", get(openapi::document))
        .route("/get_reward", axum::routing::post(openrlhf::get_reward))
        .fallback(not_found)
        .method_not_allowed_fallback(method_not_allowed)
        .layer(axum::middleware::from_fn_with_state(service.clone(), record_request))
        .layer(axum::middleware::from_fn_with_state(service.clone(), body_deadline))
        .with_state(service)
        .layer(
            TraceLayer::new_for_http().make_span_with(|req: &Request| {
                let id = req
                    .headers()
                    .get("x-request-id")
                    .and_then(|v| v.to_str().ok())
                    .unwrap_or("-");
                // The path only: query strings may carry tokens (OpenRLHF's `?token=`).
                tracing::info_span!("request", id = %id, method = %req.method(), path = %req.uri().path())
            }),
        )
        // A bug must still answer in the error shape (and be logged), never drop the connection.
        .layer(tower_http::catch_panic::CatchPanicLayer::custom(panic_response))
        .layer(PropagateRequestIdLayer::new(request_id.clone()))
        .layer(SetRequestIdLayer::new(request_id, MakeRequestUuid))
}

/// Gives every request body `server.body_timeout_s` from the request's arrival: a client that
/// trickles its body gets a 408 instead of holding the connection.
async fn body_deadline(
    State(s): State<Service>,
    request: Request,
    next: axum::middleware::Next,
) -> Response {
    // A request without a body (most GETs) needs no timer.
    if http_body::Body::is_end_stream(request.body()) {
        return next.run(request).await;
    }
    let timeout = std::time::Duration::from_secs(s.config().server.body_timeout_s);
    let request = request.map(|body| Body::new(extract::Deadline::new(body, timeout)));
    next.run(request).await
}

/// Counts a request and its latency under its route template.
async fn record_request(
    State(s): State<Service>,
    request: Request,
    next: axum::middleware::Next,
) -> Response {
    let route = request
        .extensions()
        .get::<axum::extract::MatchedPath>()
        .map_or_else(|| "unmatched".to_string(), |p| p.as_str().to_string());
    // Bounded to the methods HTTP defines (and `other`), so that clients cannot add series.
    let method = match request.method().as_str() {
        m @ ("GET" | "HEAD" | "POST" | "PUT" | "PATCH" | "DELETE" | "OPTIONS" | "CONNECT"
        | "TRACE") => m.to_string(),
        _ => "other".to_string(),
    };
    let started = std::time::Instant::now();
    let response = next.run(request).await;
    let t = s.telemetry();
    t.latency
        .get_or_create(&crate::telemetry::RouteLabels {
            method: method.clone(),
            route: route.clone(),
        })
        .observe(started.elapsed().as_secs_f64());
    t.requests
        .get_or_create(&crate::telemetry::RequestLabels {
            method,
            route,
            status: response.status().as_u16(),
        })
        .inc();
    response
}

#[utoipa::path(get, path = "/metrics", tag = "operations",
    responses((status = 200, description = "Prometheus metrics (OpenMetrics text)")))]
async fn metrics_text(State(s): State<Service>) -> Response {
    (
        [(
            header::CONTENT_TYPE,
            "application/openmetrics-text; version=1.0.0; charset=utf-8",
        )],
        s.telemetry().render(),
    )
        .into_response()
}

fn panic_response(panic: Box<dyn std::any::Any + Send + 'static>) -> Response {
    let cause = panic
        .downcast_ref::<String>()
        .map(String::as_str)
        .or_else(|| panic.downcast_ref::<&str>().copied())
        .unwrap_or("a panic");
    ApiError(Error::internal(format!("panic in a handler: {cause}"))).into_response()
}

async fn not_found() -> ApiError {
    Error::NotFound("no such route".into()).into()
}

/// A known route asked with a method it does not take: 405 in the one error shape.
async fn method_not_allowed(method: axum::http::Method) -> ApiError {
    Error::MethodNotAllowed(format!("this route does not take {method}")).into()
}

#[utoipa::path(get, path = "/readyz", tag = "operations",
    responses((status = 200, description = "The database answers and a benchmark is loaded"), (status = 503, description = "Not yet")))]
async fn readyz(State(s): State<Service>) -> Response {
    if s.ready().await {
        (StatusCode::OK, "ready").into_response()
    } else {
        (
            StatusCode::SERVICE_UNAVAILABLE,
            "not ready: the database does not answer, or no benchmark is loaded yet",
        )
            .into_response()
    }
}

/// The benchmark of a route: its path segment (`id` or `id@version`) and `?version=`.
fn benchmark(b: &str, params: &Params) -> Result<BenchmarkRef, Error> {
    BenchmarkRef::parse(b, params.get("version"))
}

#[utoipa::path(get, path = "/api/v1/benchmarks", tag = "benchmarks",
    responses((status = 200, description = "Benchmarks, versions, item counts by split", body = openapi::BenchmarkList)))]
async fn benchmarks(State(s): State<Service>, params: Params) -> ApiResult<Json<Value>> {
    params.only(&[])?;
    Ok(Json(json!({ "benchmarks": s.benchmarks().await? })))
}

#[utoipa::path(get, path = "/api/v1/benchmarks/{b}/items", tag = "benchmarks",
    params(("b" = String, Path, description = "Benchmark id"),
        ("split" = Option<Split>, Query), ("setting" = Option<crate::domain::Setting>, Query),
        ("category" = Option<crate::domain::Category>, Query), ("domain" = Option<crate::domain::Domain>, Query),
        ("horizon" = Option<crate::domain::Horizon>, Query),
        ("cursor" = Option<String>, Query, description = "`next_cursor` of the previous page"),
        ("limit" = Option<u32>, Query, description = "1 to 500, default 50"),
        ("version" = Option<String>, Query, description = "The benchmark version; default the current one")),
    responses((status = 200, description = "A page of items; eval items carry no answer, target or reference", body = crate::service::ItemsPage),
        (status = 400, description = "A bad parameter or cursor", body = openapi::ErrorBody),
        (status = 404, description = "No such benchmark", body = openapi::ErrorBody)))]
async fn items(
    State(s): State<Service>,
    Path(b): Path<String>,
    params: Params,
) -> ApiResult<Json<crate::service::ItemsPage>> {
    params.only(&[
        "split", "setting", "category", "domain", "horizon", "cursor", "limit", "version",
    ])?;
    let filter = ItemFilter {
        split: params.parse("split")?,
        setting: params.parse("setting")?,
        category: params.parse("category")?,
        domain: params.parse("domain")?,
        horizon: params.parse("horizon")?,
    };
    Ok(Json(
        s.items(
            &benchmark(&b, &params)?,
            &filter,
            params.get("cursor"),
            params.parse("limit")?,
        )
        .await?,
    ))
}

#[utoipa::path(get, path = "/api/v1/benchmarks/{b}/items/{id}", tag = "benchmarks",
    params(("b" = String, Path), ("id" = String, Path),
        ("version" = Option<String>, Query, description = "The benchmark version; default the current one")),
    responses((status = 200, description = "One item, as in the listing", body = Object),
        (status = 400, description = "A bad parameter", body = openapi::ErrorBody),
        (status = 404, description = "No such item", body = openapi::ErrorBody)))]
async fn item(
    State(s): State<Service>,
    Path((b, id)): Path<(String, String)>,
    params: Params,
) -> ApiResult<Json<Value>> {
    params.only(&["version"])?;
    Ok(Json(s.item(&benchmark(&b, &params)?, &id).await?))
}

#[utoipa::path(get, path = "/api/v1/benchmarks/{b}/items/{id}/prompt", tag = "benchmarks",
    params(("b" = String, Path), ("id" = String, Path),
        ("style" = Option<crate::protocol::Style>, Query, description = "direct (default), think or graph"),
        ("coord_mode" = Option<CoordMode>, Query, description = "norm01 (default), rel1000 or pixels: the convention a grounding prompt asks for"),
        ("version" = Option<String>, Query, description = "The benchmark version; default the current one")),
    responses((status = 200, description = "The item's prompt and its media, in order", body = crate::protocol::Prompt),
        (status = 400, description = "A bad style or coord_mode", body = openapi::ErrorBody),
        (status = 404, description = "No such benchmark or item", body = openapi::ErrorBody)))]
async fn prompt(
    State(s): State<Service>,
    Path((b, id)): Path<(String, String)>,
    params: Params,
) -> ApiResult<Json<crate::protocol::Prompt>> {
    params.only(&["style", "coord_mode", "version"])?;
    let style = params
        .parse("style")?
        .unwrap_or(crate::protocol::Style::Direct);
    let coord_mode = params.parse("coord_mode")?.unwrap_or(CoordMode::Norm01);
    Ok(Json(
        s.prompt(&benchmark(&b, &params)?, &id, style, coord_mode)
            .await?,
    ))
}

#[utoipa::path(get, path = "/api/v1/media/{b}/{path}", tag = "benchmarks",
    params(("b" = String, Path), ("path" = String, Path, description = "The media name a prompt's `media[].url` gives (a hash of the content and its extension)"),
        ("version" = Option<String>, Query, description = "The benchmark version; default the current one")),
    responses((status = 200, description = "The file"),
        (status = 206, description = "The requested range of the file"),
        (status = 304, description = "Not modified since the client's copy"),
        (status = 416, description = "A range outside the file"),
        (status = 400, description = "A bad parameter", body = openapi::ErrorBody),
        (status = 404, description = "No file of that name that an item lists", body = openapi::ErrorBody)))]
async fn media(
    State(s): State<Service>,
    Path((b, path)): Path<(String, String)>,
    params: Params,
    headers: HeaderMap,
) -> ApiResult<Response> {
    params.only(&["version"])?;
    let file = s.media_file(&benchmark(&b, &params)?, &path).await?;
    let request = axum::http::Request::builder()
        .uri("/")
        .body(Body::empty())
        .map_err(Error::internal)?;
    let (mut parts, body) = request.into_parts();
    parts.headers = headers;
    let served = tower::ServiceExt::oneshot(
        tower_http::services::ServeFile::new(file),
        axum::http::Request::from_parts(parts, body),
    )
    .await
    .map_err(Error::internal)?;
    Ok(served.into_response())
}

/// The metadata of a submission (all but its predictions).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SubmissionMeta {
    split: Split,
    /// Required for submissions (the service refuses an empty name); `score` needs none.
    #[serde(default)]
    model: ModelInfo,
    #[serde(default = "norm01")]
    coord_mode: CoordMode,
    #[serde(default)]
    public: bool,
}

fn norm01() -> CoordMode {
    CoordMode::Norm01
}

fn is_ndjson(headers: &HeaderMap) -> bool {
    headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| {
            v.starts_with("application/x-ndjson") || v.starts_with("application/jsonl")
        })
}

/// The metadata and records of a submission body: JSON `{..., "predictions": [...]}`, or NDJSON
/// whose first line is the metadata and every other line a record.
fn submission_body(
    headers: &HeaderMap,
    bytes: &[u8],
) -> Result<(SubmissionMeta, Vec<Value>), Error> {
    if is_ndjson(headers) {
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

fn body_limit(s: &Service) -> usize {
    (s.config().server.body_limit_mb as usize).saturating_mul(1 << 20)
}

/// A JSON body read within the limit and converted to `T`; `part` names it in errors.
async fn typed_body<T: serde::de::DeserializeOwned>(
    s: &Service,
    headers: &HeaderMap,
    body: Body,
    part: &str,
) -> Result<T, Error> {
    let bytes = extract::read_body(headers, body, body_limit(s)).await?;
    extract::typed(extract::json_body(&bytes)?, part)
}

#[utoipa::path(post, path = "/api/v1/benchmarks/{b}/submissions", tag = "submissions",
    params(("b" = String, Path), ("Idempotency-Key" = Option<String>, Header, description = "A retry with the same key returns the first result"),
        ("version" = Option<String>, Query, description = "The benchmark version; default the current one")),
    request_body(content = openapi::SubmitBody, description = "JSON; or application/x-ndjson whose first line is the metadata; gzip with Content-Encoding"),
    responses((status = 201, description = "Scored and stored", body = crate::service::SubmitReply),
        (status = 200, description = "A retried Idempotency-Key: the first result", body = crate::service::SubmitReply),
        (status = 400, body = openapi::ErrorBody), (status = 401, body = openapi::ErrorBody),
        (status = 403, description = "A read-only replica, or a reward-scoped token", body = openapi::ErrorBody),
        (status = 404, body = openapi::ErrorBody), (status = 409, body = openapi::ErrorBody),
        (status = 413, body = openapi::ErrorBody), (status = 422, description = "Invalid records, each named", body = openapi::ErrorBody),
        (status = 429, description = "Quota used up (Retry-After)", body = openapi::ErrorBody)),
    security(("bearer" = [])))]
async fn submit(
    State(s): State<Service>,
    Path(b): Path<String>,
    Bearer(token): Bearer,
    params: Params,
    headers: HeaderMap,
    body: Body,
) -> ApiResult<Response> {
    params.only(&["version"])?;
    let benchmark = benchmark(&b, &params)?;
    let team = s.authenticate(token.as_deref()).await?;
    let bytes = extract::read_body(&headers, body, body_limit(&s)).await?;
    let (meta, predictions) = submission_body(&headers, &bytes)?;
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
        (status = 401, description = "A token no team has", body = openapi::ErrorBody),
        (status = 403, description = "A reward-scoped token", body = openapi::ErrorBody),
        (status = 404, description = "No such submission, or another team's private one", body = openapi::ErrorBody)),
    security((), ("bearer" = [])))]
async fn submission(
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
async fn patch_submission(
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

#[utoipa::path(get, path = "/api/v1/benchmarks/{b}/leaderboard", tag = "leaderboard",
    params(("b" = String, Path), ("split" = Option<Split>, Query, description = "default eval"),
        ("domain" = Option<crate::domain::Domain>, Query), ("horizon" = Option<crate::domain::Horizon>, Query),
        ("format" = Option<String>, Query, description = "json (default), csv, md or latex"),
        ("version" = Option<String>, Query, description = "The benchmark version; default the current one")),
    responses((status = 200, description = "Public rows ranked by overall, with 95% CIs", body = crate::service::Leaderboard),
        (status = 400, body = openapi::ErrorBody), (status = 404, body = openapi::ErrorBody)))]
async fn leaderboard(
    State(s): State<Service>,
    Path(b): Path<String>,
    params: Params,
) -> ApiResult<Response> {
    params.only(&["split", "domain", "horizon", "format", "version"])?;
    let split = params.parse("split")?.unwrap_or(Split::Eval);
    let filter = BoardFilter {
        domain: params.parse("domain")?,
        horizon: params.parse("horizon")?,
    };
    let board = s
        .leaderboard(&benchmark(&b, &params)?, split, filter)
        .await?;
    let format = params.get("format").unwrap_or("json");
    let (content_type, text) = match format {
        "json" => return Ok(Json(&*board).into_response()),
        "csv" => ("text/csv; charset=utf-8", crate::report::board_csv(&board)),
        "md" => (
            "text/markdown; charset=utf-8",
            crate::report::board_markdown(&board),
        ),
        "latex" => (
            "application/x-latex; charset=utf-8",
            crate::report::board_latex(&board),
        ),
        other => {
            return Err(Error::BadRequest(format!(
                "query parameter `format`: `{other}` is not one of `json`, `csv`, `md`, `latex`"
            ))
            .into());
        }
    };
    Ok(([(header::CONTENT_TYPE, content_type)], text).into_response())
}

#[utoipa::path(get, path = "/api/v1/benchmarks/{b}/compare", tag = "leaderboard",
    params(("b" = String, Path), ("a" = String, Query), ("b" = String, Query),
        ("version" = Option<String>, Query, description = "The benchmark version; default the current one")),
    responses((status = 200, description = "Per-figure deltas and paired-bootstrap p-values", body = crate::service::Comparison),
        (status = 400, body = openapi::ErrorBody), (status = 404, body = openapi::ErrorBody)))]
async fn compare(
    State(s): State<Service>,
    Path(b): Path<String>,
    params: Params,
) -> ApiResult<Json<crate::service::Comparison>> {
    params.only(&["a", "b", "version"])?;
    let (Some(a), Some(other)) = (params.get("a"), params.get("b")) else {
        return Err(Error::BadRequest("compare takes two submissions: `?a=…&b=…`".into()).into());
    };
    let comparison = s.compare(&benchmark(&b, &params)?, a, other).await?;
    Ok(Json(comparison))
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
async fn score(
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
    let (meta, predictions) = submission_body(&headers, &bytes)?;
    let reply = s
        .score(&team, &benchmark, meta.split, meta.coord_mode, predictions)
        .await?;
    Ok(Json(reply))
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct NewTeam {
    name: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Flags {
    #[serde(default)]
    baseline: Option<bool>,
    #[serde(default)]
    hidden: Option<bool>,
}

#[utoipa::path(get, path = "/api/v1/admin/teams", tag = "admin",
    responses((status = 200, body = Object), (status = 401, body = openapi::ErrorBody), (status = 403, body = openapi::ErrorBody)),
    security(("admin" = [])))]
async fn admin_teams(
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
async fn admin_create_team(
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
    responses((status = 200, body = Object), (status = 401, body = openapi::ErrorBody),
        (status = 403, description = "Administration over HTTP is disabled, or a read-only replica", body = openapi::ErrorBody),
        (status = 404, body = openapi::ErrorBody)),
    security(("admin" = [])))]
async fn admin_rotate_token(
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
async fn admin_flags(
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
struct NewToken {
    scope: String,
}

#[utoipa::path(post, path = "/api/v1/admin/teams/{name}/tokens", tag = "admin", params(("name" = String, Path)),
    request_body = openapi::NewTokenBody,
    responses((status = 201, description = "The new scoped token (shown once); the team's other tokens keep working", body = Object),
        (status = 400, description = "The body is not JSON, or not a scope", body = openapi::ErrorBody), (status = 401, body = openapi::ErrorBody),
        (status = 403, description = "Administration over HTTP is disabled, or a read-only replica", body = openapi::ErrorBody),
        (status = 404, body = openapi::ErrorBody), (status = 413, body = openapi::ErrorBody), (status = 422, body = openapi::ErrorBody)),
    security(("admin" = [])))]
async fn admin_create_token(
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
struct Promotion {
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
async fn admin_promote(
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
