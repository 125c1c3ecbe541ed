//! Hardening (docs/security.md), class by class, as an attacker or a careless operator would try
//! it. Data loss: two imports of one bundle at once, an import killed with -9, an import beside
//! a busy server, a bundle whose media is a link to somewhere else; none may lose or leak a file.
//! Hostile and careless input: metric labels clients choose, huge model metadata, reward
//! weights that overflow, prediction records with misspelt keys, and `compare` as a probe of
//! other teams' private submissions.

mod common;

use chronograph::grpc::pb;
use common::{TestServer, command, conformance, import_with_teams, start_server, submission_body};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::Output;

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// The demo bundle (6,449 frames: copying them takes long enough to overlap) written into `dir`.
fn demo_bundle(dir: &Path) -> PathBuf {
    let out = dir.join("demo");
    let done = command(dir)
        .args(["demo", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(done.status.success(), "{}", text(&done.stderr));
    out
}

/// Every media file the database names, and whether it is on disk.
fn media_on_disk(dir: &Path) -> (usize, usize) {
    let out = std::process::Command::new("python3")
        .arg("-c")
        .arg(
            "import sqlite3,sys; print('\\n'.join(r[0] for r in \
             sqlite3.connect(sys.argv[1]).execute('SELECT stored_as FROM media')))",
        )
        .arg(dir.join("cg.db"))
        .output()
        .unwrap();
    let names: Vec<String> = text(&out.stdout)
        .lines()
        .filter(|l| !l.is_empty())
        .map(str::to_string)
        .collect();
    let present = names
        .iter()
        .filter(|n| dir.join("media").join(n).is_file())
        .count();
    (names.len(), present)
}

/// Every file under the media root that is not a lock file.
fn files_under(root: &Path) -> usize {
    let mut n = 0;
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let t = e.file_type().unwrap();
            if t.is_dir() {
                stack.push(e.path());
            } else {
                n += 1;
            }
        }
    }
    n
}

/// case-101's bundle copied into `dir/name` as benchmark `id` version `version`.
fn case_bundle(dir: &Path, name: &str, id: &str, version: &str) -> PathBuf {
    let source = conformance("case-101").join("bundle");
    let copy = dir.join(name);
    std::fs::create_dir_all(&copy).unwrap();
    for f in ["samples.jsonl", "items.jsonl"] {
        std::fs::copy(source.join(f), copy.join(f)).unwrap();
    }
    let mut info: Value =
        serde_json::from_str(&std::fs::read_to_string(source.join("benchmark.json")).unwrap())
            .unwrap();
    info["id"] = json!(id);
    info["version"] = json!(version);
    std::fs::write(copy.join("benchmark.json"), info.to_string()).unwrap();
    copy
}

/// The header of a gRPC sft submission to `cgtest` of a model.
fn sft_header(model: &str) -> pb::SubmitRequest {
    pb::SubmitRequest {
        kind: Some(pb::submit_request::Kind::Header(pb::SubmissionHeader {
            benchmark: "cgtest".into(),
            split: "sft".into(),
            model: Some(pb::ModelInfo {
                name: model.into(),
                ..Default::default()
            }),
            coord_mode: String::new(),
            public: false,
            idempotency_key: None,
            version: None,
        })),
    }
}

#[test]
fn two_imports_of_one_bundle_at_once_lose_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let bundle = demo_bundle(dir.path());
    let spawn = || {
        command(dir.path())
            .arg("import")
            .arg(&bundle)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (spawn(), spawn());
    let outputs: Vec<Output> = [a, b]
        .into_iter()
        .map(|c| c.wait_with_output().unwrap())
        .collect();
    let won = outputs.iter().filter(|o| o.status.success()).count();
    assert_eq!(won, 1, "exactly one import stores the version");
    let lost = outputs.iter().find(|o| !o.status.success()).unwrap();
    let message = text(&lost.stderr);
    assert_eq!(lost.status.code(), Some(1), "{message}");
    assert!(message.contains("imported already"), "{message}");
    assert!(!message.contains("locked"), "{message}");
    let (named, present) = media_on_disk(dir.path());
    assert_eq!(named, 6449);
    assert_eq!(
        present, named,
        "the loser removed none of the winner's files"
    );
    assert_eq!(
        files_under(&dir.path().join("media")),
        named,
        "the loser left none of its own copies behind"
    );
}

#[test]
fn an_import_killed_with_minus_9_leaves_nothing_the_next_start_keeps() {
    let dir = tempfile::tempdir().unwrap();
    let bundle = demo_bundle(dir.path());
    // Something imported first, which the sweep must leave alone.
    import_with_teams(dir.path(), "case-101", 0);
    let mut child = command(dir.path())
        .arg("import")
        .arg(&bundle)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let media = dir.path().join("media");
    // Kill it while it copies: once some frames are on disk.
    let started = std::time::Instant::now();
    while files_under(&media) < 200 {
        assert!(
            started.elapsed().as_secs() < 120,
            "the import copied nothing"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(
        files_under(&media) > 0,
        "the killed import left its copies (for now)"
    );
    // The next start sweeps what nothing refers to.
    let (mut server, base) = start_server(dir.path());
    let started = std::time::Instant::now();
    while files_under(&media) > 0 {
        assert!(
            started.elapsed().as_secs() < 30,
            "{} files left behind",
            files_under(&media)
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let status = reqwest::blocking_get(&format!("{base}/api/v1/benchmarks/cgtest/items"));
    assert_eq!(status, 200, "what was imported before is still served");
    server.kill().unwrap();
    server.wait().unwrap();
    // And the bundle imports cleanly afterwards.
    let out = command(dir.path())
        .arg("import")
        .arg(&bundle)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out.stderr));
    let (named, present) = media_on_disk(dir.path());
    assert_eq!((named, present), (6449, 6449));
}

#[test]
fn an_import_beside_a_busy_server_waits_its_turn() {
    let dir = tempfile::tempdir().unwrap();
    let tokens = import_with_teams(dir.path(), "case-101", 2);
    let (mut server, base) = start_server(dir.path());
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let writers: Vec<_> = tokens
        .iter()
        .map(|token| {
            let (base, token, stop) = (base.clone(), token.clone(), stop.clone());
            std::thread::spawn(move || {
                let body = common::submission_body("case-101", "sft", false, "busy");
                let client = reqwest::blocking_client();
                let mut stored = 0;
                while !stop.load(std::sync::atomic::Ordering::SeqCst) {
                    let status = reqwest::blocking_post(&client, &base, &token, &body);
                    assert_eq!(status, 201, "a submission failed beside the imports");
                    stored += 1;
                }
                stored
            })
        })
        .collect();
    for k in 0..5 {
        let copy = case_bundle(dir.path(), &format!("v{k}"), "cgtest", &format!("2.{k}"));
        let out = command(dir.path())
            .arg("import")
            .arg(&copy)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "import {k} beside the busy server: {}",
            text(&out.stderr)
        );
    }
    stop.store(true, std::sync::atomic::Ordering::SeqCst);
    let stored: usize = writers.into_iter().map(|w| w.join().unwrap()).sum();
    assert!(stored > 0, "the server took submissions meanwhile");
    server.kill().unwrap();
    server.wait().unwrap();
}

#[cfg(unix)]
#[test]
fn a_bundle_whose_media_is_a_link_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let secret = dir.path().join("elsewhere");
    std::fs::create_dir_all(secret.join("frames")).unwrap();
    std::fs::write(secret.join("frames/0001.png"), b"not yours").unwrap();
    let bundle = dir.path().join("linked");
    std::fs::create_dir_all(&bundle).unwrap();
    let source = conformance("case-101").join("bundle");
    for f in ["benchmark.json", "samples.jsonl", "items.jsonl"] {
        std::fs::copy(source.join(f), bundle.join(f)).unwrap();
    }
    std::os::unix::fs::symlink(&secret, bundle.join("media")).unwrap();
    let out = command(dir.path())
        .arg("import")
        .arg(&bundle)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    assert!(
        text(&out.stderr).contains("symbolic link"),
        "{}",
        text(&out.stderr)
    );
    assert_eq!(
        files_under(&dir.path().join("media")),
        0,
        "nothing was copied"
    );
}

/// Blocking HTTP for the threads above, on reqwest's async client and a small runtime.
mod reqwest {
    pub use ::reqwest::Client;

    fn runtime() -> tokio::runtime::Runtime {
        tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap()
    }

    pub fn blocking_client() -> (Client, tokio::runtime::Runtime) {
        (Client::new(), runtime())
    }

    pub fn blocking_get(url: &str) -> u16 {
        let rt = runtime();
        rt.block_on(async {
            Client::new()
                .get(url)
                .send()
                .await
                .unwrap()
                .status()
                .as_u16()
        })
    }

    pub fn blocking_post(
        client: &(Client, tokio::runtime::Runtime),
        base: &str,
        token: &str,
        body: &serde_json::Value,
    ) -> u16 {
        let (c, rt) = client;
        rt.block_on(async {
            c.post(format!("{base}/api/v1/benchmarks/cgtest/submissions"))
                .bearer_auth(token)
                .json(body)
                .send()
                .await
                .unwrap()
                .status()
                .as_u16()
        })
    }
}

fn authorized<T>(message: T, token: &str) -> tonic::Request<T> {
    let mut r = tonic::Request::new(message);
    r.metadata_mut()
        .insert("authorization", format!("Bearer {token}").parse().unwrap());
    r
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn metric_labels_stay_bounded_whatever_clients_send() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 0, |_| {}).await;
    for i in 0..40 {
        let method = ::reqwest::Method::from_bytes(format!("JUNK{i}").as_bytes()).unwrap();
        s.client
            .request(method, s.url("/api/v1/benchmarks"))
            .send()
            .await
            .unwrap();
    }
    let channel = tonic::transport::Channel::from_shared(s.grpc.clone())
        .unwrap()
        .connect()
        .await
        .unwrap();
    for i in 0..40 {
        let mut grpc = tonic::client::Grpc::new(channel.clone());
        grpc.ready().await.unwrap();
        let path: axum::http::uri::PathAndQuery =
            format!("/junk.Service{i}/Call{i}").parse().unwrap();
        let codec =
            tonic_prost::ProstCodec::<pb::ListBenchmarksRequest, pb::ListBenchmarksResponse>::default();
        let answer = grpc
            .unary(
                tonic::Request::new(pb::ListBenchmarksRequest {}),
                path,
                codec,
            )
            .await;
        assert_eq!(answer.unwrap_err().code(), tonic::Code::Unimplemented);
    }
    let text = s
        .client
        .get(s.url("/metrics"))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert!(
        !text.contains("JUNK") && !text.contains("junk."),
        "client-chosen labels"
    );
    assert!(
        text.contains("method=\"other\""),
        "unknown methods are counted as `other`"
    );
    let series = text.lines().filter(|l| !l.starts_with('#')).count();
    assert!(series < 400, "{series} series after 80 junk requests");
    s.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn careless_and_hostile_submissions_are_refused_at_no_cost() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 2, |_| {}).await;
    let path = "/api/v1/benchmarks/cgtest/submissions";
    let token = s.tokens[0].clone();

    // A misspelt key is a 422 naming record and field, with a hint, and spends no quota.
    let mut body = submission_body("case-101", "eval", true, "typo");
    let first = body["predictions"][0]["item"].clone();
    body["predictions"][0] = json!({"item": first, "anwser": "A"});
    for _ in 0..7 {
        let (status, _, reply) = s.post(path, Some(&token), &body).await;
        assert_eq!(status, 422, "{reply}");
        let d = &reply["error"]["details"][0];
        assert_eq!(
            (d["record"].as_str(), d["field"].as_str()),
            (first.as_str(), Some("anwser"))
        );
        assert!(d["message"].as_str().unwrap().contains("`answer`"), "{d}");
    }
    let good = submission_body("case-101", "eval", true, "typo fixed");
    let (status, _, reply) = s.post(path, Some(&token), &good).await;
    assert_eq!(status, 201, "the refused ones cost no quota: {reply}");

    // Model metadata is bounded, and the error gives the limit.
    let mut huge = submission_body("case-101", "sft", false, "x");
    huge["model"]["name"] = json!("m".repeat(1_000_000));
    huge["model"]["description"] = json!("d".repeat(3000));
    let (status, _, reply) = s.post(path, Some(&token), &huge).await;
    assert_eq!(status, 422);
    let text = reply.to_string();
    assert!(
        text.contains("model.name") && text.contains("at most 128"),
        "{}",
        &text[..300]
    );
    assert!(text.contains("model.description") && text.contains("at most 2000"));

    // Reward weights that would overflow the reward are refused: every reward is finite.
    let mut rewards = pb::reward_service_client::RewardServiceClient::connect(s.grpc.clone())
        .await
        .unwrap();
    let rl = common::read_jsonl(&conformance("case-101").join("predictions-rl.jsonl"));
    let rollout = pb::Rollout {
        item: rl[0]["item"].as_str().unwrap().into(),
        completion: rl[0]["output"].as_str().unwrap_or("").into(),
    };
    let request = |w: f64| pb::ScoreRequest {
        benchmark: "cgtest".into(),
        rollouts: vec![rollout.clone()],
        weights: Some(pb::RewardWeights {
            format: w,
            graph: w,
            mc: w,
            grounding: w,
        }),
        coord_mode: String::new(),
        version: String::new(),
    };
    let refused = rewards
        .score(authorized(request(1e308), &token))
        .await
        .unwrap_err();
    assert_eq!(refused.code(), tonic::Code::InvalidArgument);
    let fine = rewards
        .score(authorized(request(1e6), &token))
        .await
        .unwrap()
        .into_inner();
    assert!(fine.rewards[0].reward.is_finite());

    // compare: another team's private submission answers exactly as one that does not exist.
    let private = submission_body("case-101", "eval", false, "private");
    let (status, _, mine) = s.post(path, Some(&s.tokens[1]), &private).await;
    assert_eq!(status, 201);
    let hidden_id = mine["id"].as_str().unwrap();
    let public_id = reply_id(&s, &token).await;
    let probe = |other: String| {
        let s = &s;
        let url = format!("/api/v1/benchmarks/cgtest/compare?a={public_id}&b={other}");
        async move { s.get(&url).await }
    };
    let (a_status, a_body) = probe(hidden_id.to_string()).await;
    let absent = format!("sub_{}", "0".repeat(24));
    let (b_status, b_body) = probe(absent.clone()).await;
    assert_eq!(a_status, b_status);
    assert_eq!(
        a_body.to_string().replace(hidden_id, "ID"),
        b_body.to_string().replace(&absent, "ID")
    );
    s.stop().await;
}

/// The id of the team's public eval submission on the board.
async fn reply_id(s: &TestServer, _token: &str) -> String {
    let (_, board) = s.get("/api/v1/benchmarks/cgtest/leaderboard").await;
    board["rows"][0]["submission"].as_str().unwrap().to_string()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn honest_mistakes_get_every_error_at_once_in_the_one_shape() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |_| {}).await;
    let token = s.tokens[0].clone();
    let path = "/api/v1/benchmarks/cgtest/submissions";

    // Shape errors, unknown ids, duplicates and other-split records, in one reply.
    let mut body = submission_body("case-101", "sft", false, "mixed");
    let preds = body["predictions"].as_array_mut().unwrap();
    let first = preds[0].clone();
    preds[1] = json!({"item": preds[1]["item"], "completion": "x"});
    preds.push(json!({"item": "no-such-item", "output": "x"}));
    preds.push(first);
    let (status, _, reply) = s.post(path, Some(&token), &body).await;
    assert_eq!(status, 422, "{reply}");
    let fields: Vec<&str> = reply["error"]["details"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d["field"].as_str().unwrap())
        .collect();
    assert!(fields.contains(&"completion"), "{fields:?}");
    assert!(
        fields.iter().filter(|f| **f == "item").count() >= 2,
        "{fields:?}"
    );

    // 600 unknown ids over gRPC: the status stays small enough for any client.
    let mut submissions =
        pb::submission_service_client::SubmissionServiceClient::connect(s.grpc.clone())
            .await
            .unwrap();
    let mut messages = vec![sft_header("many")];
    for i in 0..600 {
        messages.push(pb::SubmitRequest {
            kind: Some(pb::submit_request::Kind::Prediction(pb::Prediction {
                item: format!("unknown-item-with-a-long-name-{i:05}"),
                body: Some(pb::prediction::Body::Output("x".into())),
            })),
        });
    }
    let refused = submissions
        .submit(authorized(tokio_stream::iter(messages), &token))
        .await
        .unwrap_err();
    assert_eq!(refused.code(), tonic::Code::InvalidArgument);
    assert!(
        refused.message().len() <= 9 * 1024,
        "{} bytes",
        refused.message().len()
    );
    assert!(refused.message().contains("more"), "the rest is counted");

    // 405 and unknown query parameters answer in the error shape.
    let r = s
        .client
        .delete(s.url("/api/v1/benchmarks"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 405);
    let body: Value = r.json().await.unwrap();
    assert_eq!(body["error"]["code"], "method_not_allowed");
    let (status, body) = s.get("/api/v1/submissions/sub_x?verbose=1").await;
    assert_eq!(status, 400);
    assert!(
        body["error"]["message"]
            .as_str()
            .unwrap()
            .contains("verbose")
    );

    // A declared length over the limit is refused before the body is read.
    let mut stream = tokio::net::TcpStream::connect(s.base.trim_start_matches("http://"))
        .await
        .unwrap();
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    stream
        .write_all(
            format!(
                "POST {path} HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer {token}\r\n\
                 Content-Type: application/json\r\nContent-Length: 999999999999\r\n\r\n{{"
            )
            .as_bytes(),
        )
        .await
        .unwrap();
    let mut head = vec![0u8; 64];
    let n = tokio::time::timeout(std::time::Duration::from_secs(10), stream.read(&mut head))
        .await
        .expect("answered at once, without waiting for the body")
        .unwrap();
    assert!(String::from_utf8_lossy(&head[..n]).starts_with("HTTP/1.1 413"));

    s.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_idempotency_key_is_scoped_to_its_benchmark() {
    let dir = tempfile::tempdir().unwrap();
    let source = conformance("case-101").join("bundle");
    let other = case_bundle(dir.path(), "other", "cgother", "1.0");
    let v2 = case_bundle(dir.path(), "v2", "cgtest", "2.0");
    let s = TestServer::start(&[source, other, v2], 1, |_| {}).await;
    let token = s.tokens[0].clone();
    let body = submission_body("case-101", "sft", false, "keyed");
    let post = |b: &'static str| {
        let url = s.url(&format!("/api/v1/benchmarks/{b}/submissions"));
        let (client, token, body) = (s.client.clone(), token.clone(), body.clone());
        async move {
            let r = client
                .post(url)
                .bearer_auth(token)
                .header("Idempotency-Key", "retry-1")
                .json(&body)
                .send()
                .await
                .unwrap();
            let status = r.status().as_u16();
            (status, r.json::<Value>().await.unwrap())
        }
    };
    let (a_status, a) = post("cgtest").await;
    let (again_status, again) = post("cgtest").await;
    let (b_status, b) = post("cgother").await;
    let (c_status, c) = post("cgtest@2.0").await;
    assert_eq!(
        (a_status, again_status, b_status, c_status),
        (201, 200, 201, 201)
    );
    assert_ne!(
        a["id"], c["id"],
        "nor on another version of the same benchmark"
    );
    assert_eq!(a["id"], again["id"], "a retry on one benchmark replays");
    assert_ne!(
        a["id"], b["id"],
        "the same key on another benchmark is a new submission"
    );
    s.stop().await;
}

#[test]
fn a_second_writer_on_one_database_refuses_to_start_naming_the_first() {
    let dir = tempfile::tempdir().unwrap();
    import_with_teams(dir.path(), "case-101", 0);
    let (mut first, _) = start_server(dir.path());
    let second = command(dir.path()).arg("serve").output().unwrap();
    assert_eq!(second.status.code(), Some(1));
    let message = text(&second.stderr);
    assert!(
        message.contains("another `chronograph serve`")
            && message.contains(&format!("pid {}", first.id())),
        "{message}"
    );
    // Commands still work beside it, and a killed writer blocks no next start.
    assert!(
        command(dir.path())
            .args(["team", "create", "beside"])
            .output()
            .unwrap()
            .status
            .success()
    );
    first.kill().unwrap();
    first.wait().unwrap();
    let (mut next, _) = start_server(dir.path());
    next.kill().unwrap();
    next.wait().unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_quota_holds_across_processes_on_one_database() {
    let dir = tempfile::tempdir().unwrap();
    let tokens = import_with_teams(dir.path(), "case-101", 1);
    // A writer process, and a second server on the same file in this process (the writer
    // lock is the command line's; the quota must hold without it).
    let (mut process, base_a, _) = common::spawn_server({
        let mut c = command(dir.path());
        c.env("CHRONOGRAPH__QUOTAS__EVAL_PER_DAY", "5");
        c
    });
    let mut config = chronograph::config::Config::default();
    config.database.path = dir.path().join("cg.db").to_string_lossy().into_owned();
    config.media.root = dir.path().join("media").to_string_lossy().into_owned();
    config.quotas.eval_per_day = 5;
    let store = chronograph::store::Store::open(std::path::Path::new(&config.database.path))
        .await
        .unwrap();
    let service = chronograph::service::Service::new(store, config);
    let http = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let grpc = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let base_b = format!("http://{}", http.local_addr().unwrap());
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let task = tokio::spawn(chronograph::server::run(http, grpc, service, async {
        let _ = stopped.await;
    }));
    let body = submission_body("case-101", "eval", false, "racing");
    let client = ::reqwest::Client::new();
    let mut calls = Vec::new();
    for i in 0..16 {
        let base = if i % 2 == 0 { &base_a } else { &base_b };
        let request = client
            .post(format!("{base}/api/v1/benchmarks/cgtest/submissions"))
            .bearer_auth(&tokens[0])
            .json(&body)
            .send();
        calls.push(tokio::spawn(async move {
            request.await.unwrap().status().as_u16()
        }));
    }
    let mut statuses = Vec::new();
    for c in calls {
        statuses.push(c.await.unwrap());
    }
    let stored = statuses.iter().filter(|s| **s == 201).count();
    assert_eq!(stored, 5, "{statuses:?}");
    assert!(
        statuses.iter().all(|s| *s == 201 || *s == 429),
        "{statuses:?}"
    );
    let _ = stop.send(());
    task.await.unwrap().unwrap();
    process.kill().unwrap();
    process.wait().unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn grpc_bodies_that_are_not_protobuf_or_too_large_are_the_clients_fault() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |c| {
        c.server.body_limit_mb = 1;
    })
    .await;
    let token = s.tokens[0].clone();
    // An Interval's field 1 is a double: as a ScoreRequest (field 1 a string) it cannot decode.
    let channel = tonic::transport::Channel::from_shared(s.grpc.clone())
        .unwrap()
        .connect()
        .await
        .unwrap();
    let mut grpc = tonic::client::Grpc::new(channel);
    grpc.ready().await.unwrap();
    let codec = tonic_prost::ProstCodec::<pb::Interval, pb::ScoreResponse>::default();
    let path: axum::http::uri::PathAndQuery =
        "/chronograph.v1.RewardService/Score".parse().unwrap();
    let refused = grpc
        .unary(
            authorized(
                pb::Interval {
                    low: 1.5,
                    high: 2.5,
                },
                &token,
            ),
            path,
            codec,
        )
        .await
        .unwrap_err();
    assert_eq!(refused.code(), tonic::Code::InvalidArgument, "{refused:?}");

    // A Submit stream over the body limit is refused as soon as it passes it.
    let mut submissions =
        pb::submission_service_client::SubmissionServiceClient::connect(s.grpc.clone())
            .await
            .unwrap();
    let mut messages = vec![sft_header("big")];
    for i in 0..4 {
        messages.push(pb::SubmitRequest {
            kind: Some(pb::submit_request::Kind::Prediction(pb::Prediction {
                item: format!("it{i:05}"),
                body: Some(pb::prediction::Body::Output("x".repeat(400_000))),
            })),
        });
    }
    let refused = submissions
        .submit(authorized(tokio_stream::iter(messages), &token))
        .await
        .unwrap_err();
    assert_eq!(
        refused.code(),
        tonic::Code::ResourceExhausted,
        "{refused:?}"
    );
    s.stop().await;
}

#[test]
fn a_database_whose_versions_disagree_on_eval_serves_the_current_version_only() {
    let dir = tempfile::tempdir().unwrap();
    import_with_teams(dir.path(), "case-101", 0);
    let copy = case_bundle(dir.path(), "v2", "cgtest", "2.0");
    assert!(
        command(dir.path())
            .arg("import")
            .arg(&copy)
            .output()
            .unwrap()
            .status
            .success()
    );
    // As a database from before imports checked it: in 2.0, eval sample s0000 is open.
    let done = std::process::Command::new("python3")
        .arg("-c")
        .arg(
            "import sqlite3,sys; c=sqlite3.connect(sys.argv[1]); \
             v=c.execute(\"SELECT pk FROM benchmark_versions WHERE version='2.0'\").fetchone()[0]; \
             c.execute(\"UPDATE samples SET split='rl' WHERE version_pk=? AND id='s0000'\", (v,)); \
             c.execute(\"UPDATE items SET split='rl' WHERE version_pk=? AND sample='s0000'\", (v,)); \
             c.commit()",
        )
        .arg(dir.path().join("cg.db"))
        .status()
        .unwrap();
    assert!(done.success());
    let (mut server, base) = start_server(dir.path());
    let get = |path: &str| reqwest::blocking_get(&format!("{base}{path}"));
    assert_eq!(
        get("/api/v1/benchmarks/cgtest/items"),
        200,
        "the current version is served"
    );
    assert_eq!(
        get("/api/v1/benchmarks/cgtest/items?version=2.0"),
        403,
        "the version that opens eval answers is sealed"
    );
    let out = command(dir.path())
        .args(["benchmark", "promote", "cgtest", "2.0"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("sealed"),
        "{}",
        text(&out.stderr)
    );
    server.kill().unwrap();
    server.wait().unwrap();
}
