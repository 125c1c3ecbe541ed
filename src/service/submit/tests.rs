//! The request hash of a submission, against the formula it had before records were typed.

use super::*;
use crate::domain::{CoordMode, Split};
use serde_json::json;

/// The hash an Idempotency-Key is bound to is the hash of the request's canonical JSON as it
/// was computed from JSON values before the records were typed: a retry sent to a newer
/// build (the demo's baselines, replayed at every start) is still a replay.
#[test]
fn the_request_hash_is_the_canonical_json_of_the_request() {
    let records = vec![
        json!({"item": "a", "output": "<answer>B</answer>", "meta": {"z": 1, "a": [1.5, "é\n"]}}),
        json!({"item": "b", "answer": {"box": [0.1, 0.2, 0.3, 0.4]}, "trace": null}),
    ];
    let request = SubmitRequest {
        split: Split::Sft,
        model: ModelInfo {
            name: "m".into(),
            ..ModelInfo::default()
        },
        coord_mode: CoordMode::Rel1000,
        public: true,
        predictions: Records::from_values(records.clone(), "predictions"),
    };
    let before = serde_json::json!({
        "split": request.split,
        "model": request.model,
        "coord_mode": request.coord_mode,
        "public": request.public,
        "predictions": records,
    });
    let before = hex::encode(Sha256::digest(
        metrics::fingerprint::canonical_json(&before).as_bytes(),
    ));
    assert_eq!(request_hash(&request), before);
}
