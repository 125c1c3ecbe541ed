//! Importing a validated bundle: one transaction that refuses what must never be stored (a
//! version imported already, an id that moves between eval and an open split, NUL characters),
//! then writes the version, its samples, items and media files.

use super::super::{Store, now};
use super::{BenchmarkVersion, VersionRow, split_item};
use crate::bundle::{Bundle, MediaFile};
use crate::domain::Split;
use crate::store::error::{Error, Result};
use serde_json::json;

/// A sample or item that is eval on one side only: in the bundle and in another stored version.
struct Clash<'a> {
    id: &'a str,
    split: Split,
    was: &'a str,
    version: &'a str,
}

/// The clashes of one table's records in the bundle (`(id, split)`) with the table's stored
/// rows of the benchmark (`(id, split, version)`).
fn clashes<'a>(
    records: &[(&'a str, Split)],
    rows: &'a [(String, String, String)],
) -> Vec<Clash<'a>> {
    // Every other version's split of each id (an id may be in several).
    let mut other: std::collections::HashMap<&str, Vec<(&str, &str)>> =
        std::collections::HashMap::new();
    for (id, split, version) in rows {
        other
            .entry(id.as_str())
            .or_default()
            .push((split.as_str(), version.as_str()));
    }
    records
        .iter()
        .filter_map(|&(id, split)| {
            let seen = other.get(id)?;
            let &(was, version) = seen
                .iter()
                .find(|(was, _)| (*was == "eval") != (split == Split::Eval))?;
            Some(Clash {
                id,
                split,
                was,
                version,
            })
        })
        .collect()
}

/// Refuses a version in which a sample or item that is eval in another version of the benchmark
/// is open (sft or rl), or the other way round: every version is reachable (`?version=`), so
/// the open one would serve the other's eval answers, and its rewards would score them.
async fn check_splits_across_versions(tx: &mut sqlx::AnyConnection, bundle: &Bundle) -> Result<()> {
    let mut errors = Vec::new();
    let mut total = 0usize;
    let samples: Vec<(&str, Split)> = bundle
        .samples
        .iter()
        .map(|s| (s.id.as_str(), s.split))
        .collect();
    let items: Vec<(&str, Split)> = bundle
        .items
        .iter()
        .map(|b| (b.item.id.as_str(), b.split))
        .collect();
    let tables = [
        (
            "samples",
            "SELECT t.id, t.split, v.version FROM samples t JOIN benchmark_versions v \
             ON v.pk = t.version_pk WHERE v.benchmark = $1",
            samples,
        ),
        (
            "items",
            "SELECT t.id, t.split, v.version FROM items t JOIN benchmark_versions v \
             ON v.pk = t.version_pk WHERE v.benchmark = $1",
            items,
        ),
    ];
    for (table, sql, records) in tables {
        let rows: Vec<(String, String, String)> = sqlx::query_as(sql)
            .bind(&bundle.info.id)
            .fetch_all(&mut *tx)
            .await?;
        let found = clashes(&records, &rows);
        total += found.len();
        let room = 20usize.saturating_sub(errors.len());
        errors.extend(
            found
                .into_iter()
                .take(room)
                .map(|c| crate::store::error::Detail {
                    record: c.id.to_string(),
                    field: "split".into(),
                    message: format!(
                        "is `{}` here but `{}` in version `{}` ({table}): \
                 an eval {} never becomes open in another version",
                        c.split,
                        c.was,
                        c.version,
                        &table[..table.len() - 1]
                    ),
                }),
        );
    }
    if total == 0 {
        Ok(())
    } else {
        Err(Error::invalid(
            format!(
                "{total} samples or items move between eval and an open split across versions of \
                 `{}`: content that was eval never becomes open; import a re-split benchmark \
                 under a new id",
                bundle.info.id
            ),
            errors,
        ))
    }
}

/// Refuses a bundle whose text stored as it is (ids, names, paths) holds a NUL character, which
/// PostgreSQL's text cannot hold, on either store, so that a bundle imports into both or
/// neither. Text inside the JSON columns is stored escaped and may hold anything.
fn check_no_nul(bundle: &Bundle, media: &[MediaFile]) -> Result<()> {
    let info = &bundle.info;
    let mut fields: Vec<(&str, &str, &str)> = vec![
        ("benchmark", "id", &info.id),
        ("benchmark", "version", &info.version),
        ("benchmark", "name", &info.name),
        ("benchmark", "description", &info.description),
        ("benchmark", "metrics", &info.metrics),
    ];
    fields.extend(
        bundle
            .samples
            .iter()
            .map(|s| (s.id.as_str(), "id", s.id.as_str())),
    );
    for b in &bundle.items {
        fields.push((&b.item.id, "id", &b.item.id));
        fields.push((&b.item.id, "sample", &b.item.sample));
    }
    fields.extend(
        media
            .iter()
            .map(|m| (m.path.as_str(), "path", m.path.as_str())),
    );
    let errors: Vec<crate::store::error::Detail> = fields
        .into_iter()
        .filter(|(_, _, text)| text.contains('\0'))
        .take(20)
        .map(|(record, field, _)| crate::store::error::Detail {
            record: record.replace('\0', "\\u0000"),
            field: field.into(),
            message: "holds a NUL character (U+0000), which cannot be stored".into(),
        })
        .collect();
    if errors.is_empty() {
        Ok(())
    } else {
        Err(Error::invalid(
            "the bundle holds NUL characters in ids, names or paths",
            errors,
        ))
    }
}

impl Store {
    /// Imports a validated bundle and its copied media, all or nothing. A second import of the
    /// same id and version is refused.
    pub async fn import(&self, bundle: &Bundle, media: &[MediaFile]) -> Result<BenchmarkVersion> {
        let info = &bundle.info;
        check_no_nul(bundle, media)?;
        // IMMEDIATE: the write lock is taken first and waited for (busy timeout), so an import
        // beside a busy server waits its turn instead of failing on a read-then-write upgrade,
        // and of two imports of one version the second sees the first's and answers 409.
        // On PostgreSQL, imports from several servers take turns by an advisory lock.
        let mut tx = self.begin_immediate().await?;
        super::super::advisory_locks(&mut tx, self.dialect, [super::super::IMPORT_LOCK]).await?;
        let exists =
            sqlx::query("SELECT 1 FROM benchmark_versions WHERE benchmark = $1 AND version = $2")
                .bind(&info.id)
                .bind(&info.version)
                .fetch_optional(&mut *tx)
                .await?;
        if exists.is_some() {
            return Err(Error::Conflict(format!(
                "benchmark `{}` version `{}` is imported already; give the bundle a new version",
                info.id, info.version
            )));
        }
        check_splits_across_versions(&mut tx, bundle).await?;
        let pk: i64 = sqlx::query_scalar(
            "INSERT INTO benchmark_versions (benchmark, version, name, description, metrics, imported_at)
             VALUES ($1, $2, $3, $4, $5, $6) RETURNING pk",
        )
        .bind(&info.id)
        .bind(&info.version)
        .bind(&info.name)
        .bind(&info.description)
        .bind(&info.metrics)
        .bind(now())
        .fetch_one(&mut *tx)
        .await?;
        insert_contents(&mut tx, pk, bundle, media).await?;
        // The first version of an id is current at once; a later one waits for `promote`.
        sqlx::query(
            "INSERT INTO current_versions (benchmark, version_pk, since) VALUES ($1, $2, $3)
             ON CONFLICT (benchmark) DO NOTHING",
        )
        .bind(&info.id)
        .bind(pk)
        .bind(now())
        .execute(&mut *tx)
        .await?;
        let version: VersionRow = sqlx::query_as(versions!("WHERE v.pk = $1"))
            .bind(pk)
            .fetch_one(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(version.into())
    }
}

/// Writes a new version's samples (their graphs apart, as truth), items (split into public
/// part and truth) and media files, inside the import's transaction.
async fn insert_contents(
    tx: &mut sqlx::AnyConnection,
    pk: i64,
    bundle: &Bundle,
    media: &[MediaFile],
) -> Result<()> {
    for s in &bundle.samples {
        let mut public = serde_json::to_value(s).map_err(Error::internal)?;
        let graph = public.as_object_mut().and_then(|o| o.remove("graph"));
        sqlx::query("INSERT INTO samples (version_pk, id, split, domain, horizon, public, truth) VALUES ($1, $2, $3, $4, $5, $6, $7)")
            .bind(pk)
            .bind(&s.id)
            .bind(s.split.as_str())
            .bind(s.domain.as_str())
            .bind(s.horizon.as_str())
            .bind(public.to_string())
            .bind(json!({ "graph": graph }).to_string())
            .execute(&mut *tx)
            .await?;
    }
    for (pos, b) in bundle.items.iter().enumerate() {
        let (public, truth) = split_item(b)?;
        sqlx::query(
            "INSERT INTO items (version_pk, pos, id, sample, split, setting, category, domain, horizon, public, truth)
             VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11)",
        )
        .bind(pk)
        .bind(pos as i64)
        .bind(&b.item.id)
        .bind(&b.item.sample)
        .bind(b.split.as_str())
        .bind(b.item.setting.as_str())
        .bind(b.item.category.as_str())
        .bind(b.domain.as_str())
        .bind(b.horizon.as_str())
        .bind(public.to_string())
        .bind(truth.to_string())
        .execute(&mut *tx)
        .await?;
    }
    for m in media {
        sqlx::query(
            "INSERT INTO media (version_pk, path, stored_as, bytes, digest) VALUES ($1, $2, $3, $4, $5)",
        )
        .bind(pk)
        .bind(&m.path)
        .bind(&m.stored_as)
        .bind(m.bytes as i64)
        .bind(&m.digest)
        .execute(&mut *tx)
        .await?;
    }
    Ok(())
}
