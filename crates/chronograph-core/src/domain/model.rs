//! The model a submission is for: the one typed shape it has in requests, in the store, in
//! replies and in the OpenAPI schema, with the length limits every leaderboard read relies on.

use serde::{Deserialize, Serialize};

/// The model a submission is for.
///
/// The fields are declared in alphabetical order on purpose: submissions stored before the model
/// was typed hold it as a JSON object with sorted keys (serde_json's map), and this order
/// serializes to the same bytes, so replies and exports read the same as they did.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ModelInfo {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kind: Option<String>,
    pub name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub params: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub url: Option<String>,
}

impl ModelInfo {
    /// The longest text of `name`, in characters.
    pub const NAME_LIMIT: usize = 128;

    /// The longest text of each field, in characters: every leaderboard read carries them.
    pub const LIMITS: [(&'static str, usize); 5] = [
        ("name", Self::NAME_LIMIT),
        ("params", 32),
        ("kind", 32),
        ("url", 512),
        ("description", 2000),
    ];

    /// What is wrong with it, as `(field, problem)`: an empty name, and every field over its
    /// limit (with the limit).
    pub fn problems(&self) -> Vec<(&'static str, String)> {
        let ModelInfo {
            description,
            kind,
            name,
            params,
            url,
        } = self;
        let mut out = Vec::new();
        if name.trim().is_empty() {
            out.push(("name", "must not be empty".to_string()));
        }
        let values = [
            Some(name),
            params.as_ref(),
            kind.as_ref(),
            url.as_ref(),
            description.as_ref(),
        ];
        for ((field, max), value) in Self::LIMITS.iter().zip(values) {
            if let Some(v) = value
                && v.chars().count() > *max
            {
                out.push((
                    *field,
                    format!("is {} characters; at most {max}", v.chars().count()),
                ));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn serializes_as_a_sorted_json_object_does() {
        let m = ModelInfo {
            description: Some("d".into()),
            kind: Some("open".into()),
            name: "m".into(),
            params: Some("7B".into()),
            url: Some("https://example.org".into()),
        };
        let sorted: serde_json::Value = serde_json::to_value(&m).unwrap();
        assert_eq!(serde_json::to_string(&m).unwrap(), sorted.to_string());
    }

    #[test]
    fn names_every_problem() {
        let m = ModelInfo {
            name: " ".into(),
            params: Some("x".repeat(33)),
            ..ModelInfo::default()
        };
        let fields: Vec<_> = m.problems().into_iter().map(|(f, _)| f).collect();
        assert_eq!(fields, ["name", "params"]);
    }
}
