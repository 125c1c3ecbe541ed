//! The graph reward (docs/metrics.md § The graph reward): the de-duplicated graph states, state
//! similarity, the Needleman–Wunsch alignment of predicted to reference states, node matching, and
//! the eight components (node and edge F1, node states, state count, transitions, actions, centres,
//! motion) plus evidence, and their weighted total.

mod alignment;
mod changes;
mod components;
mod matching;
mod reference;
use super::params::GraphWeights;
use super::text::{Text, soft_f1, text_sim};
use crate::domain::Components;
pub use alignment::{align, state_sim};
pub use changes::{Change, change_sim, changes, edge_sim};
pub use components::components;
pub use matching::{NodePairs, StateMatches, match_nodes, matching};
pub use reference::{NameIndex, RefGraph, RefMotion};
use std::collections::{HashMap, HashSet};
use std::sync::Arc;

/// A node as the scorer sees it.
#[derive(Clone, Debug, PartialEq)]
pub struct GNode {
    pub name: Arc<Text>,
    pub state: Arc<Text>,
    pub center: Option<[f64; 3]>,
}

/// An edge as the scorer sees it.
#[derive(Clone, Debug, PartialEq)]
pub struct GEdge {
    pub source: Arc<Text>,
    pub relation: Arc<Text>,
    pub target: Arc<Text>,
}

impl GEdge {
    /// The edge's three key ids: equal exactly when the three keys are.
    fn key(&self) -> (u32, u32, u32) {
        (
            self.source.key_id(),
            self.relation.key_id(),
            self.target.key_id(),
        )
    }
}

/// A graph state with its nodes de-duplicated by name key and its edges by their three keys.
#[derive(Clone, Debug, PartialEq)]
pub struct GState {
    pub description: Arc<Text>,
    pub nodes: Vec<GNode>,
    pub edges: Vec<GEdge>,
    /// Each node's position by its name's key id, and the edges' keys: lookups in `changes` are
    /// hash lookups, so that reading a state is linear in its size, not quadratic.
    by_name: HashMap<u32, usize>,
    edge_keys: HashSet<(u32, u32, u32)>,
}

impl GState {
    /// Builds a state, keeping the first of every name key (empty ones dropped) and the first of
    /// every edge key (edges with an empty key dropped).
    pub fn new(description: Arc<Text>, nodes: Vec<GNode>, edges: Vec<GEdge>) -> GState {
        let mut by_name = HashMap::with_capacity(nodes.len());
        let mut kept_nodes: Vec<GNode> = Vec::with_capacity(nodes.len());
        for n in nodes {
            if !n.name.is_empty() && !by_name.contains_key(&n.name.key_id()) {
                by_name.insert(n.name.key_id(), kept_nodes.len());
                kept_nodes.push(n);
            }
        }
        let mut edge_keys = HashSet::with_capacity(edges.len());
        let mut kept_edges: Vec<GEdge> = Vec::with_capacity(edges.len());
        for e in edges {
            let empty = e.source.is_empty() || e.relation.is_empty() || e.target.is_empty();
            if !empty && edge_keys.insert(e.key()) {
                kept_edges.push(e);
            }
        }
        GState {
            description,
            nodes: kept_nodes,
            edges: kept_edges,
            by_name,
            edge_keys,
        }
    }

    fn node_named(&self, name: &Text) -> Option<&GNode> {
        self.by_name.get(&name.key_id()).map(|&i| &self.nodes[i])
    }

    fn has_edge(&self, e: &GEdge) -> bool {
        self.edge_keys.contains(&e.key())
    }
}

/// An action as the scorer sees it.
#[derive(Clone, Debug, PartialEq)]
pub struct GAction {
    pub verb: Arc<Text>,
    pub target: Arc<Text>,
}

/// A trace as the scorer sees it (predicted or reference).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GTrace {
    pub states: Vec<GState>,
    pub actions: Vec<GAction>,
}

/// One evidence object as the scorer sees it.
#[derive(Clone, Debug, PartialEq)]
pub struct GEvidence {
    pub label: Arc<Text>,
    pub content: Arc<Text>,
}

/// `evidence = soft_f1(pred, ref, text_sim(labels)·text_sim(contents))`.
pub fn evidence_score(pred: &[GEvidence], reference: &[GEvidence]) -> f64 {
    soft_f1(pred, reference, |x, y| {
        text_sim(&x.label, &y.label) * text_sim(&x.content, &y.content)
    })
}

/// `graph`: the weighted mean of the applicable components (0 if their weights sum to 0).
pub fn graph_total(c: &Components, weights: &GraphWeights) -> f64 {
    let mut sum = 0.0;
    let mut weight = 0.0;
    for (v, w) in c.values().into_iter().zip(weights.values()) {
        if let Some(v) = v {
            sum += w * v;
            weight += w;
        }
    }
    if weight > 0.0 { sum / weight } else { 0.0 }
}

#[cfg(test)]
mod tests;
