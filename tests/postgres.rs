//! PostgreSQL as the store of several servers (docs/operations.md § PostgreSQL): three real
//! `chronograph serve` processes on one database, with the rules that must hold across them
//! because they live in the database's transactions: an eval quota spent once whichever server
//! a request reaches, an Idempotency-Key replayed by another server, a leaderboard that follows
//! a submission made through another server, and `backup` refusing and naming pg_dump.
//!
//! The tests need a PostgreSQL server: `CHRONOGRAPH_TEST_POSTGRES=postgres://USER@HOST:PORT`,
//! which `.ci/test` starts and sets (the suite's other servers then run on it too). Without it
//! they say so and pass, unless `CHRONOGRAPH_REQUIRE_POSTGRES` is set, as `.ci/test` sets it.

use chronograph_testkit as common;

use common::{
    command_on, import_with_teams_using, new_postgres_database, postgres_or_skip, spawn_server,
    submission_body, test_postgres,
};
use serde_json::Value;
use std::process::Child;

struct Servers(Vec<(Child, String)>);

impl Drop for Servers {
    fn drop(&mut self) {
        for (child, _) in &mut self.0 {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

const SUBMISSIONS: &str = "/api/v1/benchmarks/cgtest/submissions";

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn three_servers_on_one_database_keep_quotas_keys_and_boards() {
    let Some(pg) = postgres_or_skip("three_servers") else {
        return;
    };
    let url = new_postgres_database(&pg).await;
    let dir = tempfile::tempdir().unwrap();
    let make = || {
        let mut c = command_on(dir.path(), &url);
        c.env("CHRONOGRAPH__QUOTAS__EVAL_PER_DAY", "3");
        c
    };
    let tokens = import_with_teams_using(make, "case-101", 2);
    let servers = Servers(
        (0..3)
            .map(|_| {
                let (child, http, _) = spawn_server(make());
                (child, http)
            })
            .collect(),
    );
    let base = |i: usize| servers.0[i % 3].1.clone();
    let client = reqwest::Client::new();
    let body = submission_body("case-101", "eval", true, "m");

    // Two of the three slots of the day, through two servers.
    for i in 0..2 {
        let r = client
            .post(format!("{}{SUBMISSIONS}", base(i)))
            .bearer_auth(&tokens[0])
            .json(&body)
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 201, "{}", r.text().await.unwrap());
    }

    // 20 at once for the last slot, spread over the three servers: exactly one is stored.
    let mut tasks = Vec::new();
    for i in 0..20 {
        let (client, url, token, body) = (
            client.clone(),
            format!("{}{SUBMISSIONS}", base(i)),
            tokens[0].clone(),
            body.clone(),
        );
        tasks.push(tokio::spawn(async move {
            let r = client
                .post(url)
                .bearer_auth(token)
                .json(&body)
                .send()
                .await
                .unwrap();
            let status = r.status().as_u16();
            (status, r.json::<Value>().await.unwrap())
        }));
    }
    let mut statuses = Vec::new();
    for t in tasks {
        let (status, reply) = t.await.unwrap();
        if status != 201 {
            assert_eq!(
                (status, reply["error"]["code"].as_str()),
                (429, Some("quota_exceeded")),
                "{reply}"
            );
        }
        statuses.push(status);
    }
    assert_eq!(
        statuses.iter().filter(|&&s| s == 201).count(),
        1,
        "{statuses:?}"
    );
    // Every server counts the same three.
    for i in 0..3 {
        let me: Value = client
            .get(format!("{}/api/v1/teams/me", base(i)))
            .bearer_auth(&tokens[0])
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        let eval = me["quotas"]
            .as_array()
            .unwrap()
            .iter()
            .find(|q| q["split"] == "eval")
            .unwrap();
        assert_eq!(
            (eval["used_today"].as_u64(), eval["left_today"].as_u64()),
            (Some(3), Some(0)),
            "server {i}: {me}"
        );
    }

    // A NUL in an id or name (PostgreSQL's text holds none) is the client's error, not a 500.
    for path in [
        "/api/v1/submissions/sub_%00",
        "/api/v1/benchmarks/cg%00test/leaderboard",
        "/api/v1/benchmarks/cgtest/items/it%00",
    ] {
        let status = client
            .get(format!("{}{path}", base(0)))
            .send()
            .await
            .unwrap()
            .status()
            .as_u16();
        assert_eq!(status, 400, "{path}");
    }

    // An Idempotency-Key first used on one server is replayed by another.
    let sft = submission_body("case-101", "sft", true, "keyed");
    let send = |i: usize| {
        client
            .post(format!("{}{SUBMISSIONS}", base(i)))
            .bearer_auth(&tokens[1])
            .header("Idempotency-Key", "across-servers")
            .json(&sft)
            .send()
    };
    let first = send(0).await.unwrap();
    assert_eq!(first.status(), 201);
    let first: Value = first.json().await.unwrap();
    let again = send(1).await.unwrap();
    assert_eq!(again.status(), 200);
    assert!(again.headers().contains_key("idempotent-replayed"));
    let again: Value = again.json().await.unwrap();
    assert_eq!(first["id"], again["id"]);

    // Each server's leaderboard shows the three eval submissions made through the others.
    for i in 0..3 {
        let board: Value = client
            .get(format!("{}/api/v1/benchmarks/cgtest/leaderboard", base(i)))
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        assert!(
            !board["rows"].as_array().unwrap().is_empty(),
            "server {i}: {board}"
        );
    }
    drop(servers);

    // `backup` copies SQLite files only: on PostgreSQL it refuses and names pg_dump.
    let out_path = dir.path().join("copy.db");
    let out = command_on(dir.path(), &url)
        .args(["backup", "--out"])
        .arg(&out_path)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("pg_dump"), "{stderr}");
    assert!(!out_path.exists());
}

/// A bundle with a NUL in text stored as it is (here its description) is refused by `import`
/// on both stores, naming the field, so that a deployment can always move between them.
#[test]
fn a_bundle_with_a_nul_in_its_ids_or_names_is_refused_on_both_stores() {
    let dir = tempfile::tempdir().unwrap();
    let bundle = dir.path().join("bundle");
    std::fs::create_dir_all(&bundle).unwrap();
    let source = common::conformance("case-101").join("bundle");
    for file in ["items.jsonl", "samples.jsonl"] {
        std::fs::copy(source.join(file), bundle.join(file)).unwrap();
    }
    let mut info: Value =
        serde_json::from_slice(&std::fs::read(source.join("benchmark.json")).unwrap()).unwrap();
    info["description"] = Value::String("probes\u{0}".into());
    std::fs::write(bundle.join("benchmark.json"), info.to_string()).unwrap();
    let mut stores = vec![format!("sqlite://{}", dir.path().join("cg.db").display())];
    if let Some(pg) = test_postgres() {
        let rt = tokio::runtime::Runtime::new().unwrap();
        stores.push(rt.block_on(new_postgres_database(&pg)));
    }
    for url in stores {
        let out = command_on(dir.path(), &url)
            .arg("import")
            .arg("--allow-shared-scenes")
            .arg(&bundle)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{url}: {stderr}");
        assert!(
            stderr.contains("NUL") && stderr.contains("description"),
            "{url}: {stderr}"
        );
    }
}
