//! The parameters of `chronograph-v1` (every "(param)" of metrics.md), as the `[metrics]`
//! section of `config.toml` holds them, with the spec's defaults and their validation.

use serde::{Deserialize, Serialize};

/// Weights of the graph components in the `graph` total (docs/metrics.md § The graph reward).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GraphWeights {
    pub node_f1: f64,
    pub edge_f1: f64,
    pub node_state: f64,
    pub state_count: f64,
    pub transitions: f64,
    pub actions: f64,
    pub center: f64,
    pub motion: f64,
    pub evidence: f64,
}

impl Default for GraphWeights {
    fn default() -> Self {
        GraphWeights {
            node_f1: 1.0,
            edge_f1: 1.0,
            node_state: 1.0,
            state_count: 1.0,
            transitions: 1.0,
            actions: 1.0,
            center: 1.0,
            motion: 1.0,
            evidence: 0.0,
        }
    }
}

impl GraphWeights {
    /// The weights in `domain::COMPONENT_NAMES` order.
    pub fn values(&self) -> [f64; 9] {
        let GraphWeights {
            node_f1,
            edge_f1,
            node_state,
            state_count,
            transitions,
            actions,
            center,
            motion,
            evidence,
        } = *self;
        [
            node_f1,
            edge_f1,
            node_state,
            state_count,
            transitions,
            actions,
            center,
            motion,
            evidence,
        ]
    }
}

/// The reward's term weights (docs/metrics.md § The reward): l_fmt, l_graph, l_mc, l_gnd.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardWeights {
    pub format: f64,
    pub graph: f64,
    pub mc: f64,
    pub grounding: f64,
}

impl Default for RewardWeights {
    fn default() -> Self {
        RewardWeights {
            format: 0.1,
            graph: 0.4,
            mc: 0.5,
            grounding: 0.5,
        }
    }
}

/// The largest reward weight: only the ratios matter, and four of these sum finitely.
pub const MAX_REWARD_WEIGHT: f64 = 1e6;

impl RewardWeights {
    /// Every weight must be finite and not negative.
    pub fn validate(&self) -> Result<(), String> {
        let RewardWeights {
            format,
            graph,
            mc,
            grounding,
        } = *self;
        for (name, v) in [
            ("format", format),
            ("graph", graph),
            ("mc", mc),
            ("grounding", grounding),
        ] {
            // Bounded so that their sum, and so every reward, stays finite (1e308 each made
            // the normalizing sum infinite and the reward NaN).
            if !v.is_finite() || !(0.0..=MAX_REWARD_WEIGHT).contains(&v) {
                return Err(format!(
                    "reward weight `{name}` must be a number from 0 to {MAX_REWARD_WEIGHT:e}, not {v}"
                ));
            }
        }
        Ok(())
    }
}

/// The bounds on a predicted trace (docs/metrics.md § Bounds on a predicted trace). A trace
/// over any of them is unreadable, as a trace that is not JSON is: the wrapper check fails, so
/// its format and graph scores are 0 and it costs no matching work. Counts are of the trace as
/// written (before duplicate names and edges are dropped); text lengths are in bytes of UTF-8.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TraceLimits {
    /// States in the trace.
    pub states: usize,
    /// Actions in the trace.
    pub actions: usize,
    /// Nodes in one state, and in all states together.
    pub nodes_per_state: usize,
    pub nodes: usize,
    /// Edges in one state, and in all states together.
    pub edges_per_state: usize,
    pub edges: usize,
    /// Bytes of any one text: a description, a node's name or state, an edge's source,
    /// relation or target, an action's verb or target.
    pub text_bytes: usize,
}

impl Default for TraceLimits {
    fn default() -> Self {
        TraceLimits {
            states: 64,
            actions: 64,
            nodes_per_state: 256,
            nodes: 2048,
            edges_per_state: 1024,
            edges: 8192,
            text_bytes: 1024,
        }
    }
}

impl TraceLimits {
    fn is_default(&self) -> bool {
        *self == TraceLimits::default()
    }

    /// Whether `trace` is within every bound.
    pub fn admits(&self, trace: &crate::metrics::completion::PredTrace<'_>) -> bool {
        let TraceLimits {
            states,
            actions,
            nodes_per_state,
            nodes,
            edges_per_state,
            edges,
            text_bytes,
        } = *self;
        let short = |t: &str| t.len() <= text_bytes;
        if trace.states.len() > states || trace.actions.len() > actions {
            return false;
        }
        let (mut all_nodes, mut all_edges) = (0usize, 0usize);
        for s in &trace.states {
            all_nodes += s.nodes.len();
            all_edges += s.edges.len();
            if s.nodes.len() > nodes_per_state
                || s.edges.len() > edges_per_state
                || all_nodes > nodes
                || all_edges > edges
                || !short(&s.description)
                || !s.nodes.iter().all(|n| short(&n.name) && short(&n.state))
                || !s
                    .edges
                    .iter()
                    .all(|e| short(&e.source) && short(&e.relation) && short(&e.target))
            {
                return false;
            }
        }
        trace
            .actions
            .iter()
            .all(|a| short(&a.verb) && short(&a.target))
    }

    fn validate(&self) -> Result<(), String> {
        let TraceLimits {
            states,
            actions,
            nodes_per_state,
            nodes,
            edges_per_state,
            edges,
            text_bytes,
        } = *self;
        for (name, v) in [
            ("states", states),
            ("actions", actions),
            ("nodes_per_state", nodes_per_state),
            ("nodes", nodes),
            ("edges_per_state", edges_per_state),
            ("edges", edges),
            ("text_bytes", text_bytes),
        ] {
            if v == 0 {
                return Err(format!("metrics.trace_limits.{name} must be at least 1"));
            }
        }
        Ok(())
    }
}

/// Every scoring parameter of `chronograph-v1`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MetricParams {
    /// Least `text_sim` of two node names for `match` to pair them.
    pub name_match: f64,
    /// Weight of the description in state similarity.
    pub eta: f64,
    /// Needleman–Wunsch gap score (<= 0).
    pub gap: f64,
    /// Grounding decay per unit of normalized distance (2D).
    pub alpha_2d: f64,
    /// Grounding decay per metre (3D).
    pub alpha_3d: f64,
    /// Centre reward's image-plane spread (normalized units).
    pub sigma_uv: f64,
    /// Centre reward's depth spread (metres).
    pub sigma_z: f64,
    /// Reference motions shorter than this are not scored.
    pub motion_min: f64,
    pub graph_weights: GraphWeights,
    pub reward: RewardWeights,
    /// Bounds on a predicted trace. Part of the fingerprint only when they differ from the
    /// defaults, so that the default fingerprint of `chronograph-v1` stays what it was.
    #[serde(skip_serializing_if = "TraceLimits::is_default")]
    pub trace_limits: TraceLimits,
}

impl Default for MetricParams {
    fn default() -> Self {
        MetricParams {
            name_match: 0.5,
            eta: 0.5,
            gap: 0.0,
            alpha_2d: 8.0,
            alpha_3d: 5.0,
            sigma_uv: 0.1,
            sigma_z: 0.25,
            motion_min: 0.02,
            graph_weights: GraphWeights::default(),
            reward: RewardWeights::default(),
            trace_limits: TraceLimits::default(),
        }
    }
}

impl MetricParams {
    /// Refuses values for which the spec's formulas are undefined.
    pub fn validate(&self) -> Result<(), String> {
        let check = |name: &str, v: f64, ok: bool, want: &str| {
            if v.is_finite() && ok {
                Ok(())
            } else {
                Err(format!("metrics.{name} must be {want}, not {v}"))
            }
        };
        check(
            "name_match",
            self.name_match,
            self.name_match > 0.0 && self.name_match <= 1.0,
            "in (0, 1]",
        )?;
        check(
            "eta",
            self.eta,
            (0.0..=1.0).contains(&self.eta),
            "in [0, 1]",
        )?;
        check("gap", self.gap, self.gap <= 0.0, "<= 0")?;
        check("alpha_2d", self.alpha_2d, self.alpha_2d > 0.0, "> 0")?;
        check("alpha_3d", self.alpha_3d, self.alpha_3d > 0.0, "> 0")?;
        check("sigma_uv", self.sigma_uv, self.sigma_uv > 0.0, "> 0")?;
        check("sigma_z", self.sigma_z, self.sigma_z > 0.0, "> 0")?;
        check(
            "motion_min",
            self.motion_min,
            self.motion_min >= 0.0,
            ">= 0",
        )?;
        for (name, w) in crate::domain::COMPONENT_NAMES
            .iter()
            .zip(self.graph_weights.values())
        {
            check(&format!("graph_weights.{name}"), w, w >= 0.0, ">= 0")?;
        }
        let core = &self.graph_weights;
        if core.node_f1 + core.edge_f1 + core.node_state + core.state_count == 0.0 {
            return Err(
                "metrics.graph_weights: node_f1, edge_f1, node_state and state_count (the components \
                 every reference has) cannot all be 0"
                    .into(),
            );
        }
        self.trace_limits.validate()?;
        self.reward.validate().map_err(|e| format!("metrics.{e}"))
    }
}
