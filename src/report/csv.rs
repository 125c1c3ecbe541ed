//! Leaderboards and breakdowns as CSV for spreadsheets and scripts: every figure unrounded
//! (×100), and every text field kept from being read as a formula.

use crate::domain::{Figure, Row};
use crate::metrics::breakdown::OutputLengths;
use crate::service::{Breakdown, Leaderboard};

/// A breakdown as CSV: one line per row and group, with the group's items and every figure
/// unrounded (×100), then the row's output lengths. A row whose groups are withheld (a team's,
/// on eval) is one line with no group and no figures.
pub fn breakdown_csv(b: &Breakdown) -> String {
    let keys: Vec<(Figure, String)> = Figure::all().map(|f| (f, f.key())).collect();
    let mut out = breakdown_header(&keys);
    for r in &b.rows {
        let head = [
            r.rank.map(|k| k.to_string()).unwrap_or_default(),
            csv_field(&r.submission),
            csv_field(&r.team),
            csv_field(&r.model.name),
            r.baseline.to_string(),
        ];
        let tail = length_fields(&r.output);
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

/// The header line of a breakdown's CSV.
fn breakdown_header(keys: &[(Figure, String)]) -> String {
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
    out
}

/// A row's output lengths, the last fields of each of its lines.
fn length_fields(o: &OutputLengths) -> [String; 6] {
    [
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
    ]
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

/// A CSV field: quoted when it holds a separator, a quote or a line break, and prefixed with `'`
/// when it starts like a spreadsheet formula (`=`, `+`, `-`, `@`, a tab or a carriage return),
/// so that a model named `=HYPERLINK(…)` is text in every spreadsheet (OWASP's CSV injection).
pub(super) fn csv_field(s: &str) -> String {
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
