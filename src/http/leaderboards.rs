//! Leaderboards over HTTP, in JSON and the text formats (`report`), comparisons, and
//! breakdowns by source, template, domain, horizon or grounding target.

use super::error::ApiResult;
use super::extract::{Params, Path, Query};
use super::{JsonBody, benchmark, openapi};
use crate::error::Error;
use crate::service::{BoardQuery, BreakdownQuery, Service, from_text};
use axum::Json;
use axum::extract::State;
use axum::http::header;
use axum::response::{IntoResponse, Response};
use serde::Deserialize;
use utoipa::IntoParams;
use utoipa::openapi::path::{Parameter, ParameterIn};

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

    /// Its word in `?format=`, which names its body among the service's kept ones.
    fn form(self) -> &'static str {
        match self {
            BoardText::Csv => "csv",
            BoardText::Markdown => "md",
            BoardText::Latex => "latex",
        }
    }

    /// The board's body in this form, written once per board generation by the service.
    async fn body(self, s: &Service, b: &str, query: &BoardQuery) -> ApiResult<bytes::Bytes> {
        let render = |board: &crate::service::Leaderboard| Ok(self.render(board).into());
        Ok(
            s.board_body(&query.benchmark(b)?, query, self.form(), render)
                .await?,
        )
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

/// `?format=` of the leaderboard route: JSON, or one of the text formats.
struct BoardShape(Option<BoardText>);

impl std::str::FromStr for BoardShape {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        Ok(BoardShape(match s {
            "json" => None,
            "csv" => Some(BoardText::Csv),
            "md" => Some(BoardText::Markdown),
            "latex" => Some(BoardText::Latex),
            other => {
                return Err(format!(
                    "`{}` is not one of `json`, `csv`, `md`, `latex`",
                    other.chars().take(40).collect::<String>()
                ));
            }
        }))
    }
}

/// The format parameter of the leaderboard route.
#[derive(Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
struct BoardFormat {
    /// json (default), csv, md or latex. A generated client reads the text formats from the operations of their own, `leaderboard.csv`, `leaderboard.md` and `leaderboard.tex`: the same bytes
    #[serde(default, deserialize_with = "from_text")]
    #[param(value_type = Option<String>)]
    format: Option<BoardShape>,
}

/// The query of the leaderboard route: the board's, then its format (the route lists them in
/// that order in its errors).
#[derive(Deserialize)]
pub(super) struct BoardPage {
    #[serde(flatten)]
    board: BoardQuery,
    #[serde(flatten)]
    format: BoardFormat,
}

impl IntoParams for BoardPage {
    fn into_params(parameter_in: impl Fn() -> Option<ParameterIn>) -> Vec<Parameter> {
        let mut params = BoardQuery::into_params(&parameter_in);
        params.extend(BoardFormat::into_params(parameter_in));
        params
    }
}

#[utoipa::path(get, path = "/api/v1/benchmarks/{b}/leaderboard", tag = "leaderboard",
    params(("b" = String, Path), BoardPage),
    responses((status = 200, description = "Public rows ranked by overall, with 95% CIs: JSON, or the text `format` names",
            content((crate::service::Leaderboard = "application/json"), (String = "text/csv"),
                (String = "text/markdown"), (String = "application/x-latex"))),
        (status = 400, body = openapi::ErrorBody), (status = 404, body = openapi::ErrorBody)))]
pub(super) async fn leaderboard(
    State(s): State<Service>,
    Path(b): Path<String>,
    Query(query): Query<BoardPage>,
) -> ApiResult<Response> {
    let Some(BoardShape(Some(text))) = query.format.format else {
        let benchmark = query.board.benchmark(&b)?;
        let json = |board: &crate::service::Leaderboard| {
            serde_json::to_vec(board)
                .map(bytes::Bytes::from)
                .map_err(|e| Error::internal(format!("encoding a leaderboard: {e}")))
        };
        let body = s.board_body(&benchmark, &query.board, "json", json).await?;
        return Ok(JsonBody(body).into_response());
    };
    let body = text.body(&s, &b, &query.board).await?;
    Ok(([(header::CONTENT_TYPE, text.content_type(false))], body).into_response())
}

/// One text form of the board, on its own route.
async fn board_text(
    s: Service,
    b: String,
    query: BoardQuery,
    text: BoardText,
) -> ApiResult<Response> {
    let body = text.body(&s, &b, &query).await?;
    Ok(([(header::CONTENT_TYPE, text.content_type(true))], body).into_response())
}

#[utoipa::path(get, path = "/api/v1/benchmarks/{b}/leaderboard.csv", tag = "leaderboard",
    params(("b" = String, Path), BoardQuery),
    responses((status = 200, description = "The leaderboard as CSV: the bytes of `leaderboard?format=csv`", content((String = "text/csv"))),
        (status = 400, body = openapi::ErrorBody), (status = 404, body = openapi::ErrorBody)))]
pub(super) async fn leaderboard_csv(
    State(s): State<Service>,
    Path(b): Path<String>,
    Query(query): Query<BoardQuery>,
) -> ApiResult<Response> {
    board_text(s, b, query, BoardText::Csv).await
}

#[utoipa::path(get, path = "/api/v1/benchmarks/{b}/leaderboard.md", tag = "leaderboard",
    params(("b" = String, Path), BoardQuery),
    responses((status = 200, description = "The leaderboard as a Markdown table: the bytes of `leaderboard?format=md`", content((String = "text/markdown"))),
        (status = 400, body = openapi::ErrorBody), (status = 404, body = openapi::ErrorBody)))]
pub(super) async fn leaderboard_md(
    State(s): State<Service>,
    Path(b): Path<String>,
    Query(query): Query<BoardQuery>,
) -> ApiResult<Response> {
    board_text(s, b, query, BoardText::Markdown).await
}

#[utoipa::path(get, path = "/api/v1/benchmarks/{b}/leaderboard.tex", tag = "leaderboard",
    params(("b" = String, Path), BoardQuery),
    responses((status = 200, description = "The leaderboard as a LaTeX table: the bytes of `leaderboard?format=latex`, as text/x-tex", content((String = "text/x-tex"))),
        (status = 400, body = openapi::ErrorBody), (status = 404, body = openapi::ErrorBody)))]
pub(super) async fn leaderboard_tex(
    State(s): State<Service>,
    Path(b): Path<String>,
    Query(query): Query<BoardQuery>,
) -> ApiResult<Response> {
    board_text(s, b, query, BoardText::Latex).await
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

/// `?format=` of the breakdown route: JSON, or CSV when true.
struct BreakdownShape(bool);

impl std::str::FromStr for BreakdownShape {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "json" => Ok(BreakdownShape(false)),
            "csv" => Ok(BreakdownShape(true)),
            other => Err(format!(
                "`{}` is not one of `json`, `csv`",
                other.chars().take(40).collect::<String>()
            )),
        }
    }
}

/// The format parameter of the breakdown route.
#[derive(Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
struct BreakdownFormat {
    /// json (default) or csv (a line per row and group). A generated client reads the CSV from the operation of its own, `breakdown.csv`: the same bytes
    #[serde(default, deserialize_with = "from_text")]
    #[param(value_type = Option<String>)]
    format: Option<BreakdownShape>,
}

/// The query of the breakdown route: the breakdown's, its format before the version (the
/// route lists them in that order in its errors).
#[derive(Deserialize)]
pub(super) struct BreakdownPage {
    #[serde(flatten)]
    breakdown: BreakdownQuery,
    #[serde(flatten)]
    format: BreakdownFormat,
}

impl IntoParams for BreakdownPage {
    fn into_params(parameter_in: impl Fn() -> Option<ParameterIn>) -> Vec<Parameter> {
        let mut params = BreakdownQuery::into_params(&parameter_in);
        let at = params
            .iter()
            .position(|p| p.name == "version")
            .unwrap_or(params.len());
        for (i, p) in BreakdownFormat::into_params(parameter_in)
            .into_iter()
            .enumerate()
        {
            params.insert(at + i, p);
        }
        params
    }
}

#[utoipa::path(get, path = "/api/v1/benchmarks/{b}/breakdown", tag = "leaderboard",
    params(("b" = String, Path), BreakdownPage),
    responses((status = 200, description = "The leaderboard's rows with their figures per group (withheld for teams on eval) and the length of their completions",
            content((crate::service::Breakdown = "application/json"), (String = "text/csv"))),
        (status = 400, body = openapi::ErrorBody), (status = 404, body = openapi::ErrorBody)))]
pub(super) async fn breakdown(
    State(s): State<Service>,
    Path(b): Path<String>,
    Query(query): Query<BreakdownPage>,
) -> ApiResult<Response> {
    let asked = &query.breakdown;
    let breakdown = s.breakdown(&asked.benchmark(&b)?, asked).await?;
    if let Some(BreakdownShape(true)) = query.format.format {
        let text = crate::report::breakdown_csv(&breakdown);
        return Ok(([(header::CONTENT_TYPE, "text/csv; charset=utf-8")], text).into_response());
    }
    Ok(Json(&*breakdown).into_response())
}

#[utoipa::path(get, path = "/api/v1/benchmarks/{b}/breakdown.csv", tag = "leaderboard",
    params(("b" = String, Path), BreakdownQuery),
    responses((status = 200, description = "The breakdown as CSV: the bytes of `breakdown?format=csv`", content((String = "text/csv"))),
        (status = 400, body = openapi::ErrorBody), (status = 404, body = openapi::ErrorBody)))]
pub(super) async fn breakdown_csv(
    State(s): State<Service>,
    Path(b): Path<String>,
    Query(query): Query<BreakdownQuery>,
) -> ApiResult<Response> {
    let breakdown = s.breakdown(&query.benchmark(&b)?, &query).await?;
    let text = crate::report::breakdown_csv(&breakdown);
    Ok(([(header::CONTENT_TYPE, "text/csv; charset=utf-8")], text).into_response())
}
