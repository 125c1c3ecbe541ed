//! Deployment secrets and flags in the store (`deployment_secrets`, never served): secrets
//! made once for every server of a database, and the flags that mark work a start must finish.

use super::Store;
use crate::store::error::{Error, Result};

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
