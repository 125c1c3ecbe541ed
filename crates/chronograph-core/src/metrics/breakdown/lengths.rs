//! The length of a submission's completions, in characters and words: mean, median, 90th
//! percentile and maximum.

use crate::domain::PredictionBody;
use serde::{Deserialize, Serialize};

/// Mean, median, 90th percentile and maximum of a set of lengths.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct LengthStats {
    pub mean: f64,
    /// The middle value, or the mean of the two middle ones.
    pub median: f64,
    /// By nearest rank: the smallest length at least 90% of the completions do not exceed.
    pub p90: u64,
    pub max: u64,
}

impl LengthStats {
    pub(super) fn of(mut values: Vec<u64>) -> Option<LengthStats> {
        if values.is_empty() {
            return None;
        }
        values.sort_unstable();
        let n = values.len();
        let mean = values.iter().map(|&v| v as f64).sum::<f64>() / n as f64;
        let median = if n % 2 == 1 {
            values[n / 2] as f64
        } else {
            (values[n / 2 - 1] as f64 + values[n / 2] as f64) / 2.0
        };
        // Nearest rank: ceil(0.9 n), 1-based.
        let rank = (n * 9).div_ceil(10).max(1);
        Some(LengthStats {
            mean,
            median,
            p90: values[rank - 1],
            max: values[n - 1],
        })
    }
}

/// How long a submission's completions are (the paper compares graph and free-form reasoning).
/// Only raw completions (`output`) have a length; structured predictions are counted apart.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct OutputLengths {
    /// Predictions given as a raw completion.
    pub completions: u64,
    /// Predictions given as structured fields, which have no length.
    pub structured: u64,
    /// Unicode characters (scalar values) per completion.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub characters: Option<LengthStats>,
    /// Words per completion: runs of non-white-space characters, a tokenizer-free count.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub words: Option<LengthStats>,
}

/// The lengths of the given predictions' completions.
pub fn output_lengths<'a>(bodies: impl IntoIterator<Item = &'a PredictionBody>) -> OutputLengths {
    let mut characters = Vec::new();
    let mut words = Vec::new();
    let mut structured = 0;
    for body in bodies {
        match body {
            PredictionBody::Output { output } => {
                characters.push(output.chars().count() as u64);
                words.push(output.split_whitespace().count() as u64);
            }
            PredictionBody::Structured { .. } => structured += 1,
        }
    }
    OutputLengths {
        completions: characters.len() as u64,
        structured,
        characters: LengthStats::of(characters),
        words: LengthStats::of(words),
    }
}
