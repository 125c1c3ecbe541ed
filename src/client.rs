//! The command line's HTTP client of a running server (hyper's client, rustls with the ring
//! provider for https), which `chronograph submit` uses (docs/server.md § Submitting from the
//! command line). It sends a submission's body with its Idempotency-Key and a progress bar of
//! the upload, retries a lost connection or a 502/503/504 with the same key (so that at most one
//! submission is stored), and reads a refusal in the server's error shape. It knows the server
//! by its HTTP API alone and the command line not at all: what it reports is a `ClientError`.

use crate::error::Detail;
use bytes::Bytes;
use http::StatusCode;
use http_body_util::combinators::BoxBody;
use http_body_util::{BodyExt, StreamBody};
use std::time::Duration;

const USER_AGENT: &str = concat!("chronograph/", env!("CARGO_PKG_VERSION"));

/// How long one attempt may take: a full eval submission is scored before the reply.
const TIMEOUT: Duration = Duration::from_secs(600);
/// Attempts on a lost connection or a 502/503/504, with the same key.
const ATTEMPTS: u32 = 3;

/// Why a request to the server came to nothing.
#[derive(Debug)]
pub enum ClientError {
    /// The server refused the request (a 4xx in its error shape): what it said, and the
    /// details of a 422 one per record and field.
    Refused {
        message: String,
        details: Vec<Detail>,
    },
    /// Anything else: no connection, no certificates, a 5xx, a reply that is not the error
    /// shape.
    Failed(String),
}

/// A client of one server.
pub struct Client {
    http: HttpClient,
    /// The server's base URL, without a trailing `/`.
    server: String,
}

impl Client {
    /// A client of the server at `server` (its base URL; a trailing `/` is dropped).
    pub fn new(server: &str) -> Result<Client, ClientError> {
        Ok(Client {
            http: http_client()?,
            server: server.trim_end_matches('/').to_string(),
        })
    }

    /// The server's base URL, as requests are sent to it.
    pub fn server(&self) -> &str {
        &self.server
    }

    /// The benchmark when the server has one.
    pub async fn only_benchmark(&self) -> Result<String, ClientError> {
        only_benchmark(&self.http, &self.server).await
    }

    /// Posts a submission's body (gzip-compressed NDJSON) to `benchmark` (`id` or
    /// `id@version`); with `dry_run` the server only checks it. The status (201 for a new
    /// submission, 200 for the one this key stored before) and the reply's text, or the
    /// server's refusal.
    pub async fn submit(
        &self,
        benchmark: &str,
        dry_run: bool,
        token: &str,
        key: &str,
        body: Vec<u8>,
    ) -> Result<(StatusCode, String), ClientError> {
        let url = format!(
            "{}/api/v1/benchmarks/{}/submissions{}",
            self.server,
            encode_segment(benchmark),
            if dry_run { "?dry_run=true" } else { "" }
        );
        let (status, text) = send(&self.http, &url, token, key, body).await?;
        if !status.is_success() {
            return Err(refusal(status, &text));
        }
        Ok((status, text))
    }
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

fn http_client() -> Result<HttpClient, ClientError> {
    // ring: rustls now prefers aws-lc-rs (for its post-quantum key exchange), whose C library
    // takes minutes of CPU to build and CMake on some platforms.
    #[allow(deprecated)]
    let provider = std::sync::Arc::new(rustls::crypto::ring::default_provider());
    let https = hyper_rustls::HttpsConnectorBuilder::new()
        .with_provider_and_native_roots(provider)
        .map_err(|e| ClientError::Failed(format!("cannot read the platform's certificates: {e}")))?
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
) -> Result<(StatusCode, String), ClientError> {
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
            .map_err(|e| ClientError::Failed(format!("{url} is no URL to send to: {e}")))?;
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
    Err(ClientError::Failed(last))
}

/// The benchmark when the server has one.
async fn only_benchmark(client: &HttpClient, server: &str) -> Result<String, ClientError> {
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
        .map_err(|e| ClientError::Failed(format!("{url} is no URL to ask: {e}")))?;
    let (status, text) = request(client, get).await.map_err(ClientError::Failed)?;
    if !status.is_success() {
        return Err(refusal(status, &text));
    }
    let listed: Listed = serde_json::from_str(&text)
        .map_err(|e| ClientError::Failed(format!("{url} did not answer a benchmark list: {e}")))?;
    // The list has a line per version: one benchmark id of several versions is one benchmark,
    // served its current version when no version is named (a probe was told "2 benchmarks
    // (chronograph-demo, chronograph-demo)").
    let mut ids: Vec<&str> = listed.benchmarks.iter().map(|b| b.id.as_str()).collect();
    ids.sort_unstable();
    ids.dedup();
    match ids.as_slice() {
        [one] => Ok((*one).to_string()),
        [] => Err(ClientError::Failed(format!(
            "{server} serves no benchmark yet"
        ))),
        many => Err(ClientError::Failed(format!(
            "{server} serves {} benchmarks ({}): name one with --benchmark",
            many.len(),
            many.join(", ")
        ))),
    }
}

/// A refused request as the command line reports it: a 4xx is the server refusing the request
/// (a 422's details one a line, a quota's or a permission's message), exit 2 as any refused
/// input; a 5xx or an answer that is not the error shape is a failure, exit 1.
fn refusal(status: StatusCode, text: &str) -> ClientError {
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
        Ok(Body { error }) if status.is_client_error() => ClientError::Refused {
            message: format!(
                "the server refused the request ({}): {}",
                status.as_u16(),
                error.message
            ),
            details: error.details,
        },
        Ok(Body { error }) => {
            ClientError::Failed(format!("the server answered {status}: {}", error.message))
        }
        Err(_) => ClientError::Failed(format!(
            "the server answered {status}: {}",
            text.chars().take(500).collect::<String>()
        )),
    }
}
