//! `chronograph score`, offline: a predictions file scored against a bundle with the scorer
//! the server runs (no server, no database), printed as the Table 1 row (or JSON), with the
//! per-item records, a breakdown by group and the completions' lengths when asked.

use super::offline::load_bundle;
use super::{Failure, ScoreArgs, print_out};
use crate::bundle::FieldError;
use crate::config::Config;
use crate::domain::PredictionBody;
use crate::metrics::breakdown::{Facet, OutputLengths};
use crate::metrics::{self, ScoringSet};
use crate::report;
use crate::submission;
use std::collections::{BTreeMap, HashMap};
use std::io::Write;
use std::path::Path;

pub(super) fn score(config: &Config, args: ScoreArgs) -> Result<(), Failure> {
    let file_name = args.predictions.file_name().map_or_else(
        || "predictions".to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    // The bundle (read, validated, prepared for scoring) and the predictions (read, parsed)
    // are independent: each on its own core. Their failures are reported in the order of
    // doing one after the other: the bundle's, then the predictions file's.
    let (loaded, read) = rayon::join(
        || {
            load_bundle(&args.bundle).map(|bundle| {
                let set = ScoringSet::new(&bundle.items, config.metrics.clone());
                (bundle, set)
            })
        },
        || {
            read_text(&args.predictions, &file_name)
                .map(|text| submission::read_predictions(&file_name, &text))
        },
    );
    let (bundle, set) = loaded?;
    let refused = |errors| Failure::Refused("the predictions are invalid".into(), errors);
    let records = read?.map_err(refused)?;
    let by_item =
        submission::match_records(&file_name, &records, &set, args.split).map_err(refused)?;
    let predictions: HashMap<usize, &PredictionBody> = by_item
        .iter()
        .map(|(&pos, &r)| (pos, &records[r].prediction.body))
        .collect();
    let scores = metrics::score_split(&set, args.split, &predictions, args.coord_mode);

    if let Some(path) = &args.per_item {
        // Each score with its item's cell, template, domain and horizon, the answer read, the
        // reference answer and, when none was read, why (docs/data.md § Per-item records).
        let records = metrics::explain::item_records(
            &set,
            args.split,
            &predictions,
            args.coord_mode,
            scores.items.clone(),
        );
        let mut out = String::new();
        for r in &records {
            out.push_str(&serde_json::to_string(r).expect("records serialize"));
            out.push('\n');
        }
        write_whole(path, out.as_bytes())?;
    }
    let groups = args.by.map(|facet| {
        let sources: HashMap<&str, &str> = bundle
            .samples
            .iter()
            .map(|s| (s.id.as_str(), s.source.as_str()))
            .collect();
        let in_split: Vec<&metrics::ScoringItem> =
            set.items.iter().filter(|i| i.split == args.split).collect();
        let scored = in_split.iter().zip(&scores.items).zip(&scores.missing);
        metrics::breakdown::rows(scored.map(|((item, score), &missing)| {
            let source = sources.get(item.sample.as_str()).copied().unwrap_or("");
            let scored = metrics::aggregate::Scored {
                cell: item.cell,
                score,
                missing,
            };
            (facet.group(item, source), scored)
        }))
    });
    let lengths = args
        .lengths
        .then(|| metrics::breakdown::output_lengths(predictions.values().copied()));
    let scored = Scored {
        args: &args,
        label: file_name,
        row: &scores.row,
        items: scores.items.len(),
        fingerprint: &set.fingerprint,
        groups: args.by.zip(groups),
        lengths,
    };
    let printed = print_out(|out| scored.print(out, &bundle.info));
    // The process ends once this returns: freeing the bundle, the scoring set and the
    // predictions piece by piece would only cost time (a tenth of the command's).
    std::mem::forget((bundle, set, records));
    printed
}

/// The predictions file as text; a file that is not UTF-8 is refused at the line where it
/// stops being so.
fn read_text(path: &Path, file_name: &str) -> Result<String, Failure> {
    let bytes = std::fs::read(path)
        .map_err(|e| Failure::Failed(format!("cannot read {}: {e}", path.display())))?;
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let line = e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count() + 1;
        Failure::Refused(
            "the predictions are invalid".into(),
            vec![FieldError::new(
                file_name,
                line,
                crate::json::RECORD,
                "not valid UTF-8",
            )],
        )
    })
}

/// What `score` prints: the row and, when asked, the groups of a facet and the lengths.
struct Scored<'a> {
    args: &'a ScoreArgs,
    label: String,
    row: &'a crate::domain::Row,
    items: usize,
    fingerprint: &'a str,
    groups: Option<(Facet, BTreeMap<String, crate::domain::Row>)>,
    lengths: Option<OutputLengths>,
}

impl Scored<'_> {
    fn print(
        &self,
        stdout: &mut impl Write,
        info: &crate::domain::BenchmarkInfo,
    ) -> std::io::Result<()> {
        let args = self.args;
        if args.json && (args.by.is_some() || args.lengths) {
            let mut out = serde_json::json!({ "row": self.row });
            if let Some((facet, groups)) = &self.groups {
                out["by"] = serde_json::json!(facet);
                out["groups"] = serde_json::json!(groups);
            }
            if let Some(l) = &self.lengths {
                out["output"] = serde_json::json!(l);
            }
            return writeln!(
                stdout,
                "{}",
                serde_json::to_string_pretty(&out).expect("rows serialize")
            );
        }
        if args.json {
            return writeln!(
                stdout,
                "{}",
                serde_json::to_string_pretty(self.row).expect("rows serialize")
            );
        }
        writeln!(
            stdout,
            "{} {} · split {} · {} items · {} · fingerprint {}\n",
            info.name,
            info.version,
            args.split,
            self.items,
            metrics::METRICS_VERSION,
            &self.fingerprint[..12]
        )?;
        write!(
            stdout,
            "{}",
            report::table1(&[(self.label.clone(), self.row)])
        )?;
        write!(stdout, "{}", report::details(self.row))?;
        if let Some((facet, groups)) = &self.groups {
            write!(
                stdout,
                "\nby {facet}\n{}",
                report::breakdown(*facet, groups)
            )?;
        }
        if let Some(l) = &self.lengths {
            write!(stdout, "{}", report::output_lengths(l))?;
        }
        Ok(())
    }
}

/// Writes `bytes` to `path` whole or not at all where `path` is a regular file or nothing yet:
/// into a new file beside it, renamed over it once written, so that a full disk leaves neither
/// a partial file (read later as the whole) nor a truncated old one. Anything else (a
/// symbolic link, `/dev/stdout`, a pipe) is written as it is.
fn write_whole(path: &Path, bytes: &[u8]) -> Result<(), Failure> {
    let failed = |e: std::io::Error, kept: &str| {
        Failure::Failed(format!("cannot write {}: {e}{kept}", path.display()))
    };
    // This process's standard output: written to it, after what it has printed, never
    // reopened (with truncation, or at offset 0 beside the table printed next).
    if ["-", "/dev/stdout", "/dev/fd/1", "/proc/self/fd/1"]
        .iter()
        .any(|s| path == Path::new(s))
    {
        let mut out = std::io::stdout().lock();
        return out
            .write_all(bytes)
            .and_then(|()| out.flush())
            .map_err(|e| failed(e, ""));
    }
    // A symbolic link is written through: the file it names is the one replaced whole.
    let resolved;
    let path = match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => match std::fs::canonicalize(path) {
            Ok(target) => {
                resolved = target;
                resolved.as_path()
            }
            Err(_) => path,
        },
        _ => path,
    };
    let plain = match std::fs::symlink_metadata(path) {
        Ok(m) => m.is_file(),
        Err(e) => e.kind() == std::io::ErrorKind::NotFound,
    };
    if !plain {
        // A pipe, /dev/null, a device, a dangling link: opened without truncating, written as
        // it is.
        let written = std::fs::OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(false)
            .open(path)
            .and_then(|mut f| f.write_all(bytes));
        return written.map_err(|e| failed(e, ""));
    }
    let name = path
        .file_name()
        .map_or_else(|| "out".to_string(), |n| n.to_string_lossy().into_owned());
    let partial = path.with_file_name(format!(".{name}.partial-{}", std::process::id()));
    let written = std::fs::write(&partial, bytes).and_then(|()| std::fs::rename(&partial, path));
    written.map_err(|e| {
        let _ = std::fs::remove_file(&partial);
        failed(
            e,
            "; nothing was written, and a file that was there is as it was",
        )
    })
}
