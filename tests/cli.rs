//! `chronograph score` as a user runs it: submission errors are refused with the record's line
//! and exit status 2 (and nothing is scored or written), JSON array files and JSON Lines score
//! alike, `.tar` and `.tar.gz` bundles score like the folder, and the table is printed.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn case(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/conformance")
        .join(name)
}

fn score(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_chronograph"))
        .arg("score")
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run chronograph")
}

fn probes() -> (String, String) {
    let c = case("probes-norm01");
    (
        c.join("bundle").to_string_lossy().into_owned(),
        c.join("predictions.jsonl").to_string_lossy().into_owned(),
    )
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn submission_errors_name_the_record_line_and_score_nothing() {
    let (bundle, _) = probes();
    let dir = tempfile::tempdir().unwrap();
    let preds = dir.path().join("bad.jsonl");
    std::fs::write(
        &preds,
        [
            r#"{"item": "oracle", "answer": "A"}"#,
            "",
            r#"{"item": "no-such-item", "answer": "A"}"#,
            r#"{"item": "oracle", "answer": "B"}"#,
            r#"{"item": "A7-unused-nonfinite", "output": "0.5 0.5", "answer": [0.5, 0.5]}"#,
            r#"{"item": "A8-box-norm", "output": null}"#,
            r#"["not an object"]"#,
        ]
        .join("\n"),
    )
    .unwrap();
    let per_item = dir.path().join("out.jsonl");
    let o = score(&[
        "--bundle",
        &bundle,
        "--predictions",
        preds.to_str().unwrap(),
        "--per-item",
        per_item.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
    assert!(
        !per_item.exists(),
        "nothing is written for a refused submission"
    );
    let err = stderr(&o);
    // Shape errors come first, all of them.
    assert!(
        err.contains(
            "bad.jsonl:5: output: a record has `output` or the structured fields, never both"
        ),
        "{err}"
    );
    assert!(
        err.contains("bad.jsonl:6: output: must be a string (the raw completion), not null"),
        "{err}"
    );
    assert!(
        err.contains("bad.jsonl:7: record: a prediction must be a JSON object"),
        "{err}"
    );

    // With the shapes right, the items are checked against the split.
    std::fs::write(
        &preds,
        [
            r#"{"item": "oracle", "answer": "A"}"#,
            r#"{"item": "no-such-item", "answer": "A"}"#,
            r#"{"item": "oracle", "answer": "B"}"#,
        ]
        .join("\n"),
    )
    .unwrap();
    let o = score(&[
        "--bundle",
        &bundle,
        "--predictions",
        preds.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(
        err.contains("bad.jsonl:2: item: `no-such-item` is not an item of this benchmark"),
        "{err}"
    );
    assert!(
        err.contains("bad.jsonl:3: item: `oracle` was already predicted on line 1"),
        "{err}"
    );

    // A record of another split.
    let o = score(&[
        "--bundle",
        &bundle,
        "--predictions",
        preds.to_str().unwrap(),
        "--split",
        "rl",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("bad.jsonl:1: item: `oracle` is an item of split `eval`, not of `rl`")
    );
}

#[test]
fn json_array_files_score_like_json_lines() {
    let (bundle, lines) = probes();
    let records: Vec<serde_json::Value> = std::fs::read_to_string(&lines)
        .unwrap()
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let array = dir.path().join("predictions.json");
    std::fs::write(&array, serde_json::to_string_pretty(&records).unwrap()).unwrap();
    let a = score(&["--bundle", &bundle, "--predictions", &lines, "--json"]);
    let b = score(&[
        "--bundle",
        &bundle,
        "--predictions",
        array.to_str().unwrap(),
        "--json",
    ]);
    assert!(a.status.success() && b.status.success(), "{}", stderr(&b));
    assert_eq!(a.stdout, b.stdout);
}

fn tar_bundle(dir: &Path, bundle: &Path, gzip: bool) -> PathBuf {
    let path = dir.join(if gzip { "bundle.tar.gz" } else { "bundle.tar" });
    let file = std::fs::File::create(&path).unwrap();
    let write = |w: &mut dyn std::io::Write| {
        let mut t = tar::Builder::new(w);
        // The archive holds one folder, as `tar czf bundle.tar.gz probes/` makes it.
        t.append_dir_all("probes", bundle).unwrap();
        t.finish().unwrap();
    };
    if gzip {
        let mut gz = flate2::write::GzEncoder::new(file, flate2::Compression::fast());
        write(&mut gz);
        gz.finish().unwrap();
    } else {
        let mut f = file;
        write(&mut f);
    }
    path
}

#[test]
fn tar_and_tar_gz_bundles_score_like_the_folder() {
    let (bundle, preds) = probes();
    let dir = tempfile::tempdir().unwrap();
    let folder = score(&["--bundle", &bundle, "--predictions", &preds, "--json"]);
    assert!(folder.status.success());
    for gzip in [false, true] {
        let archive = tar_bundle(dir.path(), Path::new(&bundle), gzip);
        let o = score(&[
            "--bundle",
            archive.to_str().unwrap(),
            "--predictions",
            &preds,
            "--json",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert_eq!(o.stdout, folder.stdout, "gzip: {gzip}");
    }
}

#[test]
fn the_table_is_laid_out_like_table_1() {
    let (bundle, preds) = probes();
    let o = score(&["--bundle", &bundle, "--predictions", &preds]);
    assert!(o.status.success());
    let out = String::from_utf8(o.stdout).unwrap();
    for needle in [
        "Understanding",
        "Planning (history/static)",
        "Overall",
        "81.3/23.1",
        "74.5",
        "history.affordance",
        "Affordance Prediction",
        "graph trace (90 items with a reference trace)",
    ] {
        assert!(out.contains(needle), "{needle} missing from:\n{out}");
    }
}

#[test]
fn unreadable_input_is_exit_status_1_and_bad_usage_2() {
    let (bundle, _) = probes();
    let o = score(&["--bundle", &bundle, "--predictions", "/no/such/file.jsonl"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("cannot read /no/such/file.jsonl"));
    let o = score(&[
        "--bundle",
        &bundle,
        "--predictions",
        "x",
        "--coord-mode",
        "inches",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("inches"));
}
