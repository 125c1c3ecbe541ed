//! The command line (docs/server.md): the arguments (`args`), one module per kind of command,
//! and the dispatch below, which loads the configuration, sets up logging and runs the command
//! asked for. Exit status 0 on success, 2 when the input was refused (an invalid bundle or
//! submission), 1 on any other failure.
//!
//! The commands: `serve` (the application, `crate::app`); the offline ones, which need no
//! database (`offline`: `demo`, `prompt`, `export`; `score`); the ones that bring data into a
//! store (`import`: `import`, `migrate-store`); the management of a deployment (`manage`: teams,
//! tokens, benchmark versions, phases, leaderboards, `backup`, `rescore`); and `submit`, the
//! client of a running server.

mod args;
mod import;
mod manage;
mod offline;
mod score;
mod serve;
mod submit;

pub use args::*;

use crate::bundle::{BundleError, FieldError};
use crate::config::{Config, LogConfig};
use crate::error::Error;
use clap::Parser;
use std::path::Path;
use std::process::ExitCode;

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
    let config = load_config(cli.config.as_deref())?;
    crate::server::init_tracing(&command_log(&config.log, &cli.command));
    match cli.command {
        Command::Score(args) => score::score(&config, args),
        Command::Export(args) => offline::export(&args),
        Command::Demo { out, seed } => offline::demo(&out, seed),
        Command::Prompt {
            bundle,
            item,
            style,
            coord_mode,
            json,
        } => offline::prompt(&bundle, &item, style, coord_mode, json),
        other => {
            let runtime = tokio::runtime::Runtime::new()
                .map_err(|e| Failure::Failed(format!("cannot start the runtime: {e}")))?;
            runtime.block_on(execute_async(config, other))
        }
    }
}

/// The configuration `--config` names, else `config.toml` where there is one, else the
/// defaults.
fn load_config(path: Option<&Path>) -> Result<Config, Failure> {
    match path {
        // A file asked for by name that is not there is a mistake, not a wish for defaults:
        // a typo would otherwise serve another database than the one meant.
        Some(path) if !path.is_file() => Err(format!(
            "configuration: {} is not a file (--config names a file that must exist; \
             without --config, config.toml is read where there is one)",
            path.display()
        )),
        Some(path) => Config::load(path),
        None => Config::load(Path::new("config.toml")),
    }
    .map_err(Failure::Failed)
}

/// How a command logs. Every command does, so that a warning or an error of a use case it runs
/// (a failed group of submissions, a media root that cannot be swept) reaches the operator as
/// it would a server's log. A command other than `serve` says itself what it did, so at the
/// default level (`info`) the use cases' info events, meant for a server's log ("phase
/// added"), are left out: `warn`. Any other level is kept as it is.
fn command_log(log: &LogConfig, command: &Command) -> LogConfig {
    match command {
        Command::Serve => log.clone(),
        _ if log.level == LogConfig::default().level => LogConfig {
            level: "warn".into(),
            ..log.clone()
        },
        _ => log.clone(),
    }
}

/// The commands that run on the async runtime: every one that opens a store or a connection.
async fn execute_async(config: Config, command: Command) -> Result<(), Failure> {
    match command {
        Command::Score(_) | Command::Export(_) | Command::Demo { .. } | Command::Prompt { .. } => {
            unreachable!("run without a runtime")
        }
        Command::Serve => serve::serve(config).await,
        Command::Submit(args) => submit::submit(*args).await,
        Command::Import {
            bundle,
            allow_shared_scenes,
        } => import::import(&config, &bundle, allow_shared_scenes).await,
        Command::MigrateStore { from, to } => import::migrate_store(&config, from, to).await,
        Command::Rescore => manage::rescore(&config).await,
        Command::Backup { out } => manage::backup(&config, &out).await,
        Command::Team(command) => manage::team(&config, command).await,
        Command::Token(command) => manage::token(&config, command).await,
        Command::Benchmark(command) => manage::benchmark(&config, command).await,
        Command::Phase(command) => manage::phase(&config, command).await,
        Command::Leaderboard {
            benchmark,
            split,
            format,
        } => manage::leaderboard(&config, benchmark, split, format).await,
    }
}

impl From<crate::store::StoreError> for Failure {
    fn from(e: crate::store::StoreError) -> Self {
        Failure::from(Error::from(e))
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

/// Prints a command's result on standard output. A reader that stopped early (`| head`) is
/// not a failure: the one place where a closed pipe is let go.
fn print_out(
    write: impl FnOnce(&mut std::io::StdoutLock<'static>) -> std::io::Result<()>,
) -> Result<(), Failure> {
    match write(&mut std::io::stdout().lock()) {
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
