//! The leaderboard page in a real browser: Debian's headless Chromium driven through
//! chromedriver (WebDriver, fantoccini) against a real server on the demo benchmark with three
//! submitted models. Checks the columns and rows, the podium marks, a filter, sorting, the graph
//! columns, the compare view, a submission's page, keyboard focus on a figure, phone width, and
//! saves the screenshot the README shows (docs/leaderboard.png).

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
            "split": "eval", "model": {"name": name, "params": "7B"}, "coord_mode": "norm01",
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
    // baselines' figures become the API's robot figures.
    let noisy = |board: &Value| {
        board["rows"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["model"]["name"] == "Noisy oracle (p=0.6)")
            .unwrap()["row"]["overall"]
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
    let noisy_shown = "[...document.querySelectorAll('#baselines tr')].find(tr => tr.querySelector('td.model').textContent.startsWith('Noisy oracle')).querySelector('td[data-key=overall] .v').textContent";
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

    // Screenshot of the page as it is, for the README.
    tokio::time::sleep(Duration::from_millis(300)).await;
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
    assert!(components.as_u64().unwrap() >= 10, "{components}");

    // Phone width: the page does not overflow; the table scrolls in its own region.
    c.set_window_size(390, 844).await.unwrap();
    c.goto(&format!("{base}/")).await.unwrap();
    wait_until(
        &c,
        "return document.querySelectorAll('#models tr').length === 3",
    )
    .await;
    let fits = js(
        &c,
        "return document.documentElement.scrollWidth <= window.innerWidth + 1",
    )
    .await;
    assert_eq!(fits, json!(true));

    c.close().await.unwrap();
}
