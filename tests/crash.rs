//! Durability: the real `chronograph serve` process is killed with SIGKILL while several teams
//! submit concurrently, then restarted on the same database file. Every acknowledged
//! submission must be there with its row; no submission may be there in part; and
//! `PRAGMA integrity_check` must say ok. Five rounds, each killing at another moment.

mod common;

use common::{conformance, submission_body};
use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

fn chronograph(dir: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_chronograph"));
    c.current_dir(dir)
        .env("CHRONOGRAPH__DATABASE__PATH", dir.join("cg.db"))
        .env("CHRONOGRAPH__MEDIA__ROOT", dir.join("media"))
        .env("CHRONOGRAPH__SERVER__HTTP_ADDR", "127.0.0.1:0")
        .env("CHRONOGRAPH__QUOTAS__EVAL_PER_DAY", "100000")
        .env("CHRONOGRAPH__QUOTAS__EVAL_TOTAL", "100000")
        .env("CHRONOGRAPH__LOG__LEVEL", "warn")
        .arg("--config")
        .arg(dir.join("absent.toml"));
    c
}

/// Starts the server and returns it with its base URL (read from its first line of output).
fn start(dir: &Path) -> (Child, String) {
    let mut child = chronograph(dir)
        .arg("serve")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let base = line
        .trim()
        .strip_prefix("listening on ")
        .expect("the address line")
        .to_string();
    (child, base)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn acknowledged_submissions_survive_sigkill() {
    let dir = tempfile::tempdir().unwrap();
    let out = chronograph(dir.path())
        .arg("import")
        .arg(conformance("case-101").join("bundle"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut tokens = Vec::new();
    for t in 0..3 {
        let out = chronograph(dir.path())
            .args(["team", "create", &format!("team-{t}")])
            .output()
            .unwrap();
        assert!(out.status.success());
        tokens.push(String::from_utf8(out.stdout).unwrap().trim().to_string());
    }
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

    let pool =
        sqlx::SqlitePool::connect(&format!("sqlite://{}", dir.path().join("cg.db").display()))
            .await
            .unwrap();
    let (check,): (String,) = sqlx::query_as("PRAGMA integrity_check")
        .fetch_one(&pool)
        .await
        .unwrap();
    assert_eq!(check, "ok");
    // Nothing in part: every stored submission has its predictions and all 180 item scores.
    let partial: Vec<(i64, i64)> = sqlx::query_as(
        "SELECT s.pk, (SELECT COUNT(*) FROM item_scores i WHERE i.submission_pk = s.pk) AS n
         FROM submissions s
         WHERE n != 180 OR NOT EXISTS (SELECT 1 FROM submission_predictions p WHERE p.submission_pk = s.pk)",
    )
    .fetch_all(&pool)
    .await
    .unwrap();
    assert!(partial.is_empty(), "{partial:?}");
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
    let out = chronograph(dir.path())
        .arg("import")
        .arg(conformance("case-101").join("bundle"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let out = chronograph(dir.path())
        .args(["team", "create", "t"])
        .output()
        .unwrap();
    let token = String::from_utf8(out.stdout).unwrap().trim().to_string();
    let (mut child, base) = start(dir.path());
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
