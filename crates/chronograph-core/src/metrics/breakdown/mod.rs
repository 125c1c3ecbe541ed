//! The paper's analyses beyond Table 1 (docs/metrics.md § Breakdowns and output length): a
//! submission's figures per group of items (by the sample's source, by question template, by
//! domain, by horizon, or grounding by 2D and 3D target), each group a leaderboard row of its
//! own; and the length of its completions, in characters and words. Pure: no I/O.

mod lengths;
mod plan;
use super::aggregate::{self, Scored};
use super::{AnswerKey, ScoringItem};
use crate::domain::{Cell, Row, Setting, Target};
pub use lengths::{LengthStats, OutputLengths, output_lengths};
pub use plan::{Plan, PlanItem, plan};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::str::FromStr;

/// What items are grouped by.
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    PartialOrd,
    Ord,
    Hash,
    Serialize,
    Deserialize,
    utoipa::ToSchema,
)]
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

/// One figure of a group's row: what a `Plan` shows or withholds per partition.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
enum Part {
    Cell(Cell),
    Track(Setting),
    Overall,
    Graph,
}

impl Part {
    /// In the order a plan takes them: a figure over more items first.
    fn all() -> impl Iterator<Item = Part> {
        std::iter::once(Part::Overall)
            .chain(Setting::ALL.iter().map(|&s| Part::Track(s)))
            .chain(Cell::all().map(Part::Cell))
            .chain([Part::Graph])
    }

    /// Whether an answer figure of this part is over an item of `cell` (the graph means are
    /// over items of every cell: none of them is).
    fn holds(self, cell: Cell) -> bool {
        match self {
            Part::Cell(c) => c == cell,
            Part::Track(s) => cell.setting == s,
            Part::Overall => true,
            Part::Graph => false,
        }
    }
}

/// A partition of the items that figures finer than the board's are published over: a
/// breakdown's facet, or the filtered board's slices by domain and horizon together (by one of
/// them alone, a slice is the facet's group).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Partition {
    By(Facet),
    DomainHorizon,
}

impl Partition {
    /// Every partition, in the order a plan takes them: the filtered boards' first (the page
    /// shows them), then grounding's two targets, source and template.
    pub const ALL: [Partition; 6] = [
        Partition::By(Facet::Domain),
        Partition::By(Facet::Horizon),
        Partition::DomainHorizon,
        Partition::By(Facet::Grounding),
        Partition::By(Facet::Source),
        Partition::By(Facet::Template),
    ];

    /// The group an item is in; `domain/horizon` for the joint slices.
    pub fn group(self, item: &ScoringItem, source: &str) -> Option<String> {
        match self {
            Partition::By(f) => f.group(item, source),
            Partition::DomainHorizon => Some(format!(
                "{}/{}",
                item.domain.as_str(),
                item.horizon.as_str()
            )),
        }
    }
}

#[cfg(test)]
mod tests;
