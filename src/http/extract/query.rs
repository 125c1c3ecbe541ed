//! Query parameters: read once each (a name given twice is refused), unknown names refused
//! per route so that a typo is not silently ignored, and values parsed with the standard
//! library's errors reworded for a client.

use super::ApiError;
use crate::error::Error;
use axum::extract::FromRequestParts;
use axum::http::request::Parts;
use std::collections::HashMap;
use std::str::FromStr;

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
