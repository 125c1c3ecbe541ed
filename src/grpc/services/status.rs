//! Errors as gRPC statuses (one exhaustive match, no `_` arm) and the bearer token of a
//! request's metadata, read by the parser HTTP uses too.

use crate::error::{Error, shown_message};
use std::time::Duration;
use tonic::{Request, Status};
use tonic_types::{ErrorDetails, FieldViolation, StatusExt};

/// The longest status message listing a refusal's details.
pub(super) const MAX_STATUS_BYTES: usize = 4 * 1024;

/// A domain error as a gRPC status. Internal causes go to the log only.
pub fn status(e: Error) -> Status {
    match e {
        Error::BadRequest(m) => Status::invalid_argument(shown_message(m)),
        Error::Unauthenticated => {
            Status::unauthenticated("a valid `authorization: Bearer <token>` is required")
        }
        Error::Forbidden(m) => Status::permission_denied(shown_message(m)),
        Error::NotFound(m) => Status::not_found(shown_message(m)),
        Error::Conflict(m) => Status::already_exists(shown_message(m)),
        Error::LimitExceeded(m) => Status::resource_exhausted(shown_message(m)),
        Error::Invalid { message, details } => invalid(message, &details),
        Error::QuotaExceeded {
            message,
            retry_after,
        } => {
            // The wait is told both ways: as google.rpc.RetryInfo, which gRPC clients read,
            // and as the `retry-after` entry it was before, which scripts read.
            let retry = ErrorDetails::with_retry_info(retry_after.map(Duration::from_secs));
            let mut s = Status::with_error_details(
                tonic::Code::ResourceExhausted,
                shown_message(message),
                retry,
            );
            if let Some(seconds) = retry_after
                && let Ok(v) = seconds.to_string().parse()
            {
                s.metadata_mut().insert("retry-after", v);
            }
            s
        }
        Error::StorageFull(m) => {
            tracing::error!("{m}");
            Status::resource_exhausted(shown_message(m))
        }
        Error::Internal(cause) => {
            Error::log_internal(&cause);
            Status::internal("an internal error occurred; it has been logged")
        }
    }
}

/// Invalid records as a status: each named in a google.rpc.BadRequest field violation (field
/// `record.field`, e.g. `cgd-00012.answer`), and listed in the message as well for clients
/// that read only the message. A status travels in headers, and clients drop them over
/// 16 KiB (grpcio and hyper do). The details travel as a google.rpc.Status in
/// `grpc-status-details-bin`, which holds the message a second time, base64 (4/3): so the
/// message lists details while it fits in 4 KiB and the violations while they fit in
/// `MAX_VIOLATION_BYTES`, and each then says how many more there are: at most
/// 4 + (4 + 2) × 4/3 = 12 KiB of headers, with the code and the rest.
fn invalid(message: String, details: &[crate::error::Detail]) -> Status {
    let mut text = shown_message(message);
    for (i, d) in details.iter().enumerate() {
        let line = format!("{}: {}: {}", d.record, d.field, d.message);
        if text.len() + line.len() > MAX_STATUS_BYTES {
            text.push_str(&format!("; and {} more", details.len() - i));
            break;
        }
        text.push_str(if i == 0 { ": " } else { "; " });
        text.push_str(&line);
    }
    let (mut violations, mut bytes) = (Vec::new(), 0usize);
    for (i, d) in details.iter().enumerate() {
        let field = format!("{}.{}", d.record, d.field);
        // Each violation costs its two texts and a few bytes of protobuf framing.
        bytes += field.len() + d.message.len() + 8;
        if bytes > MAX_VIOLATION_BYTES {
            violations.push(FieldViolation::new(
                "predictions",
                format!("and {} more", details.len() - i),
            ));
            break;
        }
        violations.push(FieldViolation::new(field, d.message.clone()));
    }
    Status::with_error_details(
        tonic::Code::InvalidArgument,
        text,
        ErrorDetails::with_bad_request(violations),
    )
}

/// The most bytes of field violations a status carries (base64 makes them 4/3 as many).
pub(super) const MAX_VIOLATION_BYTES: usize = 2 * 1024;

/// The bearer token of a request's metadata, by the one parser HTTP uses too: a malformed
/// `authorization` entry is UNAUTHENTICATED, never read as an anonymous call.
pub(super) fn bearer<T>(request: &Request<T>) -> Result<Option<String>, Status> {
    let entries = request.metadata().get_all("authorization");
    Ok(
        crate::service::bearer_token(entries.iter().map(|v| v.as_encoded_bytes()))
            .map_err(status)?
            .map(str::to_string),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_error_has_its_code_and_internal_causes_stay_in_the_log() {
        let cases = [
            (Error::BadRequest("x".into()), tonic::Code::InvalidArgument),
            (Error::Unauthenticated, tonic::Code::Unauthenticated),
            (Error::Forbidden("x".into()), tonic::Code::PermissionDenied),
            (Error::NotFound("x".into()), tonic::Code::NotFound),
            (Error::Conflict("x".into()), tonic::Code::AlreadyExists),
            (
                Error::LimitExceeded("x".into()),
                tonic::Code::ResourceExhausted,
            ),
            (Error::invalid("x", vec![]), tonic::Code::InvalidArgument),
            (
                Error::QuotaExceeded {
                    message: "x".into(),
                    retry_after: Some(60),
                },
                tonic::Code::ResourceExhausted,
            ),
            (
                Error::StorageFull("x".into()),
                tonic::Code::ResourceExhausted,
            ),
            (
                Error::Internal("disk full at /secret".into()),
                tonic::Code::Internal,
            ),
        ];
        for (e, code) in cases {
            let s = status(e);
            assert_eq!(s.code(), code);
            assert!(!s.message().contains("secret"), "{}", s.message());
        }
    }
}
