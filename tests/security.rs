//! Hardening (docs/security.md), class by class, as an attacker or a careless operator would try
//! it. Data loss: two imports of one bundle at once, an import killed with -9, an import beside
//! a busy server, a bundle whose media is a link to somewhere else; none may lose or leak a file.
//! Hostile and careless input: metric labels clients choose, huge model metadata, reward
//! weights that overflow, prediction records with misspelt keys, and `compare` as a probe of
//! other teams' private submissions.

use chronograph_testkit as common;

use chronograph::grpc::pb;
use common::{
    TestServer, authorized, command, conformance, demo_bundle, import_with_teams,
    read_until_closed, start_server, submission_body,
};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::Output;

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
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
            .arg("--allow-shared-scenes")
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
        .arg("--allow-shared-scenes")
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
        .arg("--allow-shared-scenes")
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
            .arg("--allow-shared-scenes")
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
        .arg("--allow-shared-scenes")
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
    config.quotas.eval_min_changed = 0;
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
            .arg("--allow-shared-scenes")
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

/// case-101 copied as benchmark `mb`, with frames given to one eval and one sft understanding
/// item (`media/s/000.png`, `001.png`), and a third frame (`002.png`, the "outcome") held but
/// listed by no item. Returns the bundle and the two items' ids.
fn media_bundle(dir: &Path) -> (PathBuf, String, String) {
    let bundle = case_bundle(dir, "mb", "mb", "1");
    let samples: std::collections::HashMap<String, String> =
        common::read_jsonl(&bundle.join("samples.jsonl"))
            .into_iter()
            .map(|s| {
                (
                    s["id"].as_str().unwrap().into(),
                    s["split"].as_str().unwrap().into(),
                )
            })
            .collect();
    let mut items = common::read_jsonl(&bundle.join("items.jsonl"));
    let mut pick = |split: &str, frames: &[&str]| {
        let item = items
            .iter_mut()
            .find(|i| {
                i["setting"] == "understanding" && samples[i["sample"].as_str().unwrap()] == split
            })
            .unwrap();
        item["input"]["frames"] = json!(frames);
        item["id"].as_str().unwrap().to_string()
    };
    let eval = pick("eval", &["media/s/000.png", "media/s/001.png"]);
    let sft = pick("sft", &["media/s/000.png"]);
    let lines: Vec<String> = items.iter().map(Value::to_string).collect();
    std::fs::write(bundle.join("items.jsonl"), lines.join("\n") + "\n").unwrap();
    std::fs::create_dir_all(bundle.join("media/s")).unwrap();
    for n in 0..3 {
        std::fs::write(
            bundle.join(format!("media/s/00{n}.png")),
            format!("frame {n}"),
        )
        .unwrap();
    }
    (bundle, eval, sft)
}

#[tokio::test]
async fn eval_media_are_named_by_content_and_only_listed_files_are_served() {
    let dir = tempfile::tempdir().unwrap();
    let (bundle, eval, sft) = media_bundle(dir.path());
    let s = TestServer::start(std::slice::from_ref(&bundle), 0, |_| {}).await;
    let name = |n: usize| {
        use sha2::Digest;
        let digest = hex::encode(sha2::Sha256::digest(format!("frame {n}").as_bytes()));
        format!("{}.png", &digest[..32])
    };

    // The eval item lists its frames by name: nothing of sample, order or time.
    let (code, item) = s.get(&format!("/api/v1/benchmarks/mb/items/{eval}")).await;
    assert_eq!(code, 200, "{item}");
    assert_eq!(item["input"]["frames"], json!([name(0), name(1)]));
    let (_, page) = s
        .get("/api/v1/benchmarks/mb/items?split=eval&limit=500")
        .await;
    assert!(
        !page.to_string().contains("media/s/"),
        "an eval path in the listing"
    );
    // An sft item keeps its path (its truth is public); its URL is by name all the same.
    let (_, open) = s.get(&format!("/api/v1/benchmarks/mb/items/{sft}")).await;
    assert_eq!(open["input"]["frames"], json!(["media/s/000.png"]));

    for (id, paths) in [
        (&eval, vec![name(0), name(1)]),
        (&sft, vec!["media/s/000.png".into()]),
    ] {
        let (code, served) = s
            .get(&format!(
                "/api/v1/benchmarks/mb/items/{id}/prompt?style=graph"
            ))
            .await;
        assert_eq!(code, 200, "{served}");
        let media = served["media"].as_array().unwrap();
        let got: Vec<&str> = media.iter().map(|m| m["path"].as_str().unwrap()).collect();
        assert_eq!(got, paths);
        for (n, m) in media.iter().enumerate() {
            assert_eq!(m["url"], format!("/api/v1/media/mb/{}", name(n)));
            let r = s
                .client
                .get(s.url(m["url"].as_str().unwrap()))
                .send()
                .await
                .unwrap();
            assert_eq!(r.status(), 200);
            assert_eq!(
                r.bytes().await.unwrap().to_vec(),
                format!("frame {n}").into_bytes()
            );
        }
        // The offline prompt is the served one, media included.
        let cli = std::process::Command::new(env!("CARGO_BIN_EXE_chronograph"))
            .args(["prompt", "--bundle"])
            .arg(&bundle)
            .args(["--item", id, "--style", "graph", "--json"])
            .output()
            .unwrap();
        assert!(cli.status.success(), "{}", text(&cli.stderr));
        let offline: Value = serde_json::from_slice(&cli.stdout).unwrap();
        assert_eq!(offline["media"], served["media"]);
        assert_eq!(offline["text"], served["text"]);
    }

    // The outcome frame is held but listed by no item: not by its name, not by its path.
    let mut learned = 0;
    for guess in [
        format!("/api/v1/media/mb/{}", name(2)),
        "/api/v1/media/mb/media/s/002.png".into(),
        "/api/v1/media/mb/media/s/000.png".into(),
    ] {
        let r = s.client.get(s.url(&guess)).send().await.unwrap();
        if r.status() == 200 {
            learned += 1;
        }
        assert_eq!(r.status(), 404, "{guess}");
    }
    println!("media an attacker fetched by guessing a name: {learned}");
    s.stop().await;
}

/// The eval items of case-101 (`cgtest`) as the API lists them: id, cell key
/// (`setting.category`), setting, domain, horizon.
async fn eval_items(s: &TestServer) -> Vec<[String; 5]> {
    let (_, page) = s
        .get("/api/v1/benchmarks/cgtest/items?split=eval&limit=500")
        .await;
    page["items"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| {
            let f = |k: &str| i[k].as_str().unwrap().to_string();
            [
                f("id"),
                format!("{}.{}", f("setting"), f("category")),
                f("setting"),
                f("domain"),
                f("horizon"),
            ]
        })
        .collect()
}

/// Every figure the eval boards (unfiltered and under every domain, horizon and domain ×
/// horizon filter) show for `submission`: (filter, whether it is a breakdown, the ids of the
/// items the figure averages over).
async fn figures_shown(
    s: &TestServer,
    items: &[[String; 5]],
    submission: &str,
) -> Vec<(String, bool, Vec<String>)> {
    let domains: std::collections::BTreeSet<&str> = items.iter().map(|i| i[3].as_str()).collect();
    let horizons: std::collections::BTreeSet<&str> = items.iter().map(|i| i[4].as_str()).collect();
    let mut filters: Vec<(Option<&str>, Option<&str>)> = vec![(None, None)];
    for d in &domains {
        filters.push((Some(d), None));
        for h in &horizons {
            filters.push((Some(d), Some(h)));
        }
    }
    for h in &horizons {
        filters.push((None, Some(h)));
    }
    let mut out = Vec::new();
    for (d, h) in filters {
        let mut query = String::from("split=eval");
        if let Some(d) = d {
            query += &format!("&domain={d}");
        }
        if let Some(h) = h {
            query += &format!("&horizon={h}");
        }
        let (code, board) = s
            .get(&format!("/api/v1/benchmarks/cgtest/leaderboard?{query}"))
            .await;
        assert_eq!(code, 200, "{board}");
        let Some(row) = board["rows"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["submission"] == submission)
        else {
            continue;
        };
        let in_filter =
            |i: &&[String; 5]| d.is_none_or(|d| i[3] == d) && h.is_none_or(|h| i[4] == h);
        let slice = |pick: &dyn Fn(&[String; 5]) -> bool| -> Vec<String> {
            items
                .iter()
                .filter(in_filter)
                .filter(|i| pick(i))
                .map(|i| i[0].clone())
                .collect()
        };
        let breakdown = d.is_some() || h.is_some();
        for key in row["row"]["cells"].as_object().unwrap().keys() {
            out.push((query.clone(), breakdown, slice(&|i| &i[1] == key)));
        }
        for key in row["row"]["tracks"].as_object().unwrap().keys() {
            out.push((query.clone(), breakdown, slice(&|i| &i[2] == key)));
        }
        if !row["row"]["overall"].is_null() {
            out.push((query.clone(), breakdown, slice(&|_| true)));
        }
    }
    out
}

/// The items whose score a figure pins: those where it averages over exactly one item the
/// attacker does not already know (`unknown`).
fn pinned(
    figures: &[(String, bool, Vec<String>)],
    unknown: &std::collections::HashSet<String>,
    breakdowns: bool,
) -> std::collections::BTreeSet<String> {
    figures
        .iter()
        .filter(|(_, b, _)| *b == breakdowns)
        .filter_map(|(_, _, slice)| {
            let open: Vec<&String> = slice.iter().filter(|i| unknown.contains(*i)).collect();
            (open.len() == 1).then(|| open[0].clone())
        })
        .collect()
}

#[tokio::test]
async fn eval_scores_are_no_oracle_for_single_items() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |c| {
        c.quotas.eval_min_changed = 20;
        c.quotas.eval_per_day = 4;
    })
    .await;
    let token = s.tokens[0].clone();
    let items = eval_items(&s).await;
    let full = submission_body("case-101", "eval", true, "full");
    let records: std::collections::HashMap<String, Value> = full["predictions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| (r["item"].as_str().unwrap().to_string(), r.clone()))
        .collect();
    let with = |model: &str, predictions: Vec<Value>| {
        let mut body = full.clone();
        body["model"]["name"] = json!(model);
        body["predictions"] = json!(predictions);
        body
    };
    let path = "/api/v1/benchmarks/cgtest/submissions";

    // The attack of the review: one prediction per cell × domain × horizon, read through the
    // filtered boards. A missing item scores 0, so a figure over one predicted item is its score.
    let mut seen = std::collections::HashSet::new();
    let probes: Vec<Value> = items
        .iter()
        .filter(|i| {
            records.contains_key(&i[0]) && seen.insert((i[1].clone(), i[3].clone(), i[4].clone()))
        })
        .map(|i| records[&i[0]].clone())
        .collect();
    let (code, _, probe) = s
        .post(path, Some(&token), &with("probe", probes.clone()))
        .await;
    assert_eq!(code, 201, "{probe}");
    let figures = figures_shown(&s, &items, probe["id"].as_str().unwrap()).await;
    let predicted: std::collections::HashSet<String> = probes
        .iter()
        .map(|p| p["item"].as_str().unwrap().to_string())
        .collect();
    let by_breakdowns = pinned(&figures, &predicted, true);
    let by_cells = pinned(&figures, &predicted, false);
    println!(
        "one-per-slice attack ({} predictions): single items learned through breakdowns: {}, \
         through Table 1's cells (the documented leak): {}",
        probes.len(),
        by_breakdowns.len(),
        by_cells.len()
    );
    assert_eq!(by_breakdowns.len(), 0, "{by_breakdowns:?}");

    // The differential attack: a full submission, and one that changes one answer per
    // domain × horizon slice (padded to eval_min_changed), read through every board.
    let (code, _, first) = s
        .post(
            path,
            Some(&token),
            &with("first", records.values().cloned().collect()),
        )
        .await;
    assert_eq!(code, 201, "{first}");
    let mut changed = Vec::new();
    let mut slices = std::collections::HashSet::new();
    for i in items.iter().filter(|i| records.contains_key(&i[0])) {
        if slices.insert((i[3].clone(), i[4].clone())) {
            changed.push(i[0].clone());
        }
    }
    // 24: an answer the first submission left unread and the second leaves empty is no change
    // to the rule (it counts answers as the score reads them), and a few of the case's are.
    for i in items.iter().filter(|i| records.contains_key(&i[0])) {
        if changed.len() >= 24 {
            break;
        }
        if !changed.contains(&i[0]) {
            changed.push(i[0].clone());
        }
    }
    let second_records: Vec<Value> = records
        .iter()
        .map(|(id, r)| {
            if changed.contains(id) {
                json!({"item": id})
            } else {
                r.clone()
            }
        })
        .collect();
    let (code, _, second) = s
        .post(path, Some(&token), &with("second", second_records))
        .await;
    assert_eq!(code, 201, "{second}");
    let a = figures_shown(&s, &items, first["id"].as_str().unwrap()).await;
    let b = figures_shown(&s, &items, second["id"].as_str().unwrap()).await;
    // A figure both boards show for the pair, over a slice where they differ in one item,
    // moves by exactly that item's score.
    let unknown: std::collections::HashSet<String> = changed.iter().cloned().collect();
    let both: Vec<_> = a.iter().filter(|f| b.contains(f)).cloned().collect();
    let by_breakdowns = pinned(&both, &unknown, true);
    let by_cells = pinned(&both, &unknown, false);
    println!(
        "differential attack ({} slices, {} answers changed): single items learned through \
         breakdowns: {}, through Table 1's cells (the documented leak): {}",
        slices.len(),
        changed.len(),
        by_breakdowns.len(),
        by_cells.len()
    );
    assert_eq!(by_breakdowns.len(), 0, "{by_breakdowns:?}");

    // A pair that differs in fewer than eval_min_changed answers is refused before scoring,
    // and costs no quota: the next distinct submission is the day's fourth and last.
    let few: Vec<Value> = records
        .iter()
        .enumerate()
        .map(|(n, (id, r))| {
            if n < 5 {
                json!({"item": id})
            } else {
                r.clone()
            }
        })
        .collect();
    let (code, _, refused) = s.post(path, Some(&token), &with("few", few)).await;
    assert_eq!(code, 422, "{refused}");
    let message = refused["error"]["message"].as_str().unwrap();
    assert!(
        message.contains("eval_min_changed") && message.contains(first["id"].as_str().unwrap()),
        "{message}"
    );
    let many: Vec<Value> = records
        .iter()
        .enumerate()
        .map(|(n, (id, r))| {
            if n >= records.len() - 60 {
                json!({"item": id})
            } else {
                r.clone()
            }
        })
        .collect();
    let (code, _, fourth) = s
        .post(path, Some(&token), &with("fourth", many.clone()))
        .await;
    assert_eq!(code, 201, "{fourth}");
    let mut fifth = many;
    fifth.truncate(fifth.len() - 30);
    assert_eq!(
        s.post(path, Some(&token), &with("fifth", fifth)).await.0,
        429
    );
    s.stop().await;
}

#[tokio::test]
async fn slow_idle_and_half_open_clients_cost_bounded_time_and_connections() {
    use std::time::Duration;
    use tokio::io::AsyncWriteExt;
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |c| {
        c.server.header_timeout_s = 1;
        c.server.body_timeout_s = 2;
        c.server.max_connections = 3;
        c.server.shutdown_grace_s = 2;
    })
    .await;
    let addr = s.base.trim_start_matches("http://").to_string();

    // Idle: a connection that sends nothing is closed after the header timeout.
    let mut idle = tokio::net::TcpStream::connect(&addr).await.unwrap();
    let (_, closed) = read_until_closed(&mut idle, Duration::from_secs(5)).await;
    assert!(closed, "an idle connection stayed open");
    // Trickled headers: closed as well.
    let mut slow = tokio::net::TcpStream::connect(&addr).await.unwrap();
    slow.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n")
        .await
        .unwrap();
    let (_, closed) = read_until_closed(&mut slow, Duration::from_secs(5)).await;
    assert!(closed, "a connection trickling its headers stayed open");

    // A trickled body: 408 in the error shape once the body deadline passes.
    let mut body = tokio::net::TcpStream::connect(&addr).await.unwrap();
    body.write_all(
        format!(
            "POST /api/v1/benchmarks/cgtest/submissions HTTP/1.1\r\nHost: x\r\n\
             Authorization: Bearer {}\r\nContent-Type: application/json\r\n\
             Content-Length: 1000\r\n\r\n{{\"split\"",
            s.tokens[0]
        )
        .as_bytes(),
    )
    .await
    .unwrap();
    let (reply, _) = read_until_closed(&mut body, Duration::from_secs(6)).await;
    let reply = text(&reply);
    assert!(reply.starts_with("HTTP/1.1 408"), "{reply}");
    assert!(reply.contains("\"code\":\"timeout\""), "{reply}");

    // The connection limit: with 3 open, a 4th waits until one closes.
    let client = reqwest::Client::builder()
        .timeout(Duration::from_millis(600))
        .build()
        .unwrap();
    let mut held = Vec::new();
    for _ in 0..3 {
        let mut c = tokio::net::TcpStream::connect(&addr).await.unwrap();
        // Kept open by a request in progress (its headers are not done).
        c.write_all(b"GET /healthz HTTP/1.1\r\n").await.unwrap();
        held.push(c);
    }
    tokio::time::sleep(Duration::from_millis(100)).await;
    let waited = client.get(s.url("/healthz")).send().await;
    assert!(
        waited.is_err(),
        "a 4th connection was served beyond max_connections"
    );
    drop(held);
    // The held ones close at once (dropped) or at their header timeout at the latest.
    let mut served = false;
    for _ in 0..20 {
        if client
            .get(s.url("/healthz"))
            .send()
            .await
            .is_ok_and(|r| r.status() == 200)
        {
            served = true;
            break;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    assert!(served, "no connection was served after the others closed");

    // A path that is not UTF-8 once decoded: a 400 in the one error shape.
    let (code, err) = s.get("/api/v1/benchmarks/%FF%FE/items").await;
    assert_eq!(code, 400, "{err}");
    assert_eq!(err["error"]["code"], "bad_request", "{err}");

    // Shutdown is not held by a client in the middle of its headers.
    let mut half = tokio::net::TcpStream::connect(&addr).await.unwrap();
    half.write_all(b"POST /api/v1/benchmarks/cgtest/score HTTP/1.1\r\nHost: x\r\n")
        .await
        .unwrap();
    let started = std::time::Instant::now();
    tokio::time::timeout(Duration::from_secs(10), s.stop())
        .await
        .expect("shutdown waited on a half-open client");
    println!(
        "shutdown with a half-open client took {:?}",
        started.elapsed()
    );
}

#[test]
fn commands_that_open_one_new_database_at_once_all_succeed() {
    // Each would run the migrations; without taking turns, the later ones failed on a table
    // the first had created ("table benchmark_versions already exists").
    for _ in 0..3 {
        let dir = tempfile::tempdir().unwrap();
        let children: Vec<_> = (0..6)
            .map(|i| {
                command(dir.path())
                    .args(["team", "create", &format!("team-{i}")])
                    .stdout(std::process::Stdio::piped())
                    .stderr(std::process::Stdio::piped())
                    .spawn()
                    .unwrap()
            })
            .collect();
        for child in children {
            let out = child.wait_with_output().unwrap();
            assert!(out.status.success(), "{}", text(&out.stderr));
        }
    }
}

/// The rules that must hold between submissions are checked by the writer inside the
/// transaction that stores them, not only before scoring: concurrent requests that each pass
/// the early checks (nothing stored yet) cannot all be stored. Ten identical eval submissions at
/// once with `quotas.eval_min_changed = 20` store one; ten concurrent retries of one request
/// with one Idempotency-Key store one and all answer with its id.
#[tokio::test]
async fn concurrent_submissions_are_checked_where_they_are_stored() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |c| {
        c.quotas.eval_min_changed = 20;
        c.quotas.eval_per_day = 1000;
        c.quotas.eval_total = 1000;
    })
    .await;
    let token = s.tokens[0].clone();
    let replies = at_once(&s, &token, None).await;
    let stored: Vec<&Value> = replies
        .iter()
        .filter(|(c, _)| *c == 201)
        .map(|(_, v)| v)
        .collect();
    assert_eq!(stored.len(), 1, "{replies:?}");
    for (code, v) in &replies {
        assert!(
            *code == 201 || (*code == 422 && v.to_string().contains("eval_min_changed")),
            "{code} {v}"
        );
    }
    s.stop().await;

    let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |_| {}).await;
    let token = s.tokens[0].clone();
    let replies = at_once(&s, &token, Some("one-key")).await;
    let ids: std::collections::BTreeSet<&str> = replies
        .iter()
        .map(|(_, v)| v["id"].as_str().unwrap())
        .collect();
    assert_eq!(ids.len(), 1, "{replies:?}");
    assert_eq!(replies.iter().filter(|(c, _)| *c == 201).count(), 1);
    assert!(replies.iter().all(|(c, _)| *c == 201 || *c == 200));
    let (_, listing) = s.get_as("/api/v1/submissions?team=me", &token).await;
    assert_eq!(
        listing["submissions"].as_array().unwrap().len(),
        1,
        "{listing}"
    );
    s.stop().await;
}

/// Ten eval submissions of case-101's predictions at once, with the Idempotency-Key `key`.
async fn at_once(s: &TestServer, token: &str, key: Option<&str>) -> Vec<(u16, Value)> {
    let tasks: Vec<_> = (0..10)
        .map(|_| {
            let mut req = s
                .client
                .post(s.url("/api/v1/benchmarks/cgtest/submissions"))
                .bearer_auth(token)
                .json(&submission_body("case-101", "eval", true, "same"));
            if let Some(k) = key {
                req = req.header("Idempotency-Key", k);
            }
            tokio::spawn(async move {
                let r = req.send().await.unwrap();
                (r.status().as_u16(), r.json::<Value>().await.unwrap())
            })
        })
        .collect();
    let mut out = Vec::new();
    for t in tasks {
        out.push(t.await.unwrap());
    }
    out
}
