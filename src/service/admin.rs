//! Administration: teams and their tokens, the flags only an administrator sets, rescoring.

use super::Service;
use super::submit::stored_scores;
use crate::error::{Error, Result};
use crate::store::{Scope, Team};
use serde_json::Value;

impl Service {
    /// Creates a team; returns its token, which is not stored.
    pub async fn create_team(&self, name: &str) -> Result<(Team, String)> {
        self.writable()?;
        Ok(self.inner.store.create_team(name).await?)
    }

    pub async fn teams(&self) -> Result<Vec<Team>> {
        Ok(self.inner.store.teams().await?)
    }

    /// Revokes a team's tokens of a scope and gives it a new one: how many were revoked, and
    /// the new token.
    pub async fn rotate_scoped_tokens(&self, name: &str, scope: Scope) -> Result<(u64, String)> {
        self.writable()?;
        if scope == Scope::Full {
            return Err(full_token_refused());
        }
        let rotated = self.inner.store.rotate_scoped_tokens(name, scope).await;
        self.inner.rewards.forget_tokens();
        Ok(rotated?)
    }

    /// A new scoped token for a team (`token create TEAM --scope reward`).
    pub async fn create_scoped_token(&self, name: &str, scope: Scope) -> Result<String> {
        self.writable()?;
        if scope == Scope::Full {
            return Err(full_token_refused());
        }
        Ok(self.inner.store.create_scoped_token(name, scope).await?)
    }

    /// Gives a team a new token; the old one stops working at once.
    pub async fn rotate_token(&self, name: &str) -> Result<String> {
        self.writable()?;
        let rotated = self.inner.store.rotate_token(name).await;
        self.inner.rewards.forget_tokens();
        Ok(rotated?)
    }

    /// Administrator flags: a baseline, or hidden from the leaderboard.
    pub async fn set_flags(
        &self,
        id: &str,
        baseline: Option<bool>,
        hidden: Option<bool>,
    ) -> Result<()> {
        self.writable()?;
        let record = self.inner.store.submission(id).await?;
        self.inner
            .store
            .set_flags(record.pk, baseline, hidden)
            .await?;
        Ok(())
    }

    /// Recomputes every stored submission from its raw predictions with the parameters in
    /// force; `progress(done, total)` is called after each. Returns how many were rescored.
    pub async fn rescore(&self, mut progress: impl FnMut(usize, usize)) -> Result<usize> {
        self.writable()?;
        let all = self.inner.store.all_predictions().await?;
        let versions = self.inner.store.versions().await?;
        let total = all.len();
        progress(0, total);
        for (done, (pk, version_pk, split, coord_mode, records)) in all.into_iter().enumerate() {
            let version = versions
                .iter()
                .find(|v| v.pk == version_pk)
                .ok_or_else(|| {
                    Error::internal(format!("submission {pk} is of no imported version"))
                })?;
            let set = self.scoring_set(version).await?;
            let values: Vec<Value> = serde_json::from_str(&records).map_err(|e| {
                Error::internal(format!("stored predictions of submission {pk}: {e}"))
            })?;
            let read = crate::submission::Records::from_values(values, "predictions");
            let bodies = Self::read_records(&set, split, read.into_parts().1)?;
            let scores = self
                .score_blocking(set.clone(), split, bodies, coord_mode)
                .await?;
            let stored = stored_scores(&set, split, &scores);
            self.inner
                .store
                .replace_scores(pk, &set.fingerprint, &scores.row, &stored)
                .await?;
            progress(done + 1, total);
        }
        Ok(total)
    }
}

/// The refusal of a second full token: a team has one, replaced by `token rotate`.
fn full_token_refused() -> Error {
    Error::BadRequest("a team has one full token: `token rotate` replaces it".into())
}
