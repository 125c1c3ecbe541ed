//! Challenge phases (docs/server.md § Phases): the windows in which a version's eval split takes
//! submissions, their own quotas, and which part of the eval split a published figure may
//! depend on while one runs. The eval items are split, per Table 1 cell, into a public part
//! and a private part by a key only the deployment holds; while a phase that scores the public
//! part runs, every figure about an eval submission is over the public part alone, and the
//! private part's figures are published for everyone at once when it closes, as the phase's
//! final ranking of each team's selected final submissions. A version without phases is a
//! standing benchmark: every eval figure is over every item, as before phases existed.

mod private;
mod ranking;
mod spec;
mod state;

pub use ranking::{FinalRanking, FinalRow};
pub use spec::PhaseSpec;

use crate::store::{Part, Phase};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The private part's share of each cell when a phase names none.
pub const DEFAULT_PRIVATE_FRACTION: f64 = 0.5;
/// The final submissions a team may select in a phase when it names no number.
pub const DEFAULT_FINALS: u32 = 2;

/// Where a phase is in its life.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum PhaseState {
    Upcoming,
    Open,
    Closed,
}

/// A phase as anyone may see it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct PhaseView {
    pub benchmark: String,
    pub version: String,
    pub name: String,
    pub opens_at: String,
    /// Absent: never closes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub closes_at: Option<String>,
    pub state: PhaseState,
    /// Which part of the eval split its figures are over while it runs.
    pub part: Part,
    pub private_fraction: f64,
    pub board_shown: bool,
    /// Its quotas per team, per UTC day and in all.
    pub eval_per_day: u32,
    pub eval_total: u32,
    /// The Ladder's step, in points; absent: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ladder_step: Option<f64>,
    pub finals: u32,
    /// Whether its private part's figures are published: a `public` phase that has closed.
    pub revealed: bool,
}

/// By item position, whether an eval item is in the private part.
pub(super) type PrivateMask = Arc<Vec<bool>>;

/// What the eval figures of a version are over now.
#[derive(Clone, Debug, Default)]
pub(super) struct EvalView {
    /// The running phase, if any.
    pub phase: Option<Phase>,
    /// While a phase that scores the public part runs: by item position, whether the item is
    /// in the private part (left out of every published figure).
    pub private: Option<Arc<Vec<bool>>>,
}

impl EvalView {
    /// Whether an item position may be in a published figure now.
    pub fn shows(&self, pos: usize) -> bool {
        self.private
            .as_ref()
            .is_none_or(|p| !p.get(pos).copied().unwrap_or(false))
    }

    /// What tells two views apart for the board caches.
    pub fn key(&self) -> (Option<i64>, bool, bool) {
        match &self.phase {
            None => (None, true, false),
            Some(p) => (
                Some(p.pk),
                p.board_shown,
                self.private.is_some() || p.ladder_step.is_some(),
            ),
        }
    }

    /// The running phase's Ladder step, if it has one.
    pub fn ladder(&self) -> Option<(i64, f64)> {
        self.phase
            .as_ref()
            .and_then(|p| p.ladder_step.map(|s| (p.pk, s)))
    }

    /// Whether team rows are left off the eval board while the phase runs.
    pub fn board_hidden(&self) -> bool {
        self.phase.as_ref().is_some_and(|p| !p.board_shown)
    }
}

/// A phase of `teams/me`: the phase, the team's quota in it and how many finals it selected.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct TeamPhase {
    pub phase: PhaseView,
    pub quota: super::SplitQuota,
    pub finals_selected: u64,
}

/// A change to a phase by an operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PhaseChange {
    /// Closes it now: its reveal.
    CloseNow,
    /// Removes it (only while it holds no submission).
    Remove,
}
