//! The one error type of the use cases. Each transport maps it with an exhaustive match (HTTP
//! status and the error body in `http`, `tonic::Status` in `grpc`); an internal error's cause is
//! logged where it is mapped, with its whole chain of sources (`Error::log_internal`), and never
//! shown to the client. `thiserror` writes the `Display` and `source` impls.

use crate::bundle::FieldError;

/// The cause of an internal error: any error, kept whole so that its chain reaches the log.
pub type Cause = Box<dyn std::error::Error + Send + Sync>;

/// One invalid field of a request: the record (an item id, or a line), the field, the problem.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, utoipa::ToSchema)]
pub struct Detail {
    /// The record the problem is in: an item id, or `line N` of a predictions file.
    pub record: String,
    pub field: String,
    pub message: String,
}

impl From<FieldError> for Detail {
    fn from(e: FieldError) -> Self {
        Detail {
            record: format!("{}:{}", e.file, e.line),
            field: e.field,
            message: e.message,
        }
    }
}

/// What went wrong, in the terms of the use cases.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The request is malformed: not JSON, a bad parameter, a bad cursor (400).
    #[error("{0}")]
    BadRequest(String),
    /// No or an unknown token (401).
    #[error("a valid bearer token is required")]
    Unauthenticated,
    /// The caller may not do this (403).
    #[error("{0}")]
    Forbidden(String),
    /// No such benchmark, item, submission or team (404).
    #[error("{0}")]
    NotFound(String),
    /// The request conflicts with what is stored: a second import of one version, a reused
    /// idempotency key with another request, a team name taken (409).
    #[error("{0}")]
    Conflict(String),
    /// The request is over a stated limit: the body size (`server.body_limit_mb`), the
    /// values it holds, the rollouts of a reward call or their text (HTTP 413, gRPC
    /// RESOURCE_EXHAUSTED).
    #[error("{0}")]
    LimitExceeded(String),
    /// Records of the request are invalid, each named (422).
    #[error("{}", invalid_text(message, details))]
    Invalid {
        message: String,
        details: Vec<Detail>,
    },
    /// A quota is used up; the next attempt is allowed after `retry_after` seconds, or never
    /// when the total is used up (429).
    #[error("{message}")]
    QuotaExceeded {
        message: String,
        retry_after: Option<u64>,
    },
    /// The database or the media root has no space left: nothing was stored, and the same
    /// request succeeds once an operator has made room (503).
    #[error("{0}")]
    StorageFull(String),
    /// Anything else (500). The cause is for the log only; `Display` shows its first line and
    /// `source()` the cause, so the log gets the whole chain.
    #[error("{0}")]
    Internal(#[source] Cause),
}

/// The longest message an error shows a client, in characters.
pub const MAX_MESSAGE_CHARS: usize = 1024;

/// A message as a client is shown it: at most `MAX_MESSAGE_CHARS` characters, then `…`.
/// Messages quote what the client sent (an id, a parameter), and a 1 MB id must not come back
/// whole, nor overflow the 16 KiB a gRPC client allows a status. Both transports bound every
/// message with this where they map an error.
pub fn shown_message(message: String) -> String {
    match message.char_indices().nth(MAX_MESSAGE_CHARS) {
        Some((at, _)) => {
            let mut m = message;
            m.truncate(at);
            m.push('…');
            m
        }
        None => message,
    }
}

impl Error {
    /// An internal error with its cause (an error, or a text saying what broke).
    pub fn internal(cause: impl Into<Cause>) -> Error {
        Error::Internal(cause.into())
    }

    /// An internal error with what was being done, keeping the cause as its source.
    pub fn internal_while(doing: &'static str, cause: impl Into<Cause>) -> Error {
        Error::Internal(while_doing(doing, cause))
    }

    pub fn invalid(message: impl Into<String>, details: Vec<Detail>) -> Error {
        Error::Invalid {
            message: message.into(),
            details,
        }
    }

    /// Logs an internal error's cause with its whole chain of sources; the one place a 500's
    /// cause is written, called by both transports where they map it.
    pub fn log_internal(cause: &Cause) {
        let mut chain = cause.to_string();
        let mut source = cause.source();
        while let Some(s) = source {
            chain.push_str(": ");
            chain.push_str(&s.to_string());
            source = s.source();
        }
        tracing::error!(cause = %chain, "internal error");
    }
}

/// What was being done when an internal error happened, with its cause as the source.
#[derive(Debug, thiserror::Error)]
#[error("{doing}")]
struct While {
    doing: &'static str,
    #[source]
    cause: Cause,
}

/// A cause with what was being done when it happened, the cause kept as its source: the
/// internal errors of the service and of the store both read so in the log.
pub(crate) fn while_doing(doing: &'static str, cause: impl Into<Cause>) -> Cause {
    Box::new(While {
        doing,
        cause: cause.into(),
    })
}

/// The text of an `Invalid` error: its message and a line per detail.
pub(crate) fn invalid_text(message: &str, details: &[Detail]) -> String {
    let mut text = message.to_string();
    for d in details {
        text.push_str(&format!("\n  {}: {}: {}", d.record, d.field, d.message));
    }
    text
}

/// What a client is told when the disk is full (the path stays in the log).
pub const STORAGE_FULL: &str =
    "storage full: the server has no space left to store this; nothing was stored, try again later";

pub type Result<T, E = Error> = std::result::Result<T, E>;
