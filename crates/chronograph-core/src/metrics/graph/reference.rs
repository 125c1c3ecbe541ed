//! The reference side of the graph reward, prepared once per item: its states, the motions long
//! enough to score, and the index of its node names with their similarities.

use super::changes::{Change, changes};
use super::{GState, GTrace};
use crate::domain::Components;
use crate::metrics::text::{Text, text_sim};
use std::collections::HashMap;
use std::sync::Arc;

/// A reference motion that is long enough to score.
#[derive(Clone, Debug, PartialEq)]
pub struct RefMotion {
    /// The reference transition j (Q_j -> Q_j+1).
    pub transition: usize,
    /// The node's position in Q_j and in Q_j+1.
    pub before: usize,
    pub after: usize,
    pub delta: [f64; 3],
    pub length: f64,
}

/// The distinct node names of a trace (by key) and, per state, each node's name in that list.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NameIndex {
    pub names: Vec<Arc<Text>>,
    pub ids: Vec<Vec<usize>>,
}

impl NameIndex {
    pub fn new(states: &[GState]) -> NameIndex {
        let mut index = NameIndex::default();
        let mut seen: HashMap<u32, usize> = HashMap::new();
        for s in states {
            let ids = s
                .nodes
                .iter()
                .map(|n| {
                    *seen.entry(n.name.key_id()).or_insert_with(|| {
                        index.names.push(n.name.clone());
                        index.names.len() - 1
                    })
                })
                .collect();
            index.ids.push(ids);
        }
        index
    }
}

/// `text_sim` of every predicted name with every reference name of one item.
pub(super) struct NameSims {
    cols: usize,
    sims: Vec<f64>,
}

impl NameSims {
    pub(super) fn new(pred: &NameIndex, reference: &NameIndex) -> NameSims {
        let cols = reference.names.len();
        let mut sims = Vec::with_capacity(pred.names.len() * cols);
        for p in &pred.names {
            for q in &reference.names {
                sims.push(text_sim(p, q));
            }
        }
        NameSims { cols, sims }
    }

    pub(super) fn get(&self, p: usize, q: usize) -> f64 {
        self.sims[p * self.cols + q]
    }
}

/// A reference trace with what depends on it alone computed once, at load.
#[derive(Clone, Debug, PartialEq)]
pub struct RefGraph {
    pub trace: GTrace,
    pub names: NameIndex,
    pub changes: Vec<Vec<Change>>,
    /// N_c: reference nodes with a centre, over all states.
    pub centered_nodes: usize,
    pub motions: Vec<RefMotion>,
}

pub(super) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(super) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(super) fn length(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

impl RefGraph {
    pub fn new(trace: GTrace, motion_min: f64) -> RefGraph {
        let changes = trace
            .states
            .windows(2)
            .map(|w| changes(&w[0], &w[1]))
            .collect();
        let centered_nodes = trace
            .states
            .iter()
            .flat_map(|s| &s.nodes)
            .filter(|n| n.center.is_some())
            .count();
        let mut motions = Vec::new();
        for (j, w) in trace.states.windows(2).enumerate() {
            for (after, q2) in w[1].nodes.iter().enumerate() {
                let Some(c2) = q2.center else { continue };
                let Some((before, c1)) = w[0]
                    .by_name
                    .get(&q2.name.key_id())
                    .and_then(|&i| w[0].nodes[i].center.map(|c| (i, c)))
                else {
                    continue;
                };
                let delta = sub(c2, c1);
                let len = length(delta);
                if len < motion_min {
                    continue;
                }
                motions.push(RefMotion {
                    transition: j,
                    before,
                    after,
                    delta,
                    length: len,
                });
            }
        }
        RefGraph {
            names: NameIndex::new(&trace.states),
            trace,
            changes,
            centered_nodes,
            motions,
        }
    }

    /// The components this reference makes applicable, each set to `value`.
    pub fn applicable(&self, value: f64, has_evidence: bool) -> Components {
        let n = self.trace.states.len();
        let when = |b: bool| b.then_some(value);
        Components {
            node_f1: Some(value),
            edge_f1: Some(value),
            node_state: Some(value),
            state_count: Some(value),
            transitions: when(n >= 2),
            actions: when(n >= 2),
            center: when(self.centered_nodes > 0),
            motion: when(!self.motions.is_empty()),
            evidence: when(has_evidence),
        }
    }
}
