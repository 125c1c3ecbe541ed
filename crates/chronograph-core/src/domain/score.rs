//! Scores (docs/data.md § Scores): the per-item record and the leaderboard row of a submission.

use super::vocab::{Cell, Setting};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The graph-reward components of one item; `None` where a component has nothing to measure.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Components {
    pub node_f1: Option<f64>,
    pub edge_f1: Option<f64>,
    pub node_state: Option<f64>,
    pub state_count: Option<f64>,
    pub transitions: Option<f64>,
    pub actions: Option<f64>,
    pub center: Option<f64>,
    pub motion: Option<f64>,
    pub evidence: Option<f64>,
}

/// The names of the components, in the order they are reported.
pub const COMPONENT_NAMES: [&str; 9] = [
    "node_f1",
    "edge_f1",
    "node_state",
    "state_count",
    "transitions",
    "actions",
    "center",
    "motion",
    "evidence",
];

impl Components {
    /// The components in `COMPONENT_NAMES` order.
    pub fn values(&self) -> [Option<f64>; 9] {
        let Components {
            node_f1,
            edge_f1,
            node_state,
            state_count,
            transitions,
            actions,
            center,
            motion,
            evidence,
        } = *self;
        [
            node_f1,
            edge_f1,
            node_state,
            state_count,
            transitions,
            actions,
            center,
            motion,
            evidence,
        ]
    }

    /// The components from their values in `COMPONENT_NAMES` order (`values` read back).
    pub fn from_values(values: [Option<f64>; 9]) -> Components {
        let [
            node_f1,
            edge_f1,
            node_state,
            state_count,
            transitions,
            actions,
            center,
            motion,
            evidence,
        ] = values;
        Components {
            node_f1,
            edge_f1,
            node_state,
            state_count,
            transitions,
            actions,
            center,
            motion,
            evidence,
        }
    }

    /// `(name, value)` for every applicable component.
    pub fn applicable(&self) -> impl Iterator<Item = (&'static str, f64)> {
        COMPONENT_NAMES
            .into_iter()
            .zip(self.values())
            .filter_map(|(name, v)| v.map(|v| (name, v)))
    }

    /// The same components, every applicable one set to `value` (a failed wrapper, a missing item).
    pub fn all_applicable_set_to(&self, value: f64) -> Components {
        let set = |c: Option<f64>| c.map(|_| value);
        Components {
            node_f1: set(self.node_f1),
            edge_f1: set(self.edge_f1),
            node_state: set(self.node_state),
            state_count: set(self.state_count),
            transitions: set(self.transitions),
            actions: set(self.actions),
            center: set(self.center),
            motion: set(self.motion),
            evidence: set(self.evidence),
        }
    }
}

/// The score of one item.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct ItemScore {
    pub item: String,
    /// The leaderboard score: 0/1 for multiple choice, exp(-alpha d) for grounding.
    pub answer: f64,
    /// Whether an answer could be read at all.
    pub parsed: bool,
    pub format: Option<f64>,
    pub graph: Option<f64>,
    pub components: Option<Components>,
    pub reward: f64,
}

/// One item's score with what error analysis needs (docs/data.md § Per-item records): the
/// score's fields, then the item's cell, template, domain and horizon, the answer the scorer
/// read, the reference answer, and why no answer was read. Only for the splits whose truth may
/// be shown (`score --per-item` offline, a team's own sft and rl submissions).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct ItemRecord {
    #[serde(flatten)]
    pub score: ItemScore,
    pub setting: Setting,
    pub category: super::vocab::Category,
    pub template: String,
    pub domain: super::vocab::Domain,
    pub horizon: super::vocab::Horizon,
    /// No record was submitted for the item.
    pub missing: bool,
    /// The answer the scorer read: a letter (`"B"`), or the numbers of a grounding answer.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub extracted: Option<serde_json::Value>,
    /// The reference answer: a letter, or `{"box2d"|"box3d": {"min", "max"}}`.
    pub reference_answer: serde_json::Value,
    /// Why `parsed` is false: missing, no answer, not one of the choices, not a number, the
    /// wrong number of coordinates...
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// Item counts of one cell.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct CellCounts {
    pub items: u64,
    pub missing: u64,
    pub unparsed: u64,
}

/// Means (×100) over the items with a reference trace.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct GraphMeans {
    pub items: u64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub format: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub graph: Option<f64>,
    /// Means of each component over the items where it applies.
    #[serde(default, flatten)]
    #[schema(value_type = BTreeMap<String, f64>)]
    pub components: BTreeMap<String, f64>,
}

/// A submission's leaderboard row: values ×100, unrounded; a cell with no items is absent.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Row {
    /// By `setting.category`.
    #[schema(value_type = BTreeMap<String, f64>)]
    pub cells: BTreeMap<Cell, f64>,
    /// By setting.
    #[schema(value_type = BTreeMap<String, f64>)]
    pub tracks: BTreeMap<Setting, f64>,
    pub overall: Option<f64>,
    /// By `setting.category`.
    #[schema(value_type = BTreeMap<String, CellCounts>)]
    pub counts: BTreeMap<Cell, CellCounts>,
    pub graph: GraphMeans,
}

/// One figure of a row: `overall`, a track average, or a cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Figure {
    Overall,
    Track(Setting),
    Cell(Cell),
}

impl Figure {
    /// Every figure: overall, the three tracks, the 13 cells.
    pub fn all() -> impl Iterator<Item = Figure> {
        std::iter::once(Figure::Overall)
            .chain(Setting::ALL.iter().map(|&s| Figure::Track(s)))
            .chain(Cell::all().map(Figure::Cell))
    }

    /// Whether an item of `cell` counts in this figure.
    pub fn includes(self, cell: Cell) -> bool {
        match self {
            Figure::Overall => true,
            Figure::Track(s) => cell.setting == s,
            Figure::Cell(c) => cell == c,
        }
    }

    /// The key of the figure in rows, intervals and comparisons: `overall`, `static`, `static.action`.
    pub fn key(self) -> String {
        match self {
            Figure::Overall => "overall".into(),
            Figure::Track(s) => s.to_string(),
            Figure::Cell(c) => c.to_string(),
        }
    }
}

impl Row {
    /// The value (×100) of a figure, if the row has it.
    pub fn figure(&self, f: Figure) -> Option<f64> {
        match f {
            Figure::Overall => self.overall,
            Figure::Track(s) => self.tracks.get(&s).copied(),
            Figure::Cell(c) => self.cells.get(&c).copied(),
        }
    }
}
