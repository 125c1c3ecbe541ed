//! The command line's arguments: clap's types for every command and its options. What a
//! command does lives in its own module beside this one; only the words a user types are here.

use crate::domain::{CoordMode, Split};
use clap::{Parser, Subcommand};
use std::path::PathBuf;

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
    Submit(Box<SubmitArgs>),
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

/// The arguments of `chronograph submit`.
#[derive(Debug, clap::Args)]
pub struct SubmitArgs {
    /// The predictions: JSON Lines, one record a line (docs/data.md § Predictions), or a JSON
    /// array; `-` reads standard input.
    pub predictions: PathBuf,
    /// The server's base URL.
    #[arg(
        long,
        env = "CHRONOGRAPH_SERVER",
        default_value = "http://127.0.0.1:8080"
    )]
    pub server: String,
    /// The team's token (`chronograph team create` printed it).
    #[arg(long, env = "CHRONOGRAPH_TOKEN", hide_env_values = true)]
    pub token: String,
    /// The benchmark (`id` or `id@version`) [default: the server's only benchmark].
    #[arg(long)]
    pub benchmark: Option<String>,
    #[arg(long, default_value = "eval")]
    pub split: Split,
    /// The model's name on the leaderboard.
    #[arg(long)]
    pub model: String,
    /// Shows the submission on the public leaderboard (it is private by default).
    #[arg(long)]
    pub public: bool,
    /// How the predictions write 2D points: norm01, rel1000 or pixels.
    #[arg(long, default_value = "norm01")]
    pub coord_mode: CoordMode,
    /// The parameter count, e.g. `7B`.
    #[arg(long)]
    pub params: Option<String>,
    /// The prompt style the completions answer: direct, think, graph, or your own.
    #[arg(long)]
    pub prompt_style: Option<String>,
    #[arg(long)]
    pub prompt_version: Option<String>,
    /// How frames were given: `protocol` (the items' own), or e.g. `8 frames, 2 fps`.
    #[arg(long)]
    pub frames_protocol: Option<String>,
    #[arg(long)]
    pub reasoning_effort: Option<String>,
    #[arg(long)]
    pub base_model: Option<String>,
    #[arg(long)]
    pub paper_url: Option<String>,
    #[arg(long)]
    pub code_url: Option<String>,
    #[arg(long)]
    pub notes: Option<String>,
    /// The Idempotency-Key [default: a new random one, printed]; pass the printed key again to
    /// retry a submission whose reply was lost without spending another slot.
    #[arg(long)]
    pub idempotency_key: Option<String>,
    /// Has the server read and check the submission (records, model, quota) without scoring or
    /// storing it: no quota is spent.
    #[arg(long)]
    pub dry_run: bool,
    /// Prints the server's reply as JSON instead of the table.
    #[arg(long)]
    pub json: bool,
}
