//! The eight components of the graph reward (node and edge F1, node states, state count,
//! transitions, actions, centres, motion), from an aligned and matched prediction.

use super::alignment::StateSims;
use super::changes::{change_sim, changes, edge_sim};
use super::matching::{NodePairs, align_and_match};
use super::reference::{NameIndex, NameSims, RefGraph, dot, length, sub};
use super::{GState, GTrace};
use crate::domain::Components;
use crate::metrics::params::MetricParams;
use crate::metrics::text::{key_match, soft_f1, text_sim};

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
