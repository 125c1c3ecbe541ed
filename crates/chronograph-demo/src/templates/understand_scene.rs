//! The understanding templates about what changed: where things were and are, how they stand
//! to one another, what moved and which way, and which states changed or appeared.

use super::words::{
    DIRECTIONS, RELATIONS, ambiguous, choice, dedup, directions, ev, holders, is_movable, is_part,
    location, node, relations, strings, vocab_holders,
};
use super::{Ask, View};
use crate::world::{Look, OBJECT_VOCAB, PART_VOCAB, STATE_VOCAB};
use chronograph_core::domain::State;

fn where_at(v: &View, s: &State, when: &str, label: &str) -> Vec<Ask> {
    let names = v.names();
    let mut out = Vec::new();
    for n in &s.nodes {
        if !is_movable(&n.name) {
            continue;
        }
        let Some(loc) = location(s, &n.name) else {
            continue;
        };
        // Other places the thing is in during the view make the best distractors.
        let elsewhere: Vec<String> = v
            .states()
            .iter()
            .filter_map(|x| location(x, &n.name))
            .collect();
        out.push(choice(
            n.name.clone(),
            format!("Where is the {} {when}?", n.name),
            vec![loc.clone()],
            vec![elsewhere, holders(&names), vocab_holders()],
            vec![ev(label, format!("{}: {loc}", n.name))],
        ));
    }
    out
}

pub(super) fn u_final_location(v: &View) -> Vec<Ask> {
    where_at(v, v.last(), "at the end of the video", "location_end")
}

pub(super) fn u_start_location(v: &View) -> Vec<Ask> {
    where_at(v, v.first(), "at the start of the video", "location_start")
        .into_iter()
        .map(|mut a| {
            a.question = a.question.replace("Where is", "Where was");
            a
        })
        .collect()
}

pub(super) fn relation_asks(s: &State, when: &str) -> Vec<Ask> {
    let mut out = Vec::new();
    for a in &s.nodes {
        for b in &s.nodes {
            if a.name == b.name
                || is_part(&a.name)
                || is_part(&b.name)
                || Look::of_name(&b.name) == Look::Surface
                || Look::of_name(&a.name) == Look::Surface
            {
                continue;
            }
            let (Some(ca), Some(cb)) = (a.center, b.center) else {
                continue;
            };
            let (clear, near) = relations(ca, cb);
            if clear.is_empty() || clear.len() + near.len() > 3 {
                continue;
            }
            let mut truths = clear.clone();
            // Near relations are neither asked for nor offered.
            truths.extend(near.into_iter().map(|r| format!("~{r}")));
            let ask = choice(
                format!("{}|{}", a.name, b.name),
                format!(
                    "{when}, where is the {} relative to the {}?",
                    a.name, b.name
                ),
                truths,
                vec![strings(RELATIONS)],
                clear
                    .iter()
                    .map(|r| ev("relation", format!("{} {r} {}", a.name, b.name)))
                    .collect(),
            );
            out.push(ask);
        }
    }
    out
}

pub(super) fn u_relation(v: &View) -> Vec<Ask> {
    relation_asks(v.last(), "At the end of the video")
}

/// Displacements of nodes between their first and last appearance in `states`.
fn displacements(states: &[State]) -> Vec<(String, [f64; 3])> {
    let mut out: Vec<(String, [f64; 3])> = Vec::new();
    let mut names: Vec<&str> = Vec::new();
    for s in states {
        for n in &s.nodes {
            if !names.contains(&n.name.as_str()) {
                names.push(&n.name);
            }
        }
    }
    for name in names {
        let cs: Vec<[f64; 3]> = states
            .iter()
            .filter_map(|s| node(s, name).and_then(|n| n.center))
            .collect();
        if let (Some(a), Some(b)) = (cs.first(), cs.last()) {
            out.push((name.to_string(), [b[0] - a[0], b[1] - a[1], b[2] - a[2]]));
        }
    }
    out
}

fn moved(d: [f64; 3]) -> bool {
    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() >= 0.05
}

fn still(d: [f64; 3]) -> bool {
    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() < 0.005
}

pub(super) fn moved_ask(states: &[State], names: &[&str], question: &str, label: &str) -> Vec<Ask> {
    let disp = displacements(states);
    let truths: Vec<String> = disp
        .iter()
        .filter(|(n, d)| moved(*d) && !is_part(n))
        .map(|(n, _)| n.clone())
        .collect();
    if truths.is_empty() {
        return vec![];
    }
    // Objects that moved a little are neither right nor wrong: never offered.
    let unclear: Vec<String> = disp
        .iter()
        .filter(|(_, d)| !moved(*d) && !still(*d))
        .map(|(n, _)| format!("~{n}"))
        .collect();
    let evidence = truths.iter().map(|t| ev(label, t.clone())).collect();
    let mut all = truths;
    all.extend(unclear);
    vec![choice(
        "",
        question,
        all,
        vec![
            names
                .iter()
                .filter(|n| !is_part(n))
                .map(|s| s.to_string())
                .collect(),
            strings(OBJECT_VOCAB),
        ],
        evidence,
    )]
}

pub(super) fn u_moved(v: &View) -> Vec<Ask> {
    moved_ask(
        v.states(),
        &v.names(),
        "Which object moved during the video?",
        "moved",
    )
}

pub(super) fn u_direction(v: &View) -> Vec<Ask> {
    let mut out = Vec::new();
    for (name, d) in displacements(v.states()) {
        if !moved(d) || is_part(&name) {
            continue;
        }
        let truths = directions(d);
        let mut all = truths.clone();
        all.extend(ambiguous(d).into_iter().filter(|x| !truths.contains(x)));
        if truths.is_empty() || all.len() > 3 {
            continue;
        }
        out.push(choice(
            name.clone(),
            format!("In which direction did the {name} move?"),
            truths.clone(),
            vec![
                strings(DIRECTIONS)
                    .into_iter()
                    .filter(|x| !all.contains(x))
                    .collect(),
            ],
            truths
                .into_iter()
                .map(|t| ev("direction", format!("{name}: {t}")))
                .collect(),
        ));
    }
    out
}

/// The states a node has over the view's states, first appearance first.
fn states_of(states: &[State], name: &str) -> Vec<String> {
    dedup(
        states
            .iter()
            .filter_map(|s| node(s, name).map(|n| n.state.clone()))
            .collect(),
    )
}

pub(super) fn state_pools(v: &View, name: &str) -> Vec<Vec<String>> {
    let other_states: Vec<String> = v
        .states()
        .iter()
        .flat_map(|s| s.nodes.iter())
        .filter(|n| Look::of_name(&n.name) == Look::of_name(name))
        .map(|n| n.state.clone())
        .collect();
    vec![
        states_of(v.states(), name),
        dedup(other_states),
        strings(STATE_VOCAB),
    ]
}

fn state_at(v: &View, s: &State, question: &str, label: &str, changed_only: bool) -> Vec<Ask> {
    let mut out = Vec::new();
    for n in &s.nodes {
        if changed_only && states_of(v.states(), &n.name).len() < 2 {
            continue;
        }
        out.push(choice(
            n.name.clone(),
            question.replace("{}", &n.name),
            vec![n.state.clone()],
            state_pools(v, &n.name),
            vec![ev(label, format!("{}: {}", n.name, n.state))],
        ));
    }
    out
}

pub(super) fn u_final_state(v: &View) -> Vec<Ask> {
    state_at(
        v,
        v.last(),
        "What state is the {} in at the end of the video?",
        "state_end",
        true,
    )
}

pub(super) fn u_initial_state(v: &View) -> Vec<Ask> {
    state_at(
        v,
        v.first(),
        "What state was the {} in at the start of the video?",
        "state_start",
        true,
    )
}

pub(super) fn changed_ask(states: &[State], names: &[&str], question: &str) -> Vec<Ask> {
    let truths: Vec<String> = names
        .iter()
        .filter(|n| states_of(states, n).len() > 1)
        .map(|n| n.to_string())
        .collect();
    if truths.is_empty() {
        return vec![];
    }
    let evidence = truths.iter().map(|t| ev("changed", t.clone())).collect();
    // What comes into view or leaves it is neither right nor wrong here: never offered.
    let mut all = truths;
    all.extend(
        names
            .iter()
            .filter(|n| states.iter().any(|s| node(s, n).is_none()))
            .map(|n| format!("~{n}")),
    );
    vec![choice(
        "",
        question,
        all,
        vec![
            names.iter().map(|s| s.to_string()).collect(),
            strings(OBJECT_VOCAB),
            strings(PART_VOCAB),
        ],
        evidence,
    )]
}

pub(super) fn u_which_changed(v: &View) -> Vec<Ask> {
    changed_ask(
        v.states(),
        &v.names(),
        "Which of these changed its state during the video?",
    )
}

pub(super) fn u_appeared(v: &View) -> Vec<Ask> {
    let states = v.states();
    let mut truths = Vec::new();
    for k in 1..states.len() {
        for n in &states[k].nodes {
            if node(&states[k - 1], &n.name).is_none() && !truths.contains(&n.name) {
                truths.push(n.name.clone());
            }
        }
    }
    if truths.is_empty() {
        return vec![];
    }
    vec![choice(
        "",
        "Which of these came into view during the video?",
        truths.clone(),
        vec![
            v.first().nodes.iter().map(|n| n.name.clone()).collect(),
            strings(OBJECT_VOCAB),
        ],
        truths.into_iter().map(|t| ev("appeared", t)).collect(),
    )]
}
