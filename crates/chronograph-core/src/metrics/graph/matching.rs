//! Node matching: greedy one-to-one pairs of predicted and reference nodes by name similarity,
//! and the alignment with the node pairs of every aligned state.

use super::alignment::{StateSims, needleman_wunsch};
use super::reference::{NameIndex, NameSims, RefGraph};
use super::{GState, GTrace};
use crate::metrics::params::MetricParams;
use crate::metrics::text::text_sim;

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
    pub(super) fn new(len: usize) -> Taken {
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
pub(super) fn align_and_match(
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
