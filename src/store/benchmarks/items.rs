//! Items in the store: their public columns apart from their truth, which only the splits a
//! caller may see bring along, and pages of them with their truth for building scoring sets.

use super::super::Store;
use super::super::statement::Statement;
use super::{ItemRow, json_of, parse};
use crate::domain::{BenchItem, Category, Domain, Horizon, Item, ItemFilter, Setting, Split};
use crate::store::error::{Error, Result};
use serde_json::{Value, json};
use std::collections::BTreeMap;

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

impl Store {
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
}
