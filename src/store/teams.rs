//! Teams and their tokens. A token is 256 random bits, shown once; the store keeps only its
//! SHA-256, and a presented token is compared with it in constant time. A team has one token
//! that can do everything the team may (`teams.token_hash`) and any number of scoped ones
//! (`team_tokens`): a `reward` token reaches the reward routes only.

use super::{Store, now};
use crate::store::error::{Error, Result};
use sha2::{Digest, Sha256};
use subtle::ConstantTimeEq;

/// A team as the store knows it, with the scope of the token it was found by.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Team {
    pub pk: i64,
    pub name: String,
    pub created_at: String,
    pub scope: Scope,
}

/// What a token may do.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Scope {
    /// Everything the team may: submit, read its submissions, rewards.
    Full,
    /// RewardService and `/get_reward` only: the token a trainer puts in a URL or a config.
    Reward,
}

impl std::str::FromStr for Scope {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Scope, String> {
        match s {
            "reward" => Ok(Scope::Reward),
            "full" => Err("a team has one full token: `token rotate` replaces it".into()),
            other => Err(format!("`{other}` is not a token scope (`reward`)")),
        }
    }
}

impl Scope {
    pub fn as_str(self) -> &'static str {
        match self {
            Scope::Full => "full",
            Scope::Reward => "reward",
        }
    }
}

/// The prefix of every token, so that a leaked one is easy to recognize.
const TOKEN_PREFIX: &str = "cgt_";

/// A new random token: the prefix and 256 bits in hex.
pub fn new_token() -> Result<String> {
    let mut bytes = [0u8; 32];
    getrandom::fill(&mut bytes)
        .map_err(|e| Error::internal(format!("no randomness for a token: {e}")))?;
    Ok(format!("{TOKEN_PREFIX}{}", hex::encode(bytes)))
}

fn token_hash(token: &str) -> Vec<u8> {
    Sha256::digest(token.as_bytes()).to_vec()
}

/// A team's row (`pk`, `name`, `created_at`), read by `try_get`.
#[derive(sqlx::FromRow)]
struct TeamRow {
    pk: i64,
    name: String,
    created_at: String,
}

impl TeamRow {
    fn team(self, scope: Scope) -> Team {
        Team {
            pk: self.pk,
            name: self.name,
            created_at: self.created_at,
            scope,
        }
    }
}

/// A team name: 1–64 characters, letters, digits, `-`, `_`, `.` and spaces, not blank.
pub fn check_team_name(name: &str) -> Result<()> {
    let ok = !name.trim().is_empty()
        && name.chars().count() <= 64
        && name
            .chars()
            .all(|c| c.is_alphanumeric() || matches!(c, '-' | '_' | '.' | ' '));
    if ok {
        Ok(())
    } else {
        Err(Error::invalid(
            "invalid team name",
            vec![crate::store::error::Detail {
                record: name.to_string(),
                field: "name".into(),
                message: "1 to 64 letters, digits, spaces, `-`, `_` or `.`".into(),
            }],
        ))
    }
}

/// A new token of a scope (`$1`, its hash `$2`, made at `$3`) for the team named `$4`.
const INSERT_SCOPED_TOKEN: &str = "INSERT INTO team_tokens (team_pk, scope, token_hash, created_at)
     SELECT pk, $1, $2, $3 FROM teams WHERE name = $4";

impl Store {
    /// Creates a team; returns it and its token (which is not stored).
    pub async fn create_team(&self, name: &str) -> Result<(Team, String)> {
        check_team_name(name)?;
        let token = new_token()?;
        let row: TeamRow = sqlx::query_as(
            "INSERT INTO teams (name, token_hash, created_at) VALUES ($1, $2, $3) RETURNING *",
        )
        .bind(name)
        .bind(token_hash(&token))
        .bind(now())
        // All of it, not `fetch_one`: on SQLite the statement's implicit commit runs when it
        // finishes, after its row is returned, and `fetch_one` stops at the row; a commit
        // that failed (a full disk) went unseen, and a team that was never stored got a token.
        .fetch_all(&self.pool)
        .await
        .and_then(|rows| rows.into_iter().next().ok_or(sqlx::Error::RowNotFound))
        .map_err(|e| match e {
            sqlx::Error::Database(d) if d.is_unique_violation() => {
                Error::Conflict(format!("a team named `{name}` exists already"))
            }
            other => other.into(),
        })?;
        Ok((row.team(Scope::Full), token))
    }

    pub async fn teams(&self) -> Result<Vec<Team>> {
        let rows: Vec<TeamRow> =
            sqlx::query_as("SELECT pk, name, created_at FROM teams ORDER BY name")
                .fetch_all(&self.pool)
                .await?;
        Ok(rows.into_iter().map(|r| r.team(Scope::Full)).collect())
    }

    /// Replaces a team's token; the old one stops working at once.
    pub async fn rotate_token(&self, name: &str) -> Result<String> {
        let token = new_token()?;
        let done = sqlx::query("UPDATE teams SET token_hash = $1 WHERE name = $2")
            .bind(token_hash(&token))
            .bind(name)
            .execute(&self.pool)
            .await?;
        if done.rows_affected() == 0 {
            return Err(Error::NotFound(format!("no team `{name}`")));
        }
        Ok(token)
    }

    /// Gives a team a new scoped token (`token create TEAM --scope reward`); its other tokens
    /// keep working.
    pub async fn create_scoped_token(&self, name: &str, scope: Scope) -> Result<String> {
        if scope == Scope::Full {
            return Err(Error::BadInput(
                "a scoped token's scope must not be full".into(),
            ));
        }
        let token = new_token()?;
        let done = sqlx::query(INSERT_SCOPED_TOKEN)
            .bind(scope.as_str())
            .bind(token_hash(&token))
            .bind(now())
            .bind(name)
            .execute(&self.pool)
            .await?;
        if done.rows_affected() == 0 {
            return Err(Error::NotFound(format!("no team `{name}`")));
        }
        Ok(token)
    }

    /// Gives a team a new scoped token and revokes its others of that scope, in one
    /// transaction: all of it is stored or none (a full disk once stored the new token after
    /// the command said nothing was). Returns how many were revoked, and the new token.
    pub async fn rotate_scoped_tokens(&self, name: &str, scope: Scope) -> Result<(u64, String)> {
        let token = new_token()?;
        let mut tx = self.begin_immediate().await?;
        let made = sqlx::query(INSERT_SCOPED_TOKEN)
            .bind(scope.as_str())
            .bind(token_hash(&token))
            .bind(now())
            .bind(name)
            .execute(&mut *tx)
            .await?;
        if made.rows_affected() == 0 {
            return Err(Error::NotFound(format!("no team `{name}`")));
        }
        let revoked = sqlx::query(
            "DELETE FROM team_tokens WHERE scope = $1 AND token_hash != $2
             AND team_pk = (SELECT pk FROM teams WHERE name = $3)",
        )
        .bind(scope.as_str())
        .bind(token_hash(&token))
        .bind(name)
        .execute(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok((revoked.rows_affected(), token))
    }

    /// The team a token belongs to, if any, with the token's scope.
    pub async fn team_by_token(&self, token: &str) -> Result<Option<Team>> {
        let hash = token_hash(token);
        let row: Option<(i64, String, String, Vec<u8>, String)> = sqlx::query_as(
            "SELECT pk, name, created_at, token_hash, 'full' AS scope FROM teams WHERE token_hash = $1
             UNION ALL
             SELECT t.pk, t.name, t.created_at, k.token_hash, k.scope
             FROM team_tokens k JOIN teams t ON t.pk = k.team_pk WHERE k.token_hash = $1",
        )
        .bind(&hash)
        .fetch_optional(&self.pool)
        .await?;
        Ok(row.and_then(|(pk, name, created_at, stored, scope)| {
            let scope = match scope.as_str() {
                "full" => Scope::Full,
                _ => Scope::Reward,
            };
            let team = TeamRow {
                pk,
                name,
                created_at,
            };
            bool::from(stored.ct_eq(&hash)).then(|| team.team(scope))
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_are_256_random_bits() {
        let (a, b) = (new_token().unwrap(), new_token().unwrap());
        assert_ne!(a, b);
        assert_eq!(a.len(), TOKEN_PREFIX.len() + 64);
        assert!(a.starts_with(TOKEN_PREFIX));
    }

    #[test]
    fn team_names() {
        assert!(check_team_name("lab-1 (vision)").is_err());
        assert!(check_team_name("Vision Lab_2.0").is_ok());
        assert!(check_team_name(" ").is_err());
    }
}
