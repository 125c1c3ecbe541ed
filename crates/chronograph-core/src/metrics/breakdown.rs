//! The paper's analyses beyond Table 1 (docs/metrics.md § Breakdowns and output length): a
//! submission's figures per group of items (by the sample's source, by question template, by
//! domain, by horizon, or grounding by 2D and 3D target), each group a leaderboard row of its
//! own; and the length of its completions, in characters and words. Pure: no I/O.

use super::aggregate::{self, Scored};
use super::{AnswerKey, ScoringItem};
use crate::domain::{Cell, GraphMeans, PredictionBody, Row, Setting, Target};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet, HashMap};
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
    shown: BTreeSet<(Partition, Part)>,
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
    fn new(base: impl Iterator<Item = Option<u64>>) -> Refinement {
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

    use crate::domain::{Category, Domain, Horizon, ItemScore, Split};

    const SA: Cell = Cell {
        setting: Setting::Static,
        category: Category::Action,
    };
    const HA: Cell = Cell {
        setting: Setting::History,
        category: Category::Action,
    };

    fn item(n: usize, cell: Cell, domain: Domain, horizon: Horizon, template: &str) -> ScoringItem {
        ScoringItem {
            id: format!("i{n}"),
            sample: format!("s{n}"),
            split: Split::Eval,
            template: template.into(),
            cell,
            domain,
            horizon,
            key: AnswerKey::Grounding {
                target: Target::Box2d {
                    min: [0.0, 0.0],
                    max: [1.0, 1.0],
                },
                image_size: None,
            },
            reference: None,
            evidence: Vec::new(),
        }
    }

    fn score() -> ItemScore {
        ItemScore {
            item: String::new(),
            answer: 1.0,
            parsed: true,
            format: None,
            graph: None,
            components: None,
            reward: 0.0,
        }
    }

    fn planned<'a>(items: &'a [ScoringItem], score: &'a ItemScore) -> Vec<PlanItem<'a>> {
        items
            .iter()
            .map(|i| {
                let scored = Scored {
                    cell: i.cell,
                    score,
                    missing: false,
                };
                (i, "src", scored)
            })
            .collect()
    }

    /// Every class of the common refinement of what `plan` publishes, checked by brute force:
    /// `min` items or more, or a whole cell.
    fn assert_bounded(plan: &Plan, items: &[ScoringItem], min: u64) {
        let mut classes: HashMap<Vec<Option<String>>, (Cell, u64)> = HashMap::new();
        for i in items {
            let mut signature = vec![Some(format!("{:?}", i.cell))];
            for &(p, part) in &plan.shown {
                signature.push(part.holds(i.cell).then(|| p.group(i, "src")).flatten());
            }
            classes.entry(signature).or_insert((i.cell, 0)).1 += 1;
        }
        for (signature, (cell, n)) in classes {
            let whole = items.iter().filter(|i| i.cell == cell).count() as u64;
            assert!(n >= min || n == whole, "{signature:?}: {n} items");
        }
    }

    fn rows_of(items: &[ScoringItem], partition: Partition) -> BTreeMap<String, Row> {
        let s = score();
        rows(
            planned(items, &s)
                .into_iter()
                .map(|(i, src, scored)| (partition.group(i, src), scored)),
        )
    }

    #[test]
    fn nested_partitions_give_no_small_slice_back() {
        // 50 items of one cell: 25 human (3 short, 22 long) and 25 robot (13 short, 12 long),
        // and 30 of another. By domain every group has 10 or more; by horizon too (16 and 34);
        // but the two together split human into 3 and 22: the robot board minus robot × short
        // (or, here, human minus human × long) would give 3 items' sum.
        let mut items = Vec::new();
        for (n, (domain, horizon)) in std::iter::repeat_n((Domain::Human, Horizon::Short), 3)
            .chain(std::iter::repeat_n((Domain::Human, Horizon::Long), 22))
            .chain(std::iter::repeat_n((Domain::Robot, Horizon::Short), 13))
            .chain(std::iter::repeat_n((Domain::Robot, Horizon::Long), 12))
            .enumerate()
        {
            items.push(item(n, SA, domain, horizon, "t"));
        }
        for n in 0..30 {
            let domain = if n % 2 == 0 {
                Domain::Human
            } else {
                Domain::Robot
            };
            items.push(item(100 + n, HA, domain, Horizon::Atomic, "t"));
        }
        let s = score();
        let plan = plan(planned(&items, &s), 10);
        assert_bounded(&plan, &items, 10);
        let domain = plan.apply(
            Partition::By(Facet::Domain),
            rows_of(&items, Partition::By(Facet::Domain)),
        );
        assert!(domain["human"].cells.contains_key(&SA));
        assert!(domain["human"].cells.contains_key(&HA));
        assert!(domain["human"].overall.is_some());
        let horizon = plan.apply(
            Partition::By(Facet::Horizon),
            rows_of(&items, Partition::By(Facet::Horizon)),
        );
        // short and long have items of SA alone: with it withheld, nothing is left of them.
        assert!(
            !horizon.contains_key("short") && !horizon.contains_key("long"),
            "{horizon:?}"
        );
        assert!(
            horizon["atomic"].cells.contains_key(&HA),
            "one horizon splits nothing"
        );
        assert_eq!(horizon["atomic"].overall, None);
        let joint = plan.apply(
            Partition::DomainHorizon,
            rows_of(&items, Partition::DomainHorizon),
        );
        assert!(joint.keys().all(|k| k.ends_with("/atomic")), "{joint:?}");
        // Under a minimum of 1 everything is shown.
        let all = plan_of(&items, 1);
        assert_eq!(all.shown.len(), Partition::ALL.len() * Part::all().count());
    }

    fn plan_of(items: &[ScoringItem], min: u64) -> Plan {
        let s = score();
        plan(planned(items, &s), min)
    }

    #[test]
    fn of_two_groups_a_small_one_takes_the_other_with_it() {
        let items: Vec<ScoringItem> = (0..41)
            .map(|n| {
                let domain = if n < 25 { Domain::Human } else { Domain::Robot };
                item(n, SA, domain, Horizon::Short, "t")
            })
            .collect();
        let p = Partition::By(Facet::Domain);
        assert!(plan_of(&items, 20).apply(p, rows_of(&items, p)).is_empty());
        assert_eq!(plan_of(&items, 10).apply(p, rows_of(&items, p)).len(), 2);
    }

    #[test]
    fn whatever_the_items_every_published_class_is_of_min_or_a_whole_cell() {
        // A small linear congruential generator: the same cases on every run.
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = |n: u64| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            (state >> 33) % n
        };
        let domains = [Domain::Human, Domain::Robot];
        let horizons = [Horizon::Atomic, Horizon::Short, Horizon::Long];
        for _ in 0..200 {
            let n = 1 + next(120) as usize;
            let items: Vec<ScoringItem> = (0..n)
                .map(|k| {
                    let cell = if next(3) == 0 { HA } else { SA };
                    let template = format!("t{}", next(4));
                    item(
                        k,
                        cell,
                        domains[next(2) as usize],
                        horizons[next(3) as usize],
                        &template,
                    )
                })
                .collect();
            let min = 1 + next(25);
            assert_bounded(&plan_of(&items, min), &items, min);
        }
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
