//! Confidence (docs/metrics.md § Aggregation): 95% percentile-bootstrap intervals over the items of
//! a figure, and paired-bootstrap p-values between two submissions. Resamples depend only on the
//! number of items and the seed, so every submission is resampled alike and comparisons are paired.

/// splitmix64: small, fast, and the same everywhere (the resamples must be reproducible).
pub struct SplitMix(pub u64);

impl SplitMix {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (Lemire's multiply-shift; the tiny bias is the same for everyone).
    fn below(&mut self, n: usize) -> usize {
        ((u128::from(self.next_u64()) * n as u128) >> 64) as usize
    }
}

/// How the bootstrap is run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Bootstrap {
    pub resamples: usize,
    pub seed: u64,
}

impl Default for Bootstrap {
    fn default() -> Self {
        Bootstrap {
            resamples: 1000,
            seed: 2027,
        }
    }
}

impl Bootstrap {
    /// The means of `values` over every resample, in resample order.
    fn resampled_means(&self, values: &[f64]) -> Vec<f64> {
        let n = values.len();
        let mut rng = SplitMix(self.seed ^ (n as u64).wrapping_mul(0x2545_F491_4F6C_DD1D));
        (0..self.resamples)
            .map(|_| {
                let mut sum = 0.0;
                for _ in 0..n {
                    sum += values[rng.below(n)];
                }
                sum / n as f64
            })
            .collect()
    }

    /// The 95% percentile interval of the mean of `values` (×100, like the figures): the 2.5th
    /// and 97.5th percentiles of the resampled means, by nearest rank. `None` for no values.
    pub fn interval(&self, values: &[f64]) -> Option<[f64; 2]> {
        if values.is_empty() || self.resamples == 0 {
            return None;
        }
        let mut means = self.resampled_means(values);
        means.sort_by(f64::total_cmp);
        let rank = |q: f64| ((q * means.len() as f64).ceil() as usize).clamp(1, means.len()) - 1;
        Some([means[rank(0.025)] * 100.0, means[rank(0.975)] * 100.0])
    }

    /// The two-sided paired-bootstrap p-value that `a` and `b` (item-aligned) have the same
    /// mean: twice the share of resamples on the far side of 0 from the observed difference,
    /// at most 1. Identical submissions give 1.
    pub fn paired_p_value(&self, a: &[f64], b: &[f64]) -> Option<f64> {
        if a.is_empty() || a.len() != b.len() || self.resamples == 0 {
            return None;
        }
        let diffs: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
        let observed = diffs.iter().sum::<f64>() / diffs.len() as f64;
        if observed == 0.0 {
            return Some(1.0);
        }
        let means = self.resampled_means(&diffs);
        let against = means
            .iter()
            .filter(|&&m| if observed > 0.0 { m <= 0.0 } else { m >= 0.0 })
            .count();
        Some((2.0 * against as f64 / means.len() as f64).min(1.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervals_hold_the_mean_and_are_reproducible() {
        let b = Bootstrap::default();
        let values: Vec<f64> = (0..200)
            .map(|i| if i % 4 == 0 { 0.0 } else { 1.0 })
            .collect();
        let [lo, hi] = b.interval(&values).unwrap();
        assert!(lo < 75.0 && 75.0 < hi, "{lo} {hi}");
        assert!(hi - lo < 15.0);
        assert_eq!(b.interval(&values), b.interval(&values));
        assert_eq!(b.interval(&[]), None);
        assert_eq!(b.interval(&[1.0, 1.0]), Some([100.0, 100.0]));
    }

    #[test]
    fn paired_p_values() {
        let b = Bootstrap::default();
        let a: Vec<f64> = (0..300).map(|i| f64::from(i % 10 < 8)).collect();
        let worse: Vec<f64> = (0..300).map(|i| f64::from(i % 10 < 4)).collect();
        assert!(b.paired_p_value(&a, &worse).unwrap() < 0.01);
        assert_eq!(b.paired_p_value(&a, &a), Some(1.0));
        let mut near = a.clone();
        near[0] = 1.0 - near[0];
        assert!(b.paired_p_value(&a, &near).unwrap() > 0.5);
    }
}
