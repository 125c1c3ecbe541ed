//! Operations (docs/operations.md): an online backup taken while the server takes submissions
//! holds every acknowledged one and passes its integrity check; a read-only replica serves that
//! copy (leaderboards, rewards over gRPC) and refuses every change; gRPC calls are counted in
//! `/metrics` by method and code.

use chronograph_testkit as common;

use chronograph::grpc::pb;
use common::{TestServer, conformance, read_jsonl, spawn_server, submission_body};
use serde_json::json;
use std::path::Path;
use std::process::Command;
use tonic::Code;

/// An empty configuration file beside `db`: the built-in defaults, whatever the working folder.
fn defaults(db: &Path) -> std::path::PathBuf {
    let path = db.with_file_name("defaults.toml");
    std::fs::write(&path, "").unwrap();
    path
}

fn with_db(db: &Path, media: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_chronograph"));
    c.env("CHRONOGRAPH__DATABASE__PATH", db)
        .env("CHRONOGRAPH__MEDIA__ROOT", media)
        .env("CHRONOGRAPH__SERVER__HTTP_ADDR", "127.0.0.1:0")
        .env("CHRONOGRAPH__SERVER__GRPC_ADDR", "127.0.0.1:0")
        .env("CHRONOGRAPH__LOG__LEVEL", "warn")
        .env("CHRONOGRAPH__DEMO__LOAD", "false")
        .arg("--config")
        .arg(defaults(db));
    c
}

fn authorized<T>(message: T, token: &str) -> tonic::Request<T> {
    let mut r = tonic::Request::new(message);
    r.metadata_mut()
        .insert("authorization", format!("Bearer {token}").parse().unwrap());
    r
}

fn rollouts() -> Vec<pb::Rollout> {
    read_jsonl(&conformance("case-101").join("predictions-rl.jsonl"))
        .into_iter()
        .filter_map(|p| {
            Some(pb::Rollout {
                item: p["item"].as_str()?.to_string(),
                completion: p.get("output")?.as_str()?.to_string(),
            })
        })
        .take(64)
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn backup_under_load_then_a_read_only_replica_serves_it() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 2, |c| {
        c.quotas.eval_per_day = 1000;
        c.quotas.eval_total = 1000;
    })
    .await;
    if s.on_postgres() {
        // A PostgreSQL database is backed up with its own tools; tests/postgres.rs checks that
        // `backup` says so.
        return;
    }
    let db = Path::new(&s.config.database.path).to_path_buf();
    let media = Path::new(&s.config.media.root).to_path_buf();

    // Submissions keep arriving while the backup runs.
    let submitting = {
        let base = s.base.clone();
        let token = s.tokens[0].clone();
        tokio::spawn(async move {
            let client = reqwest::Client::new();
            let mut ids = Vec::new();
            for i in 0..6 {
                let body = submission_body("case-101", "eval", true, &format!("model-{i}"));
                let r = client
                    .post(format!("{base}/api/v1/benchmarks/cgtest/submissions"))
                    .bearer_auth(&token)
                    .json(&body)
                    .send()
                    .await
                    .unwrap();
                assert_eq!(r.status().as_u16(), 201);
                let v: serde_json::Value = r.json().await.unwrap();
                ids.push(v["id"].as_str().unwrap().to_string());
            }
            ids
        })
    };
    tokio::time::sleep(std::time::Duration::from_millis(300)).await;
    let copy = s.dir.path().join("backup.db");
    let out = with_db(&db, &media)
        .args(["backup", "--out"])
        .arg(&copy)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("integrity ok"));
    // The copy is checked alone and read-only: nothing is left beside it.
    let beside: Vec<_> = std::fs::read_dir(s.dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("backup.db") && n != "backup.db")
        .collect();
    assert!(beside.is_empty(), "left beside the backup: {beside:?}");
    let acknowledged = submitting.await.unwrap();
    // A second backup to the same file is refused, and the first stays as it was.
    let size = std::fs::metadata(&copy).unwrap().len();
    let again = with_db(&db, &media)
        .args(["backup", "--out"])
        .arg(&copy)
        .output()
        .unwrap();
    assert_eq!(again.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&again.stderr).contains("already exists"));
    assert_eq!(std::fs::metadata(&copy).unwrap().len(), size);

    // A fresh backup after the load holds every acknowledged submission.
    let full = s.dir.path().join("full.db");
    let out = with_db(&db, &media)
        .args(["backup", "--out"])
        .arg(&full)
        .output()
        .unwrap();
    assert!(out.status.success());

    // The replica: read-only, on the full copy.
    let mut replica = with_db(&full, &media);
    replica.env("CHRONOGRAPH__SERVER__READ_ONLY", "true");
    let (mut child, http, grpc) = spawn_server(replica);
    let client = reqwest::Client::new();
    for id in &acknowledged {
        let r = client
            .get(format!("{http}/api/v1/submissions/{id}"))
            .send()
            .await
            .unwrap();
        assert_eq!(r.status().as_u16(), 200, "submission {id} in the copy");
    }
    let board: serde_json::Value = client
        .get(format!("{http}/api/v1/benchmarks/cgtest/leaderboard"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(board["rows"].as_array().unwrap().len(), acknowledged.len());

    // Changes are refused with 403 naming the replica, over HTTP and gRPC.
    let r = client
        .post(format!("{http}/api/v1/benchmarks/cgtest/submissions"))
        .bearer_auth(&s.tokens[1])
        .json(&submission_body("case-101", "eval", true, "late"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 403);
    let body: serde_json::Value = r.json().await.unwrap();
    assert!(
        body["error"]["message"]
            .as_str()
            .unwrap()
            .contains("read-only replica"),
        "{body}"
    );
    let r = client
        .patch(format!("{http}/api/v1/submissions/{}", acknowledged[0]))
        .bearer_auth(&s.tokens[0])
        .json(&json!({"public": false}))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 403);

    // Rewards are served from the copy.
    let mut rewards = pb::reward_service_client::RewardServiceClient::connect(grpc.clone())
        .await
        .unwrap();
    let rollouts = rollouts();
    let coord_mode = std::fs::read_to_string(conformance("case-101").join("coord_mode"))
        .unwrap()
        .trim()
        .to_string();
    let reply = rewards
        .score(authorized(
            pb::ScoreRequest {
                benchmark: "cgtest".into(),
                rollouts: rollouts.clone(),
                weights: None,
                coord_mode: coord_mode.clone(),
                version: Default::default(),
            },
            &s.tokens[1],
        ))
        .await
        .unwrap()
        .into_inner();
    assert_eq!(reply.rewards.len(), rollouts.len());
    let mut submissions =
        pb::submission_service_client::SubmissionServiceClient::connect(grpc.clone())
            .await
            .unwrap();
    let header = pb::SubmitRequest {
        kind: Some(pb::submit_request::Kind::Header(pb::SubmissionHeader {
            benchmark: "cgtest".into(),
            split: "eval".into(),
            model: Some(pb::ModelInfo {
                name: "late".into(),
                ..Default::default()
            }),
            coord_mode: coord_mode.clone(),
            public: true,
            idempotency_key: None,
            version: None,
        })),
    };
    let refused = submissions
        .submit(authorized(tokio_stream::iter(vec![header]), &s.tokens[1]))
        .await
        .unwrap_err();
    assert_eq!(refused.code(), Code::PermissionDenied, "{refused:?}");
    // An unknown benchmark is counted under its own code.
    let missing = rewards
        .score(authorized(
            pb::ScoreRequest {
                benchmark: "nope".into(),
                rollouts: rollouts[..1].to_vec(),
                weights: None,
                coord_mode,
                version: Default::default(),
            },
            &s.tokens[1],
        ))
        .await
        .unwrap_err();
    assert_eq!(missing.code(), Code::NotFound);

    // gRPC calls by method and code.
    let metrics = client
        .get(format!("{http}/metrics"))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    for needle in [
        "chronograph_grpc_requests_total{method=\"/chronograph.v1.RewardService/Score\",code=\"OK\"} 1",
        "chronograph_grpc_requests_total{method=\"/chronograph.v1.RewardService/Score\",code=\"NOT_FOUND\"} 1",
        "chronograph_grpc_requests_total{method=\"/chronograph.v1.SubmissionService/Submit\",code=\"PERMISSION_DENIED\"} 1",
        "chronograph_grpc_request_duration_seconds_count{method=\"/chronograph.v1.RewardService/Score\"} 2",
    ] {
        assert!(metrics.contains(needle), "{needle} not in\n{metrics}");
    }
    child.kill().unwrap();
    child.wait().unwrap();

    // The writer, which kept serving through both backups, has every acknowledged submission
    // and an intact file.
    for id in &acknowledged {
        let (code, _) = s.get(&format!("/api/v1/submissions/{id}")).await;
        assert_eq!(code, 200, "submission {id} on the writer");
    }
    let check = s.service.store().integrity_check().await.unwrap();
    assert_eq!(check, "ok");
    s.stop().await;
}
