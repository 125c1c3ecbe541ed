//! The household builder's controlled devices: burners and their dials, a lamp and its switch,
//! a faucet and its lever.

use super::fixtures::jitter;
use super::{Look, World, round3};
use chronograph_core::domain::NodeKind;
use rand::RngExt;
use rand::rngs::ChaCha8Rng;

/// The household builder's steps for devices worked by a control.
impl World {
    /// A front burner on the counter and maybe a back one, each controlled by a dial.
    pub(super) fn add_burners(&mut self, counter: usize, rng: &mut ChaCha8Rng) {
        let bu = jitter(rng, 0.45, 0.05);
        for (pos, dz, du) in [("front", -0.15, 0.0), ("back", 0.15, 0.04)] {
            if pos == "back" && rng.random_bool(0.5) {
                continue;
            }
            let cz = self.entities[counter].center;
            let b = self.add(
                &format!("{pos} burner"),
                NodeKind::Object,
                Look::Burner,
                "off",
                [round3(bu + du), round3(cz[1] - 0.02), round3(cz[2] + dz)],
                None,
            );
            let bc = self.entities[b].center;
            let dial = self.add(
                &format!("{pos} burner dial"),
                NodeKind::Part,
                Look::Dial,
                "off",
                [
                    round3(bc[0] + 0.02 + du),
                    round3(cz[1] + 0.05),
                    round3(cz[2] - 0.32),
                ],
                None,
            );
            self.relate(dial, "controls", b);
            self.relate(b, "on_top_of", counter);
        }
    }

    /// A desk lamp and the switch that powers it.
    pub(super) fn add_lamp(&mut self, rng: &mut ChaCha8Rng) {
        let l = self.add(
            "desk lamp",
            NodeKind::Object,
            Look::Lamp,
            "off",
            [jitter(rng, 0.1, 0.04), 0.42, jitter(rng, 2.0, 0.2)],
            None,
        );
        let lc = self.entities[l].center;
        let s = self.add(
            "lamp switch",
            NodeKind::Part,
            Look::Switch,
            "off",
            [
                round3(lc[0] + 0.05),
                round3(lc[1] + 0.12),
                round3(lc[2] - 0.05),
            ],
            None,
        );
        self.relate(s, "powers", l);
    }

    /// A faucet and its lever.
    pub(super) fn add_faucet(&mut self, rng: &mut ChaCha8Rng) {
        let f = self.add(
            "faucet",
            NodeKind::Object,
            Look::Faucet,
            "off",
            [jitter(rng, 0.32, 0.04), 0.5, jitter(rng, 1.95, 0.1)],
            None,
        );
        let fc = self.entities[f].center;
        self.add_part(
            "faucet lever",
            Look::Lever,
            "down",
            [
                round3(fc[0] + 0.04),
                round3(fc[1] - 0.04),
                round3(fc[2] + 0.02),
            ],
            f,
            "adjusts",
        );
    }
}
