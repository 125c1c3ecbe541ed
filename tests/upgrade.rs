//! Upgrading a database made by an earlier main keeps every submission, row and score. The
//! fixture `tests/fixtures/db-3e1780a/` was made by main at 3e1780a (the last schema before
//! migration 0008 packed submissions): case-101 imported, two teams, six submissions (sft, rl
//! and eval; public and private; one with an Idempotency-Key), and `expected.json` is what that
//! server answered to the owner and to anonymous callers: submissions with their per-item
//! records, the item views, every leaderboard in every format with its filters, comparisons and
//! the teams' listings (`record.py`). The server of today opens a copy of that file, converts
//! it, and must answer every one of those requests with the same status and the same bytes.
//! With a PostgreSQL server for the tests (`CHRONOGRAPH_TEST_POSTGRES`), `migrate-store` then
//! moves it to PostgreSQL and back to a new SQLite file, and each must answer the same.

use chronograph_testkit::{
    command, command_on, new_postgres_database, postgres_or_skip, spawn_server,
};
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
        let (body, want) = (
            without_eval_resamples(path, &body),
            without_eval_resamples(path, r["body"].as_str().unwrap()),
        );
        let (body, want) = (
            eval_graph_means_as_published(&body),
            eval_graph_means_as_published(&want),
        );
        if status != r["status"].as_u64().unwrap() as u16 || body != want {
            differences.push(format!(
                "{path} (team {}): {status} {}\n  expected {} {}",
                r["team"],
                &body[..body.len().min(300)],
                r["status"],
                &want[..want.len().min(300)]
            ));
        }
    }
    differences
}

/// An answer without what depends on eval's bootstrap resamples, which are keyed by each
/// deployment's secret since the fixture was made (docs/security.md): the intervals of eval
/// boards (JSON `ci`, CSV `*.ci_low`/`*.ci_high` columns, Markdown `[low, high]`) and eval
/// `compare` p-values and marks. Everything else must be the same bytes.
fn without_eval_resamples(path: &str, body: &str) -> String {
    let eval_board =
        path.contains("/leaderboard") && !path.contains("split=sft") && !path.contains("split=rl");
    let compare = path.contains("/compare?");
    if !eval_board && !compare {
        return body.to_string();
    }
    if let Ok(mut json) = serde_json::from_str::<Value>(body) {
        for row in json["rows"].as_array_mut().into_iter().flatten() {
            row.as_object_mut().unwrap().remove("ci");
        }
        for (_, figure) in json["figures"].as_object_mut().into_iter().flatten() {
            let figure = figure.as_object_mut().unwrap();
            // The mark too: a figure near p = 0.05 may fall on either side with other resamples.
            figure.remove("p_value");
            figure.remove("significant");
        }
        return json.to_string();
    }
    if path.contains("format=csv") {
        let mut lines = body.lines();
        let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
        let keep: Vec<bool> = header.iter().map(|c| !c.contains(".ci_")).collect();
        return std::iter::once(header.join(","))
            .chain(lines.map(|l| {
                l.split(',')
                    .zip(&keep)
                    .map(|(v, k)| if *k { v } else { "" })
                    .collect::<Vec<_>>()
                    .join(",")
            }))
            .collect::<Vec<_>>()
            .join("\n");
    }
    // Markdown: every `[low, high]` of numbers.
    let mut out = String::new();
    let mut rest = body;
    while let Some(open) = rest.find('[') {
        out.push_str(&rest[..open]);
        let after = &rest[open..];
        match after.find(']') {
            Some(close)
                if after[1..close]
                    .split(", ")
                    .all(|n| n.parse::<f64>().is_ok())
                    && after[1..close].contains(", ") =>
            {
                out.push_str("[ci]");
                rest = &after[close + 1..];
            }
            _ => {
                out.push('[');
                rest = &after[1..];
            }
        }
    }
    out.push_str(rest);
    out
}

/// A JSON answer with every team's eval row's graph means as the eval split publishes them
/// since the fixture was made (docs/security.md: the format and graph means at one decimal,
/// no component means; `team_graph_means`): applied to both sides, so that everything else
/// must still be the same bytes. Other answers are returned as they are.
fn eval_graph_means_as_published(body: &str) -> String {
    fn walk(v: &mut Value, eval: bool) {
        let eval = v
            .get("split")
            .and_then(Value::as_str)
            .map_or(eval, |s| s == "eval");
        if let Some(o) = v.as_object_mut() {
            if eval
                && o.get("baseline") == Some(&Value::Bool(false))
                && let Some(graph) = o.get_mut("row").and_then(|r| r.get_mut("graph"))
            {
                for key in ["format", "graph"] {
                    if let Some(x) = graph.get(key).and_then(Value::as_f64) {
                        graph[key] = serde_json::json!((x * 10.0).round() / 10.0);
                    }
                }
                // The components are flattened into the object, beside these three.
                if let Some(g) = graph.as_object_mut() {
                    g.retain(|k, _| ["items", "format", "graph"].contains(&k.as_str()));
                }
            }
            for (_, child) in o.iter_mut() {
                walk(child, eval);
            }
        } else if let Some(a) = v.as_array_mut() {
            for child in a {
                walk(child, eval);
            }
        }
    }
    match serde_json::from_str::<Value>(body) {
        Ok(mut json) => {
            walk(&mut json, false);
            json.to_string()
        }
        Err(_) => body.to_string(),
    }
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

/// Serves the store at `url` from `dir` and returns the answers that differ from `expected`.
async fn differences_on(dir: &Path, url: &str, expected: &Value) -> Vec<String> {
    let (mut child, http, _) = spawn_server(command_on(dir, url));
    let differences = answers(&http, expected).await;
    child.kill().unwrap();
    child.wait().unwrap();
    differences
}

fn migrate_store(dir: &Path, from: &str, to: &str) -> std::process::Output {
    command(dir)
        .args(["migrate-store", "--from", from, "--to", to])
        .output()
        .unwrap()
}

#[tokio::test]
async fn migrate_store_moves_it_to_postgresql_and_back_with_the_same_answers() {
    let Some(pg) = postgres_or_skip("migrate_store") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let sqlite = dir.path().join("cg.db");
    std::fs::write(&sqlite, fixture("cg.db.gz")).unwrap();
    std::fs::create_dir_all(dir.path().join("media")).unwrap();
    let expected: Value = serde_json::from_slice(&fixture("expected.json.gz")).unwrap();
    let sqlite = format!("sqlite://{}", sqlite.display());
    let postgres = new_postgres_database(&pg).await;

    // The old file (converted on the way) to PostgreSQL.
    let out = migrate_store(dir.path(), &sqlite, &postgres);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("submissions") && stderr.contains("6 rows"),
        "{stderr}"
    );
    let differences = differences_on(dir.path(), &postgres, &expected).await;
    assert!(
        differences.is_empty(),
        "on PostgreSQL, {} answers differ from main at 3e1780a:\n{}",
        differences.len(),
        differences.join("\n")
    );

    // A target that holds rows already is refused, and keeps them.
    let out = migrate_store(dir.path(), &sqlite, &postgres);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("new, empty database"), "{stderr}");
    assert!(
        differences_on(dir.path(), &postgres, &expected)
            .await
            .is_empty()
    );

    // And back, to a new SQLite file.
    let back = format!("sqlite://{}", dir.path().join("back.db").display());
    let out = migrate_store(dir.path(), &postgres, &back);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let differences = differences_on(dir.path(), &back, &expected).await;
    assert!(
        differences.is_empty(),
        "back on SQLite, {} answers differ from main at 3e1780a:\n{}",
        differences.len(),
        differences.join("\n")
    );
}
