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

mod batch;
mod prepare;
mod scorer;
use crate::domain::{BenchItem, Cell, Domain, Evidence, Horizon, Letter, Split, Target, Trace};
use answer::Choices;
pub use batch::{
    BatchEntry, PARALLEL_BATCH, SplitScores, score_batch, score_batch_until, score_serial,
    score_split, score_split_until,
};
use graph::{GAction, GEdge, GEvidence, GNode, GState, GTrace, RefGraph};
use params::MetricParams;
pub use scorer::Scorer;
use std::collections::HashMap;
use std::sync::Arc;
use text::{Lexicon, TextMemo};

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

/// An item's reference trace, if it has one.
fn trace_of(b: &BenchItem) -> Option<&Trace> {
    b.item.reference.as_ref().and_then(|r| r.trace.as_ref())
}

/// The SHA-256 of a trace's JSON: equal traces share one reference graph.
fn trace_digest(t: &Trace) -> [u8; 32] {
    let mut digest = DigestWriter(sha2::Sha256::default());
    serde_json::to_writer(&mut digest, t).expect("traces serialize");
    sha2::Digest::finalize(digest.0).into()
}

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
        let lexicon = &mut self.lexicon;
        let graph = trace_of(b).map(|t| {
            self.graphs
                .entry(trace_digest(t))
                .or_insert_with(|| {
                    Arc::new(RefGraph::new(
                        prepare_trace(t, lexicon),
                        self.params.motion_min,
                    ))
                })
                .clone()
        });
        self.push_with(b, graph);
    }

    /// Prepares one item whose reference graph is made already (or is made later and set in
    /// its place): its answer key, and its evidence interned after its trace's strings.
    fn push_with(&mut self, b: &BenchItem, graph: Option<Arc<RefGraph>>) {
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
        let items: Vec<&BenchItem> = items.into_iter().collect();
        prepare::prepare(&items, params)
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
