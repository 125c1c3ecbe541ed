//! The evaluation protocol (issue 8): the prompt and the scorer can never drift apart. For every
//! prompt style, every question template of the demo benchmark and every (setting, category)
//! cell, a completion written in exactly the form the rendered prompt asks for (its reply
//! skeleton filled from the item's reference) is read back by the scorer as parsed, with the
//! right answer and, for the graph style, format 1. And the text is the same over HTTP, gRPC and
//! the offline command line.

use chronograph_testkit as common;

use chronograph::demo;
use chronograph::domain::{BenchItem, Category, CoordMode, Item, Setting, Target};
use chronograph::grpc::pb;
use chronograph::metrics::params::MetricParams;
use chronograph::metrics::{ScoringSet, completion::read_completion};
use chronograph::protocol::{self, Dims, Style};
use common::TestServer;
use std::collections::{BTreeMap, BTreeSet, HashMap};

/// The marker line after which every prompt shows its reply skeleton.
const SKELETON: &str = "Reply in exactly this form";

/// The point a perfect answer gives: the centre of the target box, in `mode`.
fn centre(target: &Target, mode: CoordMode, size: Option<[u32; 2]>) -> String {
    match target {
        Target::Box2d { min, max } => {
            let (u, v) = ((min[0] + max[0]) / 2.0, (min[1] + max[1]) / 2.0);
            let (x, y) = match mode {
                CoordMode::Norm01 => (u, v),
                CoordMode::Rel1000 => (u * 1000.0, v * 1000.0),
                CoordMode::Pixels => {
                    let [w, h] = size.expect("pixel prompts need an image size");
                    (u * f64::from(w), v * f64::from(h))
                }
            };
            format!("[{x}, {y}]")
        }
        Target::Box3d { min, max } => format!(
            "[{}, {}, {}]",
            (min[0] + max[0]) / 2.0,
            (min[1] + max[1]) / 2.0,
            (min[2] + max[2]) / 2.0
        ),
    }
}

/// The reply the prompt asks for, filled in from the item's truth.
fn reply(prompt: &str, item: &Item, mode: CoordMode) -> String {
    let (_, tail) = prompt
        .split_once(SKELETON)
        .unwrap_or_else(|| panic!("{}: no reply skeleton in\n{prompt}", item.id));
    let skeleton = tail
        .split_once('\n')
        .expect("the skeleton follows the marker")
        .1;
    let dims = item.target.as_ref().map(Dims::of);
    let slot = format!("<answer>{}</answer>", protocol::answer_slot(dims, mode));
    assert!(
        skeleton.contains(&slot),
        "{}: the skeleton has no {slot}:\n{skeleton}",
        item.id
    );
    let answer = match (&item.answer, &item.target) {
        (Some(letter), _) => letter.as_char().to_string(),
        (None, Some(t)) => centre(t, mode, item.input.image_size),
        (None, None) => unreachable!("validated items have an answer or a target"),
    };
    let reference = item.reference.clone().unwrap_or_default();
    let trace = serde_json::to_string(&reference.trace).unwrap();
    let evidence = serde_json::to_string(&reference.evidence).unwrap();
    skeleton
        .replace(&slot, &format!("<answer>{answer}</answer>"))
        .replace(
            "your step-by-step reasoning",
            "The frames show the drawer; so the answer follows.",
        )
        .replace("the ChronoGraph as one JSON object", &trace)
        .replace("the evidence as a JSON array", &evidence)
}

fn bench_items(bundle: &demo::DemoBundle) -> Vec<BenchItem> {
    let samples: HashMap<&str, &chronograph::domain::Sample> =
        bundle.samples.iter().map(|s| (s.id.as_str(), s)).collect();
    bundle
        .items
        .iter()
        .map(|item| {
            let s = samples[item.sample.as_str()];
            BenchItem {
                item: item.clone(),
                split: s.split,
                domain: s.domain,
                horizon: s.horizon,
            }
        })
        .collect()
}

#[test]
fn every_style_template_and_cell_round_trips_through_the_scorer() {
    let bundle = demo::generate(demo::DEFAULT_SEED);
    let all = bench_items(&bundle);
    // Up to three items of every question template, with and without a reference trace.
    let mut per_template: BTreeMap<&str, Vec<&BenchItem>> = BTreeMap::new();
    for b in &all {
        let picked = per_template.entry(b.item.template.as_str()).or_default();
        if picked.len() < 3 {
            picked.push(b);
        }
    }
    assert!(per_template.len() >= 40, "{} templates", per_template.len());
    let chosen: Vec<BenchItem> = per_template
        .values()
        .flatten()
        .map(|b| (*b).clone())
        .collect();
    let set = ScoringSet::new(&chosen, MetricParams::default());
    let mut scorer = set.scorer();
    let mut cells: BTreeSet<(Setting, Category)> = BTreeSet::new();
    let mut checked = 0;
    for (b, scoring) in chosen.iter().zip(&set.items) {
        let item = &b.item;
        cells.insert((item.setting, item.category));
        let modes: &[CoordMode] = if item.is_grounding() {
            &[CoordMode::Norm01, CoordMode::Rel1000, CoordMode::Pixels]
        } else {
            &[CoordMode::Norm01]
        };
        for style in Style::ALL {
            for &mode in modes {
                let prompt = protocol::render(
                    item,
                    style,
                    mode,
                    protocol::Context {
                        domain: b.domain,
                        dims: item.target.as_ref().map(Dims::of),
                        fps: None,
                        media_url: &|p| p.to_string(),
                    },
                );
                let output = reply(&prompt.text, item, mode);
                let completion = read_completion(&output);
                let body = chronograph::domain::PredictionBody::Output {
                    output: output.clone(),
                };
                let score = scorer.score(scoring, Some(&body), mode, None);
                let what = format!("{} {} {style} {mode}:\n{output}", item.id, item.template);
                assert!(score.parsed, "unparsed: {what}");
                assert!(
                    (score.answer - 1.0).abs() < 1e-9,
                    "answer {}: {what}",
                    score.answer
                );
                if style == Style::Graph && scoring.reference.is_some() {
                    assert!(completion.trace().is_some(), "no trace read: {what}");
                    assert_eq!(score.format, Some(1.0), "format: {what}");
                }
                checked += 1;
            }
        }
    }
    assert_eq!(cells.len(), 13, "cells covered: {cells:?}");
    eprintln!(
        "{checked} completions over {} templates round-tripped",
        per_template.len()
    );
}

#[test]
fn media_follow_the_protocol() {
    let bundle = demo::generate(demo::DEFAULT_SEED);
    // The demo's samples are at the protocol's 4 FPS; a sample's own rate is what is stated.
    for (b, fps) in bench_items(&bundle)
        .iter()
        .step_by(97)
        .zip([Some(4.0), Some(2.5), None].into_iter().cycle())
    {
        let p = protocol::render(
            &b.item,
            Style::Direct,
            CoordMode::Norm01,
            protocol::Context {
                domain: b.domain,
                dims: b.item.target.as_ref().map(Dims::of),
                fps,
                media_url: &|p| p.to_string(),
            },
        );
        let paths: Vec<&str> = p.media.iter().map(|m| m.path.as_str()).collect();
        match b.item.setting {
            Setting::Static => {
                assert_eq!(paths, vec![b.item.input.image.as_deref().unwrap()]);
            }
            Setting::Understanding | Setting::History => {
                let frames: Vec<&str> = b.item.input.frames.iter().map(String::as_str).collect();
                assert_eq!(paths, frames);
                let rate = if fps == Some(2.5) { "2.5" } else { "4" };
                let said = format!("at {rate} frames per second");
                assert!(p.text.contains(&said), "{}", p.text);
            }
        }
    }
}

#[test]
fn the_rendered_examples_in_the_docs_are_current() {
    let docs =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/protocol.md")).unwrap();
    let bundle = demo::generate(demo::DEFAULT_SEED);
    let all = bench_items(&bundle);
    let render = |id: &str, style: Style, mode: CoordMode| {
        let b = all.iter().find(|b| b.item.id == id).unwrap();
        protocol::render(
            &b.item,
            style,
            mode,
            protocol::Context {
                domain: b.domain,
                dims: b.item.target.as_ref().map(Dims::of),
                fps: None,
                media_url: &|p| p.to_string(),
            },
        )
        .text
    };
    let mut examples: Vec<String> = Style::ALL
        .iter()
        .map(|&style| render("cgd-00943", style, CoordMode::Norm01))
        .collect();
    examples.push(render("cgd-00172", Style::Direct, CoordMode::Pixels));
    examples.push(render("cgd-00171", Style::Direct, CoordMode::Norm01));
    for text in examples {
        assert!(
            docs.contains(&format!("```text\n{text}\n```")),
            "docs/protocol.md does not show, as rendered now:\n{text}"
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_text_is_the_same_over_http_grpc_and_the_command_line() {
    let case = common::conformance("case-101").join("bundle");
    let s = TestServer::start(std::slice::from_ref(&case), 0, |_| {}).await;
    let bundle = chronograph::bundle::load(&case).unwrap();
    // One item of every cell and split, grounding ones in every convention.
    let mut seen = BTreeSet::new();
    let picked: Vec<&BenchItem> = bundle
        .items
        .iter()
        .filter(|b| seen.insert((b.split, b.item.setting, b.item.category)))
        .collect();
    assert!(picked.iter().any(|b| b.item.is_grounding()));
    let mut grpc = pb::benchmark_service_client::BenchmarkServiceClient::connect(s.grpc.clone())
        .await
        .unwrap();
    for b in picked {
        for style in Style::ALL {
            for mode in [CoordMode::Norm01, CoordMode::Pixels] {
                let path = format!(
                    "/api/v1/benchmarks/cgtest/items/{}/prompt?style={style}&coord_mode={mode}",
                    b.item.id
                );
                let (code, http) = s.get(&path).await;
                assert_eq!(code, 200, "{path}: {http}");
                let got = grpc
                    .get_item(pb::GetItemRequest {
                        benchmark: "cgtest".into(),
                        id: b.item.id.clone(),
                        prompt_style: Some(style.to_string()),
                        coord_mode: Some(mode.to_string()),
                        version: Default::default(),
                    })
                    .await
                    .unwrap()
                    .into_inner()
                    .prompt
                    .expect("a prompt when asked");
                let cli = std::process::Command::new(env!("CARGO_BIN_EXE_chronograph"))
                    .args(["prompt", "--bundle"])
                    .arg(&case)
                    .args(["--item", &b.item.id, "--style", style.as_str()])
                    .args(["--coord-mode", mode.as_str(), "--json"])
                    .output()
                    .unwrap();
                assert!(
                    cli.status.success(),
                    "{}",
                    String::from_utf8_lossy(&cli.stderr)
                );
                let offline: serde_json::Value = serde_json::from_slice(&cli.stdout).unwrap();
                assert_eq!(http["text"], offline["text"], "{path}");
                assert_eq!(http["media"], offline["media"], "{path}");
                assert_eq!(http["text"].as_str().unwrap(), got.text, "{path}");
                assert_eq!(http["version"].as_str().unwrap(), got.version);
                let urls: Vec<&str> = http["media"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|m| m["url"].as_str().unwrap())
                    .collect();
                let grpc_urls: Vec<&str> = got.media.iter().map(|m| m.url.as_str()).collect();
                assert_eq!(urls, grpc_urls);
                // Eval prompts carry no truth: neither the letter nor the box.
                if b.split == chronograph::domain::Split::Eval {
                    assert!(http.get("answer").is_none() && http.get("target").is_none());
                }
            }
        }
    }
    // The stream carries a prompt on every item when asked, and none otherwise.
    let mut stream = grpc
        .list_items(pb::ListItemsRequest {
            benchmark: "cgtest".into(),
            split: Some("eval".into()),
            prompt_style: Some("graph".into()),
            ..Default::default()
        })
        .await
        .unwrap()
        .into_inner();
    let mut n = 0;
    while let Some(item) = stream.message().await.unwrap() {
        let p = item.prompt.expect("a prompt on every item");
        assert!(p.text.contains("<graph>"));
        n += 1;
    }
    assert!(n > 0);
    // Bad parameters are 400 / INVALID_ARGUMENT naming them.
    let id = &bundle.items[0].item.id;
    let (code, body) = s
        .get(&format!(
            "/api/v1/benchmarks/cgtest/items/{id}/prompt?style=cot"
        ))
        .await;
    assert_eq!(code, 400, "{body}");
    assert!(body["error"]["message"].as_str().unwrap().contains("style"));
    let (code, _) = s
        .get(&format!(
            "/api/v1/benchmarks/cgtest/items/{id}/prompt?coord=pixels"
        ))
        .await;
    assert_eq!(code, 400);
    let (code, _) = s.get("/api/v1/benchmarks/cgtest/items/nope/prompt").await;
    assert_eq!(code, 404);
    let bad = grpc
        .get_item(pb::GetItemRequest {
            benchmark: "cgtest".into(),
            id: id.clone(),
            prompt_style: None,
            coord_mode: Some("pixels".into()),
            version: Default::default(),
        })
        .await
        .unwrap_err();
    assert_eq!(bad.code(), tonic::Code::InvalidArgument);
    s.stop().await;
}
