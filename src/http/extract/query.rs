//! Query parameters: read once each (a name given twice is refused), unknown names refused
//! per route so that a typo is not silently ignored, and values parsed with the standard
//! library's errors reworded for a client. A route whose parameters are a request type takes
//! [`Query`], which reads the names it allows from the type's OpenAPI parameters; the others
//! take [`Params`] and list theirs.

use super::ApiError;
use crate::error::Error;
use axum::extract::FromRequestParts;
use axum::http::request::Parts;
use std::collections::HashMap;
use std::str::FromStr;

/// The query's name and value pairs, in the order sent; a name given twice is refused.
fn pairs(parts: &Parts) -> Result<Vec<(String, String)>, Error> {
    let Some(q) = parts.uri.query() else {
        return Ok(Vec::new());
    };
    let pairs: Vec<(String, String)> = serde_urlencoded::from_str(q)
        .map_err(|e| Error::BadRequest(format!("malformed query string: {e}")))?;
    let mut seen = std::collections::HashSet::new();
    for (k, _) in &pairs {
        if !seen.insert(k.as_str()) {
            return Err(Error::BadRequest(format!(
                "query parameter `{k}` is given twice"
            )));
        }
    }
    Ok(pairs)
}

/// Refuses names other than `allowed`, naming the first unknown one in byte order.
fn refuse_unknown<'a>(names: impl Iterator<Item = &'a str>, allowed: &[&str]) -> Result<(), Error> {
    let mut unknown: Vec<&str> = names.filter(|k| !allowed.contains(k)).collect();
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

/// The error of a bad value of parameter `name`: the standard library's words for a bad
/// number in a client's, other errors (a vocabulary's "one of …") as they are.
fn bad_value(name: &str, e: &str) -> Error {
    let why = match e {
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
}

/// Query parameters, each allowed name at most once.
pub struct Params(HashMap<String, String>);

impl<S: Send + Sync> FromRequestParts<S> for Params {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, _: &S) -> Result<Self, Self::Rejection> {
        Ok(Params(pairs(parts)?.into_iter().collect()))
    }
}

impl Params {
    /// Refuses parameters other than `allowed`.
    pub fn only(&self, allowed: &[&str]) -> Result<(), Error> {
        refuse_unknown(self.0.keys().map(String::as_str), allowed)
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
            .map(|v| v.parse::<T>().map_err(|e| bad_value(name, &e.to_string())))
            .transpose()
    }
}

/// A route's query parameters read into its request type `T`: the names `T` declares to
/// OpenAPI are the ones the route takes (any other is refused, as [`Params::only`] does),
/// and a bad value is refused naming its parameter, in the words of [`Params::parse`]. Values
/// are read in the order `T` declares its fields, so that of two bad ones the same is named
/// whatever order the client sent them in. Every field of `T` must be optional (a required
/// one is checked by the use case, which words its absence).
pub struct Query<T>(pub T);

impl<S, T> FromRequestParts<S> for Query<T>
where
    S: Send + Sync,
    T: serde::de::DeserializeOwned + utoipa::IntoParams,
{
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, _: &S) -> Result<Self, Self::Rejection> {
        let mut pairs = pairs(parts)?;
        let names: Vec<String> = T::into_params(|| Some(utoipa::openapi::path::ParameterIn::Query))
            .into_iter()
            .map(|p| p.name)
            .collect();
        let allowed: Vec<&str> = names.iter().map(String::as_str).collect();
        refuse_unknown(pairs.iter().map(|(k, _)| k.as_str()), &allowed)?;
        pairs.sort_by_key(|(k, _)| allowed.iter().position(|a| a == k));
        // Each value alone first: the first that does not read is the one named, with its
        // own type's words.
        for pair in &pairs {
            if let Err(e) = read::<T>(std::slice::from_ref(pair)) {
                return Err(bad_value(&pair.0, &e).into());
            }
        }
        read::<T>(&pairs)
            .map(Query)
            .map_err(|e| Error::BadRequest(format!("the query cannot be read: {e}")).into())
    }
}

/// `T` read from name and value pairs.
fn read<T: serde::de::DeserializeOwned>(pairs: &[(String, String)]) -> Result<T, String> {
    let encoded = serde_urlencoded::to_string(pairs).map_err(|e| e.to_string())?;
    serde_urlencoded::from_str(&encoded).map_err(|e| e.to_string())
}
