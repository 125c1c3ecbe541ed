//! The command line (service.md § Command line): argument parsing with clap and the commands
//! that run without a server. Exit status 0 on success, 2 when the input was refused (an
//! invalid bundle or submission), 1 on any other failure.

use crate::bundle::{self, BundleError, FieldError};
use crate::config::Config;
use crate::domain::{CoordMode, Split};
use crate::metrics::{self, ScoringSet};
use crate::report;
use crate::submission;
use clap::{Parser, Subcommand};
use std::collections::HashMap;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

/// chronograph: the evaluation server of ChronoGraphBench.
#[derive(Debug, Parser)]
#[command(version, about, long_about = None)]
pub struct Cli {
    /// The configuration file.
    #[arg(long, global = true, default_value = "config.toml")]
    pub config: PathBuf,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Scores a predictions file against a bundle, offline: no server, no database.
    Score(ScoreArgs),
}

#[derive(Debug, clap::Args)]
pub struct ScoreArgs {
    /// The benchmark bundle: a folder, a .tar or a .tar.gz.
    #[arg(long)]
    pub bundle: PathBuf,
    /// The predictions: a JSON array or JSON Lines (data.md §4).
    #[arg(long)]
    pub predictions: PathBuf,
    /// The split the predictions are for.
    #[arg(long, default_value = "eval")]
    pub split: Split,
    /// How the submission writes 2D points: norm01, rel1000 or pixels.
    #[arg(long, default_value = "norm01")]
    pub coord_mode: CoordMode,
    /// Writes the per-item scores (data.md §5) here, as JSON Lines in items.jsonl order.
    #[arg(long, value_name = "OUT.jsonl")]
    pub per_item: Option<PathBuf>,
    /// Prints the leaderboard row as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Why a command failed, and with which exit status.
#[derive(Debug)]
pub enum Failure {
    /// The input was refused: exit status 2, every error listed.
    Refused(String, Vec<FieldError>),
    /// Anything else: exit status 1.
    Failed(String),
}

impl From<BundleError> for Failure {
    fn from(e: BundleError) -> Self {
        match e {
            BundleError::Read { .. } => Failure::Failed(e.to_string()),
            BundleError::Invalid(errors) => {
                Failure::Refused("the bundle is invalid".into(), errors)
            }
        }
    }
}

/// Parses the arguments and runs the command.
pub fn run() -> ExitCode {
    let cli = Cli::parse();
    match execute(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Refused(what, errors)) => {
            let n = errors.len();
            eprintln!(
                "error: {what} ({n} error{}):",
                if n == 1 { "" } else { "s" }
            );
            for e in &errors {
                eprintln!("  {e}");
            }
            ExitCode::from(2)
        }
        Err(Failure::Failed(message)) => {
            eprintln!("error: {message}");
            ExitCode::from(1)
        }
    }
}

fn execute(cli: Cli) -> Result<(), Failure> {
    let config = Config::load(&cli.config).map_err(Failure::Failed)?;
    match cli.command {
        Command::Score(args) => score(&config, args),
    }
}

fn score(config: &Config, args: ScoreArgs) -> Result<(), Failure> {
    let bundle = bundle::load(&args.bundle)?;
    let file_name = args.predictions.file_name().map_or_else(
        || "predictions".to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let bytes = std::fs::read(&args.predictions)
        .map_err(|e| Failure::Failed(format!("cannot read {}: {e}", args.predictions.display())))?;
    let text = String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let line = e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count() + 1;
        Failure::Refused(
            "the predictions are invalid".into(),
            vec![FieldError::new(
                &file_name,
                line,
                bundle::validate::RECORD,
                "not valid UTF-8",
            )],
        )
    })?;
    let refused = |errors| Failure::Refused("the predictions are invalid".into(), errors);
    let records = submission::read_predictions(&file_name, &text).map_err(refused)?;
    let set = ScoringSet::new(&bundle.items, config.metrics.clone());
    let by_item =
        submission::match_records(&file_name, &records, &set, args.split).map_err(refused)?;
    let predictions: HashMap<usize, &crate::domain::PredictionBody> = by_item
        .iter()
        .map(|(&pos, &r)| (pos, &records[r].prediction.body))
        .collect();
    let scores = metrics::score_split(&set, args.split, &predictions, args.coord_mode);

    if let Some(path) = &args.per_item {
        let mut out = String::new();
        for s in &scores.items {
            out.push_str(&serde_json::to_string(s).expect("scores serialize"));
            out.push('\n');
        }
        std::fs::write(path, out)
            .map_err(|e| Failure::Failed(format!("cannot write {}: {e}", path.display())))?;
    }
    let mut stdout = std::io::stdout().lock();
    let printed = if args.json {
        writeln!(
            stdout,
            "{}",
            serde_json::to_string_pretty(&scores.row).expect("rows serialize")
        )
    } else {
        let info = &bundle.info;
        writeln!(
            stdout,
            "{} {} · split {} · {} items · {} · fingerprint {}\n",
            info.name,
            info.version,
            args.split,
            scores.items.len(),
            metrics::METRICS_VERSION,
            &set.fingerprint[..12]
        )
        .and_then(|()| {
            write!(
                stdout,
                "{}",
                report::table1(&[(file_name.clone(), &scores.row)])
            )
        })
        .and_then(|()| write!(stdout, "{}", report::details(&scores.row)))
    };
    match printed {
        // A reader that stopped early (`| head`) is not a failure.
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => other.map_err(|e| Failure::Failed(format!("cannot write the output: {e}"))),
    }
}
