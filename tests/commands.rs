//! The commands around the server, run as a user runs them: `import` (all or nothing, every
//! error with file:line, the last line naming id and version, a second import refused),
//! `team create|list`, `token rotate|create`, `benchmark list|promote`, `leaderboard` in every format, `rescore` after a
//! parameter change; and that a running server sees what they did without a restart.

use chronograph_testkit as common;

use common::{command, conformance, start_server, submission_body};
use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};

fn chronograph(dir: &Path, args: &[&str]) -> Output {
    command(dir).args(args).output().unwrap()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn import_is_all_or_nothing_and_names_every_error() {
    let dir = tempfile::tempdir().unwrap();
    let bad = conformance("invalid/CH10-index-from-1/bundle");
    let out = chronograph(
        dir.path(),
        &["import", "--allow-shared-scenes", bad.to_str().unwrap()],
    );
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(
        err.contains(
            "items.jsonl:1: reference.trace.states[0].index: is 1, but must equal its position 0"
        ),
        "{err}"
    );
    assert!(
        err.contains("items.jsonl:1: reference.trace.states[1].index"),
        "every error is listed: {err}"
    );

    let good = conformance("case-101/bundle");
    let out = chronograph(
        dir.path(),
        &["import", "--allow-shared-scenes", good.to_str().unwrap()],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(
        text(&out.stdout).lines().last(),
        Some("imported cgtest 1.0")
    );
    let out = chronograph(
        dir.path(),
        &["import", "--allow-shared-scenes", good.to_str().unwrap()],
    );
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("imported already"));
}

#[test]
fn import_refuses_a_bundle_whose_splits_share_a_household() {
    // case-101 puts `scene-1` into sft and eval: the paper partitions the splits by household.
    let dir = tempfile::tempdir().unwrap();
    let case = conformance("case-101/bundle");
    let out = chronograph(dir.path(), &["import", case.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    let err = text(&out.stderr);
    assert!(
        err.contains("samples.jsonl: scene: scene `scene-1` has samples in sft (`"),
        "{err}"
    );
    assert!(err.contains("--allow-shared-scenes"), "{err}");
    // One error per scene, each naming its samples, and nothing left behind: no database.
    let samples = common::read_jsonl(&case.join("samples.jsonl"));
    let mut splits = std::collections::BTreeMap::<&str, std::collections::BTreeSet<&str>>::new();
    for s in &samples {
        splits
            .entry(s["scene"].as_str().unwrap())
            .or_default()
            .insert(s["split"].as_str().unwrap());
    }
    let shared = splits.values().filter(|s| s.len() > 1).count();
    assert_eq!(err.matches("scene: scene `").count(), shared, "{err}");
    assert!(
        !dir.path().join("cg.db").exists(),
        "a refused import made a database"
    );

    // The same bundle as a Hugging Face dataset: the error names where its samples are.
    let hf = dir.path().join("hf");
    let out = chronograph(
        dir.path(),
        &[
            "export",
            "--bundle",
            case.to_str().unwrap(),
            "--format",
            "hf",
            "--eval-truth",
            "--out",
            hf.to_str().unwrap(),
        ],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let out = chronograph(dir.path(), &["import", hf.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("data/samples/: scene: scene `scene-1` has samples in sft"),
        "{}",
        text(&out.stderr)
    );
    assert!(!dir.path().join("cg.db").exists());

    // With the flag it imports, and says how many scenes are shared.
    let out = chronograph(
        dir.path(),
        &["import", "--allow-shared-scenes", case.to_str().unwrap()],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        text(&out.stderr).contains(&format!(
            "note: {shared} scenes have samples in more than one split"
        )),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn every_invalid_bundle_case_is_refused_by_import() {
    let dir = tempfile::tempdir().unwrap();
    let mut refused = 0;
    for case in std::fs::read_dir(conformance("invalid")).unwrap().flatten() {
        let bundle = case.path().join("bundle");
        if !bundle.is_dir() {
            continue;
        }
        // Cases whose bundle is fine (the error is in the predictions) import; the others not.
        let scored = Command::new(env!("CARGO_BIN_EXE_chronograph"))
            .args([
                "score",
                "--bundle",
                bundle.to_str().unwrap(),
                "--predictions",
                "/dev/null",
            ])
            .output()
            .unwrap();
        let bundle_is_bad = text(&scored.stderr).contains("the bundle is invalid");
        let out = chronograph(
            dir.path(),
            &["import", "--allow-shared-scenes", bundle.to_str().unwrap()],
        );
        if bundle_is_bad {
            assert_eq!(
                out.status.code(),
                Some(2),
                "{}: {}",
                case.path().display(),
                text(&out.stderr)
            );
            refused += 1;
        }
    }
    assert!(refused >= 20, "{refused}");
}

#[test]
fn teams_tokens_and_a_running_server_that_sees_them() {
    let dir = tempfile::tempdir().unwrap();
    let (mut child, base) = start_server(dir.path());
    let rt = tokio::runtime::Runtime::new().unwrap();
    let client = reqwest::Client::new();
    let get = |path: &str| {
        let r = rt
            .block_on(client.get(format!("{base}{path}")).send())
            .unwrap();
        (
            r.status().as_u16(),
            rt.block_on(r.json::<Value>()).unwrap_or(Value::Null),
        )
    };

    // Imported while the server runs: fetched at once.
    assert_eq!(get("/api/v1/benchmarks/cgtest/items").0, 404);
    let out = chronograph(
        dir.path(),
        &[
            "import",
            "--allow-shared-scenes",
            conformance("case-101/bundle").to_str().unwrap(),
        ],
    );
    assert!(out.status.success());
    assert_eq!(get("/api/v1/benchmarks/cgtest/items").0, 200);

    // A team created from the command line submits at once; its token is stdout alone.
    let out = chronograph(dir.path(), &["team", "create", "vision-lab"]);
    assert!(out.status.success());
    let token = text(&out.stdout).trim().to_string();
    assert!(token.starts_with("cgt_") && !token.contains(char::is_whitespace));
    let duplicate = chronograph(dir.path(), &["team", "create", "vision-lab"]);
    assert_eq!(duplicate.status.code(), Some(1));
    let body = submission_body("case-101", "eval", true, "cli model");
    let post = |token: &str| {
        let r = rt
            .block_on(
                client
                    .post(format!("{base}/api/v1/benchmarks/cgtest/submissions"))
                    .bearer_auth(token)
                    .json(&body)
                    .send(),
            )
            .unwrap();
        r.status().as_u16()
    };
    assert_eq!(post(&token), 201);
    let listed = text(&chronograph(dir.path(), &["team", "list"]).stdout);
    assert!(listed.contains("vision-lab"));

    // A rotated token replaces the old one at once.
    let out = chronograph(dir.path(), &["token", "rotate", "vision-lab"]);
    let new_token = text(&out.stdout).trim().to_string();
    assert_ne!(new_token, token);
    assert_eq!(post(&token), 401);
    assert_eq!(post(&new_token), 201);
    assert_eq!(
        chronograph(dir.path(), &["token", "rotate", "nobody"])
            .status
            .code(),
        Some(1)
    );

    // Reward tokens: printed alone, refused for submissions, rotated apart from the team's own.
    let reward = |args: &[&str]| {
        let out = chronograph(dir.path(), args);
        assert!(out.status.success(), "{}", text(&out.stderr));
        text(&out.stdout).trim().to_string()
    };
    let first = reward(&["token", "create", "vision-lab", "--scope", "reward"]);
    assert!(first.starts_with("cgt_") && first != new_token);
    assert_eq!(post(&first), 403);
    let second = reward(&["token", "rotate", "vision-lab", "--scope", "reward"]);
    assert_eq!(post(&first), 401, "a rotated reward token stops working");
    assert_eq!(post(&second), 403);
    assert_eq!(post(&new_token), 201, "the team's own token is untouched");
    for (args, code) in [
        (&["token", "create", "nobody", "--scope", "reward"][..], 1),
        (&["token", "create", "vision-lab", "--scope", "full"][..], 2),
        (&["token", "create", "vision-lab"][..], 2),
    ] {
        assert_eq!(
            chronograph(dir.path(), args).status.code(),
            Some(code),
            "{args:?}"
        );
    }

    // Versions: listed with the current one marked; promoting an unknown one fails, naming it.
    let listed = text(&chronograph(dir.path(), &["benchmark", "list"]).stdout);
    assert!(
        listed.contains("cgtest") && listed.contains("yes"),
        "{listed}"
    );
    let out = chronograph(dir.path(), &["benchmark", "promote", "cgtest", "9.9"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("9.9"), "{}", text(&out.stderr));
    let out = chronograph(dir.path(), &["benchmark", "promote", "cgtest", "1.0"]);
    assert!(out.status.success());
    assert_eq!(text(&out.stdout).trim(), "cgtest 1.0");

    // The leaderboard in every format.
    let table = text(&chronograph(dir.path(), &["leaderboard"]).stdout);
    assert!(
        table.contains("1. cli model") && table.contains("Overall"),
        "{table}"
    );
    for (format, needle) in [
        ("csv", "rank,submission"),
        ("md", "| # | Model |"),
        ("latex", "\\toprule"),
    ] {
        let out = text(&chronograph(dir.path(), &["leaderboard", "--format", format]).stdout);
        assert!(out.contains(needle), "{format}: {out}");
    }
    child.kill().unwrap();
    child.wait().unwrap();
}

#[test]
fn rescore_recomputes_every_submission_with_the_parameters_in_force() {
    let dir = tempfile::tempdir().unwrap();
    assert!(
        chronograph(
            dir.path(),
            &[
                "import",
                "--allow-shared-scenes",
                conformance("case-101/bundle").to_str().unwrap()
            ]
        )
        .status
        .success()
    );
    let token = text(&chronograph(dir.path(), &["team", "create", "t"]).stdout)
        .trim()
        .to_string();
    let (mut child, base) = start_server(dir.path());
    let rt = tokio::runtime::Runtime::new().unwrap();
    let client = reqwest::Client::new();
    let r = rt
        .block_on(
            client
                .post(format!("{base}/api/v1/benchmarks/cgtest/submissions"))
                .bearer_auth(&token)
                .json(&submission_body("case-101", "eval", true, "m"))
                .send(),
        )
        .unwrap();
    assert_eq!(r.status(), 201);
    let first: Value = rt.block_on(r.json()).unwrap();
    child.kill().unwrap();
    child.wait().unwrap();

    let out = command(dir.path())
        .env("CHRONOGRAPH__METRICS__ALPHA_2D", "2.0")
        .arg("rescore")
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("rescored 1 submissions"));
    let board = command(dir.path())
        .env("CHRONOGRAPH__METRICS__ALPHA_2D", "2.0")
        .args(["leaderboard", "--format", "csv"])
        .output()
        .unwrap();
    let csv = text(&board.stdout);
    assert!(
        csv.lines().count() == 2,
        "the rescored submission is ranked under the new fingerprint: {csv}"
    );
    let old_grounding = first["row"]["cells"]["static.grounding"].as_f64().unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let values: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    let at = header
        .iter()
        .position(|h| *h == "static.grounding")
        .unwrap();
    let new_grounding: f64 = values[at].parse().unwrap();
    assert!(
        new_grounding > old_grounding,
        "a smaller alpha scores grounding higher: {old_grounding} -> {new_grounding}"
    );
    // Under the old parameters the rescored submission is not ranked (another fingerprint).
    let old = text(&chronograph(dir.path(), &["leaderboard", "--format", "csv"]).stdout);
    assert_eq!(old.lines().count(), 1, "{old}");
}

#[test]
fn a_config_file_named_but_not_there_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    // A typo in --config used to serve the built-in defaults (another database) in silence.
    let out = chronograph(dir.path(), &["--config", "confg.toml", "team", "list"]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    let err = text(&out.stderr);
    assert!(err.contains("confg.toml is not a file"), "{err}");
    assert!(
        !dir.path().join("cg.db").exists(),
        "nothing was created: {err}"
    );
    // Without --config, and no config.toml in the folder, the defaults serve. A team made on a
    // database that was not there says so, and names the database.
    let out = chronograph(dir.path(), &["team", "create", "lab"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let err = text(&out.stderr);
    let db = dir.path().join("cg.db");
    assert!(
        err.contains(&format!("created in {}", db.display())),
        "{err}"
    );
    assert!(err.contains("did not exist and was made now"), "{err}");
    let out = chronograph(dir.path(), &["team", "create", "lab-2"]);
    assert!(
        !text(&out.stderr).contains("did not exist"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn a_file_that_is_no_database_is_said_in_sqlites_words() {
    // It used to be retried by the pool until it gave up, 30 s later, with "pool timed out
    // while waiting for an open connection", on every command and at `serve`.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("cg.db"), "not a database, only text\n").unwrap();
    for args in [&["team", "list"][..], &["benchmark", "list"], &["serve"]] {
        let out = chronograph(dir.path(), args);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains("file is not a database"), "{args:?}: {err}");
        assert!(err.contains("cg.db"), "{args:?}: {err}");
    }
    assert_eq!(
        std::fs::read_to_string(dir.path().join("cg.db")).unwrap(),
        "not a database, only text\n",
        "the file was changed"
    );
    // SQLite's "unable to open database file" (14) is told where to look.
    let out = command(dir.path())
        .env(
            "CHRONOGRAPH__DATABASE__PATH",
            dir.path().join("nowhere/cg.db"),
        )
        .args(["team", "list"])
        .output()
        .unwrap();
    let err = text(&out.stderr);
    assert!(err.contains("nowhere does not exist"), "{err}");
}

#[test]
fn a_config_toml_in_a_parent_folder_is_not_read() {
    // figment's `Toml::file` looks in every parent folder: a parent's config.toml, whose paths
    // are relative to itself, was read by a command run in a subfolder.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("config.toml"),
        "[log]\nformat = \"from-the-parent\"\n",
    )
    .unwrap();
    let below = dir.path().join("below");
    std::fs::create_dir(&below).unwrap();
    let out = chronograph(&below, &["team", "list"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    // In its own folder it is read (and refused, naming the key).
    let out = chronograph(dir.path(), &["team", "list"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("log.format"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn serve_warns_when_the_media_root_lacks_the_imported_media() {
    use std::io::BufRead;
    let dir = tempfile::tempdir().unwrap();
    let demo = dir.path().join("demo");
    for args in [
        &["demo", "--out", demo.to_str().unwrap()][..],
        &["import", demo.to_str().unwrap()],
    ] {
        let out = chronograph(dir.path(), args);
        assert!(out.status.success(), "{}", text(&out.stderr));
    }
    std::fs::rename(dir.path().join("media"), dir.path().join("elsewhere")).unwrap();
    let mut child = command(dir.path())
        .arg("serve")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let err = std::io::BufReader::new(child.stderr.take().unwrap());
    let lines: Vec<String> = err
        .lines()
        .map_while(Result::ok)
        .take(50)
        .take_while(|l| !l.starts_with("ready:"))
        .collect();
    child.kill().unwrap();
    child.wait().unwrap();
    let warning = lines
        .iter()
        .find(|l| l.starts_with("warning: the media root"))
        .unwrap_or_else(|| panic!("no warning in {lines:?}"));
    assert!(warning.contains("chronograph-demo@"), "{warning}");
}

#[test]
fn serve_says_when_it_is_ready_where_to_go_and_what_to_do_next() {
    use std::io::BufRead;
    let dir = tempfile::tempdir().unwrap();
    common::import_with_teams(dir.path(), "case-101", 0);
    let mut child = command(dir.path())
        .arg("serve")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut out = std::io::BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    out.read_line(&mut line).unwrap();
    let http = line
        .trim()
        .strip_prefix("listening on ")
        .unwrap()
        .to_string();
    let err = std::io::BufReader::new(child.stderr.take().unwrap());
    let ready = err
        .lines()
        .map_while(Result::ok)
        .take(50)
        .find(|l| l.starts_with("ready:"));
    child.kill().unwrap();
    child.wait().unwrap();
    let ready = ready.expect("a `ready:` line on standard error");
    assert!(ready.contains(&format!("{http}/")), "{ready}");
    assert!(ready.contains("chronograph team create"), "{ready}");
}

#[test]
fn per_item_scores_to_standard_output_keep_what_it_held() {
    // `--per-item /dev/stdout >> log` once reopened the file with truncation, and `> log`
    // wrote the records at offset 0 under the table printed after them.
    let dir = tempfile::tempdir().unwrap();
    let case = conformance("case-101");
    let log = dir.path().join("log");
    std::fs::write(&log, "PRIOR LINE\n").unwrap();
    let out = std::fs::OpenOptions::new().append(true).open(&log).unwrap();
    let status = command(dir.path())
        .args(["score", "--bundle"])
        .arg(case.join("bundle"))
        .arg("--predictions")
        .arg(case.join("predictions.jsonl"))
        .args(["--split", "eval", "--per-item", "/dev/stdout"])
        .stdout(out)
        .status()
        .unwrap();
    assert!(status.success());
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(
        text.starts_with("PRIOR LINE\n{\"item\""),
        "{}",
        &text[..200]
    );
    let expected = common::read_jsonl(&case.join("expected.jsonl")).len();
    let records = text.lines().filter(|l| l.starts_with("{\"item\"")).count();
    assert_eq!(records, expected);
    assert!(
        text.lines()
            .last()
            .unwrap()
            .trim_start()
            .starts_with("evidence"),
        "{text}"
    );
}
