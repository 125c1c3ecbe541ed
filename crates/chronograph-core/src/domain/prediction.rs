//! A submitted prediction (docs/data.md § Predictions): the model's raw completion, or structured
//! fields. Structured fields stay raw JSON values: the scorer reads them leniently (docs/metrics.md
//! § Reading a prediction), so a malformed trace lowers a score and never fails a submission.

use serde::{Deserialize, Serialize};
use serde_json::Value;

/// One prediction for one item.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Prediction {
    pub item: String,
    #[serde(flatten)]
    pub body: PredictionBody,
}

/// What a prediction holds: a raw completion or the structured fields, never both.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum PredictionBody {
    /// The model's raw completion, parsed as docs/metrics.md § Reading a prediction says.
    Output { output: String },
    /// Structured fields; a record with none of them is an empty prediction.
    Structured {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        answer: Option<Value>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        trace: Option<Value>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        evidence: Option<Value>,
    },
}

impl PredictionBody {
    /// A raw completion, as a reward rollout carries it.
    pub fn output(text: impl Into<String>) -> Self {
        PredictionBody::Output {
            output: text.into(),
        }
    }

    /// A record with neither `output` nor any structured field.
    pub fn empty() -> Self {
        PredictionBody::Structured {
            answer: None,
            trace: None,
            evidence: None,
        }
    }
}
