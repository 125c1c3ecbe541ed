//! `chronograph submit`: the command line's HTTP client of a running server (hyper's client,
//! rustls with the ring provider for https) (docs/server.md §
//! Submitting from the command line). It reads a predictions file, sends it as gzip-compressed
//! NDJSON with an Idempotency-Key it makes (and prints) so that a retry never spends a second
//! slot, shows the upload as a progress bar, and prints the reply as the Table 1 row with its
//! rank, its page and the quota left. `--dry-run` has the server check the submission without
//! scoring or storing it.

use crate::cli::Failure;
use crate::domain::{CoordMode, ModelInfo, Split};
use crate::error::Detail;
use crate::report;
use crate::service::{DryRunReply, SplitQuota, SubmitReply};
use bytes::Bytes;
use clap::Args;
use flate2::Compression;
use flate2::write::GzEncoder;
use http::StatusCode;
use http_body_util::combinators::BoxBody;
use http_body_util::{BodyExt, StreamBody};
use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

const USER_AGENT: &str = concat!("chronograph/", env!("CARGO_PKG_VERSION"));

/// The arguments of `chronograph submit`.
#[derive(Debug, Args)]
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

/// How long one attempt may take: a full eval submission is scored before the reply.
const TIMEOUT: Duration = Duration::from_secs(600);
/// Attempts on a lost connection or a 502/503/504, with the same key.
const ATTEMPTS: u32 = 3;

pub async fn submit(args: SubmitArgs) -> Result<(), Failure> {
    let server = args.server.trim_end_matches('/').to_string();
    let records = read_records(&args.predictions)?;
    if records.is_empty() {
        return Err(Failure::Failed(format!(
            "{} holds no predictions: nothing was sent (an empty submission scores 0 and, on eval, \
             spends a slot)",
            args.predictions.display()
        )));
    }
    let model = ModelInfo {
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
    };
    let client = http_client()?;
    let benchmark = match &args.benchmark {
        Some(b) => b.clone(),
        None => only_benchmark(&client, &server).await?,
    };
    let body = ndjson_gzip(&args, &model, &records)?;
    let key = match &args.idempotency_key {
        Some(k) => k.clone(),
        None => new_key()?,
    };
    let url = format!(
        "{server}/api/v1/benchmarks/{}/submissions{}",
        encode_segment(&benchmark),
        if args.dry_run { "?dry_run=true" } else { "" }
    );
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
    let (status, text) = send(&client, &url, &args.token, &key, body).await?;
    if !status.is_success() {
        return Err(refusal(status, &text));
    }
    if args.json {
        println!("{text}");
        return Ok(());
    }
    if args.dry_run {
        let reply: DryRunReply = serde_json::from_str(&text)
            .map_err(|e| Failure::Failed(format!("the server's reply is not a dry run's: {e}")))?;
        println!(
            "the submission is valid: {} predictions for the {} items of {} ({} missing, which score 0); \
             nothing was scored or stored, no quota spent",
            reply.predictions, reply.items, args.split, reply.missing
        );
        println!("{}", quota_line(&reply.quota));
        return Ok(());
    }
    let reply: SubmitReply = serde_json::from_str(&text)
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
fn read_records(path: &PathBuf) -> Result<Vec<serde_json::Value>, Failure> {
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
            vec![crate::bundle::FieldError::new(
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

/// A path segment, percent-encoded.
fn encode_segment(s: &str) -> String {
    s.bytes()
        .map(|b| match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'.' | b'_' | b'~' | b'@' => {
                (b as char).to_string()
            }
            _ => format!("%{b:02X}"),
        })
        .collect()
}

/// The client: http and https (rustls, ring, the platform's roots), HTTP/1.1 and HTTP/2.
type HttpClient = hyper_util::client::legacy::Client<
    hyper_rustls::HttpsConnector<hyper_util::client::legacy::connect::HttpConnector>,
    BoxBody<Bytes, std::io::Error>,
>;

fn http_client() -> Result<HttpClient, Failure> {
    // ring: rustls now prefers aws-lc-rs (for its post-quantum key exchange), whose C library
    // takes minutes of CPU to build and CMake on some platforms.
    #[allow(deprecated)]
    let provider = std::sync::Arc::new(rustls::crypto::ring::default_provider());
    let https = hyper_rustls::HttpsConnectorBuilder::new()
        .with_provider_and_native_roots(provider)
        .map_err(|e| Failure::Failed(format!("cannot read the platform's certificates: {e}")))?
        .https_or_http()
        .enable_http1()
        .enable_http2()
        .build();
    Ok(
        hyper_util::client::legacy::Client::builder(hyper_util::rt::TokioExecutor::new())
            .build(https),
    )
}

/// One request: its status and body as text, within `TIMEOUT`.
async fn request(
    client: &HttpClient,
    request: http::Request<BoxBody<Bytes, std::io::Error>>,
) -> Result<(StatusCode, String), String> {
    let url = request.uri().to_string();
    let reply = tokio::time::timeout(TIMEOUT, client.request(request))
        .await
        .map_err(|_| format!("{url} did not answer in {} s", TIMEOUT.as_secs()))?
        .map_err(|e| format!("cannot reach {url}: {e}"))?;
    let status = reply.status();
    let body = tokio::time::timeout(TIMEOUT, reply.into_body().collect())
        .await
        .map_err(|_| format!("{url} did not finish its reply in {} s", TIMEOUT.as_secs()))?
        .map_err(|e| format!("{url}: the reply was cut: {e}"))?
        .to_bytes();
    Ok((status, String::from_utf8_lossy(&body).into_owned()))
}

/// Sends the body with a progress bar of the bytes uploaded; retries a lost connection and a
/// 502, 503 or 504 with the same key, so that at most one submission is stored.
async fn send(
    client: &HttpClient,
    url: &str,
    token: &str,
    key: &str,
    body: Vec<u8>,
) -> Result<(StatusCode, String), Failure> {
    let body = Bytes::from(body);
    let mut last = String::new();
    for attempt in 1..=ATTEMPTS {
        let bar = indicatif::ProgressBar::new(body.len() as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{msg} [{bar:30}] {binary_bytes}/{binary_total_bytes}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        bar.set_message("uploading");
        let chunks: Vec<Bytes> = body.chunks(64 * 1024).map(|c| body.slice_ref(c)).collect();
        let progress = bar.clone();
        let frames = tokio_stream::iter(chunks.into_iter().map(move |c| {
            progress.inc(c.len() as u64);
            if progress.position() >= progress.length().unwrap_or(0) {
                progress.set_message("scoring on the server");
            }
            Ok::<_, std::io::Error>(hyper::body::Frame::data(c))
        }));
        let built = http::Request::post(url)
            .header(http::header::AUTHORIZATION, format!("Bearer {token}"))
            .header("idempotency-key", key)
            .header(http::header::CONTENT_TYPE, "application/x-ndjson")
            .header(http::header::CONTENT_ENCODING, "gzip")
            .header(http::header::USER_AGENT, USER_AGENT)
            .body(BoxBody::new(StreamBody::new(frames)))
            .map_err(|e| Failure::Failed(format!("{url} is no URL to send to: {e}")))?;
        match request(client, built).await {
            Ok((status, text)) => {
                bar.finish_and_clear();
                if matches!(status.as_u16(), 502..=504) && attempt < ATTEMPTS {
                    say!(
                        "the server answered {status}; retrying with the same key ({attempt}/{ATTEMPTS})"
                    );
                    tokio::time::sleep(Duration::from_secs(u64::from(attempt) * 2)).await;
                    continue;
                }
                return Ok((status, text));
            }
            Err(e) => {
                bar.finish_and_clear();
                last = e;
                if attempt < ATTEMPTS {
                    say!("{last}; retrying with the same key ({attempt}/{ATTEMPTS})");
                    tokio::time::sleep(Duration::from_secs(u64::from(attempt) * 2)).await;
                }
            }
        }
    }
    Err(Failure::Failed(last))
}

/// The benchmark when the server has one.
async fn only_benchmark(client: &HttpClient, server: &str) -> Result<String, Failure> {
    #[derive(serde::Deserialize)]
    struct Listed {
        benchmarks: Vec<Summary>,
    }
    #[derive(serde::Deserialize)]
    struct Summary {
        id: String,
    }
    let url = format!("{server}/api/v1/benchmarks");
    let get = http::Request::get(&url)
        .header(http::header::USER_AGENT, USER_AGENT)
        .body(BoxBody::new(
            http_body_util::Empty::<Bytes>::new().map_err(|never| match never {}),
        ))
        .map_err(|e| Failure::Failed(format!("{url} is no URL to ask: {e}")))?;
    let (status, text) = request(client, get).await.map_err(Failure::Failed)?;
    if !status.is_success() {
        return Err(refusal(status, &text));
    }
    let listed: Listed = serde_json::from_str(&text)
        .map_err(|e| Failure::Failed(format!("{url} did not answer a benchmark list: {e}")))?;
    // The list has a line per version: one benchmark id of several versions is one benchmark,
    // served its current version when no version is named (a probe was told "2 benchmarks
    // (chronograph-demo, chronograph-demo)").
    let mut ids: Vec<&str> = listed.benchmarks.iter().map(|b| b.id.as_str()).collect();
    ids.sort_unstable();
    ids.dedup();
    match ids.as_slice() {
        [one] => Ok((*one).to_string()),
        [] => Err(Failure::Failed(format!("{server} serves no benchmark yet"))),
        many => Err(Failure::Failed(format!(
            "{server} serves {} benchmarks ({}): name one with --benchmark",
            many.len(),
            many.join(", ")
        ))),
    }
}

/// A refused request as the command line reports it: a 4xx is the server refusing the request
/// (a 422's details one a line, a quota's or a permission's message), exit 2 as any refused
/// input; a 5xx or an answer that is not the error shape is a failure, exit 1.
fn refusal(status: StatusCode, text: &str) -> Failure {
    #[derive(serde::Deserialize)]
    struct Body {
        error: Inner,
    }
    #[derive(serde::Deserialize)]
    struct Inner {
        message: String,
        #[serde(default)]
        details: Vec<Detail>,
    }
    match serde_json::from_str::<Body>(text) {
        Ok(Body { error }) if status.is_client_error() => Failure::Refused(
            format!(
                "the server refused the request ({}): {}",
                status.as_u16(),
                error.message
            ),
            error
                .details
                .into_iter()
                .map(|d| crate::bundle::FieldError::new(d.record, 0, d.field, d.message))
                .collect(),
        ),
        Ok(Body { error }) => {
            Failure::Failed(format!("the server answered {status}: {}", error.message))
        }
        Err(_) => Failure::Failed(format!(
            "the server answered {status}: {}",
            text.chars().take(500).collect::<String>()
        )),
    }
}
