//! Listing benchmarks and their items: summaries, pages of items with their cursors, one
//! item. Items of the eval split are shown without their truth (`media::shown_item`). Pages
//! and items are also served as their encoded JSON, kept per version (`Catalog::body`): the
//! same bytes for every caller.

use super::{BenchmarkRef, BenchmarkSummary, ItemQuery, OPEN_SPLITS, Service, media};
use crate::domain::{Category, CoordMode, Domain, Horizon, Item, ItemFilter, Setting, Split};
use crate::error::{Error, Result};
use crate::protocol::Style;
use crate::store::BenchmarkVersion;
use bytes::Bytes;
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// A page of items.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct ItemsPage {
    /// Items as in docs/data.md § A benchmark bundle with `split`, `domain`, `horizon`; eval items
    /// without `answer`, `target`, `reference`.
    #[schema(value_type = Vec<Object>)]
    pub items: Vec<ItemView>,
    pub next_cursor: Option<String>,
}

/// An item as the API shows it: its public fields, its truth where its split shows it, what it
/// inherits from its sample (`split`, `domain`, `horizon`), and, for an evaluation item, its
/// media under their served names (`media::shown_item`).
///
/// It serialises as the JSON object the API has always served (keys in byte order, as the
/// stored row's), byte for byte (a unit test holds that), and gives the typed item to the
/// callers that need one (prompts, the gRPC message) without either reading JSON itself.
#[derive(Clone, Debug, PartialEq)]
pub struct ItemView {
    shown: Value,
    split: Split,
}

impl ItemView {
    /// The view of an item as shown (`media::shown_item` builds it).
    pub(super) fn new(shown: Value, split: Split) -> ItemView {
        ItemView { shown, split }
    }

    /// The item's id.
    pub fn id(&self) -> &str {
        self.text("id")
    }

    /// The split its sample is in.
    pub fn split(&self) -> Split {
        self.split
    }

    /// The item's domain, inherited from its sample.
    pub fn domain(&self) -> Result<Domain> {
        self.text("domain")
            .parse()
            .map_err(|e| Error::internal(format!("a stored item's domain: {e}")))
    }

    /// The item's horizon, inherited from its sample.
    pub fn horizon(&self) -> Result<Horizon> {
        self.text("horizon")
            .parse()
            .map_err(|e| Error::internal(format!("a stored item's horizon: {e}")))
    }

    /// The item as shown, typed: without its truth on the eval split.
    pub fn item(&self) -> Result<Item> {
        Item::deserialize(&self.shown).map_err(|e| Error::internal(format!("a stored item: {e}")))
    }

    /// A text field as stored (`""` when absent): the gRPC message carries `domain` and
    /// `horizon` as the row holds them, as it always has.
    pub fn text(&self, key: &str) -> &str {
        self.shown.get(key).and_then(Value::as_str).unwrap_or("")
    }
}

impl Serialize for ItemView {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        self.shown.serialize(s)
    }
}

impl<'de> Deserialize<'de> for ItemView {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let shown = Value::deserialize(d)?;
        let split = shown
            .get("split")
            .and_then(Value::as_str)
            .unwrap_or("")
            .parse()
            .map_err(serde::de::Error::custom)?;
        Ok(ItemView { shown, split })
    }
}

/// The cursor of the item after position `pos` of a version.
pub(super) fn cursor_after(version_pk: i64, pos: i64) -> String {
    format!("v{version_pk}p{pos}")
}

/// The position a cursor continues after, if it is of `version_pk`.
pub(super) fn parse_cursor(cursor: &str, version_pk: i64) -> Result<i64> {
    let shown: String = cursor.chars().take(64).collect();
    let (version, pos) = cursor
        .strip_prefix('v')
        .and_then(|c| c.split_once('p'))
        .and_then(|(v, p)| Some((v.parse::<i64>().ok()?, p.parse::<i64>().ok()?)))
        .filter(|&(_, p)| p >= 0)
        .ok_or_else(|| {
            Error::BadRequest(format!("`{shown}` is not a cursor this server gave out"))
        })?;
    if version != version_pk {
        return Err(Error::BadRequest(
            "the cursor is of another version of the benchmark (it was promoted since): list \
             again from the start, or pin ?version="
                .into(),
        ));
    }
    Ok(pos)
}

/// An item filter's fields, as a key (`ItemFilter` itself is not `Hash`).
type FilterKey = (
    Option<Split>,
    Option<Setting>,
    Option<Category>,
    Option<Domain>,
    Option<Horizon>,
);

/// What an encoded body of a version is determined by (the version by its key, so that a
/// promote, which changes the version an unpinned request resolves to, is another key).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub(in crate::service) enum BodyKey {
    /// A page of items: the filter's fields, the position it continues after, its length.
    Page {
        version_pk: i64,
        filter: FilterKey,
        after: Option<i64>,
        limit: u32,
    },
    /// One item.
    Item { version_pk: i64, id: String },
    /// One item's prompt: its media URLs name the benchmark and the pin as the request gave
    /// them.
    Prompt {
        version_pk: i64,
        benchmark: (String, Option<String>),
        id: String,
        style: Style,
        coord_mode: CoordMode,
    },
}

impl BodyKey {
    /// The key of a page of items.
    pub(in crate::service) fn page(
        version_pk: i64,
        filter: &ItemFilter,
        after: Option<i64>,
        limit: u32,
    ) -> BodyKey {
        let ItemFilter {
            split,
            setting,
            category,
            domain,
            horizon,
        } = *filter;
        BodyKey::Page {
            version_pk,
            filter: (split, setting, category, domain, horizon),
            after,
            limit,
        }
    }
}

/// The page size a query asks for, if it is one this server gives.
fn page_limit(query: &ItemQuery) -> Result<u32> {
    let limit = query.limit();
    if limit == 0 || limit > MAX_PAGE {
        return Err(Error::BadRequest(format!(
            "limit must be 1 to {MAX_PAGE}, not {limit}"
        )));
    }
    Ok(limit)
}

/// A reply's JSON body as axum's `Json` writes it (compact, serde_json's own order).
pub(super) fn encoded(value: &impl Serialize) -> Result<Bytes> {
    serde_json::to_vec(value)
        .map(Bytes::from)
        .map_err(|e| Error::internal(format!("encoding a reply: {e}")))
}

/// The largest page of items.
pub const MAX_PAGE: u32 = 500;

/// The page size when none is asked for.
pub const DEFAULT_PAGE: u32 = 50;

impl Service {
    /// Every imported version, newest first, each saying whether it is current.
    pub async fn benchmarks(&self) -> Result<Vec<BenchmarkSummary>> {
        let mut out = Vec::new();
        for v in self.inner.store.versions().await? {
            out.push(self.summary(v).await?);
        }
        Ok(out)
    }

    /// A version with its item counts.
    pub async fn summary(&self, v: BenchmarkVersion) -> Result<BenchmarkSummary> {
        Ok(BenchmarkSummary {
            splits: self.inner.store.split_counts(v.pk).await?,
            id: v.benchmark,
            name: v.name,
            version: v.version,
            description: v.description,
            metrics: v.metrics,
            current: v.current,
        })
    }

    /// A page of items, eval items without their truth.
    pub async fn items(&self, benchmark: &BenchmarkRef, query: &ItemQuery) -> Result<ItemsPage> {
        let limit = page_limit(query)?;
        let version = self.resolve(benchmark).await?;
        self.items_page(&version, &query.filter(), query.cursor.as_deref(), limit)
            .await
    }

    /// `items`, as the JSON the HTTP API serves: encoded once per version, filter, cursor and
    /// limit, and the same bytes afterwards (a version's items never change). The checks run
    /// in `items`' order, so a bad request is refused in the same words.
    pub async fn items_json(&self, benchmark: &BenchmarkRef, query: &ItemQuery) -> Result<Bytes> {
        let limit = page_limit(query)?;
        let version = self.resolve(benchmark).await?;
        let cursor = query.cursor.as_deref();
        let after = cursor.map(|c| parse_cursor(c, version.pk)).transpose()?;
        let filter = query.filter();
        let key = BodyKey::page(version.pk, &filter, after, limit);
        let encode = async { encoded(&self.items_page(&version, &filter, cursor, limit).await?) };
        self.inner.catalog.body(key, encode).await
    }

    /// `item`, as the JSON the HTTP API serves, encoded once per version and id.
    pub async fn item_json(&self, benchmark: &BenchmarkRef, id: &str) -> Result<Bytes> {
        let version = self.resolve(benchmark).await?;
        let key = BodyKey::Item {
            version_pk: version.pk,
            id: id.to_owned(),
        };
        let encode = async { encoded(&self.item_of(&version, id).await?) };
        self.inner.catalog.body(key, encode).await
    }

    /// A page of a resolved version's items. A cursor names its version, so that paging
    /// through a promote never mixes two versions' items.
    pub(super) async fn items_page(
        &self,
        version: &BenchmarkVersion,
        filter: &ItemFilter,
        cursor: Option<&str>,
        limit: u32,
    ) -> Result<ItemsPage> {
        let after = cursor.map(|c| parse_cursor(c, version.pk)).transpose()?;
        // One more than asked tells whether there is a next page.
        let mut rows = self
            .inner
            .store
            .items(version.pk, filter, after, limit + 1, &OPEN_SPLITS)
            .await?;
        let next_cursor = if rows.len() > limit as usize {
            rows.truncate(limit as usize);
            rows.last().map(|r| cursor_after(version.pk, r.pos))
        } else {
            None
        };
        let names = self.media_names(version).await?;
        Ok(ItemsPage {
            items: rows
                .into_iter()
                .map(|r| media::shown_item(r, &names))
                .collect::<Result<_>>()?,
            next_cursor,
        })
    }

    pub async fn item(&self, benchmark: &BenchmarkRef, id: &str) -> Result<ItemView> {
        let version = self.resolve(benchmark).await?;
        self.item_of(&version, id).await
    }

    /// One item of a resolved version.
    pub async fn item_of(&self, version: &BenchmarkVersion, id: &str) -> Result<ItemView> {
        let row = self.inner.store.item(version.pk, id, &OPEN_SPLITS).await?;
        media::shown_item(row, &*self.media_names(version).await?)
    }

    /// Every item of a resolved version that passes `filter`, in order (eval items without
    /// their truth).
    pub async fn all_items(
        &self,
        version: &BenchmarkVersion,
        filter: &ItemFilter,
    ) -> Result<Vec<ItemView>> {
        let mut out = Vec::new();
        let mut cursor: Option<String> = None;
        loop {
            let page = self
                .items_page(version, filter, cursor.as_deref(), MAX_PAGE)
                .await?;
            out.extend(page.items);
            match page.next_cursor {
                Some(c) => cursor = Some(c),
                None => return Ok(out),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::ItemView;
    use serde_json::json;

    /// The bytes an item is served as are the bytes its JSON value was served as before the
    /// view was typed (keys in byte order, nested ones too), and the typed item is the one the
    /// JSON holds.
    #[test]
    fn a_view_serialises_as_the_value_did() {
        let shown = json!({
            "id": "cgd-00001", "sample": "s0001", "setting": "understanding",
            "category": "grounding", "template": "t1", "question": "Where is the mug?",
            "split": "eval", "domain": "robot", "horizon": "short",
            "target": {"kind": "box2d", "min": [0.1, 0.2], "max": [0.5, 0.25]},
            "input": {"frames": ["0f3a.png", "aa01.png"], "goal": null, "image": ""}
        });
        let view = ItemView::new(shown.clone(), crate::domain::Split::Eval);
        assert_eq!(
            serde_json::to_string(&view).unwrap(),
            serde_json::to_string(&shown).unwrap()
        );
        let item = view.item().unwrap();
        assert_eq!(item.id, "cgd-00001");
        assert_eq!(item.input.frames, ["0f3a.png", "aa01.png"]);
        assert_eq!(view.domain().unwrap().to_string(), "robot");
        let back: ItemView = serde_json::from_str(&serde_json::to_string(&view).unwrap()).unwrap();
        assert_eq!(back, view);
    }
}
