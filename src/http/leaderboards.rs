//! Leaderboards over HTTP, in JSON and the text formats (`report`), and comparisons.

use super::error::ApiResult;
use super::extract::{Params, Path};
use super::{benchmark, openapi};
use crate::domain::Split;
use crate::error::Error;
use crate::service::{BoardFilter, Service};
use axum::Json;
use axum::extract::State;
use axum::http::header;
use axum::response::{IntoResponse, Response};

#[utoipa::path(get, path = "/api/v1/benchmarks/{b}/leaderboard", tag = "leaderboard",
    params(("b" = String, Path), ("split" = Option<Split>, Query, description = "default eval"),
        ("domain" = Option<crate::domain::Domain>, Query), ("horizon" = Option<crate::domain::Horizon>, Query),
        ("format" = Option<String>, Query, description = "json (default), csv, md or latex"),
        ("version" = Option<String>, Query, description = "The benchmark version; default the current one")),
    responses((status = 200, description = "Public rows ranked by overall, with 95% CIs", body = crate::service::Leaderboard),
        (status = 400, body = openapi::ErrorBody), (status = 404, body = openapi::ErrorBody)))]
pub(super) async fn leaderboard(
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
pub(super) async fn compare(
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
