//! Benchmarks in the store: importing a validated bundle in one transaction, versions, samples,
//! items (public columns apart from truth), media files.

use super::statement::Statement;
use super::{Store, now};
use crate::bundle::{Bundle, MediaFile};
use crate::domain::{BenchItem, Category, Domain, Horizon, Item, ItemFilter, Setting, Split};
use crate::error::{Error, Result};
use serde_json::{Value, json};
use std::collections::{BTreeMap, HashMap};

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

fn parse<T: std::str::FromStr<Err = String>>(s: &str) -> Result<T> {
    s.parse()
        .map_err(|e| Error::internal(format!("stored value: {e}")))
}

fn json_of(text: &str) -> Result<Value> {
    serde_json::from_str(text).map_err(|e| Error::internal(format!("stored JSON: {e}")))
}

/// The truth column for the splits that may show it, and NULL for every other: the one place a
/// public query names `truth`. The split names are the closed vocabulary, not user input.
fn truth_column(truth_for: &[Split]) -> String {
    if truth_for.is_empty() {
        return "NULL".into();
    }
    let splits: Vec<String> = truth_for
        .iter()
        .map(|s| format!("'{}'", s.as_str()))
        .collect();
    format!("CASE WHEN split IN ({}) THEN truth END", splits.join(", "))
}

/// An item's row as the public queries select it (`truth` NULL unless its split may show it).
#[derive(sqlx::FromRow)]
struct PublicItemRow {
    pos: i64,
    split: String,
    public: String,
    truth: Option<String>,
}

impl PublicItemRow {
    fn parse(self) -> Result<ItemRow> {
        Ok(ItemRow {
            pos: self.pos,
            split: parse(&self.split)?,
            public: json_of(&self.public)?,
            truth: self.truth.as_deref().map(json_of).transpose()?,
        })
    }
}

/// An item's row as read, with its truth, before its JSON is parsed.
#[derive(Debug)]
pub struct StoredItem {
    split: String,
    domain: String,
    horizon: String,
    public: String,
    truth: String,
}

impl StoredItem {
    /// The item the row holds: its public part and its truth joined again.
    pub fn parse(self) -> Result<BenchItem> {
        let mut item = json_of(&self.public)?;
        if let (Some(obj), Value::Object(truth)) = (item.as_object_mut(), json_of(&self.truth)?) {
            for key in ["split", "domain", "horizon"] {
                obj.remove(key);
            }
            obj.extend(truth);
        }
        Ok(BenchItem {
            item: serde_json::from_value::<Item>(item).map_err(Error::internal)?,
            split: parse(&self.split)?,
            domain: parse(&self.domain)?,
            horizon: parse(&self.horizon)?,
        })
    }
}

/// Splits an item into what anyone may see and its ground truth.
pub fn split_item(b: &BenchItem) -> Result<(Value, Value)> {
    let mut public = serde_json::to_value(&b.item).map_err(Error::internal)?;
    let obj = public
        .as_object_mut()
        .ok_or_else(|| Error::internal("an item serializes as an object"))?;
    let mut truth = serde_json::Map::new();
    for key in ["answer", "target", "reference"] {
        if let Some(v) = obj.remove(key) {
            truth.insert(key.to_string(), v);
        }
    }
    obj.insert("split".into(), json!(b.split));
    obj.insert("domain".into(), json!(b.domain));
    obj.insert("horizon".into(), json!(b.horizon));
    Ok((public, Value::Object(truth)))
}

/// Refuses a version in which a sample or item that is eval in another version of the benchmark
/// is open (sft or rl), or the other way round: every version is reachable (`?version=`), so
/// the open one would serve the other's eval answers, and its rewards would score them.
async fn check_splits_across_versions(tx: &mut sqlx::AnyConnection, bundle: &Bundle) -> Result<()> {
    let mut errors = Vec::new();
    let mut total = 0usize;
    let tables = [
        (
            "samples",
            bundle
                .samples
                .iter()
                .map(|s| (s.id.as_str(), s.split))
                .collect::<Vec<_>>(),
        ),
        (
            "items",
            bundle
                .items
                .iter()
                .map(|b| (b.item.id.as_str(), b.split))
                .collect(),
        ),
    ];
    for (table, records) in tables {
        let sql = match table {
            "samples" => {
                "SELECT t.id, t.split, v.version FROM samples t JOIN benchmark_versions v \
                 ON v.pk = t.version_pk WHERE v.benchmark = $1"
            }
            _ => {
                "SELECT t.id, t.split, v.version FROM items t JOIN benchmark_versions v \
                 ON v.pk = t.version_pk WHERE v.benchmark = $1"
            }
        };
        let rows: Vec<(String, String, String)> = sqlx::query_as(sql)
            .bind(&bundle.info.id)
            .fetch_all(&mut *tx)
            .await?;
        if rows.is_empty() {
            continue;
        }
        // Every other version's split of each id (an id may be in several).
        let mut other: std::collections::HashMap<&str, Vec<(&str, &str)>> =
            std::collections::HashMap::new();
        for (id, split, version) in &rows {
            other
                .entry(id.as_str())
                .or_default()
                .push((split.as_str(), version.as_str()));
        }
        for (id, split) in records {
            let clash = other.get(id).and_then(|seen| {
                seen.iter()
                    .find(|(was, _)| (*was == "eval") != (split == Split::Eval))
            });
            if let Some((was, version)) = clash {
                total += 1;
                if errors.len() < 20 {
                    errors.push(crate::error::Detail {
                        record: id.to_string(),
                        field: "split".into(),
                        message: format!(
                            "is `{split}` here but `{was}` in version `{version}` ({table}): \
                             an eval {} never becomes open in another version",
                            &table[..table.len() - 1]
                        ),
                    });
                }
            }
        }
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
    let errors: Vec<crate::error::Detail> = fields
        .into_iter()
        .filter(|(_, _, text)| text.contains('\0'))
        .take(20)
        .map(|(record, field, _)| crate::error::Detail {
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
        super::advisory_locks(&mut tx, self.dialect, [super::IMPORT_LOCK]).await?;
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

    /// Whether any stored media file is kept under `prefix/`.
    pub async fn media_prefix_used(&self, prefix: &str) -> Result<bool> {
        let under = format!("{prefix}/");
        let (used,): (i64,) = sqlx::query_as(
            "SELECT COUNT(*) FROM (SELECT 1 FROM media \
             WHERE substr(stored_as, 1, length($1)) = $1 LIMIT 1) AS m",
        )
        .bind(&under)
        .fetch_one(&self.pool)
        .await?;
        Ok(used > 0)
    }

    /// For each version with media, its id, version and one media file's `stored_as`.
    pub async fn one_media_file_per_version(&self) -> Result<Vec<(String, String, String)>> {
        Ok(sqlx::query_as(
            "SELECT v.benchmark, v.version, MIN(m.stored_as) FROM media m \
             JOIN benchmark_versions v ON v.pk = m.version_pk \
             GROUP BY v.benchmark, v.version ORDER BY v.benchmark, v.version",
        )
        .fetch_all(&self.pool)
        .await?)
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

    /// Item counts per split of a version.
    pub async fn split_counts(&self, version_pk: i64) -> Result<BTreeMap<Split, u64>> {
        let rows: Vec<(String, i64)> = sqlx::query_as(
            "SELECT split, COUNT(*) AS n FROM items WHERE version_pk = $1 GROUP BY split",
        )
        .bind(version_pk)
        .fetch_all(&self.pool)
        .await?;
        let mut counts: BTreeMap<Split, u64> = Split::ALL.iter().map(|&s| (s, 0)).collect();
        for (split, n) in rows {
            counts.insert(parse(&split)?, n as u64);
        }
        Ok(counts)
    }

    /// Items of a version with their truth, in order, after position `after`, at most
    /// `limit`, unparsed: a scoring set is built from them page by page, off the runtime
    /// (`StoredItem::parse`), so that it never holds every item at once and no read
    /// transaction stays open while it is built.
    pub async fn bench_item_page(
        &self,
        version_pk: i64,
        after: i64,
        limit: i64,
    ) -> Result<Vec<(i64, StoredItem)>> {
        let rows = sqlx::query_as::<_, (i64, String, String, String, String, String)>(
            "SELECT pos, split, domain, horizon, public, truth FROM items \
             WHERE version_pk = $1 AND pos > $2 ORDER BY pos LIMIT $3",
        )
        .bind(version_pk)
        .bind(after)
        .bind(limit)
        .fetch_all(&self.pool)
        .await?;
        Ok(rows
            .into_iter()
            .map(|(pos, split, domain, horizon, public, truth)| {
                let item = StoredItem {
                    split,
                    domain,
                    horizon,
                    public,
                    truth,
                };
                (pos, item)
            })
            .collect())
    }

    /// A page of items after position `after`, in order; truth only for the splits in `truth_for`.
    pub async fn items(
        &self,
        version_pk: i64,
        filter: &ItemFilter,
        after: Option<i64>,
        limit: u32,
        truth_for: &[Split],
    ) -> Result<Vec<ItemRow>> {
        // The fragments are fixed (column names, the closed split vocabulary of
        // `truth_column`); every value is bound.
        let mut sql = Statement::new(format!(
            "SELECT pos, split, public, {} AS truth FROM items WHERE version_pk = ",
            truth_column(truth_for)
        ));
        sql.push_bind(version_pk)?
            .push(" AND pos > ")
            .push_bind(after.unwrap_or(-1))?;
        let conditions = [
            (" AND split = ", filter.split.map(Split::as_str)),
            (" AND setting = ", filter.setting.map(Setting::as_str)),
            (" AND category = ", filter.category.map(Category::as_str)),
            (" AND domain = ", filter.domain.map(Domain::as_str)),
            (" AND horizon = ", filter.horizon.map(Horizon::as_str)),
        ];
        for (condition, value) in conditions {
            if let Some(value) = value {
                sql.push(condition).push_bind(value)?;
            }
        }
        sql.push(" ORDER BY pos LIMIT ")
            .push_bind(i64::from(limit))?;
        let rows: Vec<PublicItemRow> = sql.query_as().fetch_all(&self.pool).await?;
        rows.into_iter().map(PublicItemRow::parse).collect()
    }

    /// One item by id; truth only if its split is in `truth_for`.
    pub async fn item(&self, version_pk: i64, id: &str, truth_for: &[Split]) -> Result<ItemRow> {
        let sql = format!(
            "SELECT pos, split, public, {} AS truth FROM items WHERE version_pk = $1 AND id = $2",
            truth_column(truth_for)
        );
        // Safe: fixed fragments only (see `truth_column`); the values are bound.
        let r: PublicItemRow = sqlx::query_as(sqlx::AssertSqlSafe(sql))
            .bind(version_pk)
            .bind(id)
            .fetch_optional(&self.pool)
            .await?
            .ok_or_else(|| {
                Error::NotFound(format!(
                    "no item `{}`",
                    id.chars().take(100).collect::<String>()
                ))
            })?;
        r.parse()
    }

    /// What prompts and breakdowns need of each sample of a version, by sample id: its
    /// `source` and its frame rate (`media.fps`). Read from the samples' public JSON here,
    /// alike on both stores (PostgreSQL's JSON operators refuse a document holding `\u0000`).
    pub async fn sample_facts(&self, version_pk: i64) -> Result<HashMap<String, SampleFacts>> {
        let rows: Vec<(String, String)> =
            sqlx::query_as("SELECT id, public FROM samples WHERE version_pk = $1")
                .bind(version_pk)
                .fetch_all(&self.pool)
                .await?;
        rows.into_iter()
            .map(|(id, public)| {
                let v: serde_json::Value = serde_json::from_str(&public)
                    .map_err(|e| Error::internal(format!("stored sample `{id}`: {e}")))?;
                let facts = SampleFacts {
                    source: v["source"].as_str().unwrap_or_default().to_owned(),
                    fps: v["media"]["fps"].as_f64(),
                };
                Ok((id, facts))
            })
            .collect()
    }

    /// The scene (household or set-up) and split of every sample of every stored version of
    /// benchmark `benchmark`, as `(version, sample id, split, scene)`, for the split rule across
    /// versions (`bundle::shared_scenes_across`). Samples without a scene are left out.
    pub async fn stored_scenes(
        &self,
        benchmark: &str,
    ) -> Result<Vec<(String, String, Split, String)>> {
        let rows: Vec<(String, String, String, String)> = sqlx::query_as(
            "SELECT v.version, s.id, s.split, s.public FROM samples s \
             JOIN benchmark_versions v ON v.pk = s.version_pk WHERE v.benchmark = $1 \
             ORDER BY v.pk, s.id",
        )
        .bind(benchmark)
        .fetch_all(&self.pool)
        .await?;
        let mut out = Vec::with_capacity(rows.len());
        for (version, id, split, public) in rows {
            let v: serde_json::Value = serde_json::from_str(&public)
                .map_err(|e| Error::internal(format!("stored sample `{id}`: {e}")))?;
            let scene = v["scene"].as_str().unwrap_or_default().trim().to_owned();
            let split: Split = split
                .parse()
                .map_err(|e| Error::internal(format!("stored sample `{id}`: {e}")))?;
            if !scene.is_empty() {
                out.push((version, id, split, scene));
            }
        }
        Ok(out)
    }

    /// The media files of a version that an item lists (its frames or its image): the only
    /// ones the server serves.
    pub async fn listed_media(&self, version_pk: i64) -> Result<Vec<ListedMedia>> {
        let rows: Vec<(String, String, Option<String>)> = match self.dialect {
            super::Dialect::Sqlite => {
                sqlx::query_as(
                    "SELECT path, stored_as, digest FROM media WHERE version_pk = $1 AND path IN (
                         SELECT f.value FROM items, json_each(items.public, '$.input.frames') AS f
                         WHERE items.version_pk = $1
                         UNION
                         SELECT json_extract(public, '$.input.image') FROM items WHERE version_pk = $1)",
                )
                .bind(version_pk)
                .fetch_all(&self.pool)
                .await?
            }
            // PostgreSQL's JSON operators refuse a document holding `\u0000` anywhere (it has
            // no NUL in text), which an item's text may hold: the paths are read here instead.
            super::Dialect::Postgres => {
                let listed = self.listed_paths(version_pk).await?;
                let media: Vec<(String, String, Option<String>)> = sqlx::query_as(
                    "SELECT path, stored_as, digest FROM media WHERE version_pk = $1 ORDER BY path",
                )
                .bind(version_pk)
                .fetch_all(&self.pool)
                .await?;
                media
                    .into_iter()
                    .filter(|(path, _, _)| listed.contains(path))
                    .collect()
            }
        };
        Ok(rows
            .into_iter()
            .map(|(path, stored_as, digest)| ListedMedia {
                path,
                stored_as,
                digest,
            })
            .collect())
    }

    /// The frames and images a version's items list, read page by page.
    async fn listed_paths(&self, version_pk: i64) -> Result<std::collections::HashSet<String>> {
        let mut listed = std::collections::HashSet::new();
        let mut after = -1i64;
        loop {
            let rows: Vec<(i64, String)> = sqlx::query_as(
                "SELECT pos, public FROM items WHERE version_pk = $1 AND pos > $2 \
                 ORDER BY pos LIMIT 512",
            )
            .bind(version_pk)
            .bind(after)
            .fetch_all(&self.pool)
            .await?;
            let Some((last, _)) = rows.last() else {
                return Ok(listed);
            };
            after = *last;
            for (_, public) in rows {
                let item = json_of(&public)?;
                let input = &item["input"];
                let frames = input["frames"].as_array().into_iter().flatten();
                for path in frames.chain(std::iter::once(&input["image"])) {
                    if let Some(path) = path.as_str() {
                        listed.insert(path.to_string());
                    }
                }
            }
        }
    }

    /// Records the content digest of a media file imported before digests were kept.
    pub async fn set_media_digest(&self, version_pk: i64, path: &str, digest: &str) -> Result<()> {
        sqlx::query("UPDATE media SET digest = $1 WHERE version_pk = $2 AND path = $3")
            .bind(digest)
            .bind(version_pk)
            .bind(path)
            .execute(&self.pool)
            .await?;
        Ok(())
    }
}

impl Store {
    /// The deployment secret `name`, if one was made.
    pub async fn deployment_secret(&self, name: &str) -> Result<Option<String>> {
        let found: Option<(String,)> =
            sqlx::query_as("SELECT value FROM deployment_secrets WHERE name = $1")
                .bind(name)
                .fetch_optional(&self.pool)
                .await?;
        Ok(found.map(|(value,)| value))
    }

    /// Sets the deployment's flag `name` (a row of `deployment_secrets`, never served): the
    /// demo loader marks its work with one, so that a load cut short is finished by the next
    /// start instead of leaving a benchmark without its baselines.
    pub async fn set_flag(&self, name: &str) -> Result<()> {
        sqlx::query(
            "INSERT INTO deployment_secrets (name, value) VALUES ($1, 'set') ON CONFLICT (name) DO NOTHING",
        )
        .bind(name)
        .execute(&self.pool)
        .await?;
        Ok(())
    }

    /// Clears the deployment's flag `name`.
    pub async fn clear_flag(&self, name: &str) -> Result<()> {
        sqlx::query("DELETE FROM deployment_secrets WHERE name = $1")
            .bind(name)
            .execute(&self.pool)
            .await?;
        Ok(())
    }

    /// The deployment secret `name`, made from the operating system's randomness by the first
    /// caller (whichever process or server of the database that is) and the same for all after.
    pub async fn make_deployment_secret(&self, name: &str) -> Result<String> {
        if let Some(value) = self.deployment_secret(name).await? {
            return Ok(value);
        }
        let mut bytes = [0u8; 32];
        getrandom::fill(&mut bytes)
            .map_err(|e| Error::internal(format!("no randomness for a secret: {e}")))?;
        sqlx::query(
            "INSERT INTO deployment_secrets (name, value) VALUES ($1, $2) ON CONFLICT (name) DO NOTHING",
        )
        .bind(name)
        .bind(hex::encode(bytes))
        .execute(&self.pool)
        .await?;
        self.deployment_secret(name).await?.ok_or_else(|| {
            Error::internal(format!("the deployment secret `{name}` was not stored"))
        })
    }
}
