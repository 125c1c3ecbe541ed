//! The planning templates: from "now" in a trace, the next and remaining steps, the next part,
//! operation, location and state, and where the goal leaves things.

use super::understand_actions::{linked_parts, part_pools, part_used};
use super::understand_scene::{changed_ask, moved_ask, relation_asks, state_pools};
use super::words::{
    NUMBERS, choice, dedup, ev, holders, is_movable, is_part, location, node, number, phrase,
    plausible_actions, strings, vocab_actions, vocab_holders,
};
use super::{Ask, View};
use crate::world::VERBS;

pub(super) fn p_next(v: &View) -> Vec<Ask> {
    let Some((a, _)) = v.next() else {
        return vec![];
    };
    let t = phrase(a);
    let others: Vec<String> = v
        .trace
        .actions
        .iter()
        .map(phrase)
        .filter(|p| *p != t)
        .collect();
    vec![choice(
        "",
        "What should be done next to reach the goal?",
        vec![t.clone()],
        vec![others, plausible_actions(&v.names()), vocab_actions()],
        vec![ev("next_action", t)],
    )]
}

pub(super) fn p_after_next(v: &View) -> Vec<Ask> {
    let Some(a) = v.trace.actions.get(v.now + 1) else {
        return vec![];
    };
    let t = phrase(a);
    let others: Vec<String> = v
        .trace
        .actions
        .iter()
        .map(phrase)
        .filter(|p| *p != t)
        .collect();
    vec![choice(
        "",
        "After the next action, what should be done to continue towards the goal?",
        vec![t.clone()],
        vec![others, plausible_actions(&v.names()), vocab_actions()],
        vec![ev("second_action", t)],
    )]
}

pub(super) fn p_remaining(v: &View) -> Vec<Ask> {
    let left = v.trace.actions.len().saturating_sub(v.now);
    if left == 0 {
        return vec![];
    }
    vec![choice(
        "",
        "How many more actions are needed to reach the goal?",
        vec![number(left)],
        vec![strings(&NUMBERS[1..10])],
        vec![ev("remaining_actions", number(left))],
    )]
}

pub(super) fn p_final_step(v: &View) -> Vec<Ask> {
    let a = &v.trace.actions;
    if a.len() <= v.now {
        return vec![];
    }
    let t = phrase(&a[a.len() - 1]);
    let others: Vec<String> = a.iter().map(phrase).filter(|p| *p != t).collect();
    vec![choice(
        "",
        "What will be the final action that completes the goal?",
        vec![t.clone()],
        vec![others, plausible_actions(&v.names()), vocab_actions()],
        vec![ev("final_action", t)],
    )]
}

pub(super) fn p_next_part(v: &View) -> Vec<Ask> {
    let Some((a, _)) = v.next() else {
        return vec![];
    };
    if !is_part(&a.target) {
        return vec![];
    }
    vec![choice(
        "",
        "Which part should be acted on next to reach the goal?",
        vec![a.target.clone()],
        part_pools(v),
        vec![ev("next_action.target", a.target.clone())],
    )]
}

pub(super) fn p_next_operation(v: &View) -> Vec<Ask> {
    let Some((a, _)) = v.next() else {
        return vec![];
    };
    if !is_part(&a.target) {
        return vec![];
    }
    vec![choice(
        a.target.clone(),
        format!("How should the {} be operated next?", a.target),
        vec![a.verb.clone()],
        vec![strings(VERBS)],
        vec![ev("next_action.verb", a.verb.clone())],
    )]
}

pub(super) fn h_part_for_change(v: &View) -> Vec<Ask> {
    part_used(
        v,
        v.now,
        "Which part will be acted on to change the state of the {} on the way to the goal?",
    )
}

pub(super) fn s_operates(v: &View) -> Vec<Ask> {
    let s = v.cur();
    let mut out = Vec::new();
    for n in &s.nodes {
        if is_part(&n.name) {
            continue;
        }
        let truths: Vec<String> = s
            .edges
            .iter()
            .filter(|e| e.target == n.name && is_part(&e.source) && e.relation != "part_of")
            .map(|e| e.source.clone())
            .collect();
        let truths = dedup(truths);
        if truths.is_empty() {
            continue;
        }
        let linked = linked_parts(v, &n.name);
        let mut pools = part_pools(v);
        for p in pools.iter_mut() {
            p.retain(|x| !linked.contains(x));
        }
        out.push(choice(
            n.name.clone(),
            format!("Which part operates the {}?", n.name),
            truths.clone(),
            pools,
            truths
                .into_iter()
                .map(|t| ev("operates", format!("{t} -> {}", n.name)))
                .collect(),
        ));
    }
    out
}

pub(super) fn p_next_location(v: &View) -> Vec<Ask> {
    let Some((a, after)) = v.next() else {
        return vec![];
    };
    if !is_movable(&a.target) {
        return vec![];
    }
    let Some(loc) = location(after, &a.target) else {
        return vec![];
    };
    let elsewhere: Vec<String> = v
        .states()
        .iter()
        .filter_map(|x| location(x, &a.target))
        .collect();
    vec![choice(
        a.target.clone(),
        format!("Where will the {} be after the next action?", a.target),
        vec![loc.clone()],
        vec![elsewhere, holders(&v.names()), vocab_holders()],
        vec![ev("location_next", format!("{}: {loc}", a.target))],
    )]
}

pub(super) fn p_goal_location(v: &View) -> Vec<Ask> {
    let cur = v.cur();
    let fin = v.last();
    let mut out = Vec::new();
    for n in &fin.nodes {
        if !is_movable(&n.name) {
            continue;
        }
        let Some(loc) = location(fin, &n.name) else {
            continue;
        };
        if location(cur, &n.name).as_ref() == Some(&loc) {
            continue;
        }
        let elsewhere: Vec<String> = v
            .states()
            .iter()
            .filter_map(|x| location(x, &n.name))
            .collect();
        out.push(choice(
            n.name.clone(),
            format!("Where will the {} be once the goal is reached?", n.name),
            vec![loc.clone()],
            vec![elsewhere, holders(&v.names()), vocab_holders()],
            vec![ev("location_goal", format!("{}: {loc}", n.name))],
        ));
    }
    out
}

pub(super) fn h_next_moving(v: &View) -> Vec<Ask> {
    let Some((_, _)) = v.next() else {
        return vec![];
    };
    let pair = &v.trace.states[v.now..v.now + 2];
    moved_ask(
        pair,
        &v.names(),
        "Which object will move with the next action?",
        "moves_next",
    )
}

pub(super) fn p_next_state(v: &View) -> Vec<Ask> {
    let Some((_, after)) = v.next() else {
        return vec![];
    };
    let cur = v.cur();
    let mut out = Vec::new();
    for n in &after.nodes {
        let Some(before) = node(cur, &n.name) else {
            continue;
        };
        if before.state == n.state {
            continue;
        }
        out.push(choice(
            n.name.clone(),
            format!(
                "What state will the {} be in after the next action?",
                n.name
            ),
            vec![n.state.clone()],
            state_pools(v, &n.name),
            vec![ev("state_next", format!("{}: {}", n.name, n.state))],
        ));
    }
    out
}

pub(super) fn p_goal_state(v: &View) -> Vec<Ask> {
    if v.now + 1 >= v.states().len() {
        return vec![];
    }
    let cur = v.cur();
    let fin = v.last();
    let mut out = Vec::new();
    for n in &fin.nodes {
        let Some(before) = node(cur, &n.name) else {
            continue;
        };
        if before.state == n.state {
            continue;
        }
        out.push(choice(
            n.name.clone(),
            format!(
                "What state will the {} be in once the goal is reached?",
                n.name
            ),
            vec![n.state.clone()],
            state_pools(v, &n.name),
            vec![ev("state_goal", format!("{}: {}", n.name, n.state))],
        ));
    }
    out
}

pub(super) fn p_next_changed(v: &View) -> Vec<Ask> {
    let Some((_, _)) = v.next() else {
        return vec![];
    };
    let pair = &v.trace.states[v.now..v.now + 2];
    let names: Vec<&str> = v
        .names()
        .into_iter()
        .filter(|n| {
            pair.iter().all(|s| node(s, n).is_some()) || pair.iter().all(|s| node(s, n).is_none())
        })
        .collect();
    changed_ask(
        pair,
        &names,
        "Which of these will change its state with the next action?",
    )
}

pub(super) fn s_relation(v: &View) -> Vec<Ask> {
    relation_asks(v.cur(), "In the current image")
}
