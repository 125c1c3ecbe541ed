//! The attack suite (docs/security.md, "What a published figure may tell"): the attacks on the
//! eval split's answers that were measured against earlier builds, played against a live
//! server with nothing but the documented API and the default quotas. Each test prints what it
//! learned per submission and fails when a channel tells more than its documented bound.
//! Here: the rules that hold for a benchmark across its versions, the split rule (no scene in
//! two splits, whichever versions its samples are in) and the changed-answers rule (no pair of
//! eval submissions that differ in fewer than `quotas.eval_min_changed` answers, whichever
//! versions they were made to).

use chronograph_testkit as common;

use common::{TestServer, command, conformance, read_jsonl, submission_body};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};

/// case-101's bundle as benchmark `cgtest` version `version` in `dir/name`, each sample's
/// scene made `{split}-{scene}` so that the bundle keeps the split rule, then `edit` applied to
/// its samples.
fn bundle(dir: &Path, name: &str, version: &str, edit: impl Fn(&mut Value)) -> PathBuf {
    let source = conformance("case-101").join("bundle");
    let copy = dir.join(name);
    std::fs::create_dir_all(&copy).unwrap();
    std::fs::copy(source.join("items.jsonl"), copy.join("items.jsonl")).unwrap();
    let samples: Vec<String> = read_jsonl(&source.join("samples.jsonl"))
        .into_iter()
        .map(|mut s| {
            let scene = format!(
                "{}-{}",
                s["split"].as_str().unwrap(),
                s["scene"].as_str().unwrap()
            );
            s["scene"] = json!(scene);
            edit(&mut s);
            s.to_string()
        })
        .collect();
    std::fs::write(copy.join("samples.jsonl"), samples.join("\n") + "\n").unwrap();
    let mut info: Value =
        serde_json::from_str(&std::fs::read_to_string(source.join("benchmark.json")).unwrap())
            .unwrap();
    info["version"] = json!(version);
    std::fs::write(copy.join("benchmark.json"), info.to_string()).unwrap();
    copy
}

#[test]
fn a_new_version_cannot_put_a_stored_versions_training_household_into_eval() {
    let dir = tempfile::tempdir().unwrap();
    let v1 = bundle(dir.path(), "v1", "1.0", |_| {});
    // Version 2.0 moves eval sample s0000 into the household that 1.0 trains on (sft), and
    // gives 2.0's own sft samples of it another name: the bundle alone keeps the rule.
    let v2 = bundle(dir.path(), "v2", "2.0", |s| {
        if s["id"] == "s0000" {
            s["scene"] = json!("sft-scene-1");
        } else if s["scene"] == "sft-scene-1" {
            s["scene"] = json!("sft-scene-1b");
        }
    });
    let import = |path: &Path, allow: bool| {
        let mut c = command(dir.path());
        c.arg("import");
        if allow {
            c.arg("--allow-shared-scenes");
        }
        c.arg(path).output().unwrap()
    };
    let first = import(&v1, false);
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let refused = import(&v2, false);
    let message = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(2), "{message}");
    for named in ["`sft-scene-1`", "`s0000`", "`1.0`", "nothing was imported"] {
        assert!(message.contains(named), "{named} in: {message}");
    }
    let list = command(dir.path())
        .args(["benchmark", "list"])
        .output()
        .unwrap();
    let listed = String::from_utf8_lossy(&list.stdout);
    assert!(
        !listed.contains("2.0"),
        "the refused version is not stored: {listed}"
    );
    println!("cross-version household: refused, 0 eval samples from a training household");
    // The conformance bundles break the rule on purpose: the flag still imports them.
    let allowed = import(&v2, true);
    assert!(
        allowed.status.success(),
        "{}",
        String::from_utf8_lossy(&allowed.stderr)
    );
}

// Multi-threaded: the command line below blocks its thread while the server answers it.
#[tokio::test(flavor = "multi_thread")]
async fn two_versions_of_one_eval_do_not_make_a_differential_pair() {
    let dir = tempfile::tempdir().unwrap();
    let v1 = bundle(dir.path(), "v1", "1.0", |_| {});
    let v2 = bundle(dir.path(), "v2", "2.0", |_| {});
    let s = TestServer::start(&[v1, v2], 1, |c| {
        c.quotas.eval_min_changed = 20;
        c.admin.token = "admin-token".into();
    })
    .await;
    let base = submission_body("case-101", "eval", false, "pair");
    let (status, _, body) = s
        .post(
            "/api/v1/benchmarks/cgtest/submissions?version=1.0",
            Some(&s.tokens[0]),
            &base,
        )
        .await;
    assert_eq!(status, 201, "{body}");
    // The same answers but one (left out: an item answered in one only is a changed answer),
    // to the other version: the pair would single out that item.
    let mut one = base.clone();
    one["predictions"].as_array_mut().unwrap().remove(0);
    let (status, _, body) = s
        .post(
            "/api/v1/benchmarks/cgtest/submissions?version=2.0",
            Some(&s.tokens[0]),
            &one,
        )
        .await;
    assert_eq!(status, 422, "{body}");
    let message = body["error"]["message"]
        .as_str()
        .unwrap_or_default()
        .to_string();
    assert!(
        message.contains("changes 1 answers") && message.contains("eval_min_changed"),
        "{body}"
    );
    println!("cross-version differential pair: refused, 0 items learned");
    // While a phase over the public part of 1.0 runs, 2.0 (which would score its private part
    // exactly) takes no eval submission.
    let spec = json!({"name": "live", "closes_at": in_an_hour()});
    let (status, _, phase) = s
        .post(
            "/api/v1/admin/benchmarks/cgtest/phases?version=1.0",
            Some("admin-token"),
            &spec,
        )
        .await;
    assert_eq!(status, 201, "{phase}");
    let mut other = base.clone();
    other["predictions"].as_array_mut().unwrap().drain(0..30);
    let (status, _, refused) = s
        .post(
            "/api/v1/benchmarks/cgtest/submissions?version=2.0",
            Some(&s.tokens[0]),
            &other,
        )
        .await;
    assert_eq!(status, 403, "{refused}");
    let message = refused["error"]["message"].as_str().unwrap_or_default();
    assert!(
        message.contains("phase `live`") && message.contains("version `1.0`"),
        "{message}"
    );
    let (status, _, closed) = s
        .post(
            "/api/v1/admin/benchmarks/cgtest/phases/live/close?version=1.0",
            Some("admin-token"),
            &json!({}),
        )
        .await;
    assert_eq!(status, 200, "{closed}");
    println!("another version during a running phase: refused, 0 private items learned");
    // `chronograph submit` with no --benchmark takes one benchmark of two versions for one.
    let sft = common::conformance("case-101").join("predictions-sft.jsonl");
    let out = std::process::Command::new(common::binary())
        .current_dir(dir.path())
        .args([
            "submit",
            "--server",
            &s.base,
            "--split",
            "sft",
            "--model",
            "m",
            "--dry-run",
        ])
        .arg(&sft)
        .env("CHRONOGRAPH_TOKEN", &s.tokens[0])
        .env_remove("CHRONOGRAPH_SERVER")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Enough changed answers pass, to either version.
    let mut many = base.clone();
    many["predictions"].as_array_mut().unwrap().drain(0..25);
    let (status, _, body) = s
        .post(
            "/api/v1/benchmarks/cgtest/submissions?version=2.0",
            Some(&s.tokens[0]),
            &many,
        )
        .await;
    assert_eq!(status, 201, "{body}");
    s.stop().await;
}

fn in_an_hour() -> String {
    let t = time::OffsetDateTime::now_utc() + time::Duration::HOUR;
    t.format(&time::format_description::well_known::Rfc3339)
        .unwrap()
}

/// The private part of phase `phase` of cgtest version `version`, computed as the server does
/// from the deployment's secret in the database (docs/server.md § Phases): within each Table 1
/// cell of the eval split, the items ordered by SHA-256 of the secret, the benchmark, the
/// version and phase, and the item id; the first round(f × n) private (at least one in each
/// part of a cell of two or more).
async fn private_part_of(
    s: &TestServer,
    version: &str,
    phase: &str,
    fraction: f64,
) -> std::collections::HashSet<String> {
    use sha2::Digest as _;
    let pool = common::connect_pool(&s.database).await;
    let (secret,): (String,) =
        sqlx::query_as("SELECT value FROM deployment_secrets WHERE name = 'eval_bootstrap'")
            .fetch_one(&pool)
            .await
            .unwrap();
    let splits: std::collections::HashMap<String, String> =
        read_jsonl(&conformance("case-101").join("bundle/samples.jsonl"))
            .into_iter()
            .map(|s| {
                (
                    s["id"].as_str().unwrap().to_string(),
                    s["split"].as_str().unwrap().to_string(),
                )
            })
            .collect();
    let mut cells: std::collections::BTreeMap<String, Vec<(Vec<u8>, String)>> = Default::default();
    for i in read_jsonl(&conformance("case-101").join("bundle/items.jsonl")) {
        if splits[i["sample"].as_str().unwrap()] != "eval" {
            continue;
        }
        let id = i["id"].as_str().unwrap().to_string();
        let mut h = sha2::Sha256::new();
        for part in [
            b"chronograph private part".as_slice(),
            secret.as_bytes(),
            b"cgtest",
            version.as_bytes(),
            phase.as_bytes(),
        ] {
            h.update(part);
            h.update(b"\0");
        }
        h.update(id.as_bytes());
        let cell = format!(
            "{}.{}",
            i["setting"].as_str().unwrap(),
            i["category"].as_str().unwrap()
        );
        cells
            .entry(cell)
            .or_default()
            .push((h.finalize().to_vec(), id));
    }
    let mut private = std::collections::HashSet::new();
    for items in cells.values_mut() {
        items.sort();
        let n = match items.len() {
            0 | 1 => (fraction * items.len() as f64).round() as usize,
            len => ((fraction * len as f64).round() as usize).clamp(1, len - 1),
        };
        private.extend(items.iter().take(n).map(|(_, id)| id.clone()));
    }
    private
}

/// A row's figures without what is keyed by the submission (its intervals).
fn figures(row: &Value) -> Value {
    json!({"overall": row["overall"], "tracks": row["tracks"], "cells": row["cells"], "graph": row["graph"]})
}

/// While a phase over the public part runs, a pair of submissions that differ in every private
/// item publishes the same figures everywhere a figure about an eval submission is published
/// (the reply, the submission's view, the board and its filters, every breakdown, `compare`
/// between the two; the text formats print the board's figures): whatever an attacker combines, the private part tells nothing until the
/// reveal. The private part is learned here as the attacker cannot, from a first phase's
/// reveal (the same fraction gives the same private part in every phase).
#[tokio::test]
async fn a_running_phase_publishes_nothing_that_depends_on_its_private_part() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 3, |c| {
        c.admin.token = "admin-token".into();
    })
    .await;
    const B: &str = "/api/v1/benchmarks/cgtest";
    let admin = Some("admin-token");
    let full = submission_body("case-101", "eval", true, "probe");
    let add = |name: &str| json!({"name": name, "closes_at": in_an_hour(), "eval_per_day": 10});
    let (status, _, body) = s
        .post(
            "/api/v1/admin/benchmarks/cgtest/phases",
            admin,
            &add("second"),
        )
        .await;
    assert_eq!(status, 201, "{body}");
    // The pair needs the private part, which no team can compute: the test reads the
    // deployment's secret from the database and computes it as docs/server.md § Phases says,
    // and the reveal below checks that it was the part.
    let (status, _, body) = s
        .post(&format!("{B}/submissions"), Some(&s.tokens[0]), &full)
        .await;
    assert_eq!(status, 201, "{body}");
    let private = private_part_of(&s, "1.0", "second", 0.5).await;
    let mut pair = full.clone();
    pair["model"]["name"] = json!("probe-b");
    pair["predictions"]
        .as_array_mut()
        .unwrap()
        .retain(|p| !private.contains(p["item"].as_str().unwrap()));
    let left_out = full["predictions"].as_array().unwrap().len()
        - pair["predictions"].as_array().unwrap().len();
    let (status, _, a) = s
        .post(&format!("{B}/submissions"), Some(&s.tokens[1]), &full)
        .await;
    assert_eq!(status, 201, "{a}");
    let (status, _, b) = s
        .post(&format!("{B}/submissions"), Some(&s.tokens[2]), &pair)
        .await;
    assert_eq!(status, 201, "{b}");
    let (ia, ib) = (
        a["id"].as_str().unwrap().to_string(),
        b["id"].as_str().unwrap().to_string(),
    );
    let mut compared = 0usize;
    let mut same = |what: &str, x: &Value, y: &Value| {
        assert_eq!(x, y, "{what} depends on the private part");
        compared += 1;
    };
    same("the reply", &figures(&a["row"]), &figures(&b["row"]));
    let (_, va) = s.get(&format!("/api/v1/submissions/{ia}")).await;
    let (_, vb) = s.get(&format!("/api/v1/submissions/{ib}")).await;
    same(
        "the submission view",
        &figures(&va["row"]),
        &figures(&vb["row"]),
    );
    for filter in [
        "",
        "&domain=human",
        "&domain=robot",
        "&horizon=short",
        "&horizon=long",
        "&horizon=atomic",
    ] {
        let (_, board) = s.get(&format!("{B}/leaderboard?split=eval{filter}")).await;
        let row = |id: &str| {
            board["rows"]
                .as_array()
                .unwrap()
                .iter()
                .find(|r| r["submission"] == id)
                .cloned()
        };
        match (row(&ia), row(&ib)) {
            (Some(x), Some(y)) => {
                same(
                    &format!("the board{filter}"),
                    &figures(&x["row"]),
                    &figures(&y["row"]),
                );
                same(&format!("the board's rank{filter}"), &x["rank"], &y["rank"]);
            }
            (None, None) => {}
            other => panic!("one of the pair is on the board{filter}, the other not: {other:?}"),
        }
    }
    for by in ["source", "template", "domain", "horizon", "grounding"] {
        let (_, breakdown) = s.get(&format!("{B}/breakdown?by={by}")).await;
        let row = |id: &str| {
            breakdown["rows"]
                .as_array()
                .unwrap()
                .iter()
                .find(|r| r["submission"] == id)
                .map(|r| {
                    let mut r = r.clone();
                    for k in ["submission", "model", "team", "output"] {
                        r.as_object_mut().unwrap().remove(k);
                    }
                    r
                })
        };
        same(
            &format!("the breakdown by {by}"),
            &row(&ia).unwrap_or_default(),
            &row(&ib).unwrap_or_default(),
        );
    }
    let (status, cmp) = s.get(&format!("{B}/compare?a={ia}&b={ib}")).await;
    assert_eq!(status, 200, "{cmp}");
    for (figure, d) in cmp["figures"].as_object().unwrap() {
        same(
            &format!("compare's {figure}"),
            &json!([d["delta"], d["significant"]]),
            &json!([0.0, false]),
        );
    }
    // The reveal: the part the pair was built on was the private part.
    let (status, _, body) = s
        .post(
            "/api/v1/admin/benchmarks/cgtest/phases/second/close",
            admin,
            &json!({}),
        )
        .await;
    assert_eq!(status, 200, "{body}");
    let (_, ranking) = s.get(&format!("{B}/phases/second/final")).await;
    let revealed: std::collections::HashSet<String> = ranking["items"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i.as_str().unwrap().to_string())
        .collect();
    assert_eq!(
        revealed, private,
        "the test computed the phase's private part"
    );
    println!(
        "running phase, private part: 0 items learned per submission \
         (a pair differing in {left_out} private items published {compared} identical figures)"
    );
    assert!(left_out > 0 && compared >= 10);
    s.stop().await;
}

/// The board's recomputation latency is no channel: a private eval submission leaves the eval
/// board's generation (its cache key) where it was, so no public reader pays for, and times,
/// a recomputation it caused; a public one moves it. Timing itself is not measured in a test
/// (docs/benchmarks.md): what is asserted is that the cached board is kept.
#[tokio::test]
async fn a_private_eval_submission_does_not_make_the_public_board_compute_again() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |_| {}).await;
    let pool = common::connect_pool(&s.database).await;
    let generation = || {
        sqlx::query_as::<_, (i64,)>("SELECT value FROM board_generations WHERE split = 'eval'")
            .fetch_optional(&pool)
    };
    let (status, board) = s.get("/api/v1/benchmarks/cgtest/leaderboard").await;
    assert_eq!(status, 200, "{board}");
    let before = generation().await.unwrap();
    let private = submission_body("case-101", "eval", false, "private");
    let (status, _, body) = s
        .post(
            "/api/v1/benchmarks/cgtest/submissions",
            Some(&s.tokens[0]),
            &private,
        )
        .await;
    assert_eq!(status, 201, "{body}");
    assert_eq!(
        generation().await.unwrap(),
        before,
        "a private eval submission moved the public board's generation"
    );
    // Made public, it is on the board: the generation moves.
    let id = body["id"].as_str().unwrap();
    let (status, _) = s
        .patch(
            &format!("/api/v1/submissions/{id}"),
            &s.tokens[0],
            &json!({"public": true}),
        )
        .await;
    assert_eq!(status, 200);
    assert_ne!(generation().await.unwrap(), before);
    println!(
        "board latency after a private eval submission: the cached board is kept (no recomputation)"
    );
    s.stop().await;
}

/// The demo's data channel (docs/data.md § Outcome frames): an eval planning item's next frame
/// listed by another eval item is served to anyone, so `import` warns, naming both.
#[test]
fn import_warns_when_an_eval_item_lists_another_eval_items_outcome_frame() {
    let dir = tempfile::tempdir().unwrap();
    let frames = ["media/e/0.png", "media/e/1.png", "media/e/2.png"];
    let samples = read_jsonl(&conformance("case-101").join("bundle/samples.jsonl"));
    let eval: Vec<String> = samples
        .iter()
        .filter(|s| s["split"] == "eval")
        .map(|s| s["id"].as_str().unwrap().to_string())
        .collect();
    let items = read_jsonl(&conformance("case-101").join("bundle/items.jsonl"));
    // A sample with an eval planning item and another eval item.
    let (sample, planning, other) = eval
        .iter()
        .find_map(|s| {
            let of: Vec<&Value> = items.iter().filter(|i| i["sample"] == s.as_str()).collect();
            let planning = of.iter().find(|i| i["setting"] == "history")?;
            let other = of.iter().find(|i| i["id"] != planning["id"])?;
            Some((s.clone(), planning["id"].clone(), other["id"].clone()))
        })
        .expect("case-101 has an eval sample with a history item and another item");
    let path = bundle(dir.path(), "leaky", "1.0", |s| {
        if s["id"] == sample.as_str() {
            s["media"] = json!({"fps": 4, "frames": frames});
        }
    });
    let edited: Vec<String> = items
        .into_iter()
        .map(|mut i| {
            if i["id"] == planning {
                i["input"]["frames"] = json!(&frames[..2]);
            } else if i["id"] == other {
                i["input"]["frames"] = json!(&frames[..]);
                i["input"]["image"] = json!("");
            }
            i.to_string()
        })
        .collect();
    std::fs::write(path.join("items.jsonl"), edited.join("\n") + "\n").unwrap();
    let out = command(dir.path())
        .arg("import")
        .arg(&path)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let expected = format!(
        "warning: 1 eval planning item has its outcome frame listed by another eval item, which the \
         server serves: {} (its next frame media/e/2.png, listed by {})",
        planning.as_str().unwrap(),
        other.as_str().unwrap()
    );
    assert!(stderr.contains(&expected), "{stderr}");
    println!(
        "outcome frames: import names the 1 eval planning item whose next frame another eval item lists"
    );
}

/// The interval and p-value attack of issue 27, replayed. The attacker answers 5 chosen
/// multiple-choice items of every cell (guessing `A`) and leaves the rest out, and an all-zero
/// submission beside it; the exact cell figure says how many of the 5 are right, and each
/// subset of that many is checked against the published interval of the cell and the
/// `compare` reply between the two, under the resamples the attacker can compute (the public
/// seed, over the cell's items in bundle order). Items that every consistent subset agrees on,
/// beyond what the count alone pins (0 or 5 right), are learned.
///
/// On an open split, whose figures use the configured seed on purpose (its answers are
/// public), the attack works: that shows the solver is the real one. On eval, whose
/// resamples are keyed by the deployment's secret and published at one decimal, with the
/// mark and no p-value, it must learn no more than the documented bound: one item per cell
/// per submission.
#[tokio::test]
async fn the_interval_and_p_value_attack_learns_nothing_beyond_the_cells_on_eval() {
    use chronograph::metrics::bootstrap::Bootstrap;
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |_| {}).await;
    let splits: std::collections::HashMap<String, String> =
        read_jsonl(&conformance("case-101").join("bundle/samples.jsonl"))
            .into_iter()
            .map(|s| {
                (
                    s["id"].as_str().unwrap().to_string(),
                    s["split"].as_str().unwrap().to_string(),
                )
            })
            .collect();
    let items = read_jsonl(&conformance("case-101").join("bundle/items.jsonl"));
    let model = Bootstrap::default();
    let mut report = Vec::new();
    for split in ["sft", "eval"] {
        // Each multiple-choice cell's items in bundle order (the server's item order).
        let mut cells: std::collections::BTreeMap<String, Vec<(String, String)>> =
            Default::default();
        for i in items
            .iter()
            .filter(|i| splits[i["sample"].as_str().unwrap()] == split)
        {
            if i["category"] == "grounding" {
                continue;
            }
            let key = format!(
                "{}.{}",
                i["setting"].as_str().unwrap(),
                i["category"].as_str().unwrap()
            );
            cells.entry(key).or_default().push((
                i["id"].as_str().unwrap().to_string(),
                i["answer"].as_str().unwrap_or("").to_string(),
            ));
        }
        let probes: Vec<Value> = cells
            .values()
            .flat_map(|c| c.iter().take(5))
            .map(|(id, _)| json!({"item": id, "answer": "A"}))
            .collect();
        let zero_item = cells.values().next().unwrap()[0].0.clone();
        let body = |name: &str, predictions: Vec<Value>| json!({"split": split, "model": {"name": name}, "coord_mode": "norm01", "public": true, "predictions": predictions});
        let (status, _, p) = s
            .post(
                "/api/v1/benchmarks/cgtest/submissions",
                Some(&s.tokens[0]),
                &body("probe", probes),
            )
            .await;
        assert_eq!(status, 201, "{p}");
        let zero = vec![json!({"item": zero_item, "output": "I cannot tell."})];
        let (status, _, z) = s
            .post(
                "/api/v1/benchmarks/cgtest/submissions",
                Some(&s.tokens[0]),
                &body("zero", zero),
            )
            .await;
        assert_eq!(status, 201, "{z}");
        let (pid, zid) = (p["id"].as_str().unwrap(), z["id"].as_str().unwrap());
        let (_, board) = s
            .get(&format!(
                "/api/v1/benchmarks/cgtest/leaderboard?split={split}"
            ))
            .await;
        let row = board["rows"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["submission"] == pid)
            .unwrap()
            .clone();
        let (status, cmp) = s
            .get(&format!(
                "/api/v1/benchmarks/cgtest/compare?a={pid}&b={zid}"
            ))
            .await;
        assert_eq!(status, 200, "{cmp}");
        let (mut learned, mut wrong, mut cells_probed) = (0usize, 0usize, 0usize);
        for (key, cell) in &cells {
            let n = cell.len();
            let chosen = n.min(5);
            let Some(figure) = row["row"]["cells"][key].as_f64() else {
                continue;
            };
            cells_probed += 1;
            let k = (figure * n as f64 / 100.0).round() as usize;
            let truth: Vec<bool> = cell.iter().take(chosen).map(|(_, a)| a == "A").collect();
            assert_eq!(
                truth.iter().filter(|t| **t).count(),
                k,
                "{key}: the cell's figure counts the right guesses"
            );
            let published_ci = row["ci"][key]
                .as_array()
                .map(|b| [b[0].as_f64().unwrap(), b[1].as_f64().unwrap()]);
            let delta = &cmp["figures"][key];
            let mut consistent: Vec<Vec<bool>> = Vec::new();
            for mask in 0u32..(1 << chosen) {
                if mask.count_ones() as usize != k {
                    continue;
                }
                let right: Vec<bool> = (0..chosen).map(|b| mask & (1 << b) != 0).collect();
                let mut values = vec![0.0; n];
                for (b, r) in right.iter().enumerate() {
                    if *r {
                        values[b] = 1.0;
                    }
                }
                let ci = model.interval(&values).unwrap();
                let ci_ok = match (split, published_ci) {
                    ("eval", Some([lo, hi])) => {
                        ((ci[0] * 10.0).round() / 10.0 - lo).abs() < 1e-9
                            && ((ci[1] * 10.0).round() / 10.0 - hi).abs() < 1e-9
                    }
                    (_, Some([lo, hi])) => (ci[0] - lo).abs() < 1e-9 && (ci[1] - hi).abs() < 1e-9,
                    (_, None) => true,
                };
                let p = model.paired_p_value(&values, &vec![0.0; n]).unwrap();
                let p_ok = match delta["p_value"].as_f64() {
                    Some(published) => (p - published).abs() < 1e-12,
                    None => delta["significant"]
                        .as_bool()
                        .is_none_or(|m| m == (p < 0.05)),
                };
                if ci_ok && p_ok {
                    consistent.push(right);
                }
            }
            if consistent.is_empty() || k == 0 || k == chosen {
                continue; // the model failed, or the count alone pins every item
            }
            for b in 0..chosen {
                if consistent.iter().all(|c| c[b] == consistent[0][b]) {
                    if consistent[0][b] == truth[b] {
                        learned += 1;
                    } else {
                        wrong += 1;
                    }
                }
            }
        }
        println!(
            "interval and p-value attack on {split}: {learned} items learned beyond the cells ({wrong} wrong) \
             over {cells_probed} probed cells, by one submission"
        );
        report.push((split, learned, wrong, cells_probed));
    }
    let (_, sft_learned, _, _) = report[0];
    let (_, eval_learned, _, eval_cells) = report[1];
    assert!(
        sft_learned > 0,
        "the solver pins items where the resamples are public: {report:?}"
    );
    assert!(
        eval_learned <= eval_cells,
        "eval: {eval_learned} items beyond the cells, above the bound of one per cell ({eval_cells}): {report:?}"
    );
    s.stop().await;
}

/// The ETag ordering attack: the media validators of tower-http's file server (size and the
/// file's mtime in nanoseconds) sorted an eval split's frames back into the order the import
/// copied them, which is bundle order. Six eval items list one frame each, written in a known
/// order; the attacker fetches every frame as a client may and tries each reply header as a
/// sort key. None may give the order back.
#[tokio::test]
async fn media_headers_do_not_sort_eval_frames_into_bundle_order() {
    let dir = tempfile::tempdir().unwrap();
    let path = bundle(dir.path(), "frames", "1.0", |_| {});
    let splits: std::collections::HashMap<String, String> = read_jsonl(&path.join("samples.jsonl"))
        .into_iter()
        .map(|s| {
            (
                s["id"].as_str().unwrap().to_string(),
                s["split"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    let mut chosen = Vec::new();
    let edited: Vec<String> = read_jsonl(&path.join("items.jsonl"))
        .into_iter()
        .map(|mut i| {
            if chosen.len() < 6 && splits[i["sample"].as_str().unwrap()] == "eval" {
                let frame = format!("media/f{}.png", chosen.len());
                if i["setting"] == "static" {
                    i["input"]["image"] = json!(frame);
                } else {
                    i["input"]["frames"] = json!([frame]);
                }
                chosen.push(i["id"].as_str().unwrap().to_string());
            }
            i.to_string()
        })
        .collect();
    std::fs::write(path.join("items.jsonl"), edited.join("\n") + "\n").unwrap();
    std::fs::create_dir_all(path.join("media")).unwrap();
    for k in 0..6u64 {
        // Same size, different bytes, written in order.
        let mut x = k.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        let bytes: Vec<u8> = (0..4096)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                x as u8
            })
            .collect();
        std::fs::write(path.join(format!("media/f{k}.png")), bytes).unwrap();
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let s = TestServer::start(&[path], 0, |_| {}).await;
    let mut replies: Vec<reqwest::header::HeaderMap> = Vec::new();
    for id in &chosen {
        let (status, item) = s
            .get(&format!("/api/v1/benchmarks/cgtest/items/{id}"))
            .await;
        assert_eq!(status, 200, "{item}");
        let name = item["input"]["image"]
            .as_str()
            .filter(|n| !n.is_empty())
            .or_else(|| item["input"]["frames"][0].as_str())
            .unwrap()
            .to_string();
        assert!(
            !name.contains("media/") && name.len() == 36,
            "an eval item lists its frame by a content name: {name}"
        );
        let r = s
            .client
            .get(s.url(&format!("/api/v1/media/cgtest/{name}")))
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 200);
        replies.push(r.headers().clone());
    }
    let mut keys: Vec<String> = replies
        .iter()
        .flat_map(|h| h.keys().map(|k| k.to_string()))
        .collect();
    keys.sort();
    keys.dedup();
    let mut sorting = Vec::new();
    for key in &keys {
        let values: Vec<String> = replies
            .iter()
            .map(|h| {
                h.get(key.as_str())
                    .and_then(|v| v.to_str().ok())
                    .unwrap_or("")
                    .to_string()
            })
            .collect();
        if values.iter().all(|v| *v == values[0]) {
            continue;
        }
        let mut order: Vec<usize> = (0..values.len()).collect();
        order.sort_by(|a, b| values[*a].cmp(&values[*b]));
        let forward: Vec<usize> = (0..values.len()).collect();
        let backward: Vec<usize> = forward.iter().rev().copied().collect();
        if order == forward || order == backward {
            sorting.push(key.clone());
        }
    }
    println!(
        "ETag ordering: headers that sort 6 eval frames into bundle order: {} of {} ({:?})",
        sorting.len(),
        keys.len(),
        sorting
    );
    assert!(sorting.is_empty(), "{sorting:?} give the bundle order back");
    s.stop().await;
}
