//! Teams and their tokens. A token is 256 random bits, shown once; the store keeps only its
//! SHA-256, and a presented token is compared with it in constant time.

use super::{Store, now};
use crate::error::{Error, Result};
use sha2::{Digest, Sha256};
use sqlx::Row;
use subtle::ConstantTimeEq;

/// A team as the store knows it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Team {
    pub pk: i64,
    pub name: String,
    pub created_at: String,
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

fn team_of(r: &sqlx::sqlite::SqliteRow) -> Team {
    Team {
        pk: r.get("pk"),
        name: r.get("name"),
        created_at: r.get("created_at"),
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
            vec![crate::error::Detail {
                record: name.to_string(),
                field: "name".into(),
                message: "1 to 64 letters, digits, spaces, `-`, `_` or `.`".into(),
            }],
        ))
    }
}

impl Store {
    /// Creates a team; returns it and its token (which is not stored).
    pub async fn create_team(&self, name: &str) -> Result<(Team, String)> {
        check_team_name(name)?;
        let token = new_token()?;
        let row = sqlx::query(
            "INSERT INTO teams (name, token_hash, created_at) VALUES (?, ?, ?) RETURNING *",
        )
        .bind(name)
        .bind(token_hash(&token))
        .bind(now())
        .fetch_one(&self.pool)
        .await
        .map_err(|e| match e {
            sqlx::Error::Database(d) if d.is_unique_violation() => {
                Error::Conflict(format!("a team named `{name}` exists already"))
            }
            other => other.into(),
        })?;
        Ok((team_of(&row), token))
    }

    pub async fn teams(&self) -> Result<Vec<Team>> {
        let rows = sqlx::query("SELECT pk, name, created_at FROM teams ORDER BY name")
            .fetch_all(&self.pool)
            .await?;
        Ok(rows.iter().map(team_of).collect())
    }

    /// Replaces a team's token; the old one stops working at once.
    pub async fn rotate_token(&self, name: &str) -> Result<String> {
        let token = new_token()?;
        let done = sqlx::query("UPDATE teams SET token_hash = ? WHERE name = ?")
            .bind(token_hash(&token))
            .bind(name)
            .execute(&self.pool)
            .await?;
        if done.rows_affected() == 0 {
            return Err(Error::NotFound(format!("no team `{name}`")));
        }
        Ok(token)
    }

    /// The team a token belongs to, if any.
    pub async fn team_by_token(&self, token: &str) -> Result<Option<Team>> {
        let hash = token_hash(token);
        let row =
            sqlx::query("SELECT pk, name, created_at, token_hash FROM teams WHERE token_hash = ?")
                .bind(&hash)
                .fetch_optional(&self.pool)
                .await?;
        Ok(row.and_then(|r| {
            let stored: Vec<u8> = r.get("token_hash");
            bool::from(stored.ct_eq(&hash)).then(|| team_of(&r))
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
