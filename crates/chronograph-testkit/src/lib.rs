//! The test helpers of chronograph, shared by its tests, benches and examples (a dev-only
//! crate, never a dependency of the server): a real server for tests (a temporary SQLite file,
//! or a new database on the PostgreSQL server that `CHRONOGRAPH_TEST_POSTGRES` names,
//! a bundle imported through the store, teams with tokens, the HTTP server on port 0, and a
//! reqwest client), the `chronograph` binary run on a temporary folder, the mixed load of
//! docs/benchmarks.md (`load`) and the scoring workload (`workload`).

// No function of the product over 80 lines (clippy.toml; issue 30): `-D warnings` in CI makes
// this an error. Tests are exempt: a test reads best as one story.
#![cfg_attr(not(test), warn(clippy::too_many_lines))]

pub mod load;
pub mod workload;

mod postgres;
mod process;
mod server;
pub use postgres::{
    POSTGRES_ENV, connect_pool, new_postgres_database, postgres_or_skip, test_location,
    test_postgres,
};
pub use process::{
    authorized, command, command_on, read_until_closed, spawn_server, start_server,
    start_server_with_grpc,
};
use serde_json::{Value, json};
pub use server::TestServer;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The root of the `chronograph` package: the workspace root, two folders above this crate.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A conformance case's folder in `tests/conformance/`.
pub fn conformance(case: &str) -> PathBuf {
    root().join("tests/conformance").join(case)
}

/// The `chronograph` binary that cargo built beside the running test, bench or example
/// (`target/<profile>/chronograph`; test executables run from `target/<profile>/deps`, examples
/// from `target/<profile>/examples`). `CHRONOGRAPH_BIN` overrides it.
pub fn binary() -> PathBuf {
    if let Some(path) = std::env::var_os("CHRONOGRAPH_BIN") {
        return PathBuf::from(path);
    }
    let exe = std::env::current_exe().expect("the running executable's path");
    let profile = exe
        .parent()
        .and_then(Path::parent)
        .expect("a test executable inside target/<profile>/deps");
    profile.join(format!("chronograph{}", std::env::consts::EXE_SUFFIX))
}

/// The records of a JSON Lines file.
pub fn read_jsonl(path: &Path) -> Vec<Value> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// A submission body for a conformance case's predictions of a split.
pub fn submission_body(case: &str, split: &str, public: bool, model: &str) -> Value {
    let dir = conformance(case);
    let file = match split {
        "eval" => "predictions.jsonl".to_string(),
        other => format!("predictions-{other}.jsonl"),
    };
    let coord_mode =
        std::fs::read_to_string(dir.join("coord_mode")).unwrap_or_else(|_| "norm01".into());
    json!({
        "split": split,
        "model": {"name": model, "params": "9B", "kind": "open"},
        "coord_mode": coord_mode.trim(),
        "public": public,
        "predictions": read_jsonl(&dir.join(file)),
    })
}

/// The score part of a per-item record (docs/data.md § Per-item records): the record without
/// the fields it adds to the shared contract's score, for comparing with the conformance vectors.
pub fn score_of(record: &Value) -> Value {
    let mut score = record.clone();
    if let Some(fields) = score.as_object_mut() {
        for k in [
            "setting",
            "category",
            "template",
            "domain",
            "horizon",
            "missing",
            "reference_answer",
            "extracted",
            "reason",
        ] {
            fields.remove(k);
        }
    }
    score
}

/// Compares numbers to 1e-9 and everything else exactly, key by key; returns the differences.
pub fn differences(path: &str, expected: &Value, actual: &Value) -> Vec<String> {
    let mut out = Vec::new();
    match (expected, actual) {
        (Value::Number(e), Value::Number(a)) => {
            if (e.as_f64().unwrap() - a.as_f64().unwrap()).abs() > 1e-9 {
                out.push(format!("{path}: {e} != {a}"));
            }
        }
        (Value::Object(e), Value::Object(a)) => {
            for (k, v) in e {
                match a.get(k) {
                    Some(av) => out.extend(differences(&format!("{path}.{k}"), v, av)),
                    None => out.push(format!("{path}.{k} missing")),
                }
            }
            for k in a.keys().filter(|k| !e.contains_key(*k)) {
                out.push(format!("{path}.{k} unexpected"));
            }
        }
        (e, a) if e == a => {}
        (e, a) => out.push(format!("{path}: {e} != {a}")),
    }
    out
}

/// The demo bundle (6,449 frames, thousands of items), written into `dir/demo` by the binary.
pub fn demo_bundle(dir: &Path) -> PathBuf {
    let out = dir.join("demo");
    let done = command(dir)
        .args(["demo", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        done.status.success(),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    out
}

/// Imports a conformance case's bundle and creates teams with the binary; returns their tokens.
pub fn import_with_teams(dir: &Path, case: &str, teams: usize) -> Vec<String> {
    import_with_teams_using(|| command(dir), case, teams)
}

/// `import_with_teams` with the binary as `command` prepares it (`command_on`, …).
pub fn import_with_teams_using(
    command: impl Fn() -> Command,
    case: &str,
    teams: usize,
) -> Vec<String> {
    let out = command()
        .arg("import")
        .arg("--allow-shared-scenes")
        .arg(conformance(case).join("bundle"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    (0..teams)
        .map(|t| {
            let out = command()
                .args(["team", "create", &format!("team-{t}")])
                .output()
                .unwrap();
            assert!(out.status.success());
            String::from_utf8(out.stdout).unwrap().trim().to_string()
        })
        .collect()
}
