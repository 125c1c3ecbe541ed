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
        Error::TooLarge(_) => (StatusCode::PAYLOAD_TOO_LARGE, "payload_too_large"),
        Error::MethodNotAllowed(_) => (StatusCode::METHOD_NOT_ALLOWED, "method_not_allowed"),
        Error::Invalid { .. } => (StatusCode::UNPROCESSABLE_ENTITY, "invalid"),
        Error::QuotaExceeded { .. } => (StatusCode::TOO_MANY_REQUESTS, "quota_exceeded"),
        Error::Timeout(_) => (StatusCode::REQUEST_TIMEOUT, "timeout"),
        Error::StorageFull(_) => (StatusCode::SERVICE_UNAVAILABLE, "storage_full"),
        Error::Internal(_) => (StatusCode::INTERNAL_SERVER_ERROR, "internal"),
    }
}

/// An error as the API answers it.
pub struct ApiError(pub Error);

impl From<Error> for ApiError {
    fn from(e: Error) -> Self {
        ApiError(e)
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let (status, code) = status_of(&self.0);
        let (message, details): (String, &[Detail]) = match &self.0 {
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
        } = &self.0
        {
            response
                .headers_mut()
                .insert(header::RETRY_AFTER, HeaderValue::from(*seconds));
        }
        // RFC 6750 § 3: a 401 says which scheme it wants.
        if let Error::Unauthenticated = &self.0 {
            response.headers_mut().insert(
                header::WWW_AUTHENTICATE,
                HeaderValue::from_static("Bearer realm=\"chronograph\""),
            );
        }
        if let Error::StorageFull(m) = &self.0 {
            tracing::error!("{m}");
            response
                .headers_mut()
                .insert(header::RETRY_AFTER, HeaderValue::from(60u32));
        }
        response
    }
}

pub type ApiResult<T> = Result<T, ApiError>;

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn an_internal_error_tells_the_client_nothing() {
        let response =
            ApiError(Error::Internal("disk full at /var/lib/secret.db".into())).into_response();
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
            (Error::TooLarge(String::new()), 413),
            (Error::MethodNotAllowed(String::new()), 405),
            (Error::invalid("", vec![]), 422),
            (
                Error::QuotaExceeded {
                    message: String::new(),
                    retry_after: Some(5),
                },
                429,
            ),
            (Error::Timeout(String::new()), 408),
            (Error::StorageFull(String::new()), 503),
            (Error::internal(String::new()), 500),
        ];
        for (e, status) in cases {
            assert_eq!(status_of(&e).0.as_u16(), status, "{e:?}");
        }
    }
}
