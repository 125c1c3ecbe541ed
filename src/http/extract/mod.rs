//! What handlers take from a request, refused in the one error shape: the bearer token, query
//! parameters (unknown ones refused, so a typo is not silently ignored), and bodies read within
//! the size limit and deadline, gunzipped when they say so, and parsed as strict JSON or NDJSON;
//! path parameters read in the same shape.

use super::error::ApiError;
use crate::error::{Detail, Error};
use crate::service::{Service, bearer_token};
use axum::body::Body;
use axum::extract::FromRequestParts;
use axum::http::{HeaderMap, header, request::Parts};
use serde_json::Value;
use std::collections::HashMap;
use std::future::Future;
use std::io::Read;
use std::str::FromStr;

/// The `Authorization: Bearer …` token, if the request has one.
pub struct Bearer(pub Option<String>);

impl<S: Send + Sync> FromRequestParts<S> for Bearer {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, _: &S) -> Result<Self, Self::Rejection> {
        let headers = parts.headers.get_all(header::AUTHORIZATION);
        Ok(Bearer(
            bearer_token(headers.iter().map(|v| v.as_bytes()))?.map(str::to_string),
        ))
    }
}

/// Path parameters, percent-decoded; one that is not UTF-8 once decoded (or otherwise cannot
/// be read) is a 400 in the error shape, not axum's plain-text rejection.
pub struct Path<T>(pub T);

impl<S: Send + Sync, T: serde::de::DeserializeOwned + Send> FromRequestParts<S> for Path<T> {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, Self::Rejection> {
        match axum::extract::Path::<T>::from_request_parts(parts, state).await {
            Ok(axum::extract::Path(value)) => Ok(Path(value)),
            Err(rejection) => {
                let text: String = rejection.body_text().chars().take(200).collect();
                Err(Error::BadRequest(format!("the path cannot be read: {text}")).into())
            }
        }
    }
}

/// Query parameters, each allowed name at most once.
pub struct Params(HashMap<String, String>);

impl<S: Send + Sync> FromRequestParts<S> for Params {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, _: &S) -> Result<Self, Self::Rejection> {
        let mut map = HashMap::new();
        if let Some(q) = parts.uri.query() {
            let pairs: Vec<(String, String)> = serde_urlencoded::from_str(q)
                .map_err(|e| Error::BadRequest(format!("malformed query string: {e}")))?;
            for (k, v) in pairs {
                if map.insert(k.clone(), v).is_some() {
                    return Err(
                        Error::BadRequest(format!("query parameter `{k}` is given twice")).into(),
                    );
                }
            }
        }
        Ok(Params(map))
    }
}

impl Params {
    /// Refuses parameters other than `allowed`.
    pub fn only(&self, allowed: &[&str]) -> Result<(), Error> {
        let mut unknown: Vec<&str> = self
            .0
            .keys()
            .map(String::as_str)
            .filter(|k| !allowed.contains(k))
            .collect();
        unknown.sort_unstable();
        match unknown.first() {
            None => Ok(()),
            Some(k) if allowed.is_empty() => Err(Error::BadRequest(format!(
                "unknown query parameter `{k}` (this route takes none)"
            ))),
            Some(k) => Err(Error::BadRequest(format!(
                "unknown query parameter `{k}` (this route takes {})",
                allowed
                    .iter()
                    .map(|a| format!("`{a}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ))),
        }
    }

    pub fn get(&self, name: &str) -> Option<&str> {
        self.0.get(name).map(String::as_str)
    }

    /// A parameter parsed with `FromStr`; a bad value is a 400 naming it.
    pub fn parse<T: FromStr>(&self, name: &str) -> Result<Option<T>, Error>
    where
        T::Err: std::fmt::Display,
    {
        self.get(name)
            .map(|v| {
                v.parse::<T>().map_err(|e| {
                    // The standard library's words for a bad number, in a client's.
                    let e = e.to_string();
                    let why = match e.as_str() {
                        "invalid digit found in string" => " is not a whole number 0 or more",
                        "number too large to fit in target type" => " is too large",
                        "cannot parse integer from empty string" => " is empty",
                        "invalid float literal" => " is not a number",
                        "provided string was not `true` or `false`" => " must be true or false",
                        _ => "",
                    };
                    if why.is_empty() {
                        Error::BadRequest(format!("query parameter `{name}`: {e}"))
                    } else {
                        Error::BadRequest(format!("query parameter `{name}`{why}"))
                    }
                })
            })
            .transpose()
    }
}

/// A request body that fails once `deadline` has passed, however slowly its bytes trickle in:
/// `server.body_timeout_s` bounds how long one request can hold its connection and memory. It
/// also fails when, after a grace period, its bytes arrive slower than a minimum rate (as
/// Apache's mod_reqtimeout `MinRate`: the body may take `grace` plus one second per
/// `min_rate` bytes received), so that a body trickled at a byte a second does not hold its
/// connection for the whole `body_timeout_s`.
pub struct Deadline {
    inner: Body,
    sleep: std::pin::Pin<Box<tokio::time::Sleep>>,
    rate: Option<RateCheck>,
}

/// The minimum rate a body's bytes must keep after its grace period.
pub struct MinRate {
    /// Bytes per second; 0 turns the check off.
    pub bytes_per_s: u64,
    pub grace: std::time::Duration,
}

struct RateCheck {
    bytes_per_s: u64,
    grace: std::time::Duration,
    started: tokio::time::Instant,
    received: u64,
    next: std::pin::Pin<Box<tokio::time::Sleep>>,
}

impl RateCheck {
    /// When the body is too slow unless more bytes arrive: `grace` plus a second per
    /// `bytes_per_s` received.
    fn due(&self) -> tokio::time::Instant {
        let earned =
            std::time::Duration::from_secs_f64(self.received as f64 / self.bytes_per_s as f64);
        self.started + self.grace + earned.min(std::time::Duration::from_secs(1 << 30))
    }
}

impl Deadline {
    pub fn new(inner: Body, timeout: std::time::Duration, rate: MinRate) -> Deadline {
        let started = tokio::time::Instant::now();
        Deadline {
            inner,
            sleep: Box::pin(tokio::time::sleep(timeout)),
            rate: (rate.bytes_per_s > 0).then(|| RateCheck {
                bytes_per_s: rate.bytes_per_s,
                grace: rate.grace,
                started,
                received: 0,
                next: Box::pin(tokio::time::sleep_until(started + rate.grace)),
            }),
        }
    }
}

/// The error a [`Deadline`] body ends with: past the deadline, or slower than the rate.
#[derive(Debug)]
pub enum BodyTimeout {
    Deadline,
    TooSlow,
}

impl std::fmt::Display for BodyTimeout {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            BodyTimeout::Deadline => "the request body did not arrive within server.body_timeout_s",
            BodyTimeout::TooSlow => {
                "the request body arrived slower than server.body_min_rate_bytes_s after its \
                 first server.body_rate_grace_s seconds"
            }
        })
    }
}

impl std::error::Error for BodyTimeout {}

impl http_body::Body for Deadline {
    type Data = bytes::Bytes;
    type Error = axum::BoxError;

    fn poll_frame(
        mut self: std::pin::Pin<&mut Self>,
        cx: &mut std::task::Context<'_>,
    ) -> std::task::Poll<Option<Result<http_body::Frame<Self::Data>, Self::Error>>> {
        let this = &mut *self;
        if this.sleep.as_mut().poll(cx).is_ready() && !this.inner.is_end_stream() {
            return std::task::Poll::Ready(Some(Err(Box::new(BodyTimeout::Deadline))));
        }
        if let Some(rate) = &mut this.rate {
            // The timer fires at the due time as of the last check; bytes received since then
            // move it on.
            while rate.next.as_mut().poll(cx).is_ready() {
                let due = rate.due();
                if tokio::time::Instant::now() >= due {
                    if this.inner.is_end_stream() {
                        break;
                    }
                    return std::task::Poll::Ready(Some(Err(Box::new(BodyTimeout::TooSlow))));
                }
                rate.next.as_mut().reset(due);
            }
        }
        let polled = std::pin::Pin::new(&mut this.inner)
            .poll_frame(cx)
            .map_err(Into::into);
        if let (Some(rate), std::task::Poll::Ready(Some(Ok(frame)))) = (&mut this.rate, &polled)
            && let Some(data) = frame.data_ref()
        {
            rate.received += data.len() as u64;
        }
        polled
    }

    fn is_end_stream(&self) -> bool {
        self.inner.is_end_stream()
    }

    fn size_hint(&self) -> http_body::SizeHint {
        self.inner.size_hint()
    }
}

/// A body error that is a [`Deadline`]'s.
fn timed_out(e: &axum::Error) -> Option<&BodyTimeout> {
    let mut source: Option<&(dyn std::error::Error + 'static)> = Some(e);
    while let Some(s) = source {
        if let Some(t) = s.downcast_ref::<BodyTimeout>() {
            return Some(t);
        }
        source = s.source();
    }
    None
}

/// Reads a body of at most `limit` bytes, decompressing it if it is gzip-encoded (and then
/// holding the decompressed size to the same limit, so that a small bomb cannot blow up).
pub async fn read_body(headers: &HeaderMap, body: Body, limit: usize) -> Result<Vec<u8>, Error> {
    let too_large = move || Error::TooLarge(format!("the body is larger than {} MiB", limit >> 20));
    // A declared length over the limit is refused at once, before a byte of the body is read.
    let declared = headers
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.trim().parse::<u64>().ok());
    if declared.is_some_and(|n| n > limit as u64) {
        return Err(too_large());
    }
    let raw = axum::body::to_bytes(body, limit)
        .await
        .map_err(|e| match timed_out(&e) {
            Some(t) => Error::Timeout(t.to_string()),
            None => too_large(),
        })?;
    let encoding = headers
        .get(header::CONTENT_ENCODING)
        .and_then(|v| v.to_str().ok())
        .map(|v| v.trim().to_ascii_lowercase());
    match encoding.as_deref() {
        None | Some("identity") => Ok(raw.to_vec()),
        // Decompressed on the blocking pool, whatever its size: a small body can stand for the
        // whole limit, and decoding 64 MiB held an async worker (and every request it would
        // have served) for a quarter of a second.
        Some("gzip") => tokio::task::spawn_blocking(move || {
            let mut out = Vec::new();
            flate2::read::GzDecoder::new(&raw[..])
                .take(limit as u64 + 1)
                .read_to_end(&mut out)
                .map_err(|e| Error::BadRequest(format!("the gzip body cannot be read: {e}")))?;
            if out.len() > limit {
                return Err(too_large());
            }
            Ok(out)
        })
        .await
        .map_err(Error::internal)?,
        Some(other) => Err(Error::BadRequest(format!(
            "Content-Encoding `{other}` is not supported (use gzip or none)"
        ))),
    }
}

/// The largest body parsed on the async worker that read it; larger ones are parsed on the
/// blocking pool (a 64 MiB JSON document takes about half a second to parse).
pub const INLINE_PARSE_BYTES: usize = 64 << 10;

/// Runs `parse` over a body of `size` bytes: inline when it is small, on the blocking pool
/// otherwise, so that a large body never holds an async worker.
pub async fn parse_off_worker<T: Send + 'static>(
    size: usize,
    parse: impl FnOnce() -> Result<T, Error> + Send + 'static,
) -> Result<T, Error> {
    if size <= INLINE_PARSE_BYTES {
        return parse();
    }
    tokio::task::spawn_blocking(parse)
        .await
        .map_err(Error::internal)?
}

/// The least bytes a JSON body spends on each value it holds. A parsed value takes some 30 to
/// 100 bytes of memory, so a body of short values (`[1,1,1,…]`, two bytes each) grew 35-fold
/// when parsed: 62 MB became 2.4 GB, and 60 KB of gzip did the same. Traces and records spend
/// some 20 to 30 bytes a value; one value per 8 bytes bounds a parsed body to a few times its
/// size.
pub const BYTES_PER_VALUE: usize = 8;

/// Refuses a body that holds more JSON values than `BYTES_PER_VALUE` allows (counted before
/// parsing, in one pass: the commas outside strings, which separate them; nesting is the
/// parser's to bound, at 127 levels).
fn check_values(bytes: &[u8]) -> Result<(), Error> {
    let allowed = (bytes.len() / BYTES_PER_VALUE).max(1 << 16);
    let (mut values, mut in_string, mut escaped) = (1usize, false, false);
    for &b in bytes {
        if in_string {
            match (escaped, b) {
                (true, _) => escaped = false,
                (false, b'\\') => escaped = true,
                (false, b'"') => in_string = false,
                _ => {}
            }
        } else {
            match b {
                b'"' => in_string = true,
                b',' => values += 1,
                _ => {}
            }
        }
    }
    if values > allowed {
        return Err(Error::TooLarge(format!(
            "the body holds about {values} JSON values in {} bytes; at most one value per \
             {BYTES_PER_VALUE} bytes is read",
            bytes.len()
        )));
    }
    Ok(())
}

/// Parses a body as one strict JSON document.
pub fn json_body(bytes: &[u8]) -> Result<Value, Error> {
    check_values(bytes)?;
    let text = std::str::from_utf8(bytes).map_err(|e| {
        Error::BadRequest(format!("the body is not UTF-8 (byte {})", e.valid_up_to()))
    })?;
    crate::json::parse_json(text).map_err(|e| {
        Error::BadRequest(format!(
            "the body is not valid JSON: {} (line {}, column {})",
            e.message, e.line, e.column
        ))
    })
}

/// Parses an NDJSON body: its non-blank lines, each a strict JSON document.
pub fn ndjson_body(bytes: &[u8]) -> Result<Vec<Value>, Error> {
    check_values(bytes)?;
    let text = std::str::from_utf8(bytes).map_err(|e| {
        Error::BadRequest(format!("the body is not UTF-8 (byte {})", e.valid_up_to()))
    })?;
    let mut values = Vec::new();
    let mut details = Vec::new();
    for (line, raw) in crate::json::json_lines(text) {
        match crate::json::parse_json(raw) {
            Ok(v) => values.push(v),
            Err(e) => details.push(Detail {
                record: format!("line {line}"),
                field: "record".into(),
                message: format!("not valid JSON: {} (column {})", e.message, e.column),
            }),
        }
    }
    if details.is_empty() {
        Ok(values)
    } else {
        Err(Error::BadRequest(format!(
            "the NDJSON body has lines that are not JSON: {}",
            details
                .iter()
                .map(|d| format!("{}: {}", d.record, d.message))
                .collect::<Vec<_>>()
                .join("; ")
        )))
    }
}

/// Deserializes a typed part of a request; a mismatch is a 422 naming the part.
pub fn typed<T: serde::de::DeserializeOwned>(value: Value, part: &str) -> Result<T, Error> {
    serde_json::from_value(value).map_err(|e| {
        Error::invalid(
            format!("the {part} is not of the expected shape"),
            vec![Detail {
                record: part.into(),
                field: part.into(),
                message: in_json_words(&e.to_string()),
            }],
        )
    })
}

/// A serde message in the words of JSON: serde names the Rust type it wanted (`expected struct
/// SubmissionMeta`), which tells a client nothing it can act on.
pub fn in_json_words(message: &str) -> String {
    static RUST_TYPE: std::sync::LazyLock<regex::Regex> = std::sync::LazyLock::new(|| {
        regex::Regex::new(r"(expected )?\b(untagged enum|tuple struct|unit struct|struct|enum) [A-Z][A-Za-z0-9_]*")
            .expect("a valid pattern")
    });
    RUST_TYPE
        .replace_all(message, |c: &regex::Captures<'_>| {
            let expected = if c.get(1).is_some() { "expected " } else { "" };
            let words = match &c[2] {
                "tuple struct" => "an array",
                "unit struct" => "null",
                "struct" => "a JSON object",
                "untagged enum" => "the accepted shapes",
                _ => "one of the accepted values",
            };
            format!("{expected}{words}")
        })
        .into_owned()
}

/// The largest body a request may have, `server.body_limit_mb`.
pub fn body_limit(s: &Service) -> usize {
    (s.config().server.body_limit_mb as usize).saturating_mul(1 << 20)
}

/// A JSON body read within the limit and converted to `T`; `part` names it in errors.
pub async fn typed_body<T: serde::de::DeserializeOwned + Send + 'static>(
    s: &Service,
    headers: &HeaderMap,
    body: Body,
    part: &'static str,
) -> Result<T, Error> {
    let bytes = read_body(headers, body, body_limit(s)).await?;
    parse_off_worker(bytes.len(), move || typed(json_body(&bytes)?, part)).await
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_body_of_short_values_is_refused_before_it_is_parsed() {
        let numbers = format!("[{}1]", "1,".repeat(1 << 17));
        assert!(super::json_body(numbers.as_bytes()).is_err());
        // The same count inside a string is one value.
        let text = format!("[\"{}\"]", "1,".repeat(1 << 17));
        assert!(super::json_body(text.as_bytes()).is_ok());
        let escaped = format!("[\"\\\"{}\"]", "1,".repeat(1 << 17));
        assert!(super::json_body(escaped.as_bytes()).is_ok());
    }

    #[test]
    fn serde_messages_name_no_rust_type() {
        assert_eq!(
            super::in_json_words(
                "invalid type: string \"x\", expected struct SubmissionMeta at line 1"
            ),
            "invalid type: string \"x\", expected a JSON object at line 1"
        );
        assert_eq!(
            super::in_json_words("data did not match any variant of untagged enum Body"),
            "data did not match any variant of the accepted shapes"
        );
        assert_eq!(
            super::in_json_words("invalid type: map, expected enum CoordMode"),
            "invalid type: map, expected one of the accepted values"
        );
        assert_eq!(
            super::in_json_words("missing field `split`"),
            "missing field `split`"
        );
    }
}
