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
    // Fetched out of bundle order, each reply kept at its frame's place in it: a header that
    // only follows the time of the fetch (`date`, crossing a second) then sorts them by fetch
    // order, which for this order is neither bundle order nor its reverse, however the ties
    // fall.
    let mut replies: Vec<reqwest::header::HeaderMap> = vec![Default::default(); chosen.len()];
    assert_eq!(chosen.len(), 6);
    for at in [3, 0, 5, 1, 4, 2] {
        let id = &chosen[at];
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
        replies[at] = r.headers().clone();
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

/// An eval item as the attacker knows it from `GET /items`: id, cell, setting, domain, horizon,
/// template, source (its sample's, the part before `/` in the demo) and grounding target (`2d`
/// or `3d` from the template's name; none for multiple choice).
struct Known {
    cell: String,
    setting: String,
    labels: std::collections::BTreeMap<&'static str, Option<String>>,
}

/// Every eval item of the demo, as `GET /items` pages them.
async fn known_items(client: &reqwest::Client, base: &str) -> Vec<Known> {
    let mut out = Vec::new();
    let mut cursor: Option<String> = None;
    loop {
        let mut url =
            format!("{base}/api/v1/benchmarks/chronograph-demo/items?split=eval&limit=500");
        if let Some(c) = &cursor {
            url += &format!("&cursor={c}");
        }
        let page: Value = client.get(url).send().await.unwrap().json().await.unwrap();
        for i in page["items"].as_array().unwrap() {
            let f = |k: &str| i[k].as_str().unwrap().to_string();
            let template = f("template");
            let target = if f("category") == "grounding" {
                Some(
                    if template.ends_with("_3d") {
                        "3d"
                    } else {
                        "2d"
                    }
                    .to_string(),
                )
            } else {
                None
            };
            let labels = [
                ("domain", Some(f("domain"))),
                ("horizon", Some(f("horizon"))),
                ("source", f("sample").split('/').next().map(str::to_string)),
                ("template", Some(template)),
                ("grounding", target),
            ]
            .into_iter()
            .collect();
            out.push(Known {
                cell: format!("{}.{}", f("setting"), f("category")),
                setting: f("setting"),
                labels,
            });
        }
        match page["next_cursor"].as_str() {
            Some(c) => cursor = Some(c.to_string()),
            None => break,
        }
    }
    out
}

/// Every set of eval items a published figure of `model`'s row averages over: the board's
/// cells, tracks and overall mean, the same under every domain, horizon and domain × horizon
/// filter, and in every group of every breakdown. A cell figure's published item count is
/// checked against the set, so that the attacker's idea of the sets is the server's.
async fn published_sets(
    client: &reqwest::Client,
    base: &str,
    items: &[Known],
    model: &str,
) -> Vec<Vec<usize>> {
    let get = |path: String| {
        let url = format!("{base}/api/v1/benchmarks/chronograph-demo/{path}");
        let client = client.clone();
        async move {
            let r = client.get(url).send().await.unwrap();
            assert_eq!(r.status(), 200);
            r.json::<Value>().await.unwrap()
        }
    };
    let mut sets = Vec::new();
    let mut add = |row: &Value, within: &dyn Fn(&Known) -> bool| {
        let pick = |f: &dyn Fn(&Known) -> bool| -> Vec<usize> {
            (0..items.len())
                .filter(|&i| within(&items[i]) && f(&items[i]))
                .collect()
        };
        for (cell, counts) in row["counts"].as_object().unwrap() {
            if row["cells"].get(cell).is_none() {
                continue;
            }
            let set = pick(&|k| &k.cell == cell);
            assert_eq!(Some(set.len() as u64), counts["items"].as_u64(), "{cell}");
            sets.push(set);
        }
        for setting in row["tracks"].as_object().unwrap().keys() {
            sets.push(pick(&|k| &k.setting == setting));
        }
        if !row["overall"].is_null() {
            sets.push(pick(&|_| true));
        }
    };
    let mut filters: Vec<(Option<&str>, Option<&str>)> = vec![(None, None)];
    for d in ["human", "robot"] {
        filters.push((Some(d), None));
        for h in ["atomic", "short", "long"] {
            filters.push((Some(d), Some(h)));
        }
    }
    for h in ["atomic", "short", "long"] {
        filters.push((None, Some(h)));
    }
    for (d, h) in filters {
        let mut query = String::from("leaderboard?split=eval");
        for (k, v) in [("domain", d), ("horizon", h)] {
            if let Some(v) = v {
                query += &format!("&{k}={v}");
            }
        }
        let board = get(query).await;
        if let Some(r) = board["rows"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["model"]["name"] == model)
        {
            let within = |k: &Known| {
                d.is_none_or(|d| k.labels["domain"].as_deref() == Some(d))
                    && h.is_none_or(|h| k.labels["horizon"].as_deref() == Some(h))
            };
            add(&r["row"], &within);
        }
    }
    for by in ["domain", "horizon", "source", "template", "grounding"] {
        let b = get(format!("breakdown?split=eval&by={by}")).await;
        // The attacker's groups are the server's: every group has the items it says.
        for (g, n) in b["groups"].as_object().unwrap() {
            let mine = items
                .iter()
                .filter(|k| k.labels[by].as_deref() == Some(g.as_str()))
                .count();
            assert_eq!(Some(mine as u64), n.as_u64(), "{by} {g}");
        }
        let row = b["rows"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["model"]["name"] == model)
            .unwrap();
        for (g, group) in row["groups"].as_object().unwrap() {
            let within = |k: &Known| k.labels[by].as_deref() == Some(g.as_str());
            add(group, &within);
        }
    }
    sets
}

/// Exact elimination over the sums the sets' figures give (a mean times its published item
/// count). The sets are row-reduced as vectors over the classes of their common refinement
/// (any set in their span is a union of classes), and a set lies in their span when it is
/// orthogonal to the kernel. The candidates are what the nested-partition attack goes for:
/// within each cell, every meet of up to three partitions (domain, horizon, source, template,
/// grounding target), e.g. robot × long, which the robot board minus robot × short and robot ×
/// atomic gives, and every class. Returns the candidates in the span that are over fewer than
/// `min` items and not a whole cell (which the board publishes), and the items they cover.
/// Decided exactly, modulo a 61-bit prime.
fn eliminate(items: &[Known], sets: &[Vec<usize>], min: usize) -> (usize, usize) {
    const P: u128 = (1 << 61) - 1;
    let mut signature: Vec<Vec<usize>> = vec![Vec::new(); items.len()];
    for (s, set) in sets.iter().enumerate() {
        for &i in set {
            signature[i].push(s);
        }
    }
    let mut classes: std::collections::BTreeMap<(&str, &Vec<usize>), Vec<usize>> =
        Default::default();
    for (i, sig) in signature.iter().enumerate() {
        classes.entry((&items[i].cell, sig)).or_default().push(i);
    }
    let class_of: Vec<usize> = {
        let mut of = vec![0; items.len()];
        for (c, members) in classes.values().enumerate() {
            for &i in members {
                of[i] = c;
            }
        }
        of
    };
    let n = classes.len();
    let sizes: Vec<usize> = classes.values().map(Vec::len).collect();
    // Reduced row echelon form: each row's pivot is zero in every other row.
    let mut basis: Vec<(usize, Vec<u128>)> = Vec::new();
    let inverse = |a: u128| {
        let (mut result, mut base, mut e) = (1u128, a, P - 2);
        while e > 0 {
            if e & 1 == 1 {
                result = result * base % P;
            }
            base = base * base % P;
            e >>= 1;
        }
        result
    };
    for set in sets {
        let mut v = vec![0u128; n];
        for &i in set {
            v[class_of[i]] = 1;
        }
        for (pivot, row) in &basis {
            let f = v[*pivot];
            if f != 0 {
                for (x, r) in v.iter_mut().zip(row) {
                    *x = (*x + P - f * r % P) % P;
                }
            }
        }
        if let Some(pivot) = v.iter().position(|&x| x != 0) {
            let inv = inverse(v[pivot]);
            for x in v.iter_mut() {
                *x = *x * inv % P;
            }
            for (_, row) in basis.iter_mut() {
                let f = row[pivot];
                if f != 0 {
                    for (x, r) in row.iter_mut().zip(&v) {
                        *x = (*x + P - f * r % P) % P;
                    }
                }
            }
            basis.push((pivot, v));
        }
    }
    let row_of: std::collections::HashMap<usize, usize> = basis
        .iter()
        .enumerate()
        .map(|(k, (p, _))| (*p, k))
        .collect();
    let free: Vec<usize> = (0..n).filter(|c| !row_of.contains_key(c)).collect();
    // A union of classes is in the span iff, for every free column f, the kernel vector of f
    // (1 at f, minus row p's entry at f at each pivot p) sums to 0 over it.
    let in_span = |support: &std::collections::BTreeSet<usize>| {
        free.iter().all(|&f| {
            let mut sum = u128::from(support.contains(&f));
            for c in support {
                if let Some(&k) = row_of.get(c) {
                    sum = (sum + P - basis[k].1[f]) % P;
                }
            }
            sum == 0
        })
    };
    let partitions = ["domain", "horizon", "source", "template", "grounding"];
    let mut subsets: Vec<Vec<&str>> = Vec::new();
    for mask in 1u32..(1 << partitions.len()) {
        if mask.count_ones() <= 3 {
            subsets.push(
                (0..partitions.len())
                    .filter(|b| mask >> b & 1 == 1)
                    .map(|b| partitions[b])
                    .collect(),
            );
        }
    }
    let mut candidates: std::collections::BTreeSet<Vec<usize>> =
        classes.values().cloned().collect();
    for q in &subsets {
        let mut meets: std::collections::BTreeMap<(String, Vec<Option<String>>), Vec<usize>> =
            Default::default();
        for (i, k) in items.iter().enumerate() {
            let key = q.iter().map(|p| k.labels[p].clone()).collect();
            meets.entry((k.cell.clone(), key)).or_default().push(i);
        }
        candidates.extend(meets.into_values());
    }
    let mut learned = (0, std::collections::BTreeSet::new());
    for set in candidates {
        let cell = &items[set[0]].cell;
        let whole = items.iter().filter(|k| &k.cell == cell).count();
        if set.len() >= min || set.len() == whole {
            continue;
        }
        let support: std::collections::BTreeSet<usize> = set.iter().map(|&i| class_of[i]).collect();
        let size: usize = support.iter().map(|&c| sizes[c]).sum();
        if size == set.len() && in_span(&support) {
            learned.0 += 1;
            learned.1.extend(set);
        }
    }
    (learned.0, learned.1.len())
}

/// The nested-partition elimination of issue 27, played on the demo: every figure the eval
/// boards, their domain, horizon and joint filters and the five breakdowns publish for each
/// baseline, solved together for the sums over the slices they span. Run first on a server
/// that withholds nothing (`quotas.eval_min_breakdown_items = 1`), where the elimination
/// recovers slices under 20 items (the solver is the real one), then on the same database
/// with the default 20, whose one plan per baseline (`breakdown::plan`) leaves no slice under
/// 20 items in the span of what is published: 0 learned.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn nested_partitions_give_no_baselines_slice_under_the_minimum_back() {
    let dir = tempfile::tempdir().unwrap();
    let client = reqwest::Client::new();
    let start = |min: Option<&str>| {
        let mut c = command(dir.path());
        c.env("CHRONOGRAPH__DEMO__LOAD", "true");
        if let Some(min) = min {
            c.env("CHRONOGRAPH__QUOTAS__EVAL_MIN_BREAKDOWN_ITEMS", min);
        }
        common::spawn_server(c)
    };
    let ready = |base: String| {
        let client = client.clone();
        async move {
            for _ in 0..1200 {
                if let Ok(r) = client.get(format!("{base}/readyz")).send().await
                    && r.status() == 200
                {
                    return;
                }
                tokio::time::sleep(std::time::Duration::from_millis(100)).await;
            }
            panic!("the server did not become ready");
        }
    };
    const MIN: usize = 20;
    let baselines = [
        "Oracle (reference)",
        "Noisy oracle (p=0.6)",
        "Always A",
        "Random choice",
    ];
    for (config, bound) in [(Some("1"), None), (None, Some(0))] {
        let (mut child, base, _) = start(config);
        ready(base.clone()).await;
        let items = known_items(&client, &base).await;
        assert_eq!(items.len(), 1811);
        let mut total = 0;
        for model in baselines {
            let sets = published_sets(&client, &base, &items, model).await;
            let (slices, covered) = eliminate(&items, &sets, MIN);
            println!(
                "nested-partition elimination, eval_min_breakdown_items = {}: {model}: {} \
                 figures, {slices} slices under {MIN} items recovered ({covered} items)",
                config.unwrap_or("20 (default)"),
                sets.len()
            );
            total += slices;
        }
        match bound {
            None => assert!(
                total > 0,
                "the solver recovered nothing with nothing withheld"
            ),
            Some(b) => assert_eq!(total, b, "slices under {MIN} items recovered"),
        }
        child.kill().unwrap();
        child.wait().unwrap();
    }
}

/// A trace of `k` states (and `k - 1` actions) with nothing in them, and the answer `A`.
fn trace_of(k: usize) -> String {
    let states: Vec<Value> = (0..k)
        .map(|i| json!({"index": i, "description": "", "nodes": [], "edges": []}))
        .collect();
    let actions: Vec<Value> = (0..k - 1)
        .map(|i| json!({"index": i, "verb": "open", "target": "door"}))
        .collect();
    format!(
        "<graph>{}</graph>\n<answer>A</answer>",
        json!({"states": states, "actions": actions})
    )
}

/// The reference state counts (1 to 12 each) that a published `state_count` mean gives back,
/// when the items `k` lists were traced with that many states each (distinct primes above any
/// reference count: item j adds r_j / k_j to the sum) and every other item with none (adding
/// 0): the one combination within 1e-9 of the published mean times `n`, if there is one.
fn decode_state_counts(mean: f64, n: f64, k: &[usize]) -> Option<Vec<usize>> {
    let target = mean / 100.0 * n;
    let mut found = Vec::new();
    let mut r = vec![1usize; k.len()];
    loop {
        let sum: f64 = r.iter().zip(k).map(|(r, k)| *r as f64 / *k as f64).sum();
        if (sum - target).abs() < 1e-9 {
            found.push(r.clone());
        }
        let mut i = 0;
        while i < r.len() && r[i] == 12 {
            r[i] = 1;
            i += 1;
        }
        if i == r.len() {
            break;
        }
        r[i] += 1;
    }
    (found.len() == 1).then(|| found.remove(0))
}

/// The trace-encoding attack (a review's, after the phases were built): a team traces five
/// items with 13, 17, 19, 23 and 29 states and leaves every other item out, and reads the
/// `state_count` mean of its row, which then is a sum of r_j / k_j that only one set of
/// reference state counts gives. On an open split the solver finds them (they are public
/// there: the test checks it against the bundle); on eval a team's row publishes no
/// component mean and the format and graph means at one decimal, so it learns 0.
#[tokio::test]
async fn a_teams_graph_means_on_eval_encode_no_reference_facts() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |_| {}).await;
    let token = s.tokens[0].clone();
    let primes = [13, 17, 19, 23, 29];
    let truth: std::collections::HashMap<String, usize> =
        read_jsonl(&conformance("case-101").join("bundle/items.jsonl"))
            .into_iter()
            .filter_map(|i| {
                let n = i["reference"]["trace"]["states"].as_array()?.len();
                Some((i["id"].as_str()?.to_string(), n))
            })
            .collect();
    let mut learned = std::collections::BTreeMap::new();
    for split in ["sft", "eval"] {
        let (_, page) = s
            .get(&format!(
                "/api/v1/benchmarks/cgtest/items?split={split}&limit=200"
            ))
            .await;
        let ids: Vec<String> = page["items"]
            .as_array()
            .unwrap()
            .iter()
            .map(|i| i["id"].as_str().unwrap().to_string())
            .filter(|id| truth.get(id).is_some_and(|&n| n > 0))
            .take(primes.len())
            .collect();
        let predictions: Vec<Value> = ids
            .iter()
            .zip(primes)
            .map(|(id, k)| json!({"item": id, "output": trace_of(k)}))
            .collect();
        let body = json!({
            "split": split,
            "model": {"name": "trace-encoder", "params": "1B", "kind": "open"},
            "coord_mode": "norm01",
            "public": true,
            "predictions": predictions,
        });
        let route = if split == "eval" {
            "submissions"
        } else {
            "score"
        };
        let (status, _, reply) = s
            .post(
                &format!("/api/v1/benchmarks/cgtest/{route}"),
                Some(&token),
                &body,
            )
            .await;
        assert!(status == 200 || status == 201, "{split}: {reply}");
        // Every row of the submission that is published: the reply's, and on eval its view
        // and its board row.
        let mut rows = vec![reply["row"].clone()];
        if split == "eval" {
            let id = reply["id"].as_str().unwrap();
            let (_, view) = s.get(&format!("/api/v1/submissions/{id}")).await;
            rows.push(view["row"].clone());
            let (_, board) = s
                .get("/api/v1/benchmarks/cgtest/leaderboard?split=eval")
                .await;
            let row = board["rows"]
                .as_array()
                .unwrap()
                .iter()
                .find(|r| r["submission"] == id)
                .unwrap();
            rows.push(row["row"].clone());
        }
        let mut decoded = 0;
        for row in &rows {
            let graph = &row["graph"];
            let n = graph["items"].as_f64().unwrap();
            if let Some(mean) = graph["state_count"].as_f64()
                && let Some(r) = decode_state_counts(mean, n, &primes)
            {
                let right = ids
                    .iter()
                    .zip(&r)
                    .filter(|(id, r)| truth[*id] == **r)
                    .count();
                assert_eq!(right, ids.len(), "{split}: decoded {r:?}, wrong");
                decoded = decoded.max(right);
            }
            if split == "eval" {
                let keys: Vec<&String> = graph.as_object().unwrap().keys().collect();
                assert!(
                    keys.iter()
                        .all(|k| ["items", "format", "graph"].contains(&k.as_str())),
                    "an eval row publishes a component mean: {graph}"
                );
                for key in ["format", "graph"] {
                    if let Some(x) = graph[key].as_f64() {
                        assert_eq!(
                            x,
                            (x * 10.0).round() / 10.0,
                            "{key} at more than one decimal"
                        );
                    }
                }
            }
        }
        println!(
            "trace-encoding attack on {split}: {decoded} reference state counts learned by one \
             submission through its graph means"
        );
        learned.insert(split, decoded);
    }
    assert_eq!(learned["sft"], primes.len(), "the solver is the real one");
    assert_eq!(learned["eval"], 0);
    s.stop().await;
}
