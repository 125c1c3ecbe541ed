//! Samples in the store: what prompts, breakdowns and the split rule across versions read of
//! them, from their public JSON.

use super::super::Store;
use super::SampleFacts;
use crate::domain::Split;
use crate::store::error::{Error, Result};
use std::collections::HashMap;

impl Store {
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
}
