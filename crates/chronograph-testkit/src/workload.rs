//! The scoring workload: a full evaluation-size submission (1,811 items in the paper's cell
//! counts, about 85% with reference traces of 2–7 states, predictions perturbed, three quarters
//! raw completions), generated deterministically. Shared by `benches/scoring.rs` and
//! `examples/workload.rs` (which writes it out as a bundle and a submission for load tests).

use chronograph::domain::*;
use chronograph::metrics::bootstrap::SplitMix;
use serde_json::{Value, json};

pub fn round3(x: f64) -> f64 {
    (x * 1000.0).round() / 1000.0
}

/// A small deterministic generator over the library's splitmix64, so the bench needs no seed files.
pub struct Rng(SplitMix);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(SplitMix(seed))
    }
    fn next(&mut self) -> u64 {
        self.0.next_u64()
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// A coordinate with the three decimals models and annotations write.
    fn coord(&mut self, lo: f64, span: f64) -> f64 {
        round3(lo + span * self.unit())
    }
    fn pick<'a>(&mut self, xs: &[&'a str]) -> &'a str {
        xs[self.below(xs.len())]
    }
}

const OBJECTS: &[&str] = &[
    "bottom drawer",
    "top drawer",
    "cabinet",
    "fridge",
    "microwave",
    "oven",
    "stove",
    "lamp",
    "faucet",
    "kettle",
    "cup",
    "bowl",
    "toy car",
    "bottle",
    "counter",
    "sink",
    "shelf",
    "pan",
];
const PARTS: &[&str] = &[
    "drawer handle",
    "cabinet door",
    "fridge door",
    "microwave button",
    "oven knob",
    "burner dial",
    "lamp switch",
    "faucet lever",
    "kettle lid",
    "door handle",
];
const STATES: &[&str] = &[
    "closed",
    "open",
    "half open",
    "on",
    "off",
    "idle",
    "pulled",
    "pressed",
    "turned",
    "inside drawer",
    "on counter",
    "held",
    "empty",
    "full",
    "hot",
    "cold",
];
const RELATIONS: &[&str] = &[
    "part_of",
    "controls",
    "opens_or_closes",
    "adjusts",
    "activates",
    "inside",
    "on_top_of",
    "under",
    "left_of",
    "right_of",
    "next_to",
    "in_front_of",
];
const VERBS: &[&str] = &[
    "pull", "push", "open", "close", "turn", "press", "lift", "place", "grasp", "rotate",
];

/// The paper's evaluation cells and their item counts (the demo benchmark's, too).
const CELLS: &[(Setting, Category, usize)] = &chronograph::demo::EVAL_CELLS;

/// A trace that evolves as a ChronoGraph does: each action changes one node's state (and
/// moves it), and now and then adds or removes one edge.
pub fn trace(rng: &mut Rng) -> Trace {
    let n_states = 2 + rng.below(6);
    let n_nodes = 3 + rng.below(4);
    let mut nodes: Vec<Node> = (0..n_nodes)
        .map(|i| Node {
            name: if i % 2 == 0 {
                rng.pick(OBJECTS)
            } else {
                rng.pick(PARTS)
            }
            .to_string(),
            kind: Some(if i % 2 == 0 {
                NodeKind::Object
            } else {
                NodeKind::Part
            }),
            state: rng.pick(STATES).to_string(),
            center: (rng.below(4) > 0).then(|| {
                [
                    rng.coord(0.0, 1.0),
                    rng.coord(0.0, 1.0),
                    rng.coord(0.5, 2.0),
                ]
            }),
        })
        .collect();
    let mut edges: Vec<Edge> = (0..2 + rng.below(3))
        .map(|_| Edge {
            source: nodes[rng.below(nodes.len())].name.clone(),
            relation: rng.pick(RELATIONS).into(),
            target: nodes[rng.below(nodes.len())].name.clone(),
        })
        .collect();
    let mut states = Vec::new();
    let mut actions = Vec::new();
    for k in 0..n_states {
        if k > 0 {
            let moved = rng.below(nodes.len());
            nodes[moved].state = rng.pick(STATES).to_string();
            if let Some(c) = &mut nodes[moved].center {
                c[2] = round3(c[2] - 0.2);
                c[1] = round3(c[1] + 0.05);
            }
            match rng.below(3) {
                0 if edges.len() > 1 => {
                    edges.remove(rng.below(edges.len()));
                }
                1 => edges.push(Edge {
                    source: nodes[moved].name.clone(),
                    relation: rng.pick(RELATIONS).into(),
                    target: nodes[rng.below(nodes.len())].name.clone(),
                }),
                _ => {}
            }
            actions.push(Action {
                index: k as u64 - 1,
                verb: rng.pick(VERBS).into(),
                target: nodes[moved].name.clone(),
            });
        }
        states.push(State {
            index: k as u64,
            description: format!(
                "{} {}, {} {}",
                nodes[0].name, nodes[0].state, nodes[1].name, nodes[1].state
            ),
            nodes: nodes.clone(),
            edges: edges.clone(),
        });
    }
    Trace { states, actions }
}

pub fn items(rng: &mut Rng) -> Vec<BenchItem> {
    let mut out = Vec::new();
    for &(setting, category, count) in CELLS {
        for _ in 0..count {
            let id = format!("cgb-{:06}", out.len());
            let grounding = category == Category::Grounding;
            let with_trace = rng.below(100) < 85;
            out.push(BenchItem {
                item: Item {
                    id,
                    sample: "s".into(),
                    setting,
                    category,
                    template: "bench".into(),
                    question: "Which part should be acted on next?".into(),
                    choices: (!grounding)
                        .then(|| std::array::from_fn(|_| rng.pick(PARTS).to_string())),
                    answer: (!grounding).then(|| Letter::from_position(rng.below(4)).unwrap()),
                    target: grounding.then_some(Target::Box2d {
                        min: [0.4, 0.4],
                        max: [0.6, 0.55],
                    }),
                    input: ItemInput {
                        image_size: Some([1920, 1080]),
                        ..ItemInput::default()
                    },
                    reference: with_trace.then(|| Reference {
                        trace: Some(trace(rng)),
                        evidence: vec![Evidence {
                            label: "next_action.target".into(),
                            content: rng.pick(PARTS).into(),
                        }],
                    }),
                },
                split: Split::Eval,
                domain: Domain::Human,
                horizon: Horizon::Short,
            });
        }
    }
    out
}

/// A model's prediction: the reference perturbed (renamed nodes, dropped and duplicated
/// states, jittered centres, wrong verbs), as a raw completion or as structured fields.
pub fn prediction(rng: &mut Rng, item: &Item) -> PredictionBody {
    let answer = if item.target.is_some() {
        json!([rng.coord(0.3, 0.4), rng.coord(0.3, 0.4)])
    } else {
        json!(["A", "B", "C", "D"][rng.below(4)])
    };
    let trace = item
        .reference
        .as_ref()
        .and_then(|r| r.trace.clone())
        .map(|mut t| {
            for s in &mut t.states {
                for n in &mut s.nodes {
                    if rng.below(10) == 0 {
                        n.name = rng.pick(OBJECTS).into();
                    }
                    if rng.below(6) == 0 {
                        n.state = rng.pick(STATES).into();
                    }
                    if let Some(c) = &mut n.center {
                        c[0] = round3(c[0] + 0.05 * (rng.unit() - 0.5));
                        c[2] = round3(c[2] + 0.2 * (rng.unit() - 0.5));
                    }
                }
            }
            for a in &mut t.actions {
                if rng.below(5) == 0 {
                    a.verb = rng.pick(VERBS).into();
                }
            }
            match rng.below(8) {
                0 if t.states.len() > 2 => {
                    t.states.remove(1);
                    t.actions.pop();
                }
                1 => {
                    let dup = t.states[0].clone();
                    t.states.insert(0, dup);
                }
                _ => {}
            }
            serde_json::to_value(&t).unwrap()
        });
    if rng.below(4) > 0 {
        let graph = trace.map_or_else(String::new, |t| {
            format!("<think>Looking at the frames.</think><graph>\n```json\n{t}\n```\n</graph>")
        });
        let answer = match answer {
            Value::String(s) => format!("The answer is {s}."),
            other => other.to_string(),
        };
        PredictionBody::output(format!(
            "{graph}<evidence>[{{\"label\": \"next_action.target\", \"content\": \"drawer handle\"}}]</evidence><answer>{answer}</answer>"
        ))
    } else {
        PredictionBody::Structured {
            answer: Some(answer),
            trace,
            evidence: None,
        }
    }
}
