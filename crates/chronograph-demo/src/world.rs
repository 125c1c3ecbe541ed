//! The interaction generator of the demo benchmark: households of fixtures with affordance parts
//! and movable things, and episodes of actions on them that change the graph consistently.
//!
//! A household is a fixed layout (which drawers, cabinets and appliances it has, where they are
//! in the camera's view). An episode starts from a random arrangement of that household and runs
//! recipes ("take the cup out of the top drawer", "turn on the front burner") whose actions the
//! simulator applies one by one: states flip, a pulled drawer comes towards the camera with its
//! contents, things in a closed container are out of sight until it opens, picked things leave
//! their support and placed ones gain a new one. Every state of the episode becomes a graph
//! state G_k with 3D centres `[u, v, z]` in one fixed camera (docs/data.md § A benchmark bundle).

use chronograph_core::domain::{Action, Domain, Edge, Horizon, Node, NodeKind, State, Trace};
use rand::RngExt;
use rand::rngs::ChaCha8Rng;
use rand::seq::{IndexedRandom, SliceRandom};

/// What an entity is, which decides how it is drawn, how it is operated and how big it is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Look {
    Drawer,
    Cabinet,
    Fridge,
    Microwave,
    Oven,
    Burner,
    Lamp,
    Faucet,
    Kettle,
    Thing,
    Surface,
    Handle,
    Door,
    Button,
    Knob,
    Dial,
    Switch,
    Lever,
    Lid,
}

impl Look {
    /// Half extents in metres (x right, y down, z forward) of an entity of this look.
    pub fn half_extents(self) -> [f64; 3] {
        match self {
            Look::Drawer => [0.25, 0.08, 0.25],
            Look::Cabinet => [0.22, 0.25, 0.2],
            Look::Fridge => [0.35, 0.8, 0.35],
            Look::Microwave => [0.25, 0.15, 0.2],
            Look::Oven => [0.3, 0.25, 0.3],
            Look::Burner => [0.1, 0.02, 0.1],
            Look::Lamp => [0.1, 0.2, 0.1],
            Look::Faucet => [0.04, 0.12, 0.08],
            Look::Kettle => [0.1, 0.12, 0.1],
            Look::Thing => [0.05, 0.05, 0.05],
            Look::Surface => [0.9, 0.03, 0.3],
            Look::Handle => [0.08, 0.015, 0.02],
            Look::Door => [0.2, 0.25, 0.02],
            Look::Button => [0.02, 0.02, 0.01],
            Look::Knob | Look::Dial => [0.025, 0.025, 0.02],
            Look::Switch => [0.02, 0.03, 0.01],
            Look::Lever => [0.05, 0.015, 0.03],
            Look::Lid => [0.06, 0.02, 0.06],
        }
    }

    /// The look of a node, read from its name alone (so that a reference trace is enough to
    /// rebuild a grounding target).
    pub fn of_name(name: &str) -> Look {
        let last = name.rsplit(' ').next().unwrap_or(name);
        match last {
            "drawer" => Look::Drawer,
            "cabinet" => Look::Cabinet,
            "fridge" => Look::Fridge,
            "microwave" => Look::Microwave,
            "oven" => Look::Oven,
            "burner" => Look::Burner,
            "lamp" => Look::Lamp,
            "faucet" => Look::Faucet,
            "kettle" => Look::Kettle,
            "counter" | "table" | "shelf" => Look::Surface,
            "handle" => Look::Handle,
            "door" => Look::Door,
            "button" => Look::Button,
            "knob" => Look::Knob,
            "dial" => Look::Dial,
            "switch" => Look::Switch,
            "lever" => Look::Lever,
            "lid" => Look::Lid,
            _ => Look::Thing,
        }
    }

    /// The verbs that operate an entity of this look (the first one does, the second undoes).
    pub fn verbs(self, domain: Domain) -> &'static [&'static str] {
        match self {
            Look::Handle => &["pull", "push"],
            Look::Door | Look::Lid => &["open", "close"],
            Look::Button | Look::Switch => &["press"],
            Look::Knob | Look::Dial => &["turn"],
            Look::Lever => &["lift", "push down"],
            Look::Kettle | Look::Thing => match domain {
                Domain::Human => &["pick up", "place"],
                Domain::Robot => &["grasp", "place"],
            },
            _ => &[],
        }
    }
}

/// Every verb the demo uses.
pub const VERBS: &[&str] = &[
    "pull",
    "push",
    "open",
    "close",
    "press",
    "turn",
    "lift",
    "push down",
    "pick up",
    "grasp",
    "place",
];

/// Parts the vocabulary knows, including ones a household may lack (distractors).
pub const PART_VOCAB: &[&str] = &[
    "top drawer handle",
    "middle drawer handle",
    "bottom drawer handle",
    "left cabinet door",
    "right cabinet door",
    "fridge door",
    "microwave door",
    "microwave button",
    "oven door",
    "oven knob",
    "front burner dial",
    "back burner dial",
    "lamp switch",
    "faucet lever",
    "kettle lid",
];

/// Objects the vocabulary knows.
pub const OBJECT_VOCAB: &[&str] = &[
    "top drawer",
    "middle drawer",
    "bottom drawer",
    "left cabinet",
    "right cabinet",
    "fridge",
    "microwave",
    "oven",
    "front burner",
    "back burner",
    "desk lamp",
    "faucet",
    "kettle",
    "counter",
    "table",
    "shelf",
    "cup",
    "mug",
    "bowl",
    "plate",
    "toy car",
    "water bottle",
    "spoon",
    "jar",
    "sponge",
    "apple",
];

/// Semantic states the vocabulary knows (location states are built from holder names).
pub const STATE_VOCAB: &[&str] = &[
    "open",
    "closed",
    "off",
    "on",
    "running",
    "heating",
    "pushed in",
    "pulled out",
    "down",
    "up",
    "released",
    "held",
    "static",
];

const THINGS: &[&str] = &[
    "cup",
    "mug",
    "bowl",
    "plate",
    "toy car",
    "water bottle",
    "spoon",
    "jar",
    "sponge",
    "apple",
];

/// Where a movable thing is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Place {
    Inside(usize),
    On(usize),
    Held,
}

/// One object or part of a household.
#[derive(Clone, Debug)]
pub struct Entity {
    pub name: String,
    pub kind: NodeKind,
    pub look: Look,
    pub state: String,
    /// `[u, v, z]`: normalized image coordinates and depth in metres.
    pub center: [f64; 3],
    /// The object a part belongs to.
    pub owner: Option<usize>,
    /// Where a movable thing is.
    pub place: Option<Place>,
}

/// A fixed functional or spatial relation between two entities.
#[derive(Clone, Debug)]
pub struct Relation {
    pub source: usize,
    pub relation: &'static str,
    pub target: usize,
}

/// A household in one arrangement.
#[derive(Clone, Debug)]
pub struct World {
    pub domain: Domain,
    pub entities: Vec<Entity>,
    pub relations: Vec<Relation>,
}

/// A household's layout: a world in its initial arrangement, re-randomised per episode.
#[derive(Clone, Debug)]
pub struct Household {
    pub id: String,
    pub source: &'static str,
    pub domain: Domain,
    pub world: World,
}

/// One generated interaction: a goal, the actions that reach it and the graph states.
#[derive(Clone, Debug)]
pub struct Episode {
    pub goal: String,
    pub horizon: Horizon,
    pub trace: Trace,
    /// The look of every node name of the trace, for drawing.
    pub looks: Vec<(String, Look)>,
}

fn round3(x: f64) -> f64 {
    (x * 1000.0).round() / 1000.0
}

impl World {
    fn add(
        &mut self,
        name: &str,
        kind: NodeKind,
        look: Look,
        state: &str,
        center: [f64; 3],
        owner: Option<usize>,
    ) -> usize {
        self.entities.push(Entity {
            name: name.into(),
            kind,
            look,
            state: state.into(),
            center,
            owner,
            place: None,
        });
        self.entities.len() - 1
    }

    fn relate(&mut self, source: usize, relation: &'static str, target: usize) {
        self.relations.push(Relation {
            source,
            relation,
            target,
        });
    }

    pub fn find(&self, name: &str) -> Option<usize> {
        self.entities.iter().position(|e| e.name == name)
    }

    /// The parts of an object.
    pub fn parts(&self, object: usize) -> impl Iterator<Item = usize> + '_ {
        (0..self.entities.len()).filter(move |&i| self.entities[i].owner == Some(object))
    }

    fn part_of_look(&self, object: usize, look: Look) -> Option<usize> {
        self.parts(object).find(|&p| self.entities[p].look == look)
    }

    /// Whether a container's inside is reachable and in sight.
    pub fn is_open(&self, container: usize) -> bool {
        let e = &self.entities[container];
        match e.look {
            Look::Drawer | Look::Cabinet | Look::Fridge => e.state == "open",
            Look::Microwave | Look::Oven => self
                .part_of_look(container, Look::Door)
                .is_some_and(|d| self.entities[d].state == "open"),
            _ => true,
        }
    }

    pub fn is_container(&self, i: usize) -> bool {
        matches!(
            self.entities[i].look,
            Look::Drawer | Look::Cabinet | Look::Fridge | Look::Microwave | Look::Oven
        )
    }

    pub fn is_support(&self, i: usize) -> bool {
        matches!(self.entities[i].look, Look::Surface | Look::Burner)
    }

    pub fn is_movable(&self, i: usize) -> bool {
        matches!(self.entities[i].look, Look::Thing | Look::Kettle)
    }

    /// Whether an entity is in sight: things inside a closed container are not.
    pub fn visible(&self, i: usize) -> bool {
        let e = &self.entities[i];
        if let Some(owner) = e.owner {
            return self.visible(owner);
        }
        match e.place {
            Some(Place::Inside(c)) => self.is_open(c) && self.visible(c),
            Some(Place::On(s)) => self.visible(s),
            Some(Place::Held) | None => true,
        }
    }

    fn holder_name(&self, place: Place) -> String {
        match place {
            Place::Inside(c) => format!("inside {}", self.entities[c].name),
            Place::On(s) => format!("on {}", self.entities[s].name),
            Place::Held => "held".into(),
        }
    }

    /// Moves a thing to a place, with its parts, updating its state and centre.
    fn put(&mut self, thing: usize, place: Place, rng: &mut ChaCha8Rng) {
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
    fn place(&mut self, thing: usize, place: Option<Place>, rng: &mut ChaCha8Rng) -> bool {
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

    /// What is held, if anything.
    pub fn holding(&self) -> Option<usize> {
        (0..self.entities.len()).find(|&i| self.entities[i].place == Some(Place::Held))
    }

    /// What stands on a burner (a surface holds many things; a burner one).
    fn occupant(&self, support: usize) -> Option<usize> {
        if self.entities[support].look == Look::Surface {
            return None;
        }
        (0..self.entities.len()).find(|&i| self.entities[i].place == Some(Place::On(support)))
    }

    /// The graph state of the entities in `keep`, as they are now.
    pub fn snapshot(&self, keep: &[usize], index: u64) -> State {
        let shown: Vec<usize> = keep.iter().copied().filter(|&i| self.visible(i)).collect();
        let nodes: Vec<Node> = shown
            .iter()
            .map(|&i| {
                let e = &self.entities[i];
                Node {
                    name: e.name.clone(),
                    kind: Some(e.kind),
                    state: e.state.clone(),
                    center: Some(e.center),
                }
            })
            .collect();
        let mut edges = Vec::new();
        let has = |i: usize| shown.contains(&i);
        for r in &self.relations {
            if has(r.source) && has(r.target) {
                edges.push(Edge {
                    source: self.entities[r.source].name.clone(),
                    relation: r.relation.into(),
                    target: self.entities[r.target].name.clone(),
                });
            }
        }
        for &i in &shown {
            match self.entities[i].place {
                Some(Place::Inside(c)) if has(c) => edges.push(Edge {
                    source: self.entities[i].name.clone(),
                    relation: "inside".into(),
                    target: self.entities[c].name.clone(),
                }),
                Some(Place::On(s)) if has(s) => edges.push(Edge {
                    source: self.entities[i].name.clone(),
                    relation: "on_top_of".into(),
                    target: self.entities[s].name.clone(),
                }),
                _ => {}
            }
        }
        // Things side by side on one surface, left to right.
        let mut on_surfaces: Vec<(usize, usize)> = shown
            .iter()
            .filter_map(|&i| match self.entities[i].place {
                Some(Place::On(s)) if self.entities[s].look == Look::Surface => Some((s, i)),
                _ => None,
            })
            .collect();
        on_surfaces.sort_by(|a, b| {
            (a.0, self.entities[a.1].center[0])
                .partial_cmp(&(b.0, self.entities[b.1].center[0]))
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        for pair in on_surfaces.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            if a.0 == b.0 && self.entities[b.1].center[0] - self.entities[a.1].center[0] > 0.05 {
                edges.push(Edge {
                    source: self.entities[a.1].name.clone(),
                    relation: "left_of".into(),
                    target: self.entities[b.1].name.clone(),
                });
            }
        }
        let description = shown
            .iter()
            .filter(|&&i| {
                self.entities[i].look != Look::Surface && self.entities[i].kind == NodeKind::Object
            })
            .map(|&i| format!("{} {}", self.entities[i].name, self.entities[i].state))
            .collect::<Vec<_>>()
            .join(", ");
        State {
            index,
            description: if description.is_empty() {
                "an empty counter".into()
            } else {
                description
            },
            nodes,
            edges,
        }
    }
}

/// A value drawn uniformly within `d` of `x`, to three decimals: where a fixture stands differs
/// from one household to the next.
fn jitter(rng: &mut ChaCha8Rng, x: f64, d: f64) -> f64 {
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
    fn add_part(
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

    /// A front burner on the counter and maybe a back one, each controlled by a dial.
    fn add_burners(&mut self, counter: usize, rng: &mut ChaCha8Rng) {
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
    fn add_lamp(&mut self, rng: &mut ChaCha8Rng) {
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
    fn add_faucet(&mut self, rng: &mut ChaCha8Rng) {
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

    /// Maybe a kettle with its lid, and two to four things, all on the counter for now
    /// (`arrange` re-draws their places per episode).
    fn add_movables(&mut self, counter: usize, rng: &mut ChaCha8Rng) {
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

/// One planned step: an action and, for `place`, where.
#[derive(Clone, Copy, Debug)]
struct Step {
    verb: &'static str,
    target: usize,
    place: Option<Place>,
}

/// A recipe: a goal phrase and the steps that reach it from the current world.
struct Recipe {
    goal: String,
    steps: Vec<Step>,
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
fn recipes(w: &World, rng: &mut ChaCha8Rng) -> Vec<Recipe> {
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
fn step_bounds(horizon: Horizon) -> (usize, usize) {
    match horizon {
        Horizon::Atomic => (1, 1),
        Horizon::Short => (2, 4),
        Horizon::Long => (5, 9),
    }
}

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
