//! The encoded bodies the server keeps (items, pages of items, prompts, leaderboards): every
//! caller gets the same bytes, a team's private submission is in no one's board (its owner's
//! neither: a board holds public rows only), and a board whose generation moved is written
//! again instead of being served as it was.

use chronograph_testkit as common;

use common::{TestServer, conformance, submission_body};
use serde_json::{Value, json};

/// A route's status, content type and body bytes, as `token` (or anyone) asks.
async fn fetch(s: &TestServer, path: &str, token: Option<&str>) -> (u16, String, Vec<u8>) {
    let mut request = s.client.get(s.url(path));
    if let Some(token) = token {
        request = request.bearer_auth(token);
    }
    let r = request.send().await.unwrap();
    let kind = r
        .headers()
        .get("content-type")
        .map(|v| v.to_str().unwrap().to_string())
        .unwrap_or_default();
    (r.status().as_u16(), kind, r.bytes().await.unwrap().to_vec())
}

/// The bytes of `path`, the same for anyone, the owner `mine` and another team `theirs`.
async fn one_body(s: &TestServer, path: &str, mine: &str, theirs: &str) -> Vec<u8> {
    let anyone = fetch(s, path, None).await;
    assert_eq!(
        anyone.0,
        200,
        "{path}: {}",
        String::from_utf8_lossy(&anyone.2)
    );
    assert_eq!(
        fetch(s, path, Some(mine)).await,
        anyone,
        "{path}: the owner"
    );
    assert_eq!(
        fetch(s, path, Some(theirs)).await,
        anyone,
        "{path}: another team"
    );
    anyone.2
}

const BOARDS: [&str; 6] = [
    "/api/v1/benchmarks/cgtest/leaderboard",
    "/api/v1/benchmarks/cgtest/leaderboard?format=json",
    "/api/v1/benchmarks/cgtest/leaderboard?format=csv",
    "/api/v1/benchmarks/cgtest/leaderboard.csv",
    "/api/v1/benchmarks/cgtest/leaderboard.md",
    "/api/v1/benchmarks/cgtest/leaderboard?format=latex",
];

#[tokio::test]
async fn a_private_submission_is_in_no_ones_board_and_a_new_generation_is_written_again() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 2, |_| {}).await;
    let (mine, theirs) = (s.tokens[0].clone(), s.tokens[1].clone());
    let mut before = Vec::new();
    for path in BOARDS {
        before.push(one_body(&s, path, &mine, &theirs).await);
    }
    let private = submission_body("case-101", "eval", false, "kept-private");
    let (status, _, body) = s
        .post(
            "/api/v1/benchmarks/cgtest/submissions",
            Some(&mine),
            &private,
        )
        .await;
    assert_eq!(status, 201, "{body}");
    let id = body["id"].as_str().unwrap().to_string();
    for (path, was) in BOARDS.iter().zip(&before) {
        let now = one_body(&s, path, &mine, &theirs).await;
        assert_eq!(&now, was, "{path}: a private submission changed the board");
        assert!(!String::from_utf8_lossy(&now).contains("kept-private"));
    }
    // Made public, it is a row: its board's generation moved, and no form is served stale.
    let (status, _) = s
        .patch(
            &format!("/api/v1/submissions/{id}"),
            &mine,
            &json!({"public": true}),
        )
        .await;
    assert_eq!(status, 200);
    for (path, was) in BOARDS.iter().zip(&before) {
        let now = one_body(&s, path, &mine, &theirs).await;
        assert_ne!(
            &now, was,
            "{path}: the old board's bytes after a new generation"
        );
        assert!(
            String::from_utf8_lossy(&now).contains("kept-private"),
            "{path}"
        );
    }
    // The JSON body is the board the service computes, encoded as it always was.
    let (current, query) = (
        chronograph::service::BenchmarkRef::current("cgtest"),
        chronograph::service::BoardQuery::default(),
    );
    let board = s.service.board(&current, &query).await.unwrap();
    let encoded = serde_json::to_vec(&*board).unwrap();
    assert_eq!(one_body(&s, BOARDS[0], &mine, &theirs).await, encoded);
    // Boards are kept per run condition, so a condition no submission can hold is refused
    // rather than kept: its length bounds what an anonymous caller makes the server hold.
    for (name, limit) in [("base_model", 128), ("prompt_style", 32)] {
        let long = "x".repeat(limit + 1);
        let (status, body) = s
            .get(&format!(
                "/api/v1/benchmarks/cgtest/leaderboard?{name}={long}"
            ))
            .await;
        assert_eq!(status, 400, "{body}");
        assert!(body.to_string().contains(name), "{body}");
        let (status, _) = s
            .get(&format!(
                "/api/v1/benchmarks/cgtest/leaderboard?{name}={}",
                "x".repeat(limit)
            ))
            .await;
        assert_eq!(status, 200);
    }
    s.stop().await;
}

#[tokio::test]
async fn items_and_prompts_are_the_same_bytes_for_everyone_and_keep_their_pin() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 2, |_| {}).await;
    let (mine, theirs) = (s.tokens[0].clone(), s.tokens[1].clone());
    let (_, benchmarks) = s.get("/api/v1/benchmarks").await;
    let version = benchmarks["benchmarks"][0]["version"].as_str().unwrap();
    let page = one_body(
        &s,
        "/api/v1/benchmarks/cgtest/items?split=eval&limit=3",
        &mine,
        &theirs,
    );
    let page: Value = serde_json::from_slice(&page.await).unwrap();
    let item = page["items"][0].clone();
    assert!(item.get("answer").is_none() && item.get("target").is_none());
    let id = item["id"].as_str().unwrap();
    let path = format!("/api/v1/benchmarks/cgtest/items/{id}");
    let one: Value = serde_json::from_slice(&one_body(&s, &path, &mine, &theirs).await).unwrap();
    assert_eq!(one, item, "an item as in its page");
    // The page after continues where the cursor says, in bytes of its own.
    let cursor = page["next_cursor"].as_str().unwrap();
    let next = format!("/api/v1/benchmarks/cgtest/items?split=eval&limit=3&cursor={cursor}");
    let next: Value = serde_json::from_slice(&one_body(&s, &next, &mine, &theirs).await).unwrap();
    assert_ne!(next["items"][0]["id"], item["id"]);
    // A pinned prompt's media URLs carry the pin; the unpinned one's do not.
    let prompt = format!("/api/v1/benchmarks/cgtest/items/{id}/prompt");
    let unpinned = String::from_utf8(one_body(&s, &prompt, &mine, &theirs).await).unwrap();
    let pinned = format!("{prompt}?version={version}");
    let pinned = String::from_utf8(one_body(&s, &pinned, &mine, &theirs).await).unwrap();
    if unpinned.contains("/api/v1/media/") {
        assert!(pinned.contains(&format!("?version={version}")), "{pinned}");
        assert!(!unpinned.contains("?version="), "{unpinned}");
    }
    let blind = format!("{prompt}?style=blind");
    assert_ne!(
        one_body(&s, &blind, &mine, &theirs).await,
        unpinned.into_bytes()
    );
    // An error is not kept: an unknown item is a 404 each time.
    for _ in 0..2 {
        let missing = fetch(&s, "/api/v1/benchmarks/cgtest/items/no-such-item", None).await;
        assert_eq!(missing.0, 404);
    }
    s.stop().await;
}
