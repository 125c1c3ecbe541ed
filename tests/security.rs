//! Hardening (docs/security.md), class by class, as an attacker or a careless operator would try
//! it. Data loss: two imports of one bundle at once, an import killed with -9, an import beside
//! a busy server, a bundle whose media is a link to somewhere else; none may lose or leak a file.

mod common;

use common::{command, conformance, import_with_teams, start_server};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Output;

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// The demo bundle (6,449 frames: copying them takes long enough to overlap) written into `dir`.
fn demo_bundle(dir: &Path) -> PathBuf {
    let out = dir.join("demo");
    let done = command(dir)
        .args(["demo", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(done.status.success(), "{}", text(&done.stderr));
    out
}

/// Every media file the database names, and whether it is on disk.
fn media_on_disk(dir: &Path) -> (usize, usize) {
    let out = std::process::Command::new("python3")
        .arg("-c")
        .arg(
            "import sqlite3,sys; print('\\n'.join(r[0] for r in \
             sqlite3.connect(sys.argv[1]).execute('SELECT stored_as FROM media')))",
        )
        .arg(dir.join("cg.db"))
        .output()
        .unwrap();
    let names: Vec<String> = text(&out.stdout)
        .lines()
        .filter(|l| !l.is_empty())
        .map(str::to_string)
        .collect();
    let present = names
        .iter()
        .filter(|n| dir.join("media").join(n).is_file())
        .count();
    (names.len(), present)
}

/// Every file under the media root that is not a lock file.
fn files_under(root: &Path) -> usize {
    let mut n = 0;
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let t = e.file_type().unwrap();
            if t.is_dir() {
                stack.push(e.path());
            } else {
                n += 1;
            }
        }
    }
    n
}

#[test]
fn two_imports_of_one_bundle_at_once_lose_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let bundle = demo_bundle(dir.path());
    let spawn = || {
        command(dir.path())
            .arg("import")
            .arg(&bundle)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (spawn(), spawn());
    let outputs: Vec<Output> = [a, b]
        .into_iter()
        .map(|c| c.wait_with_output().unwrap())
        .collect();
    let won = outputs.iter().filter(|o| o.status.success()).count();
    assert_eq!(won, 1, "exactly one import stores the version");
    let lost = outputs.iter().find(|o| !o.status.success()).unwrap();
    let message = text(&lost.stderr);
    assert_eq!(lost.status.code(), Some(1), "{message}");
    assert!(message.contains("imported already"), "{message}");
    assert!(!message.contains("locked"), "{message}");
    let (named, present) = media_on_disk(dir.path());
    assert_eq!(named, 6449);
    assert_eq!(
        present, named,
        "the loser removed none of the winner's files"
    );
    assert_eq!(
        files_under(&dir.path().join("media")),
        named,
        "the loser left none of its own copies behind"
    );
}

#[test]
fn an_import_killed_with_minus_9_leaves_nothing_the_next_start_keeps() {
    let dir = tempfile::tempdir().unwrap();
    let bundle = demo_bundle(dir.path());
    // Something imported first, which the sweep must leave alone.
    import_with_teams(dir.path(), "case-101", 0);
    let mut child = command(dir.path())
        .arg("import")
        .arg(&bundle)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let media = dir.path().join("media");
    // Kill it while it copies: once some frames are on disk.
    let started = std::time::Instant::now();
    while files_under(&media) < 200 {
        assert!(
            started.elapsed().as_secs() < 120,
            "the import copied nothing"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(
        files_under(&media) > 0,
        "the killed import left its copies (for now)"
    );
    // The next start sweeps what nothing refers to.
    let (mut server, base) = start_server(dir.path());
    let started = std::time::Instant::now();
    while files_under(&media) > 0 {
        assert!(
            started.elapsed().as_secs() < 30,
            "{} files left behind",
            files_under(&media)
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let status = reqwest::blocking_get(&format!("{base}/api/v1/benchmarks/cgtest/items"));
    assert_eq!(status, 200, "what was imported before is still served");
    server.kill().unwrap();
    server.wait().unwrap();
    // And the bundle imports cleanly afterwards.
    let out = command(dir.path())
        .arg("import")
        .arg(&bundle)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out.stderr));
    let (named, present) = media_on_disk(dir.path());
    assert_eq!((named, present), (6449, 6449));
}

#[test]
fn an_import_beside_a_busy_server_waits_its_turn() {
    let dir = tempfile::tempdir().unwrap();
    let tokens = import_with_teams(dir.path(), "case-101", 2);
    let (mut server, base) = start_server(dir.path());
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let writers: Vec<_> = tokens
        .iter()
        .map(|token| {
            let (base, token, stop) = (base.clone(), token.clone(), stop.clone());
            std::thread::spawn(move || {
                let body = common::submission_body("case-101", "sft", false, "busy");
                let client = reqwest::blocking_client();
                let mut stored = 0;
                while !stop.load(std::sync::atomic::Ordering::SeqCst) {
                    let status = reqwest::blocking_post(&client, &base, &token, &body);
                    assert_eq!(status, 201, "a submission failed beside the imports");
                    stored += 1;
                }
                stored
            })
        })
        .collect();
    let source = conformance("case-101").join("bundle");
    for k in 0..5 {
        let copy = dir.path().join(format!("v{k}"));
        std::fs::create_dir_all(&copy).unwrap();
        for f in ["samples.jsonl", "items.jsonl"] {
            std::fs::copy(source.join(f), copy.join(f)).unwrap();
        }
        let mut info: Value =
            serde_json::from_str(&std::fs::read_to_string(source.join("benchmark.json")).unwrap())
                .unwrap();
        info["version"] = Value::String(format!("2.{k}"));
        std::fs::write(copy.join("benchmark.json"), info.to_string()).unwrap();
        let out = command(dir.path())
            .arg("import")
            .arg(&copy)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "import {k} beside the busy server: {}",
            text(&out.stderr)
        );
    }
    stop.store(true, std::sync::atomic::Ordering::SeqCst);
    let stored: usize = writers.into_iter().map(|w| w.join().unwrap()).sum();
    assert!(stored > 0, "the server took submissions meanwhile");
    server.kill().unwrap();
    server.wait().unwrap();
}

#[cfg(unix)]
#[test]
fn a_bundle_whose_media_is_a_link_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let secret = dir.path().join("elsewhere");
    std::fs::create_dir_all(secret.join("frames")).unwrap();
    std::fs::write(secret.join("frames/0001.png"), b"not yours").unwrap();
    let bundle = dir.path().join("linked");
    std::fs::create_dir_all(&bundle).unwrap();
    let source = conformance("case-101").join("bundle");
    for f in ["benchmark.json", "samples.jsonl", "items.jsonl"] {
        std::fs::copy(source.join(f), bundle.join(f)).unwrap();
    }
    std::os::unix::fs::symlink(&secret, bundle.join("media")).unwrap();
    let out = command(dir.path())
        .arg("import")
        .arg(&bundle)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    assert!(
        text(&out.stderr).contains("symbolic link"),
        "{}",
        text(&out.stderr)
    );
    assert_eq!(
        files_under(&dir.path().join("media")),
        0,
        "nothing was copied"
    );
}

/// Blocking HTTP for the threads above, on reqwest's async client and a small runtime.
mod reqwest {
    pub use ::reqwest::Client;

    fn runtime() -> tokio::runtime::Runtime {
        tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap()
    }

    pub fn blocking_client() -> (Client, tokio::runtime::Runtime) {
        (Client::new(), runtime())
    }

    pub fn blocking_get(url: &str) -> u16 {
        let rt = runtime();
        rt.block_on(async {
            Client::new()
                .get(url)
                .send()
                .await
                .unwrap()
                .status()
                .as_u16()
        })
    }

    pub fn blocking_post(
        client: &(Client, tokio::runtime::Runtime),
        base: &str,
        token: &str,
        body: &serde_json::Value,
    ) -> u16 {
        let (c, rt) = client;
        rt.block_on(async {
            c.post(format!("{base}/api/v1/benchmarks/cgtest/submissions"))
                .bearer_auth(token)
                .json(body)
                .send()
                .await
                .unwrap()
                .status()
                .as_u16()
        })
    }
}
