//! The conversion of migration 0008: submissions stored before it (an `item_scores` row per item
//! and a `submission_predictions` record) are rewritten in the packed form (`store::packed`)
//! when a SQLite store of that schema is first opened.

use super::{OnProgress, Progress};
use crate::store::Store;
use crate::store::error::{Error, Result};
use crate::store::packed::Packed;
use crate::store::submissions::StoredScore;

/// What this conversion converts, as its progress names it.
const WHAT: &str = "stored submissions to the packed form (migration 0008)";

/// Submissions a transaction of the conversion of migration 0008 converts.
const CONVERT_BATCH: usize = 64;

impl Store {
    /// Converts the submissions stored before migration 0008 (an `item_scores` row per item and
    /// their `submission_predictions` record) into the packed form, one transaction per
    /// submission, deleting the old rows; returns how many it converted. A conversion cut short
    /// resumes at the next call: a submission is converted or not at all. Its progress goes to
    /// `progress`, before the first batch and every 1,024 submissions.
    pub(in crate::store) async fn convert_legacy(&self, progress: OnProgress<'_>) -> Result<usize> {
        let pks: Vec<i64> = sqlx::query_scalar(
            "SELECT s.pk FROM submissions s WHERE NOT EXISTS \
             (SELECT 1 FROM submission_data d WHERE d.submission_pk = s.pk) ORDER BY s.pk",
        )
        .fetch_all(&self.pool)
        .await?;
        if pks.is_empty() {
            return Ok(0);
        }
        // Told before it starts: a large database takes a while, and nothing listens meanwhile.
        let told = |done| {
            progress(Progress {
                what: WHAT,
                done,
                total: pks.len(),
            })
        };
        told(0);
        let mut splits = std::collections::HashMap::new();
        // CONVERT_BATCH submissions a transaction: one fsync per batch, not per submission.
        for (done, batch) in pks.chunks(CONVERT_BATCH).enumerate() {
            let mut tx = self.begin_immediate().await?;
            for &pk in batch {
                self.convert_one(&mut tx, pk, &mut splits).await?;
            }
            tx.commit().await?;
            let converted = ((done + 1) * CONVERT_BATCH).min(pks.len());
            if converted.is_multiple_of(CONVERT_BATCH * 16) || converted == pks.len() {
                told(converted);
            }
        }
        Ok(pks.len())
    }

    /// Converts one submission stored before migration 0008, inside `tx`.
    async fn convert_one(
        &self,
        tx: &mut sqlx::Transaction<'static, sqlx::Any>,
        pk: i64,
        splits: &mut std::collections::HashMap<(i64, String), Vec<(i64, String)>>,
    ) -> Result<()> {
        let (id, version_pk, split): (String, i64, String) =
            sqlx::query_as("SELECT id, version_pk, split FROM submissions WHERE pk = $1")
                .bind(pk)
                .fetch_one(&mut **tx)
                .await?;
        let fail = |what: String| {
            Error::internal(format!(
                "cannot convert the stored submission `{id}` (migration 0008): {what}"
            ))
        };
        let records: String = sqlx::query_scalar(
            "SELECT records FROM submission_predictions WHERE submission_pk = $1",
        )
        .bind(pk)
        .fetch_optional(&mut **tx)
        .await?
        .ok_or_else(|| fail("it has no predictions".into()))?;
        let rows: Vec<(i64, i64, String)> = sqlx::query_as(
            "SELECT pos, missing, score FROM item_scores WHERE submission_pk = $1 ORDER BY pos",
        )
        .bind(pk)
        .fetch_all(&mut **tx)
        .await?;
        let key = (version_pk, split);
        if !splits.contains_key(&key) {
            let items = self.split_items(version_pk, &key.1).await?;
            splits.insert(key.clone(), items);
        }
        let items = &splits[&key];
        if rows.len() != items.len()
            || rows
                .iter()
                .zip(items)
                .any(|((stored, _, _), (pos, _))| stored != pos)
        {
            return Err(fail(format!(
                "{} item scores for the {} items of its split",
                rows.len(),
                items.len()
            )));
        }
        let scores = rows
            .into_iter()
            .map(|(pos, missing, score)| {
                Ok(StoredScore {
                    pos,
                    missing: missing != 0,
                    score: serde_json::from_str(&score)
                        .map_err(|e| fail(format!("a stored score: {e}")))?,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let packed = tokio::task::spawn_blocking(move || Packed::new(&records, &scores))
            .await
            .map_err(Error::internal)??;
        sqlx::query(
            "INSERT INTO submission_data (submission_pk, predictions, scores) VALUES ($1, $2, $3)",
        )
        .bind(pk)
        .bind(&packed.predictions)
        .bind(&packed.scores)
        .execute(&mut **tx)
        .await?;
        sqlx::query("DELETE FROM item_scores WHERE submission_pk = $1")
            .bind(pk)
            .execute(&mut **tx)
            .await?;
        sqlx::query("DELETE FROM submission_predictions WHERE submission_pk = $1")
            .bind(pk)
            .execute(&mut **tx)
            .await?;
        Ok(())
    }
}
