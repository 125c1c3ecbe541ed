//! The graph reward (docs/metrics.md § The graph reward): the de-duplicated graph states, state
//! similarity, the Needleman–Wunsch alignment of predicted to reference states, node matching, and
//! the eight components (node and edge F1, node states, state count, transitions, actions, centres,
//! motion) plus evidence, and their weighted total.

use super::params::{GraphWeights, MetricParams};
use super::text::{Text, key_match, soft_f1, text_sim};
use crate::domain::Components;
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
struct NameSims {
    cols: usize,
    sims: Vec<f64>,
}

impl NameSims {
    fn new(pred: &NameIndex, reference: &NameIndex) -> NameSims {
        let cols = reference.names.len();
        let mut sims = Vec::with_capacity(pred.names.len() * cols);
        for p in &pred.names {
            for q in &reference.names {
                sims.push(text_sim(p, q));
            }
        }
        NameSims { cols, sims }
    }

    fn get(&self, p: usize, q: usize) -> f64 {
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

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn length(a: [f64; 3]) -> f64 {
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

/// The state similarities of a prediction against a reference, with their name F1s.
struct StateSims {
    n: usize,
    /// `soft_f1(names(P_i), names(Q_j), text_sim)`.
    names_f1: Vec<f64>,
    /// `sim(P_i, Q_j) = eta·text_sim(descriptions) + (1 - eta)·names_f1`.
    sim: Vec<f64>,
}

impl StateSims {
    fn new(
        p: &[GState],
        pred_ids: &[Vec<usize>],
        reference: &RefGraph,
        names: &NameSims,
        eta: f64,
    ) -> StateSims {
        let q = &reference.trace.states;
        let n = q.len();
        let mut names_f1 = Vec::with_capacity(p.len() * n);
        let mut sim = Vec::with_capacity(p.len() * n);
        for (pi, p_ids) in p.iter().zip(pred_ids) {
            for (qj, q_ids) in q.iter().zip(&reference.names.ids) {
                let f1 = soft_f1(p_ids, q_ids, |&a, &b| names.get(a, b));
                names_f1.push(f1);
                sim.push(eta * text_sim(&pi.description, &qj.description) + (1.0 - eta) * f1);
            }
        }
        StateSims { n, names_f1, sim }
    }

    fn names_f1(&self, i: usize, j: usize) -> f64 {
        self.names_f1[i * self.n + j]
    }

    fn sim(&self, i: usize, j: usize) -> f64 {
        self.sim[i * self.n + j]
    }
}

/// `sim(p, q) = eta·text_sim(descriptions) + (1 - eta)·soft_f1(names)`.
pub fn state_sim(p: &GState, q: &GState, eta: f64) -> f64 {
    eta * text_sim(&p.description, &q.description)
        + (1.0 - eta) * soft_f1(&p.nodes, &q.nodes, |a, b| text_sim(&a.name, &b.name))
}

/// Needleman–Wunsch: for each reference state j, the predicted state aligned to it.
pub fn align(pred: &[GState], reference: &[GState], eta: f64, gap: f64) -> Vec<Option<usize>> {
    let n = reference.len();
    let sims: Vec<f64> = pred
        .iter()
        .flat_map(|p| reference.iter().map(move |q| state_sim(p, q, eta)))
        .collect();
    needleman_wunsch(pred.len(), n, |i, j| sims[i * n + j], gap)
}

/// The alignment of m predicted to n reference states under `sim` (docs/metrics.md § The graph
/// reward).
fn needleman_wunsch(
    m: usize,
    n: usize,
    sim: impl Fn(usize, usize) -> f64,
    gap: f64,
) -> Vec<Option<usize>> {
    let width = n + 1;
    let mut h = vec![0.0f64; (m + 1) * width];
    for i in 0..=m {
        h[i * width] = i as f64 * gap;
    }
    for (j, first_row) in h[..width].iter_mut().enumerate() {
        *first_row = j as f64 * gap;
    }
    let diag = |h: &[f64], i: usize, j: usize| {
        let s = sim(i - 1, j - 1);
        (s > 0.0).then(|| h[(i - 1) * width + (j - 1)] + s)
    };
    for i in 1..=m {
        for j in 1..=n {
            let up = h[(i - 1) * width + j] + gap;
            let left = h[i * width + (j - 1)] + gap;
            let mut best = if up >= left { up } else { left };
            if let Some(d) = diag(&h, i, j)
                && d > best
            {
                best = d;
            }
            h[i * width + j] = best;
        }
    }
    let mut aligned = vec![None; n];
    let (mut i, mut j) = (m, n);
    while i > 0 && j > 0 {
        let here = h[i * width + j];
        if diag(&h, i, j) == Some(here) {
            aligned[j - 1] = Some(i - 1);
            i -= 1;
            j -= 1;
        } else if here == h[(i - 1) * width + j] + gap {
            i -= 1;
        } else {
            j -= 1;
        }
    }
    aligned
}

/// `match(P, Q)`: greedy one-to-one pairs of (predicted, reference) node positions with
/// `text_sim(names) >= name_match`, by similarity descending, then positions ascending.
pub fn match_nodes(p: &GState, q: &GState, name_match: f64) -> Vec<(usize, usize)> {
    match_pairs(
        p.nodes.len(),
        q.nodes.len(),
        |a, b| text_sim(&p.nodes[a].name, &q.nodes[b].name),
        name_match,
        &mut Vec::new(),
    )
}

/// Which positions of a list are taken: a bit mask for up to 64, a vector beyond.
enum Taken {
    Mask(u64),
    Flags(Vec<bool>),
}

impl Taken {
    fn new(len: usize) -> Taken {
        if len <= 64 {
            Taken::Mask(0)
        } else {
            Taken::Flags(vec![false; len])
        }
    }

    fn take(&mut self, i: usize) {
        match self {
            Taken::Mask(m) => *m |= 1u64 << i,
            Taken::Flags(f) => f[i] = true,
        }
    }

    fn is_taken(&self, i: usize) -> bool {
        match self {
            Taken::Mask(m) => m & (1u64 << i) != 0,
            Taken::Flags(f) => f[i],
        }
    }
}

/// The greedy matching of `match(P, Q)` over positions, `candidates` being scratch space.
fn match_pairs(
    np: usize,
    nq: usize,
    sim: impl Fn(usize, usize) -> f64,
    name_match: f64,
    candidates: &mut Vec<(f64, usize, usize)>,
) -> Vec<(usize, usize)> {
    candidates.clear();
    for pi in 0..np {
        for qi in 0..nq {
            let s = sim(pi, qi);
            if s >= name_match {
                candidates.push((s, pi, qi));
            }
        }
    }
    candidates.sort_unstable_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let (mut p_taken, mut q_taken) = (Taken::new(np), Taken::new(nq));
    let mut pairs = Vec::with_capacity(np.min(nq));
    for &(_, pi, qi) in candidates.iter() {
        if !p_taken.is_taken(pi) && !q_taken.is_taken(qi) {
            p_taken.take(pi);
            q_taken.take(qi);
            pairs.push((pi, qi));
        }
    }
    pairs
}

/// The eight graph components of a predicted trace against a reference (evidence apart).
/// Node pairs `(predicted, reference)` of one aligned pair of states.
pub type NodePairs = Vec<(usize, usize)>;

/// For each reference state: the predicted state aligned with it and their matched nodes.
pub type StateMatches = Vec<Option<(usize, NodePairs)>>;

/// The alignment of states and, in each aligned pair, the matched nodes: for each reference
/// state `j`, `aligned[j]` is the predicted state aligned with it and `matches[j]` its node
/// pairs `(predicted, reference)`.
fn align_and_match(
    p: &[GState],
    reference: &RefGraph,
    params: &MetricParams,
    pred_names: &NameIndex,
    name_sims: &NameSims,
    sims: &StateSims,
) -> (Vec<Option<usize>>, Vec<Option<NodePairs>>) {
    let (m, n) = (p.len(), reference.trace.states.len());
    let aligned = needleman_wunsch(m, n, |i, j| sims.sim(i, j), params.gap);
    let mut candidates = Vec::new();
    let matches = aligned
        .iter()
        .enumerate()
        .map(|(j, a)| {
            a.map(|i| {
                let (pi, qj) = (&pred_names.ids[i], &reference.names.ids[j]);
                let sim = |a: usize, b: usize| name_sims.get(pi[a], qj[b]);
                match_pairs(pi.len(), qj.len(), sim, params.name_match, &mut candidates)
            })
        })
        .collect();
    (aligned, matches)
}

/// What the graph score matched, for drawing a predicted trace against its reference: for
/// each reference state, the predicted state aligned with it and their matched node pairs
/// `(predicted node, reference node)`.
pub fn matching(pred: &GTrace, reference: &RefGraph, params: &MetricParams) -> StateMatches {
    let p = &pred.states;
    let pred_names = NameIndex::new(p);
    let name_sims = NameSims::new(&pred_names, &reference.names);
    let sims = StateSims::new(p, &pred_names.ids, reference, &name_sims, params.eta);
    let (aligned, matches) = align_and_match(p, reference, params, &pred_names, &name_sims, &sims);
    aligned
        .into_iter()
        .zip(matches)
        .map(|(a, m)| a.zip(m))
        .collect()
}

pub fn components(pred: &GTrace, reference: &RefGraph, params: &MetricParams) -> Components {
    let p = &pred.states;
    let pred_names = NameIndex::new(p);
    let name_sims = NameSims::new(&pred_names, &reference.names);
    let sims = StateSims::new(p, &pred_names.ids, reference, &name_sims, params.eta);
    let (aligned, matches) = align_and_match(p, reference, params, &pred_names, &name_sims, &sims);
    let (m, n) = (p.len(), reference.trace.states.len());
    let sums = state_sums(p, reference, params, &sims, &aligned, &matches);
    let nf = n as f64;
    let (transitions, actions) = transition_scores(pred, reference, &aligned);
    let center =
        (reference.centered_nodes > 0).then(|| sums.center / reference.centered_nodes as f64);
    let motion = motion_score(p, reference, &aligned, &matches);
    let state_count = if m == 0 {
        0.0
    } else {
        m.min(n) as f64 / m.max(n) as f64
    };
    Components {
        node_f1: Some(sums.node_f1 / nf),
        edge_f1: Some(sums.edge_f1 / nf),
        node_state: Some(sums.node_state / nf),
        state_count: Some(state_count),
        transitions,
        actions,
        center,
        motion,
        evidence: None,
    }
}

/// The per-state sums over the aligned reference states, before they are averaged.
struct StateSums {
    node_f1: f64,
    edge_f1: f64,
    node_state: f64,
    /// Over matched node pairs where both have a centre (averaged over N_c, not states).
    center: f64,
}

/// Sums node-name F1, edge F1, the mean state similarity of matched nodes and the centre
/// similarity of matched nodes over the reference states that have an aligned predicted one.
fn state_sums(
    p: &[GState],
    reference: &RefGraph,
    params: &MetricParams,
    sims: &StateSims,
    aligned: &[Option<usize>],
    matches: &[Option<NodePairs>],
) -> StateSums {
    let mut sums = StateSums {
        node_f1: 0.0,
        edge_f1: 0.0,
        node_state: 0.0,
        center: 0.0,
    };
    for (j, qj) in reference.trace.states.iter().enumerate() {
        let (Some(i), Some(pairs)) = (aligned[j], &matches[j]) else {
            continue;
        };
        let pi = &p[i];
        sums.node_f1 += sims.names_f1(i, j);
        sums.edge_f1 += soft_f1(&pi.edges, &qj.edges, edge_sim);
        let mut states = 0.0;
        for &(a, b) in pairs {
            states += text_sim(&pi.nodes[a].state, &qj.nodes[b].state);
            if let (Some(cp), Some(cq)) = (pi.nodes[a].center, qj.nodes[b].center) {
                sums.center += center_sim(cp, cq, params);
            }
        }
        sums.node_state += states / qj.nodes.len() as f64;
    }
    sums
}

/// `exp(-½(d_uv/σ_uv)² - ½(d_z/σ_z)²)` of two centres `[u, v, z]`.
fn center_sim(cp: [f64; 3], cq: [f64; 3], params: &MetricParams) -> f64 {
    let d_uv = ((cp[0] - cq[0]) * (cp[0] - cq[0]) + (cp[1] - cq[1]) * (cp[1] - cq[1])).sqrt();
    let d_z = (cp[2] - cq[2]).abs();
    let (a_uv, a_z) = (d_uv / params.sigma_uv, d_z / params.sigma_z);
    (-0.5 * (a_uv * a_uv) - 0.5 * (a_z * a_z)).exp()
}

/// The predicted transition that reference transition j is aligned to: i when j -> i and
/// j+1 -> i+1.
fn transition_of(aligned: &[Option<usize>], j: usize) -> Option<usize> {
    match (aligned[j], aligned[j + 1]) {
        (Some(i), Some(i2)) if i2 == i + 1 => Some(i),
        _ => None,
    }
}

/// The transition and action scores, over the reference's transitions (`None` for a
/// reference of one state, which has none).
fn transition_scores(
    pred: &GTrace,
    reference: &RefGraph,
    aligned: &[Option<usize>],
) -> (Option<f64>, Option<f64>) {
    let p = &pred.states;
    let n = reference.trace.states.len();
    if n < 2 {
        return (None, None);
    }
    let nf = n as f64;
    let mut t_sum = 0.0;
    let mut a_sum = 0.0;
    for j in 0..n - 1 {
        let Some(i) = transition_of(aligned, j) else {
            continue;
        };
        let predicted = changes(&p[i], &p[i + 1]);
        t_sum += soft_f1(&predicted, &reference.changes[j], change_sim);
        if let (Some(b), Some(a)) = (pred.actions.get(i), reference.trace.actions.get(j)) {
            a_sum += 0.5 * key_match(&b.verb, &a.verb) + 0.5 * text_sim(&b.target, &a.target);
        }
    }
    (Some(t_sum / (nf - 1.0)), Some(a_sum / (nf - 1.0)))
}

/// The motion score: over the reference's motions, how far the matched predicted node moved
/// the same way (cosine, clamped to [0, 1]); `None` when the reference has no motion.
fn motion_score(
    p: &[GState],
    reference: &RefGraph,
    aligned: &[Option<usize>],
    matches: &[Option<NodePairs>],
) -> Option<f64> {
    if reference.motions.is_empty() {
        return None;
    }
    let mut sum = 0.0;
    for mo in &reference.motions {
        let Some(i) = transition_of(aligned, mo.transition) else {
            continue;
        };
        let matched = |j: usize, qi: usize, state: &GState| {
            matches[j]
                .as_ref()?
                .iter()
                .find(|&&(_, b)| b == qi)
                .and_then(|&(a, _)| state.nodes[a].center)
        };
        let (Some(c1), Some(c2)) = (
            matched(mo.transition, mo.before, &p[i]),
            matched(mo.transition + 1, mo.after, &p[i + 1]),
        ) else {
            continue;
        };
        let dp = sub(c2, c1);
        if dp == [0.0, 0.0, 0.0] {
            continue;
        }
        let cos = dot(mo.delta, dp) / (mo.length * length(dp));
        // IEEE division: a |Δpred| that underflows to 0 gives ±inf, which the clamp bounds
        // (the reference vectors expect exactly this); 0/0 scores 0.
        sum += if cos.is_nan() {
            0.0
        } else {
            cos.clamp(0.0, 1.0)
        };
    }
    Some(sum / reference.motions.len() as f64)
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
mod tests {
    use super::*;

    type NodeSpec<'a> = (&'a str, &'a str, Option<[f64; 3]>);

    fn t(s: &str) -> Arc<Text> {
        Arc::new(Text::new(s))
    }

    fn state(desc: &str, nodes: &[NodeSpec<'_>], edges: &[(&str, &str, &str)]) -> GState {
        GState::new(
            t(desc),
            nodes
                .iter()
                .map(|&(name, st, center)| GNode {
                    name: t(name),
                    state: t(st),
                    center,
                })
                .collect(),
            edges
                .iter()
                .map(|&(s, r, g)| GEdge {
                    source: t(s),
                    relation: t(r),
                    target: t(g),
                })
                .collect(),
        )
    }

    fn action(verb: &str, target: &str) -> GAction {
        GAction {
            verb: t(verb),
            target: t(target),
        }
    }

    /// Drawer closed -> open -> kettle taken: three distinct states.
    fn kitchen() -> GTrace {
        GTrace {
            states: vec![
                state(
                    "bottom drawer closed, kettle inside",
                    &[
                        ("bottom drawer", "closed", Some([0.52, 0.81, 1.10])),
                        ("drawer handle", "idle", Some([0.50, 0.74, 1.02])),
                        ("kettle", "inside drawer", None),
                    ],
                    &[
                        ("drawer handle", "part_of", "bottom drawer"),
                        ("kettle", "inside", "bottom drawer"),
                    ],
                ),
                state(
                    "bottom drawer open, kettle exposed",
                    &[
                        ("bottom drawer", "open", Some([0.52, 0.85, 0.80])),
                        ("drawer handle", "pulled", Some([0.50, 0.79, 0.72])),
                        ("kettle", "exposed", None),
                    ],
                    &[
                        ("drawer handle", "part_of", "bottom drawer"),
                        ("kettle", "inside", "bottom drawer"),
                    ],
                ),
                state(
                    "kettle lifted onto the counter",
                    &[("counter", "clear", None), ("kettle", "held", None)],
                    &[("kettle", "on_top_of", "counter")],
                ),
            ],
            actions: vec![action("pull", "drawer handle"), action("lift", "kettle")],
        }
    }

    fn reference() -> RefGraph {
        RefGraph::new(kitchen(), 0.02)
    }

    fn params() -> MetricParams {
        MetricParams::default()
    }

    #[test]
    fn the_reference_itself_scores_one_everywhere() {
        let c = components(&kitchen(), &reference(), &params());
        for (name, v) in c.applicable() {
            assert!((v - 1.0).abs() < 1e-12, "{name} = {v}");
        }
        assert_eq!(c.evidence, None);
        assert!(c.center.is_some() && c.motion.is_some());
    }

    #[test]
    fn alignment_skips_an_inserted_state() {
        let mut pred = kitchen();
        pred.states
            .insert(1, state("a cat walks by", &[("cat", "walking", None)], &[]));
        assert_eq!(
            align(&pred.states, &reference().trace.states, 0.5, 0.0),
            vec![Some(0), Some(2), Some(3)]
        );
        let c = components(&pred, &reference(), &params());
        assert_eq!(c.node_f1, Some(1.0));
        assert_eq!(c.state_count, Some(0.75));
        // Transition 0 -> 1 of the reference is now 0 -> 2 of the prediction: not aligned.
        assert_eq!(c.transitions, Some(0.5));
    }

    #[test]
    fn alignment_leaves_a_dropped_state_unaligned() {
        let mut pred = kitchen();
        pred.states.remove(1);
        pred.actions.remove(1);
        let aligned = align(&pred.states, &reference().trace.states, 0.5, 0.0);
        assert_eq!(aligned[0], Some(0));
        assert_eq!(aligned[2], Some(1));
        let c = components(&pred, &reference(), &params());
        assert!((c.node_f1.unwrap() - 2.0 / 3.0).abs() < 1e-12, "{c:?}");
        assert!((c.state_count.unwrap() - 2.0 / 3.0).abs() < 1e-12);
        assert_eq!(c.transitions, Some(0.0));
        assert_eq!(c.motion, Some(0.0));
    }

    #[test]
    fn alignment_is_monotone_under_reordering() {
        let mut pred = kitchen();
        pred.states.swap(0, 2);
        let aligned = align(&pred.states, &reference().trace.states, 0.5, 0.0);
        // Needleman–Wunsch never crosses: at most an increasing subsequence is aligned.
        let kept: Vec<usize> = aligned.iter().flatten().copied().collect();
        assert!(kept.windows(2).all(|w| w[0] < w[1]), "{aligned:?}");
        let c = components(&pred, &reference(), &params());
        assert!(c.node_f1.unwrap() < 1.0);
    }

    #[test]
    fn states_with_nothing_in_common_stay_unaligned() {
        let pred = GTrace {
            states: vec![state("something else", &[("lamp", "on", None)], &[])],
            actions: vec![],
        };
        let r = reference();
        assert_eq!(
            align(&pred.states, &r.trace.states, 0.5, 0.0),
            vec![None, None, None]
        );
        assert_eq!(components(&pred, &r, &params()).node_f1, Some(0.0));
    }

    #[test]
    fn node_matching_is_greedy_by_similarity_then_position() {
        let p = state(
            "d",
            &[("drawer", "a", None), ("bottom drawer", "b", None)],
            &[],
        );
        let q = state(
            "d",
            &[("bottom drawer", "x", None), ("drawer handle", "y", None)],
            &[],
        );
        // (1, 0) is the exact name; then drawer ~ drawer handle at 2/3.
        assert_eq!(match_nodes(&p, &q, 0.5), vec![(1, 0), (0, 1)]);
        assert_eq!(match_nodes(&p, &q, 0.9), vec![(1, 0)]);
    }

    #[test]
    fn matching_works_past_sixty_four_nodes() {
        let names: Vec<String> = (0..70)
            .map(|i| format!("node{}", "x".repeat(i + 1)))
            .collect();
        let nodes: Vec<NodeSpec<'_>> = names.iter().map(|n| (n.as_str(), "on", None)).collect();
        let s = state("d", &nodes, &[]);
        let pairs = match_nodes(&s, &s, 0.5);
        assert_eq!(pairs.len(), 70);
        assert!(pairs.iter().all(|(a, b)| a == b));
    }

    #[test]
    fn motion_threshold_and_direction() {
        let mut r = kitchen();
        // The handle moves 1 cm: below motion_min, it is not scored.
        r.states[1].nodes[1].center = Some([0.50, 0.74, 1.03]);
        let reference = RefGraph::new(r.clone(), 0.02);
        assert_eq!(reference.motions.len(), 1);
        assert_eq!(RefGraph::new(r.clone(), 0.0).motions.len(), 2);
        // The prediction moves the drawer backwards: cosine < 0 scores 0.
        let mut pred = r.clone();
        pred.states[1].nodes[0].center = Some([0.52, 0.77, 1.40]);
        assert_eq!(components(&pred, &reference, &params()).motion, Some(0.0));
        // A prediction that does not move the drawer scores 0 too.
        pred.states[1].nodes[0].center = pred.states[0].nodes[0].center;
        assert_eq!(components(&pred, &reference, &params()).motion, Some(0.0));
        // The same direction at another length scores 1.
        pred.states[1].nodes[0].center = Some([0.52, 0.89, 0.50]);
        let m = components(&pred, &reference, &params()).motion.unwrap();
        assert!((m - 1.0).abs() < 1e-12, "{m}");
        // No motion at all in the reference: the component does not apply.
        let mut still = r;
        still.states[1].nodes[0].center = still.states[0].nodes[0].center;
        still.states[1].nodes[1].center = still.states[0].nodes[1].center;
        assert_eq!(
            components(&kitchen(), &RefGraph::new(still, 0.02), &params()).motion,
            None
        );
    }

    #[test]
    fn center_reward_is_gaussian_in_image_plane_and_depth() {
        let mut pred = kitchen();
        pred.states[0].nodes[0].center = Some([0.62, 0.81, 1.35]);
        let c = components(&pred, &reference(), &params()).center.unwrap();
        let r: f64 = (-0.5f64 * 1.0 - 0.5 * 1.0).exp();
        assert!((c - (3.0 + r) / 4.0).abs() < 1e-12, "{c}");
    }

    #[test]
    fn changes_list_states_appearances_and_edges() {
        let k = kitchen();
        let c = changes(&k.states[1], &k.states[2]);
        let kinds: Vec<&str> = c
            .iter()
            .map(|c| match c {
                Change::State { .. } => "state",
                Change::Appear(_) => "appear",
                Change::Vanish(_) => "vanish",
                Change::Add(_) => "add",
                Change::Remove(_) => "remove",
            })
            .collect();
        assert_eq!(
            kinds,
            [
                "state", "appear", "vanish", "vanish", "add", "remove", "remove"
            ]
        );
    }

    #[test]
    fn single_state_references_have_no_transitions() {
        let mut one = kitchen();
        one.states.truncate(1);
        one.actions.clear();
        let r = RefGraph::new(one.clone(), 0.02);
        let c = components(&one, &r, &params());
        assert_eq!((c.transitions, c.actions, c.motion), (None, None, None));
        assert_eq!(c.center, Some(1.0));
    }

    #[test]
    fn weights_of_components_that_do_not_apply_drop_out() {
        let w = GraphWeights::default();
        let c = Components {
            node_f1: Some(1.0),
            edge_f1: Some(0.5),
            node_state: Some(1.0),
            state_count: Some(0.5),
            evidence: Some(0.0),
            ..Components::default()
        };
        // evidence has weight 0; transitions, actions, center, motion do not apply.
        assert_eq!(graph_total(&c, &w), 0.75);
        let w2 = GraphWeights {
            evidence: 4.0,
            ..GraphWeights::default()
        };
        assert_eq!(graph_total(&c, &w2), 3.0 / 8.0);
    }

    #[test]
    fn duplicates_and_empty_keys_are_dropped() {
        let s = state(
            "d",
            &[
                ("Kettle", "full", None),
                ("kettles", "empty", None),
                ("the", "open", None),
            ],
            &[
                ("kettle", "on", "counter"),
                ("Kettle", "on", "counters"),
                ("kettle", "to", "counter"),
            ],
        );
        assert_eq!(s.nodes.len(), 1);
        assert_eq!(s.nodes[0].state.key(), "full");
        assert_eq!(s.edges.len(), 1);
    }
}
