//! Where a store is (`database.url`, `database.path`): a SQLite file or a PostgreSQL URL, and
//! how a location may be shown without the password it may carry.

use crate::store::error::{Error, Result};

/// Where a store is: a SQLite file, or a PostgreSQL database by its URL.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Location {
    Sqlite(std::path::PathBuf),
    Postgres(String),
}

impl Location {
    /// `sqlite://PATH` or a bare path is a SQLite file; `postgres://…` or `postgresql://…` a
    /// PostgreSQL database.
    pub fn parse(url: &str) -> Result<Location> {
        if url.starts_with("postgres://") || url.starts_with("postgresql://") {
            Ok(Location::Postgres(url.to_string()))
        } else if let Some(path) = url.strip_prefix("sqlite://") {
            Ok(Location::Sqlite(path.into()))
        } else if url.contains("://") {
            Err(Error::BadInput(format!(
                "database `{}`: not a sqlite:// or postgres:// URL",
                redact(url)
            )))
        } else {
            Ok(Location::Sqlite(url.into()))
        }
    }

    /// How the location may be shown in a log or an error: a PostgreSQL URL without its
    /// password.
    pub fn shown(&self) -> String {
        match self {
            Location::Sqlite(path) => path.display().to_string(),
            Location::Postgres(url) => redact(url),
        }
    }

    /// The location as a URL sqlx connects to (`sqlite://PATH` or the PostgreSQL URL as
    /// given, password included: not for logs, see [`Location::shown`]).
    pub fn url(&self) -> String {
        match self {
            Location::Sqlite(path) => format!("sqlite://{}", path.display()),
            Location::Postgres(url) => url.clone(),
        }
    }
}

/// A database URL without the password it may carry, as `user:PASSWORD@` or as a
/// `password=` parameter.
fn redact(url: &str) -> String {
    let (url, query) = match url.split_once('?') {
        Some((url, query)) => (url, Some(query)),
        None => (url, None),
    };
    let mut shown = redact_userinfo(url);
    if let Some(query) = query {
        let params: Vec<String> = query
            .split('&')
            .map(|p| match p.split_once('=') {
                Some((k, _)) if k.eq_ignore_ascii_case("password") => format!("{k}=***"),
                _ => p.to_string(),
            })
            .collect();
        shown.push('?');
        shown.push_str(&params.join("&"));
    }
    shown
}

fn redact_userinfo(url: &str) -> String {
    match (url.find("://"), url.rfind('@')) {
        (Some(scheme), Some(at)) if at > scheme => {
            let userinfo = &url[scheme + 3..at];
            let user = userinfo.split(':').next().unwrap_or("");
            if userinfo.contains(':') {
                format!("{}{user}:***{}", &url[..scheme + 3], &url[at..])
            } else {
                url.to_string()
            }
        }
        _ => url.to_string(),
    }
}
