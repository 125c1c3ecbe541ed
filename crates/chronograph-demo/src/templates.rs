//! The template question engine: graph annotations to VQA items, the data-engine step of
//! ChronoGraphBench. Every template reads one *view* — the reference trace an item carries
//! (G_0:t, G_0:T or G_t:T) and the position of "now" in it — and derives the question, every
//! option that is true under the graph, the distractor pools (graph first, then vocabulary) and
//! the evidence. Because a template sees only the reference trace, anyone can re-derive an item's
//! truth from the item alone; the property test in `tests/demo.rs` does exactly that.

use super::camera;
use super::world::{Look, OBJECT_VOCAB, PART_VOCAB, STATE_VOCAB, VERBS};
use chronograph_core::domain::{
    Action, Category, Domain, Evidence, Node, Setting, State, Target, Trace,
};

/// What a template looks at: a reference trace and the state that is "now" in it.
#[derive(Clone, Copy, Debug)]
pub struct View<'a> {
    pub trace: &'a Trace,
    pub now: usize,
}

impl<'a> View<'a> {
    /// The view an item of `setting` has of its reference trace, with `frames` input frames
    /// (understanding: the clip is the trace, now is its end; history: now is the last frame;
    /// static: the trace starts now).
    pub fn of(trace: &'a Trace, setting: Setting, frames: usize) -> View<'a> {
        let now = match setting {
            Setting::Understanding => trace.states.len().saturating_sub(1),
            Setting::History => frames.saturating_sub(1),
            Setting::Static => 0,
        };
        View { trace, now }
    }

    fn states(&self) -> &'a [State] {
        &self.trace.states
    }

    fn cur(&self) -> &'a State {
        &self.trace.states[self.now]
    }

    fn first(&self) -> &'a State {
        &self.trace.states[0]
    }

    fn last(&self) -> &'a State {
        &self.trace.states[self.trace.states.len() - 1]
    }

    /// The next action and the state after it, when there is one.
    fn next(&self) -> Option<(&'a Action, &'a State)> {
        Some((
            self.trace.actions.get(self.now)?,
            self.trace.states.get(self.now + 1)?,
        ))
    }

    /// Every node name of the trace, first appearance first.
    fn names(&self) -> Vec<&'a str> {
        let mut out: Vec<&str> = Vec::new();
        for s in self.states() {
            for n in &s.nodes {
                if !out.contains(&n.name.as_str()) {
                    out.push(&n.name);
                }
            }
        }
        out
    }
}

/// A question a template asks of a view.
#[derive(Clone, Debug, PartialEq)]
pub struct Ask {
    /// What the question is about (a node, a pair, an action); with the template id and the
    /// view it identifies the question.
    pub subject: String,
    pub question: String,
    pub body: Body,
    pub evidence: Vec<Evidence>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Body {
    /// Multiple choice: every option that is true under the graph, and distractor pools in
    /// order of preference (the graph's own nodes first, then the vocabulary).
    Choice {
        truths: Vec<String>,
        pools: Vec<Vec<String>>,
    },
    Ground(Target),
}

/// One template of the engine.
pub struct Template {
    pub id: &'static str,
    pub setting: Setting,
    pub category: Category,
    pub ask: fn(&View) -> Vec<Ask>,
}

fn node<'s>(s: &'s State, name: &str) -> Option<&'s Node> {
    s.nodes.iter().find(|n| n.name == name)
}

/// "pull the top drawer handle".
pub fn phrase(a: &Action) -> String {
    format!("{} the {}", a.verb, a.target)
}

fn relation_words(r: &str) -> String {
    r.replace('_', " ")
}

fn is_part(name: &str) -> bool {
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

fn is_movable(name: &str) -> bool {
    matches!(Look::of_name(name), Look::Thing | Look::Kettle)
}

/// Where a movable thing is in a state: "inside the top drawer", "on top of the counter",
/// "in hand"; `None` when the state does not show it.
fn location(s: &State, name: &str) -> Option<String> {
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

fn holders(names: &[&str]) -> Vec<String> {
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

fn vocab_holders() -> Vec<String> {
    holders(OBJECT_VOCAB)
}

/// Plausible actions on the nodes of a view: each node with the verbs that operate it.
fn plausible_actions(names: &[&str]) -> Vec<String> {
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

fn vocab_actions() -> Vec<String> {
    plausible_actions(PART_VOCAB)
}

fn strings(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

const NUMBERS: &[&str] = &[
    "zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten",
];

fn number(n: usize) -> String {
    NUMBERS
        .get(n)
        .map_or_else(|| n.to_string(), |s| s.to_string())
}

const DIRECTIONS: &[&str] = &[
    "towards the camera",
    "away from the camera",
    "to the left",
    "to the right",
    "upwards",
    "downwards",
];

/// The directions a displacement `(du, dv, dz)` has, beyond small thresholds.
fn directions(d: [f64; 3]) -> Vec<String> {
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
fn ambiguous(d: [f64; 3]) -> Vec<String> {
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

const RELATIONS: &[&str] = &[
    "left of",
    "right of",
    "higher than",
    "lower than",
    "in front of",
    "behind",
];

/// The spatial relations of `a` to `b` by their centres: the clear ones, and the near ones
/// (which are neither asked for nor offered as distractors).
fn relations(a: [f64; 3], b: [f64; 3]) -> (Vec<String>, Vec<String>) {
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

fn ev(label: &str, content: impl Into<String>) -> Evidence {
    Evidence {
        label: label.into(),
        content: content.into(),
    }
}

fn choice(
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

fn dedup(mut v: Vec<String>) -> Vec<String> {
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

// ----------------------------------------------------------------------------- understanding

fn u_performed(v: &View) -> Vec<Ask> {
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

fn u_first(v: &View) -> Vec<Ask> {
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

fn u_last(v: &View) -> Vec<Ask> {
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

fn u_after(v: &View) -> Vec<Ask> {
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

fn u_count(v: &View) -> Vec<Ask> {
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
fn linked_parts(v: &View, object: &str) -> Vec<String> {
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

fn part_pools(v: &View) -> Vec<Vec<String>> {
    vec![
        v.names()
            .into_iter()
            .filter(|n| is_part(n))
            .map(String::from)
            .collect(),
        strings(PART_VOCAB),
    ]
}

fn part_used(v: &View, from: usize, question: &str) -> Vec<Ask> {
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

fn u_part_used(v: &View) -> Vec<Ask> {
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

fn u_operation(v: &View) -> Vec<Ask> {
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

fn u_function(v: &View) -> Vec<Ask> {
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

fn u_final_location(v: &View) -> Vec<Ask> {
    where_at(v, v.last(), "at the end of the video", "location_end")
}

fn u_start_location(v: &View) -> Vec<Ask> {
    where_at(v, v.first(), "at the start of the video", "location_start")
        .into_iter()
        .map(|mut a| {
            a.question = a.question.replace("Where is", "Where was");
            a
        })
        .collect()
}

fn relation_asks(s: &State, when: &str) -> Vec<Ask> {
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

fn u_relation(v: &View) -> Vec<Ask> {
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

fn moved_ask(states: &[State], names: &[&str], question: &str, label: &str) -> Vec<Ask> {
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

fn u_moved(v: &View) -> Vec<Ask> {
    moved_ask(
        v.states(),
        &v.names(),
        "Which object moved during the video?",
        "moved",
    )
}

fn u_direction(v: &View) -> Vec<Ask> {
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

fn state_pools(v: &View, name: &str) -> Vec<Vec<String>> {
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

fn u_final_state(v: &View) -> Vec<Ask> {
    state_at(
        v,
        v.last(),
        "What state is the {} in at the end of the video?",
        "state_end",
        true,
    )
}

fn u_initial_state(v: &View) -> Vec<Ask> {
    state_at(
        v,
        v.first(),
        "What state was the {} in at the start of the video?",
        "state_start",
        true,
    )
}

fn changed_ask(states: &[State], names: &[&str], question: &str) -> Vec<Ask> {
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

fn u_which_changed(v: &View) -> Vec<Ask> {
    changed_ask(
        v.states(),
        &v.names(),
        "Which of these changed its state during the video?",
    )
}

fn u_appeared(v: &View) -> Vec<Ask> {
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

// ------------------------------------------------------------------------------ planning

fn p_next(v: &View) -> Vec<Ask> {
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

fn p_after_next(v: &View) -> Vec<Ask> {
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

fn p_remaining(v: &View) -> Vec<Ask> {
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

fn p_final_step(v: &View) -> Vec<Ask> {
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

fn p_next_part(v: &View) -> Vec<Ask> {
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

fn p_next_operation(v: &View) -> Vec<Ask> {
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

fn h_part_for_change(v: &View) -> Vec<Ask> {
    part_used(
        v,
        v.now,
        "Which part will be acted on to change the state of the {} on the way to the goal?",
    )
}

fn s_operates(v: &View) -> Vec<Ask> {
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

fn p_next_location(v: &View) -> Vec<Ask> {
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

fn p_goal_location(v: &View) -> Vec<Ask> {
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

fn h_next_moving(v: &View) -> Vec<Ask> {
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

fn p_next_state(v: &View) -> Vec<Ask> {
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

fn p_goal_state(v: &View) -> Vec<Ask> {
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

fn p_next_changed(v: &View) -> Vec<Ask> {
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

fn s_relation(v: &View) -> Vec<Ask> {
    relation_asks(v.cur(), "In the current image")
}

// ----------------------------------------------------------------------------- grounding

fn ground(subject: &str, question: String, node: &Node, three_d: bool, label: &str) -> Option<Ask> {
    let c = node.center?;
    let half = Look::of_name(&node.name).half_extents();
    let target = if three_d {
        camera::box3d(c, half)
    } else {
        camera::box2d(c, half)
    };
    Some(Ask {
        subject: subject.into(),
        question,
        body: Body::Ground(target),
        evidence: vec![ev(label, node.name.clone())],
    })
}

// The coordinate convention is the prompt's (`chronograph_core::protocol`), which names the one a submission
// uses; the question only says whether a point in the image or in 3D is asked for.
const POINT_2D: &str = "Give its centre as a point in the image.";
const POINT_3D: &str = "Give its centre as a 3D point in the camera frame.";

fn g_next_part(v: &View, three_d: bool) -> Vec<Ask> {
    let Some((a, _)) = v.next() else {
        return vec![];
    };
    let Some(n) = node(v.cur(), &a.target) else {
        return vec![];
    };
    let p = if three_d { POINT_3D } else { POINT_2D };
    ground(
        &a.target,
        format!("Locate the part or object that should be acted on next to reach the goal. {p}"),
        n,
        three_d,
        "next_action.target",
    )
    .into_iter()
    .collect()
}

fn g_object(v: &View, three_d: bool) -> Vec<Ask> {
    let p = if three_d { POINT_3D } else { POINT_2D };
    v.cur()
        .nodes
        .iter()
        .filter(|n| Look::of_name(&n.name) != Look::Surface)
        .filter_map(|n| {
            ground(
                &n.name,
                format!("Locate the {} in the image. {p}", n.name),
                n,
                three_d,
                "object",
            )
        })
        .collect()
}

fn g_destination(v: &View, three_d: bool) -> Vec<Ask> {
    let p = if three_d { POINT_3D } else { POINT_2D };
    let mut out = Vec::new();
    for k in v.now..v.trace.actions.len() {
        let a = &v.trace.actions[k];
        if a.verb != "place" || out.iter().any(|x: &Ask| x.subject == a.target) {
            continue;
        }
        let Some(n) = node(&v.trace.states[k + 1], &a.target) else {
            continue;
        };
        out.extend(ground(
            &a.target,
            format!("Where will the {} be once it is put down? {p}", a.target),
            n,
            three_d,
            "placed",
        ));
    }
    out
}

fn g_next_part_2d(v: &View) -> Vec<Ask> {
    g_next_part(v, false)
}
fn g_next_part_3d(v: &View) -> Vec<Ask> {
    g_next_part(v, true)
}
fn g_object_2d(v: &View) -> Vec<Ask> {
    g_object(v, false)
}
fn g_object_3d(v: &View) -> Vec<Ask> {
    g_object(v, true)
}
fn g_destination_2d(v: &View) -> Vec<Ask> {
    g_destination(v, false)
}
fn g_destination_3d(v: &View) -> Vec<Ask> {
    g_destination(v, true)
}

// ----------------------------------------------------------------------------- catalogue

macro_rules! catalogue {
    ($($id:literal, $setting:ident, $category:ident, $f:ident;)+) => {
        &[$(Template {
            id: $id,
            setting: Setting::$setting,
            category: Category::$category,
            ask: $f,
        }),+]
    };
}

/// Every template, by (setting, category).
pub const TEMPLATES: &[Template] = catalogue! {
    "understanding.action.performed", Understanding, Action, u_performed;
    "understanding.action.first", Understanding, Action, u_first;
    "understanding.action.last", Understanding, Action, u_last;
    "understanding.action.after", Understanding, Action, u_after;
    "understanding.action.count", Understanding, Action, u_count;
    "understanding.affordance.part_used", Understanding, Affordance, u_part_used;
    "understanding.affordance.operation", Understanding, Affordance, u_operation;
    "understanding.affordance.function", Understanding, Affordance, u_function;
    "understanding.spatial.final_location", Understanding, Spatial, u_final_location;
    "understanding.spatial.start_location", Understanding, Spatial, u_start_location;
    "understanding.spatial.relation", Understanding, Spatial, u_relation;
    "understanding.spatial.moved", Understanding, Spatial, u_moved;
    "understanding.spatial.direction", Understanding, Spatial, u_direction;
    "understanding.state_change.final_state", Understanding, StateChange, u_final_state;
    "understanding.state_change.initial_state", Understanding, StateChange, u_initial_state;
    "understanding.state_change.which_changed", Understanding, StateChange, u_which_changed;
    "understanding.state_change.appeared", Understanding, StateChange, u_appeared;
    "history.action.next", History, Action, p_next;
    "history.action.after_next", History, Action, p_after_next;
    "history.action.remaining", History, Action, p_remaining;
    "history.action.final_step", History, Action, p_final_step;
    "history.affordance.next_part", History, Affordance, p_next_part;
    "history.affordance.next_operation", History, Affordance, p_next_operation;
    "history.affordance.part_for_change", History, Affordance, h_part_for_change;
    "history.spatial.next_location", History, Spatial, p_next_location;
    "history.spatial.goal_location", History, Spatial, p_goal_location;
    "history.spatial.next_moving", History, Spatial, h_next_moving;
    "history.state_change.next_state", History, StateChange, p_next_state;
    "history.state_change.goal_state", History, StateChange, p_goal_state;
    "history.state_change.next_changed", History, StateChange, p_next_changed;
    "static.action.next", Static, Action, p_next;
    "static.action.after_next", Static, Action, p_after_next;
    "static.action.remaining", Static, Action, p_remaining;
    "static.action.final_step", Static, Action, p_final_step;
    "static.affordance.next_part", Static, Affordance, p_next_part;
    "static.affordance.next_operation", Static, Affordance, p_next_operation;
    "static.affordance.operates", Static, Affordance, s_operates;
    "static.spatial.relation", Static, Spatial, s_relation;
    "static.spatial.next_location", Static, Spatial, p_next_location;
    "static.spatial.goal_location", Static, Spatial, p_goal_location;
    "static.state_change.next_state", Static, StateChange, p_next_state;
    "static.state_change.goal_state", Static, StateChange, p_goal_state;
    "static.state_change.next_changed", Static, StateChange, p_next_changed;
    "static.grounding.next_part_2d", Static, Grounding, g_next_part_2d;
    "static.grounding.next_part_3d", Static, Grounding, g_next_part_3d;
    "static.grounding.object_2d", Static, Grounding, g_object_2d;
    "static.grounding.object_3d", Static, Grounding, g_object_3d;
    "static.grounding.destination_2d", Static, Grounding, g_destination_2d;
    "static.grounding.destination_3d", Static, Grounding, g_destination_3d;
};

/// A template by id.
pub fn template(id: &str) -> Option<&'static Template> {
    TEMPLATES.iter().find(|t| t.id == id)
}

/// Every option a template counts as true, including the blocked near-ties (marked `~`), by
/// their choice keys: an option whose key is here may never be a distractor.
pub fn blocked_keys(truths: &[String]) -> Vec<String> {
    truths
        .iter()
        .map(|t| chronograph_core::metrics::text::choice_key(t.strip_prefix('~').unwrap_or(t)))
        .collect()
}

/// The options that may be the answer (the clear truths).
pub fn answerable(truths: &[String]) -> Vec<&String> {
    truths.iter().filter(|t| !t.starts_with('~')).collect()
}
