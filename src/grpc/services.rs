//! The four services over the shared `Service`: benchmarks and items, submissions (client
//! streaming), leaderboards, and rewards for RL trainers.

use super::pb;
use crate::domain::ItemFilter;
use crate::domain::{CellCounts, CoordMode, ItemScore, Row, Split};
use crate::error::Error;
use crate::service::{BenchmarkRef, BoardFilter, ModelInfo, Service, SubmitRequest, Submitted};
use serde_json::{Value, json};
use std::pin::Pin;
use tokio_stream::{Stream, StreamExt};
use tonic::{Request, Response, Status, Streaming};

/// The longest status message listing a refusal's details.
const MAX_STATUS_BYTES: usize = 8 * 1024;

/// A domain error as a gRPC status. Internal causes go to the log only.
pub fn status(e: Error) -> Status {
    match e {
        Error::BadRequest(m) => Status::invalid_argument(m),
        Error::Unauthenticated => {
            Status::unauthenticated("a valid `authorization: Bearer <token>` is required")
        }
        Error::Forbidden(m) => Status::permission_denied(m),
        Error::NotFound(m) => Status::not_found(m),
        Error::Conflict(m) => Status::already_exists(m),
        Error::TooLarge(m) => Status::resource_exhausted(m),
        Error::MethodNotAllowed(m) => Status::unimplemented(m),
        Error::Invalid { message, details } => {
            // A status travels in a header, and clients drop one over 16 KiB (grpcio does):
            // details are listed while they fit in 8 KiB, then counted.
            let mut text = message;
            for (i, d) in details.iter().enumerate() {
                let line = format!("{}: {}: {}", d.record, d.field, d.message);
                if text.len() + line.len() > MAX_STATUS_BYTES {
                    text.push_str(&format!("; and {} more", details.len() - i));
                    break;
                }
                text.push_str(if i == 0 { ": " } else { "; " });
                text.push_str(&line);
            }
            Status::invalid_argument(text)
        }
        Error::QuotaExceeded {
            message,
            retry_after,
        } => {
            let mut s = Status::resource_exhausted(message);
            if let Some(seconds) = retry_after
                && let Ok(v) = seconds.to_string().parse()
            {
                s.metadata_mut().insert("retry-after", v);
            }
            s
        }
        Error::Timeout(m) => Status::deadline_exceeded(m),
        Error::StorageFull(m) => Status::resource_exhausted(m),
        Error::Internal(cause) => {
            Error::log_internal(&cause);
            Status::internal("an internal error occurred; it has been logged")
        }
    }
}

/// The bearer token of a request's metadata, by the one parser HTTP uses too: a malformed
/// `authorization` entry is UNAUTHENTICATED, never read as an anonymous call.
fn bearer<T>(request: &Request<T>) -> Result<Option<String>, Status> {
    let header = request
        .metadata()
        .get("authorization")
        .map(|v| v.as_encoded_bytes());
    Ok(crate::service::bearer_token(header)
        .map_err(status)?
        .map(str::to_string))
}

fn parse<T: std::str::FromStr<Err = String>>(field: &str, value: &str) -> Result<T, Status> {
    value
        .parse()
        .map_err(|e| Status::invalid_argument(format!("{field}: {e}")))
}

fn optional<T: std::str::FromStr<Err = String>>(
    field: &str,
    value: Option<String>,
) -> Result<Option<T>, Status> {
    value.map(|v| parse(field, &v)).transpose()
}

/// The benchmark of a request: `benchmark` (an id or `id@version`) and its `version` field.
fn benchmark_ref(benchmark: &str, version: Option<&str>) -> Result<BenchmarkRef, Status> {
    BenchmarkRef::parse(benchmark, version).map_err(status)
}

fn coord_mode(value: &str) -> Result<CoordMode, Status> {
    if value.is_empty() {
        Ok(CoordMode::Norm01)
    } else {
        parse("coord_mode", value)
    }
}

// ---- conversions -------------------------------------------------------------------------

fn row_message(row: &Row) -> pb::LeaderboardRow {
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

fn components_map(score: &ItemScore) -> std::collections::HashMap<String, f64> {
    score
        .components
        .map(|c| c.applicable().map(|(k, v)| (k.to_string(), v)).collect())
        .unwrap_or_default()
}

fn item_score_message(score: &ItemScore) -> pb::ItemScore {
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

fn reward_message(score: &ItemScore) -> pb::Reward {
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

fn model_message(model: &Value) -> pb::ModelInfo {
    let m: ModelInfo = serde_json::from_value(model.clone()).unwrap_or_default();
    let ModelInfo {
        name,
        params,
        kind,
        url,
        description,
    } = m;
    pb::ModelInfo {
        name,
        params,
        kind,
        url,
        description,
    }
}

fn model_info(m: pb::ModelInfo) -> ModelInfo {
    let pb::ModelInfo {
        name,
        params,
        kind,
        url,
        description,
    } = m;
    ModelInfo {
        name,
        params,
        kind,
        url,
        description,
    }
}

fn trace_message(t: crate::domain::Trace) -> pb::Trace {
    let crate::domain::Trace { states, actions } = t;
    pb::Trace {
        states: states
            .into_iter()
            .map(|s| {
                let crate::domain::State {
                    index,
                    description,
                    nodes,
                    edges,
                } = s;
                pb::State {
                    index,
                    description,
                    nodes: nodes
                        .into_iter()
                        .map(|n| {
                            let crate::domain::Node {
                                name,
                                kind,
                                state,
                                center,
                            } = n;
                            pb::Node {
                                name,
                                kind: kind.map(|k| match k {
                                    crate::domain::NodeKind::Object => "object".into(),
                                    crate::domain::NodeKind::Part => "part".into(),
                                }),
                                state,
                                center: center.map(|c| c.to_vec()).unwrap_or_default(),
                            }
                        })
                        .collect(),
                    edges: edges
                        .into_iter()
                        .map(|e| {
                            let crate::domain::Edge {
                                source,
                                relation,
                                target,
                            } = e;
                            pb::Edge {
                                source,
                                relation,
                                target,
                            }
                        })
                        .collect(),
                }
            })
            .collect(),
        actions: actions
            .into_iter()
            .map(|a| {
                let crate::domain::Action {
                    index,
                    verb,
                    target,
                } = a;
                pb::Action {
                    index,
                    verb,
                    target,
                }
            })
            .collect(),
    }
}

/// The prompt a request asks for: a style (and a coordinate convention, norm01 by default), or
/// none. A coord_mode without a style is refused, as it would be silently ignored.
fn prompt_request(
    style: Option<String>,
    coord_mode: Option<String>,
) -> Result<Option<(crate::protocol::Style, crate::domain::CoordMode)>, Status> {
    match (style, coord_mode) {
        (None, None) => Ok(None),
        (None, Some(_)) => Err(status(Error::BadRequest(
            "coord_mode is given without prompt_style; name a style (direct, think or graph)"
                .into(),
        ))),
        (Some(style), mode) => {
            let style = style
                .parse()
                .map_err(|e: String| status(Error::BadRequest(format!("prompt_style: {e}"))))?;
            let mode = match mode {
                Some(m) => m
                    .parse()
                    .map_err(|e| status(Error::BadRequest(format!("coord_mode: {e}"))))?,
                None => crate::domain::CoordMode::Norm01,
            };
            Ok(Some((style, mode)))
        }
    }
}

/// A rendered prompt as a message.
fn prompt_message(p: crate::protocol::Prompt) -> pb::Prompt {
    let crate::protocol::Prompt {
        item: _,
        style,
        version,
        coord_mode,
        text,
        media,
    } = p;
    pb::Prompt {
        style: style.to_string(),
        version: version.to_string(),
        coord_mode: coord_mode.to_string(),
        text,
        media: media
            .into_iter()
            .map(|m| {
                let crate::protocol::MediaInput { kind, path, url } = m;
                pb::MediaInput {
                    kind: kind.to_string(),
                    path,
                    url,
                }
            })
            .collect(),
    }
}

/// An item as the API gives it (JSON) as a message.
fn item_message(v: Value) -> Result<pb::Item, Status> {
    let inherited = |k: &str| v.get(k).and_then(Value::as_str).unwrap_or("").to_string();
    let (split, domain, horizon) = (
        inherited("split"),
        inherited("domain"),
        inherited("horizon"),
    );
    let item: crate::domain::Item = serde_json::from_value(v)
        .map_err(|e| status(Error::internal(format!("a stored item: {e}"))))?;
    let crate::domain::Item {
        id,
        sample,
        setting,
        category,
        template,
        question,
        choices,
        answer,
        target,
        input,
        reference,
    } = item;
    let crate::domain::ItemInput {
        image,
        image_size,
        frames,
        goal,
    } = input;
    Ok(pb::Item {
        id,
        sample,
        split,
        setting: setting.to_string(),
        category: category.to_string(),
        domain,
        horizon,
        template,
        question,
        choices: choices.map(|c| c.to_vec()).unwrap_or_default(),
        input: Some(pb::ItemInput {
            image,
            image_size: image_size.map(|s| s.to_vec()).unwrap_or_default(),
            frames,
            goal,
        }),
        answer: answer.map(|l| l.as_char().to_string()),
        target: target.map(|t| match t {
            crate::domain::Target::Box2d { min, max } => pb::Target {
                kind: "box2d".into(),
                min: min.to_vec(),
                max: max.to_vec(),
            },
            crate::domain::Target::Box3d { min, max } => pb::Target {
                kind: "box3d".into(),
                min: min.to_vec(),
                max: max.to_vec(),
            },
        }),
        reference: reference.map(|r| {
            let crate::domain::Reference { trace, evidence } = r;
            pb::Reference {
                trace: trace.map(trace_message),
                evidence: evidence
                    .into_iter()
                    .map(|e| {
                        let crate::domain::Evidence { label, content } = e;
                        pb::Evidence { label, content }
                    })
                    .collect(),
            }
        }),
        // Filled in by the caller when the request asks for it.
        prompt: None,
    })
}

/// A prediction message as the JSON record of data.md §4 (so both transports share one reader).
fn prediction_record(p: pb::Prediction) -> Result<Value, Status> {
    let pb::Prediction { item, body } = p;
    let json_field = |field: &str, text: Option<String>| -> Result<Option<Value>, Status> {
        text.map(|t| {
            crate::json::parse_json(&t).map_err(|e| {
                Status::invalid_argument(format!(
                    "prediction `{item}`: {field}: not valid JSON: {}",
                    e.message
                ))
            })
        })
        .transpose()
    };
    Ok(match body {
        None => json!({ "item": item }),
        Some(pb::prediction::Body::Output(output)) => json!({ "item": item, "output": output }),
        Some(pb::prediction::Body::Structured(s)) => {
            let pb::StructuredPrediction {
                answer_json,
                trace_json,
                evidence_json,
            } = s;
            let mut record = serde_json::Map::new();
            record.insert("item".into(), Value::String(item.clone()));
            for (field, value) in [
                ("answer", json_field("answer_json", answer_json)?),
                ("trace", json_field("trace_json", trace_json)?),
                ("evidence", json_field("evidence_json", evidence_json)?),
            ] {
                if let Some(v) = value {
                    record.insert(field.into(), v);
                }
            }
            Value::Object(record)
        }
    })
}

// ---- services ----------------------------------------------------------------------------

/// `BenchmarkService`.
#[derive(Clone)]
pub struct Benchmarks(pub Service);

type ItemStream = Pin<Box<dyn Stream<Item = Result<pb::Item, Status>> + Send>>;

#[tonic::async_trait]
impl pb::benchmark_service_server::BenchmarkService for Benchmarks {
    async fn list_benchmarks(
        &self,
        _request: Request<pb::ListBenchmarksRequest>,
    ) -> Result<Response<pb::ListBenchmarksResponse>, Status> {
        let benchmarks = self.0.benchmarks().await.map_err(status)?;
        Ok(Response::new(pb::ListBenchmarksResponse {
            benchmarks: benchmarks
                .into_iter()
                .map(|b| {
                    let crate::service::BenchmarkSummary {
                        id,
                        name,
                        version,
                        description,
                        metrics,
                        current,
                        splits,
                    } = b;
                    pb::Benchmark {
                        id,
                        name,
                        version,
                        description,
                        metrics,
                        current,
                        splits: splits
                            .into_iter()
                            .map(|(s, n)| (s.to_string(), n))
                            .collect(),
                    }
                })
                .collect(),
        }))
    }

    type ListItemsStream = ItemStream;

    async fn list_items(
        &self,
        request: Request<pb::ListItemsRequest>,
    ) -> Result<Response<ItemStream>, Status> {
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
        } = request.into_inner();
        let benchmark = benchmark_ref(&benchmark, version.as_deref())?;
        let asked = prompt_request(prompt_style, coord_mode)?;
        let filter = ItemFilter {
            split: optional("split", split)?,
            setting: optional("setting", setting)?,
            category: optional("category", category)?,
            domain: optional("domain", domain)?,
            horizon: optional("horizon", horizon)?,
        };
        // Resolved once: the items and their prompts are of one version, whatever a promote
        // does meanwhile.
        let version = self.0.resolve(&benchmark).await.map_err(status)?;
        let items = self.0.all_items(&version, &filter).await.map_err(status)?;
        let prompts = match asked {
            Some((style, mode)) => Some(
                self.0
                    .prompts(&benchmark, &version, &items, style, mode)
                    .await
                    .map_err(status)?,
            ),
            None => None,
        };
        let mut prompts = prompts.map(Vec::into_iter);
        let messages: Vec<Result<pb::Item, Status>> = items
            .into_iter()
            .map(|v| {
                let prompt = prompts.as_mut().and_then(Iterator::next);
                item_message(v).map(|mut m| {
                    m.prompt = prompt.map(prompt_message);
                    m
                })
            })
            .collect();
        let stream = tokio_stream::iter(messages);
        Ok(Response::new(Box::pin(stream)))
    }

    async fn get_item(
        &self,
        request: Request<pb::GetItemRequest>,
    ) -> Result<Response<pb::Item>, Status> {
        let pb::GetItemRequest {
            benchmark,
            id,
            prompt_style,
            coord_mode,
            version,
        } = request.into_inner();
        let benchmark = benchmark_ref(&benchmark, version.as_deref())?;
        let asked = prompt_request(prompt_style, coord_mode)?;
        let version = self.0.resolve(&benchmark).await.map_err(status)?;
        let item = self.0.item_of(&version, &id).await.map_err(status)?;
        // The prompt is rendered from the item just read, not fetched a second time.
        let prompt = match asked {
            Some((style, mode)) => self
                .0
                .prompts(
                    &benchmark,
                    &version,
                    std::slice::from_ref(&item),
                    style,
                    mode,
                )
                .await
                .map_err(status)?
                .pop(),
            None => None,
        };
        let mut message = item_message(item)?;
        message.prompt = prompt.map(prompt_message);
        Ok(Response::new(message))
    }
}

/// `SubmissionService`.
#[derive(Clone)]
pub struct Submissions(pub Service);

#[tonic::async_trait]
impl pb::submission_service_server::SubmissionService for Submissions {
    async fn submit(
        &self,
        request: Request<Streaming<pb::SubmitRequest>>,
    ) -> Result<Response<pb::SubmitResponse>, Status> {
        let team = self
            .0
            .authenticate(bearer(&request)?.as_deref())
            .await
            .map_err(status)?;
        let mut stream = request.into_inner();
        let header = match stream.next().await {
            Some(Ok(pb::SubmitRequest {
                kind: Some(pb::submit_request::Kind::Header(h)),
            })) => h,
            Some(Err(e)) => return Err(super::metrics::undecodable_status(e)),
            _ => {
                return Err(Status::invalid_argument(
                    "the first message of Submit is the header",
                ));
            }
        };
        let pb::SubmissionHeader {
            benchmark,
            split,
            model,
            coord_mode: mode,
            public,
            idempotency_key,
            version,
        } = header;
        let benchmark = benchmark_ref(&benchmark, version.as_deref())?;
        let mut predictions = Vec::new();
        // The body limit holds for the stream's total, as for an HTTP body: refused as soon as
        // it is passed, never buffered whole.
        let limit = (self.0.config().server.body_limit_mb as usize).saturating_mul(1 << 20);
        let mut received = 0usize;
        while let Some(message) = stream.next().await {
            match message.map_err(super::metrics::undecodable_status)? {
                pb::SubmitRequest {
                    kind: Some(pb::submit_request::Kind::Prediction(p)),
                } => {
                    received = received.saturating_add(prost::Message::encoded_len(&p));
                    if received > limit {
                        return Err(Status::resource_exhausted(format!(
                            "the submission's stream is over {} MiB (server.body_limit_mb)",
                            limit >> 20
                        )));
                    }
                    predictions.push(prediction_record(p)?)
                }
                pb::SubmitRequest {
                    kind: Some(pb::submit_request::Kind::Header(_)),
                } => return Err(Status::invalid_argument("Submit takes one header, first")),
                pb::SubmitRequest { kind: None } => {}
            }
        }
        let request = SubmitRequest {
            split: parse("split", &split)?,
            model: model.map(model_info).unwrap_or_default(),
            coord_mode: coord_mode(&mode)?,
            public,
            predictions,
        };
        let reply = match self
            .0
            .submit(&team, &benchmark, request, idempotency_key.as_deref())
            .await
            .map_err(status)?
        {
            Submitted::Created(r) | Submitted::Replayed(r) => r,
        };
        Ok(Response::new(pb::SubmitResponse {
            row: Some(row_message(&reply.row)),
            id: reply.id,
            fingerprint: reply.fingerprint,
        }))
    }

    async fn get_submission(
        &self,
        request: Request<pb::GetSubmissionRequest>,
    ) -> Result<Response<pb::Submission>, Status> {
        let caller = match bearer(&request)? {
            Some(t) => Some(self.0.authenticate(Some(&t)).await.map_err(status)?),
            None => None,
        };
        let pb::GetSubmissionRequest { id } = request.into_inner();
        let view = self
            .0
            .submission(&id, caller.as_ref())
            .await
            .map_err(status)?;
        let crate::service::SubmissionView {
            id,
            benchmark,
            version,
            team,
            split,
            model,
            coord_mode,
            public,
            baseline,
            created_at,
            metrics,
            fingerprint,
            row,
            items,
        } = view;
        Ok(Response::new(pb::Submission {
            id,
            benchmark,
            version,
            team,
            split: split.to_string(),
            model: Some(model_message(&model)),
            coord_mode: coord_mode.to_string(),
            public,
            baseline,
            created_at,
            metrics,
            fingerprint,
            row: Some(row_message(&row)),
            items: items
                .unwrap_or_default()
                .iter()
                .map(item_score_message)
                .collect(),
        }))
    }
}

/// `LeaderboardService`.
#[derive(Clone)]
pub struct Leaderboards(pub Service);

#[tonic::async_trait]
impl pb::leaderboard_service_server::LeaderboardService for Leaderboards {
    async fn get_leaderboard(
        &self,
        request: Request<pb::GetLeaderboardRequest>,
    ) -> Result<Response<pb::Leaderboard>, Status> {
        let pb::GetLeaderboardRequest {
            benchmark,
            split,
            domain,
            horizon,
            version,
        } = request.into_inner();
        let benchmark = benchmark_ref(&benchmark, version.as_deref())?;
        let split: Split = optional("split", split)?.unwrap_or(Split::Eval);
        let filter = BoardFilter {
            domain: optional("domain", domain)?,
            horizon: optional("horizon", horizon)?,
        };
        let board = self
            .0
            .leaderboard(&benchmark, split, filter)
            .await
            .map_err(status)?;
        let crate::service::Leaderboard {
            benchmark,
            version,
            split,
            fingerprint,
            rows,
        } = &*board;
        Ok(Response::new(pb::Leaderboard {
            benchmark: benchmark.clone(),
            version: version.clone(),
            split: split.to_string(),
            fingerprint: fingerprint.clone(),
            rows: rows
                .iter()
                .map(|r| {
                    let crate::service::BoardRow {
                        rank,
                        submission,
                        team,
                        model,
                        baseline,
                        row,
                        ci,
                    } = r;
                    pb::RankedRow {
                        rank: *rank,
                        submission: submission.clone(),
                        team: team.clone(),
                        model: Some(model_message(model)),
                        baseline: *baseline,
                        row: Some(row_message(row)),
                        ci: ci
                            .iter()
                            .map(|(k, [low, high])| {
                                (
                                    k.clone(),
                                    pb::Interval {
                                        low: *low,
                                        high: *high,
                                    },
                                )
                            })
                            .collect(),
                    }
                })
                .collect(),
        }))
    }
}

/// `RewardService`: what a GRPO trainer calls for each group of rollouts.
#[derive(Clone)]
pub struct Rewards(pub Service);

impl Rewards {
    async fn score(
        &self,
        token: Option<&str>,
        request: pb::ScoreRequest,
    ) -> Result<pb::ScoreResponse, Status> {
        let team = self.0.authenticate_reward(token).await.map_err(status)?;
        let pb::ScoreRequest {
            benchmark,
            rollouts,
            weights,
            coord_mode: mode,
            version,
        } = request;
        let benchmark = benchmark_ref(&benchmark, Some(&version))?;
        let weights = weights.map(|w| {
            let pb::RewardWeights {
                format,
                graph,
                mc,
                grounding,
            } = w;
            crate::metrics::params::RewardWeights {
                format,
                graph,
                mc,
                grounding,
            }
        });
        let rollouts = rollouts
            .into_iter()
            .map(|r| {
                let pb::Rollout { item, completion } = r;
                (item, completion)
            })
            .collect();
        let reply = self
            .0
            .rewards(&team, &benchmark, rollouts, weights, coord_mode(&mode)?)
            .await
            .map_err(status)?;
        let crate::service::VersionUsed {
            benchmark,
            version,
            fingerprint,
        } = reply.used;
        Ok(pb::ScoreResponse {
            rewards: reply.scores.iter().map(reward_message).collect(),
            benchmark,
            version,
            fingerprint,
        })
    }
}

type ScoreStream = Pin<Box<dyn Stream<Item = Result<pb::ScoreResponse, Status>> + Send>>;

#[tonic::async_trait]
impl pb::reward_service_server::RewardService for Rewards {
    async fn score(
        &self,
        request: Request<pb::ScoreRequest>,
    ) -> Result<Response<pb::ScoreResponse>, Status> {
        let token = bearer(&request)?;
        Ok(Response::new(
            Rewards::score(self, token.as_deref(), request.into_inner()).await?,
        ))
    }

    type ScoreStreamStream = ScoreStream;

    async fn score_stream(
        &self,
        request: Request<Streaming<pb::ScoreRequest>>,
    ) -> Result<Response<ScoreStream>, Status> {
        let token = bearer(&request)?;
        let this = self.clone();
        let mut input = request.into_inner();
        let (tx, rx) = tokio::sync::mpsc::channel(16);
        tokio::spawn(async move {
            while let Some(message) = input.next().await {
                let reply = match message {
                    Ok(req) => this.score(token.as_deref(), req).await,
                    Err(e) => Err(super::metrics::undecodable_status(e)),
                };
                let failed = reply.is_err();
                if tx.send(reply).await.is_err() || failed {
                    break;
                }
            }
        });
        Ok(Response::new(Box::pin(
            tokio_stream::wrappers::ReceiverStream::new(rx),
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_error_has_its_code_and_internal_causes_stay_in_the_log() {
        let cases = [
            (Error::BadRequest("x".into()), tonic::Code::InvalidArgument),
            (Error::Unauthenticated, tonic::Code::Unauthenticated),
            (Error::Forbidden("x".into()), tonic::Code::PermissionDenied),
            (Error::NotFound("x".into()), tonic::Code::NotFound),
            (Error::Conflict("x".into()), tonic::Code::AlreadyExists),
            (Error::TooLarge("x".into()), tonic::Code::ResourceExhausted),
            (
                Error::MethodNotAllowed("x".into()),
                tonic::Code::Unimplemented,
            ),
            (Error::invalid("x", vec![]), tonic::Code::InvalidArgument),
            (
                Error::QuotaExceeded {
                    message: "x".into(),
                    retry_after: Some(60),
                },
                tonic::Code::ResourceExhausted,
            ),
            (Error::Timeout("x".into()), tonic::Code::DeadlineExceeded),
            (
                Error::StorageFull("x".into()),
                tonic::Code::ResourceExhausted,
            ),
            (
                Error::Internal("disk full at /secret".into()),
                tonic::Code::Internal,
            ),
        ];
        for (e, code) in cases {
            let s = status(e);
            assert_eq!(s.code(), code);
            assert!(!s.message().contains("secret"), "{}", s.message());
        }
    }
}
