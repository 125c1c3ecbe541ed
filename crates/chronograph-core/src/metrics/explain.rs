//! What error analysis needs beside a score (docs/data.md § Per-item records): the answer the
//! scorer read from a prediction, and, when it read none, why. It follows the answer score's
//! reading step by step (`score_answer`) but is kept out of the scoring path: rewards never pay
//! for it, and only per-item records (`score --per-item`, a submission's items) call it.

use super::answer::{self, Choices};
use super::completion::{PredTrace, read_completion};
use super::{AnswerKey, ScoringItem};
use crate::domain::{
    Action, CoordMode, Edge, ItemRecord, ItemScore, Node, PredictionBody, State, Target, Trace,
};
use serde_json::{Value, json};

/// The answer read from one prediction, and why none was, if none was.
#[derive(Clone, Debug, PartialEq)]
pub struct Reading {
    /// A multiple-choice letter (`"B"`), or the numbers of a grounding answer.
    pub extracted: Option<Value>,
    /// Why the answer could not be read: set exactly when the score's `parsed` is false.
    pub reason: Option<String>,
}

impl Reading {
    fn unread(reason: impl Into<String>) -> Reading {
        Reading {
            extracted: None,
            reason: Some(reason.into()),
        }
    }
}

/// What the answer of `prediction` (`None`: no record) reads as for `item`.
pub fn reading(
    item: &ScoringItem,
    prediction: Option<&PredictionBody>,
    coord_mode: CoordMode,
) -> Reading {
    let Some(prediction) = prediction else {
        return Reading::unread("missing: no record for the item");
    };
    // The answer text, or the structured answer, as the scorer takes it.
    let completion;
    let (text, value, tagged) = match prediction {
        PredictionBody::Output { output } => {
            completion = read_completion(output);
            (
                Some(completion.answer_text()),
                None,
                completion.has_answer_block(),
            )
        }
        PredictionBody::Structured { answer: None, .. } => {
            return Reading::unread("no answer: the record has no `answer` field");
        }
        PredictionBody::Structured {
            answer: Some(v), ..
        } => (None, Some(v), true),
    };
    let no_tag = if tagged {
        ""
    } else {
        " (the completion has no <answer> block, so its whole text was read)"
    };
    match &item.key {
        AnswerKey::Choice { choices, .. } => {
            let text = match (text, value) {
                (Some(t), _) => t,
                (None, Some(Value::String(s))) => super::completion::bounded_answer(s),
                (None, _) => return Reading::unread("the answer is not a string"),
            };
            read_letter(text, choices, no_tag)
        }
        AnswerKey::Grounding { target, image_size } => {
            let nums = match (text, value) {
                (Some(t), _) => answer::numbers(t),
                (None, Some(v)) => match answer::structured_numbers(v) {
                    Some(nums) => nums,
                    None => {
                        return Reading::unread(
                            "the answer is neither text nor an array of numbers",
                        );
                    }
                },
                (None, None) => return Reading::unread("no answer"),
            };
            read_point(&nums, target, coord_mode, *image_size, no_tag)
        }
    }
}

fn read_letter(text: &str, choices: &Choices, no_tag: &str) -> Reading {
    if text.trim().is_empty() {
        return Reading::unread(format!("no answer: the answer text is empty{no_tag}"));
    }
    match answer::read_choice(text, choices) {
        Some(letter) => Reading {
            extracted: Some(Value::String(letter.as_char().to_string())),
            reason: None,
        },
        None => Reading::unread(format!(
            "not one of the choices: no rule of the reading names exactly one of A to D{no_tag}"
        )),
    }
}

fn read_point(
    nums: &[f64],
    target: &Target,
    coord_mode: CoordMode,
    image_size: Option<[u32; 2]>,
    no_tag: &str,
) -> Reading {
    let extracted = || {
        Some(Value::Array(
            nums.iter()
                .map(|&x| serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number))
                .collect(),
        ))
    };
    if nums.is_empty() {
        return Reading::unread(format!("not a number: the answer holds no number{no_tag}"));
    }
    let (wanted, used) = match target {
        Target::Box2d { .. } => (
            "a 2D target takes 2 numbers (a point) or 4 (a box)",
            match nums {
                [_, _, _, _] => 4,
                [_] => 0,
                _ => 2,
            },
        ),
        Target::Box3d { .. } => (
            "a 3D target takes 3 numbers",
            if nums.len() >= 3 { 3 } else { 0 },
        ),
    };
    if used == 0 {
        return Reading {
            extracted: extracted(),
            reason: Some(format!(
                "wrong number of coordinates: {} number{}; {wanted}{no_tag}",
                nums.len(),
                if nums.len() == 1 { "" } else { "s" }
            )),
        };
    }
    if nums[..used].iter().any(|x| !x.is_finite()) {
        return Reading {
            extracted: extracted(),
            reason: Some("a coordinate is not a finite number".into()),
        };
    }
    if matches!(target, Target::Box2d { .. })
        && coord_mode == CoordMode::Pixels
        && !matches!(image_size, Some([w, h]) if w > 0 && h > 0)
    {
        return Reading {
            extracted: extracted(),
            reason: Some("pixel coordinates, but the item gives no image size".into()),
        };
    }
    Reading {
        extracted: extracted(),
        reason: None,
    }
}

/// The reference answer of an item: its letter, or its target box.
pub fn reference_answer(item: &ScoringItem) -> Value {
    match &item.key {
        AnswerKey::Choice { answer, .. } => Value::String(answer.as_char().to_string()),
        AnswerKey::Grounding { target, .. } => match target {
            Target::Box2d { min, max } => json!({"box2d": {"min": min, "max": max}}),
            Target::Box3d { min, max } => json!({"box3d": {"min": min, "max": max}}),
        },
    }
}

/// The per-item record of a score: the score with its item's cell, template, domain and horizon,
/// the answer read and the reference answer, and why no answer was read.
pub fn item_record(
    item: &ScoringItem,
    prediction: Option<&PredictionBody>,
    coord_mode: CoordMode,
    score: ItemScore,
) -> ItemRecord {
    let Reading { extracted, reason } = reading(item, prediction, coord_mode);
    ItemRecord {
        // The reading mirrors the scorer; where they disagree the score is what counts, and a
        // reason is given only for an answer the score did not read.
        reason: if score.parsed {
            None
        } else {
            reason.or_else(|| Some("unread".into()))
        },
        score,
        setting: item.cell.setting,
        category: item.cell.category,
        template: item.template.clone(),
        domain: item.domain,
        horizon: item.horizon,
        missing: prediction.is_none(),
        extracted,
        reference_answer: reference_answer(item),
    }
}

/// A predicted trace as the graph score read it (elements of the wrong type dropped, missing
/// texts empty, a state without an integer index numbered by its place), and what it matched in
/// the reference: for each reference state, the predicted state aligned with it and the node
/// pairs `[predicted, reference]` the score matched.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize, utoipa::ToSchema)]
pub struct TraceMatching {
    #[schema(value_type = Object)]
    pub predicted: Trace,
    pub alignment: Vec<Option<StateMatch>>,
}

/// A reference state's aligned predicted state and matched nodes.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize, utoipa::ToSchema)]
pub struct StateMatch {
    /// The position of the predicted state in `predicted.states`.
    pub predicted: usize,
    /// `[predicted node, reference node]` positions within the two states.
    pub nodes: Vec<[usize; 2]>,
}

impl TraceMatching {
    pub(super) fn new(
        trace: &PredTrace<'_>,
        alignment: super::graph::StateMatches,
    ) -> TraceMatching {
        let predicted = Trace {
            states: trace
                .states
                .iter()
                .enumerate()
                .map(|(k, s)| State {
                    index: s.index.unwrap_or(k as u64),
                    description: s.description.to_string(),
                    nodes: s
                        .nodes
                        .iter()
                        .map(|n| Node {
                            name: n.name.to_string(),
                            kind: None,
                            state: n.state.to_string(),
                            center: n.center,
                        })
                        .collect(),
                    edges: s
                        .edges
                        .iter()
                        .map(|e| Edge {
                            source: e.source.to_string(),
                            relation: e.relation.to_string(),
                            target: e.target.to_string(),
                        })
                        .collect(),
                })
                .collect(),
            actions: trace
                .actions
                .iter()
                .enumerate()
                .map(|(k, a)| Action {
                    index: a.index.unwrap_or(k as u64),
                    verb: a.verb.to_string(),
                    target: a.target.to_string(),
                })
                .collect(),
        };
        TraceMatching {
            predicted,
            alignment: alignment
                .into_iter()
                .map(|a| {
                    a.map(|(predicted, pairs)| StateMatch {
                        predicted,
                        nodes: pairs.into_iter().map(|(p, r)| [p, r]).collect(),
                    })
                })
                .collect(),
        }
    }
}

/// The per-item records of a split's scores (`score_split`'s items, in the set's order of the
/// split's items), with the predictions they were scored from, by item position.
pub fn item_records(
    set: &super::ScoringSet,
    split: crate::domain::Split,
    predictions: &std::collections::HashMap<usize, &PredictionBody>,
    coord_mode: CoordMode,
    scores: Vec<ItemScore>,
) -> Vec<ItemRecord> {
    set.items
        .iter()
        .enumerate()
        .filter(|(_, item)| item.split == split)
        .zip(scores)
        .map(|((pos, item), score)| {
            item_record(item, predictions.get(&pos).copied(), coord_mode, score)
        })
        .collect()
}

/// The answer as the answer score takes it, written canonically: the letter read (or
/// `unread`) for multiple choice; for grounding the point scored, in normalized image
/// coordinates (2D) or the target's (3D), to 1e-3. Two predictions with the same key are the
/// same answer to the score whatever their text (case, white space, a box instead of its
/// centre); the key depends on the item's choices and coordinates, never on its truth, so the
/// eval rule on changed answers (`quotas.eval_min_changed`) can compare keys without being an
/// oracle.
pub fn scored_answer(
    item: &ScoringItem,
    prediction: &PredictionBody,
    coord_mode: CoordMode,
) -> String {
    let Reading { extracted, reason } = reading(item, Some(prediction), coord_mode);
    if reason.is_some() {
        return "unread".into();
    }
    match (&item.key, extracted) {
        (AnswerKey::Choice { .. }, Some(Value::String(letter))) => letter,
        (AnswerKey::Grounding { target, image_size }, Some(Value::Array(values))) => {
            let nums: Vec<f64> = values.iter().filter_map(Value::as_f64).collect();
            let point: Vec<f64> = match (target, nums.as_slice()) {
                (Target::Box2d { .. }, [x1, y1, x2, y2]) => vec![(x1 + x2) / 2.0, (y1 + y2) / 2.0],
                (Target::Box2d { .. }, [u, v, ..]) => vec![*u, *v],
                (Target::Box3d { .. }, [x, y, z, ..]) => vec![*x, *y, *z],
                _ => return "unread".into(),
            };
            let point = match (target, coord_mode, image_size) {
                (Target::Box2d { .. }, CoordMode::Rel1000, _) => {
                    point.iter().map(|x| x / 1000.0).collect()
                }
                (Target::Box2d { .. }, CoordMode::Pixels, Some([w, h])) => {
                    vec![point[0] / f64::from(*w), point[1] / f64::from(*h)]
                }
                _ => point,
            };
            let quantized: Vec<String> = point
                .iter()
                .map(|x| format!("{}", (x * 1000.0).round() as i64))
                .collect();
            format!("p:{}", quantized.join(","))
        }
        _ => "unread".into(),
    }
}

#[cfg(test)]
mod tests;
