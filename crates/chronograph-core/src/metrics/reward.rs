//! The RL reward (docs/metrics.md § The reward): the weighted mean of format, graph and answer over
//! the terms that apply to the item.

use super::params::RewardWeights;

/// `(l_fmt·format + l_graph·graph + l_ans·answer) / (sum of the l's that apply)`; `format` and
/// `graph` are `None` for an item without a reference trace. 0 when the weights that apply
/// sum to 0.
pub fn reward(
    format: Option<f64>,
    graph: Option<f64>,
    answer: f64,
    grounding: bool,
    w: &RewardWeights,
) -> f64 {
    let l_ans = if grounding { w.grounding } else { w.mc };
    // Sums run left to right, as the formula is written.
    let (sum, weight) = match (format, graph) {
        (Some(f), Some(g)) => (
            w.format * f + w.graph * g + l_ans * answer,
            w.format + w.graph + l_ans,
        ),
        _ => (l_ans * answer, l_ans),
    };
    if weight > 0.0 { sum / weight } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn terms_that_do_not_apply_drop_out() {
        let w = RewardWeights::default();
        assert_eq!(reward(None, None, 1.0, false, &w), 1.0);
        assert_eq!(reward(None, None, 0.25, true, &w), 0.25);
        assert!((reward(Some(1.0), Some(0.5), 1.0, false, &w) - 0.8).abs() < 1e-15);
        assert_eq!(reward(Some(0.0), Some(0.0), 1.0, false, &w), 0.5);
        let answer_only = RewardWeights {
            format: 0.0,
            graph: 0.0,
            mc: 0.0,
            grounding: 1.0,
        };
        assert_eq!(reward(None, None, 1.0, false, &answer_only), 0.0);
    }
}
