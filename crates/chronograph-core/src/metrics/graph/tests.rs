//! The tests of the graph reward: changes, alignment, node matching and the components.

use super::*;
use crate::metrics::params::MetricParams;

type NodeSpec<'a> = (&'a str, &'a str, Option<[f64; 3]>);

fn t(s: &str) -> Arc<Text> {
    Arc::new(Text::new(s))
}

fn state(desc: &str, nodes: &[NodeSpec<'_>], edges: &[(&str, &str, &str)]) -> GState {
    GState::new(
        t(desc),
        nodes
            .iter()
            .map(|&(name, st, center)| GNode {
                name: t(name),
                state: t(st),
                center,
            })
            .collect(),
        edges
            .iter()
            .map(|&(s, r, g)| GEdge {
                source: t(s),
                relation: t(r),
                target: t(g),
            })
            .collect(),
    )
}

fn action(verb: &str, target: &str) -> GAction {
    GAction {
        verb: t(verb),
        target: t(target),
    }
}

/// Drawer closed -> open -> kettle taken: three distinct states.
fn kitchen() -> GTrace {
    GTrace {
        states: vec![
            state(
                "bottom drawer closed, kettle inside",
                &[
                    ("bottom drawer", "closed", Some([0.52, 0.81, 1.10])),
                    ("drawer handle", "idle", Some([0.50, 0.74, 1.02])),
                    ("kettle", "inside drawer", None),
                ],
                &[
                    ("drawer handle", "part_of", "bottom drawer"),
                    ("kettle", "inside", "bottom drawer"),
                ],
            ),
            state(
                "bottom drawer open, kettle exposed",
                &[
                    ("bottom drawer", "open", Some([0.52, 0.85, 0.80])),
                    ("drawer handle", "pulled", Some([0.50, 0.79, 0.72])),
                    ("kettle", "exposed", None),
                ],
                &[
                    ("drawer handle", "part_of", "bottom drawer"),
                    ("kettle", "inside", "bottom drawer"),
                ],
            ),
            state(
                "kettle lifted onto the counter",
                &[("counter", "clear", None), ("kettle", "held", None)],
                &[("kettle", "on_top_of", "counter")],
            ),
        ],
        actions: vec![action("pull", "drawer handle"), action("lift", "kettle")],
    }
}

fn reference() -> RefGraph {
    RefGraph::new(kitchen(), 0.02)
}

fn params() -> MetricParams {
    MetricParams::default()
}

#[test]
fn the_reference_itself_scores_one_everywhere() {
    let c = components(&kitchen(), &reference(), &params());
    for (name, v) in c.applicable() {
        assert!((v - 1.0).abs() < 1e-12, "{name} = {v}");
    }
    assert_eq!(c.evidence, None);
    assert!(c.center.is_some() && c.motion.is_some());
}

#[test]
fn alignment_skips_an_inserted_state() {
    let mut pred = kitchen();
    pred.states
        .insert(1, state("a cat walks by", &[("cat", "walking", None)], &[]));
    assert_eq!(
        align(&pred.states, &reference().trace.states, 0.5, 0.0),
        vec![Some(0), Some(2), Some(3)]
    );
    let c = components(&pred, &reference(), &params());
    assert_eq!(c.node_f1, Some(1.0));
    assert_eq!(c.state_count, Some(0.75));
    // Transition 0 -> 1 of the reference is now 0 -> 2 of the prediction: not aligned.
    assert_eq!(c.transitions, Some(0.5));
}

#[test]
fn alignment_leaves_a_dropped_state_unaligned() {
    let mut pred = kitchen();
    pred.states.remove(1);
    pred.actions.remove(1);
    let aligned = align(&pred.states, &reference().trace.states, 0.5, 0.0);
    assert_eq!(aligned[0], Some(0));
    assert_eq!(aligned[2], Some(1));
    let c = components(&pred, &reference(), &params());
    assert!((c.node_f1.unwrap() - 2.0 / 3.0).abs() < 1e-12, "{c:?}");
    assert!((c.state_count.unwrap() - 2.0 / 3.0).abs() < 1e-12);
    assert_eq!(c.transitions, Some(0.0));
    assert_eq!(c.motion, Some(0.0));
}

#[test]
fn alignment_is_monotone_under_reordering() {
    let mut pred = kitchen();
    pred.states.swap(0, 2);
    let aligned = align(&pred.states, &reference().trace.states, 0.5, 0.0);
    // Needleman–Wunsch never crosses: at most an increasing subsequence is aligned.
    let kept: Vec<usize> = aligned.iter().flatten().copied().collect();
    assert!(kept.windows(2).all(|w| w[0] < w[1]), "{aligned:?}");
    let c = components(&pred, &reference(), &params());
    assert!(c.node_f1.unwrap() < 1.0);
}

#[test]
fn states_with_nothing_in_common_stay_unaligned() {
    let pred = GTrace {
        states: vec![state("something else", &[("lamp", "on", None)], &[])],
        actions: vec![],
    };
    let r = reference();
    assert_eq!(
        align(&pred.states, &r.trace.states, 0.5, 0.0),
        vec![None, None, None]
    );
    assert_eq!(components(&pred, &r, &params()).node_f1, Some(0.0));
}

#[test]
fn node_matching_is_greedy_by_similarity_then_position() {
    let p = state(
        "d",
        &[("drawer", "a", None), ("bottom drawer", "b", None)],
        &[],
    );
    let q = state(
        "d",
        &[("bottom drawer", "x", None), ("drawer handle", "y", None)],
        &[],
    );
    // (1, 0) is the exact name; then drawer ~ drawer handle at 2/3.
    assert_eq!(match_nodes(&p, &q, 0.5), vec![(1, 0), (0, 1)]);
    assert_eq!(match_nodes(&p, &q, 0.9), vec![(1, 0)]);
}

#[test]
fn matching_works_past_sixty_four_nodes() {
    let names: Vec<String> = (0..70)
        .map(|i| format!("node{}", "x".repeat(i + 1)))
        .collect();
    let nodes: Vec<NodeSpec<'_>> = names.iter().map(|n| (n.as_str(), "on", None)).collect();
    let s = state("d", &nodes, &[]);
    let pairs = match_nodes(&s, &s, 0.5);
    assert_eq!(pairs.len(), 70);
    assert!(pairs.iter().all(|(a, b)| a == b));
}

#[test]
fn motion_threshold_and_direction() {
    let mut r = kitchen();
    // The handle moves 1 cm: below motion_min, it is not scored.
    r.states[1].nodes[1].center = Some([0.50, 0.74, 1.03]);
    let reference = RefGraph::new(r.clone(), 0.02);
    assert_eq!(reference.motions.len(), 1);
    assert_eq!(RefGraph::new(r.clone(), 0.0).motions.len(), 2);
    // The prediction moves the drawer backwards: cosine < 0 scores 0.
    let mut pred = r.clone();
    pred.states[1].nodes[0].center = Some([0.52, 0.77, 1.40]);
    assert_eq!(components(&pred, &reference, &params()).motion, Some(0.0));
    // A prediction that does not move the drawer scores 0 too.
    pred.states[1].nodes[0].center = pred.states[0].nodes[0].center;
    assert_eq!(components(&pred, &reference, &params()).motion, Some(0.0));
    // The same direction at another length scores 1.
    pred.states[1].nodes[0].center = Some([0.52, 0.89, 0.50]);
    let m = components(&pred, &reference, &params()).motion.unwrap();
    assert!((m - 1.0).abs() < 1e-12, "{m}");
    // No motion at all in the reference: the component does not apply.
    let mut still = r;
    still.states[1].nodes[0].center = still.states[0].nodes[0].center;
    still.states[1].nodes[1].center = still.states[0].nodes[1].center;
    assert_eq!(
        components(&kitchen(), &RefGraph::new(still, 0.02), &params()).motion,
        None
    );
}

#[test]
fn center_reward_is_gaussian_in_image_plane_and_depth() {
    let mut pred = kitchen();
    pred.states[0].nodes[0].center = Some([0.62, 0.81, 1.35]);
    let c = components(&pred, &reference(), &params()).center.unwrap();
    let r: f64 = (-0.5f64 * 1.0 - 0.5 * 1.0).exp();
    assert!((c - (3.0 + r) / 4.0).abs() < 1e-12, "{c}");
}

#[test]
fn changes_list_states_appearances_and_edges() {
    let k = kitchen();
    let c = changes(&k.states[1], &k.states[2]);
    let kinds: Vec<&str> = c
        .iter()
        .map(|c| match c {
            Change::State { .. } => "state",
            Change::Appear(_) => "appear",
            Change::Vanish(_) => "vanish",
            Change::Add(_) => "add",
            Change::Remove(_) => "remove",
        })
        .collect();
    assert_eq!(
        kinds,
        [
            "state", "appear", "vanish", "vanish", "add", "remove", "remove"
        ]
    );
}

#[test]
fn single_state_references_have_no_transitions() {
    let mut one = kitchen();
    one.states.truncate(1);
    one.actions.clear();
    let r = RefGraph::new(one.clone(), 0.02);
    let c = components(&one, &r, &params());
    assert_eq!((c.transitions, c.actions, c.motion), (None, None, None));
    assert_eq!(c.center, Some(1.0));
}

#[test]
fn weights_of_components_that_do_not_apply_drop_out() {
    let w = GraphWeights::default();
    let c = Components {
        node_f1: Some(1.0),
        edge_f1: Some(0.5),
        node_state: Some(1.0),
        state_count: Some(0.5),
        evidence: Some(0.0),
        ..Components::default()
    };
    // evidence has weight 0; transitions, actions, center, motion do not apply.
    assert_eq!(graph_total(&c, &w), 0.75);
    let w2 = GraphWeights {
        evidence: 4.0,
        ..GraphWeights::default()
    };
    assert_eq!(graph_total(&c, &w2), 3.0 / 8.0);
}

#[test]
fn duplicates_and_empty_keys_are_dropped() {
    let s = state(
        "d",
        &[
            ("Kettle", "full", None),
            ("kettles", "empty", None),
            ("the", "open", None),
        ],
        &[
            ("kettle", "on", "counter"),
            ("Kettle", "on", "counters"),
            ("kettle", "to", "counter"),
        ],
    );
    assert_eq!(s.nodes.len(), 1);
    assert_eq!(s.nodes[0].state.key(), "full");
    assert_eq!(s.edges.len(), 1);
}
