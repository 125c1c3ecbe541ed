//! The scoring conformance vectors (tests/conformance/, copied from the shared contract): every
//! case is run through the real `chronograph score` binary and must reproduce its expected
//! per-item records and row to 1e-9; `invalid/` cases must be refused with exit status 2 and
//! an error naming file, line and field; `accept/` cases must be accepted. Cases are found by
//! walking the folder, so a new case dropped there is picked up.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const TOLERANCE: f64 = 1e-9;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/conformance")
}

fn chronograph(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_chronograph"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run chronograph")
}

fn subdirs(dir: &Path) -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_dir())
        .collect();
    dirs.sort();
    dirs
}

fn read_jsonl(path: &Path) -> Vec<Value> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| serde_json::from_str(l).expect("expected records are JSON"))
        .collect()
}

/// Compares two JSON values: numbers to the tolerance, null only to null, objects key by key.
fn compare(path: &str, expected: &Value, actual: &Value, diffs: &mut Vec<String>) {
    match (expected, actual) {
        (Value::Number(e), Value::Number(a)) => {
            let (e, a) = (e.as_f64().unwrap(), a.as_f64().unwrap());
            if (e - a).abs() > TOLERANCE {
                diffs.push(format!("{path}: expected {e}, got {a}"));
            }
        }
        (Value::Object(e), Value::Object(a)) => {
            for (k, ev) in e {
                match a.get(k) {
                    Some(av) => compare(&format!("{path}.{k}"), ev, av, diffs),
                    None => diffs.push(format!("{path}.{k}: missing (expected {ev})")),
                }
            }
            for k in a.keys().filter(|k| !e.contains_key(*k)) {
                diffs.push(format!("{path}.{k}: unexpected (got {})", a[k]));
            }
        }
        (e, a) if e == a => {}
        (e, a) => diffs.push(format!("{path}: expected {e}, got {a}")),
    }
}

/// The fields a per-item record adds to the shared contract's score (docs/data.md § Per-item
/// records): always there, never compared with the vectors, which predate them.
const RECORD_EXTRAS: [&str; 7] = [
    "setting",
    "category",
    "template",
    "domain",
    "horizon",
    "missing",
    "reference_answer",
];
/// Extras present only sometimes: the answer read, and why none was.
const RECORD_OPTIONAL: [&str; 2] = ["extracted", "reason"];

/// A per-item record against its expected score: the score's fields as `compare` does, the
/// record's own fields present.
fn compare_record(path: &str, expected: &Value, actual: &Value, diffs: &mut Vec<String>) {
    let mut score = actual.clone();
    if let Some(fields) = score.as_object_mut() {
        for k in RECORD_EXTRAS {
            if fields.remove(k).is_none() {
                diffs.push(format!("{path}.{k}: missing from the per-item record"));
            }
        }
        for k in RECORD_OPTIONAL {
            fields.remove(k);
        }
        let unread = actual["parsed"] == false;
        if unread != actual.get("reason").is_some() {
            diffs.push(format!(
                "{path}: a reason is given exactly when parsed is false: {actual}"
            ));
        }
    }
    compare(path, expected, &score, diffs);
}

/// The eval row's figures to the tolerance and its counts exactly.
fn compare_row(expected: &Value, actual: &Value, diffs: &mut Vec<String>) {
    for part in ["cells", "tracks", "overall", "graph", "counts"] {
        compare(part, &expected[part], &actual[part], diffs);
    }
}

#[test]
fn scoring_cases_reproduce_per_item_records_and_rows() {
    let mut failures = Vec::new();
    let mut checked = 0;
    for case in subdirs(&root()) {
        if !case.join("bundle").is_dir() || !case.join("expected.jsonl").exists() {
            continue;
        }
        let name = case.file_name().unwrap().to_string_lossy().into_owned();
        let coord_mode = std::fs::read_to_string(case.join("coord_mode"))
            .map(|s| s.trim().to_string())
            .unwrap_or_else(|_| "norm01".into());
        for (split, suffix) in [("eval", ""), ("sft", "-sft"), ("rl", "-rl")] {
            let predictions = case.join(format!("predictions{suffix}.jsonl"));
            let expected_path = case.join(format!("expected{suffix}.jsonl"));
            if !predictions.exists() || !expected_path.exists() {
                continue;
            }
            let out = tempfile::NamedTempFile::new().unwrap();
            let output = chronograph(&[
                "score",
                "--bundle",
                case.join("bundle").to_str().unwrap(),
                "--predictions",
                predictions.to_str().unwrap(),
                "--split",
                split,
                "--coord-mode",
                &coord_mode,
                "--per-item",
                out.path().to_str().unwrap(),
                "--json",
            ]);
            if !output.status.success() {
                failures.push(format!(
                    "{name} {split}: exit {:?}: {}",
                    output.status.code(),
                    String::from_utf8_lossy(&output.stderr)
                ));
                continue;
            }
            let expected = read_jsonl(&expected_path);
            let actual = read_jsonl(out.path());
            let mut diffs = Vec::new();
            if expected.len() != actual.len() {
                diffs.push(format!(
                    "{} records expected, {} written",
                    expected.len(),
                    actual.len()
                ));
            }
            for (e, a) in expected.iter().zip(&actual) {
                compare_record(e["item"].as_str().unwrap_or("?"), e, a, &mut diffs);
            }
            if split == "eval" && case.join("expected-row.json").exists() {
                let expected_row: Value = serde_json::from_str(
                    &std::fs::read_to_string(case.join("expected-row.json")).unwrap(),
                )
                .unwrap();
                let row: Value =
                    serde_json::from_slice(&output.stdout).expect("--json prints the row");
                compare_row(&expected_row, &row, &mut diffs);
            }
            checked += expected.len();
            for d in diffs {
                failures.push(format!("{name} {split}: {d}"));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} differences:\n{}",
        failures.len(),
        failures.join("\n")
    );
    assert!(
        checked > 1000,
        "only {checked} records were checked: are the cases in tests/conformance/?"
    );
}

#[test]
fn invalid_cases_are_refused_naming_file_line_and_field() {
    let mut failures = Vec::new();
    let cases = subdirs(&root().join("invalid"));
    assert!(cases.len() >= 30, "the invalid cases are missing");
    for case in cases {
        let name = case.file_name().unwrap().to_string_lossy().into_owned();
        let output = chronograph(&[
            "score",
            "--bundle",
            case.join("bundle").to_str().unwrap(),
            "--predictions",
            case.join("predictions.jsonl").to_str().unwrap(),
        ]);
        let stderr = String::from_utf8_lossy(&output.stderr);
        if output.status.code() != Some(2) {
            failures.push(format!(
                "{name}: exit {:?}, expected 2: {stderr}",
                output.status.code()
            ));
            continue;
        }
        if !output.stdout.is_empty() {
            failures.push(format!("{name}: printed scores although refused"));
        }
        // `  file:line: field: message`
        let named = stderr.lines().any(|l| {
            let mut parts = l.trim().splitn(4, ':');
            let file = parts.next().unwrap_or("");
            let line = parts.next().unwrap_or("");
            let field = parts.next().unwrap_or("");
            (file.ends_with(".jsonl") || file.ends_with(".json"))
                && line.parse::<usize>().is_ok()
                && !field.trim().is_empty()
                && parts.next().is_some()
        });
        if !named {
            failures.push(format!(
                "{name}: no `file:line: field: message` in: {stderr}"
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn accept_cases_are_scored() {
    let mut failures = Vec::new();
    let cases = subdirs(&root().join("accept"));
    assert!(!cases.is_empty(), "the accept cases are missing");
    for case in cases {
        let name = case.file_name().unwrap().to_string_lossy().into_owned();
        let out = tempfile::NamedTempFile::new().unwrap();
        let output = chronograph(&[
            "score",
            "--bundle",
            case.join("bundle").to_str().unwrap(),
            "--predictions",
            case.join("predictions.jsonl").to_str().unwrap(),
            "--per-item",
            out.path().to_str().unwrap(),
        ]);
        if !output.status.success() {
            failures.push(format!(
                "{name}: exit {:?}: {}",
                output.status.code(),
                String::from_utf8_lossy(&output.stderr)
            ));
            continue;
        }
        let mut diffs = Vec::new();
        let (expected, actual) = (
            read_jsonl(&case.join("expected.jsonl")),
            read_jsonl(out.path()),
        );
        if expected.len() != actual.len() {
            diffs.push(format!(
                "{} records expected, {} written",
                expected.len(),
                actual.len()
            ));
        }
        for (e, a) in expected.iter().zip(&actual) {
            compare_record(e["item"].as_str().unwrap_or("?"), e, a, &mut diffs);
        }
        failures.extend(diffs.into_iter().map(|d| format!("{name}: {d}")));
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
