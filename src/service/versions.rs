//! Which benchmark version a request means, and promoting one. A request names a benchmark by
//! its id (the current version: set by the first import of the id, then only by `promote`) or
//! pins a version (`id@version`, `?version=`, a gRPC `version` field). Importing a version never
//! changes what an unpinned request gets, so rewards do not move under a running trainer.

use super::Service;
use crate::error::{Error, Result};
use crate::store::BenchmarkVersion;

/// The longest id or version a request may name (imports allow 64).
const MAX_NAMED: usize = 128;

/// A benchmark as a request names it: its id, and the version it pins, if any.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct BenchmarkRef {
    pub id: String,
    pub version: Option<String>,
}

impl BenchmarkRef {
    /// The current version of `id`.
    pub fn current(id: impl Into<String>) -> BenchmarkRef {
        BenchmarkRef {
            id: id.into(),
            version: None,
        }
    }

    /// `id` or `id@version`, with a version given apart (`?version=`, a `version` field) that
    /// may name it too, but not differently. An empty version is none.
    pub fn parse(text: &str, version: Option<&str>) -> Result<BenchmarkRef> {
        let (id, pinned) = match text.split_once('@') {
            Some((id, v)) => (id, Some(v)),
            None => (text, None),
        };
        let version = version.filter(|v| !v.is_empty());
        // Imports allow 64 characters (bundle::validate::check_segment); anything far longer is
        // refused first, without being echoed back.
        for (what, text) in [
            ("benchmark id", Some(id)),
            ("version", pinned),
            ("version", version),
        ] {
            if text.is_some_and(|t| t.len() > MAX_NAMED) {
                return Err(Error::BadRequest(format!(
                    "the {what} is over {MAX_NAMED} bytes: no benchmark has one so long"
                )));
            }
        }
        if id.is_empty() {
            return Err(Error::BadRequest("no benchmark named".into()));
        }
        if pinned == Some("") {
            return Err(Error::BadRequest(format!(
                "`{id}@` names no version: write `{id}` for the current one"
            )));
        }
        let version = match (pinned, version) {
            (Some(a), Some(b)) if a != b => {
                return Err(Error::BadRequest(format!(
                    "`{text}` pins version `{a}` but the request's version is `{b}`"
                )));
            }
            (a, b) => a.or(b).map(str::to_string),
        };
        Ok(BenchmarkRef {
            id: id.to_string(),
            version,
        })
    }
}

impl std::fmt::Display for BenchmarkRef {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.version {
            Some(v) => write!(f, "{}@{v}", self.id),
            None => f.write_str(&self.id),
        }
    }
}

impl Service {
    /// The version a request means. A benchmark whose stored versions disagree on what is
    /// eval (a database from before imports checked it) is served its current version only:
    /// another version would open the current one's eval answers.
    pub async fn resolve(&self, benchmark: &BenchmarkRef) -> Result<BenchmarkVersion> {
        let version = self
            .inner
            .store
            .version(&benchmark.id, benchmark.version.as_deref())
            .await?;
        if !version.current && self.sealed().await?.contains(&version.benchmark) {
            return Err(Error::Forbidden(format!(
                "`{}` version `{}` is sealed: its versions disagree on which samples are eval, so \
                 only the current version is served",
                version.benchmark, version.version
            )));
        }
        Ok(version)
    }

    /// Benchmarks sealed to their current version, found once per process (imports refuse new
    /// disagreements, so the set never grows).
    async fn sealed(&self) -> Result<&std::collections::HashSet<String>> {
        self.inner
            .catalog
            .sealed
            .get_or_try_init(|| async {
                let found = self.inner.store.benchmarks_with_split_conflicts().await?;
                for b in &found {
                    tracing::error!(benchmark = %b, "versions disagree on which samples are eval: only the current version is served, and it cannot be changed by promote");
                }
                Ok(found.into_iter().collect())
            })
            .await
    }

    /// Makes a version current: every request that names no version is served it from the
    /// next request on, in every process on the database (rewards in other processes within
    /// `rewards.refresh_ms`).
    pub async fn promote(&self, benchmark: &str, version: &str) -> Result<BenchmarkVersion> {
        self.writable()?;
        if self.sealed().await?.contains(benchmark) {
            return Err(Error::Conflict(format!(
                "`{benchmark}` is sealed: its versions disagree on which samples are eval, and \
                 promoting another would open the current one's eval answers"
            )));
        }
        let promoted = self.inner.store.promote(benchmark, version).await;
        self.inner.rewards.forget_versions();
        Ok(promoted?)
    }
}

#[cfg(test)]
mod tests {
    use super::BenchmarkRef;

    #[test]
    fn a_version_is_pinned_by_the_id_or_apart_but_not_differently() {
        let r = |t: &str, v: Option<&str>| BenchmarkRef::parse(t, v);
        assert_eq!(r("demo", None).unwrap(), BenchmarkRef::current("demo"));
        assert_eq!(r("demo", Some("")).unwrap().version, None);
        assert_eq!(r("demo@2", None).unwrap().version.as_deref(), Some("2"));
        assert_eq!(r("demo", Some("2")).unwrap().version.as_deref(), Some("2"));
        assert_eq!(r("demo@2", Some("2")).unwrap().to_string(), "demo@2");
        assert!(r("demo@2", Some("3")).is_err());
        assert!(r("@2", None).is_err());
        assert!(r("demo@", None).is_err());
        assert!(r(&"x".repeat(200), None).is_err());
        assert!(r("demo", Some(&"1".repeat(200))).is_err());
    }
}
