//! The template question engine: graph annotations to VQA items, the data-engine step of
//! ChronoGraphBench. Every template reads one *view* — the reference trace an item carries
//! (G_0:t, G_0:T or G_t:T) and the position of "now" in it — and derives the question, every
//! option that is true under the graph, the distractor pools (graph first, then vocabulary) and
//! the evidence. Because a template sees only the reference trace, anyone can re-derive an item's
//! truth from the item alone; the property test in `tests/demo.rs` does exactly that.

mod grounding;
mod planning;
mod understand_actions;
mod understand_scene;
mod words;
use chronograph_core::domain::{Action, Category, Evidence, Setting, State, Target, Trace};
use grounding::{
    g_destination_2d, g_destination_3d, g_next_part_2d, g_next_part_3d, g_object_2d, g_object_3d,
};
use planning::{
    h_next_moving, h_part_for_change, p_after_next, p_final_step, p_goal_location, p_goal_state,
    p_next, p_next_changed, p_next_location, p_next_operation, p_next_part, p_next_state,
    p_remaining, s_operates, s_relation,
};
use understand_actions::{
    u_after, u_count, u_first, u_function, u_last, u_operation, u_part_used, u_performed,
};
use understand_scene::{
    u_appeared, u_direction, u_final_location, u_final_state, u_initial_state, u_moved, u_relation,
    u_start_location, u_which_changed,
};
pub use words::phrase;

/// What a template looks at: a reference trace and the state that is "now" in it.
#[derive(Clone, Copy, Debug)]
pub struct View<'a> {
    pub trace: &'a Trace,
    pub now: usize,
}

impl<'a> View<'a> {
    /// The view an item of `setting` has of its reference trace, with `frames` input frames
    /// (understanding: the clip is the trace, now is its end; history: now is the last frame;
    /// static: the trace starts now).
    pub fn of(trace: &'a Trace, setting: Setting, frames: usize) -> View<'a> {
        let now = match setting {
            Setting::Understanding => trace.states.len().saturating_sub(1),
            Setting::History => frames.saturating_sub(1),
            Setting::Static => 0,
        };
        View { trace, now }
    }

    fn states(&self) -> &'a [State] {
        &self.trace.states
    }

    fn cur(&self) -> &'a State {
        &self.trace.states[self.now]
    }

    fn first(&self) -> &'a State {
        &self.trace.states[0]
    }

    fn last(&self) -> &'a State {
        &self.trace.states[self.trace.states.len() - 1]
    }

    /// The next action and the state after it, when there is one.
    fn next(&self) -> Option<(&'a Action, &'a State)> {
        Some((
            self.trace.actions.get(self.now)?,
            self.trace.states.get(self.now + 1)?,
        ))
    }

    /// Every node name of the trace, first appearance first.
    fn names(&self) -> Vec<&'a str> {
        let mut out: Vec<&str> = Vec::new();
        for s in self.states() {
            for n in &s.nodes {
                if !out.contains(&n.name.as_str()) {
                    out.push(&n.name);
                }
            }
        }
        out
    }
}

/// A question a template asks of a view.
#[derive(Clone, Debug, PartialEq)]
pub struct Ask {
    /// What the question is about (a node, a pair, an action); with the template id and the
    /// view it identifies the question.
    pub subject: String,
    pub question: String,
    pub body: Body,
    pub evidence: Vec<Evidence>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Body {
    /// Multiple choice: every option that is true under the graph, and distractor pools in
    /// order of preference (the graph's own nodes first, then the vocabulary).
    Choice {
        truths: Vec<String>,
        pools: Vec<Vec<String>>,
    },
    Ground(Target),
}

/// One template of the engine.
pub struct Template {
    pub id: &'static str,
    pub setting: Setting,
    pub category: Category,
    pub ask: fn(&View) -> Vec<Ask>,
}

// ----------------------------------------------------------------------------- understanding

// ------------------------------------------------------------------------------ planning

// ----------------------------------------------------------------------------- grounding

// ----------------------------------------------------------------------------- catalogue

macro_rules! catalogue {
    ($($id:literal, $setting:ident, $category:ident, $f:ident;)+) => {
        &[$(Template {
            id: $id,
            setting: Setting::$setting,
            category: Category::$category,
            ask: $f,
        }),+]
    };
}

/// Every template, by (setting, category).
pub const TEMPLATES: &[Template] = catalogue! {
    "understanding.action.performed", Understanding, Action, u_performed;
    "understanding.action.first", Understanding, Action, u_first;
    "understanding.action.last", Understanding, Action, u_last;
    "understanding.action.after", Understanding, Action, u_after;
    "understanding.action.count", Understanding, Action, u_count;
    "understanding.affordance.part_used", Understanding, Affordance, u_part_used;
    "understanding.affordance.operation", Understanding, Affordance, u_operation;
    "understanding.affordance.function", Understanding, Affordance, u_function;
    "understanding.spatial.final_location", Understanding, Spatial, u_final_location;
    "understanding.spatial.start_location", Understanding, Spatial, u_start_location;
    "understanding.spatial.relation", Understanding, Spatial, u_relation;
    "understanding.spatial.moved", Understanding, Spatial, u_moved;
    "understanding.spatial.direction", Understanding, Spatial, u_direction;
    "understanding.state_change.final_state", Understanding, StateChange, u_final_state;
    "understanding.state_change.initial_state", Understanding, StateChange, u_initial_state;
    "understanding.state_change.which_changed", Understanding, StateChange, u_which_changed;
    "understanding.state_change.appeared", Understanding, StateChange, u_appeared;
    "history.action.next", History, Action, p_next;
    "history.action.after_next", History, Action, p_after_next;
    "history.action.remaining", History, Action, p_remaining;
    "history.action.final_step", History, Action, p_final_step;
    "history.affordance.next_part", History, Affordance, p_next_part;
    "history.affordance.next_operation", History, Affordance, p_next_operation;
    "history.affordance.part_for_change", History, Affordance, h_part_for_change;
    "history.spatial.next_location", History, Spatial, p_next_location;
    "history.spatial.goal_location", History, Spatial, p_goal_location;
    "history.spatial.next_moving", History, Spatial, h_next_moving;
    "history.state_change.next_state", History, StateChange, p_next_state;
    "history.state_change.goal_state", History, StateChange, p_goal_state;
    "history.state_change.next_changed", History, StateChange, p_next_changed;
    "static.action.next", Static, Action, p_next;
    "static.action.after_next", Static, Action, p_after_next;
    "static.action.remaining", Static, Action, p_remaining;
    "static.action.final_step", Static, Action, p_final_step;
    "static.affordance.next_part", Static, Affordance, p_next_part;
    "static.affordance.next_operation", Static, Affordance, p_next_operation;
    "static.affordance.operates", Static, Affordance, s_operates;
    "static.spatial.relation", Static, Spatial, s_relation;
    "static.spatial.next_location", Static, Spatial, p_next_location;
    "static.spatial.goal_location", Static, Spatial, p_goal_location;
    "static.state_change.next_state", Static, StateChange, p_next_state;
    "static.state_change.goal_state", Static, StateChange, p_goal_state;
    "static.state_change.next_changed", Static, StateChange, p_next_changed;
    "static.grounding.next_part_2d", Static, Grounding, g_next_part_2d;
    "static.grounding.next_part_3d", Static, Grounding, g_next_part_3d;
    "static.grounding.object_2d", Static, Grounding, g_object_2d;
    "static.grounding.object_3d", Static, Grounding, g_object_3d;
    "static.grounding.destination_2d", Static, Grounding, g_destination_2d;
    "static.grounding.destination_3d", Static, Grounding, g_destination_3d;
};

/// A template by id.
pub fn template(id: &str) -> Option<&'static Template> {
    TEMPLATES.iter().find(|t| t.id == id)
}

/// Every option a template counts as true, including the blocked near-ties (marked `~`), by
/// their choice keys: an option whose key is here may never be a distractor.
pub fn blocked_keys(truths: &[String]) -> Vec<String> {
    truths
        .iter()
        .map(|t| chronograph_core::metrics::text::choice_key(t.strip_prefix('~').unwrap_or(t)))
        .collect()
}

/// The options that may be the answer (the clear truths).
pub fn answerable(truths: &[String]) -> Vec<&String> {
    truths.iter().filter(|t| !t.starts_with('~')).collect()
}
