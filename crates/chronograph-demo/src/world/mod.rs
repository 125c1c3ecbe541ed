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

mod actions;
mod controls;
mod episode;
mod fixtures;
mod recipes;
mod things;
mod vocab;
use chronograph_core::domain::{Domain, Edge, Horizon, Node, NodeKind, State, Trace};
pub use episode::episode;
pub use fixtures::household;
pub use things::arrange;
pub use vocab::{OBJECT_VOCAB, PART_VOCAB, STATE_VOCAB, VERBS};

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

/// The household builder's steps, one per kind of fixture.
impl World {}
