//! The demo benchmark: determinism, the paper's shape, import validation, the template engine's
//! distractor property, the baselines' scores, and a fresh `serve` that loads it all.

use chronograph_testkit as common;

use chronograph::demo::templates::{self, Body, TEMPLATES, View};
use chronograph::demo::{self, Baseline, DemoBundle, camera, world};
use chronograph::domain::{Category, Domain, Horizon, Item, Setting, Split, Target};
use chronograph::metrics::text::choice_key;
use proptest::prelude::*;
use rand::SeedableRng;
use rand::rngs::ChaCha8Rng;
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The default demo, generated once per test binary and written to a temporary folder.
fn shared() -> &'static (tempfile::TempDir, DemoBundle) {
    static BUNDLE: OnceLock<(tempfile::TempDir, DemoBundle)> = OnceLock::new();
    BUNDLE.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let bundle = demo::generate(demo::DEFAULT_SEED);
        demo::write(&bundle, &dir.path().join("bundle")).unwrap();
        (dir, bundle)
    })
}

fn bundle_dir() -> PathBuf {
    shared().0.path().join("bundle")
}

fn files(root: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(
                    p.strip_prefix(root).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    out
}

#[test]
fn the_same_seed_gives_a_byte_identical_bundle() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["a", "b"] {
        let out = common::command(dir.path())
            .args(["demo", "--seed", "7", "--out"])
            .arg(dir.path().join(name))
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(
            String::from_utf8_lossy(&out.stdout).trim(),
            format!(
                "wrote chronograph-demo 1.0-seed.7 to {}",
                dir.path().join(name).display()
            )
        );
    }
    let a = files(&dir.path().join("a"));
    let b = files(&dir.path().join("b"));
    assert!(a.len() > 6000, "{} files", a.len());
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    for (path, bytes) in &a {
        assert!(
            bytes == &b[path],
            "{} differs between two runs",
            path.display()
        );
    }
    // Another seed is another benchmark.
    let default = std::fs::read(bundle_dir().join("items.jsonl")).unwrap();
    assert_ne!(a[Path::new("items.jsonl")], default);
}

#[test]
fn the_bundle_passes_import_validation() {
    let dir = tempfile::tempdir().unwrap();
    let out = common::command(dir.path())
        .arg("import")
        .arg(bundle_dir())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(stdout.lines().last(), Some("imported chronograph-demo 1.0"));
    // No eval item lists a frame that is another eval item's outcome (docs/data.md § Outcome
    // frames): import, which finds them, warns of none.
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("outcome frame"), "{stderr}");
}

fn sample_splits(b: &DemoBundle) -> BTreeMap<&str, (Split, Domain, Horizon, &str)> {
    b.samples
        .iter()
        .map(|s| {
            (
                s.id.as_str(),
                (s.split, s.domain, s.horizon, s.scene.as_str()),
            )
        })
        .collect()
}

#[test]
fn the_eval_split_has_the_papers_counts_and_the_others_its_proportions() {
    let (_, b) = shared();
    let samples = sample_splits(b);
    let mut cells: BTreeMap<(Split, Setting, Category), usize> = BTreeMap::new();
    let mut per_split: BTreeMap<Split, usize> = BTreeMap::new();
    let mut horizons: BTreeSet<(Setting, Category, Horizon)> = BTreeSet::new();
    for item in &b.items {
        let (split, _, horizon, _) = samples[item.sample.as_str()];
        *cells
            .entry((split, item.setting, item.category))
            .or_default() += 1;
        *per_split.entry(split).or_default() += 1;
        if split == Split::Eval {
            horizons.insert((item.setting, item.category, horizon));
        }
    }
    for (setting, category, n) in demo::EVAL_CELLS {
        assert_eq!(
            cells[&(Split::Eval, setting, category)],
            n,
            "{setting}.{category}"
        );
    }
    assert_eq!(per_split[&Split::Eval], 1811);
    assert_eq!(per_split[&Split::Sft], 3018);
    assert_eq!(per_split[&Split::Rl], 10263);
    let total = b.items.len() as f64;
    for (split, share) in [(Split::Sft, 0.20), (Split::Rl, 0.68), (Split::Eval, 0.12)] {
        let got = per_split[&split] as f64 / total;
        assert!((got - share).abs() < 0.0005, "{split}: {got}");
    }
    // Every cell is asked at every horizon.
    assert_eq!(horizons.len(), 13 * 3, "{horizons:?}");
    // 202 eval samples, 129 human and 73 robot, each with at least one item.
    let eval: Vec<_> = b
        .samples
        .iter()
        .filter(|s| s.split == Split::Eval)
        .collect();
    assert_eq!(eval.len(), 202);
    assert_eq!(
        eval.iter().filter(|s| s.domain == Domain::Human).count(),
        129
    );
    let used: BTreeSet<&str> = b.items.iter().map(|i| i.sample.as_str()).collect();
    assert!(b.samples.iter().all(|s| used.contains(s.id.as_str())));
    // About 64% human overall.
    let human = b
        .samples
        .iter()
        .filter(|s| s.domain == Domain::Human)
        .count() as f64;
    assert!((human / b.samples.len() as f64 - 0.64).abs() < 0.01);
    // Households never cross splits.
    let mut homes: BTreeMap<&str, BTreeSet<Split>> = BTreeMap::new();
    for s in &b.samples {
        homes.entry(s.scene.as_str()).or_default().insert(s.split);
    }
    assert!(homes.values().all(|s| s.len() == 1));
    // At least 40 templates, every one of them used, all 13 cells covered.
    assert!(TEMPLATES.len() >= 40);
    let used_templates: BTreeSet<&str> = b.items.iter().map(|i| i.template.as_str()).collect();
    for t in TEMPLATES {
        assert!(
            used_templates.contains(t.id),
            "template {} is never used",
            t.id
        );
    }
    // Answers are spread evenly over the letters.
    let mut letters = [0usize; 4];
    for i in &b.items {
        if let Some(l) = i.answer {
            letters[l.position()] += 1;
        }
    }
    let mc: usize = letters.iter().sum();
    for n in letters {
        assert!((n as f64 / mc as f64 - 0.25).abs() < 0.02, "{letters:?}");
    }
}

#[test]
fn every_item_references_rendered_frames_and_the_view_its_setting_asks_for() {
    let (_, b) = shared();
    let media: BTreeMap<&str, &Vec<u8>> = b.media.iter().map(|(p, m)| (p.as_str(), m)).collect();
    let graphs: BTreeMap<&str, _> = b
        .samples
        .iter()
        .map(|s| (s.id.as_str(), s.graph.as_ref().unwrap()))
        .collect();
    for (item, p) in b.items.iter().zip(&b.provenance) {
        let paths: Vec<&String> = item
            .input
            .frames
            .iter()
            .chain(item.input.image.iter())
            .collect();
        assert!(!paths.is_empty(), "{}", item.id);
        for path in paths {
            let png = media.get(path.as_str()).unwrap_or_else(|| panic!("{path}"));
            assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        }
        let trace = item.reference.as_ref().unwrap().trace.as_ref().unwrap();
        let graph = graphs[item.sample.as_str()];
        let n = graph.states.len();
        match item.setting {
            // G_0:t, the frames up to t.
            Setting::Understanding => {
                assert_eq!(trace.states.len(), p.t + 1);
                assert_eq!(item.input.frames.len(), p.t + 1);
                assert_eq!(trace.states[p.t].nodes, graph.states[p.t].nodes);
            }
            // G_0:T, the frames up to now.
            Setting::History => {
                assert_eq!(trace.states.len(), n);
                assert_eq!(item.input.frames.len(), p.t + 1);
                assert!(item.input.goal.is_some());
            }
            // G_t:T, the image at t.
            Setting::Static => {
                assert_eq!(trace.states.len(), n - p.t);
                assert_eq!(trace.states[0].nodes, graph.states[p.t].nodes);
                assert_eq!(trace.states[0].index, 0);
                assert!(item.input.frames.is_empty() && item.input.goal.is_some());
            }
        }
    }
}

/// Re-derives an item's truth from the item alone (its reference trace and input), as a
/// reader of the bundle could, and checks the choices against it.
fn check_item(item: &Item, subject: &str) -> Result<(), String> {
    let trace = item
        .reference
        .as_ref()
        .and_then(|r| r.trace.as_ref())
        .ok_or("no trace")?;
    let view = View::of(trace, item.setting, item.input.frames.len());
    let template = templates::template(&item.template).ok_or("unknown template")?;
    let ask = (template.ask)(&view)
        .into_iter()
        .find(|a| a.subject == subject)
        .ok_or_else(|| format!("{}: the subject `{subject}` is not asked", item.id))?;
    if ask.question != item.question {
        return Err(format!("{}: another question", item.id));
    }
    match (&ask.body, &item.choices, item.answer, &item.target) {
        (Body::Choice { truths, .. }, Some(choices), Some(answer), None) => {
            check_choices(truths, choices, answer.position())
                .map_err(|e| format!("{}: {e}", item.id))
        }
        (Body::Ground(target), None, None, Some(t)) if target == t => Ok(()),
        _ => Err(format!("{}: the body does not match", item.id)),
    }
}

fn check_choices(truths: &[String], choices: &[String; 4], answer: usize) -> Result<(), String> {
    let keys: Vec<String> = choices.iter().map(|c| choice_key(c)).collect();
    let distinct: BTreeSet<&String> = keys.iter().collect();
    if distinct.len() != 4 || keys.iter().any(|k| k.is_empty()) {
        return Err(format!("choices alike: {choices:?}"));
    }
    let answerable: Vec<String> = templates::answerable(truths)
        .iter()
        .map(|t| choice_key(t))
        .collect();
    if !answerable.contains(&keys[answer]) {
        return Err(format!(
            "the answer `{}` is not true: {truths:?}",
            choices[answer]
        ));
    }
    let blocked = templates::blocked_keys(truths);
    for (k, key) in keys.iter().enumerate() {
        if k != answer && blocked.contains(key) {
            return Err(format!(
                "the distractor `{}` is also true: {truths:?}",
                choices[k]
            ));
        }
    }
    Ok(())
}

#[test]
fn every_item_of_the_bundle_is_true_under_its_graph_and_its_distractors_false() {
    let (_, b) = shared();
    let text = std::fs::read_to_string(bundle_dir().join("items.jsonl")).unwrap();
    for ((line, item), p) in text.lines().zip(&b.items).zip(&b.provenance) {
        // From the written line, not the generator's memory.
        let read: Item = serde_json::from_str(line).unwrap();
        assert_eq!(&read, item);
        check_item(&read, &p.subject).unwrap();
    }
}

fn grounding_holds(target: &Target, center: [f64; 3]) -> bool {
    match target {
        Target::Box2d { min, max } => (0..2).all(|k| min[k] <= center[k] && center[k] <= max[k]),
        Target::Box3d { min, max } => {
            let p = camera::unproject(center);
            (0..3).all(|k| min[k] <= p[k] && p[k] <= max[k])
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// For every template, on random households and episodes: the options a template offers
    /// as distractors are never equal to the answer and never also true under the graph, the
    /// answer is true, and a grounding box holds the centre of what it names. The truth is
    /// re-derived from the serialized reference trace.
    #[test]
    fn distractors_are_never_true(seed in any::<u64>(), robot in any::<bool>(), horizon in 0usize..3) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let domain = if robot { Domain::Robot } else { Domain::Human };
        let house = world::household("H01".into(), domain, &mut rng);
        let horizon = [Horizon::Atomic, Horizon::Short, Horizon::Long][horizon];
        let Some(episode) = (0..40).find_map(|_| world::episode(&house, horizon, 1, &mut rng)) else {
            return Ok(());
        };
        let graph = &episode.trace;
        let n = graph.states.len();
        for template in TEMPLATES {
            let times = match template.setting {
                Setting::Understanding => 1..n,
                _ => 0..n - 1,
            };
            for t in times {
                let (reference, frames) = demo::view_trace(graph, template.setting, t);
                let json = serde_json::to_string(&reference).unwrap();
                let reread = serde_json::from_str(&json).unwrap();
                let asks = (template.ask)(&View::of(&reference, template.setting, frames));
                let again = (template.ask)(&View::of(&reread, template.setting, frames));
                prop_assert_eq!(&asks, &again);
                for ask in asks {
                    match &ask.body {
                        Body::Choice { truths, pools } => {
                            if let Some((choices, letter)) = demo::choices(truths, pools, &mut rng)
                                && let Err(e) = check_choices(truths, &choices, letter.position())
                            {
                                prop_assert!(false, "{} at t={t}: {e}", template.id);
                            }
                        }
                        Body::Ground(target) => {
                            // A destination box is of the thing once put down: checked by
                            // the bundle test through its evidence; here the current ones.
                            if template.id.contains("destination") {
                                continue;
                            }
                            let state = &reread.states[View::of(&reread, template.setting, frames).now];
                            let name = &ask.evidence[0].content;
                            let centre = state.nodes.iter().find(|x| &x.name == name).and_then(|x| x.center);
                            prop_assert!(centre.is_some(), "{}: no centre for {name}", template.id);
                            let centre = centre.unwrap_or_default();
                            prop_assert!(grounding_holds(target, centre), "{}: {target:?} misses {centre:?}", template.id);
                        }
                    }
                }
            }
        }
    }
}

fn score(baseline: Baseline) -> (Value, Vec<Value>) {
    let dir = tempfile::tempdir().unwrap();
    let per_item = dir.path().join("per-item.jsonl");
    let out = common::command(dir.path())
        .arg("score")
        .arg("--bundle")
        .arg(bundle_dir())
        .arg("--predictions")
        .arg(bundle_dir().join(format!("baselines/{}.jsonl", baseline.file())))
        .arg("--per-item")
        .arg(&per_item)
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let row: Value = serde_json::from_slice(&out.stdout).unwrap();
    (row, common::read_jsonl(&per_item))
}

fn mc_mean(b: &DemoBundle, scores: &[Value]) -> f64 {
    let mc: BTreeSet<&str> = b
        .items
        .iter()
        .filter(|i| i.answer.is_some())
        .map(|i| i.id.as_str())
        .collect();
    let picked: Vec<f64> = scores
        .iter()
        .filter(|s| mc.contains(s["item"].as_str().unwrap()))
        .map(|s| s["answer"].as_f64().unwrap())
        .collect();
    assert_eq!(picked.len(), 1412);
    100.0 * picked.iter().sum::<f64>() / picked.len() as f64
}

#[test]
fn the_oracle_is_perfect_and_random_guessing_near_a_quarter() {
    let (_, b) = shared();
    let (row, items) = score(Baseline::Oracle);
    assert_eq!(items.len(), 1811);
    for (cell, v) in row["cells"].as_object().unwrap() {
        assert!((v.as_f64().unwrap() - 100.0).abs() < 1e-9, "{cell}: {v}");
    }
    for s in &items {
        assert_eq!(s["answer"], 1.0, "{s}");
        assert!((s["graph"].as_f64().unwrap() - 1.0).abs() < 1e-9, "{s}");
        assert!((s["format"].as_f64().unwrap() - 1.0).abs() < 1e-9, "{s}");
        // Every applicable component (null: not applicable to this reference).
        for (name, v) in s["components"].as_object().unwrap() {
            if let Some(v) = v.as_f64() {
                assert!((v - 1.0).abs() < 1e-9, "{name} of {s}");
            }
        }
    }
    let (_, random) = score(Baseline::Random);
    let r = mc_mean(b, &random);
    assert!((20.0..30.0).contains(&r), "random: {r}");
    let (_, always) = score(Baseline::AlwaysA);
    let a = mc_mean(b, &always);
    assert!((20.0..30.0).contains(&a), "always A: {a}");
    let (noisy_row, noisy) = score(Baseline::Noisy);
    let n = mc_mean(b, &noisy);
    assert!((52.0..68.0).contains(&n), "noisy: {n}");
    let g = noisy_row["graph"]["graph"].as_f64().unwrap();
    assert!(g > 50.0 && g < 100.0, "noisy graph {g}");
}

async fn wait_ready(client: &reqwest::Client, base: &str) {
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

#[tokio::test]
async fn a_fresh_server_loads_the_demo_with_its_baselines_once() {
    let dir = tempfile::tempdir().unwrap();
    let start = || {
        let mut c = common::command(dir.path());
        c.env("CHRONOGRAPH__DEMO__LOAD", "true");
        common::spawn_server(c)
    };
    let client = reqwest::Client::new();
    let (mut child, base, _) = start();
    wait_ready(&client, &base).await;
    let get = |path: String| {
        let client = client.clone();
        let base = base.clone();
        async move {
            let r = client.get(format!("{base}{path}")).send().await.unwrap();
            (r.status().as_u16(), r.json::<Value>().await.unwrap())
        }
    };
    let (status, benchmarks) = get("/api/v1/benchmarks".into()).await;
    assert_eq!(status, 200);
    assert_eq!(
        benchmarks["benchmarks"].as_array().unwrap().len(),
        1,
        "{benchmarks}"
    );
    assert_eq!(benchmarks["benchmarks"][0]["id"], "chronograph-demo");
    assert_eq!(benchmarks["benchmarks"][0]["splits"]["eval"], 1811);
    let (status, board) = get("/api/v1/benchmarks/chronograph-demo/leaderboard".into()).await;
    assert_eq!(status, 200);
    let rows = board["rows"].as_array().unwrap();
    let names: Vec<&str> = rows
        .iter()
        .map(|r| r["model"]["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "Oracle (reference)",
            "Noisy oracle (p=0.6)",
            "Always A",
            "Random choice"
        ]
    );
    assert!(rows.iter().all(|r| r["baseline"] == true));
    assert!((rows[0]["row"]["overall"].as_f64().unwrap() - 100.0).abs() < 1e-9);

    // An eval item shows no truth; its frames load over HTTP.
    let (_, page) =
        get("/api/v1/benchmarks/chronograph-demo/items?split=eval&limit=1".into()).await;
    let item = &page["items"][0];
    assert!(
        item.get("answer").is_none() && item.get("reference").is_none(),
        "{item}"
    );
    let frame = item["input"]["frames"][0]
        .as_str()
        .or(item["input"]["image"].as_str())
        .unwrap()
        .to_string();
    let r = client
        .get(format!("{base}/api/v1/media/chronograph-demo/{frame}"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    assert_eq!(r.headers()["content-type"], "image/png");
    let bytes = r.bytes().await.unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");

    // The protocol's media for each setting, by the URLs the prompt gives, are served.
    for setting in ["understanding", "history", "static"] {
        let (_, page) = get(format!(
            "/api/v1/benchmarks/chronograph-demo/items?split=eval&setting={setting}&limit=1"
        ))
        .await;
        let id = page["items"][0]["id"].as_str().unwrap().to_string();
        let (code, prompt) = get(format!(
            "/api/v1/benchmarks/chronograph-demo/items/{id}/prompt?style=graph"
        ))
        .await;
        assert_eq!(code, 200, "{prompt}");
        let media = prompt["media"].as_array().unwrap();
        assert!(!media.is_empty(), "{setting}: {prompt}");
        for m in media {
            let url = m["url"].as_str().unwrap();
            let r = client.get(format!("{base}{url}")).send().await.unwrap();
            assert_eq!(r.status(), 200, "{url}");
            assert_eq!(r.headers()["content-type"], "image/png");
        }
    }
    child.kill().unwrap();
    child.wait().unwrap();

    // A later start leaves the database as it is.
    let (mut child, base, _) = start();
    wait_ready(&client, &base).await;
    let r = client
        .get(format!(
            "{base}/api/v1/benchmarks/chronograph-demo/leaderboard"
        ))
        .send()
        .await
        .unwrap();
    let board: Value = r.json().await.unwrap();
    assert_eq!(board["rows"].as_array().unwrap().len(), 4);
    let r = client
        .get(format!("{base}/api/v1/benchmarks"))
        .send()
        .await
        .unwrap();
    let benchmarks: Value = r.json().await.unwrap();
    assert_eq!(benchmarks["benchmarks"].as_array().unwrap().len(), 1);
    child.kill().unwrap();
    child.wait().unwrap();
}
