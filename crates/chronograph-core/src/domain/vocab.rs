//! The benchmark's closed vocabularies (docs/data.md § A benchmark bundle): splits, settings,
//! categories, domains, horizons and coordinate modes, with their wire names and the paper's column
//! labels.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// Declares a closed vocabulary: an enum whose wire name is its snake_case variant, with
/// `ALL` in declaration order (the order the leaderboard uses), `as_str` and `FromStr`.
macro_rules! vocabulary {
    ($(#[$meta:meta])* $name:ident { $($variant:ident => $wire:literal),+ $(,)? }) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize, utoipa::ToSchema)]
        #[serde(rename_all = "snake_case")]
        pub enum $name { $($variant),+ }

        impl $name {
            /// Every value, in the order the leaderboard lists them.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];

            /// The wire name.
            pub fn as_str(self) -> &'static str {
                match self { $($name::$variant => $wire),+ }
            }

            /// The accepted wire names, for error messages.
            pub fn expected() -> String {
                [$($wire),+].map(|w| format!("`{w}`")).join(", ")
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(self.as_str())
            }
        }

        impl FromStr for $name {
            type Err = String;
            fn from_str(s: &str) -> Result<Self, String> {
                match s {
                    $($wire => Ok($name::$variant),)+
                    other => Err(format!("`{other}` is not one of {}", $name::expected())),
                }
            }
        }
    };
}

vocabulary! {
    /// A benchmark split; `eval` is the held-out leaderboard split.
    Split { Sft => "sft", Rl => "rl", Eval => "eval" }
}

vocabulary! {
    /// The question setting.
    Setting { Understanding => "understanding", History => "history", Static => "static" }
}

vocabulary! {
    /// The reasoning category; `grounding` exists only in `static`.
    Category {
        Action => "action",
        Affordance => "affordance",
        Spatial => "spatial",
        StateChange => "state_change",
        Grounding => "grounding",
    }
}

vocabulary! {
    /// Where the interaction comes from: egocentric human video or a simulated robot.
    Domain { Human => "human", Robot => "robot" }
}

vocabulary! {
    /// How many sub-actions the interaction spans: 1, 2–4, 5 or more.
    Horizon { Atomic => "atomic", Short => "short", Long => "long" }
}

vocabulary! {
    /// How a submission writes 2D points (docs/data.md § Predictions); `norm01` unless it says
    /// otherwise.
    CoordMode { Norm01 => "norm01", Rel1000 => "rel1000", Pixels => "pixels" }
}

/// A leaderboard cell: one (setting, category) pair, keyed `setting.category` on the wire.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Cell {
    pub setting: Setting,
    pub category: Category,
}

impl Cell {
    /// The 13 cells of ChronoGraphBench in the paper's Table 1 order.
    pub fn all() -> impl Iterator<Item = Cell> {
        Setting::ALL.iter().flat_map(|&setting| {
            Category::ALL
                .iter()
                .copied()
                .filter(move |&category| Cell::is_valid(setting, category))
                .map(move |category| Cell { setting, category })
        })
    }

    /// `grounding` is asked only in static-conditioned planning.
    pub fn is_valid(setting: Setting, category: Category) -> bool {
        category != Category::Grounding || setting == Setting::Static
    }

    /// The paper's column label (docs/data.md § A benchmark bundle).
    pub fn label(self) -> &'static str {
        match (self.setting, self.category) {
            (Setting::Understanding, Category::Action) => "Action Recognition",
            (Setting::Understanding, Category::Affordance) => "Affordance Recognition",
            (Setting::Understanding, Category::Spatial) => "Spatial Reasoning",
            (Setting::Understanding, Category::StateChange) => "State Change Recognition",
            (_, Category::Action) => "Action Prediction",
            (_, Category::Affordance) => "Affordance Prediction",
            (_, Category::Spatial) => "Spatial Prediction",
            (_, Category::StateChange) => "State Change Prediction",
            (_, Category::Grounding) => "2D/3D Grounding",
        }
    }
}

impl fmt::Display for Cell {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}.{}", self.setting, self.category)
    }
}

impl FromStr for Cell {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (setting, category) = s
            .split_once('.')
            .ok_or_else(|| format!("`{s}` is not a `setting.category` cell"))?;
        let cell = Cell {
            setting: setting.parse()?,
            category: category.parse()?,
        };
        if Cell::is_valid(cell.setting, cell.category) {
            Ok(cell)
        } else {
            Err(format!("`{s}`: grounding exists only in `static`"))
        }
    }
}

impl Serialize for Cell {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for Cell {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let s = String::deserialize(deserializer)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thirteen_cells_in_paper_order() {
        let cells: Vec<String> = Cell::all().map(|c| c.to_string()).collect();
        assert_eq!(cells.len(), 13);
        assert_eq!(cells[0], "understanding.action");
        assert_eq!(cells[12], "static.grounding");
        assert!("understanding.grounding".parse::<Cell>().is_err());
        assert_eq!(
            "history.state_change".parse::<Cell>().unwrap().label(),
            "State Change Prediction"
        );
    }

    #[test]
    fn wire_names_round_trip() {
        for s in Split::ALL {
            assert_eq!(s.as_str().parse::<Split>().unwrap(), *s);
        }
        assert!("EVAL".parse::<Split>().is_err());
        assert_eq!(
            serde_json::to_string(&Category::StateChange).unwrap(),
            "\"state_change\""
        );
    }
}

/// Which items a listing wants: every field that is set must match (the item filters of the
/// HTTP query and of gRPC `ListItemsRequest` alike).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ItemFilter {
    pub split: Option<Split>,
    pub setting: Option<Setting>,
    pub category: Option<Category>,
    pub domain: Option<Domain>,
    pub horizon: Option<Horizon>,
}
