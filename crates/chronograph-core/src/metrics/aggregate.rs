//! Aggregation (docs/metrics.md § Aggregation): cells, per-question track averages, overall, counts
//! per cell and the graph means of a submission's leaderboard row, from its per-item scores.

use crate::domain::{COMPONENT_NAMES, Cell, CellCounts, GraphMeans, ItemScore, Row, Setting};
use std::collections::BTreeMap;

/// One scored item as aggregation sees it.
#[derive(Clone, Copy, Debug)]
pub struct Scored<'a> {
    pub cell: Cell,
    pub score: &'a ItemScore,
    /// The submission left the item out.
    pub missing: bool,
}

#[derive(Default)]
struct Mean {
    sum: f64,
    count: u64,
}

impl Mean {
    fn add(&mut self, v: f64) {
        self.sum += v;
        self.count += 1;
    }

    fn percent(&self) -> Option<f64> {
        (self.count > 0).then(|| self.sum / self.count as f64 * 100.0)
    }
}

fn percents<K: Ord>(m: BTreeMap<K, Mean>) -> BTreeMap<K, f64> {
    m.into_iter()
        .filter_map(|(k, v)| v.percent().map(|p| (k, p)))
        .collect()
}

/// The leaderboard row of the given items (already restricted by any filter).
pub fn row<'a>(items: impl IntoIterator<Item = Scored<'a>>) -> Row {
    let mut cells: BTreeMap<Cell, Mean> = BTreeMap::new();
    let mut tracks: BTreeMap<Setting, Mean> = BTreeMap::new();
    let mut overall = Mean::default();
    let mut counts: BTreeMap<Cell, CellCounts> = BTreeMap::new();
    let mut format = Mean::default();
    let mut graph = Mean::default();
    let mut components: Vec<Mean> = COMPONENT_NAMES.iter().map(|_| Mean::default()).collect();
    let mut graph_items = 0u64;

    for Scored {
        cell,
        score,
        missing,
    } in items
    {
        cells.entry(cell).or_default().add(score.answer);
        tracks.entry(cell.setting).or_default().add(score.answer);
        overall.add(score.answer);
        let c = counts.entry(cell).or_default();
        c.items += 1;
        if missing {
            c.missing += 1;
        } else if !score.parsed {
            c.unparsed += 1;
        }
        if let (Some(f), Some(g)) = (score.format, score.graph) {
            graph_items += 1;
            format.add(f);
            graph.add(g);
        }
        if let Some(comp) = &score.components {
            for (mean, v) in components.iter_mut().zip(comp.values()) {
                if let Some(v) = v {
                    mean.add(v);
                }
            }
        }
    }

    Row {
        cells: percents(cells),
        tracks: percents(tracks),
        overall: overall.percent(),
        counts,
        graph: GraphMeans {
            items: graph_items,
            format: format.percent(),
            graph: graph.percent(),
            components: COMPONENT_NAMES
                .iter()
                .zip(&components)
                .filter_map(|(name, m)| m.percent().map(|p| (name.to_string(), p)))
                .collect(),
        },
    }
}

/// A figure as the leaderboard shows it: one decimal, rounded half away from zero.
pub fn display(percent: f64) -> String {
    format!("{:.1}", (percent * 10.0).round() / 10.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::{Category, Components};

    fn score(answer: f64, parsed: bool, graph: Option<f64>) -> ItemScore {
        ItemScore {
            item: "x".into(),
            answer,
            parsed,
            format: graph,
            graph,
            components: graph.map(|g| Components {
                node_f1: Some(g),
                ..Components::default()
            }),
            reward: answer,
        }
    }

    #[test]
    fn tracks_are_per_question_not_per_cell() {
        let a = Cell {
            setting: Setting::Static,
            category: Category::Action,
        };
        let g = Cell {
            setting: Setting::Static,
            category: Category::Grounding,
        };
        let s = [
            score(1.0, true, Some(0.5)),
            score(0.0, false, None),
            score(0.0, false, None),
            score(0.5, true, None),
        ];
        let row = row([
            Scored {
                cell: a,
                score: &s[0],
                missing: false,
            },
            Scored {
                cell: g,
                score: &s[1],
                missing: true,
            },
            Scored {
                cell: g,
                score: &s[2],
                missing: false,
            },
            Scored {
                cell: g,
                score: &s[3],
                missing: false,
            },
        ]);
        assert_eq!(row.cells[&a], 100.0);
        assert!((row.cells[&g] - 50.0 / 3.0).abs() < 1e-12);
        assert_eq!(row.tracks[&Setting::Static], 37.5);
        assert_eq!(row.overall, Some(37.5));
        assert_eq!(
            row.counts[&g],
            CellCounts {
                items: 3,
                missing: 1,
                unparsed: 1
            }
        );
        assert_eq!(row.graph.items, 1);
        assert_eq!(row.graph.components["node_f1"], 50.0);
        assert!(!row.graph.components.contains_key("center"));
        assert!(!row.cells.contains_key(&Cell {
            setting: Setting::History,
            category: Category::Action
        }));
    }

    #[test]
    fn display_rounds_half_away_from_zero() {
        assert_eq!(display(81.25), "81.3");
        assert_eq!(display(81.24), "81.2");
        assert_eq!(display(0.05), "0.1");
        assert_eq!(display(100.0), "100.0");
    }
}
