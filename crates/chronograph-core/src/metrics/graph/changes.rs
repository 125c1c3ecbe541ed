//! `changes(S, S')`: what differs between two graph states (nodes and edges added or removed,
//! node states changed), and the similarities of edges and of changes.

use super::{GEdge, GState};
use crate::metrics::text::{Text, key_match, text_sim};
use std::sync::Arc;

/// One item of `changes(S, S')`.
#[derive(Clone, Debug, PartialEq)]
pub enum Change {
    /// A node of S' whose name is in S with another state: its name and new state.
    State {
        name: Arc<Text>,
        state: Arc<Text>,
    },
    Appear(Arc<Text>),
    Vanish(Arc<Text>),
    Add(GEdge),
    Remove(GEdge),
}

/// `changes(S, S')`: state changes, appearing and vanishing nodes, added and removed edges.
pub fn changes(s: &GState, t: &GState) -> Vec<Change> {
    let mut out = Vec::new();
    for n in &t.nodes {
        if let Some(before) = s.node_named(&n.name)
            && !before.state.same_key(&n.state)
        {
            out.push(Change::State {
                name: n.name.clone(),
                state: n.state.clone(),
            });
        }
    }
    for n in &t.nodes {
        if s.node_named(&n.name).is_none() {
            out.push(Change::Appear(n.name.clone()));
        }
    }
    for n in &s.nodes {
        if t.node_named(&n.name).is_none() {
            out.push(Change::Vanish(n.name.clone()));
        }
    }
    for e in &t.edges {
        if !s.has_edge(e) {
            out.push(Change::Add(e.clone()));
        }
    }
    for e in &s.edges {
        if !t.has_edge(e) {
            out.push(Change::Remove(e.clone()));
        }
    }
    out
}

/// `edge_sim(e, f) = rel_match · (text_sim(sources) + text_sim(targets)) / 2`.
pub fn edge_sim(e: &GEdge, f: &GEdge) -> f64 {
    // rel_match is 0 or 1, and 0 times a finite similarity is 0: skip the two F1s then.
    if key_match(&e.relation, &f.relation) == 0.0 {
        return 0.0;
    }
    (text_sim(&e.source, &f.source) + text_sim(&e.target, &f.target)) / 2.0
}

/// `change_sim`: 0 across kinds.
pub fn change_sim(a: &Change, b: &Change) -> f64 {
    match (a, b) {
        (
            Change::State {
                name: n1,
                state: s1,
            },
            Change::State {
                name: n2,
                state: s2,
            },
        ) => match text_sim(n1, n2) {
            0.0 => 0.0,
            names => names * text_sim(s1, s2),
        },
        (Change::Appear(x), Change::Appear(y)) | (Change::Vanish(x), Change::Vanish(y)) => {
            text_sim(x, y)
        }
        (Change::Add(e), Change::Add(f)) | (Change::Remove(e), Change::Remove(f)) => edge_sim(e, f),
        _ => 0.0,
    }
}
