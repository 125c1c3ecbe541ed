//! Leaderboards over HTTP, in JSON and the text formats (`report`), comparisons, and
//! breakdowns by source, template, domain, horizon or grounding target.

use super::error::ApiResult;
use super::extract::{Params, Path};
use super::{benchmark, openapi};
use crate::domain::Split;
use crate::error::Error;
use crate::service::{BoardFilter, RunFilter, Service};
use axum::Json;
use axum::extract::State;
use axum::http::header;
use axum::response::{IntoResponse, Response};

#[utoipa::path(get, path = "/api/v1/benchmarks/{b}/leaderboard", tag = "leaderboard",
    params(("b" = String, Path), ("split" = Option<Split>, Query, description = "default eval"),
        ("domain" = Option<crate::domain::Domain>, Query), ("horizon" = Option<crate::domain::Horizon>, Query),
        ("format" = Option<String>, Query, description = "json (default), csv, md or latex"),
        ("prompt_style" = Option<String>, Query, description = "Only submissions whose model info has this prompt_style (baselines stay)"),
        ("frames_protocol" = Option<String>, Query, description = "Only this frames_protocol (baselines stay)"),
        ("reasoning_effort" = Option<String>, Query, description = "Only this reasoning_effort (baselines stay)"),
        ("base_model" = Option<String>, Query, description = "Only this base_model (baselines stay)"),
        ("version" = Option<String>, Query, description = "The benchmark version; default the current one")),
    responses((status = 200, description = "Public rows ranked by overall, with 95% CIs: JSON, or the text `format` names",
            content((crate::service::Leaderboard = "application/json"), (String = "text/csv"),
                (String = "text/markdown"), (String = "application/x-latex"))),
        (status = 400, body = openapi::ErrorBody), (status = 404, body = openapi::ErrorBody)))]
pub(super) async fn leaderboard(
    State(s): State<Service>,
    Path(b): Path<String>,
    params: Params,
) -> ApiResult<Response> {
    params.only(&[
        "split",
        "domain",
        "horizon",
        "format",
        "version",
        "prompt_style",
        "frames_protocol",
        "reasoning_effort",
        "base_model",
    ])?;
    let split = params.parse("split")?.unwrap_or(Split::Eval);
    let filter = BoardFilter {
        domain: params.parse("domain")?,
        horizon: params.parse("horizon")?,
    };
    let runs = RunFilter {
        prompt_style: params.get("prompt_style").map(str::to_string),
        frames_protocol: params.get("frames_protocol").map(str::to_string),
        reasoning_effort: params.get("reasoning_effort").map(str::to_string),
        base_model: params.get("base_model").map(str::to_string),
    };
    let board = s
        .leaderboard(&benchmark(&b, &params)?, split, filter)
        .await?;
    let board = if runs.is_empty() {
        board
    } else {
        std::sync::Arc::new(board.narrowed(&runs))
    };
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

#[utoipa::path(get, path = "/api/v1/benchmarks/{b}/breakdown", tag = "leaderboard",
    params(("b" = String, Path),
        ("by" = crate::metrics::breakdown::Facet, Query, description = "source, template, domain, horizon or grounding (2D and 3D targets apart)"),
        ("split" = Option<Split>, Query, description = "default eval"),
        ("format" = Option<String>, Query, description = "json (default) or csv (a line per row and group)"),
        ("version" = Option<String>, Query, description = "The benchmark version; default the current one")),
    responses((status = 200, description = "The leaderboard's rows with their figures per group (withheld for teams on eval) and the length of their completions",
            content((crate::service::Breakdown = "application/json"), (String = "text/csv"))),
        (status = 400, body = openapi::ErrorBody), (status = 404, body = openapi::ErrorBody)))]
pub(super) async fn breakdown(
    State(s): State<Service>,
    Path(b): Path<String>,
    params: Params,
) -> ApiResult<Response> {
    params.only(&["by", "split", "format", "version"])?;
    let Some(by) = params.parse("by")? else {
        return Err(Error::BadRequest(
            "query parameter `by` is required: source, template, domain, horizon or grounding"
                .into(),
        )
        .into());
    };
    let split = params.parse("split")?.unwrap_or(Split::Eval);
    let format = params.get("format").unwrap_or("json");
    if !matches!(format, "json" | "csv") {
        return Err(Error::BadRequest(format!(
            "query parameter `format`: `{}` is not one of `json`, `csv`",
            format.chars().take(40).collect::<String>()
        ))
        .into());
    }
    let breakdown = s.breakdown(&benchmark(&b, &params)?, split, by).await?;
    if format == "csv" {
        let text = crate::report::breakdown_csv(&breakdown);
        return Ok(([(header::CONTENT_TYPE, "text/csv; charset=utf-8")], text).into_response());
    }
    Ok(Json(&*breakdown).into_response())
}
