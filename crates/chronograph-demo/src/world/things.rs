//! The movable things of a household and their arrangement per episode: where each thing starts
//! and which fixtures start open or on.

use super::vocab::THINGS;
use super::{Household, Look, Place, World};
use chronograph_core::domain::NodeKind;
use rand::RngExt;
use rand::rngs::ChaCha8Rng;
use rand::seq::{IndexedRandom, SliceRandom};

/// The household builder's last step: the things that move.
impl World {
    /// Maybe a kettle with its lid, and two to four things, all on the counter for now
    /// (`arrange` re-draws their places per episode).
    pub(super) fn add_movables(&mut self, counter: usize, rng: &mut ChaCha8Rng) {
        let mut movables = Vec::new();
        if rng.random_bool(0.5) {
            let k = self.add(
                "kettle",
                NodeKind::Object,
                Look::Kettle,
                "",
                [0.5, 0.5, 1.5],
                None,
            );
            self.add_part(
                "kettle lid",
                Look::Lid,
                "closed",
                [0.5, 0.42, 1.5],
                k,
                "opens_or_closes",
            );
            movables.push(k);
        }
        let mut things: Vec<&str> = THINGS.to_vec();
        things.shuffle(rng);
        for name in things.iter().take(rng.random_range(2..=4)) {
            let t = self.add(
                name,
                NodeKind::Object,
                Look::Thing,
                "",
                [0.5, 0.5, 1.5],
                None,
            );
            movables.push(t);
        }
        for &m in &movables {
            self.entities[m].place = Some(Place::On(counter));
        }
    }
}

/// A fresh arrangement of a household for one episode: every container closed, appliances
/// off (some left on or open), things spread over supports and containers.
pub fn arrange(h: &Household, rng: &mut ChaCha8Rng) -> World {
    let mut w = h.world.clone();
    let n = w.entities.len();
    let containers: Vec<usize> = (0..n).filter(|&i| w.is_container(i)).collect();
    let supports: Vec<usize> = (0..n).filter(|&i| w.is_support(i)).collect();
    for i in 0..n {
        if !w.is_movable(i) {
            continue;
        }
        let place = loop {
            let p = if rng.random_bool(0.45) && !containers.is_empty() {
                let c = *containers.choose(rng).unwrap_or(&0);
                if w.entities[c].look == Look::Oven {
                    continue;
                }
                Place::Inside(c)
            } else {
                let s = *supports.choose(rng).unwrap_or(&0);
                if w.occupant(s).is_some() {
                    continue;
                }
                Place::On(s)
            };
            break p;
        };
        w.put(i, place, rng);
    }
    // Some fixtures start open or on, so that closing and turning off happen too.
    for i in 0..n {
        if rng.random_bool(0.15) {
            let look = w.entities[i].look;
            let verb = match look {
                Look::Handle => "pull",
                Look::Door => "open",
                Look::Switch => "press",
                Look::Dial => "turn",
                Look::Lever => "lift",
                _ => continue,
            };
            w.apply(verb, i, None, rng);
        }
    }
    w
}
