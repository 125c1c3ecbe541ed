//! Errors as HTTP answers: one JSON shape, `{"error": {"code", "message", "details"}}`, and a
//! status by an exhaustive match. An internal error's cause goes to the log only.

use crate::error::{Detail, Error, shown_message};
use axum::Json;
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;

#[derive(Serialize)]
struct Body<'a> {
    error: Inner<'a>,
}

#[derive(Serialize)]
struct Inner<'a> {
    code: &'static str,
    message: String,
    details: &'a [Detail],
}

/// The status and code of an error.
pub fn status_of(e: &Error) -> (StatusCode, &'static str) {
    match e {
        Error::BadRequest(_) => (StatusCode::BAD_REQUEST, "bad_request"),
        Error::Unauthenticated => (StatusCode::UNAUTHORIZED, "unauthenticated"),
        Error::Forbidden(_) => (StatusCode::FORBIDDEN, "forbidden"),
        Error::NotFound(_) => (StatusCode::NOT_FOUND, "not_found"),
        Error::Conflict(_) => (StatusCode::CONFLICT, "conflict"),
        Error::LimitExceeded(_) => (StatusCode::PAYLOAD_TOO_LARGE, "payload_too_large"),
        Error::Invalid { .. } => (StatusCode::UNPROCESSABLE_ENTITY, "invalid"),
        Error::QuotaExceeded { .. } => (StatusCode::TOO_MANY_REQUESTS, "quota_exceeded"),
        Error::StorageFull(_) => (StatusCode::SERVICE_UNAVAILABLE, "storage_full"),
        Error::Internal(_) => (StatusCode::INTERNAL_SERVER_ERROR, "internal"),
    }
}

/// An error as the API answers it: a use case's, or one of HTTP's own, which no use case
/// has (the service's errors are transport-neutral).
pub enum ApiError {
    /// What a use case answered.
    Service(Error),
    /// A known route asked with a method it does not take (405).
    MethodNotAllowed(String),
    /// The client did not send its body within `server.body_timeout_s` (408).
    BodyTimeout(String),
}

impl From<Error> for ApiError {
    fn from(e: Error) -> Self {
        ApiError::Service(e)
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let e = match self {
            ApiError::Service(e) => e,
            ApiError::MethodNotAllowed(m) => {
                return own(StatusCode::METHOD_NOT_ALLOWED, "method_not_allowed", m);
            }
            ApiError::BodyTimeout(m) => return own(StatusCode::REQUEST_TIMEOUT, "timeout", m),
        };
        service_response(e)
    }
}

/// One of HTTP's own errors in the one error shape.
fn own(status: StatusCode, code: &'static str, message: String) -> Response {
    let body = Body {
        error: Inner {
            code,
            message: shown_message(message),
            details: &[],
        },
    };
    (status, Json(body)).into_response()
}

/// A use case's error: its status, the one error shape and the headers its kind asks for.
fn service_response(e: Error) -> Response {
    let (status, code) = status_of(&e);
    let (message, details): (String, &[Detail]) = match &e {
        Error::Internal(cause) => {
            Error::log_internal(cause);
            ("an internal error occurred; it has been logged".into(), &[])
        }
        Error::Invalid { message, details } => (shown_message(message.clone()), details),
        other => (shown_message(other.to_string()), &[]),
    };
    let mut response = (
        status,
        Json(Body {
            error: Inner {
                code,
                message,
                details,
            },
        }),
    )
        .into_response();
    if let Error::QuotaExceeded {
        retry_after: Some(seconds),
        ..
    } = &e
    {
        response
            .headers_mut()
            .insert(header::RETRY_AFTER, HeaderValue::from(*seconds));
    }
    // RFC 6750 § 3: a 401 says which scheme it wants.
    if let Error::Unauthenticated = &e {
        response.headers_mut().insert(
            header::WWW_AUTHENTICATE,
            HeaderValue::from_static("Bearer realm=\"chronograph\""),
        );
    }
    if let Error::StorageFull(m) = &e {
        tracing::error!("{m}");
        response
            .headers_mut()
            .insert(header::RETRY_AFTER, HeaderValue::from(60u32));
    }
    response
}

pub type ApiResult<T> = Result<T, ApiError>;

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn an_internal_error_tells_the_client_nothing() {
        let response = ApiError::Service(Error::Internal("disk full at /var/lib/secret.db".into()))
            .into_response();
        assert_eq!(response.status(), StatusCode::INTERNAL_SERVER_ERROR);
        let body = axum::body::to_bytes(response.into_body(), 1 << 16)
            .await
            .unwrap();
        let text = String::from_utf8(body.to_vec()).unwrap();
        assert!(text.contains("\"code\":\"internal\""), "{text}");
        assert!(!text.contains("disk") && !text.contains("secret"), "{text}");
    }

    #[test]
    fn every_error_has_its_status() {
        let cases = [
            (Error::BadRequest(String::new()), 400),
            (Error::Unauthenticated, 401),
            (Error::Forbidden(String::new()), 403),
            (Error::NotFound(String::new()), 404),
            (Error::Conflict(String::new()), 409),
            (Error::LimitExceeded(String::new()), 413),
            (Error::invalid("", vec![]), 422),
            (
                Error::QuotaExceeded {
                    message: String::new(),
                    retry_after: Some(5),
                },
                429,
            ),
            (Error::StorageFull(String::new()), 503),
            (Error::internal(String::new()), 500),
        ];
        for (e, status) in cases {
            assert_eq!(status_of(&e).0.as_u16(), status, "{e:?}");
        }
    }
}
