//! The scorer of one item: a prediction's completion or structured value read once, its answer,
//! format, graph and evidence scored against the item's prepared reference, and the reward.

use super::{
    AnswerKey, ScoringItem, ScoringSet, answer, completion, explain, format, graph, reward,
};
use crate::domain::{CoordMode, ItemScore, PredictionBody};
use crate::metrics::answer::AnswerScore;
use crate::metrics::completion::{
    PredEvidence, PredTrace, read_completion, read_evidence, read_trace,
};
use crate::metrics::graph::{GAction, GEdge, GEvidence, GNode, GState, GTrace};
use crate::metrics::params::{MetricParams, RewardWeights};
use crate::metrics::text::{Text, TextMemo};
use serde_json::Value;
use std::sync::Arc;

/// Scores predictions against a `ScoringSet`, remembering the strings it has tokenized.
pub struct Scorer<'s> {
    pub(super) set: &'s ScoringSet,
    pub(super) memo: TextMemo<'s>,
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
