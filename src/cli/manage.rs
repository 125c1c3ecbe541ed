//! The management of a deployment, beside a running server or without one: teams and their
//! tokens, benchmark versions, challenge phases, the leaderboard, `backup` and `rescore`. Each
//! opens the configured store and goes through the service, as the server does.

use super::{BenchmarkCommand, BoardFormat, Failure, PhaseCommand, TeamCommand, TokenCommand};
use crate::config::Config;
use crate::domain::Split;
use crate::metrics;
use crate::report;
use crate::service::{BenchmarkRef, BoardFilter, Leaderboard, PhaseView, Scope, Service};
use crate::store::{Location, Store};
use std::path::Path;

/// The database the configuration names (`database.url`, else `database.path`).
pub(super) fn location(config: &Config) -> Result<Location, Failure> {
    config.database.location().map_err(Failure::Failed)
}

pub(super) async fn open_service(config: &Config) -> Result<Service, Failure> {
    let store =
        Store::connect_with_progress(&location(config)?, &crate::app::tell_progress).await?;
    Ok(Service::new(store, config.clone()))
}

/// `backup`: a consistent copy (`VACUUM INTO`), checked before it is said to be written.
pub(super) async fn backup(config: &Config, out: &Path) -> Result<(), Failure> {
    let service = open_service(config).await?;
    service.backup(out).await?;
    let check = Store::integrity_check_file(out).await?;
    if check != "ok" {
        return Err(Failure::Failed(format!(
            "the backup {} failed its integrity check: {check}",
            out.display()
        )));
    }
    let bytes = std::fs::metadata(out).map(|m| m.len()).unwrap_or(0);
    say!(
        "backup written to {} ({:.1} MB, integrity ok)",
        out.display(),
        bytes as f64 / 1e6
    );
    Ok(())
}

pub(super) async fn team(config: &Config, command: TeamCommand) -> Result<(), Failure> {
    match command {
        TeamCommand::Create { name } => {
            // Named, with whether it is new: run in another folder, the command used to make a
            // database of its own in silence and print a token the server then refused.
            let (shown, existed) = match location(config)? {
                Location::Sqlite(db) => (
                    std::path::absolute(&db)
                        .unwrap_or_else(|_| db.clone())
                        .display()
                        .to_string(),
                    db.exists(),
                ),
                postgres @ Location::Postgres(_) => (postgres.shown(), true),
            };
            let service = open_service(config).await?;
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
        }
        TeamCommand::List => {
            let service = open_service(config).await?;
            let teams = service.teams().await?;
            println!("{:<32} created", "team");
            for t in teams {
                println!("{:<32} {}", t.name, t.created_at);
            }
        }
    }
    Ok(())
}

pub(super) async fn token(config: &Config, command: TokenCommand) -> Result<(), Failure> {
    match command {
        TokenCommand::Rotate { name, scope: None } => {
            let service = open_service(config).await?;
            let token = service.rotate_token(&name).await?;
            println!("{token}");
            say!("team `{name}` has a new token; the old one no longer works");
        }
        TokenCommand::Rotate {
            name,
            scope: Some(scope),
        } => {
            let service = open_service(config).await?;
            let scope = scope.parse().map_err(Failure::Failed)?;
            let (revoked, token) = service.rotate_scoped_tokens(&name, scope).await?;
            println!("{token}");
            say!(
                "team `{name}` has a new {} token; {revoked} earlier one(s) no longer work",
                scope.as_str()
            );
        }
        TokenCommand::Create { name, scope } => {
            let service = open_service(config).await?;
            let scope: Scope = scope.parse().map_err(Failure::Failed)?;
            let token = service.create_scoped_token(&name, scope).await?;
            println!("{token}");
            say!(
                "team `{name}` has a new {} token (for RewardService and /get_reward only); \
                 keep it, it is not shown again",
                scope.as_str()
            );
        }
    }
    Ok(())
}

pub(super) async fn benchmark(config: &Config, command: BenchmarkCommand) -> Result<(), Failure> {
    let service = open_service(config).await?;
    match command {
        BenchmarkCommand::Promote { id, version } => {
            let v = service.promote(&id, &version).await?;
            println!("{} {}", v.benchmark, v.version);
            say!(
                "`{id}` version `{version}` is current: requests that name no version are \
                 served it from now on"
            );
        }
        BenchmarkCommand::List => {
            println!(
                "{:<24} {:<16} {:<8} items",
                "benchmark", "version", "current"
            );
            for b in service.benchmarks().await? {
                let items: u64 = b.splits.values().sum();
                let mark = if b.current { "yes" } else { "" };
                println!("{:<24} {:<16} {:<8} {items}", b.id, b.version, mark);
            }
        }
    }
    Ok(())
}

pub(super) async fn rescore(config: &Config) -> Result<(), Failure> {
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

/// A phase in one line: its name, state, window, part, quotas and Ladder step.
fn phase_line(p: &PhaseView) -> String {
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
}

pub(super) async fn phase(config: &Config, command: PhaseCommand) -> Result<(), Failure> {
    use crate::service::{PhaseChange, PhaseSpec};
    let service = open_service(config).await?;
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
            println!("{}", phase_line(&p));
        }
        PhaseCommand::List { benchmark } => {
            for p in service.phases(&target(&benchmark)?).await? {
                println!("{}", phase_line(&p));
            }
        }
        PhaseCommand::Close { benchmark, name } => {
            if let Some(p) = service
                .change_phase(&target(&benchmark)?, &name, PhaseChange::CloseNow)
                .await?
            {
                println!("{}", phase_line(&p));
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
    service.close().await;
    Ok(())
}

/// `leaderboard`: a board printed as Table 1, or exported as CSV, Markdown or LaTeX.
pub(super) async fn leaderboard(
    config: &Config,
    benchmark: Option<String>,
    split: Split,
    format: BoardFormat,
) -> Result<(), Failure> {
    let service = open_service(config).await?;
    let benchmark = match benchmark {
        Some(b) => b,
        None => only_benchmark(&service).await?,
    };
    let board = service
        .leaderboard(
            &BenchmarkRef::parse(&benchmark, None)?,
            split,
            BoardFilter::default(),
        )
        .await?;
    let text = match format {
        BoardFormat::Table => board_table(&board),
        BoardFormat::Csv => report::board_csv(&board),
        BoardFormat::Md => report::board_markdown(&board),
        BoardFormat::Latex => report::board_latex(&board),
    };
    print!("{text}");
    Ok(())
}

/// The benchmark when one is imported (of any number of versions).
async fn only_benchmark(service: &Service) -> Result<String, Failure> {
    let mut ids: Vec<String> = service
        .benchmarks()
        .await?
        .into_iter()
        .map(|b| b.id)
        .collect();
    ids.dedup();
    match ids.as_slice() {
        [one] => Ok(one.clone()),
        [] => Err(Failure::Failed("no benchmark is imported".into())),
        _ => Err(Failure::Failed(format!(
            "several benchmarks are imported ({}): name one with --benchmark",
            ids.join(", ")
        ))),
    }
}

/// The board as Table 1 in plain text, each row labelled with its rank and model.
fn board_table(board: &Leaderboard) -> String {
    let rows: Vec<(String, &crate::domain::Row)> = board
        .rows
        .iter()
        .map(|r| {
            // Names stored before control characters were refused may hold them: none
            // reaches the terminal.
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
