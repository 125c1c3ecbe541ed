//! Media files in the store: where each file of a version is kept, which of them its items
//! list (the only ones served), and their content digests.

use super::super::{Dialect, Store};
use super::{ListedMedia, json_of};
use crate::store::error::Result;

impl Store {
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

    /// The media files of a version that an item lists (its frames or its image): the only
    /// ones the server serves.
    pub async fn listed_media(&self, version_pk: i64) -> Result<Vec<ListedMedia>> {
        let rows: Vec<(String, String, Option<String>)> = match self.dialect {
            Dialect::Sqlite => {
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
            Dialect::Postgres => {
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
