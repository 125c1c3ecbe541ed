//! Properties of the scorer over generated items and predictions (proptest): a prediction equal
//! to its reference scores 1 on every applicable component and on the reward; every score lies
//! in [0, 1]; arbitrary text as a completion and arbitrary JSON as a trace never panic.

use chronograph::domain::*;
use chronograph::metrics::ScoringSet;
use chronograph::metrics::params::MetricParams;
use proptest::prelude::*;
use serde_json::{Value, json};

const WORDS: &[&str] = &[
    "drawer",
    "handle",
    "cabinet",
    "door",
    "kettle",
    "cup",
    "bowl",
    "lamp",
    "switch",
    "knob",
    "oven",
    "fridge",
    "lid",
    "burner",
    "faucet",
    "lever",
    "bottle",
    "toy",
    "microwave",
    "button",
];
const STATES: &[&str] = &[
    "open",
    "closed",
    "on",
    "off",
    "pulled",
    "idle",
    "held",
    "inside drawer",
    "empty",
    "full",
];
const RELATIONS: &[&str] = &[
    "part_of",
    "controls",
    "inside",
    "on_top_of",
    "left_of",
    "next_to",
    "opens_or_closes",
];
const VERBS: &[&str] = &[
    "pull", "push", "open", "close", "turn", "press", "lift", "place",
];

fn name() -> impl Strategy<Value = String> {
    (
        prop::sample::select(WORDS),
        prop::option::of(prop::sample::select(WORDS)),
    )
        .prop_map(|(a, b)| b.map_or_else(|| a.to_string(), |b| format!("{b} {a}")))
}

fn center() -> impl Strategy<Value = Option<[f64; 3]>> {
    prop::option::of((0.0..1.0f64, 0.0..1.0f64, 0.3..3.0f64).prop_map(|(u, v, z)| [u, v, z]))
}

fn node() -> impl Strategy<Value = Node> {
    (name(), prop::sample::select(STATES), center()).prop_map(|(name, state, center)| Node {
        name,
        kind: Some(NodeKind::Object),
        state: state.to_string(),
        center,
    })
}

/// A state's description, nodes, and edges as (source node, target node, relation).
type StateSpec = (String, Vec<Node>, Vec<(usize, usize, &'static str)>);

fn graph_state() -> impl Strategy<Value = StateSpec> {
    (
        name(),
        prop::collection::vec(node(), 1..5),
        prop::collection::vec(
            (0..5usize, 0..5usize, prop::sample::select(RELATIONS)),
            0..4,
        ),
    )
        .prop_map(|(d, nodes, edges)| (format!("{d} scene"), nodes, edges))
}

fn trace() -> impl Strategy<Value = Trace> {
    (
        prop::collection::vec(graph_state(), 1..6),
        prop::collection::vec((prop::sample::select(VERBS), name()), 6),
    )
        .prop_map(|(states, actions)| {
            let n = states.len();
            Trace {
                states: states
                    .into_iter()
                    .enumerate()
                    .map(|(k, (description, nodes, edges))| State {
                        index: k as u64,
                        description,
                        edges: edges
                            .into_iter()
                            .map(|(s, t, r)| Edge {
                                source: nodes[s % nodes.len()].name.clone(),
                                relation: r.to_string(),
                                target: nodes[t % nodes.len()].name.clone(),
                            })
                            .collect(),
                        nodes,
                    })
                    .collect(),
                actions: actions
                    .into_iter()
                    .take(n - 1)
                    .enumerate()
                    .map(|(k, (verb, target))| Action {
                        index: k as u64,
                        verb: verb.to_string(),
                        target,
                    })
                    .collect(),
            }
        })
}

fn evidence() -> impl Strategy<Value = Vec<Evidence>> {
    prop::collection::vec(
        (
            prop::sample::select(
                &[
                    "next_action.target",
                    "state_change.object",
                    "spatial.relation",
                ][..],
            ),
            name(),
        )
            .prop_map(|(label, content)| Evidence {
                label: label.into(),
                content,
            }),
        0..3,
    )
}

/// A multiple-choice item with a reference trace, or a grounding item without one.
fn item() -> impl Strategy<Value = BenchItem> {
    (
        trace(),
        evidence(),
        any::<bool>(),
        0..4usize,
        prop::collection::vec(name(), 4),
        any::<bool>(),
    )
        .prop_map(|(trace, evidence, grounding, answer, choices, three_d)| {
            let (category, setting) = if grounding {
                (Category::Grounding, Setting::Static)
            } else {
                (Category::Action, Setting::History)
            };
            let choices: [String; 4] = std::array::from_fn(|i| format!("{} {i}x", choices[i]));
            let target = if three_d {
                Target::Box3d {
                    min: [0.0, 0.0, 1.0],
                    max: [0.2, 0.2, 1.2],
                }
            } else {
                Target::Box2d {
                    min: [0.4, 0.4],
                    max: [0.6, 0.55],
                }
            };
            BenchItem {
                item: Item {
                    id: "item".into(),
                    sample: "sample".into(),
                    setting,
                    category,
                    template: "prop".into(),
                    question: "?".into(),
                    choices: (!grounding).then_some(choices),
                    answer: (!grounding).then(|| Letter::from_position(answer).unwrap()),
                    target: grounding.then_some(target),
                    input: ItemInput {
                        image_size: Some([640, 480]),
                        ..ItemInput::default()
                    },
                    reference: Some(Reference {
                        trace: (!grounding).then_some(trace),
                        evidence,
                    }),
                },
                split: Split::Rl,
                domain: Domain::Human,
                horizon: Horizon::Short,
            }
        })
}

fn in_unit(v: f64) -> bool {
    (0.0..=1.0).contains(&v)
}

fn assert_bounded(s: &ItemScore) {
    assert!(in_unit(s.answer), "answer {s:?}");
    assert!(in_unit(s.reward), "reward {s:?}");
    for v in [s.format, s.graph].into_iter().flatten() {
        assert!(in_unit(v), "{s:?}");
    }
    if let Some(c) = &s.components {
        for (name, v) in c.applicable() {
            assert!(in_unit(v), "{name} {s:?}");
        }
    }
}

fn score(item: &BenchItem, body: &PredictionBody) -> ItemScore {
    let set = ScoringSet::new(std::slice::from_ref(item), MetricParams::default());
    set.scorer()
        .score(&set.items[0], Some(body), CoordMode::Norm01, None)
}

fn oracle_answer(item: &Item) -> Value {
    match (&item.answer, &item.target) {
        (Some(letter), _) => json!(letter.as_char().to_string()),
        (None, Some(Target::Box2d { .. })) => json!([0.5, 0.5]),
        (None, Some(Target::Box3d { .. })) => json!([0.1, 0.1, 1.1]),
        _ => unreachable!(),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn the_reference_scores_one(item in item(), raw in any::<bool>()) {
        let reference = item.item.reference.clone().unwrap();
        let trace = reference.trace.as_ref().map(|t| serde_json::to_value(t).unwrap());
        let evidence = serde_json::to_value(&reference.evidence).unwrap();
        let answer = oracle_answer(&item.item);
        let body = if raw {
            let answer_text = match &answer { Value::String(s) => s.clone(), other => other.to_string() };
            let graph = trace.as_ref().map_or_else(String::new, |t| format!("<graph>{t}</graph>"));
            PredictionBody::output(format!("{graph}<evidence>{evidence}</evidence><answer>{answer_text}</answer>"))
        } else {
            PredictionBody::Structured { answer: Some(answer), trace, evidence: Some(evidence) }
        };
        let s = score(&item, &body);
        prop_assert_eq!(s.answer, 1.0);
        prop_assert!(s.parsed);
        if let Some(c) = &s.components {
            prop_assert_eq!(s.format, Some(1.0));
            for (name, v) in c.applicable() {
                prop_assert!((v - 1.0).abs() < 1e-12, "{} = {}", name, v);
            }
            prop_assert!((s.graph.unwrap() - 1.0).abs() < 1e-12);
        }
        prop_assert!((s.reward - 1.0).abs() < 1e-12, "reward {}", s.reward);
    }

    #[test]
    fn perturbed_predictions_score_within_unit_interval(item in item(), other in trace(), answer in ".{0,12}", ev in evidence()) {
        let body = PredictionBody::Structured {
            answer: Some(json!(answer)),
            trace: Some(serde_json::to_value(&other).unwrap()),
            evidence: Some(serde_json::to_value(&ev).unwrap()),
        };
        assert_bounded(&score(&item, &body));
    }

    #[test]
    fn arbitrary_completions_never_panic(item in item(), text in ".{0,300}", bytes in prop::collection::vec(any::<u8>(), 0..300)) {
        assert_bounded(&score(&item, &PredictionBody::output(text)));
        assert_bounded(&score(&item, &PredictionBody::output(String::from_utf8_lossy(&bytes))));
        let tags = format!("<graph>{}</graph><answer>{}</answer>", String::from_utf8_lossy(&bytes), "B");
        assert_bounded(&score(&item, &PredictionBody::output(tags)));
    }

    #[test]
    fn arbitrary_json_traces_never_panic(item in item(), doc in json_value(), answer in json_value()) {
        let wrapped = json!({"states": [doc.clone(), {"nodes": [doc.clone()], "edges": [doc.clone()]}], "actions": [doc.clone()]});
        for trace in [doc.clone(), wrapped] {
            let body = PredictionBody::Structured { answer: Some(answer.clone()), trace: Some(trace.clone()), evidence: Some(doc.clone()) };
            assert_bounded(&score(&item, &body));
            let raw = format!("<graph>{trace}</graph><evidence>{doc}</evidence><answer>{answer}</answer>");
            assert_bounded(&score(&item, &PredictionBody::output(raw)));
        }
    }
}

fn json_value() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::from),
        any::<f64>()
            .prop_filter("finite", |f| f.is_finite())
            .prop_map(Value::from),
        any::<i64>().prop_map(Value::from),
        ".{0,10}".prop_map(Value::from),
        prop::sample::select(WORDS).prop_map(Value::from),
    ];
    leaf.prop_recursive(4, 48, 6, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..6).prop_map(Value::Array),
            prop::collection::vec(
                (
                    prop::sample::select(
                        &[
                            "states",
                            "nodes",
                            "edges",
                            "actions",
                            "name",
                            "state",
                            "center",
                            "index",
                            "description",
                            "verb",
                            "target",
                            "source",
                            "relation",
                            "label",
                            "content"
                        ][..]
                    ),
                    inner
                ),
                0..6
            )
            .prop_map(|kv| Value::Object(
                kv.into_iter().map(|(k, v)| (k.to_string(), v)).collect()
            )),
        ]
    })
}
