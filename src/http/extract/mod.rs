//! What handlers take from a request, refused in the one error shape: the bearer token, query
//! parameters (unknown ones refused, so a typo is not silently ignored; a use case's request
//! type read whole by `Query<T>`), and bodies read within
//! the size limit and deadline, gunzipped when they say so, and parsed as strict JSON or NDJSON;
//! path parameters read in the same shape.

mod body;
mod deadline;
mod query;
mod values;
mod words;

pub use body::{
    INLINE_PARSE_BYTES, body_limit, json_body, ndjson_body, parse_off_worker, read_body, typed,
    typed_body,
};
pub use deadline::{BodyTimeout, Deadline, MinRate};
pub use query::{Params, Query};
pub use values::BYTES_PER_VALUE;
pub use words::in_json_words;

use super::error::ApiError;
use crate::error::Error;
use crate::service::bearer_token;
use axum::extract::FromRequestParts;
use axum::http::{header, request::Parts};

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
