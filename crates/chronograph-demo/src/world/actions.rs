//! What the simulator does when an action is applied: drawers slide, doors swing, controls flip
//! the devices they control, things are picked and placed, each with its parts and contents.

use super::{Look, Place, World, round3};
use rand::RngExt;
use rand::rngs::ChaCha8Rng;

impl World {
    /// Moves a thing to a place, with its parts, updating its state and centre.
    pub(super) fn put(&mut self, thing: usize, place: Place, rng: &mut ChaCha8Rng) {
        let old = self.entities[thing].center;
        let new = match place {
            Place::Inside(c) => {
                let cc = self.entities[c].center;
                [
                    cc[0] + rng.random_range(-0.04..0.04),
                    cc[1] + rng.random_range(-0.01..0.02),
                    cc[2] + 0.05,
                ]
            }
            Place::On(s) => {
                let sc = self.entities[s].center;
                let spread = if self.entities[s].look == Look::Surface {
                    0.3
                } else {
                    0.01
                };
                [
                    (sc[0] + rng.random_range(-spread..spread)).clamp(0.05, 0.95),
                    sc[1] - 0.06,
                    sc[2] + rng.random_range(-0.05..0.05),
                ]
            }
            Place::Held => [
                0.5 + rng.random_range(-0.1..0.1),
                0.72 + rng.random_range(-0.03..0.03),
                0.6 + rng.random_range(-0.05..0.05),
            ],
        };
        let new = [round3(new[0]), round3(new[1]), round3(new[2])];
        let state = self.holder_name(place);
        let e = &mut self.entities[thing];
        e.place = Some(place);
        e.state = state;
        e.center = new;
        let delta = [new[0] - old[0], new[1] - old[1], new[2] - old[2]];
        let parts: Vec<usize> = self.parts(thing).collect();
        for p in parts {
            self.shift(p, delta);
        }
    }

    /// Moves an entity; it stays inside the frame.
    fn shift(&mut self, i: usize, delta: [f64; 3]) {
        let c = &mut self.entities[i].center;
        for k in 0..3 {
            c[k] = round3(c[k] + delta[k]);
        }
        c[0] = c[0].clamp(0.02, 0.98);
        c[1] = c[1].clamp(0.02, 0.98);
    }

    /// Moves an object, its parts and everything inside it.
    fn shift_with_contents(&mut self, object: usize, delta: [f64; 3]) {
        self.shift(object, delta);
        let moved: Vec<usize> = (0..self.entities.len())
            .filter(|&i| {
                self.entities[i].owner == Some(object)
                    || self.entities[i].place == Some(Place::Inside(object))
            })
            .collect();
        for i in moved {
            self.shift(i, delta);
            let parts: Vec<usize> = self.parts(i).collect();
            for p in parts {
                self.shift(p, delta);
            }
        }
    }

    /// Applies an action; returns false (and changes nothing) when it is not possible.
    pub fn apply(
        &mut self,
        verb: &str,
        target: usize,
        place: Option<Place>,
        rng: &mut ChaCha8Rng,
    ) -> bool {
        let look = self.entities[target].look;
        match (look, verb) {
            (Look::Handle, "pull") | (Look::Handle, "push") => self.slide_drawer(target, verb),
            (Look::Door, "open") | (Look::Door, "close") => self.swing_door(target, verb),
            (Look::Lid, "open") | (Look::Lid, "close") => self.lift_lid(target, verb),
            (Look::Button, "press") => self.press_button(target),
            (Look::Knob, "turn") | (Look::Dial, "turn") | (Look::Switch, "press") => {
                self.toggle_control(target)
            }
            (Look::Lever, "lift") | (Look::Lever, "push down") => self.move_lever(target, verb),
            (Look::Thing | Look::Kettle, "pick up" | "grasp") => self.pick(target, rng),
            (Look::Thing | Look::Kettle, "place") => self.place(target, place, rng),
            _ => false,
        }
    }

    /// A drawer handle pulled (the drawer opens, coming towards the camera with its contents)
    /// or pushed.
    fn slide_drawer(&mut self, handle: usize, verb: &str) -> bool {
        let Some(drawer) = self.entities[handle].owner else {
            return false;
        };
        let opening = verb == "pull";
        if (self.entities[drawer].state == "open") == opening {
            return false;
        }
        self.entities[drawer].state = if opening { "open" } else { "closed" }.into();
        self.entities[handle].state = if opening { "pulled out" } else { "pushed in" }.into();
        let dz = if opening { -0.3 } else { 0.3 };
        let dv = if opening { 0.04 } else { -0.04 };
        self.shift_with_contents(drawer, [0.0, dv, dz]);
        true
    }

    /// A door opened or closed; a cabinet's or fridge's state is its door's.
    fn swing_door(&mut self, door: usize, verb: &str) -> bool {
        let Some(object) = self.entities[door].owner else {
            return false;
        };
        let opening = verb == "open";
        if (self.entities[door].state == "open") == opening {
            return false;
        }
        self.entities[door].state = if opening { "open" } else { "closed" }.into();
        if matches!(self.entities[object].look, Look::Cabinet | Look::Fridge) {
            self.entities[object].state = if opening { "open" } else { "closed" }.into();
        }
        // The door swings out towards the camera, hinged on its outer side.
        let side = if self.entities[object].center[0] < 0.5 {
            -1.0
        } else {
            1.0
        };
        let s = if opening { 1.0 } else { -1.0 };
        self.shift(door, [s * side * 0.08, 0.0, -s * 0.15]);
        true
    }

    /// A lid opened (it rises a little) or closed.
    fn lift_lid(&mut self, lid: usize, verb: &str) -> bool {
        let opening = verb == "open";
        if (self.entities[lid].state == "open") == opening {
            return false;
        }
        self.entities[lid].state = if opening { "open" } else { "closed" }.into();
        let s = if opening { 1.0 } else { -1.0 };
        self.shift(lid, [0.0, -s * 0.04, 0.0]);
        true
    }

    /// A start button pressed: its appliance runs, if it is closed and not running yet.
    fn press_button(&mut self, button: usize) -> bool {
        let Some(m) = self.entities[button].owner else {
            return false;
        };
        if self.is_open(m) || self.entities[m].state == "running" {
            return false;
        }
        self.entities[m].state = "running".into();
        true
    }

    /// A knob, dial or switch flipped, and with it the device it controls.
    fn toggle_control(&mut self, control: usize) -> bool {
        let Some(device) = self
            .relations
            .iter()
            .find(|r| {
                r.source == control && matches!(r.relation, "controls" | "adjusts" | "powers")
            })
            .map(|r| r.target)
        else {
            return false;
        };
        let on = self.entities[control].state == "on";
        self.entities[control].state = if on { "off" } else { "on" }.into();
        self.entities[device].state = match (self.entities[device].look, on) {
            (Look::Oven, false) => "heating",
            (_, false) => "on",
            (_, true) => "off",
        }
        .into();
        true
    }

    /// A faucet lever lifted (the water runs) or pushed down.
    fn move_lever(&mut self, lever: usize, verb: &str) -> bool {
        let Some(faucet) = self.entities[lever].owner else {
            return false;
        };
        let lifting = verb == "lift";
        if (self.entities[lever].state == "up") == lifting {
            return false;
        }
        self.entities[lever].state = if lifting { "up" } else { "down" }.into();
        self.entities[faucet].state = if lifting { "running" } else { "off" }.into();
        self.shift(lever, [0.0, if lifting { -0.02 } else { 0.02 }, 0.0]);
        true
    }

    /// A thing in sight picked up, when the hand is free.
    fn pick(&mut self, thing: usize, rng: &mut ChaCha8Rng) -> bool {
        if self.entities[thing].place == Some(Place::Held)
            || !self.visible(thing)
            || self.holding().is_some()
        {
            return false;
        }
        self.put(thing, Place::Held, rng);
        true
    }

    /// A held thing placed into an open container or onto a free support.
    pub(super) fn place(
        &mut self,
        thing: usize,
        place: Option<Place>,
        rng: &mut ChaCha8Rng,
    ) -> bool {
        let Some(place) = place else { return false };
        if self.entities[thing].place != Some(Place::Held) {
            return false;
        }
        let ok = match place {
            Place::Inside(c) => self.is_container(c) && self.is_open(c),
            Place::On(s) => self.is_support(s) && self.occupant(s).is_none(),
            Place::Held => false,
        };
        if !ok {
            return false;
        }
        self.put(thing, place, rng);
        true
    }
}
