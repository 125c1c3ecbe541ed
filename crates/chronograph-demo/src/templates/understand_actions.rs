//! The understanding templates about what was done: which actions were performed, in which
//! order and how often, which part was used, how and what it does.

use super::words::{
    NUMBERS, choice, dedup, ev, is_part, node, number, phrase, plausible_actions, relation_words,
    strings, vocab_actions,
};
use super::{Ask, View};
use crate::world::{OBJECT_VOCAB, PART_VOCAB, VERBS};
use chronograph_core::domain::State;

pub(super) fn u_performed(v: &View) -> Vec<Ask> {
    let truths = dedup(v.trace.actions.iter().map(phrase).collect());
    if truths.is_empty() {
        return vec![];
    }
    let q = if truths.len() == 1 {
        "Which action was performed in the video?"
    } else {
        "Which of these actions was performed in the video?"
    };
    vec![choice(
        "",
        q,
        truths.clone(),
        vec![plausible_actions(&v.names()), vocab_actions()],
        truths.iter().map(|t| ev("action", t.clone())).collect(),
    )]
}

pub(super) fn u_first(v: &View) -> Vec<Ask> {
    let a = &v.trace.actions;
    if a.len() < 2 {
        return vec![];
    }
    let t = phrase(&a[0]);
    vec![choice(
        "",
        "What was done first in the video?",
        vec![t.clone()],
        vec![
            a[1..].iter().map(phrase).collect(),
            plausible_actions(&v.names()),
            vocab_actions(),
        ],
        vec![ev("actions[0]", t)],
    )]
}

pub(super) fn u_last(v: &View) -> Vec<Ask> {
    let a = &v.trace.actions;
    if a.len() < 2 {
        return vec![];
    }
    let t = phrase(&a[a.len() - 1]);
    vec![choice(
        "",
        "What was the last action in the video?",
        vec![t.clone()],
        vec![
            a[..a.len() - 1].iter().map(phrase).collect(),
            plausible_actions(&v.names()),
            vocab_actions(),
        ],
        vec![ev(&format!("actions[{}]", a.len() - 1), t)],
    )]
}

pub(super) fn u_after(v: &View) -> Vec<Ask> {
    let a = &v.trace.actions;
    let mut out = Vec::new();
    for k in 0..a.len().saturating_sub(1) {
        let before = phrase(&a[k]);
        if out.iter().any(|x: &Ask| x.subject == before) {
            continue;
        }
        let truths = dedup(
            (0..a.len() - 1)
                .filter(|&j| phrase(&a[j]) == before)
                .map(|j| phrase(&a[j + 1]))
                .collect(),
        );
        out.push(choice(
            before.clone(),
            format!("What was done right after `{before}`?"),
            truths.clone(),
            vec![
                a.iter().map(phrase).collect(),
                plausible_actions(&v.names()),
                vocab_actions(),
            ],
            truths.into_iter().map(|t| ev("next_action", t)).collect(),
        ));
    }
    out
}

pub(super) fn u_count(v: &View) -> Vec<Ask> {
    let n = v.trace.actions.len();
    if n == 0 {
        return vec![];
    }
    vec![choice(
        "",
        "How many actions were performed in the video?",
        vec![number(n)],
        vec![strings(&NUMBERS[1..10])],
        vec![ev("action_count", number(n))],
    )]
}

/// The objects whose state a part's action changed, with the parts: (object, part).
fn operated(v: &View, from: usize) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for k in from..v.trace.actions.len() {
        let a = &v.trace.actions[k];
        if !is_part(&a.target) {
            continue;
        }
        let s = &v.trace.states[k];
        for e in &s.edges {
            if e.source == a.target && e.relation != "part_of" {
                let before = node(s, &e.target).map(|n| n.state.as_str());
                let after = node(&v.trace.states[k + 1], &e.target).map(|n| n.state.as_str());
                let pair = (e.target.clone(), a.target.clone());
                if before.is_some() && before != after && !out.contains(&pair) {
                    out.push(pair);
                }
            }
        }
    }
    out
}

/// The parts functionally linked to an object in any state of the view.
pub(super) fn linked_parts(v: &View, object: &str) -> Vec<String> {
    let mut out = Vec::new();
    for s in v.states() {
        for e in &s.edges {
            if e.target == object && is_part(&e.source) && !out.contains(&e.source) {
                out.push(e.source.clone());
            }
        }
    }
    out
}

pub(super) fn part_pools(v: &View) -> Vec<Vec<String>> {
    vec![
        v.names()
            .into_iter()
            .filter(|n| is_part(n))
            .map(String::from)
            .collect(),
        strings(PART_VOCAB),
    ]
}

pub(super) fn part_used(v: &View, from: usize, question: &str) -> Vec<Ask> {
    let pairs = operated(v, from);
    let mut out = Vec::new();
    for (object, _) in &pairs {
        if out.iter().any(|a: &Ask| &a.subject == object) {
            continue;
        }
        let truths: Vec<String> = pairs
            .iter()
            .filter(|(o, _)| o == object)
            .map(|(_, p)| p.clone())
            .collect();
        out.push(choice(
            object.clone(),
            question.replace("{}", object),
            truths.clone(),
            part_pools(v),
            truths.into_iter().map(|p| ev("part", p)).collect(),
        ));
    }
    out
}

pub(super) fn u_part_used(v: &View) -> Vec<Ask> {
    part_used(v, 0, "Which part was acted on to change the {}?")
}

fn verbs_on(v: &View, from: usize, part: &str) -> Vec<String> {
    dedup(
        v.trace.actions[from..]
            .iter()
            .filter(|a| a.target == part)
            .map(|a| a.verb.clone())
            .collect(),
    )
}

pub(super) fn u_operation(v: &View) -> Vec<Ask> {
    let mut out = Vec::new();
    for a in &v.trace.actions {
        if !is_part(&a.target) || out.iter().any(|x: &Ask| x.subject == a.target) {
            continue;
        }
        let truths = verbs_on(v, 0, &a.target);
        out.push(choice(
            a.target.clone(),
            format!("How was the {} operated in the video?", a.target),
            truths.clone(),
            vec![strings(VERBS)],
            truths.into_iter().map(|t| ev("verb", t)).collect(),
        ));
    }
    out
}

/// What a part does, by its functional edges in a state: "opens or closes the top drawer".
fn functions(s: &State, part: &str) -> Vec<String> {
    s.edges
        .iter()
        .filter(|e| e.source == part && e.relation != "part_of" && is_part(&e.source))
        .filter(|e| {
            matches!(
                e.relation.as_str(),
                "controls" | "opens_or_closes" | "adjusts" | "activates" | "powers"
            )
        })
        .map(|e| format!("{} the {}", relation_words(&e.relation), e.target))
        .collect()
}

fn function_pool(names: &[&str]) -> Vec<String> {
    let mut out = Vec::new();
    for &n in names {
        if is_part(n) {
            continue;
        }
        for r in [
            "controls",
            "opens or closes",
            "adjusts",
            "activates",
            "powers",
        ] {
            out.push(format!("{r} the {n}"));
        }
    }
    out
}

pub(super) fn u_function(v: &View) -> Vec<Ask> {
    let s = v.last();
    let mut out = Vec::new();
    for n in &s.nodes {
        let truths = functions(s, &n.name);
        if truths.is_empty() {
            continue;
        }
        // Any statement about what the part is linked to is arguably true: never offered.
        let linked: Vec<String> = v
            .states()
            .iter()
            .flat_map(|s| s.edges.iter())
            .filter(|e| e.source == n.name)
            .map(|e| format!(" the {}", e.target))
            .collect();
        let unlinked = |pool: Vec<String>| -> Vec<String> {
            pool.into_iter()
                .filter(|x| !linked.iter().any(|l| x.ends_with(l.as_str())))
                .collect()
        };
        out.push(choice(
            n.name.clone(),
            format!("What does the {} do?", n.name),
            truths.clone(),
            vec![
                unlinked(function_pool(&v.names())),
                unlinked(function_pool(OBJECT_VOCAB)),
            ],
            truths.into_iter().map(|t| ev("function", t)).collect(),
        ));
    }
    out
}
