//! Leaderboard rows rendered for people: the paper's Table 1 layout in plain text
//! (understanding cells and average, planning cells as history/static pairs, grounding and
//! the planning average, overall), followed by the counts and graph means of a row; and a
//! leaderboard exported for other tools (`csv`, `markdown`, `latex`), in the same columns.

mod csv;
mod latex;
mod markdown;
#[cfg(test)]
mod tests;

pub use csv::{board_csv, breakdown_csv};
pub use latex::board_latex;
pub use markdown::board_markdown;

use crate::domain::{Category, Cell, Row, Setting};
use crate::metrics::aggregate::display;
use std::collections::BTreeMap;

/// One column of Table 1.
struct Column {
    group: &'static str,
    header: &'static str,
    value: Render,
}

pub(super) fn figure(v: Option<&f64>) -> String {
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

/// How a column of Table 1 renders a row.
pub(super) type Render = fn(&Row) -> String;

/// The figures of a row in Table 1 order, with their header, as plain strings.
pub(super) fn figure_columns() -> Vec<(&'static str, Render)> {
    columns().into_iter().map(|c| (c.header, c.value)).collect()
}
