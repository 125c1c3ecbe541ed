//! The ChronoGraph metric suite `chronograph-v1` (metrics.md), as pure functions with no I/O:
//! one module per section, and here the item scorer that joins them. Reference items are
//! prepared once (`ScoringSet`): every reference string is tokenized at load, and prediction
//! strings are memoized per scorer, so scoring never stems the same string twice.

pub mod aggregate;
pub mod answer;
pub mod bootstrap;
pub mod breakdown;
pub mod completion;
pub mod explain;
pub mod fingerprint;
pub mod format;
pub mod graph;
pub mod params;
pub mod reward;
pub mod text;

use crate::domain::{
    BenchItem, Cell, CoordMode, Domain, Evidence, Horizon, ItemScore, Letter, PredictionBody,
    Split, Target, Trace,
};
use answer::{AnswerScore, Choices};
use completion::{PredEvidence, PredTrace, read_completion, read_evidence, read_trace};
use graph::{GAction, GEdge, GEvidence, GNode, GState, GTrace, RefGraph};
use params::{MetricParams, RewardWeights};
use serde_json::Value;
use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use text::{Lexicon, Text, TextMemo};

pub use fingerprint::{METRICS_VERSION, fingerprint};

/// How an item's answer is scored.
#[derive(Clone, Debug, PartialEq)]
pub enum AnswerKey {
    Choice {
        choices: Choices,
        answer: Letter,
    },
    Grounding {
        target: Target,
        image_size: Option<[u32; 2]>,
    },
}

/// An item prepared for scoring.
#[derive(Clone, Debug, PartialEq)]
pub struct ScoringItem {
    pub id: String,
    /// The sample the item asks about (breakdowns by the sample's source).
    pub sample: String,
    pub split: Split,
    /// The template that made the item (per-item records, breakdowns).
    pub template: String,
    pub cell: Cell,
    pub domain: Domain,
    pub horizon: Horizon,
    pub key: AnswerKey,
    /// Shared by the items whose reference traces are equal (the questions of one sample).
    pub reference: Option<Arc<RefGraph>>,
    pub evidence: Vec<GEvidence>,
}

impl ScoringItem {
    pub fn is_grounding(&self) -> bool {
        matches!(self.key, AnswerKey::Grounding { .. })
    }
}

/// The items of a benchmark prepared for scoring under one set of parameters.
#[derive(Debug)]
pub struct ScoringSet {
    pub params: MetricParams,
    pub fingerprint: String,
    pub items: Vec<ScoringItem>,
    index: HashMap<String, usize>,
    lexicon: Lexicon,
}

fn prepare_trace(trace: &Trace, lexicon: &mut Lexicon) -> GTrace {
    GTrace {
        states: trace
            .states
            .iter()
            .map(|s| {
                GState::new(
                    lexicon.intern(&s.description),
                    s.nodes
                        .iter()
                        .map(|n| GNode {
                            name: lexicon.intern(&n.name),
                            state: lexicon.intern(&n.state),
                            center: n.center,
                        })
                        .collect(),
                    s.edges
                        .iter()
                        .map(|e| GEdge {
                            source: lexicon.intern(&e.source),
                            relation: lexicon.intern(&e.relation),
                            target: lexicon.intern(&e.target),
                        })
                        .collect(),
                )
            })
            .collect(),
        actions: trace
            .actions
            .iter()
            .map(|a| GAction {
                verb: lexicon.intern(&a.verb),
                target: lexicon.intern(&a.target),
            })
            .collect(),
    }
}

fn prepare_evidence(evidence: &[Evidence], lexicon: &mut Lexicon) -> Vec<GEvidence> {
    evidence
        .iter()
        .map(|e| GEvidence {
            label: lexicon.intern(&e.label),
            content: lexicon.intern(&e.content),
        })
        .collect()
}

/// Builds a `ScoringSet` one item at a time, so that a store can stream its rows into it
/// without ever holding every item (`Service::scoring_set`).
#[derive(Debug)]
pub struct ScoringSetBuilder {
    params: MetricParams,
    items: Vec<ScoringItem>,
    lexicon: Lexicon,
    /// The reference graphs prepared so far, by the SHA-256 of their trace's JSON: a sample's
    /// questions mostly share one trace (5,593 distinct traces among the demo's 15,092 items).
    graphs: HashMap<[u8; 32], Arc<RefGraph>>,
}

/// Hashes what is written to it.
struct DigestWriter(sha2::Sha256);

impl std::io::Write for DigestWriter {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        sha2::Digest::update(&mut self.0, buf);
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl ScoringSetBuilder {
    pub fn new(params: MetricParams) -> Self {
        ScoringSetBuilder {
            params,
            items: Vec::new(),
            lexicon: Lexicon::default(),
            graphs: HashMap::new(),
        }
    }

    /// Prepares one validated item (of a bundle that passed `bundle::validate`).
    pub fn push(&mut self, b: &BenchItem) {
        let item = &b.item;
        let key = match (&item.target, &item.choices, item.answer) {
            (Some(target), _, _) => AnswerKey::Grounding {
                target: target.clone(),
                image_size: item.input.image_size,
            },
            (None, Some(choices), Some(answer)) => AnswerKey::Choice {
                choices: Choices::new(choices),
                answer,
            },
            _ => unreachable!("validated items have choices and an answer, or a target"),
        };
        let reference = item.reference.as_ref();
        let lexicon = &mut self.lexicon;
        let graph = reference.and_then(|r| r.trace.as_ref()).map(|t| {
            let mut digest = DigestWriter(sha2::Sha256::default());
            serde_json::to_writer(&mut digest, t).expect("traces serialize");
            self.graphs
                .entry(sha2::Digest::finalize(digest.0).into())
                .or_insert_with(|| {
                    Arc::new(RefGraph::new(
                        prepare_trace(t, lexicon),
                        self.params.motion_min,
                    ))
                })
                .clone()
        });
        self.items.push(ScoringItem {
            id: item.id.clone(),
            sample: item.sample.clone(),
            split: b.split,
            template: item.template.clone(),
            cell: Cell {
                setting: item.setting,
                category: item.category,
            },
            domain: b.domain,
            horizon: b.horizon,
            key,
            reference: graph,
            evidence: reference
                .map(|r| prepare_evidence(&r.evidence, &mut self.lexicon))
                .unwrap_or_default(),
        });
    }

    pub fn finish(self) -> ScoringSet {
        let ScoringSetBuilder {
            params,
            mut items,
            lexicon,
            graphs: _,
        } = self;
        items.shrink_to_fit();
        let index = items
            .iter()
            .enumerate()
            .map(|(i, it)| (it.id.clone(), i))
            .collect();
        ScoringSet {
            fingerprint: fingerprint(&params),
            params,
            items,
            index,
            lexicon,
        }
    }
}

impl ScoringSet {
    /// Prepares validated items (a bundle that passed `bundle::validate`).
    pub fn new<'a>(items: impl IntoIterator<Item = &'a BenchItem>, params: MetricParams) -> Self {
        let mut builder = ScoringSetBuilder::new(params);
        for b in items {
            builder.push(b);
        }
        builder.finish()
    }

    pub fn position(&self, id: &str) -> Option<usize> {
        self.index.get(id).copied()
    }

    /// A scorer that memoizes prediction strings; one per thread.
    pub fn scorer(&self) -> Scorer<'_> {
        Scorer {
            set: self,
            memo: TextMemo::new(&self.lexicon),
        }
    }
}

/// Scores predictions against a `ScoringSet`, remembering the strings it has tokenized.
pub struct Scorer<'s> {
    set: &'s ScoringSet,
    memo: TextMemo<'s>,
}

/// Where a prediction's evidence is, read only when the item has reference evidence.
enum EvidenceSource<'a> {
    Completion(&'a completion::Completion),
    Value(Option<&'a Value>),
}

impl<'a> EvidenceSource<'a> {
    fn read(&self) -> Vec<PredEvidence<'a>> {
        match *self {
            EvidenceSource::Completion(c) => c.evidence(),
            EvidenceSource::Value(v) => read_evidence(v),
        }
    }
}

/// What a prediction gives the answer scorer.
enum AnswerInput<'a> {
    Text(&'a str),
    Value(&'a Value),
    Nothing,
}

impl<'s> Scorer<'s> {
    /// Scores one item; `prediction` is `None` for a missing item. `weights` overrides the
    /// reward weights of the parameters (a reward request may).
    pub fn score(
        &mut self,
        item: &ScoringItem,
        prediction: Option<&PredictionBody>,
        coord_mode: CoordMode,
        weights: Option<&RewardWeights>,
    ) -> ItemScore {
        let params = &self.set.params;
        let weights = weights.unwrap_or(&params.reward);
        let has_evidence = !item.evidence.is_empty();
        let Some(prediction) = prediction else {
            let (format, graph, components) = match &item.reference {
                Some(r) => (Some(0.0), Some(0.0), Some(r.applicable(0.0, has_evidence))),
                None => (None, None, None),
            };
            return ItemScore {
                item: item.id.clone(),
                answer: 0.0,
                parsed: false,
                format,
                graph,
                components,
                reward: 0.0,
            };
        };

        let completion;
        let (answer_input, trace, evidence) = match prediction {
            PredictionBody::Output { output } => {
                completion = read_completion(output);
                let trace = item.reference.as_ref().and_then(|_| completion.trace());
                (
                    AnswerInput::Text(completion.answer_text()),
                    trace,
                    EvidenceSource::Completion(&completion),
                )
            }
            PredictionBody::Structured {
                answer,
                trace,
                evidence,
            } => (
                answer
                    .as_ref()
                    .map_or(AnswerInput::Nothing, AnswerInput::Value),
                trace.as_ref().and_then(read_trace),
                EvidenceSource::Value(evidence.as_ref()),
            ),
        };

        // A trace over a bound is unreadable: a format failure, at no matching cost.
        let trace = trace.filter(|t| params.trace_limits.admits(t));
        let answer = score_answer(item, answer_input, coord_mode, params);

        let (format, graph_score, components) = match &item.reference {
            None => (None, None, None),
            Some(reference) => {
                let format = format::format_reward(format::checks(trace.as_ref()));
                let (components, total) = match &trace {
                    // The wrapper failed: every applicable component is 0, and so is graph.
                    None => (reference.applicable(0.0, has_evidence), 0.0),
                    Some(t) => {
                        let pred = self.prepare(t);
                        let mut c = graph::components(&pred, reference, params);
                        if has_evidence {
                            let ev = self.prepare_evidence(&evidence.read());
                            c.evidence = Some(graph::evidence_score(&ev, &item.evidence));
                        }
                        let total = graph::graph_total(&c, &params.graph_weights);
                        (c, total)
                    }
                };
                (Some(format), Some(total), Some(components))
            }
        };
        ItemScore {
            item: item.id.clone(),
            answer: answer.score,
            parsed: answer.parsed,
            format,
            graph: graph_score,
            components,
            reward: reward::reward(
                format,
                graph_score,
                answer.score,
                item.is_grounding(),
                weights,
            ),
        }
    }

    /// The predicted trace of `prediction` as the graph score reads it, and what it matched in
    /// the item's reference (for drawing one against the other); `None` when the item has no
    /// reference trace or the prediction no trace.
    pub fn trace_matching(
        &mut self,
        item: &ScoringItem,
        prediction: &PredictionBody,
    ) -> Option<explain::TraceMatching> {
        let reference = item.reference.as_ref()?;
        let completion;
        let trace = match prediction {
            PredictionBody::Output { output } => {
                completion = read_completion(output);
                completion.trace()?
            }
            PredictionBody::Structured { trace, .. } => read_trace(trace.as_ref()?)?,
        };
        if !self.set.params.trace_limits.admits(&trace) {
            return None;
        }
        let prepared = self.prepare(&trace);
        let alignment = graph::matching(&prepared, reference, &self.set.params);
        Some(explain::TraceMatching::new(&trace, alignment))
    }

    fn text(&mut self, s: &str) -> Arc<Text> {
        self.memo.text(s)
    }

    fn prepare(&mut self, t: &PredTrace<'_>) -> GTrace {
        GTrace {
            states: t
                .states
                .iter()
                .map(|s| {
                    let description = self.text(&s.description);
                    let nodes = s
                        .nodes
                        .iter()
                        .map(|n| GNode {
                            name: self.text(&n.name),
                            state: self.text(&n.state),
                            center: n.center,
                        })
                        .collect();
                    let edges = s
                        .edges
                        .iter()
                        .map(|e| GEdge {
                            source: self.text(&e.source),
                            relation: self.text(&e.relation),
                            target: self.text(&e.target),
                        })
                        .collect();
                    GState::new(description, nodes, edges)
                })
                .collect(),
            actions: t
                .actions
                .iter()
                .map(|a| GAction {
                    verb: self.text(&a.verb),
                    target: self.text(&a.target),
                })
                .collect(),
        }
    }

    fn prepare_evidence(&mut self, evidence: &[PredEvidence<'_>]) -> Vec<GEvidence> {
        evidence
            .iter()
            .map(|e| GEvidence {
                label: self.text(&e.label),
                content: self.text(&e.content),
            })
            .collect()
    }
}

fn score_answer(
    item: &ScoringItem,
    input: AnswerInput<'_>,
    coord_mode: CoordMode,
    params: &MetricParams,
) -> AnswerScore {
    match &item.key {
        AnswerKey::Choice { choices, answer } => {
            let text = match input {
                AnswerInput::Text(t) => t,
                AnswerInput::Value(Value::String(s)) => completion::bounded_answer(s),
                AnswerInput::Value(_) => return AnswerScore::UNPARSED,
                AnswerInput::Nothing => "",
            };
            answer::score_choice(text, choices, *answer)
        }
        AnswerKey::Grounding { target, image_size } => {
            let nums = match input {
                AnswerInput::Text(t) => answer::numbers(t),
                AnswerInput::Value(v) => match answer::structured_numbers(v) {
                    Some(nums) => nums,
                    None => return AnswerScore::UNPARSED,
                },
                AnswerInput::Nothing => return AnswerScore::UNPARSED,
            };
            answer::score_grounding(
                &nums,
                target,
                coord_mode,
                *image_size,
                params.alpha_2d,
                params.alpha_3d,
            )
        }
    }
}

/// One item to score in a batch: its position in the set and its prediction (`None`: missing).
pub type BatchEntry<'p> = (usize, Option<&'p PredictionBody>);

/// Batches at least this large are spread across cores by `score_batch`. 32: a GRPO group of
/// 64 rollouts is split over two cores (p50 2.4 -> 1.6 ms over gRPC, docs/benchmarks.md).
pub const PARALLEL_BATCH: usize = 32;

/// Scores a batch in order. Batches of `PARALLEL_BATCH` items or more run on the rayon pool
/// (one memo per worker); smaller ones on the calling thread.
pub fn score_batch(
    set: &ScoringSet,
    entries: &[BatchEntry<'_>],
    coord_mode: CoordMode,
    weights: Option<&RewardWeights>,
) -> Vec<ItemScore> {
    score_batch_until(set, entries, coord_mode, weights, &NEVER)
        .expect("a batch nobody stops is scored whole")
}

/// Never set: the `stop` of work that runs to its end.
static NEVER: AtomicBool = AtomicBool::new(false);

/// `score_batch`, unless `stop` is set before it is done: then `None`, within one item's work
/// of the moment it was set (a request whose client has gone away stops its scoring).
pub fn score_batch_until(
    set: &ScoringSet,
    entries: &[BatchEntry<'_>],
    coord_mode: CoordMode,
    weights: Option<&RewardWeights>,
    stop: &AtomicBool,
) -> Option<Vec<ItemScore>> {
    if entries.len() >= PARALLEL_BATCH && rayon::current_num_threads() > 1 {
        use rayon::prelude::*;
        let chunk = entries
            .len()
            .div_ceil(rayon::current_num_threads() * 4)
            .max(32);
        entries
            .par_chunks(chunk)
            .map(|part| score_serial_until(set, part, coord_mode, weights, stop))
            .collect::<Option<Vec<_>>>()
            .map(|parts| parts.into_iter().flatten().collect())
    } else {
        score_serial_until(set, entries, coord_mode, weights, stop)
    }
}

/// Scores a batch on the calling thread, in order.
pub fn score_serial(
    set: &ScoringSet,
    entries: &[BatchEntry<'_>],
    coord_mode: CoordMode,
    weights: Option<&RewardWeights>,
) -> Vec<ItemScore> {
    score_serial_until(set, entries, coord_mode, weights, &NEVER)
        .expect("a batch nobody stops is scored whole")
}

fn score_serial_until(
    set: &ScoringSet,
    entries: &[BatchEntry<'_>],
    coord_mode: CoordMode,
    weights: Option<&RewardWeights>,
    stop: &AtomicBool,
) -> Option<Vec<ItemScore>> {
    let mut scorer = set.scorer();
    let mut out = Vec::with_capacity(entries.len());
    for &(pos, pred) in entries {
        if stop.load(Ordering::Relaxed) {
            return None;
        }
        out.push(scorer.score(&set.items[pos], pred, coord_mode, weights));
    }
    Some(out)
}

/// The scores of a whole split: per item in set order, and the leaderboard row.
#[derive(Clone, Debug, PartialEq)]
pub struct SplitScores {
    pub items: Vec<ItemScore>,
    pub missing: Vec<bool>,
    pub cells: Vec<Cell>,
    pub row: crate::domain::Row,
}

/// Scores every item of `split`; `predictions` maps set positions to their predictions.
pub fn score_split(
    set: &ScoringSet,
    split: Split,
    predictions: &HashMap<usize, &PredictionBody>,
    coord_mode: CoordMode,
) -> SplitScores {
    score_split_until(set, split, predictions, coord_mode, &NEVER)
        .expect("a split nobody stops is scored whole")
}

/// `score_split`, unless `stop` is set before it is done (see `score_batch_until`).
pub fn score_split_until(
    set: &ScoringSet,
    split: Split,
    predictions: &HashMap<usize, &PredictionBody>,
    coord_mode: CoordMode,
    stop: &AtomicBool,
) -> Option<SplitScores> {
    let entries: Vec<BatchEntry<'_>> = set
        .items
        .iter()
        .enumerate()
        .filter(|(_, it)| it.split == split)
        .map(|(pos, _)| (pos, predictions.get(&pos).copied()))
        .collect();
    let items = score_batch_until(set, &entries, coord_mode, None, stop)?;
    let missing: Vec<bool> = entries.iter().map(|(_, p)| p.is_none()).collect();
    let cells: Vec<Cell> = entries
        .iter()
        .map(|&(pos, _)| set.items[pos].cell)
        .collect();
    let row = aggregate::row(items.iter().zip(&missing).zip(&cells).map(
        |((score, &missing), &cell)| aggregate::Scored {
            cell,
            score,
            missing,
        },
    ));
    Some(SplitScores {
        items,
        missing,
        cells,
        row,
    })
}
