//! Benchmarks in the store: the versions of each benchmark and which one is current. What a
//! version holds is in the submodules: importing a bundle (`import`), items (`items`), samples
//! (`samples`) and media files (`media`).

use super::{Store, now};
use crate::domain::Split;
use crate::store::error::{Error, Result};
use serde_json::Value;

/// One imported version of a benchmark.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchmarkVersion {
    pub pk: i64,
    pub benchmark: String,
    pub version: String,
    pub name: String,
    pub description: String,
    pub metrics: String,
    pub imported_at: String,
    /// Whether requests that name no version are served this one.
    pub current: bool,
}

/// What the server uses of a stored sample besides its items: `Store::sample_facts`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SampleFacts {
    pub source: String,
    pub fps: Option<f64>,
}

/// A media file that an item lists: its path, where it is kept, and its content's SHA-256
/// when it is known (files imported before digests were kept have none until first served).
#[derive(Clone, Debug, PartialEq)]
pub struct ListedMedia {
    pub path: String,
    pub stored_as: String,
    pub digest: Option<String>,
}

/// An item as stored: its public part, and its truth only when the caller asked for it.
#[derive(Clone, Debug, PartialEq)]
pub struct ItemRow {
    pub pos: i64,
    pub split: Split,
    pub public: Value,
    pub truth: Option<Value>,
}

/// A version's row as `versions!` selects it: read with `try_get`, so that a missing column or
/// a value of another type is an error, not a panic.
#[derive(sqlx::FromRow)]
struct VersionRow {
    pk: i64,
    benchmark: String,
    version: String,
    name: String,
    description: String,
    metrics: String,
    imported_at: String,
    current: i64,
}

impl From<VersionRow> for BenchmarkVersion {
    fn from(r: VersionRow) -> BenchmarkVersion {
        BenchmarkVersion {
            pk: r.pk,
            benchmark: r.benchmark,
            version: r.version,
            name: r.name,
            description: r.description,
            metrics: r.metrics,
            imported_at: r.imported_at,
            current: r.current != 0,
        }
    }
}

/// Versions, with the rest of the statement.
macro_rules! versions {
    ($rest:literal) => {
        concat!(
            "SELECT v.*, CASE WHEN c.version_pk IS NULL THEN 0 ELSE 1 END AS current \
             FROM benchmark_versions v \
             LEFT JOIN current_versions c ON c.version_pk = v.pk ",
            $rest
        )
    };
}

// After `versions!`, which the submodules use.
mod import;
mod items;
mod media;
mod samples;

pub use items::{StoredItem, split_item};

fn parse<T: std::str::FromStr<Err = String>>(s: &str) -> Result<T> {
    s.parse()
        .map_err(|e| Error::internal(format!("stored value: {e}")))
}

fn json_of(text: &str) -> Result<Value> {
    serde_json::from_str(text).map_err(|e| Error::internal(format!("stored JSON: {e}")))
}

impl Store {
    /// Every imported version, newest first.
    pub async fn versions(&self) -> Result<Vec<BenchmarkVersion>> {
        let rows: Vec<VersionRow> = sqlx::query_as(versions!("ORDER BY v.pk DESC"))
            .fetch_all(&self.pool)
            .await?;
        Ok(rows.into_iter().map(BenchmarkVersion::from).collect())
    }

    /// The benchmarks whose stored versions disagree on whether a sample or item id is eval:
    /// possible only in a database from before imports checked it (migration 0006).
    pub async fn benchmarks_with_split_conflicts(&self) -> Result<Vec<String>> {
        let rows: Vec<(String,)> = sqlx::query_as(
            "SELECT DISTINCT va.benchmark FROM items a
               JOIN benchmark_versions va ON va.pk = a.version_pk
               JOIN benchmark_versions vb ON vb.benchmark = va.benchmark AND vb.pk != va.pk
               JOIN items b ON b.version_pk = vb.pk AND b.id = a.id
             WHERE (a.split = 'eval') != (b.split = 'eval')
             UNION
             SELECT DISTINCT va.benchmark FROM samples a
               JOIN benchmark_versions va ON va.pk = a.version_pk
               JOIN benchmark_versions vb ON vb.benchmark = va.benchmark AND vb.pk != va.pk
               JOIN samples b ON b.version_pk = vb.pk AND b.id = a.id
             WHERE (a.split = 'eval') != (b.split = 'eval')",
        )
        .fetch_all(&self.pool)
        .await?;
        Ok(rows.into_iter().map(|(b,)| b).collect())
    }

    /// Makes a version the one served to requests that name none; returns it.
    pub async fn promote(&self, benchmark: &str, version: &str) -> Result<BenchmarkVersion> {
        let target = self.version(benchmark, Some(version)).await?;
        sqlx::query(
            "INSERT INTO current_versions (benchmark, version_pk, since) VALUES ($1, $2, $3)
             ON CONFLICT (benchmark) DO UPDATE SET version_pk = excluded.version_pk, since = excluded.since",
        )
        .bind(benchmark)
        .bind(target.pk)
        .bind(now())
        .execute(&self.pool)
        .await?;
        self.version(benchmark, Some(version)).await
    }

    /// The current version of a benchmark, or the one named.
    pub async fn version(
        &self,
        benchmark: &str,
        version: Option<&str>,
    ) -> Result<BenchmarkVersion> {
        let row: Option<VersionRow> = match version {
            Some(v) => {
                sqlx::query_as(versions!("WHERE v.benchmark = $1 AND v.version = $2"))
                    .bind(benchmark)
                    .bind(v)
                    .fetch_optional(&self.pool)
                    .await?
            }
            None => {
                // The current one; were none marked, the newest.
                sqlx::query_as(versions!(
                    "WHERE v.benchmark = $1 ORDER BY current DESC, v.pk DESC LIMIT 1"
                ))
                .bind(benchmark)
                .fetch_optional(&self.pool)
                .await?
            }
        };
        row.map(BenchmarkVersion::from)
            .ok_or_else(|| match version {
                Some(v) => Error::NotFound(format!("no benchmark `{benchmark}` version `{v}`")),
                None => Error::NotFound(format!("no benchmark `{benchmark}`")),
            })
    }

    /// A version by its key.
    pub async fn version_by_pk(&self, pk: i64) -> Result<BenchmarkVersion> {
        let row: VersionRow = sqlx::query_as(versions!("WHERE v.pk = $1"))
            .bind(pk)
            .fetch_one(&self.pool)
            .await?;
        Ok(row.into())
    }
}
