//! The built-in demo benchmark: procedurally generated ChronoGraphs of household interactions,
//! VQA items derived from them by the template engine, a rendered frame per graph state, and
//! baseline predictions (docs/server.md).
//!
//! `generate(seed)` is pure and deterministic: the same seed gives the same bundle, byte for byte.
//! Its `eval` split has the paper's item count in every (setting, category) cell and its 202
//! samples (129 human, 73 robot); `sft` and `rl` hold 20% and 68% of all items, `eval` 12%. Splits
//! are disjoint by household. `write` lays the bundle out as docs/data.md § A benchmark bundle
//! describes, with the baselines' predictions beside it in `baselines/`.

pub mod camera;
pub mod render;
pub mod templates;
pub mod world;

use chronograph_core::domain::record::{ItemInput, SampleMedia, Target};
use chronograph_core::domain::{
    BenchmarkInfo, Category, Domain, Evidence, Horizon, Item, Letter, Reference, Sample, Setting,
    Split, State, Trace,
};
use chronograph_core::metrics::text::choice_key;
use rand::rngs::ChaCha8Rng;
use rand::seq::{IndexedRandom, SliceRandom};
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;
use serde_json::{Value, json};
use std::path::Path;
use templates::{Body, TEMPLATES, View};
use world::{Episode, Household};

/// The seed of the demo that `serve` loads.
pub const DEFAULT_SEED: u64 = 2026;

/// The benchmark id of the demo.
pub const BENCHMARK_ID: &str = "chronograph-demo";

/// The paper's evaluation set, item counts per (setting, category).
pub const EVAL_CELLS: [(Setting, Category, usize); 13] = [
    (Setting::Understanding, Category::Action, 258),
    (Setting::Understanding, Category::Affordance, 62),
    (Setting::Understanding, Category::Spatial, 184),
    (Setting::Understanding, Category::StateChange, 194),
    (Setting::History, Category::Action, 41),
    (Setting::History, Category::Affordance, 37),
    (Setting::History, Category::Spatial, 96),
    (Setting::History, Category::StateChange, 34),
    (Setting::Static, Category::Action, 144),
    (Setting::Static, Category::Affordance, 93),
    (Setting::Static, Category::Spatial, 211),
    (Setting::Static, Category::StateChange, 58),
    (Setting::Static, Category::Grounding, 399),
];

/// Items and samples (human, robot) per split: eval as in the paper; sft and rl in the
/// paper's proportions (20% / 68% / 12% of 15,092 items), at the eval split's items per sample.
pub const SPLITS: [(Split, usize, usize, usize); 3] = [
    (Split::Eval, 1811, 129, 73),
    (Split::Sft, 3018, 216, 121),
    (Split::Rl, 10263, 733, 412),
];

/// Samples per household, about.
const SAMPLES_PER_HOUSEHOLD: usize = 9;

/// A baseline model of the demo leaderboard.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Baseline {
    Oracle,
    Random,
    AlwaysA,
    Noisy,
}

impl Baseline {
    pub const ALL: [Baseline; 4] = [
        Baseline::Oracle,
        Baseline::Random,
        Baseline::AlwaysA,
        Baseline::Noisy,
    ];

    /// The file stem in `baselines/` and the model name on the leaderboard.
    pub fn file(self) -> &'static str {
        match self {
            Baseline::Oracle => "oracle",
            Baseline::Random => "random",
            Baseline::AlwaysA => "always-a",
            Baseline::Noisy => "noisy",
        }
    }

    pub fn model_name(self) -> &'static str {
        match self {
            Baseline::Oracle => "Oracle (reference)",
            Baseline::Random => "Random choice",
            Baseline::AlwaysA => "Always A",
            Baseline::Noisy => "Noisy oracle (p=0.6)",
        }
    }

    pub fn description(self) -> &'static str {
        match self {
            Baseline::Oracle => {
                "answers with the reference answer, trace and evidence: the ceiling of every figure"
            }
            Baseline::Random => {
                "a uniformly random letter, a random point for grounding, no graph (seeded)"
            }
            Baseline::AlwaysA => "always answers A, and the image centre for grounding, no graph",
            Baseline::Noisy => {
                "right with probability 0.6 (else a random wrong letter), the reference trace perturbed: centres jittered, edges dropped, states swapped, the last state sometimes cut"
            }
        }
    }
}

/// The generated bundle, in memory.
#[derive(Clone, Debug)]
pub struct DemoBundle {
    pub seed: u64,
    pub info: BenchmarkInfo,
    pub samples: Vec<Sample>,
    pub items: Vec<Item>,
    /// Media files: bundle-relative path and PNG bytes, in path order.
    pub media: Vec<(String, Vec<u8>)>,
    /// Where each item came from, in item order.
    pub provenance: Vec<Provenance>,
    /// The baselines' eval-split predictions, one JSON record per eval item.
    pub baselines: Vec<(Baseline, Vec<Value>)>,
}

/// How an item was made: template, subject and view, for re-deriving its truth.
#[derive(Clone, Debug, PartialEq)]
pub struct Provenance {
    pub template: &'static str,
    pub subject: String,
    /// "Now" in the sample's graph: the clip end (understanding) or the current state.
    pub t: usize,
    pub split: Split,
    pub horizon: Horizon,
    pub domain: Domain,
}

/// One sample as generated, before items are drawn from it.
struct Generated {
    sample: Sample,
    episode: Episode,
    frames: Vec<String>,
    media: Vec<(String, Vec<u8>)>,
}

fn sub_rng(seed: u64, stream: u64, index: u64) -> ChaCha8Rng {
    // SplitMix64's finalizer over the three numbers: independent generators per use.
    let mut z = seed
        ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ index.wrapping_mul(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ChaCha8Rng::seed_from_u64(z ^ (z >> 31))
}

fn household_id(domain: Domain, n: usize) -> String {
    match domain {
        Domain::Human => format!("P{:02}-kitchen", n + 1),
        Domain::Robot => format!("robocasa-{:03}", n + 1),
    }
}

fn pick_horizon(rng: &mut ChaCha8Rng) -> Horizon {
    let x: f64 = rng.random();
    if x < 0.3 {
        Horizon::Atomic
    } else if x < 0.75 {
        Horizon::Short
    } else {
        Horizon::Long
    }
}

/// The reference trace of states `range`, re-indexed from 0.
fn slice(trace: &Trace, from: usize, to: usize) -> Trace {
    let states: Vec<State> = trace.states[from..=to]
        .iter()
        .enumerate()
        .map(|(k, s)| State {
            index: k as u64,
            ..s.clone()
        })
        .collect();
    let actions = trace.actions[from..to]
        .iter()
        .enumerate()
        .map(|(k, a)| chronograph_core::domain::Action {
            index: k as u64,
            ..a.clone()
        })
        .collect();
    Trace { states, actions }
}

/// The reference trace and input frame count of an item of `setting` at `t`.
pub fn view_trace(graph: &Trace, setting: Setting, t: usize) -> (Trace, usize) {
    let last = graph.states.len() - 1;
    match setting {
        Setting::Understanding => (slice(graph, 0, t), t + 1),
        Setting::History => (graph.clone(), t + 1),
        Setting::Static => (slice(graph, t, last), 0),
    }
}

/// The "now" values an item of `setting` may have in a graph of `n` states.
fn times(setting: Setting, n: usize) -> std::ops::Range<usize> {
    match setting {
        Setting::Understanding => 1..n,
        Setting::History | Setting::Static => 0..n.saturating_sub(1),
    }
}

/// Draws the four choices of an ask: the answer at a random position and three distractors
/// from the pools, none of which is true under the graph and no two alike.
pub fn choices(
    truths: &[String],
    pools: &[Vec<String>],
    rng: &mut ChaCha8Rng,
) -> Option<([String; 4], Letter)> {
    let answers = templates::answerable(truths);
    let answer = (*answers.choose(rng)?).clone();
    let blocked = templates::blocked_keys(truths);
    let mut taken = vec![choice_key(&answer)];
    if taken[0].is_empty() {
        return None;
    }
    let mut picked = Vec::new();
    for pool in pools {
        let mut pool = pool.clone();
        pool.shuffle(rng);
        for option in pool {
            if picked.len() == 3 {
                break;
            }
            let key = choice_key(&option);
            if key.is_empty() || blocked.contains(&key) || taken.contains(&key) {
                continue;
            }
            taken.push(key);
            picked.push(option);
        }
    }
    if picked.len() < 3 {
        return None;
    }
    let at = rng.random_range(0..4);
    picked.insert(at, answer);
    let letter = Letter::from_position(at)?;
    let [a, b, c, d]: [String; 4] = picked.try_into().ok()?;
    Some(([a, b, c, d], letter))
}

/// One item drawn from a sample, without its id.
struct Drawn {
    sample: usize,
    item: Item,
    provenance: Provenance,
}

/// Tries to make an item of `template` at `t` from a generated sample.
fn draw(
    g: &Generated,
    index: usize,
    template: &'static templates::Template,
    t: usize,
    used: &mut Vec<(&'static str, usize, String)>,
    rng: &mut ChaCha8Rng,
) -> Option<Drawn> {
    let graph = &g.episode.trace;
    let (reference, frames) = view_trace(graph, template.setting, t);
    let view = View::of(&reference, template.setting, frames);
    let mut asks: Vec<templates::Ask> = (template.ask)(&view)
        .into_iter()
        .filter(|a| !used.contains(&(template.id, t, a.subject.clone())))
        .collect();
    asks.shuffle(rng);
    for ask in asks {
        let (choices_, answer, target) = match &ask.body {
            Body::Choice { truths, pools } => {
                let Some((c, l)) = choices(truths, pools, rng) else {
                    continue;
                };
                (Some(c), Some(l), None)
            }
            Body::Ground(target) => (None, None, Some(target.clone())),
        };
        used.push((template.id, t, ask.subject.clone()));
        let goal = (template.setting != Setting::Understanding).then(|| g.sample.goal.clone());
        let input = match template.setting {
            Setting::Static => ItemInput {
                image: Some(g.frames[t].clone()),
                image_size: Some([camera::WIDTH, camera::HEIGHT]),
                frames: vec![],
                goal,
            },
            _ => ItemInput {
                image: None,
                image_size: Some([camera::WIDTH, camera::HEIGHT]),
                frames: g.frames[..frames].to_vec(),
                goal,
            },
        };
        let item = Item {
            id: String::new(),
            sample: g.sample.id.clone(),
            setting: template.setting,
            category: template.category,
            template: template.id.into(),
            question: ask.question.clone(),
            choices: choices_,
            answer,
            target,
            input,
            reference: Some(Reference {
                trace: Some(reference.clone()),
                evidence: ask.evidence.clone(),
            }),
        };
        return Some(Drawn {
            sample: index,
            item,
            provenance: Provenance {
                template: template.id,
                subject: ask.subject,
                t,
                split: g.sample.split,
                horizon: g.sample.horizon,
                domain: g.sample.domain,
            },
        });
    }
    None
}

/// Per-cell quotas of a split of `total` items, in the eval split's proportions (largest
/// remainder, so that they sum to `total`).
pub fn quotas(total: usize) -> Vec<(Setting, Category, usize)> {
    let eval: usize = EVAL_CELLS.iter().map(|c| c.2).sum();
    let mut out: Vec<(Setting, Category, usize, usize)> = EVAL_CELLS
        .iter()
        .map(|&(s, c, n)| (s, c, n * total / eval, (n * total) % eval))
        .collect();
    let short = total - out.iter().map(|c| c.2).sum::<usize>();
    let mut order: Vec<usize> = (0..out.len()).collect();
    order.sort_by(|&a, &b| out[b].3.cmp(&out[a].3).then(a.cmp(&b)));
    for &i in order.iter().take(short) {
        out[i].2 += 1;
    }
    out.into_iter().map(|(s, c, n, _)| (s, c, n)).collect()
}

/// Generates the samples of one split, in parallel but deterministically.
fn generate_split(
    seed: u64,
    split: Split,
    human: usize,
    robot: usize,
    first_household: &mut [usize; 2],
) -> Vec<Generated> {
    let specs = sample_specs(human, robot, first_household);
    let built = build_households(seed, &specs);
    specs
        .par_iter()
        .map(|&spec| generate_sample(seed, split, &built, spec))
        .collect()
}

/// Which sample of which household each sample of a split is, as `(domain, household, k)`:
/// `count` samples per domain spread over fresh households (numbered on from
/// `first_household`), ordered by domain, household and k.
fn sample_specs(
    human: usize,
    robot: usize,
    first_household: &mut [usize; 2],
) -> Vec<(Domain, usize, usize)> {
    let mut specs = Vec::new();
    for (domain, count) in [(Domain::Human, human), (Domain::Robot, robot)] {
        let d = usize::from(domain == Domain::Robot);
        let households = count.div_ceil(SAMPLES_PER_HOUSEHOLD).max(1);
        let base = first_household[d];
        first_household[d] += households;
        for i in 0..count {
            specs.push((domain, base + i % households, i / households));
        }
    }
    specs.sort_by_key(|&(d, h, k)| (d == Domain::Robot, h, k));
    specs
}

/// The households the specs name, each from its own generator.
fn build_households(seed: u64, specs: &[(Domain, usize, usize)]) -> Vec<Household> {
    let households: Vec<(Domain, usize)> = {
        let mut v: Vec<(Domain, usize)> = specs.iter().map(|&(d, h, _)| (d, h)).collect();
        v.dedup();
        v
    };
    households
        .par_iter()
        .map(|&(domain, h)| {
            let stream = if domain == Domain::Human { 1 } else { 2 };
            let mut rng = sub_rng(seed, stream, h as u64);
            world::household(household_id(domain, h), domain, &mut rng)
        })
        .collect()
}

/// Sample k of household h: its episode, drawn from its own generator, and its frames.
fn generate_sample(
    seed: u64,
    split: Split,
    built: &[Household],
    (domain, h, k): (Domain, usize, usize),
) -> Generated {
    let house = built
        .iter()
        .find(|x| x.domain == domain && x.id == household_id(domain, h))
        .unwrap_or(&built[0]);
    let stream = 10 + u64::from(domain == Domain::Robot);
    let mut rng = sub_rng(seed, stream, ((h as u64) << 16) | k as u64);
    let episode = draw_episode(house, &mut rng);
    let id = format!("{}/{}-{:04}", house.source, house.id, k + 1);
    let dir = format!("media/{}/{:04}", house.id, k + 1);
    let media: Vec<(String, Vec<u8>)> = episode
        .trace
        .states
        .iter()
        .enumerate()
        .map(|(i, s)| {
            (
                format!("{dir}/{i:03}.png"),
                render::frame(s, &episode.looks),
            )
        })
        .collect();
    let frames: Vec<String> = media.iter().map(|(p, _)| p.clone()).collect();
    Generated {
        sample: Sample {
            id,
            split,
            source: house.source.into(),
            domain,
            scene: house.id.clone(),
            goal: episode.goal.clone(),
            horizon: episode.horizon,
            media: Some(SampleMedia {
                video: None,
                fps: Some(4.0),
                frames: frames.clone(),
            }),
            graph: Some(episode.trace.clone()),
        },
        episode,
        frames,
        media,
    }
}

/// An episode of a household, of a drawn horizon; after every 40 failed attempts the horizon
/// steps down, so that a household that cannot give a long episode gives a shorter one.
fn draw_episode(house: &Household, rng: &mut ChaCha8Rng) -> Episode {
    let mut horizon = pick_horizon(rng);
    for attempt in 0..200 {
        if attempt % 40 == 39 {
            horizon = match horizon {
                Horizon::Long => Horizon::Short,
                _ => Horizon::Atomic,
            };
        }
        let extra = rng.random_range(0..=1);
        if let Some(e) = world::episode(house, horizon, extra, rng) {
            return e;
        }
    }
    // Every household can open or close something, so an atomic episode always exists.
    Episode {
        goal: String::new(),
        horizon: Horizon::Atomic,
        trace: Trace {
            states: vec![],
            actions: vec![],
        },
        looks: vec![],
    }
}

/// Draws a split's items from its samples, cell by cell, round robin over the samples.
fn draw_items(seed: u64, split: Split, samples: &[Generated], total: usize) -> Vec<Drawn> {
    let mut rng = sub_rng(seed, 20 + split as u64, 0);
    let mut used: Vec<Vec<(&'static str, usize, String)>> = vec![Vec::new(); samples.len()];
    // On eval each sample has one moment (docs/data.md § Outcome frames): its planning items
    // are at it and its understanding items over clips that end at it or before, so that no
    // eval item lists a frame after it, which is the planning items' outcome.
    let moments: Vec<Option<usize>> = samples
        .iter()
        .enumerate()
        .map(|(i, g)| {
            (split == Split::Eval).then(|| {
                let n = g.episode.trace.states.len();
                let mut rng = sub_rng(seed, 30, i as u64);
                // Within the episode, so that it has items of both kinds; an atomic one (two
                // states) is either for planning (at 0) or for understanding (at 1).
                if n >= 3 {
                    rng.random_range(1..=n - 2)
                } else {
                    rng.random_range(0..n.max(1))
                }
            })
        })
        .collect();
    let mut out = Vec::new();
    for (setting, category, quota) in quotas(total) {
        let cell_templates: Vec<&'static templates::Template> = TEMPLATES
            .iter()
            .filter(|t| t.setting == setting && t.category == category)
            .collect();
        // Each sample's candidates: (template, t), shuffled, templates interleaved.
        let mut queues: Vec<Vec<(&'static templates::Template, usize)>> = samples
            .iter()
            .zip(&moments)
            .map(|(g, moment)| {
                let mut q: Vec<(&'static templates::Template, usize)> = Vec::new();
                let n = g.episode.trace.states.len();
                let at = |t: usize| {
                    moment.is_none_or(|m| match setting {
                        Setting::Understanding => t <= m,
                        Setting::History | Setting::Static => t == m,
                    })
                };
                for t in times(setting, n).filter(|&t| at(t)) {
                    for &tpl in &cell_templates {
                        q.push((tpl, t));
                        // A template may ask about several subjects of one view.
                        q.push((tpl, t));
                    }
                }
                q.shuffle(&mut rng);
                q
            })
            .collect();
        let mut order: Vec<usize> = (0..samples.len()).collect();
        order.shuffle(&mut rng);
        let mut got = 0;
        while got < quota {
            let mut progress = false;
            for &s in &order {
                if got == quota {
                    break;
                }
                while let Some((tpl, t)) = queues[s].pop() {
                    if let Some(d) = draw(&samples[s], s, tpl, t, &mut used[s], &mut rng) {
                        out.push(d);
                        got += 1;
                        progress = true;
                        break;
                    }
                }
            }
            if !progress {
                break;
            }
        }
    }
    out.sort_by_key(|d| d.sample);
    out
}

/// The demo bundle of a seed.
pub fn generate(seed: u64) -> DemoBundle {
    let mut first_household = [0usize; 2];
    let mut samples = Vec::new();
    let mut items = Vec::new();
    let mut provenance = Vec::new();
    let mut media = Vec::new();
    for (split, total, human, robot) in SPLITS {
        let generated = generate_split(seed, split, human, robot, &mut first_household);
        let drawn = draw_items(seed, split, &generated, total);
        for d in drawn {
            let mut item = d.item;
            item.id = format!("cgd-{:05}", items.len() + 1);
            items.push(item);
            provenance.push(d.provenance);
        }
        for g in generated {
            media.extend(g.media);
            samples.push(g.sample);
        }
    }
    media.sort_by(|a, b| a.0.cmp(&b.0));
    let version = if seed == DEFAULT_SEED {
        "1.0".to_string()
    } else {
        format!("1.0-seed.{seed}")
    };
    let info = BenchmarkInfo {
        id: BENCHMARK_ID.into(),
        name: "ChronoGraphBench demo".into(),
        version,
        description: format!(
            "Synthetic household interactions generated by `chronograph demo --seed {seed}`: \
             the paper's evaluation-set shape (1,811 items in 13 cells, 202 samples), sft and rl \
             splits in its proportions, one rendered frame per graph state."
        ),
        metrics: chronograph_core::metrics::METRICS_VERSION.into(),
    };
    let mut bundle = DemoBundle {
        seed,
        info,
        samples,
        items,
        media,
        provenance,
        baselines: Vec::new(),
    };
    bundle.baselines = Baseline::ALL
        .iter()
        .map(|&b| (b, baseline_predictions(&bundle, b)))
        .collect();
    bundle
}

/// A perturbed copy of a reference trace: what the noisy baseline writes.
fn perturb(trace: &Trace, rng: &mut ChaCha8Rng) -> Value {
    let mut t = trace.clone();
    if t.states.len() > 1 && rng.random_bool(0.2) {
        t.states.pop();
        t.actions.pop();
    }
    for s in &mut t.states {
        s.edges.retain(|_| !rng.random_bool(0.25));
        for n in &mut s.nodes {
            if let Some(c) = &mut n.center {
                c[0] = ((c[0] + rng.random_range(-0.05..0.05)) * 1000.0).round() / 1000.0;
                c[1] = ((c[1] + rng.random_range(-0.05..0.05)) * 1000.0).round() / 1000.0;
                c[2] = ((c[2] + rng.random_range(-0.15..0.15)) * 1000.0).round() / 1000.0;
            }
            if rng.random_bool(0.15) {
                n.state = world::STATE_VOCAB.choose(rng).unwrap_or(&"").to_string();
            }
        }
    }
    serde_json::to_value(&t).unwrap_or(Value::Null)
}

fn evidence_value(e: &[Evidence]) -> Value {
    serde_json::to_value(e).unwrap_or(Value::Null)
}

/// A baseline's predictions for every eval item, in item order.
pub fn baseline_predictions(bundle: &DemoBundle, baseline: Baseline) -> Vec<Value> {
    let mut rng = sub_rng(bundle.seed, 30 + baseline as u64, 0);
    let mut out = Vec::new();
    for (item, p) in bundle.items.iter().zip(&bundle.provenance) {
        if p.split != Split::Eval {
            continue;
        }
        let reference = item.reference.clone().unwrap_or_default();
        let record = match baseline {
            Baseline::Oracle => oracle_record(item, &reference),
            Baseline::Random => random_record(item, &mut rng),
            Baseline::AlwaysA => always_a_record(item),
            Baseline::Noisy => noisy_record(item, &reference, &mut rng),
        };
        out.push(record);
    }
    out
}

/// The oracle's record: the reference answer, trace and evidence.
fn oracle_record(item: &Item, reference: &Reference) -> Value {
    let answer = match &item.target {
        Some(target) => json!(camera::target_center(target)),
        None => json!(item.answer.map(|l| l.as_char().to_string())),
    };
    json!({
        "item": item.id,
        "answer": answer,
        "trace": reference.trace,
        "evidence": evidence_value(&reference.evidence),
    })
}

/// The random baseline's record: a uniform point or letter, and no trace.
fn random_record(item: &Item, rng: &mut ChaCha8Rng) -> Value {
    match &item.target {
        Some(target) => {
            let point: Vec<f64> = match target {
                Target::Box2d { .. } => vec![rng.random(), rng.random()],
                Target::Box3d { .. } => vec![
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-0.6..0.6),
                    rng.random_range(0.5..3.0),
                ],
            };
            json!({"item": item.id, "answer": point})
        }
        None => {
            let letter = ['A', 'B', 'C', 'D'][rng.random_range(0..4)];
            json!({"item": item.id, "answer": letter.to_string()})
        }
    }
}

/// The always-A baseline's record: choice A, or the middle of the view.
fn always_a_record(item: &Item) -> Value {
    match &item.target {
        Some(Target::Box2d { .. }) => json!({"item": item.id, "answer": [0.5, 0.5]}),
        Some(Target::Box3d { .. }) => json!({"item": item.id, "answer": [0.0, 0.0, 1.5]}),
        None => json!({"item": item.id, "answer": "A"}),
    }
}

/// The noisy baseline's record: the reference trace perturbed, then the answer near the
/// reference one (a point off by a little, the right letter 60% of the time).
fn noisy_record(item: &Item, reference: &Reference, rng: &mut ChaCha8Rng) -> Value {
    let trace = reference.trace.as_ref().map(|t| perturb(t, rng));
    let answer: Value = match (&item.target, item.answer) {
        (Some(t), _) => {
            let c = camera::target_center(t);
            let spread = if c.len() == 2 { 0.06 } else { 0.2 };
            json!(
                c.iter()
                    .map(|x| x + rng.random_range(-spread..spread))
                    .collect::<Vec<f64>>()
            )
        }
        (None, Some(l)) => {
            let right = rng.random_bool(0.6);
            let pos = if right {
                l.position()
            } else {
                (l.position() + rng.random_range(1..4)) % 4
            };
            json!(
                Letter::from_position(pos)
                    .unwrap_or(l)
                    .as_char()
                    .to_string()
            )
        }
        (None, None) => Value::Null,
    };
    json!({
        "item": item.id,
        "answer": answer,
        "trace": trace,
        "evidence": evidence_value(&reference.evidence),
    })
}

fn jsonl<T: serde::Serialize>(rows: &[T]) -> std::io::Result<Vec<u8>> {
    let mut out = Vec::new();
    for r in rows {
        serde_json::to_writer(&mut out, r)?;
        out.push(b'\n');
    }
    Ok(out)
}

/// Writes the bundle into `dir` (created if needed): benchmark.json, samples.jsonl,
/// items.jsonl, media/ and baselines/{oracle,random,always-a,noisy}.jsonl.
pub fn write(bundle: &DemoBundle, dir: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let mut info = serde_json::to_vec_pretty(&bundle.info)?;
    info.push(b'\n');
    std::fs::write(dir.join("benchmark.json"), info)?;
    std::fs::write(dir.join("samples.jsonl"), jsonl(&bundle.samples)?)?;
    std::fs::write(dir.join("items.jsonl"), jsonl(&bundle.items)?)?;
    for (path, bytes) in &bundle.media {
        let file = dir.join(path);
        if let Some(parent) = file.parent() {
            std::fs::create_dir_all(parent)?;
        }
        std::fs::write(file, bytes)?;
    }
    let baselines = dir.join("baselines");
    std::fs::create_dir_all(&baselines)?;
    for (b, records) in &bundle.baselines {
        std::fs::write(
            baselines.join(format!("{}.jsonl", b.file())),
            jsonl(records)?,
        )?;
    }
    Ok(())
}
