//! The tests of the breakdowns: facets and their rows, plans withholding small groups, output lengths.

use super::*;
use crate::domain::PredictionBody;
use std::collections::HashMap;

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
