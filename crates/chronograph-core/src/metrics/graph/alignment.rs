//! State similarity and the Needleman–Wunsch alignment of predicted to reference states.

use super::GState;
use super::reference::{NameSims, RefGraph};
use crate::metrics::text::{soft_f1, text_sim};

/// The state similarities of a prediction against a reference, with their name F1s.
pub(super) struct StateSims {
    n: usize,
    /// `soft_f1(names(P_i), names(Q_j), text_sim)`.
    names_f1: Vec<f64>,
    /// `sim(P_i, Q_j) = eta·text_sim(descriptions) + (1 - eta)·names_f1`.
    sim: Vec<f64>,
}

impl StateSims {
    pub(super) fn new(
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

    pub(super) fn names_f1(&self, i: usize, j: usize) -> f64 {
        self.names_f1[i * self.n + j]
    }

    pub(super) fn sim(&self, i: usize, j: usize) -> f64 {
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
pub(super) fn needleman_wunsch(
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
