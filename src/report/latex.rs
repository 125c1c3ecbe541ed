//! A leaderboard as a booktabs LaTeX table laid out like the paper's Table 1, for a paper.

use super::figure_columns;
use crate::service::{BoardRow, Leaderboard};

/// LaTeX special characters escaped; line breaks and other control characters (a blank line
/// would end the table's paragraph) become spaces.
pub(super) fn latex_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            c if c.is_control() => out.push(' '),
            '\\' => out.push_str("\\textbackslash{}"),
            '&' | '%' | '$' | '#' | '_' | '{' | '}' => {
                out.push('\\');
                out.push(c);
            }
            // A cell that starts with `[` would be read as the optional argument of the `\\`
            // or `\midrule` before it; braces keep brackets literal.
            '[' | ']' => {
                out.push('{');
                out.push(c);
                out.push('}');
            }
            // In LaTeX's default font encoding these print as other glyphs (¡ ¿ —).
            '<' => out.push_str("\\textless{}"),
            '>' => out.push_str("\\textgreater{}"),
            '|' => out.push_str("\\textbar{}"),
            '~' => out.push_str("\\textasciitilde{}"),
            '^' => out.push_str("\\textasciicircum{}"),
            _ => out.push(c),
        }
    }
    out
}

/// The leaderboard as a booktabs table laid out like the paper's Table 1: understanding cells
/// and their average, then planning cells as history/static pairs, grounding, the planning
/// average, and overall. Baselines are set apart below a rule.
pub fn board_latex(board: &Leaderboard) -> String {
    let cols = figure_columns();
    let mut out = String::new();
    out.push_str("% requires \\usepackage{booktabs}\n");
    out.push_str(&format!(
        "\\begin{{tabular}}{{l{}}}\n\\toprule\n",
        "c".repeat(cols.len())
    ));
    out.push_str(" & \\multicolumn{5}{c}{Understanding} & \\multicolumn{6}{c}{Planning (history/static)} & \\\\\n");
    out.push_str("\\cmidrule(lr){2-6} \\cmidrule(lr){7-12}\n");
    out.push_str("Model");
    for (h, _) in &cols {
        out.push_str(&format!(" & {}", latex_escape(h)));
    }
    out.push_str(" \\\\\n\\midrule\n");
    let line = |r: &BoardRow| {
        let mut l = latex_escape(&r.model.name);
        for (_, value) in &cols {
            l.push_str(&format!(" & {}", value(&r.row)));
        }
        l.push_str(" \\\\\n");
        l
    };
    for r in board.rows.iter().filter(|r| !r.baseline) {
        out.push_str(&line(r));
    }
    if board.rows.iter().any(|r| r.baseline) {
        out.push_str("\\midrule\n");
        for r in board.rows.iter().filter(|r| r.baseline) {
            out.push_str(&line(r));
        }
    }
    out.push_str("\\bottomrule\n\\end{tabular}\n");
    out
}
