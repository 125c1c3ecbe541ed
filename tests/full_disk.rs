//! Commands on a real full disk: a small tmpfs mounted for the test (Linux, as root, which
//! `.ci/test` is in CI; elsewhere the test says it is skipped). A command that could not store
//! what it was asked to says `storage full`, exits 1, and leaves what was stored as it was: a
//! `team create` whose commit failed once printed a token for a team that was never stored.

use chronograph_testkit::{command, conformance};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Output;

/// A tmpfs of `kib` KiB at `dir`, unmounted when dropped; `None` where it cannot be mounted.
struct Tmpfs(PathBuf);

impl Tmpfs {
    fn mount(dir: &Path, kib: u64) -> Option<Tmpfs> {
        std::fs::create_dir_all(dir).unwrap();
        let done = std::process::Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={kib}k"), "tmpfs"])
            .arg(dir)
            .output()
            .ok()?;
        done.status.success().then(|| Tmpfs(dir.to_path_buf()))
    }

    /// Fills the file system, then frees `kib` KiB of it.
    fn leave_free(&self, kib: u64) {
        let filler = self.0.join("filler");
        let mut file = std::fs::File::create(&filler).unwrap();
        let block = vec![0u8; 4096];
        while file.write_all(&block).is_ok() {}
        let _ = file.flush();
        let size = std::fs::metadata(&filler).unwrap().len();
        file.set_len(size.saturating_sub(kib * 1024)).unwrap();
    }

    fn free_all(&self) {
        let _ = std::fs::remove_file(self.0.join("filler"));
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = std::process::Command::new("umount").arg(&self.0).output();
    }
}

fn mounted(dir: &Path, kib: u64, test: &str) -> Option<Tmpfs> {
    let fs = Tmpfs::mount(dir, kib);
    if fs.is_none() {
        assert!(
            std::env::var_os("CI").is_none(),
            "{test}: cannot mount a tmpfs, which CI (as root) must"
        );
        eprintln!("{test}: skipped, a tmpfs cannot be mounted here (it needs root)");
    }
    fs
}

/// The names of the entries of `dir`.
fn names_in(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect()
}

fn text(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn on(db: &Path, args: &[&str]) -> Output {
    command(db.parent().unwrap())
        .env("CHRONOGRAPH__DATABASE__PATH", db)
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn a_team_made_on_a_full_disk_is_refused_not_given_a_token() {
    let dir = tempfile::tempdir().unwrap();
    let Some(fs) = mounted(&dir.path().join("fs"), 4096, "team on a full disk") else {
        return;
    };
    let db = fs.0.join("cg.db");
    let bundle = conformance("case-101").join("bundle");
    let out = on(
        &db,
        &["import", "--allow-shared-scenes", bundle.to_str().unwrap()],
    );
    assert!(out.status.success(), "{}", text(&out));
    // How many KiB a commit of a new team needs depends on the WAL and the pages SQLite touches,
    // so the test does not guess one figure: it tries a range of free space, from too little to
    // open the database to enough, and holds the rule at each: a token is printed exactly when
    // the team was stored, and a refusal says `storage full`. (One fixed 40 KiB was enough to
    // commit on one run and too little on another.)
    let mut refused = 0;
    for free in [0, 4, 8, 12, 16, 24, 32, 40, 48, 64, 96, 128] {
        let name = format!("late-{free}");
        fs.leave_free(free);
        let out = on(&db, &["team", "create", &name]);
        fs.free_all();
        let list = on(&db, &["team", "list"]);
        assert!(list.status.success(), "{}", text(&list));
        let stored = String::from_utf8_lossy(&list.stdout).contains(&name);
        let printed = !out.stdout.is_empty();
        assert_eq!(
            printed,
            stored,
            "{free} KiB free: a token printed ({printed}) for a team stored ({stored}): {}",
            text(&out)
        );
        if out.status.success() {
            assert!(stored, "{free} KiB free: exit 0 without the team stored");
        } else {
            refused += 1;
            assert_eq!(
                out.status.code(),
                Some(1),
                "{free} KiB free: {}",
                text(&out)
            );
            assert!(
                text(&out).contains("storage full"),
                "{free} KiB free: {}",
                text(&out)
            );
        }
    }
    assert!(refused > 0, "no amount of free space refused the team");
    // With room, the same command works.
    assert!(on(&db, &["team", "create", "late"]).status.success());
}

#[test]
fn a_backup_to_a_full_disk_leaves_nothing_and_the_retry_works() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("cg.db");
    let bundle = conformance("case-101").join("bundle");
    let out = on(
        &db,
        &["import", "--allow-shared-scenes", bundle.to_str().unwrap()],
    );
    assert!(out.status.success(), "{}", text(&out));
    let Some(fs) = mounted(&dir.path().join("fs"), 4096, "backup on a full disk") else {
        return;
    };
    fs.leave_free(200);
    let copy = fs.0.join("b.db");
    let out = on(&db, &["backup", "--out", copy.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    assert!(text(&out).contains("storage full"), "{}", text(&out));
    let left: Vec<_> = names_in(&fs.0)
        .into_iter()
        .filter(|n| n != "filler")
        .collect();
    assert!(left.is_empty(), "left on the full disk: {left:?}");
    fs.free_all();
    let out = on(&db, &["backup", "--out", copy.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out));
}

#[test]
fn an_import_onto_a_full_media_disk_stores_nothing_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let demo = dir.path().join("demo");
    let out = command(dir.path())
        .args(["demo", "--out", demo.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out));
    let Some(_fs) = mounted(
        &dir.path().join("media"),
        2048,
        "import on a full media disk",
    ) else {
        return;
    };
    let db = dir.path().join("cg.db");
    let out = on(&db, &["import", demo.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    assert!(
        text(&out).contains("storage full: no space left under the media root"),
        "{}",
        text(&out)
    );
    assert!(
        text(&out).contains("nothing was imported"),
        "{}",
        text(&out)
    );
    let out = on(&db, &["benchmark", "list"]);
    assert!(
        !String::from_utf8_lossy(&out.stdout).contains("chronograph-demo"),
        "{out:?}"
    );
}

#[test]
fn per_item_scores_on_a_full_disk_leave_the_old_file_as_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let Some(fs) = mounted(
        &dir.path().join("fs"),
        1024,
        "per-item scores on a full disk",
    ) else {
        return;
    };
    let case = conformance("case-101");
    let old = fs.0.join("old.jsonl");
    std::fs::write(&old, "the scores of an earlier run\n").unwrap();
    fs.leave_free(8);
    for (out, before) in [
        (&old, Some("the scores of an earlier run\n")),
        (&fs.0.join("new.jsonl"), None),
    ] {
        let done = command(dir.path())
            .args(["score", "--bundle"])
            .arg(case.join("bundle"))
            .arg("--predictions")
            .arg(case.join("predictions.jsonl"))
            .args(["--split", "eval", "--per-item"])
            .arg(out)
            .output()
            .unwrap();
        assert_eq!(done.status.code(), Some(1), "{}", text(&done));
        assert!(text(&done).contains("cannot write"), "{}", text(&done));
        assert_eq!(std::fs::read_to_string(out).ok().as_deref(), before);
    }
    let left = names_in(&fs.0);
    assert_eq!(left.len(), 2, "{left:?}");
}

#[test]
fn a_reward_token_rotated_on_a_full_disk_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let Some(fs) = mounted(
        &dir.path().join("fs"),
        4096,
        "token rotation on a full disk",
    ) else {
        return;
    };
    let db = fs.0.join("cg.db");
    assert!(on(&db, &["team", "create", "alpha"]).status.success());
    let first = on(&db, &["token", "create", "alpha", "--scope", "reward"]);
    assert!(first.status.success(), "{}", text(&first));
    let tokens = || {
        let out = std::process::Command::new("python3")
            .args([
                "-c",
                "import sqlite3, sys; print(sqlite3.connect(sys.argv[1]).execute(\
                 'SELECT group_concat(pk) FROM team_tokens').fetchone()[0])",
            ])
            .arg(&db)
            .output()
            .unwrap();
        String::from_utf8_lossy(&out.stdout).trim().to_string()
    };
    let before = tokens();
    // The new token and the revocation of the old one are one transaction: once the new one
    // was stored while the command said nothing was.
    let mut refused = 0;
    for kib in [16, 24, 32, 40, 48] {
        fs.leave_free(kib);
        let out = on(&db, &["token", "rotate", "alpha", "--scope", "reward"]);
        fs.free_all();
        if out.status.success() {
            break;
        }
        refused += 1;
        assert!(out.stdout.is_empty(), "a token was printed: {out:?}");
        assert_eq!(tokens(), before, "kept after a refusal at {kib} KiB free");
    }
    assert!(refused > 0, "no rotation was refused");
    let out = on(&db, &["token", "rotate", "alpha", "--scope", "reward"]);
    assert!(out.status.success(), "{}", text(&out));
}
