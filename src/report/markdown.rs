//! A leaderboard as a Markdown table in Table 1 layout, for a README or an issue.

use super::figure_columns;
use crate::domain::Figure;
use crate::metrics::aggregate::display;
use crate::service::Leaderboard;

/// The leaderboard as a Markdown table in Table 1 layout (baselines marked with †).
pub fn board_markdown(board: &Leaderboard) -> String {
    let cols = figure_columns();
    let mut out = format!(
        "**{} {}**, split `{}` (understanding: Action, Affordance, Spatial, State change, Avg; planning as history/static)\n\n",
        board.benchmark, board.version, board.split
    );
    out.push_str("| # | Model | Team |");
    for (h, _) in &cols {
        out.push_str(&format!(" {h} |"));
    }
    // The interval the page shows for Overall, as the page and CSV give it.
    out.push_str(" Overall 95% CI |");
    out.push_str("\n|---:|---|---|");
    out.push_str(&"---:|".repeat(cols.len() + 1));
    out.push('\n');
    let escape = |s: &str| markdown_cell(s);
    for r in &board.rows {
        let mark = if r.baseline { " †" } else { "" };
        out.push_str(&format!(
            "| {} | {}{} | {} |",
            r.rank.map_or_else(|| "–".to_string(), |k| k.to_string()),
            escape(&r.model.name),
            mark,
            escape(&r.team)
        ));
        for (_, value) in &cols {
            out.push_str(&format!(" {} |", value(&r.row)));
        }
        let ci = r.ci.get(&Figure::Overall.key());
        out.push_str(&match ci {
            Some([lo, hi]) => format!(" [{}, {}] |", display(*lo), display(*hi)),
            None => " - |".to_string(),
        });
        out.push('\n');
    }
    out
}

/// Text for a Markdown table cell: a line break or `|` would end the cell or the row, and HTML
/// would be rendered, so they are escaped.
pub(super) fn markdown_cell(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '|' => out.push_str("\\|"),
            '\\' => out.push_str("\\\\"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '&' => out.push_str("&amp;"),
            c if c.is_control() => out.push(' '),
            c => out.push(c),
        }
    }
    out
}
