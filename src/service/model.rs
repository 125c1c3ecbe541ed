//! The model a submission is for, with the limits every leaderboard read relies on.

use crate::error::{Detail, Error, Result};
use serde::{Deserialize, Serialize};

/// The model a submission is for.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ModelInfo {
    pub name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub params: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kind: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub url: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
}

impl ModelInfo {
    /// The longest text of each field, in characters: every leaderboard read carries them.
    pub const LIMITS: [(&'static str, usize); 5] = [
        ("name", 128),
        ("params", 32),
        ("kind", 32),
        ("url", 512),
        ("description", 2000),
    ];

    /// Refuses an empty name and any field over its limit, naming each (with the limit).
    pub fn check(&self, record: &str) -> Result<()> {
        let ModelInfo {
            name,
            params,
            kind,
            url,
            description,
        } = self;
        let mut details = Vec::new();
        if name.trim().is_empty() {
            details.push(Detail {
                record: record.into(),
                field: "model.name".into(),
                message: "must not be empty".into(),
            });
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
                details.push(Detail {
                    record: record.into(),
                    field: format!("model.{field}"),
                    message: format!("is {} characters; at most {max}", v.chars().count()),
                });
            }
        }
        if details.is_empty() {
            Ok(())
        } else {
            Err(Error::invalid("invalid model", details))
        }
    }
}
