//! The HTTP API against the real server on port 0, over a temporary SQLite file: every route,
//! every error code, quotas, idempotency, NDJSON and gzip, filters, exports, and the rule that
//! evaluation truth never leaves the server.

use chronograph_testkit as common;

use common::{TestServer, conformance, differences, submission_body};
use serde_json::{Value, json};
use std::io::Write;

const B: &str = "/api/v1/benchmarks/cgtest";

/// The conformance case's expected row of its eval predictions, as the server publishes a
/// team's eval row: exact but for the graph means, `format` and `graph` at one decimal and
/// no component means (docs/security.md; a baseline's row and `chronograph score` keep them
/// exact, and the conformance suite checks them there).
fn expected_row(case: &str) -> Value {
    let mut row: Value = serde_json::from_str(
        &std::fs::read_to_string(conformance(case).join("expected-row.json")).unwrap(),
    )
    .unwrap();
    let graph = row["graph"].as_object_mut().unwrap();
    graph.retain(|k, _| ["items", "format", "graph"].contains(&k.as_str()));
    for key in ["format", "graph"] {
        if let Some(x) = graph.get(key).and_then(Value::as_f64) {
            graph.insert(key.into(), json!((x * 10.0).round() / 10.0));
        }
    }
    row
}

fn row_differences(expected: &Value, row: &Value) -> Vec<String> {
    ["cells", "tracks", "overall", "graph", "counts"]
        .iter()
        .flat_map(|k| differences(k, &expected[*k], &row[*k]))
        .collect()
}

async fn case101() -> TestServer {
    TestServer::start(&[conformance("case-101").join("bundle")], 2, |_| {}).await
}

#[tokio::test]
async fn health_benchmarks_and_unknown_routes() {
    let s = case101().await;
    let r = s.client.get(s.url("/healthz")).send().await.unwrap();
    assert_eq!(r.status(), 200);
    assert!(r.headers().contains_key("x-request-id"));
    assert_eq!(
        s.client
            .get(s.url("/readyz"))
            .send()
            .await
            .unwrap()
            .status(),
        200
    );
    let (status, body) = s.get("/api/v1/benchmarks").await;
    assert_eq!(status, 200);
    assert_eq!(body["benchmarks"][0]["id"], "cgtest");
    assert_eq!(
        body["benchmarks"][0]["splits"],
        json!({"sft": 117, "rl": 63, "eval": 180})
    );
    let (status, body) = s.get("/api/v1/nothing").await;
    assert_eq!(status, 404);
    assert_eq!(body["error"]["code"], "not_found");
    let (status, _) = s.get("/api/v1/benchmarks/nope/items").await;
    assert_eq!(status, 404);
    s.stop().await;
}

#[tokio::test]
async fn items_paginate_filter_and_refuse_bad_parameters() {
    let s = case101().await;
    let mut seen = Vec::new();
    let mut cursor: Option<String> = None;
    loop {
        let path = match &cursor {
            Some(c) => format!("{B}/items?split=eval&limit=50&cursor={c}"),
            None => format!("{B}/items?split=eval&limit=50"),
        };
        let (status, page) = s.get(&path).await;
        assert_eq!(status, 200, "{page}");
        for item in page["items"].as_array().unwrap() {
            seen.push(item["id"].as_str().unwrap().to_string());
        }
        match page["next_cursor"].as_str() {
            Some(c) => cursor = Some(c.to_string()),
            None => break,
        }
    }
    assert_eq!(seen.len(), 180);
    let mut unique = seen.clone();
    unique.dedup();
    assert_eq!(unique.len(), 180, "pages do not overlap");

    let (_, page) = s
        .get(&format!(
            "{B}/items?split=eval&setting=static&category=grounding&limit=500"
        ))
        .await;
    let items = page["items"].as_array().unwrap();
    assert!(!items.is_empty());
    assert!(
        items
            .iter()
            .all(|i| i["category"] == "grounding" && i["setting"] == "static")
    );
    let (_, page) = s
        .get(&format!("{B}/items?domain=robot&horizon=long&limit=500"))
        .await;
    assert!(
        page["items"]
            .as_array()
            .unwrap()
            .iter()
            .all(|i| i["domain"] == "robot" && i["horizon"] == "long")
    );

    for bad in [
        "?limit=0",
        "?limit=501",
        "?limit=x",
        "?cursor=zzz",
        "?split=test",
        "?category=cooking",
        "?colour=red",
        "?split=eval&split=sft",
    ] {
        let (status, body) = s.get(&format!("{B}/items{bad}")).await;
        assert_eq!(status, 400, "{bad}: {body}");
        assert_eq!(body["error"]["code"], "bad_request");
    }
    let (status, _) = s.get(&format!("{B}/items/no-such-item")).await;
    assert_eq!(status, 404);
    s.stop().await;
}

/// Every key anywhere in a JSON value.
fn keys(v: &Value, out: &mut Vec<String>) {
    match v {
        Value::Object(m) => {
            for (k, v) in m {
                out.push(k.clone());
                keys(v, out);
            }
        }
        Value::Array(a) => a.iter().for_each(|v| keys(v, out)),
        _ => {}
    }
}

/// Whether a value holds an `items` array anywhere (counts named `items` are numbers).
fn has_item_list(v: &Value) -> bool {
    match v {
        Value::Object(m) => m
            .iter()
            .any(|(k, v)| (k == "items" && v.is_array()) || has_item_list(v)),
        Value::Array(a) => a.iter().any(has_item_list),
        _ => false,
    }
}

#[tokio::test]
async fn eval_truth_never_leaves_the_server() {
    let s = case101().await;
    let token = s.tokens[0].clone();
    let (status, _, reply) = s
        .post(
            &format!("{B}/submissions"),
            Some(&token),
            &submission_body("case-101", "eval", true, "m"),
        )
        .await;
    assert_eq!(status, 201);
    let id = reply["id"].as_str().unwrap().to_string();

    // Items: no truth key anywhere.
    let mut item_responses = Vec::new();
    let (_, page) = s.get(&format!("{B}/items?split=eval&limit=500")).await;
    for item in page["items"].as_array().unwrap() {
        let id = item["id"].as_str().unwrap();
        item_responses.push(s.get(&format!("{B}/items/{id}")).await.1);
    }
    item_responses.push(page);
    for r in &item_responses {
        let mut k = Vec::new();
        keys(r, &mut k);
        for forbidden in [
            "answer",
            "target",
            "reference",
            "evidence",
            "trace",
            "graph",
        ] {
            assert!(
                !k.iter().any(|x| x == forbidden),
                "`{forbidden}` in an eval item: {r}"
            );
        }
    }
    // Scores: rows only (a row's `graph` holds means of scores), never per-item records or truth.
    let score_responses = [
        s.get(&format!("{B}/leaderboard")).await.1,
        s.get_as(&format!("/api/v1/submissions/{id}"), &token)
            .await
            .1,
        s.get(&format!("/api/v1/submissions/{id}")).await.1,
        reply,
    ];
    for r in &score_responses {
        let mut k = Vec::new();
        keys(r, &mut k);
        for forbidden in ["reference", "target", "trace", "choices", "components"] {
            assert!(
                !k.iter().any(|x| x == forbidden),
                "`{forbidden}` in an eval score response: {r}"
            );
        }
        assert!(
            !has_item_list(r),
            "per-item records in an eval score response: {r}"
        );
    }
    // The open splits do show their truth.
    let (_, page) = s.get(&format!("{B}/items?split=sft&limit=1")).await;
    assert!(
        page["items"][0].get("reference").is_some() || page["items"][0].get("target").is_some()
    );
    s.stop().await;
}

#[tokio::test]
async fn submissions_score_store_and_read_back() {
    let s = case101().await;
    let (a, b) = (s.tokens[0].clone(), s.tokens[1].clone());
    let path = format!("{B}/submissions");

    let (status, _, body) = s
        .post(&path, None, &submission_body("case-101", "eval", true, "m"))
        .await;
    assert_eq!(
        (status, body["error"]["code"].as_str()),
        (401, Some("unauthenticated"))
    );
    let (status, _, _) = s
        .post(
            &path,
            Some("cgt_wrong"),
            &submission_body("case-101", "eval", true, "m"),
        )
        .await;
    assert_eq!(status, 401);

    let (status, _, reply) = s
        .post(
            &path,
            Some(&a),
            &submission_body("case-101", "eval", true, "Model A"),
        )
        .await;
    assert_eq!(status, 201, "{reply}");
    let diffs = row_differences(&expected_row("case-101"), &reply["row"]);
    assert!(diffs.is_empty(), "{diffs:?}");
    assert_eq!(reply["fingerprint"].as_str().unwrap().len(), 64);
    let id = reply["id"].as_str().unwrap().to_string();

    // Public: anyone reads the row; no per-item scores for eval, even for the owner.
    let (status, view) = s.get(&format!("/api/v1/submissions/{id}")).await;
    assert_eq!(status, 200);
    assert_eq!(view["team"], "team-0");
    assert!(view.get("items").is_none());

    // Private sft submission: its team sees it with per-item scores, another team does not.
    let (status, _, private) = s
        .post(
            &path,
            Some(&a),
            &submission_body("case-101", "sft", false, "Model A"),
        )
        .await;
    assert_eq!(status, 201, "{private}");
    let pid = private["id"].as_str().unwrap().to_string();
    let (status, view) = s.get_as(&format!("/api/v1/submissions/{pid}"), &a).await;
    assert_eq!(status, 200);
    let expected_items = common::read_jsonl(&conformance("case-101").join("expected-sft.jsonl"));
    let items = view["items"].as_array().unwrap();
    assert_eq!(items.len(), expected_items.len());
    for (e, got) in expected_items.iter().zip(items) {
        assert!(got.get("template").is_some(), "a per-item record: {got}");
        let got = common::score_of(got);
        assert!(differences("item", e, &got).is_empty(), "{e} vs {got}");
    }
    assert_eq!(
        s.get_as(&format!("/api/v1/submissions/{pid}"), &b).await.0,
        404
    );
    assert_eq!(s.get(&format!("/api/v1/submissions/{pid}")).await.0, 404);

    // PATCH: only the owner; renames and publishes.
    let patch = |token: &str, body: Value| {
        let req = s
            .client
            .patch(s.url(&format!("/api/v1/submissions/{pid}")))
            .bearer_auth(token)
            .json(&body);
        async move {
            let r = req.send().await.unwrap();
            (r.status().as_u16(), r.json::<Value>().await.unwrap())
        }
    };
    assert_eq!(
        patch(&b, json!({"public": true})).await.0,
        404,
        "another team's private submission does not exist for it"
    );
    let (status, body) = patch(&a, json!({"colour": "red"})).await;
    assert_eq!(
        (status, body["error"]["code"].as_str()),
        (422, Some("invalid"))
    );
    let (status, view) = patch(&a, json!({"public": true, "name": "Model A v2"})).await;
    assert_eq!(status, 200, "{view}");
    assert_eq!(view["model"]["name"], "Model A v2");
    // The same PATCH again changes nothing, so no board's generation moves: the leaderboards
    // and breakdowns stay cached instead of computing again for nothing.
    let pool = common::connect_pool(&s.database).await;
    let generations = || {
        sqlx::query_as::<_, (String, i64)>(
            "SELECT split, value FROM board_generations ORDER BY version_pk, split",
        )
        .fetch_all(&pool)
    };
    assert_eq!(patch(&a, json!({"entry": true})).await.0, 200);
    let before = generations().await.unwrap();
    for body in [
        json!({"public": true, "name": "Model A v2"}),
        json!({"public": true}),
        json!({"name": "Model A v2"}),
        json!({"entry": true}),
    ] {
        assert_eq!(patch(&a, body).await.0, 200);
    }
    assert_eq!(generations().await.unwrap(), before, "a no-op PATCH bumped");
    assert_eq!(patch(&a, json!({"name": "Model A v3"})).await.0, 200);
    assert_ne!(
        generations().await.unwrap(),
        before,
        "a rename did not bump"
    );
    pool.close().await;
    assert_eq!(s.get(&format!("/api/v1/submissions/{pid}")).await.0, 200);
    assert_eq!(s.get("/api/v1/submissions/sub_nope").await.0, 404);
    s.stop().await;
}

#[tokio::test]
async fn invalid_records_are_422_with_each_item_named_and_nothing_stored() {
    let s = case101().await;
    let a = s.tokens[0].clone();
    let path = format!("{B}/submissions");
    let mut body = submission_body("case-101", "eval", true, "m");
    let preds = body["predictions"].as_array_mut().unwrap();
    let first = preds[0]["item"].clone();
    preds.push(json!({"item": "no-such-item", "answer": "A"}));
    preds.push(json!({"item": first, "answer": "B"}));
    preds.push(json!({"item": "x", "output": "A", "answer": "A"}));
    let (status, _, reply) = s.post(&path, Some(&a), &body).await;
    assert_eq!(status, 422, "{reply}");
    let details = reply["error"]["details"].as_array().unwrap();
    assert!(
        details
            .iter()
            .any(|d| d["record"] == "x" && d["field"] == "output"),
        "{reply}"
    );

    preds_without_shape_errors(&mut body);
    let (status, _, reply) = s.post(&path, Some(&a), &body).await;
    assert_eq!(status, 422, "{reply}");
    let details = reply["error"]["details"].as_array().unwrap();
    assert!(details.iter().any(|d| d["record"] == "no-such-item"));
    assert!(
        details
            .iter()
            .any(|d| d["record"] == first && d["message"].as_str().unwrap().contains("already"))
    );
    // Another split's item.
    let sft_item =
        common::read_jsonl(&conformance("case-101").join("predictions-sft.jsonl"))[0]["item"]
            .clone();
    let (status, _, reply) = s
        .post(
            &path,
            Some(&a),
            &json!({"split": "eval", "model": {"name": "m"}, "predictions": [{"item": sft_item}]}),
        )
        .await;
    assert_eq!(status, 422, "{reply}");

    // Malformed bodies are 400; a wrong shape is 422.
    let raw = |body: &'static str| {
        let req = s
            .client
            .post(s.url(&path))
            .bearer_auth(&a)
            .header("content-type", "application/json")
            .body(body);
        async move { req.send().await.unwrap().status().as_u16() }
    };
    assert_eq!(raw("{\"split\": ").await, 400);
    assert_eq!(raw("[1, 2]").await, 400);
    assert_eq!(
        raw("{\"split\": \"eval\", \"model\": {\"name\": \"m\"}, \"predictions\": {}}").await,
        422
    );
    assert_eq!(
        raw("{\"split\": \"test\", \"model\": {\"name\": \"m\"}, \"predictions\": []}").await,
        422
    );
    assert_eq!(
        raw("{\"split\": \"eval\", \"model\": {\"name\": \"\"}, \"predictions\": []}").await,
        422
    );
    let (_, board) = s.get(&format!("{B}/leaderboard")).await;
    assert_eq!(board["rows"], json!([]), "nothing was stored");
    s.stop().await;
}

fn preds_without_shape_errors(body: &mut Value) {
    let preds = body["predictions"].as_array_mut().unwrap();
    preds.retain(|p| !(p.get("output").is_some() && p.get("answer").is_some()));
}

#[tokio::test]
async fn idempotency_keys_replay_the_first_result() {
    let s = case101().await;
    let a = s.tokens[0].clone();
    let body = submission_body("case-101", "eval", true, "m");
    let send = |key: &'static str, body: Value| {
        let req = s
            .client
            .post(s.url(&format!("{B}/submissions")))
            .bearer_auth(&a)
            .header("Idempotency-Key", key)
            .json(&body);
        async move {
            let r = req.send().await.unwrap();
            let status = r.status().as_u16();
            let replayed = r.headers().contains_key("idempotent-replayed");
            (status, replayed, r.json::<Value>().await.unwrap())
        }
    };
    let (s1, r1, first) = send("retry-1", body.clone()).await;
    let (s2, r2, second) = send("retry-1", body.clone()).await;
    assert_eq!((s1, r1), (201, false));
    assert_eq!((s2, r2), (200, true));
    assert_eq!(first, second);
    let mut other = body.clone();
    other["public"] = json!(false);
    let (s3, _, conflict) = send("retry-1", other).await;
    assert_eq!(
        (s3, conflict["error"]["code"].as_str()),
        (409, Some("conflict"))
    );
    // One stored submission: the retry did not count against the quota either.
    let (_, board) = s.get(&format!("{B}/leaderboard")).await;
    assert_eq!(board["rows"].as_array().unwrap().len(), 1);
    s.stop().await;
}

#[tokio::test]
async fn ndjson_and_gzip_bodies_score_like_json() {
    let s = case101().await;
    let a = s.tokens[0].clone();
    let body = submission_body("case-101", "eval", true, "m");
    let mut ndjson = serde_json::to_string(&json!({"split": "eval", "model": {"name": "nd"}, "coord_mode": body["coord_mode"], "public": true})).unwrap();
    for p in body["predictions"].as_array().unwrap() {
        ndjson.push('\n');
        ndjson.push_str(&p.to_string());
    }
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    gz.write_all(ndjson.as_bytes()).unwrap();
    let gzipped = gz.finish().unwrap();
    for (content, encoding) in [(ndjson.clone().into_bytes(), None), (gzipped, Some("gzip"))] {
        let mut req = s
            .client
            .post(s.url(&format!("{B}/submissions")))
            .bearer_auth(&a)
            .header("content-type", "application/x-ndjson")
            .body(content);
        if let Some(e) = encoding {
            req = req.header("content-encoding", e);
        }
        let r = req.send().await.unwrap();
        assert_eq!(r.status(), 201);
        let reply: Value = r.json().await.unwrap();
        assert!(row_differences(&expected_row("case-101"), &reply["row"]).is_empty());
    }
    let bad = s
        .client
        .post(s.url(&format!("{B}/submissions")))
        .bearer_auth(&a)
        .header("content-encoding", "gzip")
        .body("not gzip")
        .send()
        .await
        .unwrap();
    assert_eq!(bad.status(), 400);
    s.stop().await;
}

#[tokio::test]
async fn a_body_over_the_limit_is_413() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |c| {
        c.server.body_limit_mb = 1
    })
    .await;
    let big = format!(
        "{{\"split\": \"eval\", \"model\": {{\"name\": \"{}\"}}, \"predictions\": []}}",
        "x".repeat(2 << 20)
    );
    let r = s
        .client
        .post(s.url(&format!("{B}/submissions")))
        .bearer_auth(&s.tokens[0])
        .header("content-type", "application/json")
        .body(big)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 413);
    let body: Value = r.json().await.unwrap();
    assert_eq!(body["error"]["code"], "payload_too_large");
    s.stop().await;
}

#[tokio::test]
async fn eval_quotas_per_day_and_in_all() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 2, |c| {
        c.quotas.eval_per_day = 2;
        c.quotas.eval_total = 3;
    })
    .await;
    let (a, b) = (s.tokens[0].clone(), s.tokens[1].clone());
    let path = format!("{B}/submissions");
    let body = submission_body("case-101", "eval", true, "m");
    assert_eq!(s.post(&path, Some(&a), &body).await.0, 201);
    assert_eq!(s.post(&path, Some(&a), &body).await.0, 201);
    let (status, headers, reply) = s.post(&path, Some(&a), &body).await;
    assert_eq!(
        (status, reply["error"]["code"].as_str()),
        (429, Some("quota_exceeded"))
    );
    let wait: u64 = headers["retry-after"].to_str().unwrap().parse().unwrap();
    assert!((1..=86_400).contains(&wait));
    // Another team's quota is its own; sft is not limited.
    assert_eq!(s.post(&path, Some(&b), &body).await.0, 201);
    assert_eq!(
        s.post(
            &path,
            Some(&a),
            &submission_body("case-101", "sft", true, "m")
        )
        .await
        .0,
        201
    );
    // A submission the server refuses does not count.
    let bad = json!({"split": "eval", "model": {"name": "m"}, "predictions": [{"item": "nope"}]});
    assert_eq!(s.post(&path, Some(&b), &bad).await.0, 422);
    assert_eq!(s.post(&path, Some(&b), &body).await.0, 201);

    // The day turns (UTC): yesterday's submissions no longer count against today.
    let pool = s.pool().await;
    sqlx::query("UPDATE submissions SET created_at = '2000-01-01T00:00:00Z'")
        .execute(&pool)
        .await
        .unwrap();
    pool.close().await;
    assert_eq!(s.post(&path, Some(&a), &body).await.0, 201);
    // ... but the total does: team-0 has made 3 evaluation submissions.
    let (status, headers, reply) = s.post(&path, Some(&a), &body).await;
    assert_eq!(status, 429, "{reply}");
    assert!(
        headers.get("retry-after").is_none(),
        "the total quota never resets"
    );
    s.stop().await;
}

#[tokio::test]
async fn leaderboard_ranks_filters_exports_and_compares() {
    // case-101's eval cells are too small for the baselines' slices to show anything under the
    // default minimum of 20 items (tests/analyses.rs checks that rule); here it is 1.
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 2, |c| {
        c.quotas.eval_min_breakdown_items = 1
    })
    .await;
    let path = format!("{B}/submissions");
    let good = submission_body("case-101", "eval", true, "Good model");
    let mut worse = good.clone();
    worse["model"]["name"] = json!("Worse model");
    // The worse model answers nothing right: every prediction is empty.
    for p in worse["predictions"].as_array_mut().unwrap() {
        *p = json!({"item": p["item"]});
    }
    let (_, _, g) = s.post(&path, Some(&s.tokens[0]), &good).await;
    let (_, _, w) = s.post(&path, Some(&s.tokens[1]), &worse).await;
    let (status, board) = s.get(&format!("{B}/leaderboard?split=eval")).await;
    assert_eq!(status, 200);
    let rows = board["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0]["submission"], g["id"]);
    assert_eq!(rows[0]["rank"], 1);
    assert_eq!(rows[1]["rank"], 2);
    let ci = &rows[0]["ci"]["overall"];
    let overall = rows[0]["row"]["overall"].as_f64().unwrap();
    assert!(ci[0].as_f64().unwrap() <= overall && overall <= ci[1].as_f64().unwrap());
    assert!(rows[0]["ci"].get("understanding.action").is_some());
    assert!(row_differences(&expected_row("case-101"), &rows[0]["row"]).is_empty());

    // A filter restricts the items first. On eval it ranks baselines only (a team's exact
    // figures over part of a cell are an oracle, docs/security.md): none until one is flagged.
    let (_, human) = s.get(&format!("{B}/leaderboard?domain=human")).await;
    assert_eq!(human["rows"], json!([]), "{human}");
    s.service
        .set_flags(g["id"].as_str().unwrap(), Some(true), None)
        .await
        .unwrap();
    let (_, human) = s.get(&format!("{B}/leaderboard?domain=human")).await;
    assert_eq!(human["rows"].as_array().unwrap().len(), 1, "{human}");
    let count: u64 = human["rows"][0]["row"]["counts"]
        .as_object()
        .unwrap()
        .values()
        .map(|c| c["items"].as_u64().unwrap())
        .sum();
    assert!(count > 0 && count < 180, "{count}");
    s.service
        .set_flags(g["id"].as_str().unwrap(), Some(false), None)
        .await
        .unwrap();
    let (status, _) = s.get(&format!("{B}/leaderboard?domain=martian")).await;
    assert_eq!(status, 400);

    for (format, needle) in [
        ("csv", "rank,submission,team,model,baseline,overall"),
        ("md", "| # | Model |"),
        ("latex", "\\toprule"),
    ] {
        let r = s
            .client
            .get(s.url(&format!("{B}/leaderboard?format={format}")))
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 200);
        let text = r.text().await.unwrap();
        assert!(text.contains(needle), "{format}: {text}");
        assert!(text.contains("Good model"));
    }
    // The Markdown export gives the interval of Overall the page and the JSON give.
    let (_, board) = s.get(&format!("{B}/leaderboard")).await;
    let ci = &board["rows"][0]["ci"]["overall"];
    let shown =
        |v: &serde_json::Value| chronograph::metrics::aggregate::display(v.as_f64().unwrap());
    let interval = format!("[{}, {}] |", shown(&ci[0]), shown(&ci[1]));
    let md = s
        .client
        .get(s.url(&format!("{B}/leaderboard?format=md")))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert!(md.contains("Overall 95% CI"), "{md}");
    assert!(md.contains(&interval), "{interval} not in {md}");
    let latex = s
        .client
        .get(s.url(&format!("{B}/leaderboard?format=latex")))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert!(
        latex.contains("\\midrule") && latex.contains("\\bottomrule") && latex.contains("/"),
        "{latex}"
    );
    assert_eq!(s.get(&format!("{B}/leaderboard?format=pdf")).await.0, 400);
    // The text formats' own routes (what a generated client calls): the same bytes, each with
    // its one content type, and no `format` parameter of their own.
    for (route, format, content_type) in [
        ("leaderboard.csv", "csv", "text/csv"),
        ("leaderboard.md", "md", "text/markdown"),
        ("leaderboard.tex", "latex", "text/x-tex"),
    ] {
        for query in ["", "&domain=human", "&prompt_style=graph"] {
            let twin = s
                .client
                .get(s.url(&format!("{B}/leaderboard?format={format}{query}")))
                .send()
                .await
                .unwrap();
            assert_eq!(twin.status(), 200);
            let twin = twin.bytes().await.unwrap();
            let own = s
                .client
                .get(s.url(&format!("{B}/{route}?split=eval{query}")))
                .send()
                .await
                .unwrap();
            assert_eq!(own.status(), 200, "{route}{query}");
            let header = own.headers()[reqwest::header::CONTENT_TYPE].clone();
            assert!(
                header.to_str().unwrap().starts_with(content_type),
                "{route}: {header:?}"
            );
            assert_eq!(own.bytes().await.unwrap(), twin, "{route}{query}");
        }
        let (status, body) = s.get(&format!("{B}/{route}?format=json")).await;
        assert_eq!(status, 400, "{route}: {body}");
        assert!(body.to_string().contains("format"), "{body}");
    }
    let csv = |path: String| {
        let client = s.client.clone();
        let url = s.url(&path);
        async move {
            let r = client.get(url).send().await.unwrap();
            (r.status(), r.bytes().await.unwrap())
        }
    };
    let (status, twin) = csv(format!("{B}/breakdown?by=source&format=csv")).await;
    assert_eq!(status, 200);
    assert_eq!(
        csv(format!("{B}/breakdown.csv?by=source")).await,
        (status, twin)
    );
    assert_eq!(csv(format!("{B}/breakdown.csv")).await.0, 400);

    let (status, cmp) = s
        .get(&format!(
            "{B}/compare?a={}&b={}",
            g["id"].as_str().unwrap(),
            w["id"].as_str().unwrap()
        ))
        .await;
    assert_eq!(status, 200, "{cmp}");
    let overall = &cmp["figures"]["overall"];
    assert!(overall["delta"].as_f64().unwrap() > 0.0);
    // On eval only the mark: the p-value's digits, like an interval's, would let a team solve
    // for the items behind it (docs/security.md).
    assert!(overall.get("p_value").is_none(), "{cmp}");
    assert_eq!(overall["significant"], true);
    assert_eq!(
        s.get(&format!("{B}/compare?a={}", g["id"].as_str().unwrap()))
            .await
            .0,
        400
    );
    assert_eq!(
        s.get(&format!(
            "{B}/compare?a={}&b=sub_nope",
            g["id"].as_str().unwrap()
        ))
        .await
        .0,
        404
    );
    s.stop().await;
}

#[tokio::test]
async fn score_route_stores_nothing_and_refuses_eval() {
    let s = case101().await;
    let a = s.tokens[0].clone();
    let (status, _, reply) = s
        .post(
            &format!("{B}/score"),
            Some(&a),
            &submission_body("case-101", "rl", false, "m"),
        )
        .await;
    assert_eq!(status, 200, "{reply}");
    let expected = common::read_jsonl(&conformance("case-101").join("expected-rl.jsonl"));
    let items = reply["items"].as_array().unwrap();
    assert_eq!(items.len(), expected.len());
    for (e, got) in expected.iter().zip(items) {
        assert!(got.get("template").is_some(), "a per-item record: {got}");
        assert!(differences("item", e, &common::score_of(got)).is_empty());
    }
    let (status, _, reply) = s
        .post(
            &format!("{B}/score"),
            Some(&a),
            &submission_body("case-101", "eval", false, "m"),
        )
        .await;
    assert_eq!(
        (status, reply["error"]["code"].as_str()),
        (403, Some("forbidden"))
    );
    assert_eq!(
        s.post(
            &format!("{B}/score"),
            None,
            &submission_body("case-101", "rl", false, "m")
        )
        .await
        .0,
        401
    );
    let (_, board) = s.get(&format!("{B}/leaderboard?split=rl")).await;
    assert_eq!(board["rows"], json!([]));
    s.stop().await;
}

#[tokio::test]
async fn media_are_served_by_name_with_ranges_only_when_listed_and_never_outside_the_root() {
    // A bundle with a media file: the probes bundle plus media/x.jpg, which its items name.
    let dir = tempfile::tempdir().unwrap();
    let bundle = dir.path().join("probes");
    std::fs::create_dir_all(bundle.join("media")).unwrap();
    for f in ["benchmark.json", "samples.jsonl", "items.jsonl"] {
        std::fs::copy(
            conformance("probes-norm01").join("bundle").join(f),
            bundle.join(f),
        )
        .unwrap();
    }
    let bytes: Vec<u8> = (0..=255u8).cycle().take(4096).collect();
    std::fs::write(bundle.join("media/x.jpg"), &bytes).unwrap();
    // A file no item lists (a planning item's outcome, say): held, never served.
    std::fs::write(bundle.join("media/y.jpg"), b"the outcome").unwrap();
    std::fs::write(dir.path().join("secret.txt"), "secret").unwrap();
    let s = TestServer::start(&[bundle], 0, |_| {}).await;
    let name_of = |content: &[u8], ext: &str| {
        use sha2::Digest;
        format!(
            "{}.{ext}",
            &hex::encode(sha2::Sha256::digest(content))[..32]
        )
    };
    let x = format!("/api/v1/media/probes/{}", name_of(&bytes, "jpg"));

    let r = s.client.get(s.url(&x)).send().await.unwrap();
    assert_eq!(r.status(), 200);
    assert_eq!(r.headers()["content-type"], "image/jpeg");
    assert_eq!(r.bytes().await.unwrap().to_vec(), bytes);
    let r = s
        .client
        .get(s.url(&x))
        .header("range", "bytes=10-19")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 206);
    assert_eq!(r.bytes().await.unwrap().to_vec(), bytes[10..20].to_vec());
    // The validator says nothing of the file but its content: the ETag is the name, there is
    // no Last-Modified, and a date precondition (which ServeFile would compare with the
    // file's mtime, the order of the import) changes nothing.
    let r = s.client.get(s.url(&x)).send().await.unwrap();
    let etag = format!("\"{}\"", name_of(&bytes, "jpg"));
    assert_eq!(r.headers()["etag"], etag.as_str());
    assert!(
        r.headers().get("last-modified").is_none(),
        "{:?}",
        r.headers()
    );
    for (name, value, status) in [
        ("if-none-match", etag.as_str(), 304),
        ("if-none-match", "\"other\"", 200),
        ("if-none-match", "*", 304),
        ("if-match", "\"other\"", 412),
        ("if-none-match", "W/\"other\"", 200),
        ("if-match", "W/\"x\"", 412),
        ("if-match", etag.as_str(), 200),
        ("if-modified-since", "Thu, 01 Jan 2099 00:00:00 GMT", 200),
        ("if-modified-since", "Thu, 01 Jan 1970 00:00:00 GMT", 200),
        ("if-unmodified-since", "Thu, 01 Jan 1970 00:00:00 GMT", 200),
    ] {
        let r = s
            .client
            .get(s.url(&x))
            .header(name, value)
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), status, "{name}: {value}");
        assert_eq!(r.headers()["etag"], etag.as_str(), "{name}: {value}");
    }
    for (condition, status) in [(etag.as_str(), 206), ("Thu, 01 Jan 2099 00:00:00 GMT", 200)] {
        let r = s
            .client
            .get(s.url(&x))
            .header("range", "bytes=0-9")
            .header("if-range", condition)
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), status, "if-range {condition}");
    }
    let unlisted = format!("/api/v1/media/probes/{}", name_of(b"the outcome", "jpg"));
    for bad in [
        // By the bundle's path, not the served name.
        "/api/v1/media/probes/media/x.jpg",
        unlisted.as_str(),
        "/api/v1/media/probes/media/../../secret.txt",
        "/api/v1/media/probes/media/%2e%2e/%2e%2e/secret.txt",
        "/api/v1/media/probes/..%2f..%2fsecret.txt",
        "/api/v1/media/probes/media/nope.jpg",
        "/api/v1/media/probes//etc/passwd",
        "/api/v1/media/nobench/media/x.jpg",
    ] {
        let r = s.client.get(s.url(bad)).send().await.unwrap();
        assert_eq!(r.status(), 404, "{bad}");
    }
    // A listed file gone from the media root (moved, lost, another media.root): the server's
    // fault, a 500 in the one error shape that names nothing of the disk, not a silent 404.
    let root = s.dir.path().join("media");
    std::fs::rename(&root, s.dir.path().join("media-moved")).unwrap();
    let r = s.client.get(s.url(&x)).send().await.unwrap();
    assert_eq!(r.status(), 500);
    let body: Value = r.json().await.unwrap();
    assert_eq!(body["error"]["code"], "internal", "{body}");
    assert!(!body.to_string().contains("media"), "{body}");
    s.stop().await;
}

#[tokio::test]
async fn metrics_count_requests_by_route_status_and_submissions() {
    let s = case101().await;
    s.get(&format!("{B}/items?limit=1")).await;
    s.get(&format!("{B}/items/nope")).await;
    let (status, _, _) = s
        .post(
            &format!("{B}/submissions"),
            Some(&s.tokens[0]),
            &submission_body("case-101", "eval", true, "m"),
        )
        .await;
    assert_eq!(status, 201);
    let r = s.client.get(s.url("/metrics")).send().await.unwrap();
    assert_eq!(r.status(), 200);
    let text = r.text().await.unwrap();
    for needle in [
        r#"chronograph_http_requests_total{method="GET",route="/api/v1/benchmarks/{b}/items",status="200"} 1"#,
        r#"chronograph_http_requests_total{method="GET",route="/api/v1/benchmarks/{b}/items/{id}",status="404"} 1"#,
        r#"chronograph_http_request_duration_seconds_bucket{"#,
        r#"chronograph_submissions_total{split="eval"} 1"#,
        "chronograph_items_scored_total 180",
    ] {
        assert!(text.contains(needle), "{needle} missing from:\n{text}");
    }
    s.stop().await;
}

#[tokio::test]
async fn admin_routes_need_the_admin_token_and_manage_teams_and_flags() {
    let disabled = case101().await;
    let (status, _, body) = disabled
        .post(
            "/api/v1/admin/teams",
            Some("anything"),
            &json!({"name": "x"}),
        )
        .await;
    assert_eq!(
        (status, body["error"]["code"].as_str()),
        (403, Some("forbidden"))
    );
    disabled.stop().await;

    let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |c| {
        c.admin.token = "admin-secret".into()
    })
    .await;
    assert_eq!(
        s.post("/api/v1/admin/teams", None, &json!({"name": "x"}))
            .await
            .0,
        401
    );
    assert_eq!(
        s.post("/api/v1/admin/teams", Some("wrong"), &json!({"name": "x"}))
            .await
            .0,
        401
    );
    let (status, _, created) = s
        .post(
            "/api/v1/admin/teams",
            Some("admin-secret"),
            &json!({"name": "new lab"}),
        )
        .await;
    assert_eq!(status, 201, "{created}");
    let token = created["token"].as_str().unwrap().to_string();
    assert_eq!(
        s.post(
            "/api/v1/admin/teams",
            Some("admin-secret"),
            &json!({"name": "new lab"})
        )
        .await
        .0,
        409
    );
    assert_eq!(
        s.post(
            "/api/v1/admin/teams",
            Some("admin-secret"),
            &json!({"name": ""})
        )
        .await
        .0,
        422
    );
    let (status, listed) = s.get_as("/api/v1/admin/teams", "admin-secret").await;
    assert_eq!(status, 200);
    assert!(
        listed["teams"]
            .as_array()
            .unwrap()
            .iter()
            .any(|t| t["name"] == "new lab")
    );

    let (status, _, reply) = s
        .post(
            &format!("{B}/submissions"),
            Some(&token),
            &submission_body("case-101", "eval", true, "m"),
        )
        .await;
    assert_eq!(status, 201);
    let id = reply["id"].as_str().unwrap();
    let (status, _, _) = s
        .post(
            &format!("/api/v1/admin/submissions/{id}"),
            Some("admin-secret"),
            &json!({"baseline": true}),
        )
        .await;
    assert_eq!(status, 200);
    let (_, board) = s.get(&format!("{B}/leaderboard")).await;
    assert_eq!(board["rows"][0]["baseline"], true);
    s.post(
        &format!("/api/v1/admin/submissions/{id}"),
        Some("admin-secret"),
        &json!({"hidden": true}),
    )
    .await;
    let (_, board) = s.get(&format!("{B}/leaderboard")).await;
    assert_eq!(board["rows"], json!([]));
    assert_eq!(s.get(&format!("/api/v1/submissions/{id}")).await.0, 404);
    assert_eq!(
        s.post(
            "/api/v1/admin/submissions/sub_nope",
            Some("admin-secret"),
            &json!({"hidden": true})
        )
        .await
        .0,
        404
    );

    let (status, _, rotated) = s
        .post(
            "/api/v1/admin/teams/new lab/token",
            Some("admin-secret"),
            &json!({}),
        )
        .await;
    assert_eq!(status, 200);
    assert_ne!(rotated["token"], created["token"]);
    s.stop().await;
}

#[tokio::test]
async fn the_openapi_document_covers_every_route() {
    let s = case101().await;
    let (status, doc) = s.get("/openapi.json").await;
    assert_eq!(status, 200);
    assert!(doc["openapi"].as_str().unwrap().starts_with("3."));
    let paths = doc["paths"].as_object().unwrap();
    for (path, method) in [
        ("/api/v1/benchmarks", "get"),
        ("/api/v1/benchmarks/{b}/items", "get"),
        ("/api/v1/benchmarks/{b}/items/{id}", "get"),
        ("/api/v1/benchmarks/{b}/submissions", "post"),
        ("/api/v1/submissions/{id}", "get"),
        ("/api/v1/submissions/{id}", "patch"),
        ("/api/v1/benchmarks/{b}/leaderboard", "get"),
        ("/api/v1/benchmarks/{b}/compare", "get"),
        ("/api/v1/benchmarks/{b}/score", "post"),
        ("/api/v1/media/{b}/{path}", "get"),
        ("/api/v1/admin/teams", "post"),
        ("/readyz", "get"),
        ("/metrics", "get"),
    ] {
        assert!(
            paths.get(path).and_then(|p| p.get(method)).is_some(),
            "{method} {path} is not documented"
        );
    }
    let schemas = doc["components"]["schemas"].as_object().unwrap();
    for name in [
        "Row",
        "ItemScore",
        "Leaderboard",
        "SubmitReply",
        "ErrorBody",
        "Components",
    ] {
        assert!(schemas.contains_key(name), "schema {name}");
    }
    s.stop().await;
}

#[tokio::test]
async fn the_cached_leaderboard_follows_changes_made_by_other_processes() {
    let s = case101().await;
    let (status, _, _) = s
        .post(
            &format!("{B}/submissions"),
            Some(&s.tokens[0]),
            &submission_body("case-101", "eval", true, "m"),
        )
        .await;
    assert_eq!(status, 201);
    let (_, board) = s.get(&format!("{B}/leaderboard")).await;
    assert_eq!(board["rows"].as_array().unwrap().len(), 1);
    // Another connection (as `chronograph rescore` or an operator would) changes the store.
    let pool = s.pool().await;
    sqlx::query("UPDATE submissions SET public = 0")
        .execute(&pool)
        .await
        .unwrap();
    pool.close().await;
    let (_, board) = s.get(&format!("{B}/leaderboard")).await;
    assert_eq!(board["rows"], json!([]), "the cached board is stale");
    s.stop().await;
}

#[tokio::test]
async fn a_team_entry_stands_alone_for_its_model_name() {
    let s = case101().await;
    let a = s.tokens[0].clone();
    let path = format!("{B}/submissions");
    let mut ids = Vec::new();
    for _ in 0..2 {
        let (_, _, r) = s
            .post(
                &path,
                Some(&a),
                &submission_body("case-101", "eval", true, "same model"),
            )
            .await;
        ids.push(r["id"].as_str().unwrap().to_string());
    }
    let (_, _, other) = s
        .post(
            &path,
            Some(&a),
            &submission_body("case-101", "eval", true, "other model"),
        )
        .await;
    let (_, board) = s.get(&format!("{B}/leaderboard")).await;
    assert_eq!(board["rows"].as_array().unwrap().len(), 3);
    let (status, _) = s
        .patch(
            &format!("/api/v1/submissions/{}", ids[1]),
            &a,
            &json!({"entry": true}),
        )
        .await;
    assert_eq!(status, 200);
    let (_, board) = s.get(&format!("{B}/leaderboard")).await;
    let shown: Vec<&str> = board["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["submission"].as_str().unwrap())
        .collect();
    assert_eq!(shown.len(), 2, "{shown:?}");
    assert!(shown.contains(&ids[1].as_str()) && shown.contains(&other["id"].as_str().unwrap()));
    // A private submission cannot be an entry.
    let (_, _, private) = s
        .post(
            &path,
            Some(&a),
            &submission_body("case-101", "eval", false, "same model"),
        )
        .await;
    let r = s
        .client
        .patch(s.url(&format!(
            "/api/v1/submissions/{}",
            private["id"].as_str().unwrap()
        )))
        .bearer_auth(&a)
        .json(&json!({"entry": true}))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 422);
    s.stop().await;
}

/// The case's predictions of `split`, submitted public by the first team: the reply.
async fn submit_public(s: &TestServer, split: &str, model: &str) -> Value {
    let (status, _, body) = s
        .post(
            &format!("{B}/submissions"),
            Some(&s.tokens[0]),
            &submission_body("case-101", split, true, model),
        )
        .await;
    assert_eq!(status, 201, "{body}");
    body
}

#[tokio::test]
async fn eval_intervals_come_from_resamples_no_client_can_replicate() {
    // Two deployments of one benchmark, with the same public eval and rl submissions. The
    // open split's intervals are the configured bootstrap's (reproducible anywhere); the eval
    // intervals are keyed by each deployment's own secret, so they differ, and are shown at
    // the page's precision.
    let mut seen = Vec::new();
    for _ in 0..2 {
        let s = case101().await;
        for (split, model) in [("eval", "m-eval"), ("rl", "m-rl")] {
            submit_public(&s, split, model).await;
        }
        let (_, eval) = s.get(&format!("{B}/leaderboard")).await;
        let (_, rl) = s.get(&format!("{B}/leaderboard?split=rl")).await;
        let (_, again) = s.get(&format!("{B}/leaderboard")).await;
        assert_eq!(eval, again, "the same resamples for every read");
        seen.push((eval["rows"][0]["ci"].clone(), rl["rows"][0]["ci"].clone()));
        s.stop().await;
    }
    let bounds = |ci: &Value| -> Vec<f64> {
        ci.as_object()
            .unwrap()
            .values()
            .flat_map(|b| b.as_array().unwrap().iter().map(|v| v.as_f64().unwrap()))
            .collect()
    };
    let (eval_a, rl_a) = &seen[0];
    let (eval_b, rl_b) = &seen[1];
    assert!(bounds(eval_a).len() >= 26, "{eval_a}");
    for bound in bounds(eval_a).into_iter().chain(bounds(eval_b)) {
        assert!(
            ((bound * 10.0).round() / 10.0 - bound).abs() < 1e-9,
            "{bound}"
        );
    }
    assert_ne!(
        eval_a, eval_b,
        "two deployments' eval resamples should differ"
    );
    assert_eq!(
        rl_a, rl_b,
        "open splits keep the configured, public bootstrap"
    );
    assert!(
        bounds(rl_a)
            .iter()
            .any(|b| ((b * 10.0).round() / 10.0 - b).abs() > 1e-9),
        "{rl_a}"
    );
}

#[tokio::test]
async fn a_read_only_replica_never_makes_the_eval_key_and_serves_the_writers() {
    let s = case101().await;
    let body = submit_public(&s, "eval", "m").await;
    let id = body["id"].as_str().unwrap().to_string();

    // A replica over the same database, before the writer has made its key.
    let mut config = s.config.clone();
    config.server.read_only = true;
    let store = chronograph::store::Store::connect(&s.database)
        .await
        .unwrap();
    let replica = chronograph::service::Service::new(store, config);
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let grpc = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let base = format!("http://{}", listener.local_addr().unwrap());
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let task = tokio::spawn(chronograph::server::run(listener, grpc, replica, async {
        let _ = stopped.await;
    }));
    let get = |path: String| {
        let client = s.client.clone();
        let url = format!("{base}{path}");
        async move {
            let r = client.get(url).send().await.unwrap();
            (r.status().as_u16(), r.json::<Value>().await.unwrap())
        }
    };
    let keys = || async {
        let (n,): (i64,) = sqlx::query_as("SELECT COUNT(*) FROM deployment_secrets")
            .fetch_one(&s.pool().await)
            .await
            .unwrap();
        n
    };
    let (status, board) = get(format!("{B}/leaderboard")).await;
    assert_eq!(status, 200, "{board}");
    assert_eq!(
        board["rows"][0]["ci"],
        json!({}),
        "no intervals without the key"
    );
    let (status, refused) = get(format!("{B}/compare?a={id}&b={id}")).await;
    assert_eq!(status, 403, "{refused}");
    assert_eq!(keys().await, 0, "a replica wrote a key");

    // The writer makes it; the replica then serves the same intervals.
    let (_, writer) = s.get(&format!("{B}/leaderboard")).await;
    assert_ne!(writer["rows"][0]["ci"], json!({}));
    assert_eq!(keys().await, 1);
    let (_, board) = get(format!("{B}/leaderboard")).await;
    assert_eq!(board["rows"][0]["ci"], writer["rows"][0]["ci"]);
    let _ = stop.send(());
    let _ = task.await;
    s.stop().await;
}
