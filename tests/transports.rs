//! The rules both transports share, checked over both: one bearer parser (a malformed
//! `Authorization` is refused alike over HTTP and gRPC, never read as an anonymous call), one
//! visibility rule (what a caller cannot read does not exist for changing either), and a
//! submission's change by its owner as one transaction (it lands whole or not at all). And what
//! a client sends cannot steer the answer: two `Authorization` headers are refused rather than
//! one chosen, an error quotes the request within bounds, a model's text holds no control
//! characters, an Idempotency-Key is one header. And each use case both offer answers the same
//! over both: items and prompts, leaderboards and breakdowns, the benchmarks, a team and its
//! submissions.

use chronograph_testkit as common;

use chronograph::grpc::pb;
use common::{TestServer, conformance, submission_body};
use pb::submission_service_client::SubmissionServiceClient;
use serde_json::{Value, json};
use tonic::Code;
use tonic::metadata::MetadataValue;
use tonic::transport::Channel;

const SUBMISSIONS: &str = "/api/v1/benchmarks/cgtest/submissions";

async fn case101() -> TestServer {
    TestServer::start(&[conformance("case-101").join("bundle")], 2, |_| {}).await
}

async fn submissions(s: &TestServer) -> SubmissionServiceClient<Channel> {
    let channel = Channel::from_shared(s.grpc.clone())
        .unwrap()
        .connect()
        .await
        .unwrap();
    SubmissionServiceClient::new(channel)
}

/// A GetSubmission request with this `authorization` entry (none when `None`).
fn get_request(id: &str, authorization: Option<&str>) -> tonic::Request<pb::GetSubmissionRequest> {
    let mut r = tonic::Request::new(pb::GetSubmissionRequest { id: id.into() });
    if let Some(value) = authorization {
        r.metadata_mut()
            .insert("authorization", MetadataValue::try_from(value).unwrap());
    }
    r
}

/// Submits case-101's sft predictions as `token`; returns the submission's id.
async fn submit(s: &TestServer, token: &str, public: bool, model: &str) -> String {
    let (status, _, reply) = s
        .post(
            SUBMISSIONS,
            Some(token),
            &submission_body("case-101", "sft", public, model),
        )
        .await;
    assert_eq!(status, 201, "{reply}");
    reply["id"].as_str().unwrap().to_string()
}

async fn get_with(s: &TestServer, path: &str, authorization: &str) -> u16 {
    s.client
        .get(s.url(path))
        .header("authorization", authorization)
        .send()
        .await
        .unwrap()
        .status()
        .as_u16()
}

#[tokio::test]
async fn a_malformed_authorization_is_unauthenticated_over_both_transports() {
    let s = case101().await;
    let id = submit(&s, &s.tokens[0], true, "Model A").await;
    let path = format!("/api/v1/submissions/{id}");
    let mut grpc = submissions(&s).await;

    // A public submission reads without a token, over both.
    assert_eq!(s.get(&path).await.0, 200);
    grpc.get_submission(get_request(&id, None)).await.unwrap();

    for malformed in [
        "Basic dGVhbTpwdw==",
        "Bearer ",
        "Bearer    ",
        "Token abc",
        "bearer",
    ] {
        assert_eq!(
            get_with(&s, &path, malformed).await,
            401,
            "HTTP, `{malformed}`"
        );
        let refused = grpc
            .get_submission(get_request(&id, Some(malformed)))
            .await
            .expect_err(malformed);
        assert_eq!(refused.code(), Code::Unauthenticated, "gRPC, `{malformed}`");
    }
    // A well-formed token that is not a team's is refused alike too, and the 401 says which
    // scheme it wants (RFC 6750 § 3).
    assert_eq!(get_with(&s, &path, "Bearer nope").await, 401);
    let answer = reqwest::Client::new()
        .get(s.url(&path))
        .header("authorization", "Bearer nope")
        .send()
        .await
        .unwrap();
    assert_eq!(
        answer.headers()["www-authenticate"],
        "Bearer realm=\"chronograph\""
    );
    let refused = grpc
        .get_submission(get_request(&id, Some("Bearer nope")))
        .await
        .unwrap_err();
    assert_eq!(refused.code(), Code::Unauthenticated);
    s.stop().await;
}

#[tokio::test]
async fn a_hidden_or_private_submission_is_absent_for_reading_and_for_changing() {
    let s = case101().await;
    let (a, b) = (s.tokens[0].clone(), s.tokens[1].clone());
    let mut grpc = submissions(&s).await;
    let bearer_b = format!("Bearer {b}");

    // Public and visible: another team reads it, and may not change it (403: it can see it).
    let id = submit(&s, &a, true, "Model A").await;
    let path = format!("/api/v1/submissions/{id}");
    assert_eq!(s.get_as(&path, &b).await.0, 200);
    let (status, body) = s.patch(&path, &b, &json!({"name": "mine now"})).await;
    assert_eq!(
        (status, body["error"]["code"].as_str()),
        (403, Some("forbidden")),
        "{body}"
    );

    // Hidden by an administrator: 404 to the other team on GET and PATCH alike, over both
    // transports, exactly as for an id that does not exist; its own team still sees it.
    s.service.set_flags(&id, None, Some(true)).await.unwrap();
    let missing = "/api/v1/submissions/sub_000000000000000000000000";
    let (absent_status, absent) = s.patch(missing, &b, &json!({"name": "x"})).await;
    assert_eq!(absent_status, 404);
    assert_eq!(s.get_as(&path, &b).await.0, 404);
    let (status, body) = s.patch(&path, &b, &json!({"name": "mine now"})).await;
    assert_eq!(status, 404, "{body}");
    assert_eq!(
        body["error"]["message"]
            .as_str()
            .map(|m| m.replace(&id, "ID")),
        absent["error"]["message"]
            .as_str()
            .map(|m| m.replace("sub_000000000000000000000000", "ID"))
    );
    let refused = grpc
        .get_submission(get_request(&id, Some(&bearer_b)))
        .await
        .unwrap_err();
    assert_eq!(refused.code(), Code::NotFound);
    assert_eq!(s.get_as(&path, &a).await.0, 200);

    // Private: the same answers.
    let private = submit(&s, &a, false, "Model B").await;
    let path = format!("/api/v1/submissions/{private}");
    assert_eq!(s.get_as(&path, &b).await.0, 404);
    assert_eq!(s.patch(&path, &b, &json!({"public": true})).await.0, 404);
    let refused = grpc
        .get_submission(get_request(&private, Some(&bearer_b)))
        .await
        .unwrap_err();
    assert_eq!(refused.code(), Code::NotFound);
    s.stop().await;
}

#[tokio::test]
async fn a_change_to_a_submission_lands_whole_or_not_at_all() {
    let s = case101().await;
    let a = s.tokens[0].clone();
    let id = submit(&s, &a, false, "Model A").await;
    let path = format!("/api/v1/submissions/{id}");

    // The last write of the change fails (a trigger of the test refuses the entry flag), after
    // the visibility and the name were written in the same request.
    if s.on_postgres() {
        // The injected failure is a SQLite trigger.
        return;
    }
    let db = s.dir.path().join("chronograph.db");
    let options = sqlx::sqlite::SqliteConnectOptions::new().filename(&db);
    let pool = sqlx::SqlitePool::connect_with(options).await.unwrap();
    sqlx::query(
        "CREATE TRIGGER refuse_entry BEFORE UPDATE OF entry ON submissions
         BEGIN SELECT RAISE(ABORT, 'injected failure'); END",
    )
    .execute(&pool)
    .await
    .unwrap();
    let change = json!({"public": true, "name": "Model A v2", "entry": true});
    let (status, body) = s.patch(&path, &a, &change).await;
    assert_eq!(status, 500, "{body}");
    assert!(
        !body.to_string().contains("injected"),
        "a 500 tells nothing: {body}"
    );

    // Nothing of it landed.
    let (status, view) = s.get_as(&path, &a).await;
    assert_eq!(status, 200);
    assert_eq!(
        (&view["public"], &view["model"]["name"]),
        (&Value::Bool(false), &json!("Model A")),
        "a failed change left part of itself behind: {view}"
    );

    // Without the failure the same change lands whole.
    sqlx::query("DROP TRIGGER refuse_entry")
        .execute(&pool)
        .await
        .unwrap();
    let (status, view) = s.patch(&path, &a, &change).await;
    assert_eq!(status, 200, "{view}");
    assert_eq!(
        (&view["public"], &view["model"]["name"]),
        (&Value::Bool(true), &json!("Model A v2"))
    );
    pool.close().await;
    s.stop().await;
}

#[tokio::test]
async fn two_authorization_headers_are_refused_over_both_transports() {
    let s = case101().await;
    let (a, b) = (s.tokens[0].clone(), s.tokens[1].clone());
    let private = submit(&s, &a, false, "Model A").await;
    let path = format!("/api/v1/submissions/{private}");
    let mut grpc = submissions(&s).await;

    // Either order: which copy a server reads must not choose the team.
    for (first, second) in [(&a, &b), (&b, &a)] {
        let status = s
            .client
            .get(s.url(&path))
            .header("authorization", format!("Bearer {first}"))
            .header("authorization", format!("Bearer {second}"))
            .send()
            .await
            .unwrap()
            .status();
        assert_eq!(status, 401, "HTTP, two Authorization headers");
        let mut r = get_request(&private, Some(&format!("Bearer {first}")));
        r.metadata_mut().append(
            "authorization",
            MetadataValue::try_from(format!("Bearer {second}")).unwrap(),
        );
        let refused = grpc.get_submission(r).await.unwrap_err();
        assert_eq!(refused.code(), Code::Unauthenticated, "gRPC, two entries");
    }
    // One is read as before.
    assert_eq!(s.get_as(&path, &a).await.0, 200);
    s.stop().await;
}

#[tokio::test]
async fn an_error_quotes_what_the_client_sent_within_bounds_over_both_transports() {
    let s = case101().await;
    let long = "s".repeat(10_000);
    let (status, body) = s.get(&format!("/api/v1/submissions/{long}")).await;
    assert_eq!(status, 404);
    let message = body["error"]["message"].as_str().unwrap();
    assert!(
        message.chars().count() <= 1025 && message.ends_with('…'),
        "{} characters",
        message.chars().count()
    );
    let mut grpc = submissions(&s).await;
    let refused = grpc
        .get_submission(get_request(&long, None))
        .await
        .unwrap_err();
    assert_eq!(refused.code(), Code::NotFound, "{}", refused.message());
    assert!(
        refused.message().len() <= 4 * 1025,
        "{}",
        refused.message().len()
    );
    s.stop().await;
}

#[tokio::test]
async fn a_model_text_with_control_characters_is_refused_naming_the_field() {
    let s = case101().await;
    let a = s.tokens[0].clone();
    // An escape sequence would reach an operator's terminal through `chronograph leaderboard`.
    for name in ["esc\u{1b}[31mRED\u{1b}[0m", "two\nlines", "rtl\u{202e}txt"] {
        let mut body = submission_body("case-101", "sft", false, name);
        let (status, _, reply) = s.post(SUBMISSIONS, Some(&a), &body).await;
        assert_eq!(status, 422, "{name:?}: {reply}");
        assert_eq!(
            reply["error"]["details"][0]["field"], "model.name",
            "{reply}"
        );
        body["model"]["name"] = json!("fine");
        body["model"]["kind"] = json!("bell\u{7}");
        let (status, _, reply) = s.post(SUBMISSIONS, Some(&a), &body).await;
        assert_eq!(status, 422, "{reply}");
        assert_eq!(
            reply["error"]["details"][0]["field"], "model.kind",
            "{reply}"
        );
    }
    // A description may break lines.
    let mut body = submission_body("case-101", "sft", false, "Model A");
    body["model"]["description"] = json!("line one\nline two");
    let (status, _, reply) = s.post(SUBMISSIONS, Some(&a), &body).await;
    assert_eq!(status, 201, "{reply}");
    let path = format!("/api/v1/submissions/{}", reply["id"].as_str().unwrap());
    // A change of name is held to the same rule, and changes nothing when refused.
    let (status, reply) = s
        .patch(&path, &a, &json!({"name": "x\u{1b}]0;title\u{7}"}))
        .await;
    assert_eq!(status, 422, "{reply}");
    assert_eq!(reply["error"]["details"][0]["field"], "name", "{reply}");
    assert_eq!(s.get_as(&path, &a).await.1["model"]["name"], "Model A");
    s.stop().await;
}

#[tokio::test]
async fn an_idempotency_key_is_one_header_of_1_to_200_characters() {
    let s = case101().await;
    let body = submission_body("case-101", "sft", false, "Model A");
    let send = |keys: &'static [&'static str]| {
        let mut req = s
            .client
            .post(s.url(SUBMISSIONS))
            .bearer_auth(&s.tokens[0])
            .json(&body);
        for k in keys {
            req = req.header("idempotency-key", *k);
        }
        req.send()
    };
    for keys in [&[""][..], &["one", "two"][..]] {
        let r = send(keys).await.unwrap();
        let status = r.status().as_u16();
        let reply: Value = r.json().await.unwrap();
        assert_eq!(status, 400, "{keys:?}: {reply}");
    }
    assert_eq!(send(&["k-1"]).await.unwrap().status(), 201);
    assert_eq!(send(&["k-1"]).await.unwrap().status(), 200);
    s.stop().await;
}

/// The items of a split read through every page of the HTTP listing.
async fn http_items(s: &TestServer, query: &str) -> Vec<Value> {
    let mut out = Vec::new();
    let mut cursor: Option<String> = None;
    loop {
        let after = cursor.map(|c| format!("&cursor={c}")).unwrap_or_default();
        let (status, page) = s
            .get(&format!(
                "/api/v1/benchmarks/cgtest/items?{query}&limit=500{after}"
            ))
            .await;
        assert_eq!(status, 200, "{page}");
        out.extend(page["items"].as_array().unwrap().iter().cloned());
        match page["next_cursor"].as_str() {
            Some(c) => cursor = Some(c.to_string()),
            None => return out,
        }
    }
}

async fn benchmarks_client(
    s: &TestServer,
) -> pb::benchmark_service_client::BenchmarkServiceClient<Channel> {
    pb::benchmark_service_client::BenchmarkServiceClient::connect(s.grpc.clone())
        .await
        .unwrap()
}

async fn boards_client(
    s: &TestServer,
) -> pb::leaderboard_service_client::LeaderboardServiceClient<Channel> {
    pb::leaderboard_service_client::LeaderboardServiceClient::connect(s.grpc.clone())
        .await
        .unwrap()
}

#[tokio::test]
async fn items_and_their_prompts_are_the_same_over_both_transports() {
    let s = case101().await;
    let mut grpc = benchmarks_client(&s).await;
    // A filter, and a prompt with the default coordinate convention.
    let http = http_items(&s, "split=sft&horizon=short").await;
    let mut stream = grpc
        .list_items(pb::ListItemsRequest {
            benchmark: "cgtest".into(),
            split: Some("sft".into()),
            horizon: Some("short".into()),
            prompt_style: Some("think".into()),
            ..Default::default()
        })
        .await
        .unwrap()
        .into_inner();
    let mut streamed = Vec::new();
    while let Some(item) = stream.message().await.unwrap() {
        streamed.push(item);
    }
    assert!(!http.is_empty());
    let ids = |v: &[Value]| -> Vec<String> {
        v.iter()
            .map(|i| i["id"].as_str().unwrap().to_string())
            .collect()
    };
    assert_eq!(
        ids(&http),
        streamed.iter().map(|i| i.id.clone()).collect::<Vec<_>>()
    );
    for item in streamed.iter().take(5) {
        let (status, prompt) = s
            .get(&format!(
                "/api/v1/benchmarks/cgtest/items/{}/prompt?style=think",
                item.id
            ))
            .await;
        assert_eq!(status, 200, "{prompt}");
        let sent = item.prompt.as_ref().unwrap();
        assert_eq!(sent.text, prompt["text"].as_str().unwrap(), "{}", item.id);
        assert_eq!(sent.style, "think");
        assert_eq!(sent.coord_mode, prompt["coord_mode"].as_str().unwrap());
        assert_eq!(sent.coord_mode, "norm01");
    }
    // One item with a convention named, over both.
    let id = streamed[0].id.clone();
    let one = grpc
        .get_item(pb::GetItemRequest {
            benchmark: "cgtest".into(),
            id: id.clone(),
            prompt_style: Some("direct".into()),
            coord_mode: Some("pixels".into()),
            version: None,
        })
        .await
        .unwrap()
        .into_inner();
    let (_, prompt) = s
        .get(&format!(
            "/api/v1/benchmarks/cgtest/items/{id}/prompt?coord_mode=pixels"
        ))
        .await;
    let sent = one.prompt.unwrap();
    assert_eq!(sent.text, prompt["text"].as_str().unwrap());
    assert_eq!(
        (sent.style.as_str(), sent.coord_mode.as_str()),
        ("direct", "pixels")
    );
    // A bad value is refused over both, naming the field.
    let (status, body) = s.get("/api/v1/benchmarks/cgtest/items?split=nope").await;
    assert_eq!(status, 400);
    assert!(
        body["error"]["message"]
            .as_str()
            .unwrap()
            .starts_with("query parameter `split`: "),
        "{body}"
    );
    let refused = grpc
        .list_items(pb::ListItemsRequest {
            benchmark: "cgtest".into(),
            split: Some("nope".into()),
            ..Default::default()
        })
        .await
        .unwrap_err();
    assert_eq!(refused.code(), Code::InvalidArgument);
    assert!(
        refused.message().starts_with("split: "),
        "{}",
        refused.message()
    );
    s.stop().await;
}

#[tokio::test]
async fn a_leaderboard_and_its_breakdown_are_the_same_over_both_transports() {
    let s = case101().await;
    submit(&s, &s.tokens[0], true, "Model A").await;
    submit(&s, &s.tokens[1], true, "Model B").await;
    let mut grpc = boards_client(&s).await;
    // The split's default is eval over both; sft with a filter is the same board over both.
    for (query, split, horizon) in [
        ("", None, None),
        ("split=sft&horizon=short", Some("sft"), Some("short")),
    ] {
        let (status, http) = s
            .get(&format!("/api/v1/benchmarks/cgtest/leaderboard?{query}"))
            .await;
        assert_eq!(status, 200, "{http}");
        let board = grpc
            .get_leaderboard(pb::GetLeaderboardRequest {
                benchmark: "cgtest".into(),
                split: split.map(str::to_string),
                horizon: horizon.map(str::to_string),
                ..Default::default()
            })
            .await
            .unwrap()
            .into_inner();
        assert_eq!(board.split, http["split"].as_str().unwrap(), "{query}");
        assert_eq!(board.fingerprint, http["fingerprint"].as_str().unwrap());
        let rows = http["rows"].as_array().unwrap();
        assert_eq!(board.rows.len(), rows.len(), "{query}");
        for (sent, row) in board.rows.iter().zip(rows) {
            assert_eq!(sent.submission, row["submission"].as_str().unwrap());
            assert_eq!(
                sent.row.as_ref().unwrap().overall,
                row["row"]["overall"].as_f64(),
                "{query}"
            );
        }
    }
    // A breakdown: the split's default is eval over both.
    let (status, http) = s.get("/api/v1/benchmarks/cgtest/breakdown?by=domain").await;
    assert_eq!(status, 200, "{http}");
    let reply = grpc
        .get_breakdown(pb::GetBreakdownRequest {
            benchmark: "cgtest".into(),
            by: "domain".into(),
            split: None,
            version: None,
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(
        (reply.split.as_str(), reply.by.as_str()),
        ("eval", "domain")
    );
    assert_eq!(reply.split, http["split"].as_str().unwrap());
    assert_eq!(reply.fingerprint, http["fingerprint"].as_str().unwrap());
    assert_eq!(reply.rows.len(), http["rows"].as_array().unwrap().len());
    // The facet is required over both.
    let (status, body) = s.get("/api/v1/benchmarks/cgtest/breakdown").await;
    assert_eq!(status, 400);
    assert_eq!(
        body["error"]["message"],
        "query parameter `by` is required: source, template, domain, horizon or grounding"
    );
    let refused = grpc
        .get_breakdown(pb::GetBreakdownRequest {
            benchmark: "cgtest".into(),
            ..Default::default()
        })
        .await
        .unwrap_err();
    assert_eq!(refused.code(), Code::InvalidArgument);
    s.stop().await;
}

/// `message` with the bearer `token` in its metadata.
fn authed<T>(message: T, token: &str) -> tonic::Request<T> {
    let mut r = tonic::Request::new(message);
    r.metadata_mut().insert(
        "authorization",
        MetadataValue::try_from(format!("Bearer {token}")).unwrap(),
    );
    r
}

#[tokio::test]
async fn the_benchmarks_a_team_and_its_submissions_are_the_same_over_both_transports() {
    let s = case101().await;
    let token = s.tokens[0].clone();
    let first = submit(&s, &token, false, "Model A").await;
    let second = submit(&s, &token, true, "Model B").await;

    // The benchmarks: ids, versions, item counts by split.
    let (status, http) = s.get("/api/v1/benchmarks").await;
    assert_eq!(status, 200, "{http}");
    let grpc = benchmarks_client(&s)
        .await
        .list_benchmarks(pb::ListBenchmarksRequest::default())
        .await
        .unwrap()
        .into_inner();
    let http_list = http["benchmarks"].as_array().unwrap();
    assert_eq!(http_list.len(), grpc.benchmarks.len());
    for (h, g) in http_list.iter().zip(&grpc.benchmarks) {
        assert_eq!(h["id"], g.id.as_str());
        assert_eq!(h["version"], g.version.as_str());
        assert_eq!(h["current"], g.current);
        for (split, count) in &g.splits {
            assert_eq!(h["splits"][split], *count, "{split}");
        }
    }

    // The team: its quota per split, as used by the two submissions.
    let (status, me) = s.get_as("/api/v1/teams/me", &token).await;
    assert_eq!(status, 200, "{me}");
    let team = submissions(&s)
        .await
        .get_team(authed(pb::GetTeamRequest {}, &token))
        .await
        .unwrap()
        .into_inner();
    assert_eq!(me["team"], team.team.as_str());
    let quotas = me["quotas"].as_array().unwrap();
    assert_eq!(quotas.len(), team.quotas.len());
    for (h, g) in quotas.iter().zip(&team.quotas) {
        assert_eq!(h["split"], g.split.as_str());
        assert_eq!(h["used_today"], g.used_today);
        assert_eq!(h["used_total"], g.used_total);
        assert_eq!(h["left_today"].as_u64(), g.left_today);
    }

    // Its submissions, newest first, one page of one and the next.
    let (status, page) = s
        .get_as("/api/v1/submissions?team=me&limit=1", &token)
        .await;
    assert_eq!(status, 200, "{page}");
    let grpc_page = submissions(&s)
        .await
        .list_submissions(authed(
            pb::ListSubmissionsRequest {
                cursor: None,
                limit: Some(1),
            },
            &token,
        ))
        .await
        .unwrap()
        .into_inner();
    assert_eq!(page["submissions"][0]["id"], second.as_str());
    assert_eq!(grpc_page.submissions[0].id, second);
    assert_eq!(page["next_cursor"], second.as_str());
    assert_eq!(grpc_page.next_cursor.as_deref(), Some(second.as_str()));
    let (_, next) = s
        .get_as(
            &format!("/api/v1/submissions?team=me&limit=1&cursor={second}"),
            &token,
        )
        .await;
    let grpc_next = submissions(&s)
        .await
        .list_submissions(authed(
            pb::ListSubmissionsRequest {
                cursor: Some(second.clone()),
                limit: Some(1),
            },
            &token,
        ))
        .await
        .unwrap()
        .into_inner();
    assert_eq!(next["submissions"][0]["id"], first.as_str());
    assert_eq!(grpc_next.submissions[0].id, first);
    // A cursor that is not one of the team's is refused alike.
    let (status, bad) = s
        .get_as("/api/v1/submissions?team=me&cursor=sub_nope", &token)
        .await;
    assert_eq!(status, 400, "{bad}");
    let refused = submissions(&s)
        .await
        .list_submissions(authed(
            pb::ListSubmissionsRequest {
                cursor: Some("sub_nope".into()),
                limit: None,
            },
            &token,
        ))
        .await
        .unwrap_err();
    assert_eq!(refused.code(), Code::InvalidArgument);
    assert_eq!(bad["error"]["message"], refused.message());
}
