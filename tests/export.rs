//! `chronograph export` (docs/research.md): the `hf` form imported back serves the same
//! items, byte for byte, and scores the same predictions the same; the public `hf` form holds
//! no eval truth and its eval media are named by content; the `sft` targets score 1 on answer
//! and format; an export never writes over a folder or leaves a half-written one.

use chronograph_testkit::{command, conformance, read_jsonl, start_server};
use serde_json::Value;
use std::path::Path;
use std::process::Output;

fn run(dir: &Path, args: &[&str]) -> Output {
    let out = command(dir).args(args).output().unwrap();
    assert!(
        out.status.success(),
        "chronograph {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn export(dir: &Path, bundle: &Path, format: &str, out: &str, extra: &[&str]) {
    let mut args = vec![
        "export",
        "--bundle",
        bundle.to_str().unwrap(),
        "--format",
        format,
        "--out",
        out,
    ];
    args.extend_from_slice(extra);
    run(dir, &args);
}

/// The demo bundle (with its media), written once per test binary run.
fn demo(dir: &Path) -> std::path::PathBuf {
    let out = dir.join("demo");
    run(dir, &["demo", "--out", out.to_str().unwrap()]);
    out
}

/// Every item of every split as the server serves it: the pages' bytes and each item's.
async fn served(base: &str, benchmark: &str) -> Vec<String> {
    let client = reqwest::Client::new();
    let mut all = Vec::new();
    for split in ["sft", "rl", "eval"] {
        let mut cursor: Option<String> = None;
        loop {
            let mut url =
                format!("{base}/api/v1/benchmarks/{benchmark}/items?split={split}&limit=500");
            if let Some(c) = &cursor {
                url.push_str(&format!("&cursor={c}"));
            }
            let text = client.get(&url).send().await.unwrap().text().await.unwrap();
            let page: Value = serde_json::from_str(&text).unwrap();
            all.push(text);
            match page["next_cursor"].as_str() {
                Some(c) if !c.is_empty() => cursor = Some(c.to_string()),
                _ => break,
            }
        }
    }
    all
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_hf_export_imports_back_serving_the_same_items_and_scoring_the_same() {
    let dir = tempfile::tempdir().unwrap();
    let bundle = demo(dir.path());
    let hf = dir.path().join("hf");
    export(
        dir.path(),
        &bundle,
        "hf",
        hf.to_str().unwrap(),
        &["--eval-truth"],
    );

    // Served by two servers, one on each form: the same bytes, eval media names included.
    let mut pages = Vec::new();
    for (name, source) in [("a", &bundle), ("b", &hf)] {
        let db = dir.path().join(name);
        std::fs::create_dir_all(&db).unwrap();
        run(&db, &["import", source.to_str().unwrap()]);
        let (mut child, base) = start_server(&db);
        pages.push(served(&base, "chronograph-demo").await);
        let _ = child.kill();
        let _ = child.wait();
    }
    assert!(pages[0].len() > 30, "{} pages", pages[0].len());
    assert_eq!(pages[0], pages[1], "the items served differ");

    // The same predictions score the same against either form, item by item.
    let case = conformance("case-101");
    let hf101 = dir.path().join("hf101");
    export(
        dir.path(),
        &case.join("bundle"),
        "hf",
        hf101.to_str().unwrap(),
        &["--eval-truth"],
    );
    for (split, predictions) in [
        ("eval", "predictions.jsonl"),
        ("rl", "predictions-rl.jsonl"),
        ("sft", "predictions-sft.jsonl"),
    ] {
        let mut rows = Vec::new();
        for source in [case.join("bundle"), hf101.clone()] {
            let per_item = dir.path().join(format!("per-item-{split}.jsonl"));
            let out = run(
                dir.path(),
                &[
                    "score",
                    "--bundle",
                    source.to_str().unwrap(),
                    "--predictions",
                    case.join(predictions).to_str().unwrap(),
                    "--split",
                    split,
                    "--coord-mode",
                    std::fs::read_to_string(case.join("coord_mode"))
                        .unwrap()
                        .trim(),
                    "--json",
                    "--per-item",
                    per_item.to_str().unwrap(),
                ],
            );
            rows.push((out.stdout, std::fs::read(&per_item).unwrap()));
        }
        assert_eq!(rows[0], rows[1], "{split}: the scores differ");
    }
}

#[test]
fn a_public_hf_export_holds_no_eval_truth_and_is_not_importable() {
    let dir = tempfile::tempdir().unwrap();
    let bundle = demo(dir.path());
    let hf = dir.path().join("public");
    export(dir.path(), &bundle, "hf", hf.to_str().unwrap(), &[]);
    let (raw, _) = chronograph_export::hf::read_records(&hf).unwrap();
    let eval_samples: std::collections::HashSet<String> = raw
        .samples
        .lines()
        .map(|l| serde_json::from_str::<Value>(l).unwrap())
        .filter(|s| s["split"] == "eval")
        .map(|s| s["id"].as_str().unwrap().to_string())
        .collect();
    let mut eval_items = 0;
    for line in raw.items.lines() {
        let item: Value = serde_json::from_str(line).unwrap();
        let frames = item["input"]["frames"].as_array().unwrap();
        let image = item["input"]["image"].as_str().unwrap_or("");
        let paths: Vec<&str> = frames
            .iter()
            .filter_map(Value::as_str)
            .chain([image])
            .collect();
        if eval_samples.contains(item["sample"].as_str().unwrap()) {
            eval_items += 1;
            for key in ["answer", "target", "reference"] {
                assert!(
                    item.get(key).is_none(),
                    "{}: eval {key} exported",
                    item["id"]
                );
            }
            for p in paths.iter().filter(|p| !p.is_empty()) {
                // media/eval/ + 32 hex digits + extension: nothing of sample, order or time.
                let name = p
                    .strip_prefix("media/eval/")
                    .expect("eval media under media/eval/");
                let (hash, _) = name.split_once('.').unwrap();
                assert!(
                    hash.len() == 32 && hash.bytes().all(|b| b.is_ascii_hexdigit()),
                    "{p}"
                );
                assert!(hf.join(p).is_file(), "{p} not written");
            }
        }
    }
    assert!(eval_items > 100, "{eval_items} eval items");
    // No time tells the bundle order: every eval file carries one fixed mtime. (They are
    // also created in the order of their names, which inode numbers roughly follow; the file
    // system does not promise an order, so that is not asserted.)
    {
        use std::os::unix::fs::MetadataExt;
        let times: Vec<i64> = std::fs::read_dir(hf.join("media/eval"))
            .unwrap()
            .flatten()
            .map(|e| e.metadata().unwrap().mtime())
            .collect();
        assert!(!times.is_empty());
        assert!(
            times.iter().all(|t| *t == 946_684_800),
            "eval files carry their own times"
        );
    }
    for line in raw.samples.lines() {
        let s: Value = serde_json::from_str(line).unwrap();
        if s["split"] == "eval" {
            assert!(s.get("graph").is_none(), "{}: eval graph exported", s["id"]);
            assert!(
                s.get("media").is_none() && s["goal"] == "",
                "{}: eval media or goal",
                s["id"]
            );
            assert!(s["media"]["frames"].as_array().is_none_or(Vec::is_empty));
            assert!(s["media"].get("video").is_none());
        }
    }
    // No file under media/ but those the rows name (no eval sample's outcome frames).
    let named: std::collections::BTreeSet<String> = raw
        .items
        .lines()
        .chain(raw.samples.lines())
        .flat_map(|l| {
            let v: Value = serde_json::from_str(l).unwrap();
            let mut p = Vec::new();
            for f in [&v["input"]["frames"], &v["media"]["frames"]] {
                p.extend(
                    f.as_array()
                        .into_iter()
                        .flatten()
                        .filter_map(Value::as_str)
                        .map(String::from),
                );
            }
            for f in [&v["input"]["image"], &v["media"]["video"]] {
                p.extend(f.as_str().map(String::from));
            }
            p
        })
        .collect();
    for m in &raw.media {
        assert!(named.contains(m), "{m} is written but no row names it");
    }
    // Without the truth the form is no benchmark: import refuses it, naming the field.
    let out = command(dir.path())
        .args(["import", hf.to_str().unwrap()])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("is a public hf export")
            && stderr.contains("--eval-truth")
            && stderr.contains(" row ")
            && stderr.contains(": answer: "),
        "{stderr}"
    );
}

#[test]
fn sft_targets_score_one_on_answer_and_format() {
    let dir = tempfile::tempdir().unwrap();
    for bundle in [conformance("case-101").join("bundle"), demo(dir.path())] {
        let out = dir.path().join("sft");
        let _ = std::fs::remove_dir_all(&out);
        export(dir.path(), &bundle, "sft", out.to_str().unwrap(), &[]);
        let conversations = read_jsonl(&out.join("sft.jsonl"));
        assert!(!conversations.is_empty());
        let predictions: Vec<String> = conversations
            .iter()
            .map(|c| {
                for image in c["images"].as_array().unwrap() {
                    assert!(
                        out.join(image.as_str().unwrap()).is_file(),
                        "{image} not written"
                    );
                }
                let messages = c["messages"].as_array().unwrap();
                assert_eq!(messages[0]["role"], "user");
                let placeholders = messages[0]["content"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .filter(|p| p["type"] == "image")
                    .count();
                assert_eq!(placeholders, c["images"].as_array().unwrap().len());
                serde_json::json!({"item": c["id"], "output": messages[1]["content"][0]["text"]})
                    .to_string()
            })
            .collect();
        let path = dir.path().join("targets.jsonl");
        std::fs::write(&path, predictions.join("\n")).unwrap();
        let per_item = dir.path().join("per-item.jsonl");
        run(
            dir.path(),
            &[
                "score",
                "--bundle",
                bundle.to_str().unwrap(),
                "--predictions",
                path.to_str().unwrap(),
                "--split",
                "sft",
                "--per-item",
                per_item.to_str().unwrap(),
            ],
        );
        let scored = read_jsonl(&per_item);
        let mut checked = 0;
        for row in &scored {
            if conversations.iter().any(|c| c["id"] == row["item"]) {
                assert_eq!(row["answer"], 1.0, "{row}");
                assert_eq!(row["format"], 1.0, "{row}");
                checked += 1;
            }
        }
        assert_eq!(checked, conversations.len());
    }
}

#[test]
fn an_export_never_writes_over_a_folder_nor_leaves_half_of_one() {
    let dir = tempfile::tempdir().unwrap();
    let taken = dir.path().join("taken");
    std::fs::create_dir_all(&taken).unwrap();
    std::fs::write(taken.join("keep.txt"), "mine").unwrap();
    let out = command(dir.path())
        .args(["export", "--bundle"])
        .arg(conformance("case-101").join("bundle"))
        .args(["--format", "hf", "--out"])
        .arg(&taken)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("already exists"));
    assert_eq!(
        std::fs::read_to_string(taken.join("keep.txt")).unwrap(),
        "mine"
    );
    // Nor inside the bundle folder, where the next import would copy it.
    let bundle = dir.path().join("taken");
    for f in ["benchmark.json", "samples.jsonl", "items.jsonl"] {
        std::fs::copy(
            conformance("case-101").join("bundle").join(f),
            bundle.join(f),
        )
        .unwrap();
    }
    let out = command(dir.path())
        .args(["export", "--bundle"])
        .arg(&bundle)
        .args(["--format", "hf", "--eval-truth", "--out"])
        .arg(bundle.join("media").join("copy"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("is inside the bundle"));
    assert!(!bundle.join("media").exists());
    // A bundle that is refused leaves nothing behind, not even the staging folder.
    let out = command(dir.path())
        .args(["export", "--bundle"])
        .arg(
            conformance("invalid")
                .join("C2-3-node-name-the")
                .join("bundle"),
        )
        .args(["--format", "hf", "--out"])
        .arg(dir.path().join("new"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n != "taken")
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn the_vlmevalkit_tsv_has_no_eval_answers_and_reads_back_as_written() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("vlmeval");
    let case = conformance("case-101");
    export(
        dir.path(),
        &case.join("bundle"),
        "vlmevalkit",
        out.to_str().unwrap(),
        &["--style", "graph"],
    );
    let items = read_jsonl(&case.join("bundle").join("items.jsonl"));
    for split in ["sft", "rl", "eval"] {
        let text =
            std::fs::read_to_string(out.join(format!("ChronoGraphBench_{split}.tsv"))).unwrap();
        // Quoted fields may hold line breaks: split records the way pandas does.
        let mut records: Vec<Vec<String>> = Vec::new();
        let (mut record, mut cell, mut quoted, mut chars) =
            (Vec::new(), String::new(), false, text.chars().peekable());
        while let Some(c) = chars.next() {
            match (c, quoted) {
                ('"', true) if chars.peek() == Some(&'"') => {
                    cell.push('"');
                    chars.next();
                }
                ('"', _) => quoted = !quoted,
                ('\t', false) => record.push(std::mem::take(&mut cell)),
                ('\n', false) => {
                    record.push(std::mem::take(&mut cell));
                    records.push(std::mem::take(&mut record));
                }
                (c, _) => cell.push(c),
            }
        }
        let header = &records[0];
        assert!(
            !header.contains(&"image".to_string()),
            "case-101 has no media: {header:?}"
        );
        let col = |name: &str| header.iter().position(|h| h == name).unwrap();
        for row in &records[1..] {
            assert_eq!(row.len(), header.len());
            let item = items
                .iter()
                .find(|i| i["id"] == row[col("item")].as_str())
                .unwrap();
            assert_eq!(row[col("split")], split);
            assert_eq!(row[col("question")], item["question"].as_str().unwrap());
            let answer = &row[col("answer")];
            if split == "eval" {
                assert!(answer.is_empty(), "an eval answer: {answer}");
            } else {
                assert_eq!(answer.as_str(), item["answer"].as_str().unwrap_or(""));
            }
            assert!(row[col("prompt")].contains("<graph>"));
        }
    }
    let hook = std::fs::read_to_string(out.join("chronograph_vlmeval.py")).unwrap();
    assert!(hook.contains("STYLE = \"graph\"") && hook.contains("\"ChronoGraphBench_eval\": \"\""));
}

#[test]
fn the_lmms_eval_form_is_the_public_hf_form_with_a_task_per_split() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("lmms");
    let case = conformance("case-101");
    export(
        dir.path(),
        &case.join("bundle"),
        "lmms-eval",
        "lmms",
        &["--style", "think"],
    );
    let tasks = out.join("lmms_eval_tasks");
    let absolute = out.canonicalize().unwrap();
    for split in ["sft", "rl", "eval"] {
        let yaml =
            std::fs::read_to_string(tasks.join(format!("chronograph_{split}.yaml"))).unwrap();
        assert!(yaml.contains(&format!("task: chronograph_{split}\n")));
        assert!(yaml.contains(&format!("test_split: {split}\n")));
        assert!(
            yaml.contains(&format!("dataset_path: \"{}\"", absolute.display())),
            "{yaml}"
        );
        assert_eq!(yaml.matches("- metric: ").count(), 17);
    }
    let utils = std::fs::read_to_string(tasks.join("utils.py")).unwrap();
    assert!(utils.contains("\"CHRONOGRAPH_STYLE\", \"think\""));
    assert!(utils.contains("\"static.grounding\""));
    // The data is the public form: importing it is refused.
    let (raw, origins) = chronograph_export::hf::read_records(&out).unwrap();
    assert!(origins.eval_without_truth > 0 && !raw.items.is_empty());
}
