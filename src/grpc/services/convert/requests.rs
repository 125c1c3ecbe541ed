//! The read requests of the gRPC API as the service's request types (`service::ItemQuery`,
//! `PromptQuery`, `BoardQuery`, `BreakdownQuery`), so that both transports hand the service
//! the same values and its defaults apply to both. Each message is destructured without `..`:
//! a new field does not build until it is read here. A field is checked in the order of the
//! message (the benchmark first), and a bad one is refused as it always was.

use super::{benchmark_ref, optional, parse, status};
use crate::error::Error;
use crate::grpc::pb;
use crate::service::{BenchmarkRef, BoardQuery, BreakdownQuery, ItemQuery, PromptQuery};
use tonic::Status;

/// A request for items (every one a filter passes, or one by id), with or without their
/// prompts.
pub(in crate::grpc::services) struct ItemsAsked {
    pub benchmark: BenchmarkRef,
    pub items: ItemQuery,
    /// The prompt each item is sent with; none when the request names no style.
    pub prompt: Option<PromptQuery>,
}

impl TryFrom<pb::ListItemsRequest> for ItemsAsked {
    type Error = Status;

    fn try_from(request: pb::ListItemsRequest) -> Result<Self, Status> {
        let pb::ListItemsRequest {
            benchmark,
            split,
            setting,
            category,
            domain,
            horizon,
            prompt_style,
            coord_mode,
            version,
        } = request;
        let benchmark = benchmark_ref(&benchmark, version.as_deref())?;
        let prompt = prompt_query(prompt_style, coord_mode, version.clone())?;
        let items = ItemQuery {
            split: optional("split", split)?,
            setting: optional("setting", setting)?,
            category: optional("category", category)?,
            domain: optional("domain", domain)?,
            horizon: optional("horizon", horizon)?,
            // The stream sends every item: no page.
            cursor: None,
            limit: None,
            version,
        };
        Ok(ItemsAsked {
            benchmark,
            items,
            prompt,
        })
    }
}

/// A request for one item, with or without its prompt.
pub(in crate::grpc::services) struct ItemAsked {
    pub benchmark: BenchmarkRef,
    pub id: String,
    pub prompt: Option<PromptQuery>,
}

impl TryFrom<pb::GetItemRequest> for ItemAsked {
    type Error = Status;

    fn try_from(request: pb::GetItemRequest) -> Result<Self, Status> {
        let pb::GetItemRequest {
            benchmark,
            id,
            prompt_style,
            coord_mode,
            version,
        } = request;
        let benchmark = benchmark_ref(&benchmark, version.as_deref())?;
        let prompt = prompt_query(prompt_style, coord_mode, version)?;
        Ok(ItemAsked {
            benchmark,
            id,
            prompt,
        })
    }
}

/// The prompt a request asks for: a style (and a coordinate convention, the service's default
/// when none is named), or none. A coord_mode without a style is refused, as it would be
/// silently ignored.
fn prompt_query(
    style: Option<String>,
    coord_mode: Option<String>,
    version: Option<String>,
) -> Result<Option<PromptQuery>, Status> {
    match (style, coord_mode) {
        (None, None) => Ok(None),
        (None, Some(_)) => Err(status(Error::BadRequest(
            "coord_mode is given without prompt_style; name a style (direct, think, graph or blind)"
                .into(),
        ))),
        (Some(style), mode) => {
            let style = style
                .parse()
                .map_err(|e: String| status(Error::BadRequest(format!("prompt_style: {e}"))))?;
            let coord_mode = mode
                .map(|m| m.parse())
                .transpose()
                .map_err(|e: String| status(Error::BadRequest(format!("coord_mode: {e}"))))?;
            Ok(Some(PromptQuery {
                style: Some(style),
                coord_mode,
                version,
            }))
        }
    }
}

/// A leaderboard request: the message has no run filters, so every row is ranked.
pub(in crate::grpc::services) struct BoardAsked {
    pub benchmark: BenchmarkRef,
    pub board: BoardQuery,
}

impl TryFrom<pb::GetLeaderboardRequest> for BoardAsked {
    type Error = Status;

    fn try_from(request: pb::GetLeaderboardRequest) -> Result<Self, Status> {
        let pb::GetLeaderboardRequest {
            benchmark,
            split,
            domain,
            horizon,
            version,
        } = request;
        let benchmark = benchmark_ref(&benchmark, version.as_deref())?;
        let board = BoardQuery {
            split: optional("split", split)?,
            domain: optional("domain", domain)?,
            horizon: optional("horizon", horizon)?,
            version,
            ..BoardQuery::default()
        };
        Ok(BoardAsked { benchmark, board })
    }
}

/// A breakdown request; its facet is required.
pub(in crate::grpc::services) struct BreakdownAsked {
    pub benchmark: BenchmarkRef,
    pub breakdown: BreakdownQuery,
}

impl TryFrom<pb::GetBreakdownRequest> for BreakdownAsked {
    type Error = Status;

    fn try_from(request: pb::GetBreakdownRequest) -> Result<Self, Status> {
        let pb::GetBreakdownRequest {
            benchmark,
            by,
            split,
            version,
        } = request;
        let benchmark = benchmark_ref(&benchmark, version.as_deref())?;
        // An empty `by` is the message's default: absent, refused in gRPC's words.
        if by.is_empty() {
            return Err(Status::invalid_argument(
                "by is required: source, template, domain, horizon or grounding",
            ));
        }
        let breakdown = BreakdownQuery {
            by: Some(parse("by", &by)?),
            split: optional("split", split)?,
            version,
        };
        Ok(BreakdownAsked {
            benchmark,
            breakdown,
        })
    }
}
