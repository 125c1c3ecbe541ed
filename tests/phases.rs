//! Challenge phases (docs/server.md § Phases), end to end against the real binary on the
//! tests' store (SQLite, or PostgreSQL when CHRONOGRAPH_TEST_POSTGRES is set): a phase added
//! with `chronograph phase add`, eval submissions scored over its public part only, its quotas,
//! final selection, a server killed and started again in the middle, a late submission refused
//! at no quota, and the reveal at `phase close`, whose final ranking equals `chronograph score`
//! offline on the private items it lists. Then the options: the Ladder, a hidden board, and a
//! phase still to come.

use chronograph_testkit as common;

use common::{
    TestServer, command, command_on, conformance, differences, import_with_teams_using, read_jsonl,
    spawn_server, submission_body, test_location,
};
use serde_json::{Value, json};
use std::collections::HashSet;
use std::path::Path;

const B: &str = "/api/v1/benchmarks/cgtest";

fn in_an_hour() -> String {
    let t = time::OffsetDateTime::now_utc() + time::Duration::HOUR;
    t.format(&time::format_description::well_known::Rfc3339)
        .unwrap()
}

/// The row `chronograph score` gives `predictions` over the eval items `keep` of case-101's
/// bundle, offline.
fn offline_row(dir: &Path, name: &str, predictions: &[Value], keep: &HashSet<String>) -> Value {
    let source = conformance("case-101").join("bundle");
    let bundle = dir.join(name);
    std::fs::create_dir_all(&bundle).unwrap();
    for f in ["benchmark.json", "samples.jsonl"] {
        std::fs::copy(source.join(f), bundle.join(f)).unwrap();
    }
    let items: Vec<String> = read_jsonl(&source.join("items.jsonl"))
        .into_iter()
        .filter(|i| keep.contains(i["id"].as_str().unwrap()))
        .map(|i| i.to_string())
        .collect();
    assert!(!items.is_empty());
    std::fs::write(bundle.join("items.jsonl"), items.join("\n") + "\n").unwrap();
    let lines: Vec<String> = predictions
        .iter()
        .filter(|p| keep.contains(p["item"].as_str().unwrap()))
        .map(|p| p.to_string())
        .collect();
    let file = dir.join(format!("{name}.jsonl"));
    std::fs::write(&file, lines.join("\n") + "\n").unwrap();
    let coord = std::fs::read_to_string(conformance("case-101").join("coord_mode"))
        .unwrap_or_else(|_| "norm01".into());
    let out = command(dir)
        .args(["score", "--json", "--coord-mode", coord.trim(), "--bundle"])
        .arg(&bundle)
        .arg("--predictions")
        .arg(&file)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// The figures of a row that Table 1 shows: overall, the tracks and the cells.
fn figures(row: &Value) -> Value {
    json!({"overall": row["overall"], "tracks": row["tracks"], "cells": row["cells"]})
}

struct Client {
    http: reqwest::Client,
    base: String,
}

impl Client {
    async fn send(
        &self,
        method: reqwest::Method,
        path: &str,
        token: Option<&str>,
        body: Option<&Value>,
    ) -> (u16, Value) {
        let mut r = self.http.request(method, format!("{}{path}", self.base));
        if let Some(t) = token {
            r = r.bearer_auth(t);
        }
        if let Some(b) = body {
            r = r.json(b);
        }
        let r = r.send().await.unwrap();
        let status = r.status().as_u16();
        (status, r.json().await.unwrap_or(Value::Null))
    }
    async fn get(&self, path: &str, token: Option<&str>) -> (u16, Value) {
        self.send(reqwest::Method::GET, path, token, None).await
    }
    async fn post(&self, path: &str, token: &str, body: &Value) -> (u16, Value) {
        self.send(reqwest::Method::POST, path, Some(token), Some(body))
            .await
    }
    async fn patch(&self, path: &str, token: &str, body: &Value) -> (u16, Value) {
        self.send(reqwest::Method::PATCH, path, Some(token), Some(body))
            .await
    }
}

#[tokio::test]
async fn a_phase_scores_the_public_part_until_its_close_reveals_the_private_part() {
    let dir = tempfile::tempdir().unwrap();
    let url = test_location(dir.path()).await.url();
    let cmd = || command_on(dir.path(), &url);
    let tokens = import_with_teams_using(cmd, "case-101", 2);
    let added = cmd()
        .args(["phase", "add", "cgtest", "dev", "--closes", &in_an_hour()])
        .args(["--per-day", "2", "--total", "3", "--finals", "1"])
        .output()
        .unwrap();
    assert!(
        added.status.success(),
        "{}",
        String::from_utf8_lossy(&added.stderr)
    );
    let (mut server, base) = {
        let (child, http, _) = spawn_server(cmd());
        (child, http)
    };
    let c = Client {
        http: reqwest::Client::new(),
        base,
    };
    let (status, phases) = c.get(&format!("{B}/phases"), None).await;
    assert_eq!(status, 200, "{phases}");
    let phase = &phases["phases"][0];
    assert_eq!(
        (
            phase["name"].as_str(),
            phase["state"].as_str(),
            phase["part"].as_str()
        ),
        (Some("dev"), Some("open"), Some("public"))
    );
    assert_eq!(
        (phase["eval_per_day"].as_u64(), phase["eval_total"].as_u64()),
        (Some(2), Some(3))
    );

    // team-0: its whole predictions, then the same less a quarter of its records.
    let full = submission_body("case-101", "eval", true, "m-full");
    let mut less = full.clone();
    less["model"]["name"] = json!("m-less");
    let n = less["predictions"].as_array().unwrap().len();
    less["predictions"]
        .as_array_mut()
        .unwrap()
        .truncate(n * 3 / 4);
    let (status, a) = c.post(&format!("{B}/submissions"), &tokens[0], &full).await;
    assert_eq!(status, 201, "{a}");
    assert_eq!(a["quota"]["used_total"], 1, "{a}");
    assert_eq!(a["quota"]["total"], 3, "the phase's own quota: {a}");
    let (status, a2) = c.post(&format!("{B}/submissions"), &tokens[0], &less).await;
    assert_eq!(status, 201, "{a2}");
    // The phase's quota per day (2) holds; nothing was stored for the refusal.
    let (status, refused) = c.post(&format!("{B}/submissions"), &tokens[0], &full).await;
    assert_eq!(status, 429, "{refused}");
    assert!(
        refused["error"]["message"]
            .as_str()
            .unwrap()
            .contains("phase `dev`"),
        "{refused}"
    );

    // Every published figure of the submission is the reply's, over the public part.
    let (_, board) = c.get(&format!("{B}/leaderboard"), None).await;
    let on_board = board["rows"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["submission"] == a["id"])
        .unwrap()
        .clone();
    assert!(
        differences("row", &figures(&a["row"]), &figures(&on_board["row"])).is_empty(),
        "{on_board}"
    );
    assert!(on_board["ci"].get("overall").is_some(), "{on_board}");
    let (_, view) = c
        .get(
            &format!("/api/v1/submissions/{}", a["id"].as_str().unwrap()),
            None,
        )
        .await;
    assert!(
        differences("row", &figures(&a["row"]), &figures(&view["row"])).is_empty(),
        "{view}"
    );
    assert_eq!(view["phase"], "dev");
    let (_, me) = c.get("/api/v1/teams/me", Some(&tokens[0])).await;
    assert_eq!(me["phases"][0]["phase"]["name"], "dev", "{me}");
    assert_eq!(me["phases"][0]["quota"]["used_total"], 2, "{me}");
    let (status, early) = c.get(&format!("{B}/phases/dev/final"), None).await;
    assert_eq!(status, 403, "no final ranking before the close: {early}");

    // team-1: one submission, selected as its final (the phase allows one).
    let (status, b) = c.post(&format!("{B}/submissions"), &tokens[1], &less).await;
    assert_eq!(status, 201, "{b}");
    let (status, b2) = c.post(&format!("{B}/submissions"), &tokens[1], &full).await;
    assert_eq!(status, 201, "{b2}");
    let b_id = b["id"].as_str().unwrap();
    let (status, chosen) = c
        .patch(
            &format!("/api/v1/submissions/{b_id}"),
            &tokens[1],
            &json!({"final": true}),
        )
        .await;
    assert_eq!(status, 200, "{chosen}");
    assert_eq!(chosen["final"], true);
    let (status, second) = c
        .patch(
            &format!("/api/v1/submissions/{}", b2["id"].as_str().unwrap()),
            &tokens[1],
            &json!({"final": true}),
        )
        .await;
    assert_eq!(status, 422, "one final only: {second}");

    // A server killed in the middle of the phase and started again serves the same.
    let (_, board) = c.get(&format!("{B}/leaderboard"), None).await;
    server.kill().unwrap();
    server.wait().unwrap();
    let (mut server, base) = {
        let (child, http, _) = spawn_server(cmd());
        (child, http)
    };
    let c = Client { base, ..c };
    let (_, again) = c.get(&format!("{B}/leaderboard"), None).await;
    assert_eq!(again["rows"], board["rows"]);
    let row_again = again["rows"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["submission"] == a["id"])
        .unwrap()
        .clone();
    assert!(differences("row", &figures(&a["row"]), &figures(&row_again["row"])).is_empty());

    // The close: `phase close` on the running deployment. A late submission is refused,
    // naming the phase and its dates, and nothing is counted.
    let closed = cmd()
        .args(["phase", "close", "cgtest", "dev"])
        .output()
        .unwrap();
    assert!(
        closed.status.success(),
        "{}",
        String::from_utf8_lossy(&closed.stderr)
    );
    let (_, before) = c.get("/api/v1/submissions?team=me", Some(&tokens[1])).await;
    let (status, late) = c.post(&format!("{B}/submissions"), &tokens[1], &full).await;
    assert_eq!(status, 403, "{late}");
    let message = late["error"]["message"].as_str().unwrap();
    assert!(
        message.contains("phase `dev`") && message.contains("closed at"),
        "{message}"
    );
    let (_, after) = c.get("/api/v1/submissions?team=me", Some(&tokens[1])).await;
    assert_eq!(
        before["submissions"].as_array().unwrap().len(),
        after["submissions"].as_array().unwrap().len()
    );

    // The reveal: the final ranking over the private part, which anyone can score again.
    let (status, ranking) = c.get(&format!("{B}/phases/dev/final"), None).await;
    assert_eq!(status, 200, "{ranking}");
    assert_eq!(ranking["phase"]["revealed"], true);
    let private: HashSet<String> = ranking["items"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i.as_str().unwrap().to_string())
        .collect();
    let eval_ids: HashSet<String> = read_jsonl(&conformance("case-101").join("bundle/items.jsonl"))
        .into_iter()
        .filter(|i| {
            let sample = i["sample"].as_str().unwrap().to_string();
            read_jsonl(&conformance("case-101").join("bundle/samples.jsonl"))
                .iter()
                .any(|s| s["id"] == sample.as_str() && s["split"] == "eval")
        })
        .map(|i| i["id"].as_str().unwrap().to_string())
        .collect();
    let public: HashSet<String> = eval_ids.difference(&private).cloned().collect();
    assert!(
        !private.is_empty() && !public.is_empty() && private.is_subset(&eval_ids),
        "{} private of {}",
        private.len(),
        eval_ids.len()
    );
    let rows = ranking["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2, "{ranking}");
    let team1 = rows.iter().find(|r| r["team"] == "team-1").unwrap();
    assert_eq!(
        (team1["submission"].as_str(), team1["selected"].as_bool()),
        (Some(b_id), Some(true)),
        "the selected final, not the better one"
    );
    let team0 = rows.iter().find(|r| r["team"] == "team-0").unwrap();
    assert_eq!(
        team0["submission"], a["id"],
        "by default the best public figure"
    );
    for (row, body, name) in [(team0, &full, "t0"), (team1, &less, "t1")] {
        let offline = offline_row(
            dir.path(),
            &format!("private-{name}"),
            body["predictions"].as_array().unwrap(),
            &private,
        );
        let d = differences("row", &figures(&offline), &figures(&row["row"]));
        assert!(
            d.is_empty(),
            "the private board equals `chronograph score` on the private items: {d:?}"
        );
    }
    // What the phase published while it ran was the public part's figures, to 1e-9.
    let offline = offline_row(
        dir.path(),
        "public-t0",
        full["predictions"].as_array().unwrap(),
        &public,
    );
    let d = differences("row", &figures(&offline), &figures(&a["row"]));
    assert!(d.is_empty(), "the reply was over the public part: {d:?}");
    // After the reveal the board is exact over every eval item again.
    let offline = offline_row(
        dir.path(),
        "all-t0",
        full["predictions"].as_array().unwrap(),
        &eval_ids,
    );
    let (_, board) = c.get(&format!("{B}/leaderboard"), None).await;
    let revealed = board["rows"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["submission"] == a["id"])
        .unwrap();
    assert!(differences("row", &figures(&offline), &figures(&revealed["row"])).is_empty());
    let cli = cmd()
        .args(["phase", "final", "cgtest", "dev"])
        .output()
        .unwrap();
    assert!(cli.status.success());
    let printed: Value = serde_json::from_slice(&cli.stdout).unwrap();
    assert_eq!(printed["rows"], ranking["rows"]);
    server.kill().unwrap();
    server.wait().unwrap();
}

async fn admin_server() -> TestServer {
    TestServer::start(&[conformance("case-101").join("bundle")], 2, |c| {
        c.admin.token = "admin-token".into();
    })
    .await
}

async fn add_phase(s: &TestServer, spec: Value) -> Value {
    let (status, _, body) = s
        .post(
            &format!("/api/v1/admin{}/phases", &B["/api/v1".len()..]),
            Some("admin-token"),
            &spec,
        )
        .await;
    assert_eq!(status, 201, "{body}");
    body
}

#[tokio::test]
async fn the_ladder_releases_a_score_only_when_it_beats_the_teams_best_by_its_step() {
    let s = admin_server().await;
    add_phase(&s, json!({"name": "ladder", "closes_at": in_an_hour(), "ladder_step": 5.0, "eval_per_day": 10})).await;
    let full = submission_body("case-101", "eval", true, "m");
    let mut worse = full.clone();
    worse["predictions"].as_array_mut().unwrap().truncate(20);
    let (status, _, first) = s
        .post(&format!("{B}/submissions"), Some(&s.tokens[0]), &full)
        .await;
    assert_eq!(status, 201, "{first}");
    let overall = first["row"]["overall"].as_f64().unwrap();
    assert!(
        (overall / 5.0 - (overall / 5.0).round()).abs() < 1e-9,
        "rounded to the step: {overall}"
    );
    let (status, _, second) = s
        .post(&format!("{B}/submissions"), Some(&s.tokens[0]), &worse)
        .await;
    assert_eq!(status, 201, "{second}");
    assert_eq!(
        second["row"]["overall"], first["row"]["overall"],
        "no better by the step: the best is published again"
    );
    let (_, board) = s.get(&format!("{B}/leaderboard")).await;
    for row in board["rows"].as_array().unwrap() {
        assert!(
            row["ci"].as_object().unwrap().is_empty(),
            "no interval beside a Ladder's release: {row}"
        );
    }
    let (status, _, other) = s
        .post(&format!("{B}/submissions"), Some(&s.tokens[1]), &full)
        .await;
    assert_eq!(status, 201, "{other}");
    let (status, cmp) = s
        .get(&format!(
            "{B}/compare?a={}&b={}",
            first["id"].as_str().unwrap(),
            other["id"].as_str().unwrap()
        ))
        .await;
    assert_eq!(status, 403, "{cmp}");
    s.stop().await;
}

#[tokio::test]
async fn a_hidden_board_lists_no_team_and_a_phase_to_come_takes_nothing_yet() {
    let s = admin_server().await;
    add_phase(
        &s,
        json!({"name": "blind", "closes_at": in_an_hour(), "board_shown": false}),
    )
    .await;
    let full = submission_body("case-101", "eval", true, "m");
    let (status, _, mine) = s
        .post(&format!("{B}/submissions"), Some(&s.tokens[0]), &full)
        .await;
    assert_eq!(status, 201, "{mine}");
    assert!(
        mine["row"]["overall"].is_number(),
        "the team sees its own figures: {mine}"
    );
    assert!(mine.get("rank").is_none(), "{mine}");
    let (_, board) = s.get(&format!("{B}/leaderboard")).await;
    assert!(
        board["rows"]
            .as_array()
            .unwrap()
            .iter()
            .all(|r| r["baseline"] == true),
        "{board}"
    );
    // Nor by its id, to anyone but the team (as a private submission answers).
    let mine_id = mine["id"].as_str().unwrap();
    let (status, other) = s.get(&format!("/api/v1/submissions/{mine_id}")).await;
    assert_eq!(status, 404, "{other}");
    let (status, own) = s
        .get_as(&format!("/api/v1/submissions/{mine_id}"), &s.tokens[0])
        .await;
    assert_eq!(status, 200, "{own}");
    // Overlapping windows are refused; a phase to come refuses submissions until it opens.
    let (status, _, overlap) = s
        .post(
            "/api/v1/admin/benchmarks/cgtest/phases",
            Some("admin-token"),
            &json!({"name": "again", "closes_at": in_an_hour()}),
        )
        .await;
    assert_eq!(status, 409, "{overlap}");
    let (status, _, closed) = s
        .post(
            "/api/v1/admin/benchmarks/cgtest/phases/blind/close",
            Some("admin-token"),
            &json!({}),
        )
        .await;
    assert_eq!(status, 200, "{closed}");
    let later = (time::OffsetDateTime::now_utc() + time::Duration::DAY)
        .format(&time::format_description::well_known::Rfc3339)
        .unwrap();
    let end = (time::OffsetDateTime::now_utc() + time::Duration::days(2))
        .format(&time::format_description::well_known::Rfc3339)
        .unwrap();
    add_phase(
        &s,
        json!({"name": "final", "opens_at": later, "closes_at": end}),
    )
    .await;
    let (status, _, refused) = s
        .post(&format!("{B}/submissions"), Some(&s.tokens[0]), &full)
        .await;
    assert_eq!(status, 403, "{refused}");
    let message = refused["error"]["message"].as_str().unwrap();
    assert!(
        message.contains("phase `final` opens at") && message.contains("phase `blind`"),
        "{message}"
    );
    let (status, _, bad) = s
        .post(
            "/api/v1/admin/benchmarks/cgtest/phases",
            Some("admin-token"),
            &json!({"name": "x", "closes_at": "tomorrow"}),
        )
        .await;
    assert_eq!(status, 422, "{bad}");
    assert!(bad.to_string().contains("closes_at"), "{bad}");
    // A phase to come cannot be closed (its reveal would publish its private part at once):
    // it is removed instead; windows in the past, phases that take nothing, degenerate parts
    // and names that are no path segment are refused, each naming its field.
    let (status, _, early) = s
        .post(
            "/api/v1/admin/benchmarks/cgtest/phases/final/close",
            Some("admin-token"),
            &json!({}),
        )
        .await;
    assert_eq!(status, 409, "{early}");
    let past = "2020-01-02T00:00:00Z";
    for (spec, field) in [
        (
            json!({"name": "old", "opens_at": "2020-01-01T00:00:00Z", "closes_at": past}),
            "closes_at",
        ),
        (
            json!({"name": "none", "opens_at": end, "closes_at": "2099-01-01T00:00:00Z", "eval_per_day": 0}),
            "eval_per_day",
        ),
        (
            json!({"name": "thin", "opens_at": end, "closes_at": "2099-01-01T00:00:00Z", "private_fraction": 1e-300}),
            "private_fraction",
        ),
        (
            json!({"name": "a/b", "opens_at": end, "closes_at": "2099-01-01T00:00:00Z"}),
            "name",
        ),
        (
            json!({"name": "..", "opens_at": end, "closes_at": "2099-01-01T00:00:00Z"}),
            "name",
        ),
    ] {
        let (status, _, refused) = s
            .post(
                "/api/v1/admin/benchmarks/cgtest/phases",
                Some("admin-token"),
                &spec,
            )
            .await;
        assert_eq!(status, 422, "{spec}: {refused}");
        assert_eq!(refused["error"]["details"][0]["field"], field, "{refused}");
    }
    s.stop().await;
}
