//! The model team's loop (issue 15) against a live server over real sockets: `chronograph
//! submit` with `--dry-run` and for real (the binary, as a team runs it), the quota figures of
//! `GET /teams/me` against the quota rules after a few submissions, the team's own listing page
//! by page, per-item records with cell, template, answers and why an answer was not read, the
//! item view with its predicted trace against the reference, and their gRPC equivalents.

use chronograph_testkit as common;

use chronograph::grpc::pb;
use common::{TestServer, binary, conformance, read_jsonl, submission_body};
use pb::submission_service_client::SubmissionServiceClient;
use serde_json::{Value, json};
use std::process::Command;
use tonic::metadata::MetadataValue;

fn bundle() -> std::path::PathBuf {
    conformance("case-101").join("bundle")
}

/// `chronograph submit` against `server` as team 0, in an empty folder (no config.toml).
fn submit(server: &TestServer, args: &[&str]) -> std::process::Output {
    let dir = tempfile::tempdir().unwrap();
    Command::new(binary())
        .current_dir(dir.path())
        .arg("submit")
        .args(["--server", &server.base, "--benchmark", "cgtest"])
        .args(args)
        .env("CHRONOGRAPH_TOKEN", &server.tokens[0])
        .env_remove("CHRONOGRAPH_SERVER")
        .output()
        .unwrap()
}

fn text(out: &std::process::Output) -> (String, String) {
    (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// POSTs a submission as `token`; returns status and body.
async fn post(server: &TestServer, token: &str, body: &Value) -> (u16, Value) {
    let (status, _, reply) = server
        .post("/api/v1/benchmarks/cgtest/submissions", Some(token), body)
        .await;
    (status, reply)
}

/// The eval quota entry of `GET /teams/me`.
async fn eval_quota(server: &TestServer) -> Value {
    let (status, me) = server.get_as("/api/v1/teams/me", &server.tokens[0]).await;
    assert_eq!(status, 200, "{me}");
    me["quotas"]
        .as_array()
        .unwrap()
        .iter()
        .find(|q| q["split"] == "eval")
        .cloned()
        .unwrap()
}

#[tokio::test(flavor = "multi_thread")]
async fn submit_dry_run_and_submit_from_the_command_line_spend_the_quota_as_the_rules_say() {
    let server = TestServer::start(&[bundle()], 1, |c| {
        c.quotas.eval_per_day = 3;
        c.quotas.eval_total = 4;
    })
    .await;
    let predictions = conformance("case-101").join("predictions.jsonl");
    let file = predictions.to_str().unwrap();
    let coord = std::fs::read_to_string(conformance("case-101").join("coord_mode")).unwrap();
    let coord = coord.trim();

    // A dry run checks and spends nothing.
    let out = submit(
        &server,
        &[
            "--model",
            "cli model",
            "--coord-mode",
            coord,
            "--dry-run",
            file,
        ],
    );
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stdout}{stderr}");
    assert!(
        stdout.contains("the submission is valid: 174 predictions"),
        "{stdout}"
    );
    assert!(
        stdout.contains("nothing was scored or stored, no quota spent"),
        "{stdout}"
    );
    let q = eval_quota(&server).await;
    assert_eq!(
        (q["used_today"].as_u64(), q["left_today"].as_u64()),
        (Some(0), Some(3)),
        "{q}"
    );
    let (_, board) = server.get("/api/v1/benchmarks/cgtest/leaderboard").await;
    assert_eq!(board["rows"].as_array().unwrap().len(), 0);

    // A dry run of a broken file names the record, exit 2, and spends nothing.
    let dir = tempfile::tempdir().unwrap();
    let broken = dir.path().join("broken.jsonl");
    std::fs::write(&broken, "{\"item\": \"no-such-item\", \"output\": \"A\"}\n").unwrap();
    let out = submit(
        &server,
        &["--model", "m", "--dry-run", broken.to_str().unwrap()],
    );
    let (stdout, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(2), "{stdout}{stderr}");
    assert!(stderr.contains("no-such-item"), "{stderr}");

    // An empty file is refused before anything is sent.
    let empty = dir.path().join("empty.jsonl");
    std::fs::write(&empty, "\n").unwrap();
    let out = submit(&server, &["--model", "m", empty.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out).1.contains("holds no predictions"),
        "{:?}",
        text(&out)
    );

    // The real thing: the Table 1 row, its rank, its page and the quota left.
    let out = submit(
        &server,
        &[
            "--model",
            "cli model",
            "--public",
            "--coord-mode",
            coord,
            "--prompt-style",
            "graph",
            "--idempotency-key",
            "k-1",
            file,
        ],
    );
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stdout}{stderr}");
    assert!(
        stdout.contains("Understanding") && stdout.contains("cli model"),
        "{stdout}"
    );
    assert!(
        stdout.contains("rank: 1 on the eval leaderboard"),
        "{stdout}"
    );
    let page = format!("page: {}/#/submission/sub_", server.base);
    assert!(stdout.contains(&page), "{stdout}");
    assert!(
        stdout.contains("quota: 2 eval submissions left today (1 made), 3 in all"),
        "{stdout}"
    );
    assert!(stderr.contains("idempotency key: k-1"), "{stderr}");

    // The same key again: the first submission, no slot spent.
    let again = submit(
        &server,
        &[
            "--model",
            "cli model",
            "--public",
            "--coord-mode",
            coord,
            "--prompt-style",
            "graph",
            "--idempotency-key",
            "k-1",
            file,
        ],
    );
    let (stdout2, stderr2) = text(&again);
    assert!(again.status.success(), "{stdout2}{stderr2}");
    assert!(
        stderr2.contains("the reply is the first submission's"),
        "{stderr2}"
    );
    let q = eval_quota(&server).await;
    assert_eq!(q["used_today"], 1, "{q}");

    // Two more (private, a key each): the day's three are used; the total leaves one, today none.
    for key in ["k-2", "k-3"] {
        let out = submit(
            &server,
            &[
                "--model",
                "cli model",
                "--coord-mode",
                coord,
                "--idempotency-key",
                key,
                file,
            ],
        );
        assert!(out.status.success(), "{:?}", text(&out));
        assert!(text(&out).0.contains("rank: none"), "{:?}", text(&out));
    }
    let q = eval_quota(&server).await;
    assert_eq!(q["used_today"], 3, "{q}");
    assert_eq!(q["used_total"], 3, "{q}");
    assert_eq!(q["per_day"], 3, "{q}");
    assert_eq!(q["total"], 4, "{q}");
    assert_eq!(q["left_today"], 0, "{q}");
    assert_eq!(q["left_total"], 1, "{q}");
    let tomorrow =
        time::OffsetDateTime::now_utc().replace_time(time::Time::MIDNIGHT) + time::Duration::DAY;
    let tomorrow = tomorrow
        .format(&time::format_description::well_known::Rfc3339)
        .unwrap();
    assert_eq!(q["resets_at"], tomorrow, "{q}");

    // The fourth of the day is refused, exit 2 (a refused request, as a 422 is), with the
    // server's reason; a dry run says so too.
    for extra in [&["--dry-run"][..], &[]] {
        let mut args = vec!["--model", "cli model", "--coord-mode", coord];
        args.extend_from_slice(extra);
        args.push(file);
        let out = submit(&server, &args);
        let (stdout, stderr) = text(&out);
        assert_eq!(out.status.code(), Some(2), "{stdout}{stderr}");
        assert!(
            stderr.contains("429") && stderr.contains("today"),
            "{stderr}"
        );
    }
    let q = eval_quota(&server).await;
    assert_eq!(q["used_total"], 3, "{q}");

    // sft and rl have no limit: counted, never capped.
    let (status, me) = server.get_as("/api/v1/teams/me", &server.tokens[0]).await;
    assert_eq!(status, 200);
    let sft = me["quotas"]
        .as_array()
        .unwrap()
        .iter()
        .find(|q| q["split"] == "sft")
        .unwrap();
    assert_eq!(
        (sft["per_day"].clone(), sft["left_today"].clone()),
        (Value::Null, Value::Null)
    );
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn a_team_lists_its_own_submissions_page_by_page_newest_first() {
    let server = TestServer::start(&[bundle()], 2, |_| {}).await;
    let mut ids = Vec::new();
    for i in 0..3 {
        let body = submission_body("case-101", "sft", i == 0, &format!("model {i}"));
        let (status, reply) = post(&server, &server.tokens[0], &body).await;
        assert_eq!(status, 201, "{reply}");
        assert_eq!(
            reply["page"],
            format!("/#/submission/{}", reply["id"].as_str().unwrap())
        );
        assert_eq!(reply["quota"]["split"], "sft");
        assert_eq!(reply["quota"]["used_total"], i + 1);
        assert_eq!(
            reply["rank"].is_u64(),
            i == 0,
            "only the public one is ranked: {reply}"
        );
        ids.push(reply["id"].as_str().unwrap().to_string());
    }
    let other = submission_body("case-101", "sft", false, "theirs");
    let (status, _) = post(&server, &server.tokens[1], &other).await;
    assert_eq!(status, 201);

    let token = &server.tokens[0];
    let (status, first) = server
        .get_as("/api/v1/submissions?team=me&limit=2", token)
        .await;
    assert_eq!(status, 200, "{first}");
    let listed: Vec<&str> = first["submissions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["id"].as_str().unwrap())
        .collect();
    assert_eq!(listed, [ids[2].as_str(), ids[1].as_str()]);
    assert!(
        first["submissions"][0].get("items").is_none(),
        "no per-item scores in a listing"
    );
    let cursor = first["next_cursor"].as_str().unwrap();
    let (_, second) = server
        .get_as(
            &format!("/api/v1/submissions?team=me&limit=2&cursor={cursor}"),
            token,
        )
        .await;
    assert_eq!(second["submissions"][0]["id"], ids[0].as_str());
    assert_eq!(second["submissions"].as_array().unwrap().len(), 1);
    assert!(second.get("next_cursor").is_none(), "{second}");

    // Another team's id is no cursor of this listing; other teams cannot be listed.
    let (_, theirs) = server
        .get_as("/api/v1/submissions?team=me", &server.tokens[1])
        .await;
    let their_id = theirs["submissions"][0]["id"].as_str().unwrap().to_string();
    assert_eq!(theirs["submissions"].as_array().unwrap().len(), 1);
    let (status, _) = server
        .get_as(
            &format!("/api/v1/submissions?team=me&cursor={their_id}"),
            token,
        )
        .await;
    assert_eq!(status, 400);
    let (status, _) = server
        .get_as("/api/v1/submissions?team=team-1", token)
        .await;
    assert_eq!(status, 400);
    let (status, _) = server.get("/api/v1/submissions?team=me").await;
    assert_eq!(status, 401);
    let (status, _) = server.get("/api/v1/teams/me").await;
    assert_eq!(status, 401);

    // The same over gRPC.
    let channel = tonic::transport::Channel::from_shared(server.grpc.clone())
        .unwrap()
        .connect()
        .await
        .unwrap();
    let mut client = SubmissionServiceClient::new(channel);
    let authorized = |message| {
        let mut r = tonic::Request::new(message);
        r.metadata_mut().insert(
            "authorization",
            MetadataValue::try_from(format!("Bearer {token}")).unwrap(),
        );
        r
    };
    let team = client
        .get_team(authorized(pb::GetTeamRequest {}))
        .await
        .unwrap()
        .into_inner();
    assert_eq!(team.team, "team-0");
    let sft = team.quotas.iter().find(|q| q.split == "sft").unwrap();
    assert_eq!((sft.used_total, sft.per_day), (3, None));
    let page = client
        .list_submissions({
            let mut r = tonic::Request::new(pb::ListSubmissionsRequest {
                cursor: None,
                limit: Some(2),
            });
            r.metadata_mut().insert(
                "authorization",
                MetadataValue::try_from(format!("Bearer {token}")).unwrap(),
            );
            r
        })
        .await
        .unwrap()
        .into_inner();
    let grpc_ids: Vec<&str> = page.submissions.iter().map(|s| s.id.as_str()).collect();
    assert_eq!(grpc_ids, [ids[2].as_str(), ids[1].as_str()]);
    assert_eq!(page.next_cursor.as_deref(), Some(ids[1].as_str()));
    let anonymous = client.get_team(pb::GetTeamRequest {}).await.unwrap_err();
    assert_eq!(anonymous.code(), tonic::Code::Unauthenticated);
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn per_item_records_carry_the_cell_the_answers_and_why_and_the_item_view_its_trace() {
    let server = TestServer::start(&[bundle()], 2, |_| {}).await;
    let token = &server.tokens[0];
    let mut records = read_jsonl(&conformance("case-101").join("predictions-sft.jsonl"));
    // One record whose completion names no choice, one item left out.
    let mc = records
        .iter()
        .position(|r| r.get("answer").is_some_and(Value::is_string) && r.get("trace").is_none())
        .unwrap_or(1);
    let unread = records[mc]["item"].as_str().unwrap().to_string();
    records[mc] = json!({"item": unread, "output": "I cannot tell from these frames."});
    let left_out = records.pop().unwrap()["item"].as_str().unwrap().to_string();
    let with_trace = records.iter().find(|r| r.get("trace").is_some()).unwrap()["item"]
        .as_str()
        .unwrap()
        .to_string();
    let body = json!({"split": "sft", "model": {"name": "analysis"}, "coord_mode":
        std::fs::read_to_string(conformance("case-101").join("coord_mode")).unwrap().trim(),
        "predictions": records});
    let (status, reply) = post(&server, token, &body).await;
    assert_eq!(status, 201, "{reply}");
    let id = reply["id"].as_str().unwrap();

    let (status, view) = server
        .get_as(&format!("/api/v1/submissions/{id}"), token)
        .await;
    assert_eq!(status, 200);
    let items = view["items"].as_array().unwrap();
    for r in items {
        for field in [
            "item",
            "answer",
            "parsed",
            "reward",
            "setting",
            "category",
            "template",
            "domain",
            "horizon",
            "missing",
            "reference_answer",
        ] {
            assert!(r.get(field).is_some(), "{field} missing in {r}");
        }
        assert_eq!(
            r["parsed"] == false,
            r.get("reason").is_some(),
            "a reason exactly when unread: {r}"
        );
    }
    let by_id = |item: &str| items.iter().find(|r| r["item"] == item).unwrap();
    let r = by_id(&unread);
    assert_eq!(r["parsed"], false);
    assert!(
        r["reason"]
            .as_str()
            .unwrap()
            .starts_with("not one of the choices"),
        "{r}"
    );
    assert!(
        r["reason"].as_str().unwrap().contains("no <answer> block"),
        "{r}"
    );
    let r = by_id(&left_out);
    assert_eq!(
        (r["missing"].clone(), r["reason"].clone()),
        (json!(true), json!("missing: no record for the item"))
    );
    let read = items
        .iter()
        .find(|r| r["parsed"] == true && r["reference_answer"].is_string())
        .unwrap();
    assert!(
        read["extracted"]
            .as_str()
            .is_some_and(|l| "ABCD".contains(l)),
        "{read}"
    );
    let grounding = items.iter().find(|r| r["reference_answer"].is_object());
    if let Some(g) = grounding {
        assert!(
            g["reference_answer"]
                .get("box2d")
                .or(g["reference_answer"].get("box3d"))
                .is_some(),
            "{g}"
        );
    }

    // The item view: the prediction as submitted and its trace against the reference.
    let (status, one) = server
        .get_as(
            &format!("/api/v1/submissions/{id}/items/{with_trace}"),
            token,
        )
        .await;
    assert_eq!(status, 200, "{one}");
    assert_eq!(one["record"]["item"], with_trace.as_str());
    assert_eq!(one["prediction"]["item"], with_trace.as_str());
    let (_, item) = server
        .get(&format!("/api/v1/benchmarks/cgtest/items/{with_trace}"))
        .await;
    let reference_states = item["reference"]["trace"]["states"]
        .as_array()
        .unwrap()
        .len();
    assert_eq!(
        one["trace"]["alignment"].as_array().unwrap().len(),
        reference_states
    );
    assert!(
        !one["trace"]["predicted"]["states"]
            .as_array()
            .unwrap()
            .is_empty()
    );
    let matched: usize = one["trace"]["alignment"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|a| a["nodes"].as_array().map(Vec::len))
        .sum();
    assert!(
        matched > 0,
        "the oracle-like prediction matches nodes: {one}"
    );

    // Not the owner, an unknown item, an eval submission: 404.
    let (status, _) = server
        .get_as(
            &format!("/api/v1/submissions/{id}/items/{with_trace}"),
            &server.tokens[1],
        )
        .await;
    assert_eq!(status, 404);
    let (status, _) = server
        .get_as(&format!("/api/v1/submissions/{id}/items/nope"), token)
        .await;
    assert_eq!(status, 404);
    let eval = submission_body("case-101", "eval", false, "eval");
    let (_, reply) = post(&server, token, &eval).await;
    let eval_id = reply["id"].as_str().unwrap();
    let eval_item = read_jsonl(&conformance("case-101").join("predictions.jsonl"))[0]["item"]
        .as_str()
        .unwrap()
        .to_string();
    let (status, body) = server
        .get_as(
            &format!("/api/v1/submissions/{eval_id}/items/{eval_item}"),
            token,
        )
        .await;
    assert_eq!(status, 404, "{body}");
    let (_, eval_view) = server
        .get_as(&format!("/api/v1/submissions/{eval_id}"), token)
        .await;
    assert!(
        eval_view.get("items").is_none(),
        "eval stays aggregate-only"
    );
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn an_empty_submission_is_refused_and_spends_no_quota() {
    let server = TestServer::start(&[bundle()], 1, |_| {}).await;
    let body = json!({"split": "eval", "model": {"name": "nothing"}, "predictions": []});
    let (status, reply) = post(&server, &server.tokens[0], &body).await;
    assert_eq!(status, 422, "{reply}");
    assert_eq!(reply["error"]["details"][0]["field"], "predictions");
    assert_eq!(eval_quota(&server).await["used_total"], 0);
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn run_conditions_are_kept_and_filter_the_leaderboard() {
    let server = TestServer::start(&[bundle()], 1, |_| {}).await;
    let mut replies = Vec::new();
    for style in ["direct", "graph"] {
        let mut body = submission_body("case-101", "eval", true, "ablated");
        body["model"]["prompt_style"] = json!(style);
        body["model"]["reasoning_effort"] = json!("high");
        body["model"]["paper_url"] = json!("https://example.org/paper");
        let (status, reply) = post(&server, &server.tokens[0], &body).await;
        assert_eq!(status, 201, "{reply}");
        replies.push(reply);
    }
    let (_, all) = server.get("/api/v1/benchmarks/cgtest/leaderboard").await;
    assert_eq!(all["rows"].as_array().unwrap().len(), 2);
    // The reply's rank is the board's: the same predictions tie, and share rank 1.
    for reply in &replies {
        let row = all["rows"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["submission"] == reply["id"])
            .unwrap();
        assert_eq!(row["rank"], 1);
        assert_eq!(reply["rank"], row["rank"], "{reply}");
    }
    let (_, graph) = server
        .get("/api/v1/benchmarks/cgtest/leaderboard?prompt_style=graph")
        .await;
    let rows = graph["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0]["model"]["prompt_style"], "graph");
    assert_eq!(rows[0]["model"]["paper_url"], "https://example.org/paper");
    assert_eq!(rows[0]["rank"], 1);
    let (status, csv) = server
        .client
        .get(server.url("/api/v1/benchmarks/cgtest/leaderboard?prompt_style=graph&format=csv"))
        .send()
        .await
        .map(|r| (r.status().as_u16(), r))
        .unwrap();
    assert_eq!(status, 200);
    assert_eq!(
        csv.text().await.unwrap().lines().count(),
        2,
        "a header and the one row"
    );
    // An unknown field is refused, naming it.
    let mut body = submission_body("case-101", "eval", true, "typo");
    body["model"]["promt_style"] = json!("graph");
    let (status, reply) = post(&server, &server.tokens[0], &body).await;
    assert!(status == 400 || status == 422, "{status} {reply}");
    assert!(reply.to_string().contains("promt_style"), "{reply}");
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn changed_answers_are_counted_as_the_score_reads_them() {
    // The rule on, as deployed: an eval submission changes at least 20 answers of each earlier.
    let server = TestServer::start(&[bundle()], 1, |c| c.quotas.eval_min_changed = 20).await;
    let first = submission_body("case-101", "eval", false, "first");
    let (status, _) = post(&server, &server.tokens[0], &first).await;
    assert_eq!(status, 201);
    // Case and white space changed in 30 answers, each read as before: to the score no answer
    // changed, so the submission is refused before scoring, at no quota.
    let mut cosmetic = first.clone();
    let mut touched = 0;
    for record in cosmetic["predictions"].as_array_mut().unwrap() {
        if touched >= 30 {
            break;
        }
        if let Some(Value::String(answer)) = record.get("answer").cloned()
            && answer.trim().len() == 1
        {
            record["answer"] = json!(format!(" {} ", answer.to_lowercase()));
            touched += 1;
        } else if let Some(Value::String(output)) = record.get("output").cloned() {
            record["output"] = json!(format!("{output}  \n"));
            touched += 1;
        }
    }
    assert_eq!(touched, 30, "the case has 30 answers to touch");
    let (status, reply) = post(&server, &server.tokens[0], &cosmetic).await;
    assert_eq!(status, 422, "cosmetic changes are no changes: {reply}");
    assert!(
        reply["error"]["message"]
            .as_str()
            .unwrap()
            .contains("changes 0 answers"),
        "{reply}"
    );
    let (status, _, reply) = server
        .post(
            "/api/v1/benchmarks/cgtest/submissions?dry_run=true",
            Some(&server.tokens[0]),
            &cosmetic,
        )
        .await;
    assert_eq!(status, 422, "a dry run says so too: {reply}");
    assert_eq!(eval_quota(&server).await["used_total"], 1);
    server.stop().await;
}
