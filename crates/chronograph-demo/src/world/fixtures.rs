//! The household builder: which fixtures a household has (surfaces, drawers, cabinets, fridge,
//! microwave, oven) and where they stand in the camera's view.

use super::{Household, Look, World, round3};
use chronograph_core::domain::{Domain, NodeKind};
use rand::RngExt;
use rand::rngs::ChaCha8Rng;
use rand::seq::SliceRandom;

/// A value drawn uniformly within `d` of `x`, to three decimals: where a fixture stands differs
/// from one household to the next.
pub(super) fn jitter(rng: &mut ChaCha8Rng, x: f64, d: f64) -> f64 {
    round3(x + rng.random_range(-d..d))
}

/// Builds a household: which fixtures it has and where, and its movable things.
///
/// Each fixture's presence and position are drawn in one fixed order (the benchmark's bytes
/// are pinned by a digest), so the steps below must keep their order and their draws.
pub fn household(id: String, domain: Domain, rng: &mut ChaCha8Rng) -> Household {
    let mut w = World {
        domain,
        entities: Vec::new(),
        relations: Vec::new(),
    };
    let counter = w.add_surfaces(rng);
    w.add_drawers(rng);
    w.add_cabinets(rng);
    if rng.random_bool(0.5) {
        w.add_fridge(rng);
    }
    if rng.random_bool(0.6) {
        w.add_microwave(counter, rng);
    }
    if rng.random_bool(0.5) {
        w.add_oven(rng);
    }
    if rng.random_bool(0.6) {
        w.add_burners(counter, rng);
    }
    if rng.random_bool(0.5) {
        w.add_lamp(rng);
    }
    if rng.random_bool(0.5) {
        w.add_faucet(rng);
    }
    w.add_movables(counter, rng);
    let source = match domain {
        Domain::Human => "demo-ego",
        Domain::Robot => "demo-sim",
    };
    Household {
        id,
        source,
        domain,
        world: w,
    }
}
/// The household builder's steps, one per kind of fixture.
impl World {
    /// Adds a part of `owner` that is `part_of` it and stands in `role` to it.
    pub(super) fn add_part(
        &mut self,
        name: &str,
        look: Look,
        state: &str,
        center: [f64; 3],
        owner: usize,
        role: &'static str,
    ) -> usize {
        let part = self.add(name, NodeKind::Part, look, state, center, Some(owner));
        self.relate(part, "part_of", owner);
        self.relate(part, role, owner);
        part
    }

    /// The counter, and maybe a table and a shelf; returns the counter.
    fn add_surfaces(&mut self, rng: &mut ChaCha8Rng) -> usize {
        let counter = self.add(
            "counter",
            NodeKind::Object,
            Look::Surface,
            "static",
            [0.5, jitter(rng, 0.62, 0.02), jitter(rng, 1.7, 0.15)],
            None,
        );
        if rng.random_bool(0.5) {
            self.add(
                "table",
                NodeKind::Object,
                Look::Surface,
                "static",
                [jitter(rng, 0.5, 0.1), 0.86, jitter(rng, 1.1, 0.1)],
                None,
            );
        }
        if rng.random_bool(0.3) {
            self.add(
                "shelf",
                NodeKind::Object,
                Look::Surface,
                "static",
                [jitter(rng, 0.5, 0.1), 0.2, jitter(rng, 2.3, 0.1)],
                None,
            );
        }
        counter
    }

    /// A stack of one to three drawers under the counter, each with its handle.
    fn add_drawers(&mut self, rng: &mut ChaCha8Rng) {
        let du = jitter(rng, 0.2, 0.06);
        let dz = jitter(rng, 1.6, 0.15);
        let rows = [("top", 0.68), ("middle", 0.76), ("bottom", 0.84)];
        let n_drawers = rng.random_range(1..=3);
        let mut chosen: Vec<usize> = (0..3).collect();
        chosen.shuffle(rng);
        chosen.truncate(n_drawers);
        chosen.sort_unstable();
        for r in chosen {
            let (pos, v) = rows[r];
            let d = self.add(
                &format!("{pos} drawer"),
                NodeKind::Object,
                Look::Drawer,
                "closed",
                [du, v, dz],
                None,
            );
            self.add_part(
                &format!("{pos} drawer handle"),
                Look::Handle,
                "pushed in",
                [du, round3(v - 0.02), round3(dz - 0.26)],
                d,
                "opens_or_closes",
            );
        }
    }

    /// A wall cabinet on either side, each maybe, with its door.
    fn add_cabinets(&mut self, rng: &mut ChaCha8Rng) {
        for (side, u) in [("left", 0.18), ("right", 0.82)] {
            if rng.random_bool(0.45) {
                let c = self.add(
                    &format!("{side} cabinet"),
                    NodeKind::Object,
                    Look::Cabinet,
                    "closed",
                    [
                        jitter(rng, u, 0.04),
                        jitter(rng, 0.24, 0.03),
                        jitter(rng, 2.0, 0.15),
                    ],
                    None,
                );
                let cc = self.entities[c].center;
                self.add_part(
                    &format!("{side} cabinet door"),
                    Look::Door,
                    "closed",
                    [cc[0], cc[1], round3(cc[2] - 0.2)],
                    c,
                    "opens_or_closes",
                );
            }
        }
    }

    fn add_fridge(&mut self, rng: &mut ChaCha8Rng) {
        let f = self.add(
            "fridge",
            NodeKind::Object,
            Look::Fridge,
            "closed",
            [jitter(rng, 0.9, 0.03), 0.45, jitter(rng, 2.3, 0.15)],
            None,
        );
        let fc = self.entities[f].center;
        self.add_part(
            "fridge door",
            Look::Door,
            "closed",
            [fc[0], fc[1], round3(fc[2] - 0.36)],
            f,
            "opens_or_closes",
        );
    }

    /// A microwave on the counter, with its door and start button.
    fn add_microwave(&mut self, counter: usize, rng: &mut ChaCha8Rng) {
        let m = self.add(
            "microwave",
            NodeKind::Object,
            Look::Microwave,
            "off",
            [jitter(rng, 0.68, 0.04), 0.5, jitter(rng, 1.9, 0.1)],
            None,
        );
        let mc = self.entities[m].center;
        self.add_part(
            "microwave door",
            Look::Door,
            "closed",
            [round3(mc[0] - 0.02), mc[1], round3(mc[2] - 0.2)],
            m,
            "opens_or_closes",
        );
        self.add_part(
            "microwave button",
            Look::Button,
            "released",
            [
                round3(mc[0] + 0.08),
                round3(mc[1] + 0.03),
                round3(mc[2] - 0.21),
            ],
            m,
            "activates",
        );
        self.relate(m, "on_top_of", counter);
    }

    /// An oven under the counter, with its door and knob.
    fn add_oven(&mut self, rng: &mut ChaCha8Rng) {
        let o = self.add(
            "oven",
            NodeKind::Object,
            Look::Oven,
            "off",
            [jitter(rng, 0.47, 0.04), 0.82, jitter(rng, 1.6, 0.1)],
            None,
        );
        let oc = self.entities[o].center;
        self.add_part(
            "oven door",
            Look::Door,
            "closed",
            [oc[0], round3(oc[1] + 0.02), round3(oc[2] - 0.3)],
            o,
            "opens_or_closes",
        );
        self.add_part(
            "oven knob",
            Look::Knob,
            "off",
            [
                round3(oc[0] + 0.1),
                round3(oc[1] - 0.1),
                round3(oc[2] - 0.31),
            ],
            o,
            "adjusts",
        );
    }
}
