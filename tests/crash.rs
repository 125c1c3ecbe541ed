//! Durability: the real `chronograph serve` process is killed with SIGKILL while several teams
//! submit concurrently, then restarted on the same database file. Every acknowledged
//! submission must be there with its row; no submission may be there in part; and
//! `PRAGMA integrity_check` must say ok. Five rounds, each killing at another moment. With a
//! PostgreSQL server for the tests (`CHRONOGRAPH_TEST_POSTGRES`), the same on a PostgreSQL
//! database.

use chronograph_testkit as common;

use common::{
    command_on, connect_pool, import_with_teams, import_with_teams_using, spawn_server,
    start_server, submission_body, test_location,
};
use serde_json::Value;
use std::process::Command;
use std::time::Duration;

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn acknowledged_submissions_survive_sigkill() {
    let dir = tempfile::tempdir().unwrap();
    let location = test_location(dir.path()).await;
    let url = location.url();
    let start = |dir: &std::path::Path| {
        let (child, http, _) = spawn_server(command_on(dir, &url));
        (child, http)
    };
    let tokens = import_with_teams_using(|| command_on(dir.path(), &url), "case-101", 3);
    let body = submission_body("case-101", "eval", true, "m");
    let client = reqwest::Client::new();
    let mut acknowledged: Vec<(String, Value)> = Vec::new();

    for round in 0..5u64 {
        let (mut child, base) = start(dir.path());
        let url = format!("{base}/api/v1/benchmarks/cgtest/submissions");
        let mut tasks = Vec::new();
        for token in &tokens {
            for _ in 0..4 {
                let (client, url, token, body) =
                    (client.clone(), url.clone(), token.clone(), body.clone());
                tasks.push(tokio::spawn(async move {
                    let mut acked = Vec::new();
                    for _ in 0..50 {
                        match client
                            .post(&url)
                            .bearer_auth(&token)
                            .json(&body)
                            .send()
                            .await
                        {
                            Ok(r) if r.status() == 201 => {
                                let v: Value = match r.json().await {
                                    Ok(v) => v,
                                    Err(_) => break,
                                };
                                acked.push((
                                    v["id"].as_str().unwrap().to_string(),
                                    v["row"].clone(),
                                ));
                            }
                            Ok(r) => panic!("unexpected status {}", r.status()),
                            Err(_) => break,
                        }
                    }
                    acked
                }));
            }
        }
        // Kill at a different moment each round.
        tokio::time::sleep(Duration::from_millis(300 + 350 * round)).await;
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        for t in tasks {
            acknowledged.extend(t.await.unwrap());
        }
    }
    assert!(
        acknowledged.len() >= 5,
        "too few submissions were acknowledged: {}",
        acknowledged.len()
    );

    let (mut child, base) = start(dir.path());
    for (id, row) in &acknowledged {
        let r = client
            .get(format!("{base}/api/v1/submissions/{id}"))
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 200, "acknowledged {id} is gone");
        let view: Value = r.json().await.unwrap();
        assert_eq!(&view["row"], row, "{id}");
    }
    child.kill().unwrap();
    child.wait().unwrap();

    let store = chronograph::store::Store::connect(&location).await.unwrap();
    assert_eq!(store.integrity_check().await.unwrap(), "ok");
    let pool = connect_pool(&location).await;
    // Nothing in part: every stored submission has its packed predictions and scores, and
    // they read back as all 180 items of the split.
    let partial: Vec<(i64,)> = sqlx::query_as(
        "SELECT s.pk FROM submissions s
         WHERE NOT EXISTS (SELECT 1 FROM submission_data d WHERE d.submission_pk = s.pk)",
    )
    .fetch_all(&pool)
    .await
    .unwrap();
    assert!(partial.is_empty(), "{partial:?}");
    let pks: Vec<(i64,)> = sqlx::query_as("SELECT pk FROM submissions")
        .fetch_all(&pool)
        .await
        .unwrap();
    for (pk,) in pks {
        assert_eq!(store.item_scores(pk).await.unwrap().len(), 180, "{pk}");
        assert!(!store.submission_records(pk).await.unwrap().is_empty());
    }
    let (stored,): (i64,) = sqlx::query_as("SELECT COUNT(*) FROM submissions")
        .fetch_one(&pool)
        .await
        .unwrap();
    assert!(stored as usize >= acknowledged.len());
    eprintln!(
        "{} acknowledged, {stored} stored, integrity ok",
        acknowledged.len()
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_drains_requests_in_flight_and_exits_0() {
    let dir = tempfile::tempdir().unwrap();
    let token = import_with_teams(dir.path(), "case-101", 1).remove(0);
    let (mut child, base) = start_server(dir.path());
    let body = submission_body("case-101", "eval", true, "m");
    let client = reqwest::Client::new();
    // Several submissions in flight, then SIGTERM while they are being scored and stored.
    let mut tasks = Vec::new();
    for _ in 0..4 {
        let (client, url, token, body) = (
            client.clone(),
            format!("{base}/api/v1/benchmarks/cgtest/submissions"),
            token.clone(),
            body.clone(),
        );
        tasks.push(tokio::spawn(async move {
            client
                .post(&url)
                .bearer_auth(&token)
                .json(&body)
                .send()
                .await
                .map(|r| r.status().as_u16())
        }));
    }
    tokio::time::sleep(Duration::from_millis(50)).await;
    let pid = child.id().to_string();
    assert!(
        Command::new("kill")
            .args(["-TERM", &pid])
            .status()
            .unwrap()
            .success()
    );
    let mut drained = 0;
    for t in tasks {
        // A request the server had accepted completes; one it had not yet accepted is refused
        // by the closed listener. None is cut off half-way.
        if let Ok(status) = t.await.unwrap() {
            assert_eq!(status, 201);
            drained += 1;
        }
    }
    assert!(drained >= 1, "no request was in flight at SIGTERM");
    let status = child.wait().unwrap();
    assert!(status.success(), "exit status {status:?}");
}
