//! Upgrading a database made by an earlier main keeps every submission, row and score. The
//! fixture `tests/fixtures/db-3e1780a/` was made by main at 3e1780a (the last schema before
//! migration 0008 packed submissions): case-101 imported, two teams, six submissions (sft, rl
//! and eval; public and private; one with an Idempotency-Key), and `expected.json` is what that
//! server answered to the owner and to anonymous callers: submissions with their per-item
//! records, the item views, every leaderboard in every format with its filters, comparisons and
//! the teams' listings (`record.py`). The server of today opens a copy of that file, converts
//! it, and must answer every one of those requests with the same status and the same bytes.

use chronograph_testkit::{command, spawn_server};
use flate2::read::GzDecoder;
use serde_json::Value;
use std::io::Read;
use std::path::Path;

fn fixture(name: &str) -> Vec<u8> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/db-3e1780a")
        .join(name);
    let mut out = Vec::new();
    GzDecoder::new(std::fs::File::open(path).unwrap())
        .read_to_end(&mut out)
        .unwrap();
    out
}

async fn answers(http: &str, expected: &Value) -> Vec<String> {
    let client = reqwest::Client::new();
    let mut differences = Vec::new();
    for r in expected["responses"].as_array().unwrap() {
        let path = r["path"].as_str().unwrap();
        let mut request = client.get(format!("{http}{path}"));
        if let Some(team) = r["team"].as_str() {
            let token = expected["tokens"][team].as_str().unwrap();
            request = request.bearer_auth(token);
        }
        let reply = request.send().await.unwrap();
        let status = reply.status().as_u16();
        let body = reply.text().await.unwrap();
        if status != r["status"].as_u64().unwrap() as u16 || body != r["body"].as_str().unwrap() {
            differences.push(format!(
                "{path} (team {}): {status} {}\n  expected {} {}",
                r["team"],
                &body[..body.len().min(300)],
                r["status"],
                &r["body"].as_str().unwrap()[..r["body"].as_str().unwrap().len().min(300)]
            ));
        }
    }
    differences
}

#[tokio::test]
async fn a_database_of_the_last_schema_keeps_every_submission_and_score() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("cg.db"), fixture("cg.db.gz")).unwrap();
    std::fs::create_dir_all(dir.path().join("media")).unwrap();
    let expected: Value = serde_json::from_slice(&fixture("expected.json.gz")).unwrap();
    assert!(expected["responses"].as_array().unwrap().len() > 30);

    // The first start converts; the second finds nothing to convert and must serve the same.
    for start in ["converting", "converted"] {
        let (mut child, http, _) = spawn_server(command(dir.path()));
        let differences = answers(&http, &expected).await;
        child.kill().unwrap();
        child.wait().unwrap();
        assert!(
            differences.is_empty(),
            "after {start}, {} answers differ from main at 3e1780a:\n{}",
            differences.len(),
            differences.join("\n")
        );
    }

    // The old rows are gone: every submission is in the packed form only.
    use sqlx::Connection;
    let mut db = sqlx::SqliteConnection::connect(&format!(
        "sqlite://{}",
        dir.path().join("cg.db").display()
    ))
    .await
    .unwrap();
    for (table, rows) in [
        ("submission_data", 6),
        ("item_scores", 0),
        ("submission_predictions", 0),
    ] {
        let n: i64 =
            sqlx::query_scalar(sqlx::AssertSqlSafe(format!("SELECT count(*) FROM {table}")))
                .fetch_one(&mut db)
                .await
                .unwrap();
        assert_eq!(n, rows, "{table}");
    }
}
