//! The paper's analyses beyond Table 1 (docs/metrics.md § Breakdowns and output length): a
//! submission's figures per group of items (by the sample's source, by question template, by
//! domain, by horizon, or grounding by 2D and 3D target), each group a leaderboard row of its
//! own; and the length of its completions, in characters and words. Pure: no I/O.

use super::aggregate::{self, Scored};
use super::{AnswerKey, ScoringItem};
use crate::domain::{PredictionBody, Row, Target};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::str::FromStr;

/// What items are grouped by.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Facet {
    /// The sample's `source` (`hd-epic`, `hoi`, `robocasa`, …).
    Source,
    /// The item's question `template`.
    Template,
    /// `human` or `robot`.
    Domain,
    /// `atomic`, `short` or `long`.
    Horizon,
    /// The grounding items alone, by target: `2d` (a `box2d`) or `3d` (a `box3d`). Table 1's
    /// one "2D/3D Grounding" cell, split in two.
    Grounding,
}

impl Facet {
    pub const ALL: [Facet; 5] = [
        Facet::Source,
        Facet::Template,
        Facet::Domain,
        Facet::Horizon,
        Facet::Grounding,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            Facet::Source => "source",
            Facet::Template => "template",
            Facet::Domain => "domain",
            Facet::Horizon => "horizon",
            Facet::Grounding => "grounding",
        }
    }

    /// The group an item is in, or none (a multiple-choice item, by `grounding`). `source` is
    /// its sample's. An empty source or template is the group `(none)`.
    pub fn group(self, item: &ScoringItem, source: &str) -> Option<String> {
        let named = |s: &str| {
            if s.trim().is_empty() {
                NONE.to_owned()
            } else {
                s.to_owned()
            }
        };
        match self {
            Facet::Source => Some(named(source)),
            Facet::Template => Some(named(&item.template)),
            Facet::Domain => Some(item.domain.as_str().to_owned()),
            Facet::Horizon => Some(item.horizon.as_str().to_owned()),
            Facet::Grounding => match &item.key {
                AnswerKey::Grounding { target, .. } => Some(
                    match target {
                        Target::Box2d { .. } => "2d",
                        Target::Box3d { .. } => "3d",
                    }
                    .to_owned(),
                ),
                AnswerKey::Choice { .. } => None,
            },
        }
    }
}

/// The group of the items whose source or template is empty.
pub const NONE: &str = "(none)";

impl fmt::Display for Facet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Facet {
    type Err = String;
    fn from_str(s: &str) -> Result<Facet, String> {
        Facet::ALL
            .into_iter()
            .find(|f| f.as_str() == s)
            .ok_or_else(|| {
                format!(
                    "unknown breakdown `{}`; expected source, template, domain, horizon or grounding",
                    s.chars().take(40).collect::<String>()
                )
            })
    }
}

/// One row per group, from the scored items with their groups (items in no group left out).
pub fn rows<'a>(
    items: impl IntoIterator<Item = (Option<String>, Scored<'a>)>,
) -> BTreeMap<String, Row> {
    let mut groups: BTreeMap<String, Vec<Scored<'a>>> = BTreeMap::new();
    for (group, scored) in items {
        if let Some(g) = group {
            groups.entry(g).or_default().push(scored);
        }
    }
    groups
        .into_iter()
        .map(|(g, items)| (g, aggregate::row(items)))
        .collect()
}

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
    fn of(mut values: Vec<u64>) -> Option<LengthStats> {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_count_characters_and_words_of_completions_only() {
        let bodies = [
            PredictionBody::output("<answer>A</answer>"),
            PredictionBody::output("héllo wörld\n<answer>B</answer>"),
            PredictionBody::output(""),
            PredictionBody::empty(),
        ];
        let l = output_lengths(&bodies);
        assert_eq!((l.completions, l.structured), (3, 1));
        let c = l.characters.unwrap();
        assert_eq!((c.max, c.median), (30, 18.0));
        assert!((c.mean - 16.0).abs() < 1e-12);
        assert_eq!(l.words.unwrap().max, 3);
        assert_eq!(output_lengths(&[PredictionBody::empty()]).characters, None);
    }

    #[test]
    fn percentiles_are_by_nearest_rank() {
        let s = LengthStats::of((1..=10).collect()).unwrap();
        assert_eq!((s.p90, s.max, s.median), (9, 10, 5.5));
        let s = LengthStats::of(vec![7]).unwrap();
        assert_eq!((s.p90, s.median), (7, 7.0));
        let s = LengthStats::of((1..=11).collect()).unwrap();
        assert_eq!((s.p90, s.median), (10, 6.0));
    }

    #[test]
    fn facets_parse_and_name_themselves() {
        for f in Facet::ALL {
            assert_eq!(f.as_str().parse::<Facet>(), Ok(f));
        }
        assert!(
            "scene"
                .parse::<Facet>()
                .unwrap_err()
                .contains("expected source")
        );
    }
}
