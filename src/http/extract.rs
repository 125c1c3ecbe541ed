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
                v.parse::<T>()
                    .map_err(|e| Error::BadRequest(format!("query parameter `{name}`: {e}")))
            })
            .transpose()
    }
}

/// A request body that fails once `deadline` has passed, however slowly its bytes trickle in:
/// `server.body_timeout_s` bounds how long one request can hold its connection and memory.
pub struct Deadline {
    inner: Body,
    sleep: std::pin::Pin<Box<tokio::time::Sleep>>,
}

impl Deadline {
    pub fn new(inner: Body, timeout: std::time::Duration) -> Deadline {
        Deadline {
            inner,
            sleep: Box::pin(tokio::time::sleep(timeout)),
        }
    }
}

/// The error a [`Deadline`] body ends with.
#[derive(Debug)]
pub struct BodyTimeout;

impl std::fmt::Display for BodyTimeout {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("the request body did not arrive in time")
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
        if self.sleep.as_mut().poll(cx).is_ready() && !self.inner.is_end_stream() {
            return std::task::Poll::Ready(Some(Err(Box::new(BodyTimeout))));
        }
        std::pin::Pin::new(&mut self.inner)
            .poll_frame(cx)
            .map_err(Into::into)
    }

    fn is_end_stream(&self) -> bool {
        self.inner.is_end_stream()
    }

    fn size_hint(&self) -> http_body::SizeHint {
        self.inner.size_hint()
    }
}

/// Whether a body error is a [`Deadline`]'s.
fn timed_out(e: &axum::Error) -> bool {
    let mut source: Option<&(dyn std::error::Error + 'static)> = Some(e);
    while let Some(s) = source {
        if s.is::<BodyTimeout>() {
            return true;
        }
        source = s.source();
    }
    false
}

/// Reads a body of at most `limit` bytes, decompressing it if it is gzip-encoded (and then
/// holding the decompressed size to the same limit, so that a small bomb cannot blow up).
pub async fn read_body(headers: &HeaderMap, body: Body, limit: usize) -> Result<Vec<u8>, Error> {
    let too_large = || Error::TooLarge(format!("the body is larger than {} MiB", limit >> 20));
    // A declared length over the limit is refused at once, before a byte of the body is read.
    let declared = headers
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.trim().parse::<u64>().ok());
    if declared.is_some_and(|n| n > limit as u64) {
        return Err(too_large());
    }
    let raw = axum::body::to_bytes(body, limit).await.map_err(|e| {
        if timed_out(&e) {
            Error::Timeout("the request body did not arrive within server.body_timeout_s".into())
        } else {
            too_large()
        }
    })?;
    let encoding = headers
        .get(header::CONTENT_ENCODING)
        .and_then(|v| v.to_str().ok())
        .map(|v| v.trim().to_ascii_lowercase());
    match encoding.as_deref() {
        None | Some("identity") => Ok(raw.to_vec()),
        Some("gzip") => {
            let mut out = Vec::new();
            flate2::read::GzDecoder::new(&raw[..])
                .take(limit as u64 + 1)
                .read_to_end(&mut out)
                .map_err(|e| Error::BadRequest(format!("the gzip body cannot be read: {e}")))?;
            if out.len() > limit {
                return Err(too_large());
            }
            Ok(out)
        }
        Some(other) => Err(Error::BadRequest(format!(
            "Content-Encoding `{other}` is not supported (use gzip or none)"
        ))),
    }
}

/// Parses a body as one strict JSON document.
pub fn json_body(bytes: &[u8]) -> Result<Value, Error> {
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
                message: e.to_string(),
            }],
        )
    })
}

/// The largest body a request may have, `server.body_limit_mb`.
pub fn body_limit(s: &Service) -> usize {
    (s.config().server.body_limit_mb as usize).saturating_mul(1 << 20)
}

/// A JSON body read within the limit and converted to `T`; `part` names it in errors.
pub async fn typed_body<T: serde::de::DeserializeOwned>(
    s: &Service,
    headers: &HeaderMap,
    body: Body,
    part: &str,
) -> Result<T, Error> {
    let bytes = read_body(headers, body, body_limit(s)).await?;
    typed(json_body(&bytes)?, part)
}
