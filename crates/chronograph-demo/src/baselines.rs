//! The baselines' predictions: the oracle's reference record, the random and always-A guesses,
//! and the noisy copy of the reference trace.

use super::samples::sub_rng;
use super::{Baseline, DemoBundle, camera, world};
use chronograph_core::domain::record::Target;
use chronograph_core::domain::{Evidence, Item, Letter, Reference, Split, Trace};
use rand::RngExt;
use rand::rngs::ChaCha8Rng;
use rand::seq::IndexedRandom;
use serde_json::{Value, json};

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
