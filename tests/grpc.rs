//! The gRPC API with a real tonic client against the server on port 0: health and reflection,
//! every RPC and its status codes, and the contracts: the same predictions over HTTP and gRPC
//! give identical rows, and RewardService rewards equal the scorer's per-item rewards.

use chronograph_testkit as common;

use chronograph::grpc::pb;
use common::{TestServer, conformance, read_jsonl, submission_body};
use pb::benchmark_service_client::BenchmarkServiceClient;
use pb::leaderboard_service_client::LeaderboardServiceClient;
use pb::reward_service_client::RewardServiceClient;
use pb::submission_service_client::SubmissionServiceClient;
use serde_json::Value;
use tonic::Code;
use tonic::metadata::MetadataValue;
use tonic::transport::Channel;

async fn channel(s: &TestServer) -> Channel {
    Channel::from_shared(s.grpc.clone())
        .unwrap()
        .connect()
        .await
        .unwrap()
}

fn authorized<T>(message: T, token: &str) -> tonic::Request<T> {
    let mut r = tonic::Request::new(message);
    r.metadata_mut().insert(
        "authorization",
        MetadataValue::try_from(format!("Bearer {token}")).unwrap(),
    );
    r
}

async fn case101() -> TestServer {
    TestServer::start(&[conformance("case-101").join("bundle")], 2, |_| {}).await
}

/// A prediction record (docs/data.md § Predictions) as a message.
fn prediction(record: &Value) -> pb::Prediction {
    let item = record["item"].as_str().unwrap().to_string();
    let body = if let Some(output) = record.get("output").and_then(Value::as_str) {
        Some(pb::prediction::Body::Output(output.to_string()))
    } else {
        let field = |k: &str| record.get(k).map(|v| v.to_string());
        Some(pb::prediction::Body::Structured(pb::StructuredPrediction {
            answer_json: field("answer"),
            trace_json: field("trace"),
            evidence_json: field("evidence"),
        }))
    };
    pb::Prediction { item, body }
}

fn submit_stream(split: &str, public: bool, records: &[Value]) -> Vec<pb::SubmitRequest> {
    let coord_mode = std::fs::read_to_string(conformance("case-101").join("coord_mode")).unwrap();
    let mut messages = vec![pb::SubmitRequest {
        kind: Some(pb::submit_request::Kind::Header(pb::SubmissionHeader {
            benchmark: "cgtest".into(),
            split: split.into(),
            model: Some(pb::ModelInfo {
                name: "grpc model".into(),
                ..Default::default()
            }),
            coord_mode: coord_mode.trim().into(),
            public,
            idempotency_key: None,
            version: None,
        })),
    }];
    messages.extend(records.iter().map(|r| pb::SubmitRequest {
        kind: Some(pb::submit_request::Kind::Prediction(prediction(r))),
    }));
    messages
}

fn row_json(row: &pb::LeaderboardRow) -> Value {
    let graph = row.graph.clone().unwrap_or_default();
    let mut g = serde_json::Map::new();
    g.insert("items".into(), graph.items.into());
    if let Some(f) = graph.format {
        g.insert("format".into(), f.into());
    }
    if let Some(v) = graph.graph {
        g.insert("graph".into(), v.into());
    }
    for (k, v) in graph.components {
        g.insert(k, v.into());
    }
    serde_json::json!({
        "cells": row.cells,
        "tracks": row.tracks,
        "overall": row.overall,
        "counts": row.counts.iter().map(|(k, c)| (k.clone(), serde_json::json!({"items": c.items, "missing": c.missing, "unparsed": c.unparsed}))).collect::<serde_json::Map<_, _>>(),
        "graph": g,
    })
}

#[tokio::test]
async fn health_and_reflection_list_every_service() {
    let s = case101().await;
    let ch = channel(&s).await;
    let mut health = tonic_health::pb::health_client::HealthClient::new(ch.clone());
    for service in [
        "",
        "chronograph.v1.RewardService",
        "chronograph.v1.BenchmarkService",
    ] {
        let r = health
            .check(tonic_health::pb::HealthCheckRequest {
                service: service.into(),
            })
            .await
            .unwrap()
            .into_inner();
        assert_eq!(
            r.status,
            tonic_health::pb::health_check_response::ServingStatus::Serving as i32,
            "{service}"
        );
    }
    use tonic_reflection::pb::v1::{
        ServerReflectionRequest, server_reflection_client::ServerReflectionClient,
        server_reflection_request::MessageRequest, server_reflection_response::MessageResponse,
    };
    let mut reflection = ServerReflectionClient::new(ch);
    let request = ServerReflectionRequest {
        host: String::new(),
        message_request: Some(MessageRequest::ListServices(String::new())),
    };
    let mut replies = reflection
        .server_reflection_info(tokio_stream::iter([request]))
        .await
        .unwrap()
        .into_inner();
    let reply = replies.message().await.unwrap().unwrap();
    let Some(MessageResponse::ListServicesResponse(list)) = reply.message_response else {
        panic!("no service list: {reply:?}")
    };
    let names: Vec<String> = list.service.into_iter().map(|s| s.name).collect();
    for name in [
        "chronograph.v1.BenchmarkService",
        "chronograph.v1.SubmissionService",
        "chronograph.v1.LeaderboardService",
        "chronograph.v1.RewardService",
        "grpc.health.v1.Health",
    ] {
        assert!(names.iter().any(|n| n == name), "{name} not in {names:?}");
    }
    s.stop().await;
}

#[tokio::test]
async fn benchmarks_and_items_without_eval_truth() {
    let s = case101().await;
    let mut client = BenchmarkServiceClient::new(channel(&s).await);
    let list = client
        .list_benchmarks(pb::ListBenchmarksRequest {})
        .await
        .unwrap()
        .into_inner();
    assert_eq!(list.benchmarks[0].id, "cgtest");
    assert_eq!(list.benchmarks[0].splits["eval"], 180);

    let mut stream = client
        .list_items(pb::ListItemsRequest {
            benchmark: "cgtest".into(),
            split: Some("eval".into()),
            ..Default::default()
        })
        .await
        .unwrap()
        .into_inner();
    let mut n = 0;
    while let Some(item) = stream.message().await.unwrap() {
        assert!(
            item.answer.is_none() && item.target.is_none() && item.reference.is_none(),
            "{item:?}"
        );
        n += 1;
    }
    assert_eq!(n, 180);
    let mut sft = client
        .list_items(pb::ListItemsRequest {
            benchmark: "cgtest".into(),
            split: Some("sft".into()),
            ..Default::default()
        })
        .await
        .unwrap()
        .into_inner();
    let first = sft.message().await.unwrap().unwrap();
    assert!(first.answer.is_some() || first.target.is_some());
    let one = client
        .get_item(pb::GetItemRequest {
            benchmark: "cgtest".into(),
            id: first.id.clone(),
            ..Default::default()
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(one, first);

    let missing = client
        .get_item(pb::GetItemRequest {
            benchmark: "cgtest".into(),
            id: "nope".into(),
            ..Default::default()
        })
        .await
        .unwrap_err();
    assert_eq!(missing.code(), Code::NotFound);
    let bad = client
        .list_items(pb::ListItemsRequest {
            benchmark: "cgtest".into(),
            split: Some("test".into()),
            ..Default::default()
        })
        .await
        .unwrap_err();
    assert_eq!(bad.code(), Code::InvalidArgument);
    s.stop().await;
}

#[tokio::test]
async fn submit_streams_score_and_match_http() {
    let s = case101().await;
    let (a, b) = (s.tokens[0].clone(), s.tokens[1].clone());
    let records = read_jsonl(&conformance("case-101").join("predictions.jsonl"));
    let mut client = SubmissionServiceClient::new(channel(&s).await);

    let denied = client
        .submit(tokio_stream::iter(submit_stream("eval", true, &records)))
        .await
        .unwrap_err();
    assert_eq!(denied.code(), Code::Unauthenticated);

    let reply = client
        .submit(authorized(
            tokio_stream::iter(submit_stream("eval", true, &records)),
            &a,
        ))
        .await
        .unwrap()
        .into_inner();
    // The same predictions over HTTP give the identical row.
    let (status, _, http) = s
        .post(
            "/api/v1/benchmarks/cgtest/submissions",
            Some(&b),
            &submission_body("case-101", "eval", true, "m"),
        )
        .await;
    assert_eq!(status, 201);
    let grpc_row = row_json(reply.row.as_ref().unwrap());
    let diffs = common::differences("row", &http["row"], &grpc_row);
    assert!(diffs.is_empty(), "{diffs:?}");

    let view = client
        .get_submission(pb::GetSubmissionRequest {
            id: reply.id.clone(),
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(view.team, "team-0");
    assert!(view.items.is_empty(), "no per-item scores for eval");
    let missing = client
        .get_submission(pb::GetSubmissionRequest {
            id: "sub_nope".into(),
        })
        .await
        .unwrap_err();
    assert_eq!(missing.code(), Code::NotFound);

    // Bad input: an unknown item, a stream without header.
    let mut bad = records.clone();
    bad.push(serde_json::json!({"item": "no-such-item", "answer": "A"}));
    let invalid = client
        .submit(authorized(
            tokio_stream::iter(submit_stream("eval", true, &bad)),
            &a,
        ))
        .await
        .unwrap_err();
    assert_eq!(invalid.code(), Code::InvalidArgument);
    assert!(
        invalid.message().contains("no-such-item"),
        "{}",
        invalid.message()
    );
    // The refusal names the record and field as google.rpc.BadRequest too, which gRPC
    // clients read without parsing the message.
    use tonic_types::StatusExt;
    let violations = invalid
        .get_details_bad_request()
        .expect("a BadRequest detail")
        .field_violations;
    assert!(
        violations
            .iter()
            .any(|v| v.field == "no-such-item.item" && v.description.contains("not an item")),
        "{violations:?}"
    );
    let headless = vec![pb::SubmitRequest {
        kind: Some(pb::submit_request::Kind::Prediction(prediction(
            &records[0],
        ))),
    }];
    let e = client
        .submit(authorized(tokio_stream::iter(headless), &a))
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::InvalidArgument);

    let mut board = LeaderboardServiceClient::new(channel(&s).await);
    let lb = board
        .get_leaderboard(pb::GetLeaderboardRequest {
            benchmark: "cgtest".into(),
            ..Default::default()
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(lb.rows.len(), 2);
    assert!(lb.rows[0].ci.contains_key("overall"));
    s.stop().await;
}

#[tokio::test]
async fn quotas_are_resource_exhausted() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |c| {
        c.quotas.eval_per_day = 1
    })
    .await;
    let records = read_jsonl(&conformance("case-101").join("predictions.jsonl"));
    let mut client = SubmissionServiceClient::new(channel(&s).await);
    let token = s.tokens[0].clone();
    client
        .submit(authorized(
            tokio_stream::iter(submit_stream("eval", true, &records)),
            &token,
        ))
        .await
        .unwrap();
    let e = client
        .submit(authorized(
            tokio_stream::iter(submit_stream("eval", true, &records)),
            &token,
        ))
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::ResourceExhausted);
    let seconds: u64 = e
        .metadata()
        .get("retry-after")
        .unwrap()
        .to_str()
        .unwrap()
        .parse()
        .unwrap();
    use tonic_types::StatusExt;
    let retry = e.get_details_retry_info().expect("a RetryInfo detail");
    assert_eq!(retry.retry_delay.map(|d| d.as_secs()), Some(seconds));
    s.stop().await;
}

/// The rl predictions of case-101 that are raw completions, with their expected scores.
fn rl_rollouts() -> Vec<(pb::Rollout, Value)> {
    let expected: Vec<Value> = read_jsonl(&conformance("case-101").join("expected-rl.jsonl"));
    read_jsonl(&conformance("case-101").join("predictions-rl.jsonl"))
        .into_iter()
        .filter_map(|p| {
            let completion = p.get("output")?.as_str()?.to_string();
            let item = p["item"].as_str().unwrap().to_string();
            let e = expected
                .iter()
                .find(|e| e["item"] == item.as_str())?
                .clone();
            Some((pb::Rollout { item, completion }, e))
        })
        .collect()
}

#[tokio::test]
async fn rewards_equal_the_scorers_in_request_order() {
    let s = case101().await;
    let token = s.tokens[0].clone();
    let mut client = RewardServiceClient::new(channel(&s).await);
    let mut rollouts = rl_rollouts();
    assert!(rollouts.len() > 20);
    rollouts.reverse();
    let coord_mode = std::fs::read_to_string(conformance("case-101").join("coord_mode"))
        .unwrap()
        .trim()
        .to_string();
    let request = pb::ScoreRequest {
        benchmark: "cgtest".into(),
        rollouts: rollouts.iter().map(|(r, _)| r.clone()).collect(),
        weights: None,
        coord_mode: coord_mode.clone(),
        version: Default::default(),
    };
    let reply = client
        .score(authorized(request.clone(), &token))
        .await
        .unwrap()
        .into_inner();
    assert_eq!(reply.rewards.len(), rollouts.len());
    for (got, (rollout, expected)) in reply.rewards.iter().zip(&rollouts) {
        assert_eq!(got.item, rollout.item, "request order");
        assert!(
            (got.reward - expected["reward"].as_f64().unwrap()).abs() < 1e-9,
            "{got:?} vs {expected}"
        );
        assert!((got.answer - expected["answer"].as_f64().unwrap()).abs() < 1e-9);
        assert_eq!(got.parsed, expected["parsed"].as_bool().unwrap());
        assert_eq!(got.format.is_some(), !expected["format"].is_null());
        if let Some(components) = expected["components"].as_object() {
            for (k, v) in components {
                match v.as_f64() {
                    Some(v) => assert!((got.components[k] - v).abs() < 1e-9, "{k}"),
                    None => assert!(!got.components.contains_key(k), "{k} does not apply"),
                }
            }
        }
    }

    // Weights per request.
    let mut weighted = request.clone();
    weighted.weights = Some(pb::RewardWeights {
        format: 0.0,
        graph: 0.0,
        mc: 1.0,
        grounding: 1.0,
    });
    let answer_only = client
        .score(authorized(weighted, &token))
        .await
        .unwrap()
        .into_inner();
    for r in &answer_only.rewards {
        assert!((r.reward - r.answer).abs() < 1e-12);
    }

    // Errors: no token, an eval item, an unknown item (named), bad weights.
    assert_eq!(
        client.score(request.clone()).await.unwrap_err().code(),
        Code::Unauthenticated
    );
    let eval_item = read_jsonl(&conformance("case-101").join("predictions.jsonl"))[0]["item"]
        .as_str()
        .unwrap()
        .to_string();
    let mut eval = request.clone();
    eval.rollouts.push(pb::Rollout {
        item: eval_item,
        completion: "A".into(),
    });
    assert_eq!(
        client
            .score(authorized(eval, &token))
            .await
            .unwrap_err()
            .code(),
        Code::PermissionDenied
    );
    let mut unknown = request.clone();
    unknown.rollouts.push(pb::Rollout {
        item: "no-such-item".into(),
        completion: "A".into(),
    });
    let e = client.score(authorized(unknown, &token)).await.unwrap_err();
    assert_eq!(e.code(), Code::NotFound);
    assert!(e.message().contains("no-such-item"));
    let mut bad = request.clone();
    bad.weights = Some(pb::RewardWeights {
        format: -1.0,
        graph: 0.0,
        mc: 1.0,
        grounding: 1.0,
    });
    assert_eq!(
        client
            .score(authorized(bad, &token))
            .await
            .unwrap_err()
            .code(),
        Code::InvalidArgument
    );

    // ScoreStream: one response per request, in order.
    let first = pb::ScoreRequest {
        rollouts: request.rollouts[..3].to_vec(),
        ..request.clone()
    };
    let second = pb::ScoreRequest {
        rollouts: request.rollouts[3..8].to_vec(),
        ..request.clone()
    };
    let mut replies = client
        .score_stream(authorized(tokio_stream::iter([first, second]), &token))
        .await
        .unwrap()
        .into_inner();
    let r1 = replies.message().await.unwrap().unwrap();
    let r2 = replies.message().await.unwrap().unwrap();
    assert_eq!((r1.rewards.len(), r2.rewards.len()), (3, 5));
    assert_eq!(r1.rewards, reply.rewards[..3].to_vec());
    assert!(replies.message().await.unwrap().is_none());
    s.stop().await;
}

#[tokio::test]
async fn openrlhf_get_reward_gives_the_reward_service_rewards() {
    let s = case101().await;
    let token = s.tokens[0].clone();
    let rollouts = rl_rollouts();
    let prompt = "<|user|>Which part should be acted on next?<|assistant|>";
    let body = serde_json::json!({
        "query": rollouts.iter().map(|(r, _)| format!("{prompt}{}", r.completion)).collect::<Vec<_>>(),
        "prompts": rollouts.iter().map(|_| prompt).collect::<Vec<_>>(),
        // Both label forms: `item` and `benchmark/item`.
        "labels": rollouts.iter().enumerate().map(|(i, (r, _))| if i % 2 == 0 { r.item.clone() } else { format!("cgtest/{}", r.item) }).collect::<Vec<_>>(),
    });
    // No headers: the token in the URL, as OpenRLHF sends it.
    let (status, _, reply) = s
        .post(&format!("/get_reward?token={token}"), None, &body)
        .await;
    assert_eq!(status, 200, "{reply}");
    let mut client = RewardServiceClient::new(channel(&s).await);
    let coord_mode = std::fs::read_to_string(conformance("case-101").join("coord_mode"))
        .unwrap()
        .trim()
        .to_string();
    let grpc = client
        .score(authorized(
            pb::ScoreRequest {
                benchmark: "cgtest".into(),
                rollouts: rollouts.iter().map(|(r, _)| r.clone()).collect(),
                weights: None,
                coord_mode,
                version: Default::default(),
            },
            &token,
        ))
        .await
        .unwrap()
        .into_inner();
    let rewards = reply["rewards"].as_array().unwrap();
    assert_eq!(rewards.len(), grpc.rewards.len());
    for ((http, g), (r, e)) in rewards.iter().zip(&grpc.rewards).zip(&rollouts) {
        assert_eq!(
            http.as_f64().unwrap(),
            g.reward,
            "{} expected {} grpc {:?} completion {:?}",
            r.item,
            e,
            g,
            &r.completion[r.completion.len().saturating_sub(80)..]
        );
    }
    assert_eq!(reply["scores"], reply["rewards"]);
    for key in ["answer", "format", "graph", "node_f1", "motion"] {
        assert_eq!(
            reply["extra_logs"][key].as_array().unwrap().len(),
            rewards.len(),
            "{key}"
        );
    }
    assert_eq!(s.post("/get_reward", None, &body).await.0, 401);
    assert_eq!(
        s.post(
            &format!("/get_reward?token={token}"),
            None,
            &serde_json::json!({"query": ["x"], "labels": []})
        )
        .await
        .0,
        422
    );
    s.stop().await;
}

/// A retried Idempotency-Key is answered with the first submission over gRPC as over HTTP, and
/// says so: `idempotent-replayed: true` in the response metadata (HTTP: the header with a 200).
/// The records arrive as typed messages, and the replay still matches: the key's hash covers
/// the same canonical records whichever transport carried them.
#[tokio::test]
async fn a_replayed_key_is_told_in_the_metadata() {
    let s = case101().await;
    let records = read_jsonl(&conformance("case-101").join("predictions.jsonl"));
    let mut client = SubmissionServiceClient::new(channel(&s).await);
    let keyed = || {
        let mut messages = submit_stream("eval", false, &records);
        if let Some(pb::SubmitRequest {
            kind: Some(pb::submit_request::Kind::Header(h)),
        }) = messages.first_mut()
        {
            h.idempotency_key = Some("grpc-retry-1".into());
        }
        messages
    };
    let first = client
        .submit(authorized(tokio_stream::iter(keyed()), &s.tokens[0]))
        .await
        .unwrap();
    assert!(first.metadata().get("idempotent-replayed").is_none());
    let again = client
        .submit(authorized(tokio_stream::iter(keyed()), &s.tokens[0]))
        .await
        .unwrap();
    assert_eq!(again.metadata().get("idempotent-replayed").unwrap(), "true");
    assert_eq!(again.get_ref().id, first.get_ref().id);
    s.stop().await;
}
