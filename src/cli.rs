//! The command line (docs/server.md): argument parsing with clap and the commands
//! that run without a server. Exit status 0 on success, 2 when the input was refused (an
//! invalid bundle or submission), 1 on any other failure.

use crate::bundle::{self, BundleError, FieldError};
use crate::config::Config;
use crate::domain::{CoordMode, Split};
use crate::error::Error;
use crate::metrics::{self, ScoringSet};
use crate::report;
use crate::service::{BoardFilter, Service};
use crate::store::{Location, Store};
use crate::submission;
use clap::{Parser, Subcommand};
use std::collections::HashMap;
use std::io::Write;
use std::path::Path;
use std::path::PathBuf;
use std::process::ExitCode;

/// chronograph: the evaluation server of ChronoGraphBench.
#[derive(Debug, Parser)]
#[command(version, about, long_about = None)]
pub struct Cli {
    /// The configuration file [default: config.toml, where there is one; else the built-in
    /// defaults]. A file named here must exist.
    #[arg(long, global = true)]
    pub config: Option<PathBuf>,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Runs the HTTP server until SIGINT or SIGTERM, then drains in-flight requests.
    Serve,
    /// Validates a bundle and imports it in one transaction, copying its media.
    Import {
        /// A bundle folder, .tar or .tar.gz, or a folder in the `hf` form (`export`).
        bundle: PathBuf,
        /// Imports a bundle whose splits share a scene (household or set-up), which is refused
        /// otherwise: the conformance bundles, scoring vectors rather than a partitioned
        /// benchmark, do so on purpose.
        #[arg(long)]
        allow_shared_scenes: bool,
    },
    /// Writes a bundle where other tools read it, offline (docs/research.md): `hf`, a Hugging
    /// Face datasets folder (parquet per split; eval rows without their truth unless
    /// `--eval-truth`), which `import` reads back; `sft`, the sft split as chat-format SFT
    /// targets (the `graph` prompt and the reply it asks for); `vlmevalkit`, one TSV per split
    /// in VLMEvalKit's layout with a dataset class that scores with chronograph; `lmms-eval`,
    /// the `hf` form with lmms-eval tasks inside it.
    Export(ExportArgs),
    /// Scores a predictions file against a bundle, offline: no server, no database.
    Score(ScoreArgs),
    /// Prints an item's prompt offline, from a bundle: the same text the server serves.
    Prompt {
        /// The benchmark bundle: a folder, a .tar or a .tar.gz.
        #[arg(long)]
        bundle: PathBuf,
        /// The item id.
        #[arg(long)]
        item: String,
        /// direct, think, graph (Graph-as-Chain-of-Thought) or blind (no media).
        #[arg(long, default_value = "direct")]
        style: crate::protocol::Style,
        /// The coordinate convention a grounding prompt asks for.
        #[arg(long, default_value = "norm01")]
        coord_mode: CoordMode,
        /// Prints the prompt with its media list as JSON instead of the text alone.
        #[arg(long)]
        json: bool,
    },
    /// Recomputes every stored submission's scores with the parameters in force.
    Rescore,
    /// Writes the synthetic demo bundle (and its baselines' predictions) into a folder.
    Demo {
        /// The folder to write; created if needed.
        #[arg(long)]
        out: PathBuf,
        /// The generator's seed: the same seed gives the same bundle, byte for byte.
        #[arg(long, default_value_t = crate::demo::DEFAULT_SEED)]
        seed: u64,
    },
    /// Writes a consistent copy of the database (`VACUUM INTO`), safe while `serve` runs, and
    /// checks the copy's integrity.
    Backup {
        /// The backup file to create; it must not exist yet.
        #[arg(long)]
        out: PathBuf,
    },
    /// Moves a deployment to another store: copies every benchmark, team, token and
    /// submission from one database into a new, empty one (SQLite to PostgreSQL or back),
    /// keys kept, in one transaction. Stop the servers first; media files stay in media.root.
    /// Either may be left out for the configured database (`database.url` or `database.path`,
    /// so that a password can stay in CHRONOGRAPH__DATABASE__URL).
    MigrateStore {
        /// The store to copy: `sqlite://PATH`, a file path, or `postgres://…`.
        #[arg(long)]
        from: Option<String>,
        /// The new store: a SQLite file is created, a PostgreSQL database must exist (createdb)
        /// and be empty; its schema is made here.
        #[arg(long)]
        to: Option<String>,
    },
    /// Manages teams.
    #[command(subcommand)]
    Team(TeamCommand),
    /// Manages tokens.
    #[command(subcommand)]
    Token(TokenCommand),
    /// Manages benchmark versions.
    #[command(subcommand)]
    Benchmark(BenchmarkCommand),
    /// Manages challenge phases: windows in which a version takes eval submissions, with their
    /// quotas, and a private part of the eval split revealed at their close (docs/server.md §
    /// Phases). A version without phases is a standing benchmark.
    #[command(subcommand)]
    Phase(PhaseCommand),
    /// Submits a predictions file to a running server, over HTTP (gzip, an Idempotency-Key,
    /// a progress bar); prints the Table 1 row with its rank, page and the quota left.
    /// `--dry-run` checks it without scoring or storing it.
    Submit(Box<crate::client::SubmitArgs>),
    /// Prints or exports a leaderboard.
    Leaderboard {
        /// The benchmark (the only one, if there is one).
        #[arg(long)]
        benchmark: Option<String>,
        #[arg(long, default_value = "eval")]
        split: Split,
        #[arg(long, default_value = "table")]
        format: BoardFormat,
    },
}

#[derive(Debug, Subcommand)]
pub enum TeamCommand {
    /// Creates a team and prints its token, alone on standard output (it is shown only once).
    Create { name: String },
    /// Lists the teams.
    List,
}

#[derive(Debug, Subcommand)]
pub enum TokenCommand {
    /// Gives a team a new token (printed alone on standard output); the old one stops working.
    /// With `--scope reward`, revokes the team's reward tokens and prints a new one.
    Rotate {
        name: String,
        #[arg(long, value_parser = ["reward"])]
        scope: Option<String>,
    },
    /// Gives a team a scoped token (printed alone on standard output) beside its others:
    /// `--scope reward` reaches RewardService and /get_reward only, so it can go in a
    /// trainer's URL or config without the power to submit.
    Create {
        name: String,
        #[arg(long, value_parser = ["reward"])]
        scope: String,
    },
}

#[derive(Debug, Subcommand)]
pub enum BenchmarkCommand {
    /// Makes a version the one served to every request that names none (items, leaderboards,
    /// prompts, rewards), from the next request on, in every server on the database.
    Promote { id: String, version: String },
    /// Lists the imported versions, the current one of each marked.
    List,
}

#[derive(Debug, Subcommand)]
pub enum PhaseCommand {
    /// Adds a phase to a version (`ID` or `ID@VERSION`; default its current version) and prints
    /// it. Windows of one version may not overlap.
    Add {
        benchmark: String,
        name: String,
        /// RFC 3339 [default: now].
        #[arg(long)]
        opens: Option<String>,
        /// RFC 3339 [default: never: a standing phase].
        #[arg(long)]
        closes: Option<String>,
        /// Which part of the eval split its figures are over while it runs [default: public
        /// for a phase that closes, all for one that never does].
        #[arg(long, value_parser = ["all", "public"])]
        part: Option<String>,
        /// The private part's share of each Table 1 cell [default: 0.5].
        #[arg(long)]
        private_fraction: Option<f64>,
        /// Shows only the baselines on its board while it runs (each team sees its own figures).
        #[arg(long)]
        hide_board: bool,
        /// Eval submissions per team per UTC day [default: quotas.eval_per_day].
        #[arg(long)]
        per_day: Option<u32>,
        /// Eval submissions per team in the phase [default: quotas.eval_total].
        #[arg(long)]
        total: Option<u32>,
        /// Releases a team's score only when it beats its best by more than this many points,
        /// rounded to it (the Ladder) [default: every score is released].
        #[arg(long)]
        ladder_step: Option<f64>,
        /// How many final submissions a team may select [default: 2].
        #[arg(long)]
        finals: Option<u32>,
    },
    /// Lists a version's phases with their dates and state.
    List { benchmark: String },
    /// Closes a phase now: its private part's figures and final ranking are published.
    Close { benchmark: String, name: String },
    /// Removes a phase that holds no submission.
    Remove { benchmark: String, name: String },
    /// Prints a closed phase's final ranking (JSON).
    Final { benchmark: String, name: String },
}

/// How `leaderboard` prints.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BoardFormat {
    Table,
    Csv,
    Md,
    Latex,
}

/// What `export` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ExportFormat {
    Hf,
    Sft,
    Vlmevalkit,
    #[value(name = "lmms-eval")]
    LmmsEval,
}

#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// The benchmark bundle: a folder, a .tar or a .tar.gz.
    #[arg(long)]
    pub bundle: PathBuf,
    #[arg(long)]
    pub format: ExportFormat,
    /// The folder to write; it must not exist yet (the export is written beside it and
    /// renamed into place when complete).
    #[arg(long)]
    pub out: PathBuf,
    /// `hf`: keep the eval split's truth (answers, targets, references, sample graphs and
    /// media): the publisher's own copy, which `import` reads back. Never publish it.
    #[arg(long)]
    pub eval_truth: bool,
    /// `vlmevalkit` and `lmms-eval`: the prompt style asked (direct, think, graph or blind).
    #[arg(long, default_value = "direct")]
    pub style: crate::protocol::Style,
}

#[derive(Debug, clap::Args)]
pub struct ScoreArgs {
    /// The benchmark bundle: a folder, a .tar or a .tar.gz.
    #[arg(long)]
    pub bundle: PathBuf,
    /// The predictions: a JSON array or JSON Lines (docs/data.md § Predictions).
    #[arg(long)]
    pub predictions: PathBuf,
    /// The split the predictions are for.
    #[arg(long, default_value = "eval")]
    pub split: Split,
    /// How the submission writes 2D points: norm01, rel1000 or pixels.
    #[arg(long, default_value = "norm01")]
    pub coord_mode: CoordMode,
    /// Writes the per-item scores (docs/data.md § Scores) here, as JSON Lines in items.jsonl order.
    #[arg(long, value_name = "OUT.jsonl")]
    pub per_item: Option<PathBuf>,
    /// Prints the leaderboard row as JSON instead of a table; with `--by` or `--lengths`, an
    /// object of the row, the groups and the lengths.
    #[arg(long)]
    pub json: bool,
    /// Breaks the figures down by group (docs/metrics.md § Breakdowns): source, template,
    /// domain, horizon, or grounding (its 2D and 3D targets apart).
    #[arg(long, value_name = "FACET")]
    pub by: Option<crate::metrics::breakdown::Facet>,
    /// Reports the length of the completions, in characters and words.
    #[arg(long)]
    pub lengths: bool,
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
            BundleError::Read { .. } | BundleError::Write { .. } => Failure::Failed(e.to_string()),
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
            if n == 0 {
                say!("error: {what}");
            } else if what.contains(" errors ") || what.contains(" error ") {
                // The message counts them already ("300 errors in the predictions; ...").
                say!("error: {what}:");
            } else {
                say!(
                    "error: {what} ({n} error{}):",
                    if n == 1 { "" } else { "s" }
                );
            }
            for e in &errors {
                say!("  {e}");
            }
            ExitCode::from(2)
        }
        Err(Failure::Failed(message)) => {
            say!("error: {message}");
            ExitCode::from(1)
        }
    }
}

fn execute(cli: Cli) -> Result<(), Failure> {
    let config = match &cli.config {
        // A file asked for by name that is not there is a mistake, not a wish for defaults:
        // a typo would otherwise serve another database than the one meant.
        Some(path) if !path.is_file() => {
            return Err(Failure::Failed(format!(
                "configuration: {} is not a file (--config names a file that must exist; \
                 without --config, config.toml is read where there is one)",
                path.display()
            )));
        }
        Some(path) => Config::load(path),
        None => Config::load(Path::new("config.toml")),
    }
    .map_err(Failure::Failed)?;
    match cli.command {
        Command::Score(args) => score(&config, args),
        Command::Export(args) => export(&args),
        Command::Demo { out, seed } => demo(&out, seed),
        Command::Prompt {
            bundle,
            item,
            style,
            coord_mode,
            json,
        } => prompt(&bundle, &item, style, coord_mode, json),
        other => {
            let runtime = tokio::runtime::Runtime::new()
                .map_err(|e| Failure::Failed(format!("cannot start the runtime: {e}")))?;
            runtime.block_on(execute_async(config, other))
        }
    }
}

impl From<Error> for Failure {
    fn from(e: Error) -> Self {
        match e {
            Error::Invalid { message, details } => Failure::Refused(
                message,
                details
                    .into_iter()
                    .map(|d| FieldError::new(d.record, 0, d.field, d.message))
                    .collect(),
            ),
            // The operator at the terminal is the one who must act on an internal error (a
            // full disk, a file that cannot be written): the whole chain of causes, which a
            // client of the server is never shown.
            Error::Internal(cause) => {
                let mut text = cause.to_string();
                let mut next = cause.source();
                while let Some(e) = next {
                    // sqlx's error shows its source's text in its own: said once.
                    let said = e.to_string();
                    if !text.contains(&said) {
                        text.push_str(&format!(": {said}"));
                    }
                    next = e.source();
                }
                Failure::Failed(text)
            }
            // The server's words for a client ("try again later") say nothing to the operator
            // who ran the command; the database's disk is the one that is full.
            Error::StorageFull(m) if m == crate::error::STORAGE_FULL => Failure::Failed(
                "storage full: no space left on the database's disk; nothing was stored, make \
                 room and run the command again"
                    .into(),
            ),
            other => Failure::Failed(other.to_string()),
        }
    }
}

/// The lock that makes a second `serve` on the same database refuse to start: two writers
/// would each hold their own caches and per-team locks. The operating system drops it when the
/// process dies, so a server killed with -9 never blocks the next start. Commands (`import`,
/// `team`, `backup`, ...) do not take it: they work beside the running server.
fn writer_lock(database: &Path) -> Result<std::fs::File, Failure> {
    use std::io::{Read, Seek};
    let path = format!("{}.serve-lock", database.display());
    let mut file = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
        .map_err(|e| Failure::Failed(format!("cannot open {path}: {e}")))?;
    match file.try_lock() {
        Ok(()) => {
            let _ = file.set_len(0);
            let _ = file.rewind();
            let _ = writeln!(file, "pid {}", std::process::id());
            let _ = file.flush();
            Ok(file)
        }
        Err(std::fs::TryLockError::WouldBlock) => {
            let mut holder = String::new();
            let _ = file.read_to_string(&mut holder);
            Err(Failure::Failed(format!(
                "another `chronograph serve` ({}) is running on the database {}: one server writes \
                 to a database; start read-only replicas on a backup (server.read_only, \
                 docs/operations.md)",
                holder.trim(),
                database.display()
            )))
        }
        Err(std::fs::TryLockError::Error(e)) => {
            Err(Failure::Failed(format!("cannot lock {path}: {e}")))
        }
    }
}

/// The database the configuration names (`database.url`, else `database.path`).
fn location(config: &Config) -> Result<Location, Failure> {
    config.database.location().map_err(Failure::Failed)
}

async fn open_service(config: &Config) -> Result<Service, Failure> {
    let store = Store::connect(&location(config)?).await?;
    Ok(Service::new(store, config.clone()))
}

async fn execute_async(config: Config, command: Command) -> Result<(), Failure> {
    match command {
        Command::Score(_) | Command::Export(_) | Command::Demo { .. } | Command::Prompt { .. } => {
            unreachable!("run without a runtime")
        }
        Command::Serve => serve(config).await,
        Command::Submit(args) => crate::client::submit(*args).await,
        Command::Import {
            bundle,
            allow_shared_scenes,
        } => import(&config, &bundle, allow_shared_scenes).await,
        Command::Rescore => rescore(&config).await,
        Command::MigrateStore { from, to } => migrate_store(&config, from, to).await,
        Command::Backup { out } => {
            let service = open_service(&config).await?;
            service.store().backup(&out).await?;
            let check = Store::integrity_check_file(&out).await?;
            if check != "ok" {
                return Err(Failure::Failed(format!(
                    "the backup {} failed its integrity check: {check}",
                    out.display()
                )));
            }
            let bytes = std::fs::metadata(&out).map(|m| m.len()).unwrap_or(0);
            say!(
                "backup written to {} ({:.1} MB, integrity ok)",
                out.display(),
                bytes as f64 / 1e6
            );
            Ok(())
        }
        Command::Team(TeamCommand::Create { name }) => {
            // Named, with whether it is new: run in another folder, the command used to make a
            // database of its own in silence and print a token the server then refused.
            let (shown, existed) = match location(&config)? {
                Location::Sqlite(db) => (
                    std::path::absolute(&db)
                        .unwrap_or_else(|_| db.clone())
                        .display()
                        .to_string(),
                    db.exists(),
                ),
                postgres @ Location::Postgres(_) => (postgres.shown(), true),
            };
            let service = open_service(&config).await?;
            let (_, token) = service.create_team(&name).await?;
            println!("{token}");
            say!("team `{name}` created in {shown}; keep the token above, it is not shown again");
            if !existed {
                say!(
                    "note: {} did not exist and was made now: a server on another database \
                     will not know this team (set database.path, or run where the server runs)",
                    shown
                );
            }
            Ok(())
        }
        Command::Team(TeamCommand::List) => {
            let service = open_service(&config).await?;
            let teams = service.teams().await?;
            println!("{:<32} created", "team");
            for t in teams {
                println!("{:<32} {}", t.name, t.created_at);
            }
            Ok(())
        }
        Command::Token(TokenCommand::Rotate { name, scope: None }) => {
            let service = open_service(&config).await?;
            let token = service.rotate_token(&name).await?;
            println!("{token}");
            say!("team `{name}` has a new token; the old one no longer works");
            Ok(())
        }
        Command::Token(TokenCommand::Rotate {
            name,
            scope: Some(scope),
        }) => {
            let service = open_service(&config).await?;
            let scope = scope.parse().map_err(Failure::Failed)?;
            let (revoked, token) = service.rotate_scoped_tokens(&name, scope).await?;
            println!("{token}");
            say!(
                "team `{name}` has a new {} token; {revoked} earlier one(s) no longer work",
                scope.as_str()
            );
            Ok(())
        }
        Command::Token(TokenCommand::Create { name, scope }) => {
            let service = open_service(&config).await?;
            let scope: crate::service::Scope = scope.parse().map_err(Failure::Failed)?;
            let token = service.create_scoped_token(&name, scope).await?;
            println!("{token}");
            say!(
                "team `{name}` has a new {} token (for RewardService and /get_reward only); \
                 keep it, it is not shown again",
                scope.as_str()
            );
            Ok(())
        }
        Command::Benchmark(BenchmarkCommand::Promote { id, version }) => {
            let service = open_service(&config).await?;
            let v = service.promote(&id, &version).await?;
            println!("{} {}", v.benchmark, v.version);
            say!(
                "`{id}` version `{version}` is current: requests that name no version are \
                 served it from now on"
            );
            Ok(())
        }
        Command::Phase(command) => phase(&config, command).await,
        Command::Benchmark(BenchmarkCommand::List) => {
            let service = open_service(&config).await?;
            println!(
                "{:<24} {:<16} {:<8} items",
                "benchmark", "version", "current"
            );
            for b in service.benchmarks().await? {
                let items: u64 = b.splits.values().sum();
                let mark = if b.current { "yes" } else { "" };
                println!("{:<24} {:<16} {:<8} {items}", b.id, b.version, mark);
            }
            Ok(())
        }
        Command::Leaderboard {
            benchmark,
            split,
            format,
        } => {
            let service = open_service(&config).await?;
            let benchmark = match benchmark {
                Some(b) => b,
                None => {
                    let mut ids: Vec<String> = service
                        .benchmarks()
                        .await?
                        .into_iter()
                        .map(|b| b.id)
                        .collect();
                    ids.dedup();
                    match ids.as_slice() {
                        [one] => one.clone(),
                        [] => return Err(Failure::Failed("no benchmark is imported".into())),
                        _ => {
                            return Err(Failure::Failed(format!(
                                "several benchmarks are imported ({}): name one with --benchmark",
                                ids.join(", ")
                            )));
                        }
                    }
                }
            };
            let board = service
                .leaderboard(
                    &crate::service::BenchmarkRef::parse(&benchmark, None)?,
                    split,
                    BoardFilter::default(),
                )
                .await?;
            let text = match format {
                BoardFormat::Table => {
                    let rows: Vec<(String, &crate::domain::Row)> = board
                        .rows
                        .iter()
                        .map(|r| {
                            // Names stored before control characters were refused may hold
                            // them: none reaches the terminal.
                            let name: String = r
                                .model
                                .name
                                .chars()
                                .map(|c| if c.is_control() { ' ' } else { c })
                                .collect();
                            let mark = if r.baseline { " (baseline)" } else { "" };
                            let rank = r.rank.map_or_else(|| "–".to_string(), |k| k.to_string());
                            (format!("{rank}. {name}{mark}"), &r.row)
                        })
                        .collect();
                    format!(
                        "{} {} · split {} · fingerprint {}\n\n{}",
                        board.benchmark,
                        board.version,
                        board.split,
                        &board.fingerprint[..12],
                        report::table1(&rows)
                    )
                }
                BoardFormat::Csv => report::board_csv(&board),
                BoardFormat::Md => report::board_markdown(&board),
                BoardFormat::Latex => report::board_latex(&board),
            };
            print!("{text}");
            Ok(())
        }
    }
}

/// Reads and validates a bundle in the plain form or the `hf` form.
fn load_bundle(path: &Path) -> Result<bundle::Bundle, bundle::BundleError> {
    if chronograph_export::hf::is_hf(path) {
        // Errors name the parquet file and row a record came from.
        let (raw, origins) = chronograph_export::hf::read_mapped(path)?;
        bundle::validate(raw).map_err(|errors| {
            bundle::BundleError::Invalid(errors.into_iter().map(|e| origins.locate(e)).collect())
        })
    } else {
        bundle::load(path)
    }
}

fn export(args: &ExportArgs) -> Result<(), Failure> {
    let bundle = load_bundle(&args.bundle)?;
    if args.eval_truth && args.format != ExportFormat::Hf {
        return Err(Failure::Failed(
            "--eval-truth is for --format hf alone: the other forms never carry the eval truth"
                .into(),
        ));
    }
    match args.format {
        ExportFormat::Hf => {
            let summary =
                chronograph_export::hf::write(&args.bundle, &bundle, &args.out, args.eval_truth)?;
            let counts = |m: &std::collections::BTreeMap<crate::domain::Split, usize>| {
                m.iter()
                    .map(|(s, n)| format!("{s} {n}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            if summary.shared_with_eval > 0 && !args.eval_truth {
                say!(
                    "warning: {} media files are named by both an eval row and an sft or rl row: \
                     the open row shows the file's bundle path, which tells its sample and time, \
                     beside the eval row's content name (the server shows the same)",
                    summary.shared_with_eval
                );
            }
            say!(
                "wrote {}: items ({}), samples ({}), {} media files{}",
                args.out.display(),
                counts(&summary.items),
                counts(&summary.samples),
                summary.media,
                if args.eval_truth {
                    "; it holds the eval truth: do not publish it"
                } else {
                    "; eval rows without their truth"
                }
            );
        }
        ExportFormat::Vlmevalkit => {
            let summary = chronograph_export::vlmevalkit::write(
                &args.bundle,
                &bundle,
                &args.out,
                args.style,
            )?;
            let rows: Vec<String> = summary
                .rows
                .iter()
                .map(|(s, n)| {
                    format!(
                        "{} ({n} rows)",
                        chronograph_export::vlmevalkit::dataset_name(*s)
                    )
                })
                .collect();
            say!(
                "wrote {}: {}; chronograph_vlmeval.py",
                args.out.display(),
                rows.join(", ")
            );
            if summary.without_media > 0 {
                say!(
                    "note: {} items without media were left out (VLMEvalKit needs an image in every row of a split that has images)",
                    summary.without_media
                );
            }
        }
        ExportFormat::LmmsEval => {
            let summary =
                chronograph_export::lmms::write(&args.bundle, &bundle, &args.out, args.style)?;
            let tasks: Vec<String> = summary
                .items
                .keys()
                .map(|s| format!("chronograph_{s}"))
                .collect();
            let tasks_dir = format!("{}/{}", args.out.display(), chronograph_export::lmms::TASKS);
            say!(
                "wrote {}: the hf form (eval rows without their truth) and the tasks {} in {tasks_dir}\n\
                 run one split per lmms-eval run (docs/research.md § lmms-eval), sft or rl scored \
                 against the benchmark's bundle:\n  \
                 CHRONOGRAPH_BUNDLE=BUNDLE lmms-eval --model MODEL --include_path {tasks_dir} \
                 --tasks chronograph_rl --batch_size 1 --output_path DIR --verbosity DEBUG\n\
                 eval, submitted to the server (one eval submission):\n  \
                 CHRONOGRAPH_SERVER=URL CHRONOGRAPH_TOKEN=TOKEN CHRONOGRAPH_MODEL=NAME lmms-eval \
                 --model MODEL --include_path {tasks_dir} --tasks chronograph_eval --batch_size 1 \
                 --output_path DIR --verbosity DEBUG",
                args.out.display(),
                tasks.join(", "),
            );
        }
        ExportFormat::Sft => {
            let summary = chronograph_export::sft::write(&args.bundle, &bundle, &args.out)?;
            say!(
                "wrote {}: {} conversations, {} media files",
                args.out.display(),
                summary.conversations,
                summary.media
            );
            if summary.without_trace > 0 {
                say!(
                    "note: {} sft items have no reference trace and were left out",
                    summary.without_trace
                );
            }
        }
    }
    Ok(())
}

fn prompt(
    path: &Path,
    id: &str,
    style: crate::protocol::Style,
    coord_mode: CoordMode,
    json: bool,
) -> Result<(), Failure> {
    let bundle = load_bundle(path)?;
    let found = bundle
        .items
        .iter()
        .find(|b| b.item.id == id)
        .ok_or_else(|| Failure::Failed(format!("the bundle has no item `{id}`")))?;
    // The names the server would serve the item's media under, from their content.
    let input = &found.item.input;
    let wanted: std::collections::BTreeSet<String> = input
        .frames
        .iter()
        .chain(input.image.iter())
        .filter(|p| !p.is_empty())
        .cloned()
        .collect();
    let digests = crate::bundle::media_digests(path, &bundle, &wanted)?;
    let names: std::collections::HashMap<&str, String> = digests
        .iter()
        .map(|(p, d)| (p.as_str(), crate::protocol::media_name(d, p)))
        .collect();
    let item = if found.split == crate::domain::Split::Eval {
        // As the server shows it: an evaluation item's paths are its media's names.
        let mut public = crate::store::split_item(found)
            .map_err(|e| Failure::Failed(e.to_string()))?
            .0;
        crate::protocol::hide_media_paths(&mut public, &|p| names.get(p).cloned());
        serde_json::from_value(public).map_err(|e| Failure::Failed(e.to_string()))?
    } else {
        found.item.clone()
    };
    let served = |p: &str| {
        names
            .get(p)
            .or_else(|| names.values().find(|n| n.as_str() == p))
            .cloned()
    };
    let benchmark = bundle.info.id.clone();
    let url = |p: &str| {
        served(p).map_or_else(String::new, |name| {
            crate::service::media_url(&benchmark, None, &name)
        })
    };
    let prompt = crate::protocol::render(
        &item,
        style,
        coord_mode,
        crate::protocol::Context {
            domain: found.domain,
            dims: found.item.target.as_ref().map(crate::protocol::Dims::of),
            fps: bundle
                .samples
                .iter()
                .find(|s| s.id == found.item.sample)
                .and_then(|s| s.media.as_ref()?.fps),
            media_url: &url,
        },
    );
    let text = if json {
        serde_json::to_string_pretty(&prompt).map_err(|e| Failure::Failed(e.to_string()))?
    } else {
        prompt.text
    };
    match writeln!(std::io::stdout().lock(), "{text}") {
        // A reader that stopped early (`| head`) is not a failure.
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => other.map_err(|e| Failure::Failed(format!("cannot write the output: {e}"))),
    }
}

async fn serve(config: Config) -> Result<(), Failure> {
    crate::server::init_tracing(&config.log);
    // One writing server per database file, held until this process ends (however it ends).
    // On PostgreSQL any number of servers write: the rules live in its transactions.
    let database = location(&config)?;
    let _writer = match &database {
        Location::Sqlite(path) if !config.server.read_only => Some(writer_lock(path)?),
        Location::Sqlite(_) | Location::Postgres(_) => None,
    };
    let service = open_service(&config).await?;
    service.prepare().await?;
    let listener = tokio::net::TcpListener::bind(&config.server.http_addr)
        .await
        .map_err(|e| {
            Failure::Failed(format!("cannot listen on {}: {e}", config.server.http_addr))
        })?;
    let addr = listener
        .local_addr()
        .map_err(|e| Failure::Failed(e.to_string()))?;
    let grpc = tokio::net::TcpListener::bind(&config.server.grpc_addr)
        .await
        .map_err(|e| {
            Failure::Failed(format!("cannot listen on {}: {e}", config.server.grpc_addr))
        })?;
    let grpc_addr = grpc
        .local_addr()
        .map_err(|e| Failure::Failed(e.to_string()))?;
    tracing::info!(%addr, %grpc_addr, database = %database.shown(), "listening");
    // Scripts read these two lines for the addresses (port 0 picks free ones); a closed
    // standard output must not stop the server.
    {
        let mut out = std::io::stdout().lock();
        let _ = writeln!(out, "listening on http://{addr}");
        let _ = writeln!(out, "grpc on http://{grpc_addr}");
        let _ = out.flush();
    }
    // The demo loads while the server already answers (/healthz live, /readyz not yet). At
    // shutdown it is cancelled and awaited: a load cut short is finished by the next start
    // (`Service::demo_pending`), and nothing of it runs past the process's last log line.
    let loader = service.clone();
    let loading = tokio::spawn(async move {
        // Media copied by an import that was killed, which nothing refers to.
        if !loader.config().server.read_only
            && let Err(e) = loader.sweep_abandoned_media().await
        {
            tracing::error!(error = %e, "abandoned import media could not be swept");
        }
        // A media root that is not the one the imports wrote to serves every frame as an
        // error: said once at start, on the terminal and in the log.
        if let Ok(missing) = loader.versions_missing_media().await
            && !missing.is_empty()
        {
            let root = &loader.config().media.root;
            tracing::error!(media_root = %root, versions = ?missing, "the media root lacks the media of imported benchmarks");
            say!(
                "warning: the media root `{root}` lacks the media of {}: their frames and \
                 images will fail; set media.root to the folder the imports copied them to",
                missing.join(", ")
            );
        }
        // What a person starting the server sees on the terminal (standard error: scripts
        // read the two lines above): what it is doing, then where to go and what to do next.
        if loader.demo_pending().await.unwrap_or(false) {
            say!(
                "loading the built-in demo benchmark into {} (about 10 s the first time)...",
                database.shown()
            );
        }
        match loader.load_demo_if_empty().await {
            Ok(_) => {
                if loader.ready().await {
                    say!(
                        "ready: the leaderboard is at http://{addr}/ (API under /api/v1, gRPC on \
                         {grpc_addr}); next, `chronograph team create NAME` prints a token to \
                         submit with"
                    );
                } else {
                    say!(
                        "serving, but not ready: no benchmark is loaded; `chronograph import \
                         BUNDLE` loads one"
                    );
                }
            }
            Err(e) => tracing::error!(error = %e, "the demo benchmark could not be loaded"),
        }
    });
    let served = crate::server::run(
        listener,
        grpc,
        service.clone(),
        crate::server::shutdown_signal(),
    )
    .await;
    if !loading.is_finished() {
        loading.abort();
        tracing::warn!("shutdown: the demo load was cut short; the next start finishes it");
    }
    let _ = loading.await;
    served.map_err(|e| Failure::Failed(format!("the server stopped: {e}")))?;
    service.store().close().await;
    Ok(())
}

async fn import(config: &Config, path: &Path, allow_shared_scenes: bool) -> Result<(), Failure> {
    let spinner = indicatif::ProgressBar::new_spinner();
    spinner.set_message(format!("validating {}", path.display()));
    spinner.enable_steady_tick(std::time::Duration::from_millis(120));
    // The split rule is checked before the database is opened, so a refused bundle leaves no
    // database file behind.
    let file = if chronograph_export::hf::is_hf(path) {
        "data/samples/"
    } else {
        "samples.jsonl"
    };
    let scenes = if allow_shared_scenes {
        crate::service::SceneRule::Allowed
    } else {
        crate::service::SceneRule::Checked { file }
    };
    let loaded = load_bundle(path).and_then(|b| {
        let shared = bundle::shared_scenes(&b.samples, file);
        if shared.is_empty() || allow_shared_scenes {
            Ok((b, shared.len()))
        } else {
            Err(bundle::BundleError::Invalid(shared))
        }
    });
    let (bundle, shared) = match loaded {
        Ok(loaded) => loaded,
        Err(e) => {
            spinner.finish_and_clear();
            return Err(e.into());
        }
    };
    let service = open_service(config).await?;
    spinner.finish_and_clear();
    if shared > 0 {
        let (n, have) = if shared == 1 {
            ("scene", "has")
        } else {
            ("scenes", "have")
        };
        say!("note: {shared} {n} {have} samples in more than one split (--allow-shared-scenes)");
    }
    let bar = indicatif::ProgressBar::new(bundle.media.len() as u64).with_style(
        indicatif::ProgressStyle::with_template("copying media {bar:30} {pos}/{len} files")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let missing = bundle::referenced_media(&bundle)
        .into_iter()
        .filter(|p| !bundle.media.contains(p))
        .count();
    let version = service
        .import_bundle(path, &bundle, scenes, |_| bar.inc(1))
        .await
        .map_err(Failure::from)?;
    bar.finish_and_clear();
    if missing > 0 {
        say!("note: {missing} media paths the records name are not in the bundle");
    }
    let leaks = bundle::outcome_leaks(&bundle);
    if !leaks.is_empty() {
        let named: Vec<String> = leaks
            .iter()
            .take(3)
            .map(|l| {
                format!(
                    "{} (its next frame {}, listed by {})",
                    l.item, l.frame, l.shown_by
                )
            })
            .collect();
        let more = match leaks.len() {
            n if n > 3 => format!(", and {} more", n - 3),
            _ => String::new(),
        };
        say!(
            "warning: {} eval planning item{} outcome frame listed by another eval item, \
             which the server serves: {}{more}; see docs/data.md § Outcome frames",
            leaks.len(),
            if leaks.len() == 1 {
                " has its"
            } else {
                "s have their"
            },
            named.join(", ")
        );
    }
    say!(
        "{} samples, {} items, {} media files",
        bundle.samples.len(),
        bundle.items.len(),
        bundle.media.len()
    );
    if !version.current {
        say!(
            "note: `{id}` version `{v}` is not current: requests that name no version are still \
             served the current one; `chronograph benchmark promote {id} {v}` makes it current",
            id = version.benchmark,
            v = version.version
        );
    }
    println!("imported {} {}", version.benchmark, version.version);
    Ok(())
}

async fn phase(config: &Config, command: PhaseCommand) -> Result<(), Failure> {
    use crate::service::{BenchmarkRef, PhaseChange, PhaseSpec, PhaseView};
    let service = open_service(config).await?;
    let line = |p: &PhaseView| {
        format!(
            "{:<16} {:<9} {:<21} {:<21} {:<7} {}/day {} in all{}",
            p.name,
            format!("{:?}", p.state).to_lowercase(),
            p.opens_at,
            p.closes_at.as_deref().unwrap_or("never"),
            p.part.as_str(),
            p.eval_per_day,
            p.eval_total,
            p.ladder_step
                .map(|s| format!(", Ladder step {s}"))
                .unwrap_or_default()
        )
    };
    let target = |b: &str| BenchmarkRef::parse(b, None).map_err(Failure::from);
    match command {
        PhaseCommand::Add {
            benchmark,
            name,
            opens,
            closes,
            part,
            private_fraction,
            hide_board,
            per_day,
            total,
            ladder_step,
            finals,
        } => {
            let part = part
                .map(|p| p.parse().map_err(Failure::Failed))
                .transpose()?;
            let spec = PhaseSpec {
                name,
                opens_at: opens,
                closes_at: closes,
                part,
                private_fraction,
                board_shown: Some(!hide_board),
                eval_per_day: per_day,
                eval_total: total,
                ladder_step,
                finals,
            };
            let p = service.add_phase(&target(&benchmark)?, spec).await?;
            println!("{}", line(&p));
        }
        PhaseCommand::List { benchmark } => {
            for p in service.phases(&target(&benchmark)?).await? {
                println!("{}", line(&p));
            }
        }
        PhaseCommand::Close { benchmark, name } => {
            if let Some(p) = service
                .change_phase(&target(&benchmark)?, &name, PhaseChange::CloseNow)
                .await?
            {
                println!("{}", line(&p));
            }
        }
        PhaseCommand::Remove { benchmark, name } => {
            service
                .change_phase(&target(&benchmark)?, &name, PhaseChange::Remove)
                .await?;
            say!("removed phase `{name}`");
        }
        PhaseCommand::Final { benchmark, name } => {
            let ranking = service.final_ranking(&target(&benchmark)?, &name).await?;
            println!(
                "{}",
                serde_json::to_string_pretty(&ranking)
                    .map_err(|e| Failure::Failed(e.to_string()))?
            );
        }
    }
    service.store().close().await;
    Ok(())
}

fn demo(out: &Path, seed: u64) -> Result<(), Failure> {
    let spinner = indicatif::ProgressBar::new_spinner();
    spinner.set_message(format!("generating the demo benchmark (seed {seed})"));
    spinner.enable_steady_tick(std::time::Duration::from_millis(120));
    let bundle = crate::demo::generate(seed);
    spinner.set_message(format!("writing {}", out.display()));
    let written = crate::demo::write(&bundle, out);
    spinner.finish_and_clear();
    written.map_err(|e| Failure::Failed(format!("cannot write {}: {e}", out.display())))?;
    say!(
        "{} samples, {} items, {} frames, {} baselines",
        bundle.samples.len(),
        bundle.items.len(),
        bundle.media.len(),
        bundle.baselines.len()
    );
    println!(
        "wrote {} {} to {}",
        bundle.info.id,
        bundle.info.version,
        out.display()
    );
    Ok(())
}

async fn migrate_store(
    config: &Config,
    from: Option<String>,
    to: Option<String>,
) -> Result<(), Failure> {
    let named = |url: Option<String>| match url {
        Some(url) => Ok(Location::parse(&url)?),
        None => location(config),
    };
    if from.is_none() && to.is_none() {
        return Err(Failure::Failed(
            "name --from or --to (or both); the one left out is the configured database".into(),
        ));
    }
    let (from, to) = (named(from)?, named(to)?);
    if from == to {
        return Err(Failure::Failed(
            "--from and --to name the same store; name a new, empty one as --to".into(),
        ));
    }
    if let Location::Sqlite(path) = &from
        && !path.exists()
    {
        return Err(Failure::Failed(format!(
            "--from {}: there is no such database file",
            path.display()
        )));
    }
    // A server writing to the source would add what the copy misses: refuse while one runs.
    if let Location::Sqlite(path) = &from
        && let Ok(file) = std::fs::File::open(format!("{}.serve-lock", path.display()))
        && let Err(std::fs::TryLockError::WouldBlock) = file.try_lock()
    {
        return Err(Failure::Failed(format!(
            "a `chronograph serve` is running on {}: stop it first, so that nothing it stores \
             after the copy is lost",
            path.display()
        )));
    }
    let source = Store::connect(&from).await?;
    let target = Store::connect(&to).await?;
    let bar = indicatif::ProgressBar::new_spinner();
    let copied = source
        .copy_into(&target, |table, rows| {
            bar.set_message(format!("copying {table}: {rows} rows"));
            bar.tick();
        })
        .await;
    bar.finish_and_clear();
    source.close().await;
    target.close().await;
    let copied = copied?;
    for (table, rows) in &copied {
        say!("{table:<20} {rows:>8} rows");
    }
    say!(
        "copied {} into {}; point database.url at it",
        from.shown(),
        to.shown()
    );
    Ok(())
}

async fn rescore(config: &Config) -> Result<(), Failure> {
    let service = open_service(config).await?;
    let bar = indicatif::ProgressBar::new(0).with_style(
        indicatif::ProgressStyle::with_template("rescoring {bar:30} {pos}/{len} submissions")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let done = service
        .rescore(|done, total| {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        })
        .await?;
    bar.finish_and_clear();
    println!(
        "rescored {done} submissions with fingerprint {}",
        metrics::fingerprint(&config.metrics)
    );
    Ok(())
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

fn score(config: &Config, args: ScoreArgs) -> Result<(), Failure> {
    let bundle = load_bundle(&args.bundle)?;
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
                crate::json::RECORD,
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
    let mut stdout = std::io::stdout().lock();
    let printed = if args.json && (args.by.is_some() || args.lengths) {
        let mut out = serde_json::json!({ "row": scores.row });
        if let (Some(facet), Some(groups)) = (args.by, &groups) {
            out["by"] = serde_json::json!(facet);
            out["groups"] = serde_json::json!(groups);
        }
        if let Some(l) = &lengths {
            out["output"] = serde_json::json!(l);
        }
        writeln!(
            stdout,
            "{}",
            serde_json::to_string_pretty(&out).expect("rows serialize")
        )
    } else if args.json {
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
        .and_then(|()| match (args.by, &groups) {
            (Some(facet), Some(groups)) => {
                write!(stdout, "\nby {facet}\n{}", report::breakdown(facet, groups))
            }
            _ => Ok(()),
        })
        .and_then(|()| match &lengths {
            Some(l) => write!(stdout, "{}", report::output_lengths(l)),
            None => Ok(()),
        })
    };
    match printed {
        // A reader that stopped early (`| head`) is not a failure.
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => other.map_err(|e| Failure::Failed(format!("cannot write the output: {e}"))),
    }
}

#[cfg(test)]
mod tests {
    use super::{Error, Failure};

    /// An internal error reaches the operator's terminal with every cause, down to the
    /// operating system's words: `copying the media` alone said nothing of a full disk.
    #[test]
    fn an_internal_error_shows_its_whole_chain() {
        let disk = std::io::Error::from(std::io::ErrorKind::StorageFull);
        let bundle =
            crate::bundle::BundleError::write(std::path::Path::new("media/b/v/frames/0.png"), disk);
        let failure = Failure::from(Error::internal_while("copying the media", bundle));
        let Failure::Failed(text) = failure else {
            panic!("not a failure")
        };
        assert!(
            text.starts_with("copying the media: cannot write media/b/v/frames/0.png: "),
            "{text}"
        );
        assert!(text.ends_with("no storage space"), "{text}");
    }
}
