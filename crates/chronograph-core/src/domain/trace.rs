//! The ChronoGraph trace (docs/data.md § A benchmark bundle): a sequence of graph states G_0 … G_T
//! joined by actions on parts. These are the validated reference shapes; predicted traces are read
//! leniently by `metrics::completion` and never take this form.

use serde::{Deserialize, Serialize};

/// A functional 4D scene graph sequence: `actions[k]` turns `states[k]` into `states[k+1]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trace {
    pub states: Vec<State>,
    #[serde(default)]
    pub actions: Vec<Action>,
}

/// One graph state G_k.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct State {
    pub index: u64,
    pub description: String,
    pub nodes: Vec<Node>,
    #[serde(default)]
    pub edges: Vec<Edge>,
}

/// Whether a node is a task-relevant object or an affordance part.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NodeKind {
    Object,
    Part,
}

/// An object or part with its semantic state and, optionally, its 3D centre `[u, v, z]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Node {
    pub name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kind: Option<NodeKind>,
    pub state: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub center: Option<[f64; 3]>,
}

/// A functional or spatial relation between two nodes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Edge {
    pub source: String,
    pub relation: String,
    pub target: String,
}

/// An action a_k on a part.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Action {
    pub index: u64,
    pub verb: String,
    pub target: String,
}

/// One piece of evidence: a labelled fact the answer rests on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Evidence {
    pub label: String,
    pub content: String,
}
