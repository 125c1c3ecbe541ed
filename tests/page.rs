//! The leaderboard page in a real browser: Debian's headless Chromium driven through
//! chromedriver (WebDriver, fantoccini) against a real server on the demo benchmark with three
//! submitted models. Checks the columns and rows, the podium marks, a filter, sorting, the graph
//! columns, the compare view, a submission's page, the team's own view with a pasted token, the
//! item table and an item's view with its trace drawing (computed colours), keyboard focus on a
//! figure, phone width and an empty console; saves the screenshots docs/ shows
//! (docs/leaderboard.png, docs/submission.png, docs/item.png).

use chronograph_testkit as common;

use chronograph::demo::{self, Baseline};
use fantoccini::{Client, ClientBuilder, Locator};
use serde_json::{Value, json};
use std::os::unix::process::CommandExt;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

const CHROMIUM: &str = "/usr/bin/chromium";
const CHROMEDRIVER: &str = "/usr/bin/chromedriver";

/// A process stopped when the test ends, passed or failed: with the process group it leads,
/// if it leads one (chromedriver's, so that the browsers it started go too; a failed
/// assertion used to leave the server and a headless chromium running).
struct Reaped(Child);

impl Drop for Reaped {
    fn drop(&mut self) {
        let _ = Command::new("kill")
            .args(["-KILL", "--", &format!("-{}", self.0.id())])
            .stderr(Stdio::null())
            .status();
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

async fn browser(profile: &std::path::Path) -> (Reaped, Client) {
    assert!(
        std::path::Path::new(CHROMIUM).exists() && std::path::Path::new(CHROMEDRIVER).exists(),
        "the browser test needs Debian's chromium and chromium-driver (.ci/test installs them)"
    );
    let port = free_port();
    let driver = Reaped(
        Command::new(CHROMEDRIVER)
            .arg(format!("--port={port}"))
            .process_group(0)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let mut caps = serde_json::Map::new();
    // The browser's console, read back at the end: no error may be logged (a refused style or
    // script under the Content-Security-Policy is logged as one).
    caps.insert("goog:loggingPrefs".into(), json!({"browser": "ALL"}));
    caps.insert(
        "goog:chromeOptions".into(),
        json!({
            "binary": CHROMIUM,
            "args": [
                "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                "--disable-background-networking", "--disable-component-update", "--disable-sync",
                "--disable-dev-shm-usage", "--hide-scrollbars", "--force-device-scale-factor=1",
                format!("--user-data-dir={}", profile.display()), "--window-size=1400,900"
            ]
        }),
    );
    let connector = hyper_util::client::legacy::connect::HttpConnector::new();
    let mut last = None;
    for _ in 0..100 {
        match ClientBuilder::new(connector.clone())
            .capabilities(caps.clone())
            .connect(&format!("http://127.0.0.1:{port}"))
            .await
        {
            Ok(c) => return (driver, c),
            Err(e) => last = Some(e),
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    panic!("chromedriver did not start: {last:?}");
}

async fn wait_until(c: &Client, script: &str) -> Value {
    for _ in 0..300 {
        let v = c.execute(script, vec![]).await.unwrap();
        if !v.is_null() && v != json!(false) {
            return v;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    panic!("timed out waiting for: {script}");
}

async fn js(c: &Client, script: &str) -> Value {
    c.execute(script, vec![]).await.unwrap()
}

/// chromedriver's log of the browser's console since the last read (`POST /session/{id}/se/log`).
#[derive(Debug)]
struct BrowserLog;

impl fantoccini::wd::WebDriverCompatibleCommand for BrowserLog {
    fn endpoint(
        &self,
        base: &url::Url,
        session: Option<&str>,
    ) -> Result<url::Url, url::ParseError> {
        base.join(&format!("session/{}/se/log", session.unwrap_or_default()))
    }

    fn method_and_body(&self, _: &url::Url) -> (http::Method, Option<String>) {
        (http::Method::POST, Some(r#"{"type": "browser"}"#.into()))
    }
}

/// The console's errors (level SEVERE) since the last read.
async fn console_errors(c: &Client) -> Vec<String> {
    let log = c.issue_cmd(BrowserLog).await.unwrap();
    log.as_array()
        .unwrap_or(&Vec::new())
        .iter()
        .filter(|e| e["level"] == "SEVERE")
        .map(|e| e["message"].as_str().unwrap_or_default().to_string())
        .collect()
}

/// A team's sft submission of the demo: the reference traces with a node and an edge dropped
/// from each state (so that some nodes go unmatched), every fifth answer unreadable.
fn sft_predictions(bundle: &demo::DemoBundle) -> (Vec<Value>, String) {
    let mut records = Vec::new();
    let mut with_trace = None;
    for (item, provenance) in bundle.items.iter().zip(&bundle.provenance) {
        if provenance.split != chronograph::domain::Split::Sft || records.len() >= 60 {
            continue;
        }
        let answer = match (&item.answer, &item.target, records.len() % 5) {
            (Some(_), _, 0) => json!("I cannot tell."),
            (Some(letter), _, _) => json!(letter.as_char().to_string()),
            (None, Some(chronograph::domain::Target::Box2d { min, max }), _) => {
                json!([(min[0] + max[0]) / 2.0, (min[1] + max[1]) / 2.0])
            }
            (None, Some(chronograph::domain::Target::Box3d { min, .. }), _) => json!(min),
            (None, None, _) => json!("A"),
        };
        let mut record = json!({"item": item.id, "answer": answer});
        if let Some(trace) = item.reference.as_ref().and_then(|r| r.trace.as_ref()) {
            let mut trace = serde_json::to_value(trace).unwrap();
            for state in trace["states"].as_array_mut().unwrap() {
                state["nodes"].as_array_mut().unwrap().pop();
                state["edges"].as_array_mut().unwrap().pop();
            }
            record["trace"] = trace;
            if with_trace.is_none() && item.choices.is_some() && records.len() % 5 != 0 {
                with_trace = Some(item.id.clone());
            }
        }
        records.push(record);
    }
    (
        records,
        with_trace.expect("an sft item with a reference trace"),
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_leaderboard_page_in_a_real_browser() {
    let dir = tempfile::tempdir().unwrap();
    let mut command = common::command(dir.path());
    command.env("CHRONOGRAPH__DEMO__LOAD", "true");
    let (server, base, _) = common::spawn_server(command);
    let _server = Reaped(server);
    let http = reqwest::Client::new();
    // The models' predictions come from the same generator the server loads.
    let bundle = tokio::task::spawn_blocking(|| demo::generate(demo::DEFAULT_SEED))
        .await
        .unwrap();
    for _ in 0..1800 {
        if let Ok(r) = http.get(format!("{base}/readyz")).send().await
            && r.status() == 200
        {
            break;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    let out = common::command(dir.path())
        .args(["team", "create", "lab"])
        .output()
        .unwrap();
    let token = String::from_utf8(out.stdout).unwrap().trim().to_string();
    let mut ids = Vec::new();
    for (name, baseline) in [
        ("Model A", Baseline::Noisy),
        ("Model B", Baseline::AlwaysA),
        ("Model C", Baseline::Random),
    ] {
        let body = json!({
            "split": "eval", "model": {"name": name, "params": "7B", "prompt_style": "graph"}, "coord_mode": "norm01",
            "public": true, "predictions": demo::baseline_predictions(&bundle, baseline),
        });
        let r = http
            .post(format!(
                "{base}/api/v1/benchmarks/chronograph-demo/submissions"
            ))
            .bearer_auth(&token)
            .json(&body)
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 201);
        ids.push(
            r.json::<Value>().await.unwrap()["id"]
                .as_str()
                .unwrap()
                .to_string(),
        );
    }

    // A private sft submission of the team, for the item views.
    let (records, trace_item) = sft_predictions(&bundle);
    let unreadable = records
        .iter()
        .filter(|r| r["answer"] == "I cannot tell.")
        .count();
    let r = http
        .post(format!(
            "{base}/api/v1/benchmarks/chronograph-demo/submissions"
        ))
        .bearer_auth(&token)
        .json(
            &json!({"split": "sft", "model": {"name": "Model S", "prompt_style": "graph"},
            "predictions": records}),
        )
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 201);
    let sft_id = r.json::<Value>().await.unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string();

    let (_driver, c) = browser(&dir.path().join("profile")).await;
    c.set_window_size(1400, 900).await.unwrap();
    c.goto(&format!("{base}/")).await.unwrap();
    wait_until(
        &c,
        "return document.querySelectorAll('#models tr').length === 3",
    )
    .await;

    // The heading names the benchmark once.
    let heading = js(&c, "return document.querySelector('h1').innerText").await;
    let heading = heading.as_str().unwrap();
    assert_eq!(heading.matches("ChronoGraphBench").count(), 1, "{heading}");
    assert!(heading.contains("demo"), "{heading}");

    // The paper's layout: groups, category columns, history/static pairs, overall.
    let head = js(
        &c,
        "return document.querySelector('#board thead').innerText",
    )
    .await;
    let head = head.as_str().unwrap();
    for label in [
        "Understanding",
        "Planning (history / static)",
        "Action",
        "Affordance",
        "Spatial",
        "State chg",
        "2D/3D Gnd",
        "Avg",
        "Overall",
    ] {
        assert!(head.contains(label), "{label} missing from {head}");
    }
    let figures = js(
        &c,
        "return document.querySelectorAll('#models tr:first-child td.num').length",
    )
    .await;
    assert_eq!(figures, json!(4 + 1 + 8 + 1 + 2 + 1), "a figure per column");
    assert_eq!(
        js(
            &c,
            "return document.querySelectorAll('#board th[scope]').length > 20"
        )
        .await,
        json!(true)
    );
    // Rows: three models ranked by overall, the four baselines set apart below them.
    let names = js(
        &c,
        "return [...document.querySelectorAll('#models td.model a')].map(a => a.textContent)",
    )
    .await;
    assert_eq!(names, json!(["Model A", "Model B", "Model C"]));
    let baselines = js(
        &c,
        "return [...document.querySelectorAll('#baselines td.model a')].map(a => a.textContent)",
    )
    .await;
    assert_eq!(
        baselines,
        json!([
            "Oracle (reference) †",
            "Noisy oracle (p=0.6) †",
            "Always A †",
            "Random choice †"
        ])
    );
    // The page shows the API's numbers, and marks the best of each column.
    let board: Value = http
        .get(format!(
            "{base}/api/v1/benchmarks/chronograph-demo/leaderboard"
        ))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let overall_a = board["rows"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["submission"] == ids[0])
        .unwrap()["row"]["overall"]
        .as_f64()
        .unwrap();
    let shown = js(&c, "return document.querySelector('#models tr:first-child td[data-key=overall] .v').textContent").await;
    assert_eq!(shown, json!(format!("{overall_a:.1}")));
    let marks = js(&c, "const v = document.querySelector('#models tr:first-child td[data-key=overall] .v'); return v.className").await;
    assert!(marks.as_str().unwrap().contains("rank1"), "{marks}");
    let second = js(&c, "return document.querySelector('#models tr:nth-child(2) td[data-key=overall] .v').className").await;
    assert!(second.as_str().unwrap().contains("rank2"), "{second}");

    // Keyboard: a focused figure shows its 95% interval.
    let ci = js(
        &c,
        "const td = document.querySelector('#models tr:first-child td[data-key=overall]'); td.focus(); \
         return [document.activeElement === td, getComputedStyle(td.querySelector('.ci')).display, td.querySelector('.ci').textContent]",
    )
    .await;
    assert_eq!(ci[0], true);
    assert_eq!(ci[1], "block");
    assert!(ci[2].as_str().unwrap().starts_with("95% CI "), "{ci}");

    // Sorting: ascending overall puts Model C first.
    c.find(Locator::Css("th[data-key=overall] button"))
        .await
        .unwrap()
        .click()
        .await
        .unwrap();
    let first = js(
        &c,
        "return document.querySelector('#models tr:first-child td.model a').textContent",
    )
    .await;
    assert_eq!(first, json!("Model C"));
    c.find(Locator::Css("th[data-key=overall] button"))
        .await
        .unwrap()
        .click()
        .await
        .unwrap();

    // A filter: robot episodes only. On eval, a breakdown shows the baselines only (a team's
    // exact figures over part of a cell are an oracle, docs/security.md), and says so; the
    // baselines' figures become the API's robot figures. (Of a baseline's robot slice only
    // what the joint plan lets out is shown, docs/security.md: the understanding action cell
    // is, with 98 robot items; the overall mean is not: some history cells have fewer than 20.)
    let noisy = |board: &Value| {
        board["rows"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["model"]["name"] == "Noisy oracle (p=0.6)")
            .unwrap()["row"]["cells"]["understanding.action"]
            .as_f64()
            .unwrap()
    };
    let robot: Value = http
        .get(format!(
            "{base}/api/v1/benchmarks/chronograph-demo/leaderboard?domain=robot"
        ))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert!(
        robot["rows"]
            .as_array()
            .unwrap()
            .iter()
            .all(|r| r["baseline"] == true),
        "{robot}"
    );
    let (robot_b, overall_b) = (noisy(&robot), noisy(&board));
    assert_ne!(format!("{robot_b:.1}"), format!("{overall_b:.1}"));
    js(
        &c,
        "const s = document.getElementById('f-domain'); s.value = 'robot'; s.dispatchEvent(new Event('change'));",
    )
    .await;
    let noisy_shown = "[...document.querySelectorAll('#baselines tr')].find(tr => tr.querySelector('td.model').textContent.startsWith('Noisy oracle')).querySelector('td[data-key=\\'understanding.action\\'] .v').textContent";
    wait_until(&c, &format!("return {noisy_shown} === '{robot_b:.1}'")).await;
    let shown = js(
        &c,
        "const s = document.getElementById('status'); return [document.querySelectorAll('#models tr').length, s.textContent, getComputedStyle(s).display]",
    )
    .await;
    assert_eq!(shown[0], 0, "{shown}");
    assert!(
        shown[1].as_str().unwrap().contains("baselines only"),
        "{shown}"
    );
    assert_ne!(shown[2], "none");
    js(
        &c,
        "const s = document.getElementById('f-domain'); s.value = ''; s.dispatchEvent(new Event('change'));",
    )
    .await;
    wait_until(&c, &format!("return {noisy_shown} === '{overall_b:.1}'")).await;
    wait_until(&c, &format!("return document.querySelector('#models tr:first-child td[data-key=overall] .v').textContent === '{overall_a:.1}'")).await;

    // The graph-quality switch adds its columns.
    c.find(Locator::Id("f-graph"))
        .await
        .unwrap()
        .click()
        .await
        .unwrap();
    let graph = js(&c, "return document.querySelectorAll('#models tr:first-child td[data-key^=\"graph.\"]').length").await;
    assert_eq!(graph, json!(11));
    c.find(Locator::Id("f-graph"))
        .await
        .unwrap()
        .click()
        .await
        .unwrap();

    // Exports point at the API's formats.
    let csv = js(&c, "return document.getElementById('export-csv').href").await;
    assert!(csv.as_str().unwrap().contains("format=csv"), "{csv}");

    // Screenshot of the page as it is, for the README: loaded, not "Loading…".
    tokio::time::sleep(Duration::from_millis(300)).await;
    let shown = js(&c, "return document.getElementById('status').textContent").await;
    assert!(!shown.as_str().unwrap().contains("Loading"), "{shown}");
    let png = c.screenshot().await.unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    std::fs::write(
        concat!(env!("CARGO_MANIFEST_DIR"), "/docs/leaderboard.png"),
        &png,
    )
    .unwrap();

    // Compare: select two models, open the comparison; A beats B significantly overall.
    for id in &ids[..2] {
        c.find(Locator::Css(&format!(
            "tr[data-submission='{id}'] input[type=checkbox]"
        )))
        .await
        .unwrap()
        .click()
        .await
        .unwrap();
    }
    c.find(Locator::Id("compare-button"))
        .await
        .unwrap()
        .click()
        .await
        .unwrap();
    wait_until(
        &c,
        "return document.querySelectorAll('#compare tbody tr').length >= 17",
    )
    .await;
    let significant = js(
        &c,
        "return document.querySelector('#compare tr[data-key=overall]').dataset.significant",
    )
    .await;
    assert_eq!(significant, json!("true"));
    let title = js(
        &c,
        "return document.getElementById('compare-title').textContent",
    )
    .await;
    assert_eq!(title, json!("Compare: A = Model A, B = Model B"));
    let star = js(
        &c,
        "return document.querySelector('#compare tr[data-key=overall] td.sig').textContent",
    )
    .await;
    assert!(star.as_str().unwrap().contains('★'), "{star}");
    // On eval the server gives the mark, not the p-value: the p column says which side of 0.05.
    let p = js(
        &c,
        "return document.querySelector('#compare tr[data-key=overall] td:last-child').textContent",
    )
    .await;
    assert_eq!(p, json!("< 0.05"));

    // A submission's page: bars for every cell, the graph components, counts, the fingerprint.
    c.goto(&format!("{base}/#/submission/{}", ids[0]))
        .await
        .unwrap();
    wait_until(
        &c,
        "return document.querySelectorAll('#submission-cells .bar').length === 17",
    )
    .await;
    let meta = js(
        &c,
        "return document.getElementById('submission-meta').innerText",
    )
    .await;
    let meta = meta.as_str().unwrap();
    assert!(
        meta.contains("Metric fingerprint")
            && meta.contains(&board["fingerprint"].as_str().unwrap()[..16]),
        "{meta}"
    );
    assert!(meta.contains("7B"), "{meta}");
    let whiskers = js(
        &c,
        "return document.querySelectorAll('#submission-cells .whisker').length",
    )
    .await;
    assert_eq!(whiskers, json!(17));
    // What a person sees: each bar's fill and whisker drawn at the width of its figure, as
    // rendered (the page's CSP refuses `style` attributes; set so, every bar was blank).
    let drawn = js(
        &c,
        "return [...document.querySelectorAll('#submission-cells .bar')].map(b => {
           const w = b.getBoundingClientRect().width;
           const part = s => { const e = b.querySelector(s); return e && [e.getBoundingClientRect().width / w, e.getBoundingClientRect().left - b.getBoundingClientRect().left]; };
           return { label: b.getAttribute('aria-label'), fill: part('.fill'), whisker: part('.whisker') };
         })",
    )
    .await;
    let drawn = drawn.as_array().unwrap();
    assert_eq!(drawn.len(), 17);
    for bar in drawn {
        // The label says `name: value, 95% CI lo to hi`.
        let label = bar["label"].as_str().unwrap();
        let figures = label.rsplit(": ").next().unwrap();
        let value: f64 = figures
            .split(',')
            .next()
            .unwrap()
            .trim()
            .parse()
            .expect(label);
        let fill = bar["fill"][0].as_f64().unwrap_or(0.0);
        assert!(
            (fill - value / 100.0).abs() < 0.02,
            "{label}: the fill is drawn at {fill}"
        );
        let whisker = bar["whisker"][0].as_f64().unwrap_or(0.0);
        assert!(whisker > 0.0, "{label}: no whisker drawn");
    }
    assert!(
        drawn
            .iter()
            .any(|b| b["fill"][0].as_f64().unwrap_or(0.0) > 0.05),
        "every bar is blank: {drawn:?}"
    );
    let counts = js(
        &c,
        "return document.querySelectorAll('#submission-counts tbody tr').length",
    )
    .await;
    assert_eq!(counts, json!(13));
    let components = js(
        &c,
        "return document.querySelectorAll('#submission-graph .bar').length",
    )
    .await;
    // A team's eval submission: the format and graph means, at one decimal, and no component
    // means (docs/security.md), which the note under them says.
    assert_eq!(components, json!(2), "{components}");
    let note = js(
        &c,
        "const n = document.getElementById('submission-graph-note'); return [n.innerText, getComputedStyle(n).display]",
    )
    .await;
    assert!(
        note[0]
            .as_str()
            .unwrap()
            .contains("component means not at all"),
        "{note}"
    );
    assert_ne!(note[1], "none", "{note}");
    // Run conditions are shown with the model's facts.
    let meta = js(
        &c,
        "return document.getElementById('submission-meta').innerText",
    )
    .await;
    assert!(
        meta.as_str().unwrap().contains("graph"),
        "the prompt style: {meta}"
    );
    let png = c.screenshot().await.unwrap();
    std::fs::write(
        concat!(env!("CARGO_MANIFEST_DIR"), "/docs/submission.png"),
        &png,
    )
    .unwrap();

    // The team's own view: the token pasted into "Your team", kept in the tab's session only.
    c.goto(&format!("{base}/")).await.unwrap();
    wait_until(
        &c,
        "return document.querySelectorAll('#models tr').length === 3",
    )
    .await;
    c.find(Locator::Css("#team summary"))
        .await
        .unwrap()
        .click()
        .await
        .unwrap();
    c.find(Locator::Id("team-token"))
        .await
        .unwrap()
        .send_keys(&token)
        .await
        .unwrap();
    c.find(Locator::Css("#team-form button[type=submit]"))
        .await
        .unwrap()
        .click()
        .await
        .unwrap();
    let quota = wait_until(
        &c,
        "const li = document.querySelector('#team-quotas li[data-split=eval]'); return li && li.innerText",
    )
    .await;
    let me: Value = http
        .get(format!("{base}/api/v1/teams/me"))
        .bearer_auth(&token)
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let eval = me["quotas"]
        .as_array()
        .unwrap()
        .iter()
        .find(|q| q["split"] == "eval")
        .unwrap();
    assert_eq!(
        quota.as_str().unwrap(),
        format!(
            "eval: {} of {} left today (resets {}), {} of {} left in all",
            eval["left_today"],
            eval["per_day"],
            eval["resets_at"].as_str().unwrap(),
            eval["left_total"],
            eval["total"]
        )
    );
    let stored = js(&c, "return [sessionStorage.getItem('chronograph.token') !== null, localStorage.length, document.cookie]").await;
    assert_eq!(
        stored,
        json!([true, 0, ""]),
        "the token is in session storage only"
    );
    let listed = wait_until(
        &c,
        "return document.querySelectorAll('#team-submissions li').length === 4 && 4",
    )
    .await;
    assert_eq!(
        listed,
        json!(4),
        "the team's four submissions, the private one included"
    );

    // The items of the team's own sft submission: a table, sortable and filtered.
    c.goto(&format!("{base}/#/submission/{sft_id}"))
        .await
        .unwrap();
    let sft_items = bundle
        .provenance
        .iter()
        .filter(|p| p.split == chronograph::domain::Split::Sft)
        .count();
    let caption = wait_until(
        &c,
        "const c = document.getElementById('items-caption').textContent; return c.length > 0 && c",
    )
    .await;
    assert!(
        caption
            .as_str()
            .unwrap()
            .starts_with(&format!("{sft_items} of {sft_items} items")),
        "every item of the split, the missing ones included: {caption}"
    );
    let shown = js(
        &c,
        "return document.querySelectorAll('#items tbody tr').length",
    )
    .await;
    assert_eq!(shown, json!(sft_items.min(500)));
    c.find(Locator::Id("i-read"))
        .await
        .unwrap()
        .select_by_value("unparsed")
        .await
        .unwrap();
    let reasons = wait_until(
        &c,
        &format!(
            "const r = [...document.querySelectorAll('#items tbody tr td.reason')].map(td => td.textContent); \
             return r.length === {unreadable} && r"
        ),
    )
    .await;
    for r in reasons.as_array().unwrap() {
        assert!(
            r.as_str().unwrap().starts_with("not one of the choices"),
            "{r}"
        );
    }
    c.find(Locator::Id("i-read"))
        .await
        .unwrap()
        .select_by_value("")
        .await
        .unwrap();
    c.find(Locator::Css(
        "#items thead button[aria-label='Sort items by graph']",
    ))
    .await
    .unwrap()
    .click()
    .await
    .unwrap();
    let graph_scores = wait_until(
        &c,
        "const th = [...document.querySelectorAll('#items thead th')]; const i = th.findIndex(t => t.innerText.startsWith('graph')); \
         return th[i].getAttribute('aria-sort') === 'ascending' && [...document.querySelectorAll('#items tbody tr')].map(tr => tr.children[i].textContent)",
    )
    .await;
    let values: Vec<f64> = graph_scores
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|v| v.as_str().unwrap().parse().ok())
        .collect();
    assert!(
        !values.is_empty() && values.windows(2).all(|w| w[0] <= w[1]),
        "{values:?}"
    );

    // One item: the frames, the answers, the scores, and the predicted ChronoGraph drawn against
    // the reference with matched and unmatched nodes in their colours.
    c.goto(&format!("{base}/#/submission/{sft_id}/item/{trace_item}"))
        .await
        .unwrap();
    wait_until(
        &c,
        "return document.querySelectorAll('#trace-drawing circle.node').length > 0",
    )
    .await;
    // The frames load in their own time (slower when the machine is busy): wait for them (a
    // frame that never loads times out here).
    wait_until(
        &c,
        "const f = [...document.querySelectorAll('#item-frames img')]; \
         return f.length > 0 && f.every(i => i.complete && i.naturalWidth > 0)",
    )
    .await;
    let drawn = js(
        &c,
        "const fill = s => { const e = document.querySelector(s); return e && getComputedStyle(e).fill; };
         return { matched: fill('#trace-drawing circle.node.matched'), unmatched: fill('#trace-drawing circle.node.unmatched'),
                  refStates: document.querySelectorAll('#trace-drawing g.state.ref').length,
                  predStates: document.querySelectorAll('#trace-drawing g.state.pred').length,
                  centres: document.querySelectorAll('#centres-drawing circle.ref-centre').length,
                  frames: [...document.querySelectorAll('#item-frames img')].map(i => i.complete && i.naturalWidth > 0),
                  answers: document.querySelector('#item-body').innerText.includes('Reference answer'),
                  scores: document.querySelectorAll('#item-scores .bar').length }",
    )
    .await;
    assert_eq!(drawn["matched"], "rgb(23, 100, 58)", "{drawn}");
    assert_eq!(
        drawn["unmatched"], "rgb(155, 28, 28)",
        "a dropped node is unmatched: {drawn}"
    );
    assert!(drawn["refStates"].as_u64().unwrap() >= 2, "{drawn}");
    assert_eq!(drawn["refStates"], drawn["predStates"], "{drawn}");
    assert!(drawn["centres"].as_u64().unwrap() > 0, "{drawn}");
    let frames = drawn["frames"].as_array().unwrap();
    assert!(
        !frames.is_empty() && frames.iter().all(|f| f == true),
        "{drawn}"
    );
    assert_eq!(drawn["answers"], true);
    assert!(drawn["scores"].as_u64().unwrap() >= 4, "{drawn}");
    // The picture shows the answers, the scores and the drawing.
    js(
        &c,
        "document.getElementById('trace-drawing').scrollIntoView({block: 'center'}); return true",
    )
    .await;
    tokio::time::sleep(Duration::from_millis(200)).await;
    let png = c.screenshot().await.unwrap();
    std::fs::write(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/item.png"), &png).unwrap();

    // By prompt style (the paper's Table 3): Model A again, prompted `direct`; its two rows side
    // by side, the graph one with its difference from direct.
    let direct = json!({
        "split": "eval", "model": {"name": "Model A", "params": "7B", "prompt_style": "direct"},
        "coord_mode": "norm01", "public": true,
        "predictions": demo::baseline_predictions(&bundle, Baseline::AlwaysA),
    });
    let r = http
        .post(format!(
            "{base}/api/v1/benchmarks/chronograph-demo/submissions"
        ))
        .bearer_auth(&token)
        .json(&direct)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 201);
    c.goto(&format!("{base}/")).await.unwrap();
    wait_until(
        &c,
        "return document.querySelectorAll('#models tr').length === 4",
    )
    .await;
    let link = js(
        &c,
        "const a = document.querySelector('a.ablation-link'); return a && a.getAttribute('href')",
    )
    .await;
    assert_eq!(link, json!("#/ablation/lab/Model%20A"));
    c.goto(&format!("{base}/#/ablation/lab/Model%20A"))
        .await
        .unwrap();
    let styles = wait_until(
        &c,
        "const r = [...document.querySelectorAll('#ablation tbody tr')]; return r.length === 2 && r.map(t => t.dataset.style)",
    )
    .await;
    assert_eq!(styles, json!(["direct", "graph"]));
    let delta = wait_until(
        &c,
        "const d = document.querySelector('#ablation tbody tr[data-style=graph] .delta'); return d && d.textContent",
    )
    .await;
    assert!(
        delta.as_str().unwrap().contains('★'),
        "noisy beats always-A significantly: {delta}"
    );

    // Phone width: the page does not overflow; the table scrolls in its own region.
    c.set_window_size(390, 844).await.unwrap();
    c.goto(&format!("{base}/")).await.unwrap();
    wait_until(
        &c,
        "return document.querySelectorAll('#models tr').length === 4",
    )
    .await;
    let fits = js(
        &c,
        "return document.documentElement.scrollWidth <= window.innerWidth + 1",
    )
    .await;
    assert_eq!(fits, json!(true));

    // A challenge phase (docs/server.md § Phases): while it runs, the eval board says which part
    // its figures are over and until when; after the close, the final ranking over the private
    // part, as the API publishes it.
    c.set_window_size(1400, 900).await.unwrap();
    let closes = (time::OffsetDateTime::now_utc() + time::Duration::hours(1))
        .format(&time::format_description::well_known::Rfc3339)
        .unwrap();
    let added = common::command(dir.path())
        .args([
            "phase",
            "add",
            "chronograph-demo",
            "winter",
            "--closes",
            &closes,
        ])
        .output()
        .unwrap();
    assert!(
        added.status.success(),
        "{}",
        String::from_utf8_lossy(&added.stderr)
    );
    let out = common::command(dir.path())
        .args(["team", "create", "lab2"])
        .output()
        .unwrap();
    let token2 = String::from_utf8(out.stdout).unwrap().trim().to_string();
    let body = json!({
        "split": "eval", "model": {"name": "Model W", "prompt_style": "graph"}, "coord_mode": "norm01",
        "public": true, "predictions": demo::baseline_predictions(&bundle, Baseline::Noisy),
    });
    let r = http
        .post(format!(
            "{base}/api/v1/benchmarks/chronograph-demo/submissions"
        ))
        .bearer_auth(&token2)
        .json(&body)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 201);
    let w_id = r.json::<Value>().await.unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string();
    c.goto(&format!("{base}/")).await.unwrap();
    let banner = wait_until(
        &c,
        "const s = document.getElementById('phase'); return s && !s.hidden && getComputedStyle(s).display !== 'none' \
         && document.querySelectorAll('#models tr').length === 5 \
         && [document.getElementById('phase-title').textContent, document.getElementById('phase-text').textContent]",
    )
    .await;
    assert_eq!(banner[0], "Challenge phase: winter", "{banner}");
    let text = banner[1].as_str().unwrap();
    assert!(
        text.contains("(open, ")
            && text.contains(&closes[..10])
            && text.contains("public part")
            && text.contains("50%"),
        "{text}"
    );
    let hidden = js(
        &c,
        "return getComputedStyle(document.getElementById('final-wrap')).display",
    )
    .await;
    assert_eq!(
        hidden,
        json!("none"),
        "no final ranking while the phase runs"
    );
    // The sft board has no phase.
    js(&c, "const s = document.getElementById('f-split'); s.value = 'sft'; s.dispatchEvent(new Event('change')); return true").await;
    wait_until(&c, "return document.getElementById('board-caption').textContent.includes('split sft') && document.getElementById('phase').hidden").await;

    let closed = common::command(dir.path())
        .args(["phase", "close", "chronograph-demo", "winter"])
        .output()
        .unwrap();
    assert!(
        closed.status.success(),
        "{}",
        String::from_utf8_lossy(&closed.stderr)
    );
    let ranking: Value = http
        .get(format!(
            "{base}/api/v1/benchmarks/chronograph-demo/phases/winter/final"
        ))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    c.goto(&format!("{base}/")).await.unwrap();
    let shown = wait_until(
        &c,
        "const w = document.getElementById('final-wrap'); if (!w || getComputedStyle(w).display === 'none') return false; \
         return [...document.querySelectorAll('#final-rows tr')].map(t => [t.dataset.submission, \
           t.querySelector('td[data-key=overall]').textContent, t.cells[0].textContent])",
    )
    .await;
    let rows = ranking["rows"].as_array().unwrap();
    assert_eq!(shown.as_array().unwrap().len(), rows.len(), "{shown}");
    let first = &shown[0];
    assert_eq!(
        first[0],
        json!(w_id),
        "the team's final heads the ranking: {shown}"
    );
    assert_eq!(first[2], "1");
    let overall = rows[0]["row"]["overall"].as_f64().unwrap();
    // The page's rounding: half away from zero at one decimal.
    let shown_overall = (overall * 10.0 + 1e-9).round() / 10.0;
    assert_eq!(first[1], json!(format!("{shown_overall:.1}")), "{shown}");
    let text = js(
        &c,
        "return document.getElementById('phase-text').textContent",
    )
    .await;
    assert!(text.as_str().unwrap().contains("revealed"), "{text}");

    // Nothing the page did was refused or failed: no console error in any view.
    let errors = console_errors(&c).await;
    assert!(errors.is_empty(), "console errors: {errors:#?}");

    c.close().await.unwrap();
}
