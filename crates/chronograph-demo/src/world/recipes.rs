//! Recipes: goal phrases with the planned steps that reach them from a world (open a container,
//! work a control, move a thing from one place to another).

use super::{Look, Place, World};
use chronograph_core::domain::{Domain, Horizon};
use rand::RngExt;
use rand::rngs::ChaCha8Rng;
use rand::seq::IndexedRandom;

/// One planned step: an action and, for `place`, where.
#[derive(Clone, Copy, Debug)]
pub(super) struct Step {
    pub(super) verb: &'static str,
    pub(super) target: usize,
    pub(super) place: Option<Place>,
}

/// A recipe: a goal phrase and the steps that reach it from the current world.
pub(super) struct Recipe {
    pub(super) goal: String,
    pub(super) steps: Vec<Step>,
}

fn opener(w: &World, container: usize, open: bool) -> Option<Step> {
    if w.is_open(container) == open {
        return None;
    }
    let e = &w.entities[container];
    let (look, verbs) = match e.look {
        Look::Drawer => (Look::Handle, ["pull", "push"]),
        _ => (Look::Door, ["open", "close"]),
    };
    let part = w.part_of_look(container, look)?;
    Some(Step {
        verb: if open { verbs[0] } else { verbs[1] },
        target: part,
        place: None,
    })
}

fn pick_verb(w: &World) -> &'static str {
    match w.domain {
        Domain::Human => "pick up",
        Domain::Robot => "grasp",
    }
}

fn prep(w: &World, place: Place) -> String {
    match place {
        Place::Inside(c) => format!("in the {}", w.entities[c].name),
        Place::On(s) => format!("on the {}", w.entities[s].name),
        Place::Held => "in hand".into(),
    }
}

/// Every recipe that can start from `w`, with its steps.
pub(super) fn recipes(w: &World, rng: &mut ChaCha8Rng) -> Vec<Recipe> {
    let mut out = Vec::new();
    for i in 0..w.entities.len() {
        out.extend(container_recipe(w, i));
        out.extend(fixture_recipe(w, i));
        if w.is_movable(i) && w.holding().is_none() {
            out.extend(move_recipe(w, i, rng));
        }
    }
    out
}

/// Opening a container in sight that is closed, or closing one that is open.
fn container_recipe(w: &World, i: usize) -> Option<Recipe> {
    if !(w.is_container(i) && w.visible(i)) {
        return None;
    }
    let open = !w.is_open(i);
    let step = opener(w, i, open)?;
    Some(Recipe {
        goal: format!(
            "{} the {}",
            if open { "open" } else { "close" },
            w.entities[i].name
        ),
        steps: vec![step],
    })
}

/// Operating a fixture through one of its controls: a switch, dial, knob or lever, a start
/// button, a kettle lid.
fn fixture_recipe(w: &World, i: usize) -> Option<Recipe> {
    match w.entities[i].look {
        Look::Switch | Look::Dial | Look::Knob | Look::Lever => Some(control_recipe(w, i)),
        Look::Button => button_recipe(w, i),
        Look::Lid if w.visible(i) => Some(lid_recipe(w, i)),
        _ => None,
    }
}

/// Turning on or off the device a switch, dial, knob or lever controls.
fn control_recipe(w: &World, i: usize) -> Recipe {
    let e = &w.entities[i];
    let device = w
        .relations
        .iter()
        .find(|r| r.source == i && matches!(r.relation, "controls" | "adjusts" | "powers"))
        .map(|r| r.target)
        .unwrap_or(i);
    let on = matches!(e.state.as_str(), "on" | "up");
    let verb = match (e.look, on) {
        (Look::Lever, false) => "lift",
        (Look::Lever, true) => "push down",
        (Look::Switch, _) => "press",
        _ => "turn",
    };
    Recipe {
        goal: format!(
            "turn {} the {}",
            if on { "off" } else { "on" },
            w.entities[device].name
        ),
        steps: vec![Step {
            verb,
            target: i,
            place: None,
        }],
    }
}

/// Starting an appliance that is not running: closing it first when it is open.
fn button_recipe(w: &World, i: usize) -> Option<Recipe> {
    let m = w.entities[i].owner?;
    if w.entities[m].state == "running" {
        return None;
    }
    let mut steps = Vec::new();
    if let Some(s) = opener(w, m, false) {
        steps.push(s);
    }
    steps.push(Step {
        verb: "press",
        target: i,
        place: None,
    });
    Some(Recipe {
        goal: format!("start the {}", w.entities[m].name),
        steps,
    })
}

/// Opening a kettle lid that is closed, or closing one that is open.
fn lid_recipe(w: &World, i: usize) -> Recipe {
    let open = w.entities[i].state != "open";
    Recipe {
        goal: format!("{} the kettle lid", if open { "open" } else { "close" }),
        steps: vec![Step {
            verb: if open { "open" } else { "close" },
            target: i,
            place: None,
        }],
    }
}

/// Moving a thing somewhere else: onto a free support or into a container, opening what it
/// leaves and what it enters first, and sometimes closing them again after.
fn move_recipe(w: &World, i: usize, rng: &mut ChaCha8Rng) -> Option<Recipe> {
    let e = &w.entities[i];
    let from = e.place;
    let (mut steps, closing) = reach(w, from, rng)?;
    if !w.visible(i) && steps.is_empty() {
        return None;
    }
    let dests = destinations(w, i, from);
    let &dest = dests.choose(rng)?;
    steps.push(Step {
        verb: pick_verb(w),
        target: i,
        place: None,
    });
    let mut dest_close = None;
    if let Place::Inside(c) = dest
        && let Some(s) = opener(w, c, true)
    {
        // Opened with the thing in hand is awkward: open first.
        steps.insert(0, s);
        if rng.random_bool(0.6) {
            dest_close = Some(c);
        }
    }
    steps.push(Step {
        verb: "place",
        target: i,
        place: Some(dest),
    });
    steps.extend(closing);
    let goal = match (from, dest) {
        (Some(Place::Inside(c)), _) => format!(
            "take the {} out of the {} and put it {}",
            e.name,
            w.entities[c].name,
            prep(w, dest)
        ),
        _ => format!("put the {} {}", e.name, prep(w, dest)),
    };
    let mut recipe = Recipe { goal, steps };
    if let Some(c) = dest_close {
        close_behind(w, &mut recipe, c);
    }
    Some(recipe)
}

/// The steps that reach a thing where it is (opening the container it is in) and, half the
/// time, the step that closes that container again once the thing is out; `None` when the
/// container is itself out of sight.
fn reach(w: &World, from: Option<Place>, rng: &mut ChaCha8Rng) -> Option<(Vec<Step>, Vec<Step>)> {
    let mut steps = Vec::new();
    let mut closing = Vec::new();
    if let Some(Place::Inside(c)) = from {
        if !w.visible(c) {
            return None;
        }
        if let Some(s) = opener(w, c, true) {
            steps.push(s);
            if rng.random_bool(0.5) {
                closing.extend(opener(
                    &{
                        let mut shut = w.clone();
                        shut.apply(s.verb, s.target, None, rng);
                        shut
                    },
                    c,
                    false,
                ));
            }
        }
    }
    Some((steps, closing))
}

/// Where thing `i` can go from `from`: a free support other than its own, or a container (an
/// oven holds no things, and a burner holds only a kettle).
fn destinations(w: &World, i: usize, from: Option<Place>) -> Vec<Place> {
    let n = w.entities.len();
    let mut dests: Vec<Place> = (0..n)
        .filter(|&s| w.is_support(s) && w.occupant(s).is_none())
        .map(Place::On)
        .chain(
            (0..n)
                .filter(|&c| w.is_container(c) && w.entities[c].look != Look::Oven)
                .map(Place::Inside),
        )
        .filter(|&p| Some(p) != from)
        .filter(|&p| match p {
            Place::On(s) => !matches!(from, Some(Place::On(f)) if f == s),
            _ => true,
        })
        .collect();
    if w.entities[i].look == Look::Thing {
        dests.retain(|p| !matches!(p, Place::On(s) if w.entities[*s].look == Look::Burner));
    }
    dests
}

/// Ends a recipe by closing container `c` the thing went into.
fn close_behind(w: &World, recipe: &mut Recipe, c: usize) {
    let verb = if w.entities[c].look == Look::Drawer {
        "push"
    } else {
        "close"
    };
    let look = if w.entities[c].look == Look::Drawer {
        Look::Handle
    } else {
        Look::Door
    };
    if let Some(p) = w.part_of_look(c, look) {
        recipe.steps.push(Step {
            verb,
            target: p,
            place: None,
        });
        recipe
            .goal
            .push_str(&format!(" and close the {}", w.entities[c].name));
    }
}

/// The fewest and most steps an episode of a horizon has.
pub(super) fn step_bounds(horizon: Horizon) -> (usize, usize) {
    match horizon {
        Horizon::Atomic => (1, 1),
        Horizon::Short => (2, 4),
        Horizon::Long => (5, 9),
    }
}
