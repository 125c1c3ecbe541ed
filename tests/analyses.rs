//! The paper's analyses over HTTP and offline (docs/metrics.md § Breakdowns and output length):
//! `GET /benchmarks/{b}/breakdown` gives every board row's figures per source, template,
//! domain, horizon or grounding target, and the length of its completions, the same numbers as
//! `chronograph score --by … --lengths`; on eval a team's figures per group are withheld.

use chronograph_testkit as common;

use chronograph::grpc::pb;
use common::{TestServer, conformance, submission_body};
use serde_json::{Value, json};

const B: &str = "/api/v1/benchmarks/cgtest";

/// `chronograph score --by FACET --lengths --json` on case-101's predictions of `split`.
/// A server on case-101 whose eval breakdowns withhold under `min` items, with one eval
/// submission of case-101's predictions marked a baseline (whose groups are shown).
async fn with_a_baseline_eval_submission(min: u64) -> TestServer {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |c| {
        c.quotas.eval_min_breakdown_items = min
    })
    .await;
    let (_, _, reply) = s
        .post(
            &format!("{B}/submissions"),
            Some(&s.tokens[0]),
            &submission_body("case-101", "eval", true, "m"),
        )
        .await;
    s.service
        .set_flags(reply["id"].as_str().unwrap(), Some(true), None)
        .await
        .unwrap();
    s
}

fn offline(split: &str, by: &str) -> Value {
    let case = conformance("case-101");
    let file = if split == "eval" {
        "predictions.jsonl".to_string()
    } else {
        format!("predictions-{split}.jsonl")
    };
    let coord_mode = std::fs::read_to_string(case.join("coord_mode")).unwrap();
    let out = std::process::Command::new(common::binary())
        .args(["score", "--bundle"])
        .arg(case.join("bundle"))
        .arg("--predictions")
        .arg(case.join(file))
        .args(["--split", split, "--coord-mode", coord_mode.trim()])
        .args(["--by", by, "--lengths", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn breakdowns_match_the_offline_scorer_and_keep_eval_figures_to_baselines() {
    let s = TestServer::start(&[conformance("case-101").join("bundle")], 2, |_| {}).await;
    let path = format!("{B}/submissions");
    for split in ["rl", "eval"] {
        let (status, _, _) = s
            .post(
                &path,
                Some(&s.tokens[0]),
                &submission_body("case-101", split, true, "m"),
            )
            .await;
        assert_eq!(status, 201);
    }

    for by in ["source", "template", "domain", "horizon", "grounding"] {
        let (status, b) = s.get(&format!("{B}/breakdown?split=rl&by={by}")).await;
        assert_eq!(status, 200, "{b}");
        assert_eq!(b["by"], by);
        let rows = b["rows"].as_array().unwrap();
        assert_eq!(rows.len(), 1);
        let expected = offline("rl", by);
        // The same figures as the offline scorer, to the last digit, and the same lengths.
        assert_eq!(rows[0]["groups"], expected["groups"], "{by}");
        assert_eq!(rows[0]["output"], expected["output"], "{by}");
        // Every group of the split is listed with its items.
        let counted: u64 = b["groups"]
            .as_object()
            .unwrap()
            .values()
            .map(|v| v.as_u64().unwrap())
            .sum();
        let in_groups: u64 = expected["groups"]
            .as_object()
            .unwrap()
            .values()
            .flat_map(|row| row["counts"].as_object().unwrap().values())
            .map(|c| c["items"].as_u64().unwrap())
            .sum();
        assert_eq!(counted, in_groups, "{by}");
    }

    // gRPC gives the same rows.
    let mut grpc =
        pb::leaderboard_service_client::LeaderboardServiceClient::connect(s.grpc.clone())
            .await
            .unwrap();
    let (_, http) = s.get(&format!("{B}/breakdown?split=rl&by=source")).await;
    let reply = grpc
        .get_breakdown(pb::GetBreakdownRequest {
            benchmark: "cgtest".into(),
            by: "source".into(),
            split: Some("rl".into()),
            version: None,
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(reply.by, "source");
    let row = &reply.rows[0];
    let groups = &row.groups.as_ref().unwrap().groups;
    assert_eq!(
        groups.len(),
        http["rows"][0]["groups"].as_object().unwrap().len()
    );
    for (name, g) in groups {
        let expected = &http["rows"][0]["groups"][name];
        assert_eq!(g.overall, expected["overall"].as_f64(), "{name}");
        assert_eq!(g.cells.len(), expected["cells"].as_object().unwrap().len());
    }
    let output = row.output.as_ref().unwrap();
    assert_eq!(
        output.completions,
        http["rows"][0]["output"]["completions"].as_u64().unwrap()
    );
    assert_eq!(
        output.characters.as_ref().map(|c| c.mean),
        http["rows"][0]["output"]["characters"]["mean"].as_f64()
    );
    let bad = grpc
        .get_breakdown(pb::GetBreakdownRequest {
            benchmark: "cgtest".into(),
            by: "scene".into(),
            split: None,
            version: None,
        })
        .await
        .unwrap_err();
    assert_eq!(bad.code(), tonic::Code::InvalidArgument);
    assert!(bad.message().contains("by"), "{}", bad.message());

    // Grounding split in two: the combined Table 1 cell is the items' mean of the two.
    let (_, g) = s
        .get(&format!("{B}/breakdown?split=eval&by=grounding"))
        .await;
    assert!(
        g["groups"]
            .as_object()
            .unwrap()
            .keys()
            .all(|k| k == "2d" || k == "3d"),
        "{g}"
    );
    let (_, board) = s.get(&format!("{B}/leaderboard?split=eval")).await;
    let combined = board["rows"][0]["row"]["cells"]["static.grounding"]
        .as_f64()
        .unwrap();
    let parts = &offline("eval", "grounding")["groups"];
    let (mut sum, mut n) = (0.0, 0.0);
    for part in parts.as_object().unwrap().values() {
        let items = part["counts"]["static.grounding"]["items"]
            .as_f64()
            .unwrap();
        sum += part["cells"]["static.grounding"].as_f64().unwrap() * items;
        n += items;
    }
    assert!(
        (sum / n - combined).abs() < 1e-9,
        "{sum} / {n} against {combined}"
    );

    // On eval a team's figures per group are withheld; its output lengths are not.
    let row = &g["rows"][0];
    assert!(row.get("groups").is_none(), "{row}");
    assert_eq!(row["output"], offline("eval", "grounding")["output"]);
    assert!(row["output"]["characters"]["mean"].as_f64().unwrap() > 0.0);
    let csv = |query: String| {
        let url = s.url(&format!("{B}/breakdown?{query}&format=csv"));
        let client = s.client.clone();
        async move { client.get(url).send().await.unwrap().text().await.unwrap() }
    };
    let withheld = csv("split=eval&by=grounding".into()).await;
    let lines: Vec<&str> = withheld.lines().collect();
    assert_eq!(lines.len(), 2, "{withheld}");
    let header: Vec<&str> = lines[0].split(',').collect();
    let fields: Vec<&str> = lines[1].split(',').collect();
    let at = |name: &str| header.iter().position(|h| *h == name).unwrap();
    assert_eq!(fields[at("group")], "");
    assert_eq!(fields[at("static.grounding")], "");
    assert_ne!(fields[at("characters.mean")], "");
    // A baseline's are shown, and the cached breakdown follows the change; but on eval never a
    // figure over fewer than `quotas.eval_min_breakdown_items` (20) items: case-101's 2D and
    // 3D groups have 4 and 6, so nothing of them is shown.
    let id = row["submission"].as_str().unwrap();
    s.service.set_flags(id, Some(true), None).await.unwrap();
    let (_, g) = s
        .get(&format!("{B}/breakdown?split=eval&by=grounding"))
        .await;
    assert_eq!(g["rows"][0]["groups"], json!({}), "{g}");
    s.stop().await;

    // Under a minimum that case-101's eval cells straddle (8), some figures are shown and some
    // withheld, by one plan for every facet (`breakdown::plan`): a facet's cell is shown for
    // every group or for none, never over fewer items unless it is the whole cell, and what is
    // withheld never comes back by difference (the core's tests check the joint refinement).
    const MIN: u64 = 8;
    let s = with_a_baseline_eval_submission(MIN).await;
    let (_, board) = s.get(&format!("{B}/leaderboard?split=eval")).await;
    let whole = &board["rows"][0]["row"]["counts"];
    let (mut shown_cells, mut withheld_cells) = (0, 0);
    for by in ["source", "template", "domain", "horizon"] {
        let (_, b) = s.get(&format!("{B}/breakdown?split=eval&by={by}")).await;
        for (name, group) in b["rows"][0]["groups"].as_object().unwrap() {
            for (cell, counts) in group["counts"].as_object().unwrap() {
                let items = counts["items"].as_u64().unwrap();
                assert!(
                    items >= MIN || Some(items) == whole[cell]["items"].as_u64(),
                    "{by} {name} {cell}: {items} items shown"
                );
            }
            assert!(
                group["cells"].as_object().unwrap().len()
                    == group["counts"].as_object().unwrap().len()
            );
        }
        let full = offline("eval", by);
        let shown = &b["rows"][0]["groups"];
        // (groups withheld, groups shown) per cell
        let mut cells = std::collections::BTreeMap::<String, (u64, u64)>::new();
        for (name, group) in full["groups"].as_object().unwrap() {
            for cell in group["counts"].as_object().unwrap().keys() {
                let e = cells.entry(cell.clone()).or_default();
                if shown[name]["cells"].get(cell).is_none() {
                    e.0 += 1;
                } else {
                    e.1 += 1;
                }
            }
        }
        for (cell, (withheld, open)) in cells {
            assert!(
                withheld == 0 || open == 0,
                "{by} {cell}: {withheld} groups withheld beside {open} shown"
            );
            shown_cells += u64::from(open > 0);
            withheld_cells += u64::from(withheld > 0);
        }
    }
    assert!(
        shown_cells > 0 && withheld_cells > 0,
        "{shown_cells} shown, {withheld_cells} withheld: the checks above checked nothing"
    );
    s.stop().await;

    // With the minimum at 1, the baseline's groups are the offline scorer's exactly.
    let s = with_a_baseline_eval_submission(1).await;
    let (_, g) = s
        .get(&format!("{B}/breakdown?split=eval&by=grounding"))
        .await;
    assert_eq!(g["rows"][0]["groups"], parts.clone(), "{g}");
    // The CSV has a line per group, the 2D and 3D figures in the grounding column.
    let csv = |query: String| {
        let url = s.url(&format!("{B}/breakdown?{query}&format=csv"));
        let client = s.client.clone();
        async move { client.get(url).send().await.unwrap().text().await.unwrap() }
    };
    let shown = csv("split=eval&by=grounding".into()).await;
    for line in shown.lines().skip(1) {
        let fields: Vec<&str> = line.split(',').collect();
        let group = fields[at("group")];
        let value: f64 = fields[at("static.grounding")].parse().unwrap();
        assert_eq!(
            Some(value),
            parts[group]["cells"]["static.grounding"].as_f64(),
            "{line}"
        );
    }
    assert_eq!(shown.lines().count(), 1 + parts.as_object().unwrap().len());

    // Bad requests name the parameter.
    for (query, needle) in [
        ("split=rl", "`by` is required"),
        (
            "by=scene",
            "query parameter `by`: unknown breakdown `scene`",
        ),
        ("by=source&split=test", "query parameter `split`"),
        ("by=source&domain=human", "domain"),
        ("by=source&format=xml", "query parameter `format`"),
    ] {
        let (status, body) = s.get(&format!("{B}/breakdown?{query}")).await;
        assert_eq!(status, 400, "{query}: {body}");
        assert!(body.to_string().contains(needle), "{query}: {body}");
    }
    let (status, _) = s.get("/api/v1/benchmarks/nope/breakdown?by=source").await;
    assert_eq!(status, 404);
    s.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_filtered_eval_board_shows_a_baselines_slice_as_the_breakdown_does() {
    // case-101's eval cells per domain are under 20 items: with the default minimum a
    // baseline's domain slice shows only the cells it holds whole; with 1, every figure of it.
    for (min, shown) in [(20, false), (1, true)] {
        let s = TestServer::start(&[conformance("case-101").join("bundle")], 1, |c| {
            c.quotas.eval_min_breakdown_items = min
        })
        .await;
        let (_, _, reply) = s
            .post(
                &format!("{B}/submissions"),
                Some(&s.tokens[0]),
                &submission_body("case-101", "eval", true, "m"),
            )
            .await;
        s.service
            .set_flags(reply["id"].as_str().unwrap(), Some(true), None)
            .await
            .unwrap();
        let (_, board) = s.get(&format!("{B}/leaderboard?domain=human")).await;
        let (_, b) = s.get(&format!("{B}/breakdown?by=domain")).await;
        let (_, whole) = s.get(&format!("{B}/leaderboard")).await;
        let rows = board["rows"].as_array().unwrap();
        // The slice is the breakdown's group, from the one plan both follow.
        match b["rows"][0]["groups"].get("human") {
            Some(group) => assert_eq!(rows[0]["row"], *group, "{board}"),
            None => assert!(rows.is_empty(), "{board}"),
        }
        if shown {
            assert!(!rows.is_empty(), "{board}");
        }
        // Under 20, a figure of the slice is over 20 items or more, or it is a whole cell (all
        // of whose items are human), which the board publishes anyway.
        for row in rows {
            for (cell, counts) in row["row"]["counts"].as_object().unwrap() {
                let items = counts["items"].as_u64().unwrap();
                let all = whole["rows"][0]["row"]["counts"][cell]["items"].as_u64();
                assert!(
                    items >= min || Some(items) == all,
                    "{cell}: {items} of {all:?}"
                );
                if !shown {
                    assert_eq!(
                        row["row"]["cells"][cell],
                        whole["rows"][0]["row"]["cells"][cell]
                    );
                }
            }
        }
        s.stop().await;
    }
}
