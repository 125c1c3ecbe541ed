//! A request's prediction records as a client sent them, read once where they arrive (an HTTP
//! body's JSON values, or gRPC's typed messages), and kept with their canonical JSON.

use super::record_from_value;
use crate::bundle::FieldError;
use crate::domain::Prediction;
use serde_json::Value;

/// The prediction records of a request as a client sent them, read once where they arrive: the
/// records as one JSON array (what is stored as submitted, and what an Idempotency-Key's hash
/// covers), and each record's item id (to name it in errors) and what it reads as. HTTP builds
/// them from the body's JSON values, gRPC from its typed messages (no JSON in between), and the
/// server's use cases take them as they are.
#[derive(Clone, Debug, PartialEq)]
pub struct Records {
    json: String,
    read: Vec<RecordRead>,
}

/// One record of `Records`: its item id, if it names one, and what it reads as.
pub type RecordRead = (Option<String>, Result<Prediction, Vec<FieldError>>);

impl Records {
    /// The records of a JSON body (`file` names them in errors: `predictions`), in order: the
    /// `i`-th is record `i + 1`.
    pub fn from_values(values: Vec<Value>, file: &str) -> Records {
        // A `Value`'s text is its canonical JSON: serde_json's maps keep their keys in byte
        // order, and its numbers and strings are written as `metrics::fingerprint` writes them.
        let array = Value::Array(values);
        let json = array.to_string();
        let Value::Array(values) = array else {
            unreachable!("built as an array just above")
        };
        let read = values
            .into_iter()
            .enumerate()
            .map(|(i, v)| {
                let id = v.get("item").and_then(Value::as_str).map(str::to_string);
                (id, record_from_value(v, file, i + 1))
            })
            .collect();
        Records { json, read }
    }

    /// Records built from typed predictions (a gRPC request's messages), each checked as a JSON
    /// record's fields are: an item id must not be empty.
    pub fn from_predictions(predictions: Vec<Prediction>, file: &str) -> Records {
        let json = Value::Array(
            predictions
                .iter()
                .map(|p| serde_json::to_value(p).unwrap_or(Value::Null))
                .collect(),
        )
        .to_string();
        let read = predictions
            .into_iter()
            .enumerate()
            .map(|(i, p)| {
                let id = Some(p.item.clone());
                let read = if p.item.is_empty() {
                    Err(vec![FieldError::new(
                        file,
                        i + 1,
                        "item",
                        "must be a non-empty string (an item id)",
                    )])
                } else {
                    Ok(p)
                };
                (id, read)
            })
            .collect();
        Records { json, read }
    }

    /// The records as one JSON array, canonical (keys in byte order, no spaces).
    pub fn json(&self) -> &str {
        &self.json
    }

    /// How many records there are.
    pub fn len(&self) -> usize {
        self.read.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.read.is_empty()
    }

    /// Each record's item id and what it reads as, in order.
    pub fn read(&self) -> &[RecordRead] {
        &self.read
    }

    /// The records' JSON and what each reads as.
    pub fn into_parts(self) -> (String, Vec<RecordRead>) {
        (self.json, self.read)
    }
}
