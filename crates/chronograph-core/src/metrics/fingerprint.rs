//! Versioning (docs/metrics.md § Versioning): the metric version and the fingerprint of the
//! parameters in force, hex SHA-256 of their canonical JSON.
//!
//! Canonical JSON here: objects with keys in byte order, no white space, numbers as serde_json
//! writes an f64 (shortest round-trip form, always with a fraction or exponent: `8.0`, `0.02`).

use super::params::MetricParams;
use serde_json::Value;
use sha2::{Digest, Sha256};

/// The metric suite every score of this build carries.
pub const METRICS_VERSION: &str = "chronograph-v1";

/// Writes `v` as canonical JSON.
pub fn canonical_json(v: &Value) -> String {
    let mut out = String::new();
    write_canonical(v, &mut out);
    out
}

fn write_canonical(v: &Value, out: &mut String) {
    match v {
        Value::Object(map) => {
            let mut entries: Vec<_> = map.iter().collect();
            entries.sort_by(|a, b| a.0.as_bytes().cmp(b.0.as_bytes()));
            out.push('{');
            for (i, (k, v)) in entries.into_iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                out.push_str(&Value::String(k.clone()).to_string());
                out.push(':');
                write_canonical(v, out);
            }
            out.push('}');
        }
        Value::Array(items) => {
            out.push('[');
            for (i, v) in items.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                write_canonical(v, out);
            }
            out.push(']');
        }
        scalar => out.push_str(&scalar.to_string()),
    }
}

/// The fingerprint of `params`: hex SHA-256 of their canonical JSON.
pub fn fingerprint(params: &MetricParams) -> String {
    let value = serde_json::to_value(params).expect("parameters are plain numbers");
    hex::encode(Sha256::digest(canonical_json(&value).as_bytes()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn canonical_form_sorts_keys_and_drops_space() {
        let v: Value = serde_json::from_str(r#"{"b": 1.0, "a": {"d": [1, 2], "c": "x"}}"#).unwrap();
        assert_eq!(canonical_json(&v), r#"{"a":{"c":"x","d":[1,2]},"b":1.0}"#);
    }

    #[test]
    fn the_default_fingerprint_is_pinned() {
        // Also: python3 -c 'import json,hashlib; print(hashlib.sha256(json.dumps(P,
        // sort_keys=True, separators=(",", ":")).encode()).hexdigest())' for the defaults P.
        assert_eq!(
            fingerprint(&MetricParams::default()),
            "8c7f60a55027f364728c14d503b6276f55141b25f18a850aef92dbaee14e3716"
        );
    }

    #[test]
    fn fingerprint_changes_with_any_parameter() {
        let base = MetricParams::default();
        let f = fingerprint(&base);
        assert_eq!(f.len(), 64);
        assert_eq!(f, fingerprint(&MetricParams::default()));
        let mut other = base.clone();
        other.graph_weights.evidence = 0.5;
        assert_ne!(f, fingerprint(&other));
        let mut other = base.clone();
        other.reward.mc = 0.6;
        assert_ne!(f, fingerprint(&other));
        // A trace bound counts once it differs from its default (the defaults are left out,
        // so that the pinned fingerprint above stays chronograph-v1's).
        let mut other = base;
        other.trace_limits.nodes_per_state = 512;
        assert_ne!(f, fingerprint(&other));
        other.trace_limits.nodes_per_state = 0;
        assert!(other.validate().is_err());
    }
}
