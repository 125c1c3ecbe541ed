//! Episodes: recipes run on an arrangement until the horizon is reached, the nodes the trace
//! keeps, and the actions played into graph states.

use super::recipes::{Step, recipes, step_bounds};
use super::things::arrange;
use super::{Episode, Household, Place, World};
use chronograph_core::domain::{Action, Horizon, Trace};
use rand::rngs::ChaCha8Rng;
use rand::seq::{IndexedRandom, SliceRandom};

/// Runs recipes on an arrangement until the horizon is reached; `None` when this arrangement
/// cannot give the horizon (the caller draws another).
pub fn episode(
    h: &Household,
    horizon: Horizon,
    extra: usize,
    rng: &mut ChaCha8Rng,
) -> Option<Episode> {
    let mut w = arrange(h, rng);
    let (steps, goals) = plan(&w, horizon, rng)?;
    let keep = episode_nodes(&w, &steps, extra, rng);
    let trace = play(&mut w, &steps, &keep, rng)?;
    let looks = keep
        .iter()
        .map(|&i| (w.entities[i].name.clone(), w.entities[i].look))
        .collect();
    let horizon = match steps.len() {
        1 => Horizon::Atomic,
        2..=4 => Horizon::Short,
        _ => Horizon::Long,
    };
    Some(Episode {
        goal: goals.join(", then "),
        horizon,
        trace,
        looks,
    })
}

/// Chooses recipes, tried on a copy of the world, until the steps reach the horizon's fewest;
/// returns the steps and the goals, or `None` when they miss the horizon.
fn plan(start: &World, horizon: Horizon, rng: &mut ChaCha8Rng) -> Option<(Vec<Step>, Vec<String>)> {
    let (lo, hi) = step_bounds(horizon);
    let mut steps: Vec<Step> = Vec::new();
    let mut goals: Vec<String> = Vec::new();
    let mut sim = start.clone();
    for _ in 0..12 {
        if steps.len() >= lo {
            break;
        }
        let mut options = recipes(&sim, rng);
        options.retain(|r| steps.len() + r.steps.len() <= hi);
        if horizon == Horizon::Atomic {
            options.retain(|r| r.steps.len() == 1);
        }
        let Some(recipe) = options.choose(rng) else {
            break;
        };
        let mut trial = sim.clone();
        let mut ok = true;
        for s in &recipe.steps {
            ok &= trial.apply(s.verb, s.target, s.place, rng);
        }
        if !ok {
            continue;
        }
        steps.extend(recipe.steps.iter().copied());
        goals.push(recipe.goal.clone());
        sim = trial;
    }
    if steps.len() < lo || steps.len() > hi {
        return None;
    }
    Some((steps, goals))
}

/// The nodes of the episode, in entity order: everything the steps touch, the owners and parts
/// of those, the contents of touched containers, supports of touched things, and `extra`
/// bystanders with their parts. `w` is the world before the first step.
fn episode_nodes(w: &World, steps: &[Step], extra: usize, rng: &mut ChaCha8Rng) -> Vec<usize> {
    let n = w.entities.len();
    let mut keep: Vec<usize> = Vec::new();
    let add = |i: usize, keep: &mut Vec<usize>| {
        if !keep.contains(&i) {
            keep.push(i);
        }
    };
    for s in steps {
        add(s.target, &mut keep);
        if let Some(o) = w.entities[s.target].owner {
            add(o, &mut keep);
        }
        for r in &w.relations {
            if r.source == s.target && r.relation != "part_of" && r.relation != "on_top_of" {
                add(r.target, &mut keep);
            }
        }
        if let Some(Place::Inside(c) | Place::On(c)) = s.place {
            add(c, &mut keep);
        }
        if let Some(Place::Inside(c) | Place::On(c)) = w.entities[s.target].place {
            add(c, &mut keep);
        }
    }
    let touched: Vec<usize> = keep.clone();
    for &t in &touched {
        for i in 0..n {
            if w.entities[i].place == Some(Place::Inside(t)) || w.entities[i].owner == Some(t) {
                add(i, &mut keep);
            }
        }
    }
    let mut others: Vec<usize> = (0..n)
        .filter(|&i| !keep.contains(&i) && w.entities[i].owner.is_none())
        .collect();
    others.shuffle(rng);
    for &o in others.iter().take(extra) {
        add(o, &mut keep);
        for p in w.parts(o).collect::<Vec<_>>() {
            add(p, &mut keep);
        }
    }
    keep.sort_unstable();
    keep
}

/// Applies the steps to the world, one graph state of the kept nodes after each; `None` when
/// a step acts on something out of sight or fails, or a state would have no node.
fn play(w: &mut World, steps: &[Step], keep: &[usize], rng: &mut ChaCha8Rng) -> Option<Trace> {
    let mut states = vec![w.snapshot(keep, 0)];
    let mut actions = Vec::new();
    for (k, s) in steps.iter().enumerate() {
        // An action acts on something in sight.
        if !w.visible(s.target) || !w.apply(s.verb, s.target, s.place, rng) {
            return None;
        }
        actions.push(Action {
            index: k as u64,
            verb: s.verb.into(),
            target: w.entities[s.target].name.clone(),
        });
        states.push(w.snapshot(keep, k as u64 + 1));
    }
    if states.iter().any(|s| s.nodes.is_empty()) {
        return None;
    }
    Some(Trace { states, actions })
}
