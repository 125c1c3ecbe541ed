//! Conversions between protobuf messages and the service's types. Messages are destructured
//! without `..`, so a new field breaks the build until it is handled here. Items, prompts,
//! traces and predictions are in `items`; the read requests in `requests`; parameters, rows,
//! scores and models here.

mod items;
mod requests;
pub(super) use items::{item_message, prediction, prompt_message};
pub(super) use requests::{BoardAsked, BreakdownAsked, ItemAsked, ItemsAsked};

use super::status::status;
use crate::domain::{CellCounts, CoordMode, ItemScore, Row};
use crate::grpc::pb;
use crate::service::{BenchmarkRef, ModelInfo};
use tonic::Status;

pub(super) fn parse<T: std::str::FromStr<Err = String>>(
    field: &str,
    value: &str,
) -> Result<T, Status> {
    value
        .parse()
        .map_err(|e| Status::invalid_argument(format!("{field}: {e}")))
}

pub(super) fn optional<T: std::str::FromStr<Err = String>>(
    field: &str,
    value: Option<String>,
) -> Result<Option<T>, Status> {
    value.map(|v| parse(field, &v)).transpose()
}

/// The benchmark of a request: `benchmark` (an id or `id@version`) and its `version` field.
pub(super) fn benchmark_ref(
    benchmark: &str,
    version: Option<&str>,
) -> Result<BenchmarkRef, Status> {
    BenchmarkRef::parse(benchmark, version).map_err(status)
}

pub(super) fn coord_mode(value: &str) -> Result<CoordMode, Status> {
    // An empty field is the message's default: none named.
    if value.is_empty() {
        Ok(crate::service::DEFAULT_COORD_MODE)
    } else {
        parse("coord_mode", value)
    }
}

pub(super) fn row_message(row: &Row) -> pb::LeaderboardRow {
    let Row {
        cells,
        tracks,
        overall,
        counts,
        graph,
    } = row;
    let crate::domain::GraphMeans {
        items,
        format,
        graph: graph_mean,
        components,
    } = graph;
    pb::LeaderboardRow {
        cells: cells.iter().map(|(c, v)| (c.to_string(), *v)).collect(),
        tracks: tracks.iter().map(|(s, v)| (s.to_string(), *v)).collect(),
        overall: *overall,
        counts: counts
            .iter()
            .map(|(c, n)| {
                let CellCounts {
                    items,
                    missing,
                    unparsed,
                } = *n;
                (
                    c.to_string(),
                    pb::CellCounts {
                        items,
                        missing,
                        unparsed,
                    },
                )
            })
            .collect(),
        graph: Some(pb::GraphMeans {
            items: *items,
            format: *format,
            graph: *graph_mean,
            components: components.iter().map(|(k, v)| (k.clone(), *v)).collect(),
        }),
    }
}

pub(super) fn components_map(score: &ItemScore) -> std::collections::HashMap<String, f64> {
    score
        .components
        .map(|c| c.applicable().map(|(k, v)| (k.to_string(), v)).collect())
        .unwrap_or_default()
}

pub(super) fn item_score_message(score: &ItemScore) -> pb::ItemScore {
    let ItemScore {
        item,
        answer,
        parsed,
        format,
        graph,
        components: _,
        reward,
    } = score;
    pb::ItemScore {
        item: item.clone(),
        answer: *answer,
        parsed: *parsed,
        format: *format,
        graph: *graph,
        components: components_map(score),
        reward: *reward,
    }
}

pub(super) fn reward_message(score: &ItemScore) -> pb::Reward {
    let pb::ItemScore {
        item,
        answer,
        parsed,
        format,
        graph,
        components,
        reward,
    } = item_score_message(score);
    pb::Reward {
        item,
        reward,
        answer,
        parsed,
        format,
        graph,
        components,
    }
}

pub(super) fn model_message(model: &ModelInfo) -> pb::ModelInfo {
    let ModelInfo {
        name,
        params,
        kind,
        url,
        description,
        prompt_style,
        prompt_version,
        frames_protocol,
        reasoning_effort,
        base_model,
        paper_url,
        code_url,
        notes,
    } = model.clone();
    pb::ModelInfo {
        name,
        params,
        kind,
        url,
        description,
        prompt_style,
        prompt_version,
        frames_protocol,
        reasoning_effort,
        base_model,
        paper_url,
        code_url,
        notes,
    }
}

pub(super) fn model_info(m: pb::ModelInfo) -> ModelInfo {
    let pb::ModelInfo {
        name,
        params,
        kind,
        url,
        description,
        prompt_style,
        prompt_version,
        frames_protocol,
        reasoning_effort,
        base_model,
        paper_url,
        code_url,
        notes,
    } = m;
    ModelInfo {
        name,
        params,
        kind,
        url,
        description,
        prompt_style,
        prompt_version,
        frames_protocol,
        reasoning_effort,
        base_model,
        paper_url,
        code_url,
        notes,
    }
}
