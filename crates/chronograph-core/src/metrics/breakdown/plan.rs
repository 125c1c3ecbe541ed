//! Which groups' figures may be published, over every partition at once: the common refinement
//! of everything a plan shows, kept at `min` items or more per class.

use super::{Part, Partition};
use crate::domain::{Cell, GraphMeans, Row};
use crate::metrics::ScoringItem;
use crate::metrics::aggregate::Scored;
use std::collections::{BTreeMap, BTreeSet, HashMap};

/// Which figures of one submission's groups may be published, over every partition at once
/// (docs/security.md, "Breakdowns: withheld jointly"). Every published figure is a mean over
/// a set of items whose size is published too, so it gives that set's sum; sums over several
/// sets give, by difference, the sum over any set in their span, and the finest such sets are
/// the classes of the sets' common refinement. A plan publishes a partition's figure (a cell,
/// a track, the overall mean, the graph means) only while every class of the common refinement
/// of everything published is of `min` items or more, or is a class the board itself publishes
/// (a whole cell). Whatever an attacker combines, then, no figure over fewer than `min` items
/// of one cell comes out: any 0/1 combination of the published sets is a union of classes.
/// The partitions are taken in `Partition::ALL`'s order and, within one, the parts from the
/// overall mean down; a part that would split a class below `min` is withheld for that
/// partition and the next is tried.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Plan {
    pub(super) shown: BTreeSet<(Partition, Part)>,
}

/// What a plan needs of one scored item: its item, its sample's source and its score.
pub type PlanItem<'a> = (&'a ScoringItem, &'a str, Scored<'a>);

/// Which graph figures an item has: bit 0 the format and graph means, bit 1 + j component j.
/// Each is a mean of its own quantity over its own items, so each has its own refinement.
fn graph_bits(score: &crate::domain::ItemScore) -> u16 {
    let mut bits = u16::from(score.format.is_some() && score.graph.is_some());
    if let Some(c) = &score.components {
        for (i, v) in c.values().iter().enumerate() {
            if v.is_some() {
                bits |= 2 << i;
            }
        }
    }
    bits
}

/// The classes of a common refinement: a class id per item (none for an item that is not in
/// the refinement's set), and per class its size and the size of the class the board itself
/// publishes it within.
struct Refinement {
    class: Vec<Option<u32>>,
    whole: Vec<u64>,
}

impl Refinement {
    /// The board's classes: items with equal `base` together; `None` is no class.
    pub(super) fn new(base: impl Iterator<Item = Option<u64>>) -> Refinement {
        let mut ids: HashMap<u64, u32> = HashMap::new();
        let class: Vec<Option<u32>> = base
            .map(|b| {
                b.map(|b| {
                    let next = u32::try_from(ids.len()).unwrap_or(u32::MAX);
                    *ids.entry(b).or_insert(next)
                })
            })
            .collect();
        let mut whole = vec![0u64; ids.len()];
        for c in class.iter().flatten() {
            whole[*c as usize] += 1;
        }
        Refinement { class, whole }
    }

    /// The refinement with the sets `label` gives (items of one label together; `None`, in
    /// no set of them), if every class it makes is of `min` items or more or is a whole board
    /// class.
    fn split(&self, label: impl Fn(usize) -> Option<u32>, min: u64) -> Option<Refinement> {
        let mut ids: HashMap<(u32, Option<u32>), u32> = HashMap::new();
        let mut of: Vec<u32> = Vec::new();
        let class: Vec<Option<u32>> = self
            .class
            .iter()
            .enumerate()
            .map(|(i, c)| {
                c.map(|c| {
                    let next = u32::try_from(ids.len()).unwrap_or(u32::MAX);
                    *ids.entry((c, label(i))).or_insert_with(|| {
                        of.push(c);
                        next
                    })
                })
            })
            .collect();
        let mut size = vec![0u64; ids.len()];
        for c in class.iter().flatten() {
            size[*c as usize] += 1;
        }
        let whole: Vec<u64> = of.iter().map(|&c| self.whole[c as usize]).collect();
        size.iter()
            .zip(&whole)
            .all(|(&n, &w)| n >= min || n == w)
            .then_some(Refinement { class, whole })
    }
}

/// The plan of one submission's scored items (those a board shows of it) under `min`.
pub fn plan<'a>(items: impl IntoIterator<Item = PlanItem<'a>>, min: u64) -> Plan {
    struct Entry {
        cell: Cell,
        graph: u16,
        labels: [Option<u32>; Partition::ALL.len()],
    }
    let mut names: HashMap<String, u32> = HashMap::new();
    let entries: Vec<Entry> = items
        .into_iter()
        .map(|(item, source, scored)| {
            let mut labels = [None; Partition::ALL.len()];
            for (label, p) in labels.iter_mut().zip(Partition::ALL) {
                *label = p.group(item, source).map(|g| {
                    let next = u32::try_from(names.len()).unwrap_or(u32::MAX);
                    *names.entry(g).or_insert(next)
                });
            }
            Entry {
                cell: scored.cell,
                graph: graph_bits(scored.score),
                labels,
            }
        })
        .collect();
    // The answer's figures (cells, tracks, overall): the board publishes each cell whole.
    let cells: Vec<Cell> = Cell::all().collect();
    let mut answer = Refinement::new(
        entries
            .iter()
            .map(|e| cells.iter().position(|c| *c == e.cell).map(|p| p as u64)),
    );
    // The graph means, one quantity per bit: the board publishes each over all its items.
    let mut graph: Vec<Refinement> = (0..=crate::domain::COMPONENT_NAMES.len())
        .map(|bit| {
            Refinement::new(
                entries
                    .iter()
                    .map(|e| (e.graph >> bit & 1 == 1).then_some(0)),
            )
        })
        .collect();
    let mut shown = BTreeSet::new();
    for (pi, partition) in Partition::ALL.into_iter().enumerate() {
        for part in Part::all() {
            if part == Part::Graph {
                let split: Option<Vec<Refinement>> = graph
                    .iter()
                    .map(|r| r.split(|i| entries[i].labels[pi], min))
                    .collect();
                if let Some(split) = split {
                    graph = split;
                    shown.insert((partition, part));
                }
                continue;
            }
            let label = |i: usize| {
                let e = &entries[i];
                if part.holds(e.cell) {
                    e.labels[pi]
                } else {
                    None
                }
            };
            if let Some(split) = answer.split(label, min) {
                answer = split;
                shown.insert((partition, part));
            }
        }
    }
    Plan { shown }
}

impl Plan {
    /// The groups' rows of `partition` without what the plan withholds; a group left with no
    /// cell is dropped.
    pub fn apply(
        &self,
        partition: Partition,
        groups: BTreeMap<String, Row>,
    ) -> BTreeMap<String, Row> {
        let shows = |part: Part| self.shown.contains(&(partition, part));
        groups
            .into_iter()
            .filter_map(|(name, mut row)| {
                row.cells.retain(|c, _| shows(Part::Cell(*c)));
                row.counts.retain(|c, _| shows(Part::Cell(*c)));
                row.tracks.retain(|s, _| shows(Part::Track(*s)));
                if !shows(Part::Overall) {
                    row.overall = None;
                }
                if !shows(Part::Graph) {
                    row.graph = GraphMeans {
                        items: 0,
                        format: None,
                        graph: None,
                        components: BTreeMap::new(),
                    };
                }
                (!row.cells.is_empty()).then_some((name, row))
            })
            .collect()
    }
}
