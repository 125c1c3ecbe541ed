//! The HTTP transport (axum): routes under `/api/v1`, health, media. Handlers only translate
//! between HTTP and `service`; every rule lives there.

mod admin;
pub mod error;
pub mod extract;
mod items;
mod leaderboards;
pub mod openapi;
mod openrlhf;
pub mod page;
mod phases;
mod submissions;

use crate::error::Error;
use crate::service::{BenchmarkRef, Service};
use axum::Router;
use axum::body::Body;
use axum::extract::{Request, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use error::ApiError;
use extract::Params;
use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::trace::TraceLayer;

/// The whole HTTP surface over one shared service.
pub fn router(service: Service) -> Router {
    let api = Router::new()
        .merge(item_routes())
        .merge(board_routes())
        .merge(submission_routes())
        .merge(admin_routes())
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
        .route("/get_reward", post(openrlhf::get_reward))
        .fallback(not_found)
        .method_not_allowed_fallback(method_not_allowed)
        .layer(axum::middleware::from_fn_with_state(
            service.clone(),
            record_request,
        ))
        .layer(axum::middleware::from_fn_with_state(
            service.clone(),
            body_deadline,
        ))
        .with_state(service)
        .layer(
            TraceLayer::new_for_http()
                .on_failure(log_failure)
                .make_span_with(request_span),
        )
        // A bug must still answer in the error shape (and be logged), never drop the connection.
        .layer(tower_http::catch_panic::CatchPanicLayer::custom(
            panic_response,
        ))
        .layer(PropagateRequestIdLayer::new(request_id.clone()))
        .layer(SetRequestIdLayer::new(request_id, MakeRequestUuid))
}

/// A request's span: its id, method and path. The path only: query strings may carry tokens
/// (OpenRLHF's `?token=`).
fn request_span(req: &Request) -> tracing::Span {
    let id = req
        .headers()
        .get("x-request-id")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("-");
    tracing::info_span!("request", id = %id, method = %req.method(), path = %req.uri().path())
}

/// Benchmarks, items, prompts and media.
fn item_routes() -> Router<Service> {
    Router::new()
        .route("/benchmarks", get(items::benchmarks))
        .route("/benchmarks/{b}/items", get(items::items))
        .route("/benchmarks/{b}/items/{id}", get(items::item))
        .route("/benchmarks/{b}/items/{id}/prompt", get(items::prompt))
        .route("/media/{b}/{*path}", get(items::media))
}

/// Leaderboards, comparisons, breakdowns and their exports, and the phases.
fn board_routes() -> Router<Service> {
    Router::new()
        .route(
            "/benchmarks/{b}/leaderboard",
            get(leaderboards::leaderboard),
        )
        .route("/benchmarks/{b}/compare", get(leaderboards::compare))
        .route("/benchmarks/{b}/breakdown", get(leaderboards::breakdown))
        .route(
            "/benchmarks/{b}/leaderboard.csv",
            get(leaderboards::leaderboard_csv),
        )
        .route(
            "/benchmarks/{b}/leaderboard.md",
            get(leaderboards::leaderboard_md),
        )
        .route(
            "/benchmarks/{b}/leaderboard.tex",
            get(leaderboards::leaderboard_tex),
        )
        .route(
            "/benchmarks/{b}/breakdown.csv",
            get(leaderboards::breakdown_csv),
        )
        .route("/benchmarks/{b}/phases", get(phases::phases))
        .route(
            "/benchmarks/{b}/phases/{name}/final",
            get(phases::final_ranking),
        )
}

/// Submitting, scoring, and a team's submissions.
fn submission_routes() -> Router<Service> {
    Router::new()
        .route("/benchmarks/{b}/submissions", post(submissions::submit))
        .route("/benchmarks/{b}/score", post(submissions::score))
        .route("/submissions", get(submissions::list_submissions))
        .route("/teams/me", get(submissions::team_me))
        .route(
            "/submissions/{id}/items/{item}",
            get(submissions::submission_item),
        )
        .route(
            "/submissions/{id}",
            get(submissions::submission).patch(submissions::patch_submission),
        )
}

/// The operator's routes (an admin token).
fn admin_routes() -> Router<Service> {
    Router::new()
        .route(
            "/admin/teams",
            get(admin::admin_teams).post(admin::admin_create_team),
        )
        .route("/admin/teams/{name}/token", post(admin::admin_rotate_token))
        .route("/admin/submissions/{id}", post(admin::admin_flags))
        .route(
            "/admin/teams/{name}/tokens",
            post(admin::admin_create_token),
        )
        .route("/admin/benchmarks/{b}/promote", post(admin::admin_promote))
        .route(
            "/admin/benchmarks/{b}/phases",
            post(phases::admin_add_phase),
        )
        .route(
            "/admin/benchmarks/{b}/phases/{name}/close",
            post(phases::admin_close_phase),
        )
        .route(
            "/admin/benchmarks/{b}/phases/{name}",
            axum::routing::delete(phases::admin_remove_phase),
        )
}

/// Logs a failed response. A 503 is no error of the server's: `/readyz` answers it while the
/// demo loads, and a full disk (the other 503) is logged where it is mapped. Each poll of a
/// loading server's `/readyz` was logged at ERROR.
fn log_failure(
    class: tower_http::classify::ServerErrorsFailureClass,
    latency: std::time::Duration,
    _: &tracing::Span,
) {
    use tower_http::classify::ServerErrorsFailureClass::StatusCode as Status;
    match class {
        Status(StatusCode::SERVICE_UNAVAILABLE) => {
            tracing::debug!(latency = ?latency, "service unavailable (503)")
        }
        other => tracing::error!(classification = %other, latency = ?latency, "response failed"),
    }
}

/// Gives every request body `server.body_timeout_s` from the request's arrival, and after
/// `server.body_rate_grace_s` a minimum rate of `server.body_min_rate_bytes_s`: a client that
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
    let server = s.server();
    let timeout = std::time::Duration::from_secs(server.body_timeout_s);
    let rate = extract::MinRate {
        bytes_per_s: server.body_min_rate_bytes_s,
        grace: std::time::Duration::from_secs(server.body_rate_grace_s),
    };
    let http1 = request.version() < axum::http::Version::HTTP_2;
    let request = request.map(|body| Body::new(extract::Deadline::new(body, timeout, rate)));
    let mut response = next.run(request).await;
    // A refusal may come before the body was read (a reward token POSTing a submission): hyper
    // then closes the connection after the reply, and a client that sent its next request on
    // it saw the connection drop (`IncompleteMessage`). Saying so lets it open a new one.
    if http1 && (response.status().is_client_error() || response.status().is_server_error()) {
        response.headers_mut().insert(
            axum::http::header::CONNECTION,
            axum::http::HeaderValue::from_static("close"),
        );
    }
    response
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
    responses((status = 200, description = "The metrics: OpenMetrics text when `Accept` asks for `application/openmetrics-text`, else the Prometheus text format 0.0.4",
        content((String = "application/openmetrics-text"), (String = "text/plain")))))]
async fn metrics_text(State(s): State<Service>, headers: axum::http::HeaderMap) -> Response {
    if wants_openmetrics(&headers) {
        (
            [(
                header::CONTENT_TYPE,
                "application/openmetrics-text; version=1.0.0; charset=utf-8",
            )],
            s.telemetry().render(),
        )
            .into_response()
    } else {
        (
            [(
                header::CONTENT_TYPE,
                "text/plain; version=0.0.4; charset=utf-8",
            )],
            s.telemetry().render_prometheus(),
        )
            .into_response()
    }
}

/// Whether `Accept` prefers `application/openmetrics-text`: named with a weight above zero
/// and at least that of the text format (`text/plain`, or a wildcard). Prometheus asks for it
/// first; curl and promtool's fetchers do not.
fn wants_openmetrics(headers: &axum::http::HeaderMap) -> bool {
    let (mut openmetrics, mut text) = (0.0f64, 0.0f64);
    for range in headers
        .get_all(header::ACCEPT)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
    {
        let mut parts = range.split(';').map(str::trim);
        let kind = parts.next().unwrap_or("").to_ascii_lowercase();
        let q = parts
            .find_map(|p| p.strip_prefix("q=").and_then(|q| q.parse::<f64>().ok()))
            .unwrap_or(1.0);
        match kind.as_str() {
            "application/openmetrics-text" => openmetrics = openmetrics.max(q),
            "text/plain" | "text/*" | "*/*" => text = text.max(q),
            _ => {}
        }
    }
    openmetrics > 0.0 && openmetrics >= text
}

fn panic_response(panic: Box<dyn std::any::Any + Send + 'static>) -> Response {
    let cause = panic
        .downcast_ref::<String>()
        .map(String::as_str)
        .or_else(|| panic.downcast_ref::<&str>().copied())
        .unwrap_or("a panic");
    ApiError::Service(Error::internal(format!("panic in a handler: {cause}"))).into_response()
}

async fn not_found() -> ApiError {
    Error::NotFound("no such route".into()).into()
}

/// A known route asked with a method it does not take: 405 in the one error shape.
async fn method_not_allowed(method: axum::http::Method) -> ApiError {
    ApiError::MethodNotAllowed(format!("this route does not take {method}"))
}

#[utoipa::path(get, path = "/readyz", tag = "operations",
    responses((status = 200, description = "The database answers and a benchmark is loaded", content((String = "text/plain"))),
        (status = 503, description = "Not yet", content((String = "text/plain")))))]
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

/// A JSON body the service encoded (and keeps): served as axum's `Json` serves a value, with
/// the same `Content-Type`, without encoding it again.
pub(super) struct JsonBody(pub(super) bytes::Bytes);

impl IntoResponse for JsonBody {
    fn into_response(self) -> Response {
        (
            [(
                header::CONTENT_TYPE,
                axum::http::HeaderValue::from_static("application/json"),
            )],
            self.0,
        )
            .into_response()
    }
}

/// The benchmark of a route: its path segment (`id` or `id@version`) and `?version=`.
pub(super) fn benchmark(b: &str, params: &Params) -> Result<BenchmarkRef, Error> {
    BenchmarkRef::parse(b, params.get("version"))
}
