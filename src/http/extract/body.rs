//! Reading a request body: within the size limit (a declared length over it refused before a
//! byte is read), gunzipped when it says so, parsed as strict JSON or NDJSON off the async
//! worker when it is large, and converted to the type a handler takes.

use super::ApiError;
use super::deadline::timed_out;
use super::values::check_values;
use super::words::in_json_words;
use crate::error::{Detail, Error};
use crate::service::Service;
use axum::body::Body;
use axum::http::{HeaderMap, header};
use serde_json::Value;
use std::io::Read;

/// Reads a body of at most `limit` bytes, decompressing it if it is gzip-encoded (and then
/// holding the decompressed size to the same limit, so that a small bomb cannot blow up).
pub async fn read_body(headers: &HeaderMap, body: Body, limit: usize) -> Result<Vec<u8>, ApiError> {
    let too_large =
        move || Error::LimitExceeded(format!("the body is larger than {} MiB", limit >> 20));
    // A declared length over the limit is refused at once, before a byte of the body is read.
    let declared = headers
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.trim().parse::<u64>().ok());
    if declared.is_some_and(|n| n > limit as u64) {
        return Err(too_large().into());
    }
    let raw = axum::body::to_bytes(body, limit)
        .await
        .map_err(|e| match timed_out(&e) {
            Some(t) => ApiError::BodyTimeout(t.to_string()),
            None => too_large().into(),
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
        .map_err(Error::internal)?
        .map_err(ApiError::from),
        Some(other) => Err(Error::BadRequest(format!(
            "Content-Encoding `{other}` is not supported (use gzip or none)"
        ))
        .into()),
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

/// The largest body a request may have, `server.body_limit_mb`.
pub fn body_limit(s: &Service) -> usize {
    (s.server().body_limit_mb as usize).saturating_mul(1 << 20)
}

/// A JSON body read within the limit and converted to `T`; `part` names it in errors.
pub async fn typed_body<T: serde::de::DeserializeOwned + Send + 'static>(
    s: &Service,
    headers: &HeaderMap,
    body: Body,
    part: &'static str,
) -> Result<T, ApiError> {
    let bytes = read_body(headers, body, body_limit(s)).await?;
    Ok(parse_off_worker(bytes.len(), move || typed(json_body(&bytes)?, part)).await?)
}
