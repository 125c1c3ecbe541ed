//! `chronograph submit` (docs/server.md § Submitting from the command line): reads a
//! predictions file, sends it as gzip-compressed NDJSON with an Idempotency-Key it makes (and
//! prints) so that a retry never spends a second slot, and prints the reply as the Table 1 row
//! with its rank, its page and the quota left. `--dry-run` has the server check the submission
//! without scoring or storing it. The HTTP side is `crate::client`'s.

use super::{Failure, SubmitArgs};
use crate::bundle::FieldError;
use crate::client::{Client, ClientError};
use crate::domain::ModelInfo;
use crate::report;
use crate::service::{DryRunReply, SplitQuota, SubmitReply};
use flate2::Compression;
use flate2::write::GzEncoder;
use http::StatusCode;
use std::io::Write;
use std::path::Path;

impl From<ClientError> for Failure {
    fn from(e: ClientError) -> Self {
        match e {
            // A 4xx is the server refusing the request (a 422's details one a line, a quota's
            // or a permission's message), exit 2 as any refused input.
            ClientError::Refused { message, details } => Failure::Refused(
                message,
                details
                    .into_iter()
                    .map(|d| FieldError::new(d.record, 0, d.field, d.message))
                    .collect(),
            ),
            ClientError::Failed(message) => Failure::Failed(message),
        }
    }
}

pub(super) async fn submit(args: SubmitArgs) -> Result<(), Failure> {
    let records = read_records(&args.predictions)?;
    if records.is_empty() {
        return Err(Failure::Failed(format!(
            "{} holds no predictions: nothing was sent (an empty submission scores 0 and, on eval, \
             spends a slot)",
            args.predictions.display()
        )));
    }
    let model = model_of(&args);
    let client = Client::new(&args.server)?;
    let server = client.server();
    let benchmark = match &args.benchmark {
        Some(b) => b.clone(),
        None => client.only_benchmark().await?,
    };
    let body = ndjson_gzip(&args, &model, &records)?;
    let key = match &args.idempotency_key {
        Some(k) => k.clone(),
        None => new_key()?,
    };
    let what = if args.dry_run {
        "checking"
    } else {
        "submitting"
    };
    say!(
        "{what} {} predictions for {} `{}` on {benchmark} to {server}",
        records.len(),
        args.split,
        args.model
    );
    if !args.dry_run {
        say!(
            "idempotency key: {key}  (a retry with --idempotency-key {key} returns this submission \
             instead of spending another slot)"
        );
    }
    let (status, text) = client
        .submit(&benchmark, args.dry_run, &args.token, &key, body)
        .await?;
    if args.json {
        println!("{text}");
        Ok(())
    } else if args.dry_run {
        print_dry_run(&args, &text)
    } else {
        print_submitted(&args, server, status, &text)
    }
}

/// The model's card as the submission carries it.
fn model_of(args: &SubmitArgs) -> ModelInfo {
    ModelInfo {
        base_model: args.base_model.clone(),
        code_url: args.code_url.clone(),
        description: None,
        frames_protocol: args.frames_protocol.clone(),
        kind: None,
        name: args.model.clone(),
        notes: args.notes.clone(),
        paper_url: args.paper_url.clone(),
        params: args.params.clone(),
        prompt_style: args.prompt_style.clone(),
        prompt_version: args.prompt_version.clone(),
        reasoning_effort: args.reasoning_effort.clone(),
        url: None,
    }
}

/// A dry run's reply: what the server read, and the quota a real submission would spend.
fn print_dry_run(args: &SubmitArgs, text: &str) -> Result<(), Failure> {
    let reply: DryRunReply = serde_json::from_str(text)
        .map_err(|e| Failure::Failed(format!("the server's reply is not a dry run's: {e}")))?;
    println!(
        "the submission is valid: {} predictions for the {} items of {} ({} missing, which score 0); \
         nothing was scored or stored, no quota spent",
        reply.predictions, reply.items, args.split, reply.missing
    );
    println!("{}", quota_line(&reply.quota));
    Ok(())
}

/// A submission's reply: its Table 1 row, id, rank, page and the quota left.
fn print_submitted(
    args: &SubmitArgs,
    server: &str,
    status: StatusCode,
    text: &str,
) -> Result<(), Failure> {
    let reply: SubmitReply = serde_json::from_str(text)
        .map_err(|e| Failure::Failed(format!("the server's reply is not a submission's: {e}")))?;
    if status == StatusCode::OK {
        say!(
            "this key was used before: the reply is the first submission's, nothing new was stored"
        );
    }
    print!("{}", report::table1(&[(args.model.clone(), &reply.row)]));
    println!();
    println!("submission: {}", reply.id);
    match reply.rank {
        Some(rank) => println!("rank: {rank} on the {} leaderboard", args.split),
        None if !args.public => println!(
            "rank: none (private: `--public`, or PATCH /api/v1/submissions/{} {{\"public\": true}}, shows it)",
            reply.id
        ),
        // Public but not ranked: the team marked another submission as its entry for this
        // model name, or the board is hidden while a challenge phase runs.
        None => println!(
            "rank: none (public, but not ranked: your team's entry for `{}` is another submission \
             (PATCH /api/v1/submissions/{} {{\"entry\": true}} moves the mark to this one), or \
             the {} board is hidden while a challenge phase runs)",
            args.model, reply.id, args.split
        ),
    }
    println!("page: {server}{}", reply.page);
    println!("{}", quota_line(&reply.quota));
    Ok(())
}

/// The quota in one line.
fn quota_line(q: &SplitQuota) -> String {
    match (q.left_today, q.left_total) {
        (Some(today), Some(total)) => format!(
            "quota: {today} {} submission{} left today ({} made), {total} in all; the day resets at {}",
            q.split,
            if today == 1 { "" } else { "s" },
            q.used_today,
            q.resets_at
        ),
        _ => format!(
            "quota: {} submissions have no limit ({} made today, {} in all)",
            q.split, q.used_today, q.used_total
        ),
    }
}

/// The records of a predictions file: JSON Lines, or one JSON array. Each is checked to be a
/// JSON object here, naming its line; the server checks the rest.
fn read_records(path: &Path) -> Result<Vec<serde_json::Value>, Failure> {
    let text = if path.as_os_str() == "-" {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut std::io::stdin(), &mut s)
            .map_err(|e| Failure::Failed(format!("cannot read standard input: {e}")))?;
        s
    } else {
        std::fs::read_to_string(path)
            .map_err(|e| Failure::Failed(format!("cannot read {}: {e}", path.display())))?
    };
    let refused = |line: usize, message: String| {
        Failure::Refused(
            format!("{} is not a predictions file", path.display()),
            vec![FieldError::new(
                path.display().to_string(),
                line,
                "record",
                message,
            )],
        )
    };
    if text.trim_start().starts_with('[') {
        let values: Vec<serde_json::Value> =
            serde_json::from_str(&text).map_err(|e| refused(e.line(), e.to_string()))?;
        return Ok(values);
    }
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let value: serde_json::Value =
            serde_json::from_str(line).map_err(|e| refused(i + 1, e.to_string()))?;
        if !value.is_object() {
            return Err(refused(i + 1, "a record is a JSON object".into()));
        }
        out.push(value);
    }
    Ok(out)
}

/// The body: the metadata line, then one record a line, gzip-compressed.
fn ndjson_gzip(
    args: &SubmitArgs,
    model: &ModelInfo,
    records: &[serde_json::Value],
) -> Result<Vec<u8>, Failure> {
    let meta = serde_json::json!({
        "split": args.split,
        "model": model,
        "coord_mode": args.coord_mode,
        "public": args.public,
    });
    let fail = |e: std::io::Error| Failure::Failed(format!("cannot compress the body: {e}"));
    let mut gz = GzEncoder::new(Vec::new(), Compression::default());
    writeln!(gz, "{meta}").map_err(fail)?;
    for r in records {
        writeln!(gz, "{r}").map_err(fail)?;
    }
    gz.finish().map_err(fail)
}

fn new_key() -> Result<String, Failure> {
    let mut bytes = [0u8; 16];
    getrandom::fill(&mut bytes)
        .map_err(|e| Failure::Failed(format!("no randomness for the Idempotency-Key: {e}")))?;
    Ok(format!("cli-{}", hex::encode(bytes)))
}
