//! What the templates share: an action's phrase, a thing's location, the pools of plausible
//! holders, actions, directions and relations that distractors come from, and the evidence and
//! choice builders.

use super::{Ask, Body};
use crate::world::{Look, OBJECT_VOCAB, PART_VOCAB};
use chronograph_core::domain::{Action, Domain, Evidence, Node, State};

pub(super) fn node<'s>(s: &'s State, name: &str) -> Option<&'s Node> {
    s.nodes.iter().find(|n| n.name == name)
}

/// "pull the top drawer handle".
pub fn phrase(a: &Action) -> String {
    format!("{} the {}", a.verb, a.target)
}

pub(super) fn relation_words(r: &str) -> String {
    r.replace('_', " ")
}

pub(super) fn is_part(name: &str) -> bool {
    matches!(
        Look::of_name(name),
        Look::Handle
            | Look::Door
            | Look::Button
            | Look::Knob
            | Look::Dial
            | Look::Switch
            | Look::Lever
            | Look::Lid
    )
}

pub(super) fn is_movable(name: &str) -> bool {
    matches!(Look::of_name(name), Look::Thing | Look::Kettle)
}

/// Where a movable thing is in a state: "inside the top drawer", "on top of the counter",
/// "in hand"; `None` when the state does not show it.
pub(super) fn location(s: &State, name: &str) -> Option<String> {
    let n = node(s, name)?;
    for e in &s.edges {
        if e.source == name {
            match e.relation.as_str() {
                "inside" => return Some(format!("inside the {}", e.target)),
                "on_top_of" => return Some(format!("on top of the {}", e.target)),
                _ => {}
            }
        }
    }
    (n.state == "held").then(|| "in hand".to_string())
}

pub(super) fn holders(names: &[&str]) -> Vec<String> {
    let mut out = Vec::new();
    for &n in names {
        match Look::of_name(n) {
            Look::Drawer | Look::Cabinet | Look::Fridge | Look::Microwave => {
                out.push(format!("inside the {n}"))
            }
            Look::Surface | Look::Burner => out.push(format!("on top of the {n}")),
            _ => {}
        }
    }
    out.push("in hand".into());
    out
}

pub(super) fn vocab_holders() -> Vec<String> {
    holders(OBJECT_VOCAB)
}

/// Plausible actions on the nodes of a view: each node with the verbs that operate it.
pub(super) fn plausible_actions(names: &[&str]) -> Vec<String> {
    let mut out = Vec::new();
    for &n in names {
        for domain in [Domain::Human, Domain::Robot] {
            for v in Look::of_name(n).verbs(domain) {
                let p = format!("{v} the {n}");
                if !out.contains(&p) {
                    out.push(p);
                }
            }
        }
    }
    out
}

pub(super) fn vocab_actions() -> Vec<String> {
    plausible_actions(PART_VOCAB)
}

pub(super) fn strings(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

pub(super) const NUMBERS: &[&str] = &[
    "zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten",
];

pub(super) fn number(n: usize) -> String {
    NUMBERS
        .get(n)
        .map_or_else(|| n.to_string(), |s| s.to_string())
}

pub(super) const DIRECTIONS: &[&str] = &[
    "towards the camera",
    "away from the camera",
    "to the left",
    "to the right",
    "upwards",
    "downwards",
];

/// The directions a displacement `(du, dv, dz)` has, beyond small thresholds.
pub(super) fn directions(d: [f64; 3]) -> Vec<String> {
    let mut out = Vec::new();
    if d[2] < -0.1 {
        out.push(DIRECTIONS[0]);
    }
    if d[2] > 0.1 {
        out.push(DIRECTIONS[1]);
    }
    if d[0] < -0.03 {
        out.push(DIRECTIONS[2]);
    }
    if d[0] > 0.03 {
        out.push(DIRECTIONS[3]);
    }
    if d[1] < -0.03 {
        out.push(DIRECTIONS[4]);
    }
    if d[1] > 0.03 {
        out.push(DIRECTIONS[5]);
    }
    out.into_iter().map(String::from).collect()
}

/// Near-ties count as true for both relations, so that no distractor is arguably right.
pub(super) fn ambiguous(d: [f64; 3]) -> Vec<String> {
    let mut out = Vec::new();
    let near = |x: f64, t: f64| x.abs() <= t;
    if near(d[2], 0.1) && d[2] != 0.0 {
        out.extend([DIRECTIONS[0], DIRECTIONS[1]]);
    }
    if near(d[0], 0.03) && d[0] != 0.0 {
        out.extend([DIRECTIONS[2], DIRECTIONS[3]]);
    }
    if near(d[1], 0.03) && d[1] != 0.0 {
        out.extend([DIRECTIONS[4], DIRECTIONS[5]]);
    }
    out.into_iter().map(String::from).collect()
}

pub(super) const RELATIONS: &[&str] = &[
    "left of",
    "right of",
    "higher than",
    "lower than",
    "in front of",
    "behind",
];

/// The spatial relations of `a` to `b` by their centres: the clear ones, and the near ones
/// (which are neither asked for nor offered as distractors).
pub(super) fn relations(a: [f64; 3], b: [f64; 3]) -> (Vec<String>, Vec<String>) {
    let checks = [
        (b[0] - a[0], 0.05, 0),
        (a[0] - b[0], 0.05, 1),
        (b[1] - a[1], 0.05, 2),
        (a[1] - b[1], 0.05, 3),
        (b[2] - a[2], 0.15, 4),
        (a[2] - b[2], 0.15, 5),
    ];
    let mut clear = Vec::new();
    let mut near = Vec::new();
    for (d, t, k) in checks {
        if d > t {
            clear.push(RELATIONS[k].to_string());
        } else if d > -t {
            // Within the margin either way: too close to call.
            near.push(RELATIONS[k].to_string());
        }
    }
    (clear, near)
}

pub(super) fn ev(label: &str, content: impl Into<String>) -> Evidence {
    Evidence {
        label: label.into(),
        content: content.into(),
    }
}

pub(super) fn choice(
    subject: impl Into<String>,
    question: impl Into<String>,
    truths: Vec<String>,
    pools: Vec<Vec<String>>,
    evidence: Vec<Evidence>,
) -> Ask {
    Ask {
        subject: subject.into(),
        question: question.into(),
        body: Body::Choice { truths, pools },
        evidence,
    }
}

pub(super) fn dedup(mut v: Vec<String>) -> Vec<String> {
    let mut seen = Vec::new();
    v.retain(|x| {
        if seen.contains(x) {
            false
        } else {
            seen.push(x.clone());
            true
        }
    });
    v
}
