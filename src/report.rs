//! Leaderboard rows rendered for people: the paper's Table 1 layout in plain text
//! (understanding cells and average, planning cells as history/static pairs, grounding and
//! the planning average, overall), followed by the counts and graph means of a row.

use crate::domain::{Category, Cell, Figure, Row, Setting};
use crate::metrics::aggregate::display;
use crate::service::Leaderboard;
use std::collections::BTreeMap;

/// One column of Table 1.
struct Column {
    group: &'static str,
    header: &'static str,
    value: Render,
}

fn figure(v: Option<&f64>) -> String {
    v.map_or_else(|| "-".to_string(), |v| display(*v))
}

fn cell(row: &Row, setting: Setting, category: Category) -> String {
    figure(row.cells.get(&Cell { setting, category }))
}

fn pair(row: &Row, category: Category) -> String {
    format!(
        "{}/{}",
        cell(row, Setting::History, category),
        cell(row, Setting::Static, category)
    )
}

fn columns() -> Vec<Column> {
    use Category::*;
    vec![
        Column {
            group: "Understanding",
            header: "Action",
            value: |r| cell(r, Setting::Understanding, Action),
        },
        Column {
            group: "",
            header: "Affordance",
            value: |r| cell(r, Setting::Understanding, Affordance),
        },
        Column {
            group: "",
            header: "Spatial",
            value: |r| cell(r, Setting::Understanding, Spatial),
        },
        Column {
            group: "",
            header: "State chg",
            value: |r| cell(r, Setting::Understanding, StateChange),
        },
        Column {
            group: "",
            header: "Avg",
            value: |r| figure(r.tracks.get(&Setting::Understanding)),
        },
        Column {
            group: "Planning (history/static)",
            header: "Action",
            value: |r| pair(r, Action),
        },
        Column {
            group: "",
            header: "Affordance",
            value: |r| pair(r, Affordance),
        },
        Column {
            group: "",
            header: "Spatial",
            value: |r| pair(r, Spatial),
        },
        Column {
            group: "",
            header: "State chg",
            value: |r| pair(r, StateChange),
        },
        Column {
            group: "",
            header: "2D/3D Gnd",
            value: |r| cell(r, Setting::Static, Grounding),
        },
        Column {
            group: "",
            header: "Avg",
            value: |r| {
                format!(
                    "{}/{}",
                    figure(r.tracks.get(&Setting::History)),
                    figure(r.tracks.get(&Setting::Static))
                )
            },
        },
        Column {
            group: "",
            header: "Overall",
            value: |r| figure(r.overall.as_ref()),
        },
    ]
}

/// Table 1 for labelled rows, in plain text.
pub fn table1(rows: &[(String, &Row)]) -> String {
    let cols = columns();
    // A column that opens a group, and the last (Overall), stand after a bar.
    let separator = |i: usize| {
        if !cols[i].group.is_empty() || i == cols.len() - 1 {
            " | "
        } else {
            "  "
        }
    };
    let label_width = rows
        .iter()
        .map(|(l, _)| l.chars().count())
        .max()
        .unwrap_or(0)
        .max(5);
    let values: Vec<Vec<String>> = rows
        .iter()
        .map(|(_, r)| cols.iter().map(|c| (c.value)(r)).collect())
        .collect();
    let widths: Vec<usize> = cols
        .iter()
        .enumerate()
        .map(|(i, c)| {
            values
                .iter()
                .map(|v| v[i].len())
                .chain([c.header.len()])
                .max()
                .unwrap_or(0)
        })
        .collect();

    let mut groups = format!("{:label_width$}", "");
    let mut headers = format!("{:label_width$}", "Model");
    for (i, c) in cols.iter().enumerate() {
        let bar = separator(i);
        groups.push_str(bar);
        groups.push_str(&format!("{:w$}", c.group, w = widths[i]));
        headers.push_str(bar);
        headers.push_str(&format!("{:>w$}", c.header, w = widths[i]));
    }
    let mut out = format!(
        "{}\n{headers}\n{}\n",
        groups.trim_end(),
        "-".repeat(headers.chars().count())
    );
    for ((label, _), vals) in rows.iter().zip(&values) {
        out.push_str(&format!("{label:label_width$}"));
        for (i, v) in vals.iter().enumerate() {
            out.push_str(separator(i));
            out.push_str(&format!("{v:>w$}", w = widths[i]));
        }
        out.push('\n');
    }
    out
}

/// The counts per cell and the graph means of one row.
pub fn details(row: &Row) -> String {
    let mut out = String::from(
        "\ncell                        label                      score   items  missing  unparsed\n",
    );
    for cell in Cell::all() {
        let (Some(score), Some(c)) = (row.cells.get(&cell), row.counts.get(&cell)) else {
            continue;
        };
        out.push_str(&format!(
            "{:<27} {:<25} {:>6}  {:>6}  {:>7}  {:>8}\n",
            cell.to_string(),
            cell.label(),
            display(*score),
            c.items,
            c.missing,
            c.unparsed
        ));
    }
    let g = &row.graph;
    out.push_str(&format!(
        "\ngraph trace ({} items with a reference trace)\n",
        g.items
    ));
    if g.items > 0 {
        out.push_str(&format!(
            "  format {:>6}   graph {:>6}\n",
            figure(g.format.as_ref()),
            figure(g.graph.as_ref())
        ));
        for name in crate::domain::COMPONENT_NAMES {
            if let Some(v) = g.components.get(name) {
                out.push_str(&format!("  {name:<12} {:>6}\n", display(*v)));
            }
        }
    }
    out
}

/// A breakdown (`score --by`, docs/metrics.md § Breakdowns): one line per group with its items,
/// overall, track averages and graph mean.
pub fn breakdown(
    facet: crate::metrics::breakdown::Facet,
    groups: &BTreeMap<String, Row>,
) -> String {
    let width = groups
        .keys()
        .map(|g| g.chars().count())
        .chain([facet.as_str().len()])
        .max()
        .unwrap_or(0);
    let mut out = format!(
        "{:width$}  {:>6}  {:>7}  {:>13}  {:>7}  {:>6}  {:>6}\n",
        facet.as_str(),
        "items",
        "overall",
        "understanding",
        "history",
        "static",
        "graph"
    );
    for (group, row) in groups {
        let items: u64 = row.counts.values().map(|c| c.items).sum();
        let track = |s: Setting| figure(row.tracks.get(&s));
        out.push_str(&format!(
            "{group:width$}  {items:>6}  {:>7}  {:>13}  {:>7}  {:>6}  {:>6}\n",
            figure(row.overall.as_ref()),
            track(Setting::Understanding),
            track(Setting::History),
            track(Setting::Static),
            figure(row.graph.graph.as_ref()),
        ));
    }
    out
}

/// The lengths of a submission's completions, in one line each for characters and words.
pub fn output_lengths(l: &crate::metrics::breakdown::OutputLengths) -> String {
    let mut out = format!(
        "\noutput length ({} completions, {} structured predictions)\n",
        l.completions, l.structured
    );
    for (what, stats) in [("characters", &l.characters), ("words", &l.words)] {
        if let Some(s) = stats {
            out.push_str(&format!(
                "  {what:<10}  mean {:>8.1}  median {:>8.1}  p90 {:>7}  max {:>7}\n",
                s.mean, s.median, s.p90, s.max
            ));
        }
    }
    out
}

/// A breakdown as CSV: one line per row and group, with the group's items and every figure
/// unrounded (×100), then the row's output lengths. A row whose groups are withheld (a team's,
/// on eval) is one line with no group and no figures.
pub fn breakdown_csv(b: &crate::service::Breakdown) -> String {
    let keys: Vec<(Figure, String)> = Figure::all().map(|f| (f, f.key())).collect();
    let mut header: Vec<String> = [
        "rank",
        "submission",
        "team",
        "model",
        "baseline",
        "group",
        "items",
    ]
    .into_iter()
    .map(String::from)
    .collect();
    header.extend(keys.iter().map(|(_, k)| k.clone()));
    header.extend(
        [
            "graph",
            "completions",
            "structured",
            "characters.mean",
            "characters.median",
            "words.mean",
            "words.median",
        ]
        .map(String::from),
    );
    let mut out = header.join(",");
    out.push('\n');
    for r in &b.rows {
        let head = [
            r.rank.map(|k| k.to_string()).unwrap_or_default(),
            csv_field(&r.submission),
            csv_field(&r.team),
            csv_field(&r.model.name),
            r.baseline.to_string(),
        ];
        let o = &r.output;
        let tail = [
            o.completions.to_string(),
            o.structured.to_string(),
            o.characters
                .as_ref()
                .map(|s| s.mean.to_string())
                .unwrap_or_default(),
            o.characters
                .as_ref()
                .map(|s| s.median.to_string())
                .unwrap_or_default(),
            o.words
                .as_ref()
                .map(|s| s.mean.to_string())
                .unwrap_or_default(),
            o.words
                .as_ref()
                .map(|s| s.median.to_string())
                .unwrap_or_default(),
        ];
        let mut line = |group: &str, row: Option<&Row>| {
            let mut fields: Vec<String> = head.to_vec();
            fields.push(csv_field(group));
            // The group's size, shown or not (which items a group holds is public).
            fields.push(
                row.and(b.groups.get(group))
                    .map(|n| n.to_string())
                    .unwrap_or_default(),
            );
            for (figure, _) in &keys {
                fields.push(
                    row.and_then(|row| row.figure(*figure))
                        .map(|v| v.to_string())
                        .unwrap_or_default(),
                );
            }
            fields.push(
                row.and_then(|row| row.graph.graph)
                    .map(|v| v.to_string())
                    .unwrap_or_default(),
            );
            fields.extend(tail.iter().cloned());
            out.push_str(&fields.join(","));
            out.push('\n');
        };
        match &r.groups {
            Some(groups) => {
                for (group, row) in groups {
                    line(group, Some(row));
                }
            }
            None => line("", None),
        }
    }
    out
}

/// How a column of Table 1 renders a row.
type Render = fn(&Row) -> String;

/// The figures of a row in Table 1 order, with their header, as plain strings.
fn figure_columns() -> Vec<(&'static str, Render)> {
    columns().into_iter().map(|c| (c.header, c.value)).collect()
}

/// The leaderboard as CSV: one line a row, every figure unrounded (×100) with its interval.
pub fn board_csv(board: &Leaderboard) -> String {
    let keys: Vec<(Figure, String)> = Figure::all().map(|f| (f, f.key())).collect();
    let mut header = vec!["rank", "submission", "team", "model", "baseline"]
        .into_iter()
        .map(String::from)
        .collect::<Vec<_>>();
    for (_, k) in &keys {
        header.push(k.clone());
        header.push(format!("{k}.ci_low"));
        header.push(format!("{k}.ci_high"));
    }
    let mut out = header.join(",");
    out.push('\n');
    let quote = |s: &str| csv_field(s);
    for r in &board.rows {
        let mut fields = vec![
            r.rank.map(|k| k.to_string()).unwrap_or_default(),
            quote(&r.submission),
            quote(&r.team),
            quote(&r.model.name),
            r.baseline.to_string(),
        ];
        for (figure, k) in &keys {
            fields.push(
                r.row
                    .figure(*figure)
                    .map(|v| v.to_string())
                    .unwrap_or_default(),
            );
            let ci = r.ci.get(k);
            fields.push(ci.map(|c| c[0].to_string()).unwrap_or_default());
            fields.push(ci.map(|c| c[1].to_string()).unwrap_or_default());
        }
        out.push_str(&fields.join(","));
        out.push('\n');
    }
    out
}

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

/// A CSV field: quoted when it holds a separator, a quote or a line break, and prefixed with `'`
/// when it starts like a spreadsheet formula (`=`, `+`, `-`, `@`, a tab or a carriage return),
/// so that a model named `=HYPERLINK(…)` is text in every spreadsheet (OWASP's CSV injection).
fn csv_field(s: &str) -> String {
    let s = if s.starts_with(['=', '+', '-', '@', '\t', '\r']) {
        format!("'{s}")
    } else {
        s.to_string()
    };
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s
    }
}

/// Text for a Markdown table cell: a line break or `|` would end the cell or the row, and HTML
/// would be rendered, so they are escaped.
fn markdown_cell(s: &str) -> String {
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

/// LaTeX special characters escaped; line breaks and other control characters (a blank line
/// would end the table's paragraph) become spaces.
fn latex_escape(s: &str) -> String {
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
    let line = |r: &crate::service::BoardRow| {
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

#[cfg(test)]
mod tests {
    use super::{csv_field, latex_escape, markdown_cell};

    #[test]
    fn csv_fields_never_become_formulas() {
        for (name, want) in [
            (
                "=HYPERLINK(\"http://x\")",
                "\"'=HYPERLINK(\"\"http://x\"\")\"",
            ),
            ("+1", "'+1"),
            ("-1", "'-1"),
            ("@SUM(A1)", "'@SUM(A1)"),
            ("\tx", "'\tx"),
            ("a,b", "\"a,b\""),
            ("line\nbreak", "\"line\nbreak\""),
            ("plain 7B", "plain 7B"),
        ] {
            assert_eq!(csv_field(name), want, "{name:?}");
        }
    }

    #[test]
    fn markdown_cells_keep_their_row() {
        assert_eq!(markdown_cell("a|b\nc"), "a\\|b c");
        assert_eq!(
            markdown_cell("<img src=x onerror=alert(1)>"),
            "&lt;img src=x onerror=alert(1)&gt;"
        );
        assert_eq!(markdown_cell("a\\|b"), "a\\\\\\|b");
    }

    #[test]
    fn latex_text_stays_in_its_cell() {
        assert_eq!(latex_escape("a & b\n\nc_1 %"), "a \\& b  c\\_1 \\%");
        assert_eq!(
            latex_escape("\\input{/etc/passwd}"),
            "\\textbackslash{}input\\{/etc/passwd\\}"
        );
        assert_eq!(
            latex_escape("[link](x) <a|b>"),
            "{[}link{]}(x) \\textless{}a\\textbar{}b\\textgreater{}"
        );
    }
}
