//! Garbage in, over HTTP and gRPC: every request below must get a clear 4xx in the one error
//! shape (or the matching gRPC status), never a 5xx; the server stays up; nothing stored
//! changes (the leaderboard, the submissions and the database's row counts are compared before
//! and after).

use chronograph_testkit as common;

use chronograph::grpc::pb;
use common::{TestServer, conformance, submission_body};
use pb::reward_service_client::RewardServiceClient;
use pb::submission_service_client::SubmissionServiceClient;
use serde_json::{Value, json};
use tonic::Code;
use tonic::metadata::MetadataValue;

const B: &str = "/api/v1/benchmarks/cgtest";

/// One bad request: what is sent, and the status it must get.
struct Case {
    name: &'static str,
    method: &'static str,
    path: String,
    token: Option<String>,
    content_type: &'static str,
    body: Vec<u8>,
    status: u16,
}

fn deep(n: usize) -> String {
    format!("{}{}", "[".repeat(n), "]".repeat(n))
}

async fn counts(s: &TestServer) -> Vec<i64> {
    let pool = s.pool().await;
    let mut out = Vec::new();
    for query in [
        "SELECT count(*) FROM submissions",
        "SELECT count(*) FROM submission_data",
        "SELECT count(*) FROM teams",
        "SELECT count(*) FROM items",
        "SELECT count(*) FROM samples",
    ] {
        let n: i64 = sqlx::query_scalar(query).fetch_one(&pool).await.unwrap();
        out.push(n);
    }
    pool.close().await;
    out
}

#[tokio::test]
async fn bad_http_requests_get_a_clear_4xx_and_change_nothing() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 3, |c| {
        c.server.body_limit_mb = 1;
        c.quotas.eval_per_day = 1;
    })
    .await;
    let (owner, other, quota) = (
        s.tokens[0].clone(),
        s.tokens[1].clone(),
        s.tokens[2].clone(),
    );
    // A private submission of team 0, and team 2's one eval submission of the day.
    let (status, _, private) = s
        .post(
            &format!("{B}/submissions"),
            Some(&owner),
            &submission_body("case-101", "sft", false, "private"),
        )
        .await;
    assert_eq!(status, 201);
    let private = private["id"].as_str().unwrap().to_string();
    let (status, _, _) = s
        .post(
            &format!("{B}/submissions"),
            Some(&quota),
            &submission_body("case-101", "eval", true, "quota"),
        )
        .await;
    assert_eq!(status, 201);
    let board_before = s.get(&format!("{B}/leaderboard")).await.1;
    let counts_before = counts(&s).await;

    let good = submission_body("case-101", "sft", true, "m");
    let preds = good["predictions"].as_array().unwrap().clone();
    let with = |f: &dyn Fn(&mut Value)| {
        let mut v = good.clone();
        f(&mut v);
        serde_json::to_vec(&v).unwrap()
    };
    let first = preds[0]["item"].as_str().unwrap().to_string();
    let sub = format!("{B}/submissions");
    let json_case = |name, body: Vec<u8>, status| Case {
        name,
        method: "POST",
        path: sub.clone(),
        token: Some(owner.clone()),
        content_type: "application/json",
        body,
        status,
    };
    let mut cases = vec![
        json_case(
            "malformed JSON",
            b"{\"split\": \"sft\", model".to_vec(),
            400,
        ),
        json_case(
            "truncated JSON",
            serde_json::to_vec(&good).unwrap()[..200].to_vec(),
            400,
        ),
        json_case("empty body", vec![], 400),
        json_case(
            "a number for the split",
            with(&|v| v["split"] = json!(7)),
            422,
        ),
        json_case(
            "an unknown split",
            with(&|v| v["split"] = json!("test")),
            422,
        ),
        json_case(
            "predictions not an array",
            with(&|v| v["predictions"] = json!({"a": 1})),
            422,
        ),
        json_case(
            "a prediction that is a string",
            with(&|v| v["predictions"][0] = json!("it00000")),
            422,
        ),
        json_case(
            "an unknown item",
            with(&|v| v["predictions"][0]["item"] = json!("no-such-item")),
            422,
        ),
        json_case(
            "a duplicate item",
            with(&|v| {
                let p = v["predictions"][0].clone();
                v["predictions"].as_array_mut().unwrap().push(p);
            }),
            422,
        ),
        json_case(
            "output together with structured fields",
            with(&|v| v["predictions"][0]["output"] = json!("<answer>A</answer>")),
            422,
        ),
        json_case(
            "output that is not a string",
            with(&|v| v["predictions"][0]["output"] = json!(3)),
            422,
        ),
        json_case(
            "an item of another split",
            {
                let eval = submission_body("case-101", "eval", true, "m");
                with(&|v| v["predictions"][0] = eval["predictions"][0].clone())
            },
            422,
        ),
        json_case(
            "an unknown coordinate mode",
            with(&|v| v["coord_mode"] = json!("inches")),
            422,
        ),
        json_case(
            "no model name",
            with(&|v| v["model"]["name"] = json!("")),
            422,
        ),
        json_case(
            "100,000-deep nesting",
            format!(
                "{{\"split\": \"sft\", \"model\": {{\"name\": \"m\"}}, \"predictions\": {}}}",
                deep(100_000)
            )
            .into_bytes(),
            400,
        ),
        json_case(
            "invalid UTF-8",
            b"{\"split\": \"sft\", \"model\": {\"name\": \"\xff\xfe\"}, \"predictions\": []}"
                .to_vec(),
            400,
        ),
        json_case(
            "a body over the limit",
            {
                let mut v = good.clone();
                v["model"]["description"] = json!("x".repeat(1_200_000));
                serde_json::to_vec(&v).unwrap()
            },
            413,
        ),
        Case {
            name: "gzip that is not gzip",
            method: "POST",
            path: sub.clone(),
            token: Some(owner.clone()),
            content_type: "application/json+gzip-not",
            body: b"\x1f\x8b\x08garbage".to_vec(),
            status: 415,
        },
        Case {
            name: "NDJSON without its metadata line",
            method: "POST",
            path: sub.clone(),
            token: Some(owner.clone()),
            content_type: "application/x-ndjson",
            body: format!("{}\n", preds[0]).into_bytes(),
            status: 422,
        },
        Case {
            name: "no token",
            token: None,
            ..json_case("", with(&|_| {}), 401)
        },
        Case {
            name: "a wrong token",
            token: Some("cg_wrong".into()),
            ..json_case("", with(&|_| {}), 401)
        },
        Case {
            name: "an exhausted quota",
            token: Some(quota.clone()),
            ..json_case(
                "",
                serde_json::to_vec(&submission_body("case-101", "eval", true, "again")).unwrap(),
                429,
            )
        },
        Case {
            name: "another team's private submission",
            method: "GET",
            path: format!("/api/v1/submissions/{private}"),
            token: Some(other.clone()),
            content_type: "application/json",
            body: vec![],
            status: 404,
        },
        Case {
            name: "renaming another team's submission",
            method: "PATCH",
            path: format!("/api/v1/submissions/{private}"),
            token: Some(other.clone()),
            content_type: "application/json",
            body: br#"{"public": true}"#.to_vec(),
            status: 404,
        },
        Case {
            name: "a PATCH with unknown fields",
            method: "PATCH",
            path: format!("/api/v1/submissions/{private}"),
            token: Some(owner.clone()),
            content_type: "application/json",
            body: br#"{"score": 100}"#.to_vec(),
            status: 422,
        },
        Case {
            name: "scoring eval items without storing",
            method: "POST",
            path: format!("{B}/score"),
            token: Some(owner.clone()),
            content_type: "application/json",
            body: serde_json::to_vec(&submission_body("case-101", "eval", true, "m")).unwrap(),
            status: 403,
        },
    ];
    for (name, path, status) in [
        ("a bad cursor", format!("{B}/items?cursor=zzz"), 400),
        ("a negative cursor", format!("{B}/items?cursor=p-1"), 400),
        ("a zero limit", format!("{B}/items?limit=0"), 400),
        ("a huge limit", format!("{B}/items?limit=100000"), 400),
        (
            "a limit that is not a number",
            format!("{B}/items?limit=ten"),
            400,
        ),
        (
            "an unknown setting",
            format!("{B}/items?setting=dreaming"),
            400,
        ),
        (
            "an unknown benchmark",
            "/api/v1/benchmarks/nothing/items".to_string(),
            404,
        ),
        ("an unknown item", format!("{B}/items/nothing"), 404),
        (
            "path traversal on media",
            "/api/v1/media/cgtest/media/../../../etc/passwd".to_string(),
            404,
        ),
        (
            "encoded path traversal on media",
            "/api/v1/media/cgtest/media/%2e%2e/%2e%2e/chronograph.db".to_string(),
            404,
        ),
        (
            "an absolute media path",
            "/api/v1/media/cgtest//etc/passwd".to_string(),
            404,
        ),
        (
            "an unknown leaderboard format",
            format!("{B}/leaderboard?format=pdf"),
            400,
        ),
        (
            "an unknown domain filter",
            format!("{B}/leaderboard?domain=martian"),
            400,
        ),
        (
            "a comparison with an unknown submission",
            format!("{B}/compare?a=sub_x&b=sub_y"),
            404,
        ),
        (
            "a comparison with a private submission",
            format!("{B}/compare?a={private}&b={private}"),
            404,
        ),
        (
            "an unknown submission",
            "/api/v1/submissions/sub_nothing".to_string(),
            404,
        ),
        ("an unknown route", "/api/v1/nothing".to_string(), 404),
    ] {
        cases.push(Case {
            name,
            method: "GET",
            path,
            token: None,
            content_type: "application/json",
            body: vec![],
            status,
        });
    }
    let mut wrong = Vec::new();
    for case in &cases {
        let url = s.url(&case.path);
        let mut req = match case.method {
            "GET" => s.client.get(url),
            "PATCH" => s.client.patch(url),
            _ => s.client.post(url),
        };
        if case.method != "GET" {
            req = req
                .header("content-type", case.content_type)
                .body(case.body.clone());
        }
        if case.content_type == "application/json+gzip-not" {
            req = req
                .header("content-encoding", "gzip")
                .header("content-type", "application/json");
        }
        if let Some(t) = &case.token {
            req = req.bearer_auth(t);
        }
        let r = req
            .send()
            .await
            .unwrap_or_else(|e| panic!("{}: {e}", case.name));
        let status = r.status().as_u16();
        let body: Value = r.json().await.unwrap_or(Value::Null);
        let want = if case.content_type == "application/json+gzip-not" {
            400
        } else {
            case.status
        };
        if status != want {
            wrong.push(format!("{}: {status} (want {want}) {body}", case.name));
            continue;
        }
        let error = &body["error"];
        assert!(
            error["code"].is_string() && error["message"].as_str().is_some_and(|m| !m.is_empty()),
            "{}: not the error shape: {body}",
            case.name
        );
        if status == 422 && case.name != "predictions not an array" {
            let details = error["details"].as_array().unwrap();
            assert!(!details.is_empty(), "{}: no details", case.name);
        }
        assert!(
            !body.to_string().contains("/tmp/"),
            "{}: a path leaked: {body}",
            case.name
        );
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    // The server is up, and nothing stored changed.
    assert_eq!(s.get("/readyz").await.0, 200);
    assert_eq!(s.get(&format!("{B}/leaderboard")).await.1, board_before);
    assert_eq!(counts(&s).await, counts_before);
    assert!(first.starts_with("it"));
    s.stop().await;
}

#[tokio::test]
async fn bad_grpc_requests_get_the_matching_status_and_change_nothing() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |_| {}).await;
    let before = counts(&s).await;
    let channel = tonic::transport::Channel::from_shared(s.grpc.clone())
        .unwrap()
        .connect()
        .await
        .unwrap();
    let bearer: MetadataValue<_> = format!("Bearer {}", s.tokens[0]).parse().unwrap();
    let mut rewards = RewardServiceClient::new(channel.clone());
    let rl = common::read_jsonl(&conformance("case-101").join("predictions-rl.jsonl"));
    let rollout = |item: &str, completion: &str| pb::Rollout {
        item: item.into(),
        completion: completion.into(),
    };
    let first_rl = rl[0]["item"].as_str().unwrap().to_string();
    let eval_item =
        common::read_jsonl(&conformance("case-101").join("predictions.jsonl"))[0]["item"]
            .as_str()
            .unwrap()
            .to_string();
    let request = |rollouts: Vec<pb::Rollout>,
                   benchmark: &str,
                   coord: &str,
                   token: Option<&MetadataValue<tonic::metadata::Ascii>>| {
        let mut r = tonic::Request::new(pb::ScoreRequest {
            benchmark: benchmark.into(),
            rollouts,
            weights: None,
            coord_mode: coord.into(),
            version: Default::default(),
        });
        if let Some(t) = token {
            r.metadata_mut().insert("authorization", t.clone());
        }
        r
    };
    let wrong: MetadataValue<_> = "Bearer cg_wrong".parse().unwrap();
    let cases: Vec<(&str, tonic::Request<pb::ScoreRequest>, Code)> = vec![
        (
            "no token",
            request(vec![rollout(&first_rl, "x")], "cgtest", "", None),
            Code::Unauthenticated,
        ),
        (
            "a wrong token",
            request(vec![rollout(&first_rl, "x")], "cgtest", "", Some(&wrong)),
            Code::Unauthenticated,
        ),
        (
            "an unknown item",
            request(
                vec![rollout("no-such-item", "x")],
                "cgtest",
                "",
                Some(&bearer),
            ),
            Code::NotFound,
        ),
        (
            "an eval item",
            request(vec![rollout(&eval_item, "x")], "cgtest", "", Some(&bearer)),
            Code::PermissionDenied,
        ),
        (
            "an unknown benchmark",
            request(vec![rollout(&first_rl, "x")], "nothing", "", Some(&bearer)),
            Code::NotFound,
        ),
        (
            "an unknown coordinate mode",
            request(
                vec![rollout(&first_rl, "x")],
                "cgtest",
                "inches",
                Some(&bearer),
            ),
            Code::InvalidArgument,
        ),
    ];
    for (name, req, code) in cases {
        let status = rewards.score(req).await.expect_err(name);
        assert_eq!(status.code(), code, "{name}: {status:?}");
        assert!(!status.message().is_empty(), "{name}");
    }
    // Garbage completions are not errors: they score 0, unparsed, and the server stays up.
    let garbage = [
        format!("<graph>{}</graph><answer>A</answer>", deep(100_000)),
        "<graph>{\"states\": [".to_string(),
        "\u{0}\u{1}\u{fffd}".to_string(),
        "<answer>".repeat(10_000),
        String::new(),
    ];
    let reply = rewards
        .score(request(
            garbage.iter().map(|g| rollout(&first_rl, g)).collect(),
            "cgtest",
            "",
            Some(&bearer),
        ))
        .await
        .unwrap();
    assert_eq!(reply.get_ref().rewards.len(), garbage.len());
    for r in &reply.get_ref().rewards {
        assert!(r.reward.is_finite() && r.reward >= 0.0);
        assert_eq!(r.format, Some(0.0));
    }
    // A submission stream that names an unknown benchmark, and one with a bad record.
    let mut submissions = SubmissionServiceClient::new(channel);
    let header = pb::SubmitRequest {
        kind: Some(pb::submit_request::Kind::Header(pb::SubmissionHeader {
            benchmark: "nothing".into(),
            split: "sft".into(),
            model: Some(pb::ModelInfo {
                name: "m".into(),
                ..Default::default()
            }),
            coord_mode: "norm01".into(),
            public: false,
            idempotency_key: None,
            version: None,
        })),
    };
    let mut req = tonic::Request::new(tokio_stream::iter(vec![header]));
    req.metadata_mut().insert("authorization", bearer.clone());
    let status = submissions
        .submit(req)
        .await
        .expect_err("unknown benchmark");
    assert_eq!(status.code(), Code::NotFound, "{status:?}");
    assert_eq!(s.get("/readyz").await.0, 200);
    assert_eq!(counts(&s).await, before);
    s.stop().await;
}
