//! The grounding templates: the centre of the next part, of an object or of a destination, as a
//! point in the image or in 3D.

use super::words::{ev, node};
use super::{Ask, Body, View};
use crate::camera;
use crate::world::Look;
use chronograph_core::domain::Node;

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

pub(super) fn g_next_part_2d(v: &View) -> Vec<Ask> {
    g_next_part(v, false)
}
pub(super) fn g_next_part_3d(v: &View) -> Vec<Ask> {
    g_next_part(v, true)
}
pub(super) fn g_object_2d(v: &View) -> Vec<Ask> {
    g_object(v, false)
}
pub(super) fn g_object_3d(v: &View) -> Vec<Ask> {
    g_object(v, true)
}
pub(super) fn g_destination_2d(v: &View) -> Vec<Ask> {
    g_destination(v, false)
}
pub(super) fn g_destination_3d(v: &View) -> Vec<Ask> {
    g_destination(v, true)
}
