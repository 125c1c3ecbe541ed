//! Items drawn from samples: the view a setting gives at "now", the four choices of an ask, the
//! per-cell quotas of a split and the round robin that fills them.

use super::samples::sub_rng;
use super::{EVAL_CELLS, Generated, Provenance, camera, templates};
use crate::templates::{Body, TEMPLATES, View};
use chronograph_core::domain::record::ItemInput;
use chronograph_core::domain::{Category, Item, Letter, Reference, Setting, Split, State, Trace};
use chronograph_core::metrics::text::choice_key;
use rand::RngExt;
use rand::rngs::ChaCha8Rng;
use rand::seq::{IndexedRandom, SliceRandom};

/// The reference trace of states `range`, re-indexed from 0.
fn slice(trace: &Trace, from: usize, to: usize) -> Trace {
    let states: Vec<State> = trace.states[from..=to]
        .iter()
        .enumerate()
        .map(|(k, s)| State {
            index: k as u64,
            ..s.clone()
        })
        .collect();
    let actions = trace.actions[from..to]
        .iter()
        .enumerate()
        .map(|(k, a)| chronograph_core::domain::Action {
            index: k as u64,
            ..a.clone()
        })
        .collect();
    Trace { states, actions }
}

/// The reference trace and input frame count of an item of `setting` at `t`.
pub fn view_trace(graph: &Trace, setting: Setting, t: usize) -> (Trace, usize) {
    let last = graph.states.len() - 1;
    match setting {
        Setting::Understanding => (slice(graph, 0, t), t + 1),
        Setting::History => (graph.clone(), t + 1),
        Setting::Static => (slice(graph, t, last), 0),
    }
}

/// The "now" values an item of `setting` may have in a graph of `n` states.
fn times(setting: Setting, n: usize) -> std::ops::Range<usize> {
    match setting {
        Setting::Understanding => 1..n,
        Setting::History | Setting::Static => 0..n.saturating_sub(1),
    }
}

/// Draws the four choices of an ask: the answer at a random position and three distractors
/// from the pools, none of which is true under the graph and no two alike.
pub fn choices(
    truths: &[String],
    pools: &[Vec<String>],
    rng: &mut ChaCha8Rng,
) -> Option<([String; 4], Letter)> {
    let answers = templates::answerable(truths);
    let answer = (*answers.choose(rng)?).clone();
    let blocked = templates::blocked_keys(truths);
    let mut taken = vec![choice_key(&answer)];
    if taken[0].is_empty() {
        return None;
    }
    let mut picked = Vec::new();
    for pool in pools {
        let mut pool = pool.clone();
        pool.shuffle(rng);
        for option in pool {
            if picked.len() == 3 {
                break;
            }
            let key = choice_key(&option);
            if key.is_empty() || blocked.contains(&key) || taken.contains(&key) {
                continue;
            }
            taken.push(key);
            picked.push(option);
        }
    }
    if picked.len() < 3 {
        return None;
    }
    let at = rng.random_range(0..4);
    picked.insert(at, answer);
    let letter = Letter::from_position(at)?;
    let [a, b, c, d]: [String; 4] = picked.try_into().ok()?;
    Some(([a, b, c, d], letter))
}

/// One item drawn from a sample, without its id.
pub(super) struct Drawn {
    pub(super) sample: usize,
    pub(super) item: Item,
    pub(super) provenance: Provenance,
}

/// Tries to make an item of `template` at `t` from a generated sample.
fn draw(
    g: &Generated,
    index: usize,
    template: &'static templates::Template,
    t: usize,
    used: &mut Vec<(&'static str, usize, String)>,
    rng: &mut ChaCha8Rng,
) -> Option<Drawn> {
    let graph = &g.episode.trace;
    let (reference, frames) = view_trace(graph, template.setting, t);
    let view = View::of(&reference, template.setting, frames);
    let mut asks: Vec<templates::Ask> = (template.ask)(&view)
        .into_iter()
        .filter(|a| !used.contains(&(template.id, t, a.subject.clone())))
        .collect();
    asks.shuffle(rng);
    for ask in asks {
        let (choices_, answer, target) = match &ask.body {
            Body::Choice { truths, pools } => {
                let Some((c, l)) = choices(truths, pools, rng) else {
                    continue;
                };
                (Some(c), Some(l), None)
            }
            Body::Ground(target) => (None, None, Some(target.clone())),
        };
        used.push((template.id, t, ask.subject.clone()));
        let goal = (template.setting != Setting::Understanding).then(|| g.sample.goal.clone());
        let input = match template.setting {
            Setting::Static => ItemInput {
                image: Some(g.frames[t].clone()),
                image_size: Some([camera::WIDTH, camera::HEIGHT]),
                frames: vec![],
                goal,
            },
            _ => ItemInput {
                image: None,
                image_size: Some([camera::WIDTH, camera::HEIGHT]),
                frames: g.frames[..frames].to_vec(),
                goal,
            },
        };
        let item = Item {
            id: String::new(),
            sample: g.sample.id.clone(),
            setting: template.setting,
            category: template.category,
            template: template.id.into(),
            question: ask.question.clone(),
            choices: choices_,
            answer,
            target,
            input,
            reference: Some(Reference {
                trace: Some(reference.clone()),
                evidence: ask.evidence.clone(),
            }),
        };
        return Some(Drawn {
            sample: index,
            item,
            provenance: Provenance {
                template: template.id,
                subject: ask.subject,
                t,
                split: g.sample.split,
                horizon: g.sample.horizon,
                domain: g.sample.domain,
            },
        });
    }
    None
}

/// Per-cell quotas of a split of `total` items, in the eval split's proportions (largest
/// remainder, so that they sum to `total`).
pub fn quotas(total: usize) -> Vec<(Setting, Category, usize)> {
    let eval: usize = EVAL_CELLS.iter().map(|c| c.2).sum();
    let mut out: Vec<(Setting, Category, usize, usize)> = EVAL_CELLS
        .iter()
        .map(|&(s, c, n)| (s, c, n * total / eval, (n * total) % eval))
        .collect();
    let short = total - out.iter().map(|c| c.2).sum::<usize>();
    let mut order: Vec<usize> = (0..out.len()).collect();
    order.sort_by(|&a, &b| out[b].3.cmp(&out[a].3).then(a.cmp(&b)));
    for &i in order.iter().take(short) {
        out[i].2 += 1;
    }
    out.into_iter().map(|(s, c, n, _)| (s, c, n)).collect()
}

/// Draws a split's items from its samples, cell by cell, round robin over the samples.
pub(super) fn draw_items(
    seed: u64,
    split: Split,
    samples: &[Generated],
    total: usize,
) -> Vec<Drawn> {
    let mut rng = sub_rng(seed, 20 + split as u64, 0);
    let mut used: Vec<Vec<(&'static str, usize, String)>> = vec![Vec::new(); samples.len()];
    // On eval each sample has one moment (docs/data.md § Outcome frames): its planning items
    // are at it and its understanding items over clips that end at it or before, so that no
    // eval item lists a frame after it, which is the planning items' outcome.
    let moments: Vec<Option<usize>> = samples
        .iter()
        .enumerate()
        .map(|(i, g)| {
            (split == Split::Eval).then(|| {
                let n = g.episode.trace.states.len();
                let mut rng = sub_rng(seed, 30, i as u64);
                // Within the episode, so that it has items of both kinds; an atomic one (two
                // states) is either for planning (at 0) or for understanding (at 1).
                if n >= 3 {
                    rng.random_range(1..=n - 2)
                } else {
                    rng.random_range(0..n.max(1))
                }
            })
        })
        .collect();
    let mut out = Vec::new();
    for (setting, category, quota) in quotas(total) {
        let cell_templates: Vec<&'static templates::Template> = TEMPLATES
            .iter()
            .filter(|t| t.setting == setting && t.category == category)
            .collect();
        // Each sample's candidates: (template, t), shuffled, templates interleaved.
        let mut queues: Vec<Vec<(&'static templates::Template, usize)>> = samples
            .iter()
            .zip(&moments)
            .map(|(g, moment)| {
                let mut q: Vec<(&'static templates::Template, usize)> = Vec::new();
                let n = g.episode.trace.states.len();
                let at = |t: usize| {
                    moment.is_none_or(|m| match setting {
                        Setting::Understanding => t <= m,
                        Setting::History | Setting::Static => t == m,
                    })
                };
                for t in times(setting, n).filter(|&t| at(t)) {
                    for &tpl in &cell_templates {
                        q.push((tpl, t));
                        // A template may ask about several subjects of one view.
                        q.push((tpl, t));
                    }
                }
                q.shuffle(&mut rng);
                q
            })
            .collect();
        let mut order: Vec<usize> = (0..samples.len()).collect();
        order.shuffle(&mut rng);
        let mut got = 0;
        while got < quota {
            let mut progress = false;
            for &s in &order {
                if got == quota {
                    break;
                }
                while let Some((tpl, t)) = queues[s].pop() {
                    if let Some(d) = draw(&samples[s], s, tpl, t, &mut used[s], &mut rng) {
                        out.push(d);
                        got += 1;
                        progress = true;
                        break;
                    }
                }
            }
            if !progress {
                break;
            }
        }
    }
    out.sort_by_key(|d| d.sample);
    out
}
