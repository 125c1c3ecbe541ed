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

/// The leaderboard's text formats: `?format=` on the JSON route, and a route of its own each
/// (`leaderboard.csv`, `.md`, `.tex`) whose one 200 body is that text, which a generated
/// client reads as text (openapi-python-client parses an operation's first content type).
#[derive(Clone, Copy)]
enum BoardText {
    Csv,
    Markdown,
    Latex,
}

impl BoardText {
    fn render(self, board: &crate::service::Leaderboard) -> String {
        match self {
            BoardText::Csv => crate::report::board_csv(board),
            BoardText::Markdown => crate::report::board_markdown(board),
            BoardText::Latex => crate::report::board_latex(board),
        }
    }

    /// The content type of the route of its own (LaTeX as `text/x-tex`, which generators read
    /// as text) and of `?format=` (LaTeX as `application/x-latex`, as before).
    fn content_type(self, own_route: bool) -> &'static str {
        match self {
            BoardText::Csv => "text/csv; charset=utf-8",
            BoardText::Markdown => "text/markdown; charset=utf-8",
            BoardText::Latex if own_route => "text/x-tex; charset=utf-8",
            BoardText::Latex => "application/x-latex; charset=utf-8",
        }
    }
}

/// The query parameters of every leaderboard route, `format` aside.
const BOARD_PARAMS: [&str; 8] = [
    "split",
    "domain",
    "horizon",
    "version",
    "prompt_style",
    "frames_protocol",
    "reasoning_effort",
    "base_model",
];

/// The board the query asks for: split, filters, run conditions and version.
async fn board_of(
    s: &Service,
    b: &str,
    params: &Params,
) -> ApiResult<std::sync::Arc<crate::service::Leaderboard>> {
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
    let board = s.leaderboard(&benchmark(b, params)?, split, filter).await?;
    Ok(if runs.is_empty() {
        board
    } else {
        std::sync::Arc::new(board.narrowed(&runs))
    })
}

#[utoipa::path(get, path = "/api/v1/benchmarks/{b}/leaderboard", tag = "leaderboard",
    params(("b" = String, Path), ("split" = Option<Split>, Query, description = "default eval"),
        ("domain" = Option<crate::domain::Domain>, Query), ("horizon" = Option<crate::domain::Horizon>, Query),
        ("format" = Option<String>, Query, description = "json (default), csv, md or latex. A generated client reads the text formats from the operations of their own, `leaderboard.csv`, `leaderboard.md` and `leaderboard.tex`: the same bytes"),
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
    let mut allowed = BOARD_PARAMS.to_vec();
    allowed.push("format");
    params.only(&allowed)?;
    let text = match params.get("format").unwrap_or("json") {
        "json" => None,
        "csv" => Some(BoardText::Csv),
        "md" => Some(BoardText::Markdown),
        "latex" => Some(BoardText::Latex),
        other => {
            return Err(Error::BadRequest(format!(
                "query parameter `format`: `{}` is not one of `json`, `csv`, `md`, `latex`",
                other.chars().take(40).collect::<String>()
            ))
            .into());
        }
    };
    let board = board_of(&s, &b, &params).await?;
    let Some(text) = text else {
        return Ok(Json(&*board).into_response());
    };
    Ok((
        [(header::CONTENT_TYPE, text.content_type(false))],
        text.render(&board),
    )
        .into_response())
}

/// One text form of the board, on its own route.
async fn board_text(s: Service, b: String, params: Params, text: BoardText) -> ApiResult<Response> {
    params.only(&BOARD_PARAMS)?;
    let board = board_of(&s, &b, &params).await?;
    Ok((
        [(header::CONTENT_TYPE, text.content_type(true))],
        text.render(&board),
    )
        .into_response())
}

#[utoipa::path(get, path = "/api/v1/benchmarks/{b}/leaderboard.csv", tag = "leaderboard",
    params(("b" = String, Path), ("split" = Option<Split>, Query, description = "default eval"),
        ("domain" = Option<crate::domain::Domain>, Query), ("horizon" = Option<crate::domain::Horizon>, Query),
        ("prompt_style" = Option<String>, Query), ("frames_protocol" = Option<String>, Query),
        ("reasoning_effort" = Option<String>, Query), ("base_model" = Option<String>, Query),
        ("version" = Option<String>, Query, description = "The benchmark version; default the current one")),
    responses((status = 200, description = "The leaderboard as CSV: the bytes of `leaderboard?format=csv`", content((String = "text/csv"))),
        (status = 400, body = openapi::ErrorBody), (status = 404, body = openapi::ErrorBody)))]
pub(super) async fn leaderboard_csv(
    State(s): State<Service>,
    Path(b): Path<String>,
    params: Params,
) -> ApiResult<Response> {
    board_text(s, b, params, BoardText::Csv).await
}

#[utoipa::path(get, path = "/api/v1/benchmarks/{b}/leaderboard.md", tag = "leaderboard",
    params(("b" = String, Path), ("split" = Option<Split>, Query, description = "default eval"),
        ("domain" = Option<crate::domain::Domain>, Query), ("horizon" = Option<crate::domain::Horizon>, Query),
        ("prompt_style" = Option<String>, Query), ("frames_protocol" = Option<String>, Query),
        ("reasoning_effort" = Option<String>, Query), ("base_model" = Option<String>, Query),
        ("version" = Option<String>, Query, description = "The benchmark version; default the current one")),
    responses((status = 200, description = "The leaderboard as a Markdown table: the bytes of `leaderboard?format=md`", content((String = "text/markdown"))),
        (status = 400, body = openapi::ErrorBody), (status = 404, body = openapi::ErrorBody)))]
pub(super) async fn leaderboard_md(
    State(s): State<Service>,
    Path(b): Path<String>,
    params: Params,
) -> ApiResult<Response> {
    board_text(s, b, params, BoardText::Markdown).await
}

#[utoipa::path(get, path = "/api/v1/benchmarks/{b}/leaderboard.tex", tag = "leaderboard",
    params(("b" = String, Path), ("split" = Option<Split>, Query, description = "default eval"),
        ("domain" = Option<crate::domain::Domain>, Query), ("horizon" = Option<crate::domain::Horizon>, Query),
        ("prompt_style" = Option<String>, Query), ("frames_protocol" = Option<String>, Query),
        ("reasoning_effort" = Option<String>, Query), ("base_model" = Option<String>, Query),
        ("version" = Option<String>, Query, description = "The benchmark version; default the current one")),
    responses((status = 200, description = "The leaderboard as a LaTeX table: the bytes of `leaderboard?format=latex`, as text/x-tex", content((String = "text/x-tex"))),
        (status = 400, body = openapi::ErrorBody), (status = 404, body = openapi::ErrorBody)))]
pub(super) async fn leaderboard_tex(
    State(s): State<Service>,
    Path(b): Path<String>,
    params: Params,
) -> ApiResult<Response> {
    board_text(s, b, params, BoardText::Latex).await
}

#[utoipa::path(get, path = "/api/v1/benchmarks/{b}/compare", tag = "leaderboard",
    params(("b" = String, Path), ("a" = String, Query), ("b" = String, Query),
        ("version" = Option<String>, Query, description = "The benchmark version; default the current one")),
    responses((status = 200, description = "Per-figure deltas and paired-bootstrap p-values (on eval, the significance mark alone)", body = crate::service::Comparison),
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
        ("format" = Option<String>, Query, description = "json (default) or csv (a line per row and group). A generated client reads the CSV from the operation of its own, `breakdown.csv`: the same bytes"),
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
    let format = params.get("format").unwrap_or("json");
    if !matches!(format, "json" | "csv") {
        return Err(Error::BadRequest(format!(
            "query parameter `format`: `{}` is not one of `json`, `csv`",
            format.chars().take(40).collect::<String>()
        ))
        .into());
    }
    let breakdown = breakdown_of(&s, &b, &params).await?;
    if format == "csv" {
        let text = crate::report::breakdown_csv(&breakdown);
        return Ok(([(header::CONTENT_TYPE, "text/csv; charset=utf-8")], text).into_response());
    }
    Ok(Json(&*breakdown).into_response())
}

#[utoipa::path(get, path = "/api/v1/benchmarks/{b}/breakdown.csv", tag = "leaderboard",
    params(("b" = String, Path),
        ("by" = crate::metrics::breakdown::Facet, Query, description = "source, template, domain, horizon or grounding (2D and 3D targets apart)"),
        ("split" = Option<Split>, Query, description = "default eval"),
        ("version" = Option<String>, Query, description = "The benchmark version; default the current one")),
    responses((status = 200, description = "The breakdown as CSV: the bytes of `breakdown?format=csv`", content((String = "text/csv"))),
        (status = 400, body = openapi::ErrorBody), (status = 404, body = openapi::ErrorBody)))]
pub(super) async fn breakdown_csv(
    State(s): State<Service>,
    Path(b): Path<String>,
    params: Params,
) -> ApiResult<Response> {
    params.only(&["by", "split", "version"])?;
    let breakdown = breakdown_of(&s, &b, &params).await?;
    let text = crate::report::breakdown_csv(&breakdown);
    Ok(([(header::CONTENT_TYPE, "text/csv; charset=utf-8")], text).into_response())
}

/// The breakdown the query asks for: its facet (required), split and version.
async fn breakdown_of(
    s: &Service,
    b: &str,
    params: &Params,
) -> ApiResult<std::sync::Arc<crate::service::Breakdown>> {
    let Some(by) = params.parse("by")? else {
        return Err(Error::BadRequest(
            "query parameter `by` is required: source, template, domain, horizon or grounding"
                .into(),
        )
        .into());
    };
    let split = params.parse("split")?.unwrap_or(Split::Eval);
    Ok(s.breakdown(&benchmark(b, params)?, split, by).await?)
}
