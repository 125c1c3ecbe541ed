//! The paper's analyses beyond Table 1 (docs/metrics.md § Breakdowns and output length): a
//! submission's figures per group of items (by the sample's source, by question template, by
//! domain, by horizon, or grounding by 2D and 3D target), each group a leaderboard row of its
//! own; and the length of its completions, in characters and words. Pure: no I/O.

use super::aggregate::{self, Scored};
use super::{AnswerKey, ScoringItem};
use crate::domain::{Cell, GraphMeans, PredictionBody, Row, Setting, Target};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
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

/// One figure of a group's row, for `withhold`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Part {
    Cell(Cell),
    Track(Setting),
    Overall,
    Graph,
}

/// The groups' rows with every figure withheld that would tell less than `min` items' worth
/// (docs/security.md): a figure over fewer than `min` items; then, figure by figure across
/// the groups, as many more of the smallest as it takes that the withheld ones together cover
/// `min` items or more and are two or more (the whole row, which the board shows, minus the
/// shown groups gives back only their sum); and within a group, any track or overall mean over a
/// withheld cell or track (which would give it back by difference). Repeated until nothing
/// changes. A group left with no cell is dropped.
pub fn withhold(groups: BTreeMap<String, Row>, min: u64) -> BTreeMap<String, Row> {
    let items = |row: &Row, part: Part| -> u64 {
        match part {
            Part::Cell(c) => row.counts.get(&c).map_or(0, |c| c.items),
            Part::Track(s) => row
                .counts
                .iter()
                .filter(|(c, _)| c.setting == s)
                .map(|(_, c)| c.items)
                .sum(),
            Part::Overall => row.counts.values().map(|c| c.items).sum(),
            Part::Graph => row.graph.items,
        }
    };
    let parts: Vec<Part> = Cell::all()
        .map(Part::Cell)
        .chain(Setting::ALL.iter().map(|&s| Part::Track(s)))
        .chain([Part::Overall, Part::Graph])
        .collect();
    let names: Vec<&String> = groups.keys().collect();
    let rows: Vec<&Row> = groups.values().collect();
    let mut withheld: BTreeSet<(Part, usize)> = BTreeSet::new();
    for &part in &parts {
        for (g, row) in rows.iter().enumerate() {
            let n = items(row, part);
            if n > 0 && n < min {
                withheld.insert((part, g));
            }
        }
    }
    loop {
        let before = withheld.len();
        for &part in &parts {
            let present: Vec<(u64, usize)> = rows
                .iter()
                .enumerate()
                .map(|(g, row)| (items(row, part), g))
                .filter(|&(n, _)| n > 0)
                .collect();
            let held = |w: &BTreeSet<(Part, usize)>| -> (u64, usize) {
                present
                    .iter()
                    .filter(|(_, g)| w.contains(&(part, *g)))
                    .fold((0, 0), |(n, k), (m, _)| (n + m, k + 1))
            };
            let mut shown: Vec<(u64, usize)> = present
                .iter()
                .copied()
                .filter(|(_, g)| !withheld.contains(&(part, *g)))
                .collect();
            shown.sort_unstable();
            let mut shown = shown.into_iter();
            loop {
                let (n, k) = held(&withheld);
                if k == 0 || (n >= min && k >= 2) {
                    break;
                }
                match shown.next() {
                    Some((_, g)) => withheld.insert((part, g)),
                    None => break,
                };
            }
        }
        // Within a group, a mean over withheld cells minus its shown cells gives back their
        // sum: it stays only if that sum is over `min` items and two cells or more.
        let too_little = |cells: &mut dyn Iterator<Item = Cell>, g: usize| {
            let (n, k) = cells
                .filter(|&c| withheld.contains(&(Part::Cell(c), g)))
                .fold((0, 0), |(n, k), c| {
                    (n + items(rows[g], Part::Cell(c)), k + 1)
                });
            k > 0 && (n < min || k < 2)
        };
        let mut within = Vec::new();
        for (g, row) in rows.iter().enumerate() {
            let mut tracks_held = false;
            for &s in Setting::ALL {
                if too_little(&mut Cell::all().filter(|c| c.setting == s), g)
                    || withheld.contains(&(Part::Track(s), g))
                {
                    within.push((Part::Track(s), g));
                    tracks_held |= items(row, Part::Track(s)) > 0;
                }
            }
            if tracks_held || too_little(&mut Cell::all(), g) {
                within.push((Part::Overall, g));
            }
        }
        withheld.extend(within);
        if withheld.len() == before {
            break;
        }
    }
    names
        .into_iter()
        .zip(rows)
        .enumerate()
        .filter_map(|(g, (name, row))| {
            let mut row = row.clone();
            for &(part, _) in withheld.iter().filter(|(_, h)| *h == g) {
                match part {
                    Part::Cell(c) => {
                        row.cells.remove(&c);
                        row.counts.remove(&c);
                    }
                    Part::Track(s) => {
                        row.tracks.remove(&s);
                    }
                    Part::Overall => row.overall = None,
                    Part::Graph => {
                        row.graph = GraphMeans {
                            items: 0,
                            format: None,
                            graph: None,
                            components: BTreeMap::new(),
                        }
                    }
                }
            }
            (!row.cells.is_empty()).then(|| (name.clone(), row))
        })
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

    fn group(cells: &[(Setting, Category, u64)]) -> Row {
        use crate::domain::CellCounts;
        let mut r = Row {
            cells: BTreeMap::new(),
            tracks: BTreeMap::new(),
            overall: Some(50.0),
            counts: BTreeMap::new(),
            graph: GraphMeans {
                items: cells.iter().map(|c| c.2).sum(),
                format: Some(1.0),
                graph: Some(1.0),
                components: BTreeMap::new(),
            },
        };
        for &(setting, category, items) in cells {
            let cell = Cell { setting, category };
            r.cells.insert(cell, 50.0);
            r.counts.insert(
                cell,
                CellCounts {
                    items,
                    missing: 0,
                    unparsed: 0,
                },
            );
            r.tracks.insert(setting, 50.0);
        }
        r
    }

    use crate::domain::Category;
    const SG: (Setting, Category) = (Setting::Static, Category::Grounding);
    const SA: (Setting, Category) = (Setting::Static, Category::Action);
    const HA: (Setting, Category) = (Setting::History, Category::Action);

    #[test]
    fn a_withheld_figure_never_comes_back_by_difference() {
        let groups: BTreeMap<String, Row> = [
            (
                "a",
                group(&[(SG.0, SG.1, 7), (SA.0, SA.1, 40), (HA.0, HA.1, 30)]),
            ),
            (
                "b",
                group(&[(SG.0, SG.1, 30), (SA.0, SA.1, 40), (HA.0, HA.1, 30)]),
            ),
            (
                "c",
                group(&[(SG.0, SG.1, 40), (SA.0, SA.1, 40), (HA.0, HA.1, 30)]),
            ),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        let shown = withhold(groups, 20);
        let grounding = Cell {
            setting: SG.0,
            category: SG.1,
        };
        // a's 7 items and, so that the board's cell minus c's gives only their sum, b's 30.
        assert!(!shown["a"].cells.contains_key(&grounding));
        assert!(!shown["b"].cells.contains_key(&grounding));
        assert!(shown["c"].cells.contains_key(&grounding));
        // Static tracks of a and b, and then their overall, would give the cells back: one
        // withheld cell each.
        for g in ["a", "b"] {
            assert!(!shown[g].tracks.contains_key(&Setting::Static), "{g}");
            assert_eq!(shown[g].overall, None, "{g}");
            assert!(shown[g].tracks.contains_key(&Setting::History), "{g}");
        }
        assert!(shown["c"].tracks.contains_key(&Setting::Static));
        assert!(shown["c"].overall.is_some());
        // Two withheld cells of a group over 20 items keep its mean: it gives back their sum.
        let two: BTreeMap<String, Row> = [
            (
                "a",
                group(&[(SG.0, SG.1, 12), (SA.0, SA.1, 12), (HA.0, HA.1, 30)]),
            ),
            (
                "b",
                group(&[(SG.0, SG.1, 12), (SA.0, SA.1, 12), (HA.0, HA.1, 30)]),
            ),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        let shown = withhold(two, 20);
        assert!(shown["a"].tracks.contains_key(&Setting::Static));
        assert!(shown["a"].overall.is_some());
        assert_eq!(shown["a"].cells.len(), 1);
    }

    #[test]
    fn of_two_groups_a_small_one_takes_the_other_with_it() {
        let groups: BTreeMap<String, Row> = [
            ("human", group(&[(SA.0, SA.1, 25)])),
            ("robot", group(&[(SA.0, SA.1, 16)])),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        assert!(withhold(groups.clone(), 20).is_empty());
        assert_eq!(withhold(groups, 10).len(), 2);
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
