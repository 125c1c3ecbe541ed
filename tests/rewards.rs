//! Benchmark versions that do not move under a trainer, and tokens scoped to rewards: a second
//! version and a second benchmark imported while a reward client runs change no reward until
//! `promote`; every route takes `?version=` (gRPC a `version` or `id@version`); every reward
//! reply names its version and fingerprint; a bare `/get_reward` label that two benchmarks hold
//! is refused naming both; a reward token scores and can do nothing else.

use chronograph_testkit as common;

use chronograph::grpc::pb;
use common::{TestServer, conformance, read_jsonl};
use pb::reward_service_client::RewardServiceClient;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// A multiple-choice rl item that predictions-rl.jsonl answers right (reward 1).
const CHANGED: &str = "it00232";

/// case-101's bundle, copied with another version, id, item-id prefix, or `CHANGED`'s answer.
fn bundle(dir: &Path, name: &str, version: &str, id: &str, prefix: &str, change: bool) -> PathBuf {
    let from = conformance("case-101").join("bundle");
    let to = dir.join(name);
    std::fs::create_dir_all(&to).unwrap();
    std::fs::copy(from.join("samples.jsonl"), to.join("samples.jsonl")).unwrap();
    let mut info: Value =
        serde_json::from_str(&std::fs::read_to_string(from.join("benchmark.json")).unwrap())
            .unwrap();
    info["version"] = json!(version);
    info["id"] = json!(id);
    std::fs::write(to.join("benchmark.json"), info.to_string()).unwrap();
    let items: String = read_jsonl(&from.join("items.jsonl"))
        .into_iter()
        .map(|mut item| {
            if change && item["id"] == CHANGED {
                let answer = item["answer"].as_str().unwrap().to_string();
                item["answer"] = json!(if answer == "A" { "B" } else { "A" });
            }
            item["id"] = json!(format!("{prefix}{}", item["id"].as_str().unwrap()));
            item.to_string() + "\n"
        })
        .collect();
    std::fs::write(to.join("items.jsonl"), items).unwrap();
    to
}

async fn import(s: &TestServer, path: &Path) {
    let b = chronograph::bundle::load(path).unwrap();
    s.service.store().import(&b, &[]).await.unwrap();
}

/// The rl completions of case-101 given as text, `CHANGED` first.
fn rollouts() -> Vec<(String, String)> {
    let mut r: Vec<(String, String)> =
        read_jsonl(&conformance("case-101").join("predictions-rl.jsonl"))
            .into_iter()
            .filter_map(|p| {
                Some((
                    p["item"].as_str()?.to_string(),
                    p["output"].as_str()?.to_string(),
                ))
            })
            .collect();
    let at = r.iter().position(|(i, _)| i == CHANGED).unwrap();
    let changed = r.remove(at);
    r.insert(0, changed);
    r.truncate(12);
    r
}

fn score_request(
    benchmark: &str,
    version: &str,
    rollouts: &[(String, String)],
) -> pb::ScoreRequest {
    pb::ScoreRequest {
        benchmark: benchmark.into(),
        rollouts: rollouts
            .iter()
            .map(|(item, completion)| pb::Rollout {
                item: item.clone(),
                completion: completion.clone(),
            })
            .collect(),
        weights: None,
        coord_mode: String::new(),
        version: version.into(),
    }
}

fn authorized<T>(message: T, token: &str) -> tonic::Request<T> {
    let mut r = tonic::Request::new(message);
    r.metadata_mut()
        .insert("authorization", format!("Bearer {token}").parse().unwrap());
    r
}

async fn rewards(
    client: &mut RewardServiceClient<tonic::transport::Channel>,
    token: &str,
    request: pb::ScoreRequest,
) -> (Vec<f64>, String, String) {
    let reply = client
        .score(authorized(request, token))
        .await
        .unwrap()
        .into_inner();
    assert_eq!(reply.benchmark, "cgtest");
    assert!(
        !reply.fingerprint.is_empty(),
        "the reply names no fingerprint"
    );
    (
        reply.rewards.iter().map(|r| r.reward).collect(),
        reply.version,
        reply.fingerprint,
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn imports_change_no_reward_until_promote_and_every_reply_names_its_version() {
    // The imports below go to the store directly, as another process's would: with nothing
    // remembered, each reaches the rewards at once (what remembering changes is tested in
    // `a_rotated_token_stops_at_once_here_and_within_refresh_ms_from_elsewhere`).
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |c| {
        c.admin.token = "admin-secret".into();
        c.rewards.refresh_ms = 0;
    })
    .await;
    let token = s.tokens[0].clone();
    let batch = rollouts();
    let mut client = RewardServiceClient::connect(s.grpc.clone()).await.unwrap();
    let (before, version, fingerprint) =
        rewards(&mut client, &token, score_request("cgtest", "", &batch)).await;
    assert_eq!(version, "1.0");
    assert!(
        (before[0] - 1.0).abs() < 1e-12,
        "{CHANGED} is answered right"
    );

    // A reward client runs through the imports, bare and pinned, and sees nothing move.
    let stop = Arc::new(AtomicBool::new(false));
    let runner = {
        let (grpc, token, batch, before, stop) = (
            s.grpc.clone(),
            token.clone(),
            batch.clone(),
            before.clone(),
            stop.clone(),
        );
        tokio::spawn(async move {
            let mut client = RewardServiceClient::connect(grpc).await.unwrap();
            let mut calls = 0;
            while !stop.load(Ordering::SeqCst) {
                for request in [
                    score_request("cgtest", "", &batch),
                    score_request("cgtest@1.0", "", &batch),
                    score_request("cgtest", "1.0", &batch),
                ] {
                    let (got, version, _) = rewards(&mut client, &token, request).await;
                    assert_eq!(version, "1.0");
                    assert_eq!(got, before, "a reward moved before promote");
                    calls += 1;
                }
            }
            calls
        })
    };
    let dir = tempfile::tempdir().unwrap();
    import(&s, &bundle(dir.path(), "v2", "2.0", "cgtest", "", true)).await;
    import(
        &s,
        &bundle(dir.path(), "other", "1.0", "cgother", "o", false),
    )
    .await;
    tokio::time::sleep(std::time::Duration::from_millis(300)).await;
    stop.store(true, Ordering::SeqCst);
    assert!(
        runner.await.unwrap() >= 3,
        "the reward client ran through the imports"
    );

    // The list says which version is current.
    let (_, list) = s.get("/api/v1/benchmarks").await;
    let current: Vec<(String, String, bool)> = list["benchmarks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| {
            (
                b["id"].as_str().unwrap().to_string(),
                b["version"].as_str().unwrap().to_string(),
                b["current"].as_bool().unwrap(),
            )
        })
        .collect();
    assert!(current.contains(&("cgtest".into(), "1.0".into(), true)));
    assert!(current.contains(&("cgtest".into(), "2.0".into(), false)));
    assert!(current.contains(&("cgother".into(), "1.0".into(), true)));

    // The new version is reachable pinned, over gRPC and HTTP.
    let (v2, version, v2_fingerprint) =
        rewards(&mut client, &token, score_request("cgtest@2.0", "", &batch)).await;
    assert_eq!(version, "2.0");
    assert_eq!(v2_fingerprint, fingerprint, "the same metric parameters");
    assert!(v2[0].abs() < 1e-12, "{CHANGED} has another answer in 2.0");
    assert_eq!(v2[1..], before[1..]);
    let refused = client
        .score(authorized(
            score_request("cgtest@2.0", "1.0", &batch),
            &token,
        ))
        .await
        .unwrap_err();
    assert_eq!(refused.code(), tonic::Code::InvalidArgument);
    let (status, item) = s
        .get(&format!(
            "/api/v1/benchmarks/cgtest/items/{CHANGED}?version=2.0"
        ))
        .await;
    assert_eq!(status, 200);
    assert_ne!(
        item["answer"],
        s.get(&format!("/api/v1/benchmarks/cgtest/items/{CHANGED}"))
            .await
            .1["answer"]
    );
    let (status, _) = s.get("/api/v1/benchmarks/cgtest/items?version=9.9").await;
    assert_eq!(status, 404);

    // Promote through the admin route: bare requests move, pinned ones do not.
    let (status, _, body) = s
        .post(
            "/api/v1/admin/benchmarks/cgtest/promote",
            Some("admin-secret"),
            &json!({"version": "2.0"}),
        )
        .await;
    assert_eq!(status, 200, "{body}");
    assert_eq!(body["version"], "2.0");
    assert_eq!(body["current"], true);
    let (now, version, _) = rewards(&mut client, &token, score_request("cgtest", "", &batch)).await;
    assert_eq!((now, version.as_str()), (v2.clone(), "2.0"));
    let (pinned, version, _) =
        rewards(&mut client, &token, score_request("cgtest", "1.0", &batch)).await;
    assert_eq!((pinned, version.as_str()), (before.clone(), "1.0"));
    for (path, version) in [
        ("/api/v1/benchmarks/cgtest/leaderboard", "2.0"),
        ("/api/v1/benchmarks/cgtest/leaderboard?version=1.0", "1.0"),
        ("/api/v1/benchmarks/cgtest@1.0/leaderboard", "1.0"),
    ] {
        let (status, board) = s.get(path).await;
        assert_eq!(
            (status, board["version"].as_str()),
            (200, Some(version)),
            "{path}"
        );
    }
    let (status, _, _) = s
        .post(
            "/api/v1/admin/benchmarks/cgtest/promote",
            Some("admin-secret"),
            &json!({"version": "3.0"}),
        )
        .await;
    assert_eq!(status, 404);

    // /get_reward: bare labels follow the current version, pinned ones keep theirs, and the
    // reply names both.
    let get_reward = |labels: Vec<String>| {
        let body = json!({
            "query": batch.iter().map(|(_, c)| c).collect::<Vec<_>>(),
            "labels": labels,
        });
        let (s, token) = (&s, token.clone());
        async move {
            s.post(&format!("/get_reward?token={token}"), None, &body)
                .await
        }
    };
    let (status, _, bare) = get_reward(batch.iter().map(|(i, _)| i.clone()).collect()).await;
    assert_eq!(status, 200, "{bare}");
    assert_eq!(bare["versions"]["cgtest"]["version"], "2.0");
    assert_eq!(
        bare["versions"]["cgtest"]["fingerprint"],
        fingerprint.as_str()
    );
    assert_eq!(bare["rewards"], json!(v2));
    let (_, _, old) = get_reward(
        batch
            .iter()
            .map(|(i, _)| format!("cgtest@1.0/{i}"))
            .collect(),
    )
    .await;
    assert_eq!(old["versions"]["cgtest"]["version"], "1.0");
    assert_eq!(old["rewards"], json!(before));

    // A third benchmark holding the same item ids makes a bare label ambiguous: 422, both named.
    import(&s, &bundle(dir.path(), "twin", "1.0", "cgtwin", "", false)).await;
    let (status, _, refused) = get_reward(batch.iter().map(|(i, _)| i.clone()).collect()).await;
    assert_eq!(status, 422, "{refused}");
    let text = refused.to_string();
    assert!(
        text.contains("`cgtest`") && text.contains("`cgtwin`"),
        "{text}"
    );
    let (status, _, named) =
        get_reward(batch.iter().map(|(i, _)| format!("cgtwin/{i}")).collect()).await;
    assert_eq!(status, 200, "{named}");
    assert_eq!(named["rewards"], json!(before));
    s.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_reward_token_scores_and_can_do_nothing_else() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |c| {
        c.admin.token = "admin-secret".into();
    })
    .await;
    let (status, _, created) = s
        .post(
            "/api/v1/admin/teams/team-0/tokens",
            Some("admin-secret"),
            &json!({"scope": "reward"}),
        )
        .await;
    assert_eq!(status, 201, "{created}");
    let reward_token = created["token"].as_str().unwrap().to_string();
    assert_ne!(reward_token, s.tokens[0]);
    for scope in ["full", "admin", ""] {
        let (status, _, _) = s
            .post(
                "/api/v1/admin/teams/team-0/tokens",
                Some("admin-secret"),
                &json!({"scope": scope}),
            )
            .await;
        assert_eq!(status, 400, "scope {scope:?}");
    }

    // It scores, over gRPC and /get_reward.
    let batch = rollouts();
    let mut client = RewardServiceClient::connect(s.grpc.clone()).await.unwrap();
    let (with_reward_token, _, _) = rewards(
        &mut client,
        &reward_token,
        score_request("cgtest", "", &batch),
    )
    .await;
    let (with_team_token, _, _) = rewards(
        &mut client,
        &s.tokens[0],
        score_request("cgtest", "", &batch),
    )
    .await;
    assert_eq!(with_reward_token, with_team_token);
    let body = json!({"query": [batch[0].1], "labels": [batch[0].0]});
    let (status, _, _) = s
        .post(&format!("/get_reward?token={reward_token}"), None, &body)
        .await;
    assert_eq!(status, 200);

    // And nothing else: it cannot submit, score, read a submission or spend quota.
    let submission = common::submission_body("case-101", "eval", true, "leaked");
    let (status, _, refused) = s
        .post(
            "/api/v1/benchmarks/cgtest/submissions",
            Some(&reward_token),
            &submission,
        )
        .await;
    assert_eq!(status, 403, "{refused}");
    assert!(
        refused["error"]["message"]
            .as_str()
            .unwrap()
            .contains("rewards")
    );
    let (status, _, _) = s
        .post(
            "/api/v1/benchmarks/cgtest/score",
            Some(&reward_token),
            &common::submission_body("case-101", "rl", false, "x"),
        )
        .await;
    assert_eq!(status, 403);
    let mut submissions =
        pb::submission_service_client::SubmissionServiceClient::connect(s.grpc.clone())
            .await
            .unwrap();
    let header = pb::SubmitRequest {
        kind: Some(pb::submit_request::Kind::Header(pb::SubmissionHeader {
            benchmark: "cgtest".into(),
            split: "eval".into(),
            model: Some(pb::ModelInfo {
                name: "leaked".into(),
                ..Default::default()
            }),
            coord_mode: String::new(),
            public: true,
            idempotency_key: None,
            version: None,
        })),
    };
    let refused = submissions
        .submit(authorized(tokio_stream::iter(vec![header]), &reward_token))
        .await
        .unwrap_err();
    assert_eq!(refused.code(), tonic::Code::PermissionDenied);
    let (status, _, _) = s
        .post(
            "/api/v1/benchmarks/cgtest/submissions",
            Some(&s.tokens[0]),
            &submission,
        )
        .await;
    assert_eq!(
        status, 201,
        "the team's own token still submits, its quota untouched"
    );
    s.stop().await;
}

/// A Qwen2-VL chat-template prompt with `images` images and our protocol's reply skeleton.
fn qwen_prompt(images: usize) -> String {
    let vision = "<|vision_start|><|image_pad|><|vision_end|>".repeat(images);
    format!(
        "<|im_start|>system\nYou are a helpful assistant.<|im_end|>\n<|im_start|>user\n{vision}\
         Which part does the person act on next?\nA. drawer knob\nB. bowl\nC. stove dial\n\
         D. oven door\nThink in a ChronoGraph first. Reply exactly as \
         <graph>...</graph><evidence>...</evidence><answer>X</answer>, where X is the letter.\
         <|im_end|>\n<|im_start|>assistant\n"
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn get_reward_finds_the_completion_in_real_queries() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |_| {}).await;
    let token = s.tokens[0].clone();
    let batch = rollouts();
    let alone = {
        let body = json!({
            "query": batch.iter().map(|(_, c)| c).collect::<Vec<_>>(),
            "labels": batch.iter().map(|(i, _)| i).collect::<Vec<_>>(),
        });
        let (status, _, reply) = s
            .post(&format!("/get_reward?token={token}"), None, &body)
            .await;
        assert_eq!(status, 200, "{reply}");
        reply
    };
    let pads = |n: usize, pad: &str| pad.repeat(n);
    let one = qwen_prompt(1);
    let three = qwen_prompt(3);
    let llava =
        "USER: <image>\nWhich part is acted on next? Reply as <answer>X</answer>.\nASSISTANT:";
    // Each case: the prompt the dataset has, and the query OpenRLHF decodes before the completion.
    let cases: Vec<(&str, String, String, &str)> = vec![
        ("exact", one.clone(), one.clone(), ""),
        (
            "qwen2-vl, 99 pads",
            one.clone(),
            one.replace("<|image_pad|>", &pads(99, "<|image_pad|>")),
            "<|im_end|>",
        ),
        (
            "three images",
            three.clone(),
            three
                .replacen("<|image_pad|>", &pads(99, "<|image_pad|>"), 1)
                .replacen(
                    "<|vision_end|><|vision_start|><|image_pad|>",
                    &format!(
                        "<|vision_end|><|vision_start|>{}",
                        pads(64, "<|image_pad|>")
                    ),
                    1,
                ),
            "<|im_end|>\n",
        ),
        (
            "llava, 576 image tokens",
            llava.to_string(),
            llava.replace("<image>", &pads(576, "<image>")),
            "</s>",
        ),
        (
            "cut from the left",
            one.clone(),
            one.replace("<|image_pad|>", &pads(99, "<|image_pad|>"))[180..].to_string(),
            "<|endoftext|>",
        ),
        // OpenRLHF's own reward functions read `query[len(prompt):]`: with an empty prompt the
        // whole query is the completion.
        ("empty prompt", String::new(), String::new(), "<|im_end|>"),
    ];
    for (name, prompt, prefix, end) in cases {
        let body = json!({
            "query": batch.iter().map(|(_, c)| format!("{prefix}{c}{end}")).collect::<Vec<_>>(),
            "prompts": batch.iter().map(|_| &prompt).collect::<Vec<_>>(),
            "labels": batch.iter().map(|(i, _)| i).collect::<Vec<_>>(),
        });
        let (status, _, reply) = s
            .post(&format!("/get_reward?token={token}"), None, &body)
            .await;
        assert_eq!(status, 200, "{name}: {reply}");
        for (k, (got, want)) in reply["rewards"]
            .as_array()
            .unwrap()
            .iter()
            .zip(alone["rewards"].as_array().unwrap())
            .enumerate()
        {
            let (got, want) = (got.as_f64().unwrap(), want.as_f64().unwrap());
            assert!(
                (got - want).abs() <= 1e-12,
                "{name}: rollout {k}: {got} != {want} alone"
            );
        }
        assert_eq!(reply["extra_logs"], alone["extra_logs"], "{name}");
    }

    // Where no rule finds the completion, the rollout scores 0, unparsed, and is counted.
    let body = json!({
        "query": [format!("an unrelated text {}", batch[0].1)],
        "prompts": [one],
        "labels": [batch[0].0],
    });
    let (status, _, reply) = s
        .post(&format!("/get_reward?token={token}"), None, &body)
        .await;
    assert_eq!(status, 200, "{reply}");
    assert_eq!(reply["rewards"], json!([0.0]));
    assert_eq!(reply["extra_logs"]["parsed"], json!([0.0]));
    assert_eq!(reply["extra_logs"]["unlocated"], json!([1.0]));
    s.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn no_version_opens_another_versions_eval_and_ids_are_path_segments() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |_| {}).await;
    let dir = tempfile::tempdir().unwrap();
    // Version 2.0 makes eval sample s0000 an rl one: its items would be served with answers.
    let moved = bundle(dir.path(), "moved", "2.0", "cgtest", "", false);
    let samples: String = read_jsonl(&moved.join("samples.jsonl"))
        .into_iter()
        .map(|mut s| {
            if s["id"] == "s0000" {
                assert_eq!(s["split"], "eval");
                s["split"] = json!("rl");
            }
            s.to_string() + "\n"
        })
        .collect();
    std::fs::write(moved.join("samples.jsonl"), samples).unwrap();
    let b = chronograph::bundle::load(&moved).unwrap();
    let refused = s.service.store().import(&b, &[]).await.unwrap_err();
    let text = refused.to_string();
    assert!(
        text.contains("s0000") && text.contains("eval") && text.contains("`1.0`"),
        "{text}"
    );
    assert!(
        s.service
            .store()
            .version("cgtest", Some("2.0"))
            .await
            .is_err(),
        "nothing of the refused version is stored"
    );

    // Ids and versions are one safe path segment each.
    for (id, version) in [
        ("cgtest", ".."),
        ("cgtest", "../../outside"),
        ("cgtest", "a/b"),
        ("cgtest", "1.0@x"),
        ("x@y", "1.0"),
        ("cgtest", "1.0+seed.7"),
    ] {
        let path = bundle(dir.path(), "unsafe", "1.0", "cgtest", "", false);
        let mut info: Value =
            serde_json::from_str(&std::fs::read_to_string(path.join("benchmark.json")).unwrap())
                .unwrap();
        info["id"] = json!(id);
        info["version"] = json!(version);
        std::fs::write(path.join("benchmark.json"), info.to_string()).unwrap();
        let e = chronograph::bundle::load(&path)
            .err()
            .unwrap_or_else(|| panic!("{id} {version} was accepted"));
        assert!(e.to_string().contains("benchmark.json"), "{e}");
    }
    s.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn get_reward_refuses_oversized_texts_and_reads_an_empty_prompts_whole_query() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |c| {
        c.rewards.max_text_kb = 1;
    })
    .await;
    let token = s.tokens[0].clone();
    let (item, completion) = rollouts().remove(0);
    let post = |body: Value| {
        let (s, token) = (&s, token.clone());
        async move {
            s.post(&format!("/get_reward?token={token}"), None, &body)
                .await
        }
    };
    let big = "x".repeat(2048);
    let (status, _, reply) = post(json!({"query": [big], "labels": [item]})).await;
    assert_eq!(status, 413, "{reply}");
    assert!(
        reply["error"]["message"]
            .as_str()
            .unwrap()
            .contains("query[0]")
    );
    let (status, _, _) = post(json!({
        "query": [completion], "prompts": ["x".repeat(2048)], "labels": [item]
    }))
    .await;
    assert_eq!(status, 413);
    // A prompt that is there but empty: the whole query is the completion, as OpenRLHF's own
    // `query[len(prompt):]` reads it (issue 29), and a correct one gets its reward. (Its
    // answer block alone: this server holds texts to 1 KiB.)
    let completion = &completion[completion.find("<answer>").unwrap()..];
    let (status, _, alone) = post(json!({"query": [completion], "labels": [item]})).await;
    assert_eq!(status, 200, "{alone}");
    for prompt in ["", " <s> "] {
        let (status, _, reply) = post(json!({
            "query": [format!("{completion}<|im_end|>")],
            "prompts": [prompt],
            "labels": [item],
        }))
        .await;
        assert_eq!(status, 200, "{reply}");
        assert_eq!(reply["rewards"], alone["rewards"], "prompt {prompt:?}");
        assert_eq!(reply["extra_logs"]["unlocated"], json!([0.0]));
    }
    assert!(alone["rewards"][0].as_f64().unwrap() > 0.0, "{alone}");
    s.stop().await;
}

/// The reward path remembers tokens and versions (`rewards.refresh_ms`), so that a batch costs
/// no database round trip: a token rotated through this server stops at once; one rotated by
/// another process (here the store written directly, as the command line or a second server
/// writes it) stops within `refresh_ms`; a new version promoted elsewhere is served within it.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_rotated_token_stops_at_once_here_and_within_refresh_ms_from_elsewhere() {
    const REFRESH_MS: u64 = 300;
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |c| {
        c.admin.token = "admin-secret".into();
        c.rewards.refresh_ms = REFRESH_MS;
    })
    .await;
    let batch = rollouts();
    let client = RewardServiceClient::connect(s.grpc.clone()).await.unwrap();
    let score = |token: String| {
        let mut client = client.clone();
        let request = score_request("cgtest", "", &batch);
        async move { client.score(authorized(request, &token)).await }
    };
    // Through this server: the old token is refused by the very next call.
    let old = s.tokens[0].clone();
    score(old.clone()).await.unwrap();
    let (status, _, rotated) = s
        .post(
            "/api/v1/admin/teams/team-0/token",
            Some("admin-secret"),
            &json!({}),
        )
        .await;
    assert_eq!(status, 200, "{rotated}");
    let refused = score(old).await.unwrap_err();
    assert_eq!(refused.code(), tonic::Code::Unauthenticated);
    let new = rotated["token"].as_str().unwrap().to_string();
    score(new.clone()).await.unwrap();

    // Elsewhere: the store rotated behind the server's back; polled until refused.
    let began = std::time::Instant::now();
    s.service.store().rotate_token("team-0").await.unwrap();
    let bound = std::time::Duration::from_millis(REFRESH_MS);
    loop {
        match score(new.clone()).await {
            Err(e) if e.code() == tonic::Code::Unauthenticated => break,
            Err(e) => panic!("{e}"),
            Ok(_) => {}
        }
        // Generous slack over the bound for a loaded machine; the bound is what is stated.
        assert!(
            began.elapsed() < bound * 20,
            "a token rotated elsewhere still worked after {:?} (rewards.refresh_ms = {REFRESH_MS})",
            began.elapsed()
        );
        tokio::time::sleep(std::time::Duration::from_millis(20)).await;
    }
    s.stop().await;
}
