//! Run filters: a leaderboard narrowed to the submissions made under given run conditions (the
//! prompt style, frames protocol, reasoning effort or base model of their model info), the
//! baselines kept as reference points and the rows ranked again among themselves.

use super::{BoardRow, Leaderboard, rank_rows};

/// Run conditions a leaderboard may be narrowed to, matched exactly against the submissions'
/// model info (docs/server.md § Leaderboards). Baselines are kept: they are the reference
/// points of every view.
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash)]
pub struct RunFilter {
    pub prompt_style: Option<String>,
    pub frames_protocol: Option<String>,
    pub reasoning_effort: Option<String>,
    pub base_model: Option<String>,
}

impl RunFilter {
    pub fn is_empty(&self) -> bool {
        *self == RunFilter::default()
    }

    fn keeps(&self, row: &BoardRow) -> bool {
        let RunFilter {
            prompt_style,
            frames_protocol,
            reasoning_effort,
            base_model,
        } = self;
        let m = &row.model;
        let matches = |want: &Option<String>, have: &Option<String>| {
            want.as_ref().is_none_or(|w| have.as_ref() == Some(w))
        };
        row.baseline
            || (matches(prompt_style, &m.prompt_style)
                && matches(frames_protocol, &m.frames_protocol)
                && matches(reasoning_effort, &m.reasoning_effort)
                && matches(base_model, &m.base_model))
    }
}

impl Leaderboard {
    /// The rows a run filter keeps, ranked again among themselves (ties share a rank).
    pub fn narrowed(&self, runs: &RunFilter) -> Leaderboard {
        let mut board = self.clone();
        board.rows.retain(|r| runs.keeps(r));
        rank_rows(&mut board.rows);
        board
    }
}
