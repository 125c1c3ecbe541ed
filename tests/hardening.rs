//! Issue 29, the second adversarial round, class by class over real sockets: work per request
//! bounded and cancelled (a predicted trace over a bound, a client that goes away, large bodies
//! parsed off the async workers), connections that cannot be held (silent gRPC sockets, HTTP/2
//! on the HTTP port, a trickled body), races on the second store (entries marked at once
//! through two servers, a key retried in parallel), faults (a backup killed with -9, a gRPC
//! message over the limit, a panic, the metrics' method list, the demo load at shutdown), and
//! replies that tell the truth (the command line's words and exit statuses). The PostgreSQL
//! cases run on PostgreSQL in `.ci/test`'s second pass, as every `TestServer` does there.

use chronograph_testkit as common;

use chronograph::grpc::pb;
use common::{
    TestServer, authorized, command, conformance, read_jsonl, read_until_closed, submission_body,
};
use serde_json::{Value, json};
use std::time::Duration;
use tokio::io::{AsyncReadExt, AsyncWriteExt};

/// case-101's first sft record (it00001, a structured prediction with a trace), its first
/// state given `nodes` nodes in all, each name `name_bytes` long.
fn it00001_with(nodes: usize, name_bytes: usize) -> Value {
    let mut record = read_jsonl(&conformance("case-101").join("predictions-sft.jsonl")).remove(0);
    assert_eq!(record["item"], "it00001");
    let state = &mut record["trace"]["states"][0];
    let list = state["nodes"].as_array_mut().unwrap();
    let mut i = 0;
    while list.len() < nodes {
        let mut name = format!("extra node {i} ");
        while name.len() < name_bytes {
            name.push('x');
        }
        list.push(json!({"name": name, "state": "idle"}));
        i += 1;
    }
    list.truncate(nodes);
    record
}

async fn score_one(s: &TestServer, record: Value) -> Value {
    let mut body = submission_body("case-101", "sft", false, "bounds");
    body["predictions"] = json!([record]);
    let (status, _, reply) = s
        .post("/api/v1/benchmarks/cgtest/score", Some(&s.tokens[0]), &body)
        .await;
    assert_eq!(status, 200, "{reply}");
    reply["items"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["item"] == "it00001")
        .cloned()
        .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_predicted_trace_over_a_bound_is_a_format_failure_at_no_cost() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |_| {}).await;
    let limits = chronograph::metrics::params::TraceLimits::default();
    // At the bounds the trace is read and scored; one node or one byte over, it is unreadable.
    let at = score_one(&s, it00001_with(limits.nodes_per_state, 64)).await;
    assert!(at["format"].as_f64().unwrap() > 0.0, "{at}");
    assert!(at["graph"].as_f64().unwrap() > 0.0, "{at}");
    for over in [
        it00001_with(limits.nodes_per_state + 1, 64),
        it00001_with(9, limits.text_bytes + 1),
        // Issue 29's measurement: one state of 30,000 distinct names.
        it00001_with(30_000, 12),
    ] {
        let r = score_one(&s, over).await;
        assert_eq!(r["format"], 0.0, "{r}");
        assert_eq!(r["graph"], 0.0, "{r}");
        // The answer is scored as ever.
        assert_eq!(r["answer"], at["answer"], "{r}");
    }
    let mut states = it00001_with(9, 8);
    let first = states["trace"]["states"][0].clone();
    states["trace"]["states"] = json!(vec![first; limits.states + 1]);
    let r = score_one(&s, states).await;
    assert_eq!(r["format"], 0.0, "{r}");

    // The same over gRPC, as a completion.
    let mut rewards = pb::reward_service_client::RewardServiceClient::connect(s.grpc.clone())
        .await
        .unwrap();
    let completion = |record: &Value| {
        format!(
            "<graph>{}</graph><answer>{}</answer>",
            record["trace"],
            record["answer"].as_str().unwrap()
        )
    };
    let reply = rewards
        .score(authorized(
            pb::ScoreRequest {
                benchmark: "cgtest".into(),
                rollouts: vec![
                    pb::Rollout {
                        item: "it00001".into(),
                        completion: completion(&it00001_with(limits.nodes_per_state, 64)),
                    },
                    pb::Rollout {
                        item: "it00001".into(),
                        completion: completion(&it00001_with(limits.nodes_per_state + 1, 64)),
                    },
                ],
                weights: None,
                coord_mode: String::new(),
                version: String::new(),
            },
            &s.tokens[0],
        ))
        .await
        .unwrap()
        .into_inner();
    assert!(reply.rewards[0].format.unwrap() > 0.0, "{reply:?}");
    assert_eq!(reply.rewards[1].format, Some(0.0), "{reply:?}");
    assert_eq!(reply.rewards[1].graph, Some(0.0), "{reply:?}");
    s.stop().await;
}

const PREFACE: &[u8] = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n";
/// An empty SETTINGS frame.
const SETTINGS: &[u8] = &[0, 0, 0, 4, 0, 0, 0, 0, 0];

/// An HTTP/2 client that opens a connection, acknowledges the server's SETTINGS and answers
/// its PINGs, and never opens a stream: the cheapest way to hold a connection if the server
/// lets it. Returns whether the server closed the connection within `within`, and whether it
/// sent a PING meanwhile.
async fn idle_http2(addr: String, within: Duration) -> (bool, bool) {
    let mut tcp = tokio::net::TcpStream::connect(&addr).await.unwrap();
    tcp.write_all(PREFACE).await.unwrap();
    tcp.write_all(SETTINGS).await.unwrap();
    let deadline = tokio::time::Instant::now() + within;
    let mut pinged = false;
    loop {
        let mut header = [0u8; 9];
        match tokio::time::timeout_at(deadline, tcp.read_exact(&mut header)).await {
            Err(_) => return (false, pinged),
            Ok(Err(_)) => return (true, pinged),
            Ok(Ok(_)) => {}
        }
        let len =
            (usize::from(header[0]) << 16) | (usize::from(header[1]) << 8) | usize::from(header[2]);
        let mut payload = vec![0u8; len];
        if tokio::time::timeout_at(deadline, tcp.read_exact(&mut payload))
            .await
            .map_or(true, |r| r.is_err())
        {
            return (true, pinged);
        }
        let (kind, flags) = (header[3], header[4]);
        if kind == 4 && flags & 1 == 0 {
            // SETTINGS: acknowledged.
            let _ = tcp.write_all(&[0, 0, 0, 4, 1, 0, 0, 0, 0]).await;
        } else if kind == 6 && flags & 1 == 0 {
            // PING: answered.
            pinged = true;
            let mut ack = vec![0, 0, 8, 6, 1, 0, 0, 0, 0];
            ack.extend_from_slice(&payload);
            let _ = tcp.write_all(&ack).await;
        } else if kind == 7 {
            // GOAWAY.
            return (true, pinged);
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn silent_sockets_and_idle_http2_cannot_hold_either_listener() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |c| {
        c.server.header_timeout_s = 1;
        c.server.max_connections = 4;
        c.server.shutdown_grace_s = 2;
    })
    .await;
    let grpc_addr = s.grpc.trim_start_matches("http://").to_string();
    let http_addr = s.base.trim_start_matches("http://").to_string();

    // gRPC: three sockets that never send a byte, and one idle HTTP/2 connection. The silent
    // ones are closed at the header timeout; a trainer connecting after it is served.
    let mut silent = Vec::new();
    for _ in 0..3 {
        silent.push(tokio::net::TcpStream::connect(&grpc_addr).await.unwrap());
    }
    let idle = tokio::spawn(idle_http2(grpc_addr.clone(), Duration::from_secs(36)));
    for tcp in &mut silent {
        let (_, closed) = read_until_closed(tcp, Duration::from_secs(5)).await;
        assert!(closed, "a gRPC socket that sent nothing stayed open");
    }
    let channel = tonic::transport::Channel::from_shared(s.grpc.clone())
        .unwrap()
        .connect_timeout(Duration::from_secs(3))
        .timeout(Duration::from_secs(5));
    let mut health = tonic_health::pb::health_client::HealthClient::new(
        channel
            .connect()
            .await
            .expect("a new gRPC connection is accepted"),
    );
    let served = health
        .check(tonic_health::pb::HealthCheckRequest {
            service: String::new(),
        })
        .await;
    assert!(served.is_ok(), "{served:?}");

    // TCP keep-alive is on for the server's side of the connection (`ss` shows its timer).
    let port = grpc_addr.rsplit(':').next().unwrap().to_string();
    let ss = std::process::Command::new("ss")
        .args(
            ["-tnoH", "state", "established", "( sport = :PORT )"]
                .map(|a| a.replace("PORT", &port)),
        )
        .output()
        .unwrap();
    let ss = String::from_utf8_lossy(&ss.stdout);
    assert!(
        ss.contains("keepalive"),
        "no keep-alive timer on the gRPC side: {ss}"
    );

    // HTTP: HTTP/2 with prior knowledge is not spoken on the HTTP port, so four such clients
    // answering pings cannot hold its four connections; they are closed at once.
    let mut h2 = Vec::new();
    for _ in 0..4 {
        h2.push(tokio::spawn(idle_http2(
            http_addr.clone(),
            Duration::from_secs(5),
        )));
    }
    for t in h2 {
        let (closed, _) = t.await.unwrap();
        assert!(closed, "an HTTP/2 connection stayed open on the HTTP port");
    }
    let (code, _) = s.get("/healthz").await;
    assert_eq!(code, 200);

    // The idle gRPC connection that answers pings stays open (a trainer's channel between
    // steps), and is pinged every 30 s, which frees its slot when its peer has gone.
    let (closed, pinged) = idle.await.unwrap();
    assert!(pinged, "no HTTP/2 PING within 36 s");
    assert!(
        !closed,
        "an idle gRPC connection that answers pings was closed"
    );
    s.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_body_trickled_below_the_minimum_rate_is_refused_after_the_grace() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |c| {
        c.server.body_timeout_s = 300;
        c.server.body_rate_grace_s = 1;
        c.server.body_min_rate_bytes_s = 100;
    })
    .await;
    let addr = s.base.trim_start_matches("http://").to_string();
    let mut tcp = tokio::net::TcpStream::connect(&addr).await.unwrap();
    tcp.write_all(
        format!(
            "POST /api/v1/benchmarks/cgtest/score HTTP/1.1\r\nHost: x\r\n\
             Authorization: Bearer {}\r\nContent-Type: application/json\r\n\
             Content-Length: 100000\r\n\r\n{{",
            s.tokens[0]
        )
        .as_bytes(),
    )
    .await
    .unwrap();
    // A byte a second: after the grace of 1 s plus 1/100 s per byte, it is too slow.
    let started = std::time::Instant::now();
    let mut reply = Vec::new();
    let mut closed = false;
    while started.elapsed() < Duration::from_secs(20) && !closed {
        let _ = tcp.write_all(b" ").await;
        let (got, c) = read_until_closed(&mut tcp, Duration::from_secs(1)).await;
        reply.extend(got);
        closed = c;
    }
    let reply = String::from_utf8_lossy(&reply).into_owned();
    assert!(reply.starts_with("HTTP/1.1 408"), "{reply}");
    assert!(reply.contains("body_min_rate_bytes_s"), "{reply}");
    println!(
        "a body at 1 byte/s was refused after {:?}",
        started.elapsed()
    );

    // A body that keeps the rate is read whole.
    let (code, _, reply) = s
        .post(
            "/api/v1/benchmarks/cgtest/score",
            Some(&s.tokens[0]),
            &submission_body("case-101", "sft", false, "m"),
        )
        .await;
    assert_eq!(code, 200, "{reply}");
    s.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn grpc_limits_panics_and_every_method_are_named_as_grpc_names_them() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |c| {
        c.server.body_limit_mb = 1;
    })
    .await;
    let token = s.tokens[0].clone();
    // A unary message over the limit: RESOURCE_EXHAUSTED, the code gRPC clients retry on
    // (tonic's own answer is OUT_OF_RANGE).
    let mut rewards = pb::reward_service_client::RewardServiceClient::connect(s.grpc.clone())
        .await
        .unwrap()
        .max_encoding_message_size(8 << 20);
    let refused = rewards
        .score(authorized(
            pb::ScoreRequest {
                benchmark: "cgtest".into(),
                rollouts: vec![pb::Rollout {
                    item: "it00001".into(),
                    completion: "x".repeat(2 << 20),
                }],
                weights: None,
                coord_mode: String::new(),
                version: String::new(),
            },
            &token,
        ))
        .await
        .unwrap_err();
    assert_eq!(
        refused.code(),
        tonic::Code::ResourceExhausted,
        "{refused:?}"
    );

    // Every method the services serve is counted under its own name, none as `other`.
    let channel = tonic::transport::Channel::from_shared(s.grpc.clone())
        .unwrap()
        .connect()
        .await
        .unwrap();
    let mut submissions =
        pb::submission_service_client::SubmissionServiceClient::new(channel.clone());
    submissions
        .get_team(authorized(pb::GetTeamRequest {}, &token))
        .await
        .unwrap();
    submissions
        .list_submissions(authorized(
            pb::ListSubmissionsRequest {
                cursor: None,
                limit: None,
            },
            &token,
        ))
        .await
        .unwrap();
    let mut boards = pb::leaderboard_service_client::LeaderboardServiceClient::new(channel);
    let _ = boards
        .get_breakdown(pb::GetBreakdownRequest {
            benchmark: "cgtest".into(),
            by: "domain".into(),
            split: Some("sft".into()),
            version: None,
        })
        .await;
    let metrics = s.metrics_text().await;
    for method in [
        "/chronograph.v1.SubmissionService/GetTeam",
        "/chronograph.v1.SubmissionService/ListSubmissions",
        "/chronograph.v1.LeaderboardService/GetBreakdown",
        "/chronograph.v1.RewardService/Score",
    ] {
        assert!(
            metrics.contains(&format!("method=\"{method}\"")),
            "{method} is not counted by name"
        );
    }
    assert!(
        !metrics.contains("method=\"other\""),
        "a served method was counted as `other`"
    );
    s.stop().await;
}

/// Exactly one marked entry per round, whatever the interleaving: three submissions of one
/// team and model name, each marked at once through one of two servers on the same database
/// (on PostgreSQL, two servers; on SQLite one server takes them all).
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn entries_marked_at_once_through_two_servers_leave_one() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |_| {}).await;
    let token = s.tokens[0].clone();
    // The second server: its own Service over the same database, on its own listeners.
    let second = if s.on_postgres() {
        let mut config = chronograph::config::Config::default();
        if let chronograph::store::Location::Postgres(url) = &s.database {
            config.database.url = url.clone();
        }
        config.media.root = s.dir.path().join("media").to_string_lossy().into_owned();
        let store = chronograph::store::Store::connect(&s.database)
            .await
            .unwrap();
        let service = chronograph::service::Service::new(store, config);
        let http = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let grpc = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let base = format!("http://{}", http.local_addr().unwrap());
        tokio::spawn(chronograph::server::run(
            http,
            grpc,
            service,
            std::future::pending(),
        ));
        base
    } else {
        s.base.clone()
    };
    let pool = s.pool().await;
    for round in 0..16 {
        let model = format!("m{round}");
        let mut ids = Vec::new();
        for _ in 0..3 {
            let (code, _, reply) = s
                .post(
                    "/api/v1/benchmarks/cgtest/submissions",
                    Some(&token),
                    &submission_body("case-101", "sft", true, &model),
                )
                .await;
            assert_eq!(code, 201, "{reply}");
            ids.push(reply["id"].as_str().unwrap().to_string());
        }
        let tasks: Vec<_> = ids
            .iter()
            .enumerate()
            .map(|(i, id)| {
                let base = if i % 2 == 0 {
                    s.base.clone()
                } else {
                    second.clone()
                };
                let (client, token, id) = (s.client.clone(), token.clone(), id.clone());
                tokio::spawn(async move {
                    let r = client
                        .patch(format!("{base}/api/v1/submissions/{id}"))
                        .bearer_auth(token)
                        .json(&json!({"entry": true}))
                        .send()
                        .await
                        .unwrap();
                    r.status().as_u16()
                })
            })
            .collect();
        for t in tasks {
            assert_eq!(t.await.unwrap(), 200);
        }
        let marked: i64 = sqlx::query_scalar(
            "SELECT COUNT(*) FROM submissions WHERE entry = 1 AND entry_key = $1",
        )
        .bind(&model)
        .fetch_one(&pool)
        .await
        .unwrap();
        assert_eq!(marked, 1, "round {round}: {marked} entries marked");
    }
    // The database holds the rule itself: a second marked row of one name is refused.
    let doubled = sqlx::query(
        "UPDATE submissions SET entry = 1, entry_key = 'm0' WHERE entry = 0 AND split = 'sft'",
    )
    .execute(&pool)
    .await;
    assert!(doubled.is_err(), "the unique index let a second entry in");
    s.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn twelve_parallel_retries_of_one_keyed_request_are_one_201_and_eleven_replays() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |c| {
        // The changed-answers rule on, as deployed: a retry read it before the key's row.
        c.quotas.eval_min_changed = 20;
    })
    .await;
    let token = s.tokens[0].clone();
    let body = submission_body("case-101", "eval", true, "same");
    let tasks: Vec<_> = (0..12)
        .map(|_| {
            let req = s
                .client
                .post(s.url("/api/v1/benchmarks/cgtest/submissions"))
                .bearer_auth(&token)
                .header("Idempotency-Key", "one-key")
                .json(&body);
            tokio::spawn(async move {
                let r = req.send().await.unwrap();
                (r.status().as_u16(), r.json::<Value>().await.unwrap())
            })
        })
        .collect();
    let mut codes = Vec::new();
    let mut ids = std::collections::BTreeSet::new();
    for t in tasks {
        let (code, reply) = t.await.unwrap();
        assert!(code == 201 || code == 200, "{code} {reply}");
        codes.push(code);
        ids.insert(reply["id"].as_str().unwrap().to_string());
    }
    assert_eq!(codes.iter().filter(|&&c| c == 201).count(), 1, "{codes:?}");
    assert_eq!(ids.len(), 1, "{ids:?}");
    let (_, listing) = s.get_as("/api/v1/submissions?team=me", &token).await;
    assert_eq!(
        listing["submissions"].as_array().unwrap().len(),
        1,
        "{listing}"
    );
    // Another request under the key is still refused as a reuse, and a new one by the rule.
    let mut other = body.clone();
    other["model"]["name"] = json!("other");
    let (code, _, reply) = s
        .post(
            "/api/v1/benchmarks/cgtest/submissions",
            Some(&token),
            &other,
        )
        .await;
    assert_eq!(code, 422, "{reply}");
    s.stop().await;
}

#[test]
fn a_backup_killed_with_minus_9_leaves_no_file_where_the_backup_goes() {
    let dir = tempfile::tempdir().unwrap();
    // A database large enough that the copy takes a while: the demo bundle.
    let bundle = common::demo_bundle(dir.path());
    let out = command(dir.path())
        .arg("import")
        .arg(&bundle)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let backups = dir.path().join("backups");
    std::fs::create_dir_all(&backups).unwrap();
    let target = backups.join("cg-backup.db");
    let mut killed_while_writing = 0;
    for _ in 0..5 {
        let mut child = command(dir.path())
            .arg("backup")
            .arg("--out")
            .arg(&target)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        // Killed as soon as anything of the copy is on disk.
        let started = std::time::Instant::now();
        let mut seen = false;
        while started.elapsed() < Duration::from_secs(30) {
            if child.try_wait().unwrap().is_some() {
                break;
            }
            let written = std::fs::read_dir(&backups)
                .unwrap()
                .flatten()
                .any(|e| e.metadata().is_ok_and(|m| m.len() > 0));
            if written {
                seen = true;
                break;
            }
            std::thread::sleep(Duration::from_micros(200));
        }
        let _ = child.kill();
        let status = child.wait().unwrap();
        if seen && !status.success() {
            killed_while_writing += 1;
        }
        assert!(
            !target.exists() || status.success(),
            "a killed backup left {} behind",
            target.display()
        );
        let _ = std::fs::remove_file(&target);
    }
    assert!(
        killed_while_writing > 0,
        "no backup was killed while it wrote"
    );
    // The next backup removes what the killed ones left beside it, and writes a whole one.
    let out = command(dir.path())
        .arg("backup")
        .arg("--out")
        .arg(&target)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let left: Vec<String> = std::fs::read_dir(&backups)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(left, vec!["cg-backup.db".to_string()], "{left:?}");
}

/// A `serve` process on `dir`'s database with the demo loading on its first start.
fn demo_server(dir: &std::path::Path) -> (std::process::Child, String) {
    let mut c = command(dir);
    c.env("CHRONOGRAPH__DEMO__LOAD", "true");
    let (child, http, _) = common::spawn_server(c);
    (child, http)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_server_stopped_while_the_demo_loads_leaves_it_to_the_next_start() {
    let dir = tempfile::tempdir().unwrap();
    let client = reqwest::Client::new();
    let (mut child, http) = demo_server(dir.path());
    // Stopped (SIGTERM) once the benchmark is stored, while the baselines are still scored.
    let started = std::time::Instant::now();
    loop {
        assert!(
            started.elapsed() < Duration::from_secs(120),
            "the demo never appeared"
        );
        let listed = client.get(format!("{http}/api/v1/benchmarks")).send().await;
        if let Ok(r) = listed
            && let Ok(v) = r.json::<Value>().await
            && v["benchmarks"].as_array().is_some_and(|b| !b.is_empty())
        {
            break;
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    let board = |http: String| {
        let client = client.clone();
        async move {
            let r = client
                .get(format!(
                    "{http}/api/v1/benchmarks/chronograph-demo/leaderboard?split=eval"
                ))
                .send()
                .await
                .unwrap();
            r.json::<Value>().await.unwrap()["rows"]
                .as_array()
                .map_or(0, Vec::len)
        }
    };
    let rows_at_stop = board(http.clone()).await;
    let pid = child.id().to_string();
    assert!(
        std::process::Command::new("kill")
            .args(["-TERM", &pid])
            .status()
            .unwrap()
            .success()
    );
    let status = child.wait().unwrap();
    assert!(status.success(), "{status:?}");
    println!("stopped with {rows_at_stop} of the baselines stored");
    let staging: Vec<_> = std::fs::read_dir(dir.path().join("media"))
        .map(|d| {
            d.flatten()
                .filter(|e| e.file_name().to_string_lossy().starts_with(".demo-staging"))
                .collect()
        })
        .unwrap_or_default();
    assert!(
        staging.is_empty(),
        "the demo's staging folder was left behind"
    );

    // The next start finishes the load: every baseline, once.
    let (mut child, http) = demo_server(dir.path());
    let started = std::time::Instant::now();
    while client
        .get(format!("{http}/readyz"))
        .send()
        .await
        .map_or(true, |r| r.status() != 200)
    {
        assert!(started.elapsed() < Duration::from_secs(120), "never ready");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert_eq!(
        board(http.clone()).await,
        4,
        "the baselines of an interrupted demo load"
    );
    let _ = child.kill();
    let _ = child.wait();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn submit_says_what_happened_and_exits_2_on_every_refusal() {
    let dir = tempfile::tempdir().unwrap();
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |c| {
        c.quotas.eval_per_day = 1;
    })
    .await;
    // A second version of the benchmark: still one benchmark to the command line.
    let copy = dir.path().join("v2");
    std::fs::create_dir_all(&copy).unwrap();
    for f in ["samples.jsonl", "items.jsonl"] {
        std::fs::copy(conformance("case-101").join("bundle").join(f), copy.join(f)).unwrap();
    }
    let mut info: Value = serde_json::from_str(
        &std::fs::read_to_string(conformance("case-101").join("bundle/benchmark.json")).unwrap(),
    )
    .unwrap();
    info["version"] = json!("2.0");
    std::fs::write(copy.join("benchmark.json"), info.to_string()).unwrap();
    let bundle = chronograph::bundle::load(&copy).unwrap();
    s.service.store().import(&bundle, &[]).await.unwrap();

    let submit = |extra: &[&str]| {
        let split = extra[1];
        let file = match split {
            "eval" => "predictions.jsonl".to_string(),
            other => format!("predictions-{other}.jsonl"),
        };
        let mut c = std::process::Command::new(common::binary());
        c.current_dir(dir.path())
            .env("CHRONOGRAPH_TOKEN", &s.tokens[0])
            .args(["submit", "--server", &s.base])
            .arg(conformance("case-101").join(file))
            .args(extra);
        c.output().unwrap()
    };
    let first = submit(&["--split", "eval", "--model", "m", "--public"]);
    let said = String::from_utf8_lossy(&first.stdout).into_owned()
        + &String::from_utf8_lossy(&first.stderr);
    assert!(first.status.success(), "{said}");
    assert!(!said.contains("benchmarks ("), "{said}");

    // Public, but another submission of the name is the team's entry: it says so, not "private".
    let second = submit(&["--split", "sft", "--model", "e", "--public"]);
    assert!(second.status.success());
    let out = String::from_utf8_lossy(&second.stdout).into_owned();
    let id = out
        .lines()
        .find_map(|l| l.strip_prefix("submission: "))
        .unwrap();
    let (code, _) = s
        .patch(
            &format!("/api/v1/submissions/{id}"),
            &s.tokens[0],
            &json!({"entry": true}),
        )
        .await;
    assert_eq!(code, 200);
    let third = submit(&["--split", "sft", "--model", "e", "--public"]);
    let out = String::from_utf8_lossy(&third.stdout).into_owned();
    assert!(out.contains("rank: none (public, but not ranked"), "{out}");
    assert!(!out.contains("private"), "{out}");

    // A quota refusal is a refused request: exit 2, as a 422 is.
    let refused = submit(&["--split", "eval", "--model", "m2", "--public"]);
    assert_eq!(
        refused.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&refused.stderr)
    );
    assert!(String::from_utf8_lossy(&refused.stderr).contains("429"));

    // An NDJSON metadata line of the wrong shape: the error speaks JSON, not Rust.
    let r = s
        .client
        .post(s.url("/api/v1/benchmarks/cgtest/submissions"))
        .bearer_auth(&s.tokens[0])
        .header("Content-Type", "application/x-ndjson")
        .body("\"split\"\n{\"item\": \"it00001\", \"answer\": \"A\"}\n")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 422);
    let text = r.text().await.unwrap();
    assert!(
        !text.contains("struct") && !text.contains("SubmissionMeta"),
        "{text}"
    );
    assert!(text.contains("a JSON object"), "{text}");
    s.stop().await;
}

/// Cancellation, where it happens: the scorer checks the stop flag between items. At the
/// default bounds a whole request is too little work to stop in a test over sockets (the
/// largest 64 MiB `/score` body is well under a second, docs/benchmarks.md), so the flag is
/// checked here, on the scorer the server runs.
#[test]
fn scoring_stops_between_items_once_its_stop_flag_is_set() {
    use chronograph::metrics::{ScoringSet, params::MetricParams};
    use std::sync::atomic::AtomicBool;
    let bundle = chronograph::bundle::load(&conformance("case-101").join("bundle")).unwrap();
    let set = ScoringSet::new(&bundle.items, MetricParams::default());
    let records = read_jsonl(&conformance("case-101").join("predictions-sft.jsonl"));
    let bodies: Vec<(usize, chronograph::domain::PredictionBody)> = records
        .into_iter()
        .map(|r| {
            let p = chronograph::submission::record_from_value(r, "p", 1).unwrap();
            (set.position(&p.item).unwrap(), p.body)
        })
        .collect();
    let by_pos = bodies.iter().map(|(p, b)| (*p, b)).collect();
    let split = chronograph::domain::Split::Sft;
    let coord = chronograph::domain::CoordMode::Norm01;
    let whole = chronograph::metrics::score_split(&set, split, &by_pos, coord);
    let running = AtomicBool::new(false);
    let scored = chronograph::metrics::score_split_until(&set, split, &by_pos, coord, &running);
    assert_eq!(scored.as_ref(), Some(&whole));
    let stopped = AtomicBool::new(true);
    assert!(
        chronograph::metrics::score_split_until(&set, split, &by_pos, coord, &stopped).is_none()
    );
}

/// A large body is parsed on the blocking pool: with one async worker, a `/healthz` sent while
/// a 60 MB body is parsed is answered before that body's reply (parsed on the worker, as
/// before, it waited for the whole parse).
#[tokio::test(flavor = "multi_thread", worker_threads = 1)]
async fn a_large_body_is_parsed_off_the_async_worker() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |_| {}).await;
    // A JSON document of some 60 MB that fails at its very end: all parse, no other work.
    let mut body = String::from("{\"split\": \"sft\", \"predictions\": [");
    let record = json!({"item": "it00001", "answer": "A", "note": "x".repeat(200)}).to_string();
    while body.len() < 60 << 20 {
        body.push_str(&record);
        body.push(',');
    }
    body.push_str("]]");
    let addr = s.base.trim_start_matches("http://").to_string();
    let token = s.tokens[0].clone();
    let sent = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let sent_flag = sent.clone();
    let big = tokio::spawn(async move {
        let mut tcp = tokio::net::TcpStream::connect(&addr).await.unwrap();
        tcp.write_all(
            format!(
                "POST /api/v1/benchmarks/cgtest/score HTTP/1.1\r\nHost: x\r\n\
                 Authorization: Bearer {token}\r\nContent-Type: application/json\r\n\
                 Content-Length: {}\r\n\r\n",
                body.len()
            )
            .as_bytes(),
        )
        .await
        .unwrap();
        tcp.write_all(body.as_bytes()).await.unwrap();
        sent_flag.store(true, std::sync::atomic::Ordering::SeqCst);
        let mut reply = vec![0u8; 64];
        let n = tcp.read(&mut reply).await.unwrap();
        (
            std::time::Instant::now(),
            String::from_utf8_lossy(&reply[..n]).into_owned(),
        )
    });
    // Asked once the body is sent: the big request is then being read or parsed.
    let mut answered = None;
    while !big.is_finished() {
        tokio::time::sleep(Duration::from_millis(5)).await;
        if !sent.load(std::sync::atomic::Ordering::SeqCst) {
            continue;
        }
        if let Ok(r) = s.client.get(s.url("/healthz")).send().await
            && r.status() == 200
            && !big.is_finished()
        {
            answered = Some(std::time::Instant::now());
        }
    }
    let (replied, reply) = big.await.unwrap();
    assert!(reply.starts_with("HTTP/1.1 400"), "{reply}");
    let answered = answered.expect("no /healthz was answered while the body was parsed");
    assert!(answered < replied);
    s.stop().await;
}

/// The first load of one version's scoring set makes only that version's callers wait: a
/// small version's set is ready while the demo's (thousands of items) still loads.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn one_versions_first_load_does_not_stall_another() {
    let dir = tempfile::tempdir().unwrap();
    let bundle = common::demo_bundle(dir.path());
    let s = TestServer::start(&[bundle, conformance("case-101").join("bundle")], 1, |_| {}).await;
    let store = s.service.store();
    let demo = store.version("chronograph-demo", None).await.unwrap();
    let small = store.version("cgtest", None).await.unwrap();
    let (service, large) = (s.service.clone(), demo.clone());
    let big = tokio::spawn(async move {
        service.scoring_set(&large).await.unwrap();
        std::time::Instant::now()
    });
    tokio::time::sleep(Duration::from_millis(20)).await;
    assert!(!big.is_finished(), "the demo's set loaded too fast to tell");
    s.service.scoring_set(&small).await.unwrap();
    let small_ready = std::time::Instant::now();
    let big_ready = big.await.unwrap();
    assert!(
        small_ready < big_ready,
        "the small version waited for the demo's load"
    );
    // Loaded once, whoever asks.
    let (a, b) = tokio::join!(s.service.scoring_set(&demo), s.service.scoring_set(&demo));
    assert!(std::sync::Arc::ptr_eq(&a.unwrap(), &b.unwrap()));
    s.stop().await;
}

/// What the trace bounds do not cover, bounded too: a completion over 1 MiB reads as empty, an
/// answer text over 64 KiB is no answer, a body of short JSON values is refused before it is
/// parsed (it grew 35-fold in memory), and a reward request holds at most
/// `rewards.max_rollouts` rollouts of at most `rewards.max_text_kb` each, over both transports.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn answers_bodies_and_reward_batches_are_bounded_too() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |c| {
        c.rewards.max_rollouts = 8;
    })
    .await;
    let token = s.tokens[0].clone();
    let record = |output: String| json!({"item": "it00001", "output": output});
    let correct = score_one(&s, record("<answer>A</answer>".into())).await;
    for output in [
        // An answer block over 64 KiB.
        format!("<answer>A{}</answer>", " ".repeat(70_000)),
        // A completion over 1 MiB of tags (60 MB of them cost ten seconds of CPU).
        "<answer>".repeat(140_000),
    ] {
        let r = score_one(&s, record(output)).await;
        assert_eq!(r["parsed"], false, "{r}");
        assert_eq!(r["answer"], 0.0, "{r}");
    }
    // The same item answered within the bounds is read.
    assert_eq!(correct["parsed"], true, "{correct}");

    // `[1,1,1,…]`: two bytes a value; refused with a 413 before parsing.
    let mut body = submission_body("case-101", "sft", false, "numbers");
    body["predictions"] = json!([{"item": "it00001", "answer": vec![1; 300_000]}]);
    let (code, _, reply) = s
        .post("/api/v1/benchmarks/cgtest/score", Some(&token), &body)
        .await;
    assert_eq!(code, 413, "{reply}");

    // Reward batches: too many rollouts, or one completion too long.
    let mut rewards = pb::reward_service_client::RewardServiceClient::connect(s.grpc.clone())
        .await
        .unwrap()
        .max_encoding_message_size(64 << 20);
    let request = |n: usize, completion: String| pb::ScoreRequest {
        benchmark: "cgtest".into(),
        rollouts: (0..n)
            .map(|_| pb::Rollout {
                item: "it00001".into(),
                completion: completion.clone(),
            })
            .collect(),
        weights: None,
        coord_mode: String::new(),
        version: String::new(),
    };
    for (n, completion) in [
        (9, "<answer>A</answer>".to_string()),
        (1, "x".repeat(1 << 21)),
    ] {
        let refused = rewards
            .score(authorized(request(n, completion), &token))
            .await
            .unwrap_err();
        assert_eq!(
            refused.code(),
            tonic::Code::ResourceExhausted,
            "{refused:?}"
        );
    }
    let ok = rewards
        .score(authorized(request(8, "<answer>A</answer>".into()), &token))
        .await;
    assert!(ok.is_ok(), "{ok:?}");
    let (code, _, reply) = s
        .post(
            &format!("/get_reward?token={token}"),
            None,
            &json!({"query": vec!["<answer>A</answer>"; 9], "labels": vec!["it00001"; 9]}),
        )
        .await;
    assert_eq!(code, 413, "{reply}");
    s.stop().await;
}
