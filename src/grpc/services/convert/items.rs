//! Items, their prompts and traces, and predictions: the messages of the benchmark's own
//! content, built from and into the service's typed values without JSON in between.

use super::status;
use crate::grpc::pb;
use serde_json::Value;
use tonic::Status;

pub(in crate::grpc::services) fn trace_message(t: crate::domain::Trace) -> pb::Trace {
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

/// A rendered prompt as a message.
pub(in crate::grpc::services) fn prompt_message(p: crate::protocol::Prompt) -> pb::Prompt {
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

/// An item as the API shows it, as a message.
pub(in crate::grpc::services) fn item_message(
    v: &crate::service::ItemView,
) -> Result<pb::Item, Status> {
    let (split, domain, horizon) = (
        v.text("split").to_string(),
        v.text("domain").to_string(),
        v.text("horizon").to_string(),
    );
    let item = v.item().map_err(status)?;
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

/// A prediction message as a typed prediction: its JSON fields (`answer_json`, ...) read by the
/// reader bundles and predictions files use, so that both transports accept the same records.
pub(in crate::grpc::services) fn prediction(
    p: pb::Prediction,
) -> Result<crate::domain::Prediction, Status> {
    use crate::domain::{Prediction, PredictionBody};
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
    let body = match body {
        None => PredictionBody::Structured {
            answer: None,
            trace: None,
            evidence: None,
        },
        Some(pb::prediction::Body::Output(output)) => PredictionBody::Output { output },
        Some(pb::prediction::Body::Structured(s)) => {
            let pb::StructuredPrediction {
                answer_json,
                trace_json,
                evidence_json,
            } = s;
            PredictionBody::Structured {
                answer: json_field("answer_json", answer_json)?,
                trace: json_field("trace_json", trace_json)?,
                evidence: json_field("evidence_json", evidence_json)?,
            }
        }
    };
    Ok(Prediction { item, body })
}
